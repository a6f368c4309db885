"""Validation of a certificate by simulation (issue #5): the PMSM under the certified PPMC.

For each run (Cases I-III of the certificate's gain set, plus a spread of initial errors
inside and outside C-bar under Case I's load, with the gain set's inertia error and with
the nominal inertia so that Assumption 1 can hold) this module reports two comparisons.
Disagreements are reported, never hidden.

Runs that start late (t0 = 4 s, where sigma_i' ~ 0, to exercise the V check) begin with a
converged observer (``observer_init = "load"``); the others with d_hat(0) = 0 as in the paper.

1. **Theorem 1 (envelope).**  Preconditions checked on the run: x(0) in C-bar
   (h1, h2, phi1, psi1 >= 0 at t = 0, (12)-(14)), (17) i.e. sigma_i(t) >= 0 on the horizon,
   and Assumption 1 along the run: max|d| <= delta0 and max|d'| <= delta1 (d' as the
   sample-to-sample difference, so current steps count).  When all hold, the envelope
   -p1 <= e <= p2 must hold at every sample; a violation is a *disagreement*.  When one
   fails, the run is *not covered* by the theorem (the envelope outcome is still reported).
   The observer bound |e_d| <= eps(t) of (10)-(11), on which the proof rests, is reported
   as a diagnostic.

2. **Theorem 2 (certificate).**  V of (36) from the certificate
   (:func:`ppmc_verify.certificate.lyapunov.lyapunov_value`) along the true error state, with the
   run's sigma_i(t).  The certificate's ultimate bound (``ultimate_bound``: level c* for
   |e_d| <= eps_inf = delta1/L with sigma_i' -> 0) is the set {V <= c*}.  At samples where
   the bound's assumptions hold at both ends of the sample interval (|e_d| <= eps_inf and
   |sigma_i'| <= 1e-2 eps_inf) and V > c*, V must decrease to the next sample; an increase there is a *disagreement*
   (for a sampled-data run it is evidence that the DSP loop is not the certified
   continuous-time loop).  Samples where the assumptions fail are counted, not judged.

``validate_certificate(cert, gainset)`` returns a :class:`ValidationResult` whose
``to_dict()`` is the certificate's ``validation`` block.  Its status: with ``continuous=True``
(the loop the certificate is about) a disagreement *fails* it -- the run is a replayable
counterexample; on the sampled-data loop (the default: the DSP as it runs) a disagreement makes
it *not established*, with the gap between the two models in the message (how many judged
samples had V increase), because the sampled loop is not the certified one.  The sampled loop has
its own certificate and verdict (:func:`validate_sampled` below, the "Sampled data" claim).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ppmc_verify.theory.cbar import in_C_bar
from ppmc_verify.theory.gainset import GainSet, PmsmPlant, gainset_from_dict
from ppmc_verify.theory.model import Model
from ppmc_verify.sim.scenarios import BUILTIN_CASES, Scenario
from ppmc_verify.sim.simulate import SimulationResult, model_for, simulate
from ppmc_verify.status import Status

SIGMA_DOT_TOL = 1e-2  # |sigma_i'| <= SIGMA_DOT_TOL * eps_inf counts as "sigma_i' -> 0"


@dataclass(frozen=True, kw_only=True)
class ValidationRun:
    """One simulated run and its comparison with Theorem 1 and the certificate."""

    name: str
    case: str
    continuous: bool
    inertia_error: float
    e0: float
    e_dot0: float
    x0_in_Cbar: bool
    sigma_nonnegative: bool
    d_within_delta0: bool
    d_dot_within_delta1: bool
    max_abs_d: float
    max_abs_d_dot: float
    preconditions_hold: bool
    envelope_held: bool
    violation_fraction: float
    max_violation: float
    entry_time: float | None
    observer_bound_held: bool
    max_e_d_over_eps: float
    theorem1: str  # "agrees" | "disagrees" | "not covered"
    V_samples_checked: int
    V_increases: int
    V_increases_unjudged: int  # increases while V > level at samples where the bound's assumptions fail
    V_first_increase_t: float | None
    V_entered_bound_set: bool
    V_final: float | None
    certificate: str  # "agrees" | "disagrees" | "not covered" | "skipped"
    diverged: bool
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True, kw_only=True)
class ValidationResult:
    """Outcome of :func:`validate_certificate` (status, message, per-run rows)."""

    status: Status
    message: str
    runs: tuple[ValidationRun, ...]
    level: float | None
    eps_inf: float | None
    seconds: float
    interpretation: tuple[str, ...] = field(default=())

    @property
    def success(self) -> bool:
        return self.status.success

    @property
    def disagreements(self) -> tuple[ValidationRun, ...]:
        return tuple(r for r in self.runs if "disagrees" in (r.theorem1, r.certificate))

    def to_dict(self) -> dict[str, Any]:
        """The certificate's ``validation`` block."""
        from ppmc_verify import __version__

        return {
            "status": self.status.value,
            "message": self.message,
            "tool": {"name": "ppmc-verify", "version": __version__},
            "method": "simulation of the PMSM (30) under the PPMC (ppmc_verify.sim.validate)",
            "ultimate_bound_level": self.level,
            "eps_inf": self.eps_inf,
            "n_runs": len(self.runs),
            "n_disagreements": len(self.disagreements),
            "runs": [r.to_dict() for r in self.runs],
            "interpretation": list(self.interpretation),
            "seconds": self.seconds,
        }


def _judge(cert: Any, run: SimulationResult, model: Model, level: float | None, eps_inf: float | None,
           name: str, inertia_error: float) -> ValidationRun:
    from ppmc_verify.certificate.lyapunov import lyapunov_value

    t = run.t
    ok = np.isfinite(run.e)
    m = run.metrics
    x1_0, x2_0 = float(run.e[0]), float(run.e_dot[0])
    s1, s2 = model.sigma1(t), model.sigma2(t)
    sigma_ok = bool(np.all(s1 >= 0) and np.all(s2 >= 0))
    in_cbar = in_C_bar(model, x1_0, x2_0, float(t[0]))  # Theorem 1's hypothesis (theory/cbar.py)
    pre = in_cbar and sigma_ok and m.d_within_delta0 and m.d_dot_within_delta1 and not m.diverged
    held = m.violation_fraction == 0.0 and m.starts_inside
    # (10)-(11) with the observer started at the first sample: eps(t - t0) (late starts initialise d_hat)
    eps_t = model.eps(t - t[0]) if run.options.get("observer_init") == "zero" else np.full_like(t, model.eps.limit)
    e_d = run.d - run.d_hat
    ratio = float(np.nanmax(np.abs(e_d[ok]) / eps_t[ok])) if ok.any() else math.nan
    if pre:
        th1 = "agrees" if held else "disagrees"
    else:
        th1 = "not covered"
    msgs = []
    if th1 == "disagrees":
        msgs.append(f"Theorem 1's preconditions held but the envelope was left (max violation {m.max_violation:.3g} rad)")
    # certificate: V along the run
    cst, n_chk, n_inc, t_inc, entered, v_final, n_unj = "skipped", 0, 0, None, False, None, 0
    if level is not None and eps_inf is not None and ok.sum() > 2:
        X = np.column_stack([run.e[ok], run.e_dot[ok]])
        V, _mode = lyapunov_value(cert, X, s1[ok], s2[ok])
        tt = t[ok]
        ds1 = np.abs(model.sigma1.derivative()(tt))
        ds2 = np.abs(model.sigma2.derivative()(tt))
        assume = (np.abs(e_d[ok]) <= eps_inf) & (ds1 <= SIGMA_DOT_TOL * eps_inf) & (ds2 <= SIGMA_DOT_TOL * eps_inf)
        outside = V > level
        # judged: the bound's assumptions hold at both ends of the sample interval
        chk = assume[:-1] & assume[1:] & outside[:-1]
        inc = chk & (V[1:] >= V[:-1])
        n_chk, n_inc = int(chk.sum()), int(inc.sum())
        n_unj = int(np.sum(~assume[:-1] & outside[:-1] & (V[1:] >= V[:-1])))
        t_inc = float(tt[:-1][inc][0]) if n_inc else None
        entered = bool(np.any(~outside))
        v_final = float(V[-1])
        if n_chk == 0:
            cst = "not covered"
        else:
            cst = "disagrees" if n_inc else "agrees"
        if n_inc:
            msgs.append(f"V increased outside the ultimate-bound set at {n_inc} of {n_chk} checked samples "
                        f"(first at t = {t_inc:.4g} s)")
    if not msgs:
        msgs.append("no disagreement")
    return ValidationRun(
        name=name, case=run.case, continuous=run.continuous, inertia_error=inertia_error, e0=x1_0, e_dot0=x2_0,
        x0_in_Cbar=in_cbar, sigma_nonnegative=sigma_ok, d_within_delta0=m.d_within_delta0,
        d_dot_within_delta1=m.d_dot_within_delta1, max_abs_d=m.max_abs_d, max_abs_d_dot=m.max_abs_d_dot,
        preconditions_hold=pre, envelope_held=held, violation_fraction=m.violation_fraction,
        max_violation=m.max_violation, entry_time=m.entry_time, observer_bound_held=bool(ratio <= 1.0),
        max_e_d_over_eps=ratio, theorem1=th1, V_samples_checked=n_chk, V_increases=n_inc, V_first_increase_t=t_inc, V_increases_unjudged=n_unj,
        V_entered_bound_set=entered, V_final=v_final, certificate=cst, diverged=m.diverged, message="; ".join(msgs),
    )


LATE_START = 4.0  # s: sigma_i' ~ l1 l2 a p0 e^{-a t} is negligible (the ultimate bound's assumption)


def validation_runs(gs: GainSet, *, spread_duration: float = 3.0) -> list[tuple[str, GainSet, Scenario]]:
    """The run list: Cases I-III; initial errors in/out of C-bar at t = 0 and, to exercise the
    V check where sigma_i' ~ 0, at t = LATE_START; each with the gain set's and the nominal inertia."""
    out: list[tuple[str, GainSet, Scenario]] = [(f"case {c}", gs, BUILTIN_CASES[c]) for c in ("I", "II", "III")]
    base = BUILTIN_CASES["I"]
    m = model_for(gs, base)
    p1, p2 = float(m.p1.p(0.0)), float(m.p2.p(0.0))
    th_d0, w_d0 = float(m.reference(0.0)), float(m.reference(0.0, 1))
    fractions = (("on reference", 0.0), ("0.5 p2(0)", 0.5 * p2), ("-0.5 p1(0)", -0.5 * p1), ("0.95 p2(0)", 0.95 * p2),
                 ("1.5 p2(0) (outside)", 1.5 * p2), ("-1.5 p1(0) (outside)", -1.5 * p1))
    ie = gs.plant.inertia_error if hasattr(gs.plant, "inertia_error") else 0.0
    for inertia in sorted({ie, 0.0}, reverse=True):
        g = gs.with_updates(**{"plant.inertia_error": inertia})
        for label, e0 in fractions:
            scn = Scenario(name=f"e(0) = {label}, inertia error {inertia:+g}", duration=spread_duration, load=base.load,
                           theta0=th_d0 + e0, omega0=w_d0, performance=None,
                           description="validation spread under Case I's load")
            out.append((scn.name, g, scn))
        # late start: the envelope is ~p_inf; errors from inside it to well outside the ultimate bound
        t0 = LATE_START
        pl1, pl2 = float(m.p1.p(t0)), float(m.p2.p(t0))
        th_d, w_d = float(m.reference(t0)), float(m.reference(t0, 1))
        for label, e0 in (("0.5 p2", 0.5 * pl2), ("-0.9 p1", -0.9 * pl1), ("3 p2 (outside)", 3.0 * pl2)):
            scn = Scenario(name=f"e({t0:g} s) = {label}, inertia error {inertia:+g}", duration=spread_duration,
                           load=base.load, theta0=th_d + e0, omega0=w_d, start_time=t0,
                           description="validation spread (late start) under Case I's load")
            out.append((scn.name, g, scn))
    return out


def validate_certificate(cert: Any, gainset: GainSet | None = None, *, continuous: bool = False,
                         spread_duration: float = 3.0) -> ValidationResult:
    """Validate a PPMC certificate by simulation (module docstring).

    Parameters
    ----------
    cert : :class:`ppmc_verify.certificate.format.Certificate` or its JSON dict (kind ``"ppmc"``).
    gainset : the gain set to simulate; default the certificate's own (``cert["gainset"]``).
    continuous : run the controller in continuous time (the certified loop) instead of at the
        DSP rate with ZOH.
    spread_duration : duration of the initial-state spread runs [s].
    """
    from ppmc_verify.certificate.format import Certificate

    t0 = time.perf_counter()
    c = cert if isinstance(cert, Certificate) else Certificate(cert)
    if c.kind != "ppmc":
        return ValidationResult(status=Status.SKIPPED, message="validation by simulation needs a PPMC certificate "
                                f"(kind {c.kind!r})", runs=(), level=None, eps_inf=None, seconds=0.0)
    gs = gainset if gainset is not None else gainset_from_dict(c.data["gainset"], source="certificate gainset")
    if not isinstance(gs.plant, PmsmPlant):
        return ValidationResult(status=Status.SKIPPED, message=f"validation by simulation needs the PMSM plant (30); "
                                f"plant.model = {gs.plant.model!r} is not simulated", runs=(), level=None,
                                eps_inf=None, seconds=0.0)
    ub = c.data.get("ultimate_bound")
    level = eps_inf = None
    if isinstance(ub, dict) and "level" in ub and "eps_inf" in ub:
        level, eps_inf = float(ub["level"]), float(ub["eps_inf"])
    rows = []
    for name, g, scn in validation_runs(gs, spread_duration=spread_duration):
        # late starts begin with a converged observer (d_hat = the current-independent part of d)
        run = simulate(g, scn, "ppmc", continuous=continuous, observer_init="load" if scn.start_time > 0 else "zero")
        rows.append(_judge(c, run, model_for(g, scn), level, eps_inf, name,
                           float(getattr(g.plant, "inertia_error", 0.0))))
    dis = [r for r in rows if "disagrees" in (r.theorem1, r.certificate)]
    covered = [r for r in rows if r.theorem1 == "agrees" or r.certificate == "agrees"]
    mode = "continuous-time" if continuous else f"sampled-data ({gs.controller.sample_rate:g} Hz, ZOH)"
    if dis and continuous:
        # the certified loop itself contradicts the certificate: a replayable counterexample
        status = Status.FAILS
        msg = (f"{len(dis)} of {len(rows)} {mode} runs disagree with the certificate or Theorem 1: "
               + "; ".join(f"{r.name}: {r.message}" for r in dis[:3]) + (" ..." if len(dis) > 3 else ""))
    elif dis:
        # Two models compared: the certificate and Theorem 1 are claims about the continuous-time loop
        # (27); a sampled run that departs from them refutes neither, it measures the gap.
        status = Status.NOT_ESTABLISHED
        n_inc = sum(r.V_increases for r in dis)
        n_chk = sum(r.V_samples_checked for r in dis)
        worst = max(dis, key=lambda r: r.V_increases)
        gap = (f"V increased outside the ultimate-bound set at {n_inc} of {n_chk} judged samples "
               f"(worst run {worst.name}: {worst.V_increases} of {worst.V_samples_checked})" if n_inc else
               "; ".join(f"{r.name}: {r.message}" for r in dis[:3]))
        msg = (f"the {mode} loop departs from the continuous-time certificate in {len(dis)} of {len(rows)} runs: "
               f"{gap}. The certificate and Theorem 1 are claims about the continuous loop (27), so this is the "
               "gap between the two models, not a counterexample; the sampled loop's own verdict is 'Sampled data', "
               "and validate_certificate(..., continuous=True) tests the certificate on the loop it certifies")
    elif covered:
        status = Status.HOLDS
        msg = (f"{len(rows)} {mode} runs: no disagreement ({sum(r.theorem1 == 'agrees' for r in rows)} covered by "
               f"Theorem 1, {sum(r.certificate == 'agrees' for r in rows)} with V checked outside the bound set)")
    else:
        status = Status.NOT_ESTABLISHED
        msg = f"{len(rows)} {mode} runs: no run satisfied the preconditions of either comparison"
    if level is None:
        msg += "; V check skipped: the certificate has no ultimate_bound level"
    interp = (
        "Theorem 1 compared only on runs whose preconditions hold (x(0) in C-bar, (17) on the horizon, "
        "max|d| <= delta0, max|d'| <= delta1 with d' per sample)",
        f"V checked where |e_d| <= eps_inf and |sigma_i'| <= {SIGMA_DOT_TOL:g} eps_inf and V > level: it must decrease "
        "to the next sample",
        f"simulation mode: {mode}; the certificate is for the continuous-time loop",
    )
    return ValidationResult(status=status, message=msg, runs=tuple(rows), level=level, eps_inf=eps_inf,
                            seconds=time.perf_counter() - t0, interpretation=interp)


__all__ = ["validate_certificate", "ValidationResult", "ValidationRun", "validation_runs"]


# ---- validation of the sampled-data verdict (issue 12) ------------------------------------------------

MIN_JUDGED_FRACTION = 0.5
"""A sampled-data validation "holds" only if at least this fraction of the simulated samples was judged
against the discrete-time certificate: judged / (judged + outside the box); samples at the equilibrium
(V below 1e-10 roa_level, rounding noise of the converged state) have reached the claim and count in neither."""
CONVERGED_E = 1e-6  # rad: |e| at the end of a run below this (and |e'| below CONVERGED_W) counts as converged
CONVERGED_W = 1e-3  # rad/s


@dataclass(frozen=True, kw_only=True)
class SampledValidationRun:
    """One simulated run of the sampled loop, judged sample by sample against the discrete certificate."""

    name: str
    x1_0: float
    x2_0: float
    in_roa: bool | None  # V(z_0) <= roa_level (None without a certificate)
    samples: int
    judged: int  # samples inside the certificate's box: V must decrease to the next sample
    outside_box: int  # samples outside the box (outside the certificate's hypotheses): counted, not judged
    V_increases: int
    first_increase_t: float | None
    converged: bool
    oscillating: bool
    max_abs_e_tail: float
    max_abs_current_tail: float
    verdict: str  # "agrees" | "disagrees" | "not covered"
    message: str

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@dataclass(frozen=True, kw_only=True)
class SampledValidation:
    """Validation by simulation of a sampled-data verdict: it can fail (module section docstring)."""

    status: Status
    message: str
    runs: tuple[SampledValidationRun, ...]
    judged_fraction: float
    min_judged_fraction: float
    seconds: float

    @property
    def success(self) -> bool:
        return self.status.success

    def to_dict(self) -> dict[str, Any]:
        return {"status": self.status.value, "message": self.message, "judged_fraction": self.judged_fraction,
                "min_judged_fraction": self.min_judged_fraction, "n_runs": len(self.runs),
                "n_disagreements": sum(r.verdict == "disagrees" for r in self.runs),
                "samples_outside_hypotheses": sum(r.outside_box for r in self.runs),
                "runs": [r.to_dict() for r in self.runs], "seconds": self.seconds}


def _V_of(cert: dict[str, Any], pwa: Any):
    """V(z) of a sampled certificate (floats; the exact check already passed) and its box/level."""
    from fractions import Fraction

    blk = cert["sampled"]
    R = np.array([float(Fraction(x)) for x in blk["half_widths"]])
    S = np.append(R, 1.0)
    P = [np.array([[float(Fraction(x)) for x in r] for r in cert["variables"][f"P{c}"]]) for c in range(len(pwa.cells))]
    q = float(Fraction(blk["roa_level"]))

    def V(Z: np.ndarray) -> np.ndarray:
        C = pwa.cells_of(Z)
        Zb = np.hstack([Z, np.ones((Z.shape[0], 1))]) / S
        return np.einsum("ni,nij,nj->n", Zb, np.stack(P)[C], Zb)

    return V, R, q


def validate_sampled(gs: GainSet, opts: Any, certificate: dict[str, Any] | None = None, *, duration: float = 1.0,
                     spread: int = 8, seed: int = 1) -> SampledValidation:
    """Simulate the sampled loop (``simulate``, not the map) and judge every sample against the certificate.

    Runs: starts inside the certificate's proved region of attraction (when there is one) and a spread
    across the envelope (simulator-compatible: observer at 0).  Every sample inside the certificate's
    box is judged: V must decrease to the next sample (the certificate's decrease holds on the whole
    box).  Samples outside the box are outside the hypotheses: counted and shown.  Every run must
    converge (a run that oscillates or diverges fails the claim "the sampled loop converges", which a
    "holds" verdict makes); "holds" also needs at least :data:`MIN_JUDGED_FRACTION` of all samples judged.
    """
    from ppmc_verify.sim.orbits import default_starts
    from ppmc_verify.sim.sampled_pwa import build_sampled_pwa, options_gainset, replay_scenario, states_from_run

    t0 = time.perf_counter()
    pwa = build_sampled_pwa(gs, opts)
    g = options_gainset(gs, opts)
    starts: list[tuple[str, float, float]] = []
    V = R = q = None
    if certificate is not None:
        from ppmc_verify.errors import InputError

        blk = certificate.get("sampled") if isinstance(certificate, dict) else None
        if not isinstance(blk, dict) or blk.get("options") != opts.to_dict() or blk.get("states") != list(pwa.states) \
                or certificate.get("gainset_sha256") != gs.sha256():
            raise InputError("certificate: it is not the certificate of the loop being simulated (gain set, "
                             "sampled.options and states must match)")
        V, R, q = _V_of(certificate, pwa)
        # inside {V <= q}: a small box around the origin (radius from the level), then shrunk until V <= q/2
        for sx, sw in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
            z = pwa.initial_state(sx * R[0], sw * R[1])
            for _ in range(60):
                if V(z[None, :])[0] <= 0.5 * q:
                    break
                z = z * 0.7
            starts.append((f"in RoA ({sx:+d}, {sw:+d})", float(z[0]), float(z[1])))
    for k, z in enumerate(default_starts(pwa, spread, seed)):
        starts.append((f"spread {k}", float(z[0]), float(z[1])))
    runs = []
    tot = jud = 0
    for name, x1, x2 in starts:
        run = simulate(g, replay_scenario(x1, x2, duration=duration), "ppmc")
        Z = states_from_run(pwa, run)
        ok = np.all(np.isfinite(Z), axis=1)
        Z = Z[ok]
        n = len(Z)
        tail = slice(int(0.8 * n), n)
        conv = bool(n == len(run.t) and abs(Z[-1, 0]) <= CONVERGED_E and abs(Z[-1, 1]) <= CONVERGED_W)
        cur_tail = float(np.max(np.abs(run.u_applied[tail]))) if n else math.nan
        e_tail = float(np.max(np.abs(Z[tail, 0]))) if n else math.nan
        osc = bool(not conv and n == len(run.t))
        in_roa = None
        inc = judged = outside = 0
        t_inc = None
        if V is not None:
            Vz = V(Z)
            in_roa = bool(Vz[0] <= q)
            inbox = np.all(np.abs(Z) <= R[None, :], axis=1)
            floor = 1e-10 * q  # below this V is rounding noise of the converged state
            chk = inbox[:-1] & (Vz[:-1] > floor)
            bad = chk & (Vz[1:] >= Vz[:-1])
            judged, inc = int(chk.sum()), int(bad.sum())
            outside = int((~inbox[:-1]).sum())
            t_inc = float(run.t[:-1][ok[:-1]][:len(bad)][bad][0]) if inc else None
        tot += judged + outside  # samples at the equilibrium (V below the floor) have reached the claim
        jud += judged
        msgs = []
        if inc:
            msgs.append(f"V increased at {inc} of {judged} judged samples (first at t = {t_inc:.4g} s)")
        if not conv:
            msgs.append(f"did not converge: |e| <= {e_tail:.3g} rad, |i| <= {cur_tail:.3g} A in the last 20 % "
                        + ("(oscillating)" if osc else "(diverged)"))
        if in_roa and outside:
            msgs.append(f"started in the proved region of attraction but left the box at {outside} samples")
        if inc or not conv or (in_roa and outside):
            verdict = "disagrees"
        elif judged == 0:
            verdict = "not covered"
        else:
            verdict = "agrees"
        runs.append(SampledValidationRun(
            name=name, x1_0=x1, x2_0=x2, in_roa=in_roa, samples=n, judged=judged, outside_box=outside,
            V_increases=inc, first_increase_t=t_inc, converged=conv, oscillating=osc, max_abs_e_tail=e_tail,
            max_abs_current_tail=cur_tail, verdict=verdict, message="; ".join(msgs) or "no disagreement"))
    frac_j = jud / tot if tot else 0.0
    dis = [r for r in runs if r.verdict == "disagrees"]
    mode = f"sampled loop at {opts.rate:g} Hz ({opts.label()})"
    if dis:
        status = Status.FAILS
        msg = (f"{len(dis)} of {len(runs)} runs of the {mode} contradict the claim: "
               + "; ".join(f"{r.name}: {r.message}" for r in dis[:2]) + (" ..." if len(dis) > 2 else ""))
    elif certificate is not None and frac_j >= MIN_JUDGED_FRACTION:
        status = Status.HOLDS
        msg = (f"{len(runs)} runs of the {mode} converge; V decreased at every one of {jud} judged samples "
               f"({frac_j:.0%} of all; {sum(r.outside_box for r in runs)} outside the certificate's box, not judged)")
    else:
        status = Status.NOT_ESTABLISHED
        msg = (f"{len(runs)} runs of the {mode}: no contradiction, but only {frac_j:.0%} of the samples were judged "
               f"(minimum {MIN_JUDGED_FRACTION:.0%})" + ("" if certificate is not None else "; no certificate to judge by"))
    return SampledValidation(status=status, message=msg, runs=tuple(runs), judged_fraction=frac_j,
                             min_judged_fraction=MIN_JUDGED_FRACTION, seconds=time.perf_counter() - t0)


__all__ += ["validate_sampled", "SampledValidation", "SampledValidationRun", "MIN_JUDGED_FRACTION"]
