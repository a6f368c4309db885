"""The claim "Prescribed performance (DSP rate)" (issue 22): Theorem 1's promise for the loop as it runs.

For the sampled loop exactly as ``simulate`` runs it (ZOH at the sample rate, current saturation, the observer
as discretised, inertia mismatch, friction, the velocity and delay options), with the gain set's reference, its
time-varying envelope (7) and initial state: for **every** load T_L in

    W = { T_L : |T_L| <= J_true delta0, |dT_L/dt| <= J_true delta1, T_L(0) = 0 }

the error stays strictly inside (-p1(t), p2(t)) for all t >= 0, at and between the samples.

* **fails** -- a verified counterexample.  First, by name, the *actuator authority*: the true plant's
  acceleration authority b_true i_max (b_true = K_t/J_true) less what the reference (|A| Omega^2) and the
  friction at the reference's speed (beta_true |A| Omega) need, against the worst admissible load acceleration
  delta0.  When b_true i_max < delta0 the ramp T_L = J_true min(delta1 t, delta0) (rational knots) is a
  controller-independent counterexample: :func:`ppmc_verify.checker.performance.verify_authority_counterexample`
  proves, exactly, that e(t) < -p1(t) from a stated t* on, whatever the controller does with |i| <= i_max.
  It is written as a scenario TOML that ``simulate --case FILE`` replays.
* **holds** -- a ``sampled-performance`` certificate of format 2 the checker re-checks: a robust invariant set of
  the asymptotic loop (:mod:`ppmc_verify.lmi.invariant`, checked by :mod:`ppmc_verify.checker.performance_cert`)
  **and** the transient from the initial state into it (exact zonotopes re-run by
  :mod:`ppmc_verify.checker.transient`; parameters chosen by :mod:`ppmc_verify.sampled.transient`).
* **not established** -- otherwise, with what was proved (the invariant set, checked) and what was tried (the
  falsification runs, their closest approach).
"""

from __future__ import annotations

import dataclasses

from ppmc_verify.jsoncodec import JsonResult

import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

from ppmc_verify.status import Status

CLAIM = "Prescribed performance (DSP rate)"
LOAD_CLASS = ("W = {T_L : |T_L(t)| <= J_true delta0, |dT_L/dt| <= J_true delta1, T_L(0) = 0} (Assumption 1's bounds "
              "on the load acceleration T_L/J_true of the true rotor; inertia mismatch and friction stay in the plant)")


@dataclass(frozen=True, kw_only=True)
class ActuatorAuthority:
    """b_true i_max against the worst admissible load acceleration delta0 plus what reference and friction need."""

    holds: bool
    b_i_max: float  # b_true i_max [rad/s^2]
    worst_load: float  # delta0 [rad/s^2]
    reference_need: float  # |A| Omega^2 [rad/s^2]
    friction_need: float  # beta_true |A| Omega [rad/s^2]
    margin: float  # b_i_max - reference_need - friction_need - worst_load
    message: str

    def to_dict(self) -> dict[str, Any]:
        return {"holds": self.holds, "b_i_max": self.b_i_max, "worst_load": self.worst_load,
                "reference_need": self.reference_need, "friction_need": self.friction_need, "margin": self.margin,
                "message": self.message}


def actuator_authority(gs: Any) -> ActuatorAuthority:
    """The actuator-authority condition (by name; issue 22).  Necessary for the claim in the sense that when
    b_true i_max < delta0 the ramp load is a proved counterexample (:func:`authority_counterexample`); the
    reference and friction terms are the peak acceleration the reference needs, stated as a design margin."""
    p = gs.plant
    A, W = abs(gs.reference.amplitude), gs.reference.omega
    if getattr(p, "model", "pmsm") != "pmsm":  # generic plant (4): b u_max, friction inside g (not bounded here)
        if p.u_max is None:
            return ActuatorAuthority(holds=True, b_i_max=math.inf, worst_load=gs.disturbance.delta0,
                                     reference_need=A * W * W, friction_need=0.0, margin=math.inf,
                                     message="plant.u_max is not set: no actuator limit is modelled")
        Jt, b_i, fric = None, p.b * p.u_max, 0.0
    else:
        Jt = (1.0 + p.inertia_error) * p.J
        b_i = 1.5 * p.n_p * p.psi_f / Jt * p.i_max
        fric = p.B / Jt * A * W
    ref = A * W * W
    d0 = gs.disturbance.delta0
    margin = b_i - ref - fric - d0
    ok = margin > 0
    what = "b u_max" if Jt is None else f"b_true i_max = {b_i:.6g} rad/s^2 (b_true = K_t/J_true with J_true = {Jt:.6g})"
    msg = (f"{what} "
           f"{'>' if ok else '<='} delta0 + |A| Omega^2 + beta_true |A| Omega = {d0:.6g} + {ref:.4g} + {fric:.4g}"
           + ("" if ok else ": the motor cannot cancel an admissible load while tracking the reference"))
    return ActuatorAuthority(holds=ok, b_i_max=b_i, worst_load=d0, reference_need=ref, friction_need=fric,
                             margin=margin, message=msg)


def _dec_down(x: Fraction, digits: int = 10) -> Fraction:
    """A decimal <= x with ``digits`` significant digits (x > 0)."""
    e = math.floor(math.log10(float(x))) - digits + 1
    s = Fraction(10) ** -e
    return Fraction(math.floor(x * s)) / s


def _dec_up(x: Fraction, places: int = 6) -> Fraction:
    s = 10 ** places
    return Fraction(math.ceil(x * s), s)


def _dstr(x: Fraction) -> str:
    """A terminating decimal as text (exact)."""
    d = x.denominator
    k = 0
    while d % 10 ** k and k < 40:
        k += 1
    while (x * 10 ** k).denominator != 1:
        k += 1
    n = x * 10 ** k
    s = str(abs(n.numerator)).rjust(k + 1, "0")
    out = s[:-k] + "." + s[-k:] if k else s
    return ("-" if x < 0 else "") + out


def ramp_knots(g: dict[str, Any], sigma: int) -> list[tuple[Fraction, Fraction]]:
    """T_L = sigma J_true min(delta1 t, delta0) with decimal knots inside W: T_max <= J_true delta0 and the ramp's
    end t1 >= T_max / (J_true delta1), both terminating decimals (so the TOML states them exactly)."""
    from ppmc_verify.checker.performance import plant_numbers

    P = plant_numbers(g)
    Tm = _dec_down(P["J_true"] * P["delta0"])
    t1 = _dec_up(Tm / (P["J_true"] * P["delta1"]))
    return [(Fraction(0), Fraction(0)), (t1, sigma * Tm)]


def _float_bound(g: dict[str, Any], knots: list[tuple[Fraction, Fraction]], sigma: int, t: float) -> tuple[float, float]:
    """sigma theta(t) bound + |A| + p_sigma(t) and the velocity bound, in floats (the search; the check is exact)."""
    from ppmc_verify.checker.performance import plant_numbers

    P = {k: float(v) for k, v in plant_numbers(g).items()}
    beta, c, Jt = P["beta"], P["b_true"] * P["i_max"], P["J_true"]
    v, y = sigma * g["initial"]["omega"], sigma * g["initial"]["theta"]
    pieces = list(zip(knots, knots[1:])) + [(knots[-1], None)]
    for (ta, Ta), nxt in pieces:
        ta = float(ta)
        if t <= ta:
            break
        tb = t if nxt is None else min(float(nxt[0]), t)
        s = 0.0 if nxt is None else sigma * float(nxt[1] - Ta) / (float(nxt[0]) - ta) / Jt
        c0, tau = c - sigma * float(Ta) / Jt, tb - ta
        E = math.exp(-beta * tau)
        v, y = (E * (v - c0 / beta - s / beta ** 2) + c0 / beta - s * tau / beta + s / beta ** 2,
                (1 - E) * (v / beta - c0 / beta ** 2 - s / beta ** 3) + y + c0 * tau / beta - s * tau * tau / (2 * beta)
                + s * tau / beta ** 2)
    side = g["performance"]["p1" if sigma == 1 else "p2"]
    p = side["p0"] * math.exp(-side["a"] * t) + side["p_inf"]
    return y + abs(g["reference"]["amplitude"]) + p, v


def settling_time(gs: Any) -> float:
    """5 / min(a1, a2): the envelope (7) within 0.7 % of p_inf (the simulator's steady-state start)."""
    return 5.0 / min(gs.performance.p1.a, gs.performance.p2.a)


def horizon_s(gs: Any) -> float:
    """The falsification horizon: the load's ramp time delta0/delta1 plus the settling time [s]."""
    return gs.disturbance.delta0 / gs.disturbance.delta1 + settling_time(gs)


def authority_counterexample(gs: Any, *, t_cap: float = 600.0) -> dict[str, Any] | None:
    """The ramp counterexample of a violated actuator authority, exactly verified, or None.

    Returns {``load_profile`` (decimal strings), ``sigma``, ``t_star`` (a multiple of the sample period), ``check``
    (the checker's result)}.  Only possible when b_true i_max < delta0 (else the bound grows)."""
    from ppmc_verify.checker.performance import plant_numbers, verify_authority_counterexample

    g = gs.normalised()
    P = plant_numbers(g)
    if P["b_true"] * P["i_max"] >= P["delta0"] or P["beta"] == 0:
        return None
    h = 1 / Fraction(str(gs.controller.sample_rate))
    best = None
    for sigma in (1, -1):
        knots = ramp_knots(g, sigma)
        t1 = float(knots[-1][0])
        t, step = t1, 0.01
        while t < t_cap:  # first time the float bound is below 0 with a falling velocity bound
            b, v = _float_bound(g, knots, sigma, t)
            if b < 0 and v <= 0:
                break
            t += step
        if t >= t_cap:
            continue
        lo, hi = max(t1, t - step), t
        for _ in range(40):
            mid = (lo + hi) / 2
            b, v = _float_bound(g, knots, sigma, mid)
            lo, hi = (lo, mid) if (b < 0 and v <= 0) else (mid, hi)
        k = math.ceil(Fraction(hi) / h) + 1
        for _ in range(20):  # the float search is believed only after the exact check
            ts = k * h
            cx = {"load_profile": [[_dstr(t), _dstr(T)] for t, T in knots], "sigma": sigma, "t_star": str(ts)}
            res = verify_authority_counterexample(g, cx)
            if res.success:
                if best is None or ts < best["t_star_q"]:
                    best = {**cx, "t_star_q": ts, "check": res}
                break
            k = math.ceil(k * 1.01) + 1
    return best


def scenario_toml(knots: list[list[str]], duration: float, name: str) -> str:
    """The load profile as a ``simulate --case`` scenario from t = 0 (the gain set's initial state)."""
    segs = []
    for (ta, Ta), (tb, Tb) in zip(knots, knots[1:]):
        segs.append((ta, f"{Ta} + ({Tb} - {Ta})*(t - {ta})/({tb} - {ta})"))
    segs.append((knots[-1][0], knots[-1][1]))
    body = "".join(f'[[load]]\nfrom = {float(Fraction(t))!r}\ntorque = "{expr}"\n' for t, expr in segs)
    return (f'# load in W (piecewise linear, knots [t, T_L] = {knots}); reference, envelope and initial state\n'
            f'# of the gain set; replay: ppmc-verify simulate GAINSET --case THIS_FILE --controller ppmc\n'
            f'name = "{name}"\nduration = {duration!r}\nstart = 0.0\n' + body)


def trace_view(run: Any, n: int = 1200) -> dict[str, list[float]]:
    """A run's t, e, -p1, p2 at about 2n samples, log- and linearly spaced (so a log-time axis keeps the start), as
    float lists for the report's figures (never read by a verdict)."""
    t = np.asarray(run.t, dtype=float)
    if t.size == 0:
        return {"t": [], "e": [], "p1": [], "p2": []}
    idx = np.unique(np.concatenate([[0], np.geomspace(1, t.size - 1, n).astype(int) if t.size > 1 else [],
                                    np.linspace(0, t.size - 1, n).astype(int)])).astype(int)
    e, p1, p2 = (np.asarray(x, dtype=float)[idx] for x in (run.e, run.p1, run.p2))
    return {"t": t[idx].tolist(), "e": [float(x) if math.isfinite(x) else math.nan for x in e],
            "p1": p1.tolist(), "p2": p2.tolist()}


def ellipse_view(doc: dict[str, Any]) -> dict[str, Any]:
    """E's projection on (e, e') = (x1, x2) as {y : y^T S^-1 y <= 1} with S = R_12 (P^-1)_12 R_12 (floats of the
    checked P and scaling R; for the report's figure only)."""
    P = np.array([[float(Fraction(x)) for x in r] for r in doc["variables"]["P"]])
    R = np.array([float(Fraction(x)) for x in doc["sampled"]["half_widths"][:2]])
    S = np.linalg.inv(P)[:2, :2] * np.outer(R, R)
    pf = doc["gainset"]["performance"]
    return {"shape": S.tolist(), "states": ["e", "e'"], "p1_inf": float(Fraction(str(pf["p1"]["p_inf"]))),
            "p2_inf": float(Fraction(str(pf["p2"]["p_inf"]))),
            "note": "projection of the invariant ellipsoid E on (e, e'), floats of the checked P and scaling"}


def replay_counterexample(gs_run: Any, toml: str, *, sigma: int, t_star: float,
                          trace: dict[str, Any] | None = None) -> dict[str, Any]:
    """Run the scenario text through ``simulate`` (the code ``simulate --case`` runs): first exit, e there, e(t*)."""
    from ppmc_verify.sim.scenarios import loads_scenario
    from ppmc_verify.sim.simulate import simulate

    run = simulate(gs_run, loads_scenario(toml, source="counterexample"), "ppmc")
    e, t = np.asarray(run.e), np.asarray(run.t)
    ok = np.isfinite(e)
    out = ok & ((e <= -run.p1) | (e >= run.p2))
    idx = np.flatnonzero(out)
    first = int(idx[0]) if idx.size else None
    ks = int(round(t_star / (t[1] - t[0]))) if len(t) > 1 else 0
    e_star = float(e[ks]) if ks < len(e) and ok[ks] else None
    m = run.metrics
    if trace is not None:
        trace.update(trace_view(run))
    return {"replayed": first is not None, "first_exit_sample": first,
            "t_exit": None if first is None else float(t[first]), "e_exit": None if first is None else float(e[first]),
            "e_at_t_star": e_star, "diverged": None if m is None else m.diverged,
            "max_violation": None if m is None else m.max_violation, "max_abs_current": float(np.nanmax(np.abs(run.u_applied)))}


@dataclass(frozen=True, kw_only=True)
class PerformanceResult(JsonResult):
    """The verdict on "Prescribed performance (DSP rate)" with its evidence."""

    status: Status
    reason: str
    authority: ActuatorAuthority
    horizon_s: float
    counterexample: dict[str, Any] | None = None
    certificate: dict[str, Any] | None = None
    margins: dict[str, dict[str, Any]] = field(default_factory=dict)
    search: dict[str, Any] | None = None
    scenario_toml: str | None = None
    certificate_document: dict[str, Any] | None = None  # the checked sampled-performance certificate (partial proof)
    plot_data: dict[str, Any] | None = None
    """Float views for the report's figures only (never in ``to_dict``, never read by a verdict): ``enclosure``
    (:func:`~ppmc_verify.sampled.transient.enclosure_view`), ``ellipse`` (:func:`ellipse_view`), ``run`` (a
    simulated load in W, :func:`trace_view`) and ``replay`` (the counterexample's replay run)."""

    @property
    def verdict(self) -> str:
        return self.status.value

    def to_dict(self, replay_path: str | None = None) -> dict[str, Any]:
        cx = None if self.counterexample is None else {**self.counterexample, "replay": replay_path}
        cert = self.certificate or {"file": None, "kind": "sampled-performance", "method": None,
                                    "horizon_s": self.horizon_s}
        return {"verdict": self.verdict, "reason": self.reason, "certificate": cert, "counterexample": cx,
                "margins": self.margins or {k: {"certified": None, "refuted": None, "reason": "not computed"}
                                            for k in ("sample_rate_hz", "disturbance_scale", "delay_samples")},
                "actuator_authority": self.authority.to_dict(), "horizon_s": self.horizon_s,
                "load_class": LOAD_CLASS, "search": self.search}


def run_gainset(gs: Any, opts: Any) -> Any:
    """The gain set ``simulate`` runs for ``opts`` *with its own reference* (not the at-rest map's condition)."""
    from ppmc_verify.theory.implementation import gainset_changes

    ch = {k: v for k, v in gainset_changes(opts).items() if k != "reference.amplitude"}
    return gs.with_updates(**ch)


def _falsify(gs_run: Any, horizon: float, trace: dict[str, Any] | None = None) -> dict[str, Any]:
    """Simulated ramp-and-hold loads in W over the horizon (evidence only: closest approach, never a verdict)."""
    from ppmc_verify.sim.scenarios import loads_scenario

    from ppmc_verify.sim.simulate import simulate

    g = gs_run.normalised()
    best, runs = 0.0, 0
    exits = []
    for sigma in (1, -1):
        knots = [[_dstr(t), _dstr(T)] for t, T in ramp_knots(g, sigma)]
        run = simulate(gs_run, loads_scenario(scenario_toml(knots, horizon, "falsify"), source="falsify"), "ppmc")
        runs += 1
        if trace is not None and sigma == 1:
            trace.update(trace_view(run), load=knots)
        e = np.asarray(run.e)
        ok = np.isfinite(e)
        r = np.maximum(e[ok] / run.p2[ok], -e[ok] / run.p1[ok])
        best = max(best, float(np.max(r)))
        if np.any(r >= 1):
            exits.append(float(run.t[np.flatnonzero(r >= 1)[0]]))
    return {"runs": runs, "horizon_s": horizon, "closest_approach": best, "simulated_exits_s": exits,
            "profiles": "ramp at J_true delta1 to +-J_true delta0, held"}


def analyse_performance(gs: Any, opts: Any, *, toml_name: str = "envelope-violation",
                        invariant: bool = True, margins: bool = True) -> PerformanceResult:
    """The verdict on the claim for the gain set under ``opts`` (module docstring).

    A gain set whose velocity is the encoder never gets "holds" from the backward-difference map
    (:func:`~ppmc_verify.theory.implementation.model_gap`): the proof is kept as evidence, the claim is not
    established; a counterexample of the actuator authority is
    controller- and measurement-independent and still refutes it."""
    res = _analyse(gs, opts, toml_name=toml_name, invariant=invariant, margins=margins)
    from ppmc_verify.theory.implementation import model_gap

    gap = model_gap(gs, opts)
    if gap is not None and res.status is Status.HOLDS:
        cert = {**(res.certificate or {}), "covers": "all t >= 0 of the backward-difference loop without the "
                "encoder's quantisation (not the claim)"}
        return dataclasses.replace(res, status=Status.NOT_ESTABLISHED, reason=f"{gap}: {res.reason}",
                                   certificate=cert)
    return res


def _analyse(gs: Any, opts: Any, *, toml_name: str, invariant: bool, margins: bool) -> PerformanceResult:
    gs_run = run_gainset(gs, opts)
    auth = actuator_authority(gs_run)
    H = horizon_s(gs_run)
    cx = authority_counterexample(gs_run)
    if cx is not None:
        ts = float(cx["t_star_q"])
        dur = max(H, ts) + 0.25
        toml = scenario_toml(cx["load_profile"], dur, toml_name)
        replay: dict[str, Any] = {}
        rp = replay_counterexample(gs_run, toml, sigma=cx["sigma"], t_star=ts, trace=replay)
        chk = cx["check"]
        side = "below -p1(t)" if cx["sigma"] == 1 else "above p2(t)"
        forever = bool(chk.notes) and chk.notes[0].startswith("for all")
        block = {"kind": "envelope violation", "t_exit": rp["t_exit"], "e_exit": rp["e_exit"],
                 "load_profile": [[float(Fraction(t)), float(Fraction(T))] for t, T in cx["load_profile"]],
                 "load_profile_exact": cx["load_profile"], "sigma": cx["sigma"], "t_star": ts,
                 "t_star_exact": cx["t_star"], "for_all_t_after": forever, "verified": True,
                 "method": "actuator authority: controller-independent comparison bound (checker/performance.py)",
                 "check": [c.detail for c in chk.checks], "replay_run": rp,
                 "statement": (f"under this load in W the error is {side} at t* = {ts:.6g} s"
                               + (" and for all t >= t*" if forever else "") + ", whatever the controller does with "
                               "|i_q| <= i_max; the simulator's e first leaves the envelope at t = "
                               + ("n/a" if rp["t_exit"] is None else f"{rp['t_exit']:.6g} s"))}
        reason = f"actuator authority fails: {auth.message}; {block['statement']}"
        mg = _margins(gs_run, opts, False) if margins else {}
        return PerformanceResult(status=Status.FAILS, reason=reason, authority=auth, horizon_s=max(H, ts),
                                 counterexample=block, scenario_toml=toml, margins=mg,
                                 plot_data={"replay": {**replay, "t_star": ts, "t_exit": rp["t_exit"]}})
    run_trace: dict[str, Any] = {}
    srch = _falsify(gs_run, H, run_trace)
    plot: dict[str, Any] = {"run": run_trace}
    doc = None
    cert_block = None
    why = "no sampled-performance certificate"
    if invariant:
        from ppmc_verify.sampled.invariant_set import certificate_T0, invariant_certificate

        T0 = certificate_T0(gs_run)
        doc, chk, msg = invariant_certificate(gs_run, opts, T0)
        if doc is not None:
            from ppmc_verify.sampled.transient import transient_certificate

            ext = _e_extent(doc)
            full, fchk, tr = transient_certificate(doc)
            plot["ellipse"] = {**ellipse_view(doc), "e_extent": ext}
            if tr.enclosure is not None:
                plot["enclosure"] = tr.enclosure
            if full is not None:
                n = tr.numbers
                reason = (f"proved (checked exactly): from x(0), for every load in W, the zonotope enclosure of the "
                          f"sampled loop stays inside the envelope on [0, {n['t_N']:.4g}] s at and between the samples "
                          f"(worst room {n['worst_room']:.4g} rad) and lies in the robust invariant ellipsoid E at "
                          f"t_N = {n['t_N']:.4g} s >= T0 = {float(T0):.4g} s; from E, |e| <= {ext:.4g} rad < p_inf "
                          f"for all later t; {srch['runs']} ramp loads in W (simulated) came within "
                          f"{srch['closest_approach']:.3g} of the envelope")
                cert_block = {"file": None, "kind": "sampled-performance", "method": "exact zonotope transient "
                              "(order limit %d, 2^-%d grid) handed over into a robust invariant ellipsoid "
                              "(S-procedure, exact LDL^T)" % (tr.params["order_limit"], tr.params["rounding_bits"]),
                              "horizon_s": n["t_N"], "T0": float(T0), "t_N": n["t_N"], "e_extent": ext,
                              "transient_worst_room": n["worst_room"], "covers": "all t >= 0", "check": fchk.message,
                              "valid": bool(fchk.success)}
                mg = _margins(gs_run, opts, True) if margins else {}
                return PerformanceResult(status=Status.HOLDS, reason=reason, authority=auth, horizon_s=n["t_N"],
                                         search=srch, certificate=cert_block, certificate_document=full, margins=mg,
                                         plot_data=plot)
            why = (f"robust invariant set certified (checked exactly): once [e, e', d_hat, ...; a] is in the ellipsoid "
                   f"E at a sample t >= T0 = {float(T0):.4g} s, |e| <= {ext:.4g} rad < p_inf at and between the "
                   f"samples for every load in W; the transient from x(0) into E is not verified: {tr.message}")
            cert_block = {"file": None, "kind": "sampled-performance", "method": "robust invariant ellipsoid of the "
                          "linear cell (S-procedure, exact LDL^T); transient not verified", "horizon_s": H,
                          "T0": float(T0), "e_extent": ext, "covers": "asymptotic loop only (partial proof)",
                          "check": chk.message, "transient": tr.message, "valid": bool(chk.success)}
        else:
            why = f"no sampled-performance certificate ({msg})"
    if not auth.holds:
        why = f"actuator authority fails ({auth.message}) but b_true i_max >= delta0, so the ramp bound proves nothing; " + why
    reason = (f"{why}; {srch['runs']} ramp loads in W over {H:.3g} s came within "
              f"{srch['closest_approach']:.3g} of the envelope (simulated)"
              + (f", simulated exits at {srch['simulated_exits_s']} s (not verified)" if srch["simulated_exits_s"] else ""))
    mg = _margins(gs_run, opts, doc is not None) if margins else {}
    return PerformanceResult(status=Status.NOT_ESTABLISHED, reason=reason, authority=auth, horizon_s=H, search=srch,
                             certificate=cert_block, certificate_document=doc, margins=mg, plot_data=plot)


def _margins(gs_run: Any, opts: Any, invariant_ok: bool) -> dict[str, dict[str, Any]]:
    from ppmc_verify.sampled.brackets import brackets

    return brackets(gs_run, opts, invariant_ok=invariant_ok, refute=authority_counterexample)


def _e_extent(doc: dict[str, Any]) -> float:
    """max over E of |e| at the samples [rad] (float, for the message; the checker proved the bound < p_inf)."""
    P = np.array([[float(Fraction(x)) for x in r] for r in doc["variables"]["P"]])
    R0 = float(Fraction(doc["sampled"]["half_widths"][0]))
    return float(math.sqrt(np.linalg.inv(P)[0, 0]) * R0)


__all__ = ["CLAIM", "LOAD_CLASS", "ActuatorAuthority", "actuator_authority", "authority_counterexample",
           "PerformanceResult", "analyse_performance", "horizon_s", "scenario_toml", "replay_counterexample",
           "run_gainset"]
