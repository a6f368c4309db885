"""Validation of a certificate by simulation (issues 5, 12): it can fail.

Every sample is judged against the certificate of the loop being simulated: the continuous-time
PPMC certificate (kind ``"ppmc"``, LMIs (29)) for continuous-time runs
(:func:`validate_certificate` with ``continuous=True``), the discrete-time certificate (kind
``"sampled"``) for runs of the sampled loop (:func:`validate_sampled`, below).  Samples outside the
certificate's hypotheses are counted and shown; "holds" needs at least :data:`MIN_JUDGED_FRACTION`
of the samples judged; a run that does not converge or oscillates is a failure of the claim.

Runs of :func:`validate_certificate` (:func:`validation_runs`): Cases I-III of the certificate's gain
set, plus a spread of initial errors inside and outside C-bar under Case I's load, with the gain
set's inertia error and with the nominal inertia; late starts (t0 = 4 s, where sigma_i' ~ 0) begin
with a converged observer (``observer_init = "load"``), the others with d_hat(0) = 0 as in the paper.

1. **Theorem 1 (envelope).**  Preconditions checked on the run: x(0) in C-bar (h1, h2, phi1,
   psi1 >= 0 at t = 0, (12)-(14)), (17) i.e. sigma_i(t) >= 0 on the horizon, and Assumption 1 along
   the run: max|d| <= delta0 and max|d'| <= delta1 (d' per sample, so current steps count).  When all
   hold, the envelope -p1 <= e <= p2 must hold at every sample; a violation is a *disagreement*.
   Otherwise the run is *not covered* by the theorem (the envelope outcome is still reported).

2. **Theorem 2 (certificate), every sample.**  V of (36) (``lyapunov_value``) along the true error
   state xbar = [e, e', s] of (27).  In mode j, with the certified decrease block Q_j of (29)
   (``lmi_matrices``), b_j = S_j^T P_j e_2 and g_j = S_j^T P_j e_3, the certificate gives on the
   mode's region

       dV/dt <= -z^T Q_j z + 2 |b_j^T z| |e_d| + 2 |g_j^T z| |s'|,   s' = -sigma_1' (Omega_1), sigma_2' (Omega_2), 0 (Omega_0),

   with the run's own observer error e_d = d - d_hat of (8) and sigma_i' of (25): no bound on them is
   assumed, so neither |e_d| <= eps_inf nor sigma_i' -> 0 is a hypothesis.  Instead the ultimate-bound
   level is *time-varying*: with eps = |e_d| and s = |s'| (the larger of the interval's two ends),

       level(t) = c* (eps / eps_inf)^2                                   when s = 0,
       level(t) = max(c* (2 eps / eps_inf)^2, c_g (2 s)^2)                 otherwise,

   where c* is the certificate's ultimate-bound level for |e_d| <= eps_inf (``ultimate_bound``; the
   set where dV/dt may be >= 0 scales linearly with eps, V quadratically) and c_g the largest V on
   {z^T Q_j z <= 2 |g_j^T z|} (j = 1, 2; trust-region maximum).  The set where the bound above may be
   >= 0 lies in the union of the two sets for (2 eps, 0) and (0, 2 s), hence inside {V <= level(t)}.
   A sample interval [t_k, t_k+1] is

   * *outside the hypotheses* -- counted, shown, not judged -- when at either end the current command
     saturates (|i_q*| > i_max: (27) has no saturation), the QP is infeasible, (17) fails
     (sigma_i < 0: the S-procedure of (29) on Omega_1, Omega_2 needs it), the state is not finite, or
     sigma_i' != 0 in a mode whose decrease block is not positive definite (c_g undefined);
   * *below the level* -- it has reached the bound set, where the certificate claims no decrease --
     when V <= level at either end;
   * *judged* otherwise: V(t_k+1) < V(t_k) must hold (relative tolerance :data:`V_TOL`); an increase
     is a disagreement.  V < 0 at a finite sample with x != 0 and (17) contradicts (29)'s positivity
     block (V >= z^T Ppos_j z > 0 on every region, whatever the dynamics): a disagreement too.

   A run that ends (last :data:`TAIL` of its samples) within the hypotheses must end in the bound set
   (V <= level with the tail's largest eps, s); one that ends above it without V having decreased over
   the tail oscillates -- a disagreement; one still decreasing is reported ("horizon too short").
   A diverged run that started within the hypotheses is a disagreement.

Status of ``validate_certificate``: with ``continuous=True`` (the loop the certificate is about) a
disagreement *fails* it -- the named run is a replayable counterexample; with no disagreement it
*holds* when judged / (judged + outside) >= :data:`MIN_JUDGED_FRACTION` over all runs, else it is
*not established*.  On the sampled-data loop (``continuous=False``) the same judging measures the gap
between the DSP loop and the certified continuous loop: information, never ``fails`` (the sampled
loop's own certificate judges it: :func:`validate_sampled`).
"""

from __future__ import annotations

from ppmc_verify.jsoncodec import JsonResult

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
from ppmc_verify.status import AGREES, DISAGREES, NOT_COVERED, NOT_RUN, Status

MIN_JUDGED_FRACTION = 0.5
"""A validation "holds" only if at least this fraction of the simulated samples was judged against the
certificate: judged / (judged + outside the hypotheses).  Samples that reached the claim (below the level,
at the equilibrium) count in neither.  One half: a majority of the evidence must be judged, so that the
samples the certificate says nothing about cannot be where the loop misbehaves unseen."""
V_TOL = 1e-9
"""Relative tolerance of the decrease test V(t_k+1) < V(t_k) (1 + V_TOL): RK4 rounding, far below any decrease."""
TAIL = 0.2
"""The last fraction of a run's samples: where convergence into the bound set is judged."""


@dataclass(frozen=True, kw_only=True)
class ValidationRun:
    """One simulated run and its comparison with Theorem 1 and the certificate (module docstring)."""

    name: str
    case: str
    continuous: bool
    inertia_error: float
    e0: float
    e_dot0: float
    start_time: float
    observer_init: str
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
    theorem1: str  # a word of status.RUN_WORDS: AGREES | DISAGREES | NOT_COVERED
    samples: int  # sample intervals of the run
    judged: int  # V must decrease over the interval
    outside_hypotheses: int  # counted, not judged (saturation, infeasible QP, (17), ...)
    below_level: int  # V <= level(t): the bound set, where no decrease is claimed
    outside_reasons: dict[str, int]
    judged_fraction: float | None  # judged / (judged + outside_hypotheses)
    V_increases: int
    V_negative: int
    V_first_increase_t: float | None
    V_entered_bound_set: bool
    V_final: float | None
    level_final: float | None
    converged: bool | None  # ends in the bound set (None: the run's tail is outside the hypotheses)
    oscillating: bool
    certificate: str  # a word of status.RUN_WORDS (NOT_RUN: no certificate to judge)
    diverged: bool
    message: str

    @property
    def V_samples_checked(self) -> int:  # the former name of ``judged``
        return self.judged

    def to_dict(self) -> dict[str, Any]:
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v) for k, v in asdict(self).items()}


@dataclass(frozen=True, kw_only=True)
class ValidationResult(JsonResult):
    """Outcome of :func:`validate_certificate` (status, message, per-run rows, the judged-sample totals)."""

    status: Status
    message: str
    runs: tuple[ValidationRun, ...]
    level: float | None
    eps_inf: float | None
    seconds: float
    continuous: bool = False
    judged: int = 0
    outside_hypotheses: int = 0
    below_level: int = 0
    judged_fraction: float = 0.0
    min_judged_fraction: float = MIN_JUDGED_FRACTION
    interpretation: tuple[str, ...] = field(default=())

    @property
    def success(self) -> bool:
        return self.status.success

    @property
    def loop(self) -> str:
        return "continuous-time loop" if self.continuous else "sampled-data loop"

    @property
    def disagreements(self) -> tuple[ValidationRun, ...]:
        return tuple(r for r in self.runs if DISAGREES in (r.theorem1, r.certificate))

    def to_dict(self) -> dict[str, Any]:
        """The certificate's ``validation`` block."""
        from ppmc_verify import __version__

        return {
            "status": self.status.value,
            "message": self.message,
            "tool": {"name": "ppmc-verify", "version": __version__},
            "method": "simulation of the PMSM (30) under the PPMC (ppmc_verify.sim.validate)",
            "loop": "continuous" if self.continuous else "sampled",
            "judged_by": "the continuous-time certificate (kind ppmc, LMIs (29))",
            "ultimate_bound_level": self.level,
            "eps_inf": self.eps_inf,
            "n_runs": len(self.runs),
            "n_disagreements": len(self.disagreements),
            "judged": self.judged,
            "samples_outside_hypotheses": self.outside_hypotheses,
            "below_level": self.below_level,
            "judged_fraction": self.judged_fraction,
            "min_judged_fraction": self.min_judged_fraction,
            "runs": [r.to_dict() for r in self.runs],
            "interpretation": list(self.interpretation),
            "seconds": self.seconds,
        }


@dataclass(frozen=True)
class _Bound:
    """What the certificate claims about dV/dt, in floats (module docstring, item 2)."""

    level: float | None  # c*: the stored ultimate-bound level for |e_d| <= eps_inf
    eps_inf: float | None
    c_g: float  # largest V on {z^T Q_j z <= 2 |g_j^T z|}, j = 1, 2 (inf: not computable)
    q_pd: tuple[bool, ...]  # decrease block of each mode positive definite

    def at(self, eps: np.ndarray, s: np.ndarray) -> np.ndarray:
        if self.level is None or self.eps_inf is None:
            return np.full(np.shape(eps), np.inf)
        r = np.asarray(eps) / self.eps_inf
        no_s = self.level * r**2
        with_s = np.maximum(self.level * (2 * r) ** 2, self.c_g * (2 * np.asarray(s)) ** 2)
        return np.where(np.asarray(s) > 0, with_s, no_s)


def _bound_of(c: Any, level: float | None, eps_inf: float | None) -> _Bound:
    """c_g and the positive definiteness of the decrease blocks of (29), from the certificate's variables."""
    from ppmc_verify.certificate.lyapunov import growth_level, mode_blocks

    c_g, pd = 0.0, []
    for mb in mode_blocks(c):
        Q = 0.5 * (mb["Q"] + mb["Q"].T)
        try:
            np.linalg.cholesky(Q)
        except np.linalg.LinAlgError:
            pd.append(False)
            continue
        pd.append(True)
        if not mb["E"]:
            continue  # Omega_0: xbar_3 = 0, s' does not enter
        c_g = max(c_g, growth_level(Q, mb["Pz"], mb["S"].T @ mb["P"][:, 2]) * (1 + 1e-6))
    return _Bound(level=level, eps_inf=eps_inf, c_g=c_g, q_pd=tuple(pd))


def _judge(cert: Any, run: SimulationResult, model: Model, bound: _Bound | None, name: str, inertia_error: float,
           i_max: float) -> ValidationRun:
    from ppmc_verify.certificate.lyapunov import lyapunov_value

    t = run.t
    m = run.metrics
    n_all = len(t)
    x1_0, x2_0 = float(run.e[0]), float(run.e_dot[0])
    s1, s2 = model.sigma1(t), model.sigma2(t)
    sigma_ok = bool(np.all(s1 >= 0) and np.all(s2 >= 0))
    in_cbar = in_C_bar(model, x1_0, x2_0, float(t[0]))  # Theorem 1's hypothesis (theory/cbar.py)
    pre = in_cbar and sigma_ok and m.d_within_delta0 and m.d_dot_within_delta1 and not m.diverged
    held = m.violation_fraction == 0.0 and m.starts_inside
    # (10)-(11) with the observer started at the first sample: eps(t - t0) (late starts initialise d_hat)
    ok = np.isfinite(run.e) & np.isfinite(run.e_dot) & np.isfinite(run.d_hat) & np.isfinite(run.d)
    eps_t = model.eps(t - t[0]) if run.options.get("observer_init") == "zero" else np.full_like(t, model.eps.limit)
    e_d = run.d - run.d_hat
    ratio = float(np.nanmax(np.abs(e_d[ok]) / eps_t[ok])) if ok.any() else math.nan
    th1 = (AGREES if held else DISAGREES) if pre else NOT_COVERED
    msgs = []
    if th1 == DISAGREES:
        msgs.append(f"Theorem 1's preconditions held but the envelope was left (max violation {m.max_violation:.3g} rad)")
    cst = NOT_RUN
    n_int = max(n_all - 1, 0)
    judged = outside = below = n_inc = n_neg = 0
    reasons: dict[str, int] = {}
    t_inc = v_final = lvl_final = None
    entered, conv, osc = False, None, False
    if bound is not None and n_all > 2:
        # hypotheses at each sample (module docstring): not saturated, QP feasible, (17), finite
        sat = ~(np.abs(run.u_cmd) <= i_max)
        infeas = ~np.asarray(run.feasible, dtype=bool)
        neg_sigma = (s1 < 0) | (s2 < 0)
        fin = ok.copy()
        X = np.column_stack([np.where(fin, run.e, 0.0), np.where(fin, run.e_dot, 0.0)])
        V, mode = lyapunov_value(cert, X, s1, s2)
        V = np.where(fin, V, np.nan)
        ds1 = model.sigma1.derivative()(t)
        ds2 = model.sigma2.derivative()(t)
        sd = np.where(mode == 1, np.abs(ds1), np.where(mode == 2, np.abs(ds2), 0.0))
        # c_g needs the mode's decrease block positive definite; without it nothing is claimed where s' != 0
        no_q = ~np.array([bound.q_pd[j] for j in mode]) & (sd > 0)
        hyp = fin & ~sat & ~infeas & ~neg_sigma & ~no_q
        ed = np.where(fin, np.abs(e_d), np.inf)
        eps_i = np.maximum(ed[:-1], ed[1:])
        s_i = np.maximum(sd[:-1], sd[1:])
        lvl = bound.at(eps_i, s_i)
        hyp_i = hyp[:-1] & hyp[1:]
        above = (V[:-1] > lvl) & (V[1:] > lvl)
        chk = hyp_i & above
        inc = chk & (V[1:] - V[:-1] > V_TOL * np.abs(V[:-1]))
        # positivity block of (29): V >= z^T Ppos z > 0 on every region (needs only (17)), whatever the dynamics
        negv = fin & ~neg_sigma & (V < 0) & ((X[:, 0] != 0) | (X[:, 1] != 0))
        judged, outside = int(chk.sum()), int((~hyp_i).sum())
        below = n_int - judged - outside
        n_inc, n_neg = int(inc.sum()), int(negv.sum())
        for key, arr in (("current saturated", sat), ("QP infeasible", infeas), ("(17) sigma_i < 0", neg_sigma),
                         ("not finite", ~fin), ("sigma' != 0, decrease block not positive definite", no_q)):
            k = int((~hyp_i & (arr[:-1] | arr[1:])).sum())
            if k:
                reasons[key] = k
        t_inc = float(t[:-1][inc][0]) if n_inc else None
        good = np.isfinite(V)
        entered = bool(np.any(hyp_i & ~above))
        v_final = float(V[good][-1]) if good.any() else None
        tail = slice(int((1 - TAIL) * n_all), n_all)
        if m.diverged or not good[-1]:
            conv = False
        elif np.all(hyp[tail]):
            ltail = float(bound.at(np.max(ed[tail]), np.max(sd[tail])))
            lvl_final = ltail
            conv = bool(V[-1] <= ltail)
            if not conv and not V[-1] < V[tail][0]:
                osc = True
        if n_inc:
            msgs.append(f"V increased at {n_inc} of {judged} judged samples (first at t = {t_inc:.4g} s)")
        if n_neg:
            msgs.append(f"V < 0 at {n_neg} samples (contradicts the positivity of (29); first at t = "
                        f"{float(t[negv][0]):.4g} s)")
        if (m.diverged or not good[-1]) and hyp[0]:
            msgs.append(f"diverged (t = {m.diverged_at:.4g} s)" if m.diverged_at is not None else "diverged")
        if osc:
            msgs.append(f"did not converge into the bound set: V = {v_final:.3g} > level {lvl_final:.3g} at the end and "
                        "V did not decrease over the last part of the run (oscillating)")
        elif conv is False and lvl_final is not None:
            msgs.append(f"still above the bound set at the end (V = {v_final:.3g} > {lvl_final:.3g}, decreasing): "
                        "horizon too short")
        elif conv is None:
            msgs.append("ends outside the hypotheses (" + ", ".join(k for k in reasons) + "): convergence not judged")
        bad = n_inc or n_neg or osc or ((m.diverged or not good[-1]) and hyp[0])
        cst = DISAGREES if bad else (AGREES if judged else NOT_COVERED)
    if not msgs:
        msgs.append("no disagreement")
    frac = judged / (judged + outside) if judged + outside else None
    return ValidationRun(
        name=name, case=run.case, continuous=run.continuous, inertia_error=inertia_error, e0=x1_0, e_dot0=x2_0,
        start_time=float(t[0]), observer_init=str(run.options.get("observer_init", "zero")),
        x0_in_Cbar=in_cbar, sigma_nonnegative=sigma_ok, d_within_delta0=m.d_within_delta0,
        d_dot_within_delta1=m.d_dot_within_delta1, max_abs_d=m.max_abs_d, max_abs_d_dot=m.max_abs_d_dot,
        preconditions_hold=pre, envelope_held=held, violation_fraction=m.violation_fraction,
        max_violation=m.max_violation, entry_time=m.entry_time, observer_bound_held=bool(ratio <= 1.0),
        max_e_d_over_eps=ratio, theorem1=th1, samples=n_int, judged=judged, outside_hypotheses=outside,
        below_level=below, outside_reasons=reasons, judged_fraction=frac, V_increases=n_inc, V_negative=n_neg,
        V_first_increase_t=t_inc, V_entered_bound_set=entered, V_final=v_final, level_final=lvl_final,
        converged=conv, oscillating=osc, certificate=cst, diverged=m.diverged, message="; ".join(msgs),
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
                         spread_duration: float = 3.0, runs: Any = None) -> ValidationResult:
    """Validate a PPMC certificate (LMIs (29), V of (36)) by simulation, every sample judged (module docstring).

    Parameters
    ----------
    cert : :class:`ppmc_verify.certificate.format.Certificate` or its JSON dict (kind ``"ppmc"``).
    gainset : the gain set to simulate; default the certificate's own (``cert["gainset"]``).
    continuous : run the controller in continuous time (the certified loop (27): a disagreement fails the
        certificate) instead of at the DSP rate with ZOH (the model gap: information).
    spread_duration : duration of the initial-state spread runs [s].
    runs : the run list (name, gain set, scenario); default :func:`validation_runs`.
    """
    from ppmc_verify.certificate.format import Certificate

    t0 = time.perf_counter()
    c = cert if isinstance(cert, Certificate) else Certificate(cert)
    if c.kind != "ppmc":
        return ValidationResult(status=Status.SKIPPED, message="validation by simulation needs a PPMC certificate "
                                f"(kind {c.kind!r})", runs=(), level=None, eps_inf=None, seconds=0.0,
                                continuous=continuous)
    gs = gainset if gainset is not None else gainset_from_dict(c.data["gainset"], source="certificate gainset")
    if not isinstance(gs.plant, PmsmPlant):
        return ValidationResult(status=Status.SKIPPED, message=f"validation by simulation needs the PMSM plant (30); "
                                f"plant.model = {gs.plant.model!r} is not simulated", runs=(), level=None,
                                eps_inf=None, seconds=0.0, continuous=continuous)
    ub = c.data.get("ultimate_bound")
    level = eps_inf = None
    if isinstance(ub, dict) and "level" in ub and "eps_inf" in ub:
        level, eps_inf = float(ub["level"]), float(ub["eps_inf"])
    bound = _bound_of(c, level, eps_inf) if level is not None else None
    rows = []
    for name, g, scn in (runs if runs is not None else validation_runs(gs, spread_duration=spread_duration)):
        # late starts begin with a converged observer (d_hat = the current-independent part of d)
        run = simulate(g, scn, "ppmc", continuous=continuous, observer_init="load" if scn.start_time > 0 else "zero")
        rows.append(_judge(c, run, model_for(g, scn), bound, name, float(getattr(g.plant, "inertia_error", 0.0)),
                           float(g.plant.i_max)))
    return _result(rows, gs, level, eps_inf, continuous, time.perf_counter() - t0)


def combine_validations(parts: Any, gs: GainSet) -> ValidationResult:
    """One :class:`ValidationResult` from results of disjoint run lists (e.g. computed in two worker processes):
    the rows in order, the status re-decided on all of them; ``seconds`` is the sum of the parts' times."""
    parts = list(parts)
    rows = [r for p in parts for r in p.runs]
    first = parts[0]
    if any(p.status is Status.SKIPPED for p in parts):
        return first
    return _result(rows, gs, first.level, first.eps_inf, first.continuous, sum(p.seconds for p in parts))


def _result(rows: list[ValidationRun], gs: GainSet, level: float | None, eps_inf: float | None, continuous: bool,
            seconds: float) -> ValidationResult:
    """The status of a validation of the continuous certificate from its judged runs (module docstring)."""
    dis = [r for r in rows if DISAGREES in (r.theorem1, r.certificate)]
    jud, out, below = (sum(getattr(r, k) for r in rows) for k in ("judged", "outside_hypotheses", "below_level"))
    frac = jud / (jud + out) if jud + out else 0.0
    mode = "continuous-time" if continuous else f"sampled-data ({gs.controller.sample_rate:g} Hz, ZOH)"
    counts = (f"{jud} samples judged, {out} outside the hypotheses, {below} below the level: judged fraction "
              f"{frac:.1%} (minimum {MIN_JUDGED_FRACTION:.0%})")

    def names(rs: list[ValidationRun]) -> str:
        return "; ".join(f"{r.name}: {r.message}" for r in rs[:3]) + (" ..." if len(rs) > 3 else "")

    if dis and continuous:
        # the certified loop itself contradicts the certificate: the named runs are replayable counterexamples
        status = Status.FAILS
        msg = f"{len(dis)} of {len(rows)} {mode} runs contradict the certificate or Theorem 1: {names(dis)} ({counts})"
    elif dis:
        # Two models compared: the certificate and Theorem 1 are claims about the continuous-time loop (27);
        # a sampled run that departs from them refutes neither, it measures the gap.
        status = Status.NOT_ESTABLISHED
        n_inc = sum(r.V_increases for r in dis)
        worst = max(dis, key=lambda r: r.V_increases)
        gap = (f"V increased at {n_inc} of {jud} judged samples (worst run {worst.name}: {worst.V_increases} of "
               f"{worst.judged})" if n_inc else names(dis))
        msg = (f"the {mode} loop departs from the continuous-time certificate in {len(dis)} of {len(rows)} runs: "
               f"{gap}. The certificate and Theorem 1 are claims about the continuous loop (27), so this is the "
               "gap between the two models, not a counterexample; the sampled loop is judged by its own "
               f"discrete-time certificate ({counts})")
    elif level is None:
        status = Status.NOT_ESTABLISHED
        msg = f"{len(rows)} {mode} runs: the certificate has no ultimate_bound level, no sample could be judged"
    elif frac >= MIN_JUDGED_FRACTION and jud > 0:
        status = Status.HOLDS
        msg = (f"{len(rows)} {mode} runs: no disagreement ({sum(r.theorem1 == AGREES for r in rows)} covered by "
               f"Theorem 1; V decreased at every judged sample; {counts})")
    else:
        status = Status.NOT_ESTABLISHED
        msg = f"{len(rows)} {mode} runs: no disagreement, but too few samples within the hypotheses ({counts})"
    interp = (
        "Theorem 1 compared only on runs whose preconditions hold (x(0) in C-bar, (17) on the horizon, "
        "max|d| <= delta0, max|d'| <= delta1 with d' per sample)",
        "every sample interval judged against the certificate: V must decrease where V > level(t), the ultimate-bound "
        "level scaled by the run's own |e_d| and |sigma_i'|; outside the hypotheses (saturated current, infeasible "
        "QP, sigma_i < 0, not finite): counted, not judged",
        f"holds needs judged / (judged + outside) >= {MIN_JUDGED_FRACTION:g} and no disagreement; a run ending above "
        "the bound set without decreasing (oscillating) or diverging is a disagreement",
        f"simulation mode: {mode}; the certificate is for the continuous-time loop (27)",
    )
    return ValidationResult(status=status, message=msg, runs=tuple(rows), level=level, eps_inf=eps_inf,
                            seconds=seconds, continuous=continuous, judged=jud, outside_hypotheses=out,
                            below_level=below, judged_fraction=frac, interpretation=interp)


def model_gap(cert: Any, gs: GainSet, runs: Any) -> ValidationResult:
    """The sampled-data runs already simulated (case -> :class:`SimulationResult`, Cases I-III) judged against the
    continuous-time certificate: the gap between the DSP loop and the certified loop (27) -- information, never a
    verdict part (the sampled loop's own certificate judges it, :func:`validate_sampled`).  No new simulation."""
    from ppmc_verify.certificate.format import Certificate
    from ppmc_verify.sim.scenarios import builtin_case

    t0 = time.perf_counter()
    c = cert if isinstance(cert, Certificate) else Certificate(cert)
    ub = c.data.get("ultimate_bound")
    level = eps_inf = None
    if isinstance(ub, dict) and "level" in ub and "eps_inf" in ub:
        level, eps_inf = float(ub["level"]), float(ub["eps_inf"])
    bound = _bound_of(c, level, eps_inf) if level is not None else None
    rows = [_judge(c, run, model_for(gs, builtin_case(case)), bound, f"case {case}",
                   float(getattr(gs.plant, "inertia_error", 0.0)), float(gs.plant.i_max))
            for case, run in runs.items() if run is not None and run.metrics is not None]
    return _result(rows, gs, level, eps_inf, False, time.perf_counter() - t0)


__all__ = ["validate_certificate", "ValidationResult", "ValidationRun", "validation_runs", "model_gap", "combine_validations",
           "MIN_JUDGED_FRACTION", "V_TOL"]
