"""The sampled-data verdict of one option set (issue 12): certificate, counterexample, per-mode information.

For one gain set and one implementation option set (:class:`~ppmc_verify.sampled.pwa.SampledOptions`):

1. the sampled loop as a discrete PWA map (:mod:`ppmc_verify.sampled.pwa`);
2. a discrete-time PWQ certificate (:mod:`ppmc_verify.lmi.discrete`), believed only after the
   exact check (:mod:`ppmc_verify.checker.discrete`);
3. a counterexample search (:mod:`ppmc_verify.sampled.orbits`): verified periodic orbits, replayed
   in ``simulate``;
4. the per-mode spectral radii and their critical rates (:mod:`ppmc_verify.sampled.modes`) as
   *information* next to the verdict.

Verdict (the rule lives in :func:`sampled_verdict`; "Sampled data" in the report):

* ``fails``  -- a verified counterexample, in this precedence: a periodic orbit other than the
  equilibrium (kind, period, amplitude; it refutes convergence of the sampled loop at this operating
  condition, whatever a local certificate says about a neighbourhood of the origin), the unstable
  equilibrium, a divergence (an unbounded trajectory, :mod:`ppmc_verify.sampled.divergence`), an envelope
  violation (-p1_inf < e < p2_inf of (7) left under a disturbance within Assumption 1);
* ``holds``  -- a discrete-time certificate passed the exact check (with its domain and
  region-of-attraction level) and no verified counterexample was found;
* ``not established`` -- otherwise.  The per-mode radii never decide it.
"""

from __future__ import annotations

from ppmc_verify.jsoncodec import JsonResult

import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np

from ppmc_verify.status import Status, from_evidence
from ppmc_verify.theory.gainset import GainSet


@dataclass(frozen=True, kw_only=True)
class CriticalRate(JsonResult):
    """Bracket of the critical sampling rate [Hz] found by bisection (monotonicity in the rate assumed, stated)."""

    certified_from: float | None
    refuted_up_to: float | None
    evaluations: tuple[dict[str, Any], ...] = ()
    spectral_threshold_hz: dict[str, float | None] = field(default_factory=dict)
    seconds: float = 0.0
    resolution: float = 1.01  # the goal certified_from / refuted_up_to
    reason: str | None = None  # why the two ends do not meet (None when they do)

    @property
    def width(self) -> float | None:
        """certified_from / refuted_up_to (the bracket's ratio), when both ends exist."""
        if self.certified_from is None or self.refuted_up_to is None:
            return None
        return self.certified_from / self.refuted_up_to

    def to_dict(self) -> dict[str, Any]:
        return {"certified_from": self.certified_from, "refuted_up_to": self.refuted_up_to,
                "width": self.width, "resolution": self.resolution, "reason": self.reason,
                "spectral_threshold_hz": dict(self.spectral_threshold_hz),
                "evaluations": [dict(e) for e in self.evaluations], "seconds": self.seconds}


@dataclass(frozen=True, kw_only=True)
class SampledResult(JsonResult):
    """The sampled-data verdict of one option set, with its evidence (frozen)."""

    status: Status
    message: str
    options: dict[str, Any]
    label: str
    certificate: dict[str, Any] | None
    check: Any
    domain: dict[str, float] | None
    roa_level: float | None
    inner_box_fraction: float | None
    counterexample: dict[str, Any] | None
    search: Any
    synthesis: Any
    mode_radii: tuple[dict[str, Any], ...]
    critical_rate: CriticalRate | None = None
    orbit_trace: dict[str, list[float]] | None = None
    seconds: float = 0.0
    interpretation: tuple[str, ...] = ()
    divergence_search: Any = None
    envelope_search: Any = None
    roa: Any = None  # :class:`~ppmc_verify.lmi.discrete_roa.RegionOfAttraction` of the certificate (issue 23)
    model_gap: str | None = None
    """Why the map is not the loop ``simulate`` runs (the encoder's quantiser), or None: with a gap neither the
    certificate nor a counterexample of the map decides the claim (they stay as evidence)."""

    @property
    def verdict(self) -> str:
        return self.status.value

    def to_dict(self) -> dict[str, Any]:
        """The ``sampled`` block of ``certify --sampled --json`` (keys as in issue 12)."""
        return {
            "verdict": self.status.value,
            "message": self.message,
            "options": dict(self.options),
            "counterexample": self.counterexample,
            "certificate": None if self.certificate is None or self.roa_level is None else
            {"domain": self.domain, "roa_level": self.roa_level, "inner_box_fraction": self.inner_box_fraction,
             "valid": bool(self.check is not None and self.check.success),
             "box": getattr(self.synthesis, "box", None),
             "boxes_tried": [dict(b) for b in getattr(self.synthesis, "boxes_tried", ())],
             "roa": None if self.roa is None else self.roa.to_dict()},
            "critical_rate_hz": None if self.critical_rate is None else self.critical_rate.to_dict(),
            "modes": [dict(m) for m in self.mode_radii],
            "search": None if self.search is None else self.search.to_dict(),
            "synthesis": None if self.synthesis is None else {
                "status": self.synthesis.status.value, "message": self.synthesis.message,
                "solver_status": self.synthesis.solver_status, "transitions_lmi": self.synthesis.transitions_lmi,
                "transitions_excluded": self.synthesis.transitions_excluded, "seconds": self.synthesis.seconds},
            "interpretation": list(self.interpretation),
            "divergence_search": None if self.divergence_search is None else self.divergence_search.to_dict(),
            "envelope_search": None if self.envelope_search is None else self.envelope_search.to_dict(),
            "seconds": self.seconds,
        }


def sampled_verdict(certified: bool, counterexample: bool) -> Status:
    """The rule of the module docstring: :func:`ppmc_verify.status.from_evidence` (a checked proof holds, a verified
    witness fails, else not established), which :func:`ppmc_verify.verdicts.sampled_rule` also applies."""
    return from_evidence(proved=certified, refuted=counterexample)


def mode_radii(gs: GainSet, opts: Any) -> tuple[dict[str, Any], ...]:
    """Per-mode spectral radius and its threshold rate for these options (information, not a verdict)."""
    from ppmc_verify.sim.plant import PmsmPlantParameters
    from ppmc_verify.sampled.modes import LoopSpec, critical_period, spectral_radius

    g = gs if opts.inertia_mismatch else gs.with_updates(**{"plant.inertia_error": 0.0})
    p = PmsmPlantParameters.from_gainset(g)
    c = gs.controller
    out = []
    for mode, (K1, K2) in (("baseline", (c.k1, c.k2)), ("active", (c.l1 * c.l2, c.l1 + c.l2))):
        spec = LoopSpec(K1=K1, K2=K2, b=p.b, beta=p.friction, b_true=p.b_true, beta_true=p.friction_true, L=c.L,
                        velocity=opts.velocity, delay=opts.delay_samples, observer=opts.observer_discretisation)
        hc = critical_period(spec, grid=60)
        out.append({"mode": mode, "spectral_radius": spectral_radius(spec, opts.h),
                    "critical_rate_hz": 1.0 / hc if hc else None})
    return tuple(out)


def _inner_box(cert: dict[str, Any], q: float) -> float | None:
    """Largest s with the box |z_i| <= s R_i inside {V <= q} and the origin cell (floats; information)."""
    from fractions import Fraction

    P0 = np.array([[float(Fraction(x)) for x in r] for r in cert["variables"]["P0"]])
    n = P0.shape[0] - 1
    lam = float(np.max(np.linalg.eigvalsh(P0[:n, :n])))
    if not lam > 0:
        return None
    return math.sqrt(q / (n * lam))



def _finding_message(finding: str, cx: Mapping[str, Any]) -> str:
    """``"<finding>: <the counterexample's message>; replay: <note>"``, the finding said once (the orbit search's
    own message may already open with it)."""
    text = str(cx["message"])
    body = text if text.startswith(finding) else f"{finding}: {text}"
    return f"{body}; replay: {cx['replay'].get('note', '')}"

def analyse_sampled(gs: GainSet, opts: Any = None, *, starts: int = 200, steps: int = 3000,
                    enumerate_up_to: int = 2, variant: str = "pwq", half_widths: dict[str, float] | None = None,
                    seed: int = 0, escape: bool = True) -> SampledResult:
    """Certificate + counterexample search (module docstring); the critical-rate bracket is
    :func:`ppmc_verify.sampled.critical_rate.with_critical_rate` of the result.

    Counterexamples are ranked by what they tell the user (:func:`rank_counterexamples`): an attracting
    periodic orbit or an attracting neutral family, else (with ``escape``) a verified divergence, else the
    unstable equilibrium, else a saddle orbit, else an envelope violation under a disturbance within
    Assumption 1; the others found are listed in ``also_found``.  The first kinds need no load and refute
    convergence itself; the last refutes the prescribed performance (7) under a load.
    """
    from ppmc_verify.lmi.discrete import synthesize_sampled
    from ppmc_verify.sampled.exact_map import exact_data_of_sampled
    from ppmc_verify.sampled.orbits import default_starts, replay, sampled_describe, search_orbits
    from ppmc_verify.sampled.pwa import TREATMENT, build_sampled_pwa
    from ppmc_verify.theory.implementation import model_gap, options_for

    t0 = time.perf_counter()
    opts = opts or options_for(gs)
    pwa = build_sampled_pwa(gs, opts)
    syn = synthesize_sampled(pwa, gainset=gs, variant=variant, half_widths=half_widths)
    data = exact_data_of_sampled(pwa, gs)
    search = search_orbits(pwa, data, default_starts(pwa, starts, seed), steps=steps, enumerate_up_to=enumerate_up_to,
                           describe=sampled_describe(pwa))
    found = search.orbits[0] if search.orbits else None
    orbit, cx, trace, also = rank_counterexamples(gs, pwa, data, found, escape=escape)
    div_search, env_search = also.pop("divergence_search", None), also.pop("envelope_search", None)
    if orbit is not None:
        rp = replay(gs, pwa, orbit)
        cx = {**orbit.to_dict(), "replay": rp}
        pts = np.array(orbit.states)
        trace = {"e": pts[:, 0].tolist(), "omega": pts[:, 1].tolist(),
                 "current": [pwa.current(z) for z in pts], "t": (np.arange(len(pts)) / opts.rate).tolist()}
    if cx is not None and also.get("also_found"):
        cx = {**cx, "also_found": also["also_found"]}
    certified = syn.success
    roa = syn.roa_level if certified else None
    region = None
    if certified:
        from ppmc_verify.lmi.discrete import reached_states
        from ppmc_verify.lmi.discrete_roa import region_of_attraction

        reach = reached_states(pwa)
        if reach is not None:
            region, with_roa = region_of_attraction(syn.certificate, pwa,
                                                    dict(reach, x1=max(pwa.params.p1_inf, pwa.params.p2_inf)))
            if with_roa is not None:  # the escape-set region passed its exact check: the certificate carries it
                from dataclasses import replace as _replace

                syn = _replace(syn, certificate=with_roa)
    domain = dict(zip(pwa.states, syn.half_widths)) if syn.half_widths else None
    if certified and found is not None:
        # consistency: a verified orbit cannot lie in the proved region of attraction
        from fractions import Fraction

        S = np.append(np.array(syn.half_widths), 1.0)
        for z, c in zip(found.states, found.cells):
            zb = np.append(np.array(z), 1.0) / S
            P = np.array([[float(Fraction(x)) for x in r] for r in syn.certificate["variables"][f"P{c}"]])
            inside_box = bool(np.all(np.abs(zb[:-1]) <= 1.0))
            if float(zb @ P @ zb) <= 0.999 * roa or (region is not None and region.success and inside_box and
                                                     float(zb @ P @ zb) <= 0.999 * region.level):
                raise RuntimeError("internal inconsistency: a verified orbit lies in the certified region of attraction")
    status = sampled_verdict(certified, cx is not None)
    if status is Status.FAILS and orbit is None and cx["kind"] == "divergence":
        msg = (f"verified divergence: {cx['message']} (g = {cx['growth']['coordinate']}); replay: "
               f"{cx['replay'].get('note', '')}")
    elif status is Status.FAILS and orbit is None and cx["kind"] == "envelope violation":
        dd = cx["disturbance"]
        msg = (f"verified envelope violation under a disturbance within Assumption 1 (|d| <= {dd['max_abs_d']:.4g} <= "
               f"delta0, |d'| <= {dd['max_abs_d_dot']:.4g} <= delta1, the load part of d): {cx['message']}; replay: "
               f"{cx['replay'].get('note', '')}")
        if certified:
            msg += f"; the no-load certificate holds on {{V <= {roa:.3g}}} (it does not cover a load)"
    elif status is Status.FAILS and orbit is None:
        msg = _finding_message("the equilibrium is unstable", cx)
    elif status is Status.FAILS:
        o = orbit
        att = "attracting" if o.attracting else (o.family_description if o.neutral else "not attracting")
        msg = (f"verified periodic orbit, period {o.period} ({att}, "
               f"{'inside' if o.inside_envelope else ('outside' if o.inside_envelope is False else 'at the edge of')} "
               f"the envelope): |e| <= {o.amplitude['e']:.3g} rad, |omega| <= {o.amplitude['omega']:.3g} rad/s, "
               f"|i| <= {o.amplitude['current']:.3g} A")
        if certified:
            msg += f"; a local certificate holds on {{V <= {roa:.3g}}} (the orbit lies outside it)"
    elif status is Status.HOLDS:
        msg = (f"discrete-time certificate passed the exact check: every state with V <= {roa:.3g} (inside the box "
               + ", ".join(f"|{k}| <= {v:.3g}" for k, v in (domain or {}).items()) + ") converges"
               + (f"; region of attraction (escape level, exact check): {region.message}" if region is not None and
                  region.success else "") + "; no verified "
               f"counterexample in {search.starts} starts x {search.steps} steps and all sequences up to period "
               f"{search.enumerated_up_to}" + _escape_budget(div_search, env_search))
    else:
        msg = (f"not established: no certificate ({syn.message}) and no verified counterexample "
               f"({search.periodic} of {search.starts} starts periodic, {search.other} other, {search.converged} "
               "converged" + (f"; rejected: {search.rejected[0]}" if search.rejected else "") + ")"
               + _escape_budget(div_search, env_search))
    if status is Status.FAILS and cx.get("also_found"):
        msg += "; also found (ranked lower): " + "; ".join(cx["also_found"])
    gap = model_gap(gs, opts)
    if gap is not None:
        status, msg = Status.NOT_ESTABLISHED, f"not established: {gap}; what the map gives: {msg}"
    res = SampledResult(
        status=status, message=msg, options=opts.to_dict(), label=opts.label(), certificate=syn.certificate if certified
        else None, check=syn.check, domain=domain, roa_level=roa,
        inner_box_fraction=_inner_box(syn.certificate, roa) if certified else None, counterexample=cx, search=search,
        synthesis=syn, mode_radii=mode_radii(gs, opts), orbit_trace=trace, seconds=time.perf_counter() - t0, roa=region,
        divergence_search=div_search, envelope_search=env_search, model_gap=gap,
        interpretation=(TREATMENT, "per-mode spectral radii are information only: a switched loop with an unstable "
                        "mode may converge, one with stable modes may oscillate"))
    return res


def rank_counterexamples(gs: GainSet, pwa: Any, data: Any, orbit: Any, *,
                         escape: bool = True) -> tuple[Any, dict[str, Any] | None, None, dict[str, Any]]:
    """Choose the counterexample to show, by what it tells the user (issue 23).

    1. an orbit that attracts (monodromy radius < 1), or a neutral family that random starts lock into in
       simulation (``family.attracting``): what the loop does from a region of states;
    2. a verified divergence (an unbounded trajectory);
    3. the unstable equilibrium;
    4. a saddle orbit (verified, but nothing converges to it);
    5. an envelope violation under a load within Assumption 1.

    Returns (the orbit to show or None, the counterexample dict if not an orbit, None, extras) with extras
    ``also_found`` (the other verified kinds, one line each) and the searches run.
    """
    extras: dict[str, Any] = {"also_found": []}
    if orbit is not None and (orbit.attracting or orbit.family_attracting):
        return orbit, None, None, extras
    from ppmc_verify.sampled.divergence import divergence_counterexample
    from ppmc_verify.sampled.envelope import envelope_counterexample

    dcx = None
    if escape:
        dcx, extras["divergence_search"] = divergence_counterexample(gs, pwa, data)
    ue = _unstable_equilibrium_cx(gs, pwa, data)
    saddle = None if orbit is None else (f"periodic orbit, period {orbit.period}, not attracting (|e| <= "
                                         f"{orbit.amplitude['e']:.3g} rad)")
    if dcx is not None:
        extras["also_found"] += [x for x in ("unstable equilibrium" if ue else None, saddle) if x]
        return None, dcx, None, extras
    if ue is not None:
        extras["also_found"] += [saddle] if saddle else []
        return None, ue, None, extras
    if orbit is not None:
        return orbit, None, None, extras
    if escape:
        cx, extras["envelope_search"] = envelope_counterexample(gs, pwa, data)
        return None, cx, None, extras
    return None, None, None, extras


def escape_counterexample(gs: GainSet, pwa: Any, data: Any, *, envelope: bool = True, starts: int = 20,
                          steps: int = 600) -> tuple[dict[str, Any] | None, Any, Any]:
    """The two further counterexample kinds (:mod:`ppmc_verify.sampled.divergence`): a verified divergence from large
    initial states, else (``envelope``) a verified envelope violation under a disturbance within Assumption 1.

    Returns (counterexample dict or None, divergence search, envelope search or None).  Usable by the
    critical-rate evaluation (``envelope=False`` keeps it to the cheap divergence search).
    """
    from ppmc_verify.sampled.divergence import divergence_counterexample
    from ppmc_verify.sampled.envelope import envelope_counterexample

    cx, div = divergence_counterexample(gs, pwa, data, starts=starts, steps=steps)
    env = None
    if cx is None and envelope:
        cx, env = envelope_counterexample(gs, pwa, data)
    return cx, div, env


def _escape_budget(div: Any, env: Any) -> str:
    parts = []
    if div is not None:
        parts.append(f"divergence: {div.diverging} of {div.starts} large starts grow by 50x in {div.steps} steps, "
                     f"{div.tried} claims tried, none verified")
    if env is not None:
        parts.append(f"envelope: {env.profiles} disturbance profiles within Assumption 1, closest approach |e| = "
                     f"{env.best_e:.3g} rad = {100 * env.best_ratio:.3g}% of p_inf")
    return ("; " + "; ".join(parts)) if parts else ""


def _unstable_equilibrium_cx(gs: GainSet, pwa: Any, data: Any) -> dict[str, Any] | None:
    """The counterexample 'unstable equilibrium' (rho(Phi_0) > 1 proved exactly), replayed from a tiny error."""
    from ppmc_verify.sampled.orbits import unstable_equilibrium
    from ppmc_verify.sampled.replay import replay_scenario
    from ppmc_verify.theory.implementation import options_gainset
    from ppmc_verify.sim.simulate import simulate

    chk = unstable_equilibrium(data)
    if not chk.ok:
        return None
    e0 = 1e-6
    run = simulate(options_gainset(gs, pwa.options), replay_scenario(e0, 0.0, duration=0.5), "ppmc")
    grow = float(np.nanmax(np.abs(run.e))) / e0
    return {"kind": "unstable equilibrium", "period": 1, "cells": [pwa.cells[0].name],
            "states": [[0.0] * pwa.n], "amplitude": {"e": 0.0, "omega": 0.0, "current": 0.0},
            "inside_envelope": True, "attracting": False, "verified": True, "message": chk.message,
            "replay": {"replayed": bool(grow > 100.0), "growth": grow,
                       "note": f"from e(0) = {e0:g} rad the simulated |e| grows by {grow:.3g}x"}}


def refuted_at(gs: GainSet, pwa: Any, *, starts: int, steps: int) -> str | None:
    """The kind of a verified counterexample for this map, or None: a periodic orbit (cell sequences of period 1
    and the tails of ``starts`` simulated trajectories), a proved unstable equilibrium, a proved divergence or an
    envelope violation under a disturbance within Assumption 1 (:func:`escape_counterexample`).  The
    critical-rate bisection's refutation test; each kind is verified as in :func:`analyse_sampled`."""
    return refutation(gs, pwa, starts=starts, steps=steps)[0]


def refutation(gs: GainSet, pwa: Any, *, starts: int, steps: int,
               warm: Any = ()) -> tuple[str | None, tuple[int, ...] | None]:
    """:func:`refuted_at` with its orbit's cell sequence; ``warm`` are cell sequences of orbits verified at a nearby
    rate (the bisection's warm start): each is verified exactly at this rate first, and a verified one refutes
    without the search."""
    from ppmc_verify.sampled.exact_map import exact_data_of_sampled
    from ppmc_verify.sampled.orbits import default_starts, search_orbits, unstable_equilibrium, verify_orbit

    data = exact_data_of_sampled(pwa, gs)
    for seq in warm:
        chk = verify_orbit(data, seq)
        if chk.ok and not all(x == 0 for p in chk.points for x in p):
            return "periodic orbit", tuple(seq)
    found = search_orbits(pwa, data, default_starts(pwa, starts), steps=steps, enumerate_up_to=1).orbits
    if found:
        return "periodic orbit", tuple(found[0].cells)
    if unstable_equilibrium(data).ok:
        return "unstable equilibrium", None
    cx, _, _ = escape_counterexample(gs, pwa, data)
    return (None if cx is None else str(cx["kind"])), None


__all__ = ["SampledResult", "CriticalRate", "analyse_sampled", "rank_counterexamples", "sampled_verdict", "mode_radii", "refuted_at", "refutation",
           "escape_counterexample"]
