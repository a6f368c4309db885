"""Critical sample rates of the sampled loop (issue 12): a bracket [refuted_up_to, certified_from] by bisection.

Each evaluation is a verdict at one rate: a verified counterexample of any kind (:func:`~ppmc_verify.sampled.analysis.refuted_at`)
or a discrete-time certificate passed by the exact check; monotonicity in the rate is assumed and stated.
"""

from __future__ import annotations

import math
import time
from typing import Any, Sequence

from ppmc_verify.theory.gainset import GainSet


from ppmc_verify.sampled.analysis import CriticalRate, SampledResult, mode_radii, refuted_at


def own_rate_evaluation(res: SampledResult) -> dict[str, Any]:
    """The bisection point that :func:`analyse_sampled` already decided at its own rate (with its orbit's cells and
    its certificate's box: the warm start of the bisection)."""
    cx = res.counterexample
    out = {"rate_hz": float(res.options["rate_hz"]), "certified": res.certificate is not None and cx is None,
           "refuted": cx is not None, "refuted_by": None if cx is None else str(cx["kind"]), "seconds": res.seconds}
    if cx is not None and cx.get("kind") == "periodic orbit" and res.search is not None and res.search.orbits:
        out["orbit_cells"] = list(res.search.orbits[0].cells)
    if out["certified"] and getattr(res.synthesis, "box", None):
        out["box"] = res.synthesis.box
    return out


def with_critical_rate(gs: GainSet, opts: Any, res: SampledResult, **kw: Any) -> SampledResult:
    """``res`` (the :func:`analyse_sampled` result for ``opts``) with its critical-rate bracket; the verdict at
    its own rate counts as one evaluation of the bisection."""
    from dataclasses import replace

    cr = critical_rate(gs, opts, known=(own_rate_evaluation(res),), **kw)
    return replace(res, critical_rate=cr, seconds=res.seconds + cr.seconds)


def _evaluate_rate(gs: GainSet, opts: Any, rate: float, *, starts: int, steps: int,
                   warm: dict[str, Any] | None = None) -> dict[str, Any]:
    """One bisection point: the counterexample search first, the synthesis (feasibility only: no region-of-attraction
    phase, the bracket needs existence) only if nothing was refuted.  Both sides are believed only when verified
    (orbits exactly, certificates by the exact check inside :func:`~ppmc_verify.lmi.discrete.synthesize_sampled`).

    ``warm`` (updated in place) carries what the previous evaluations verified: the cell sequences of their orbits
    (verified exactly at this rate before any search) and the box of their certificate (tried first)."""
    from dataclasses import replace

    from ppmc_verify.lmi.discrete import synthesize_sampled
    from ppmc_verify.sampled.analysis import refutation
    from ppmc_verify.sampled.pwa import build_sampled_pwa

    warm = {} if warm is None else warm
    t0 = time.perf_counter()
    pwa = build_sampled_pwa(gs, replace(opts, rate=float(rate)))
    kind, seq = refutation(gs, pwa, starts=starts, steps=steps, warm=warm.get("orbits", ()))
    out: dict[str, Any] = {"rate_hz": float(rate), "certified": False, "refuted": kind is not None, "refuted_by": kind}
    if seq is not None:
        warm["orbits"] = (seq,) + tuple(s for s in warm.get("orbits", ()) if s != seq)[:3]
        out["orbit_cells"] = list(seq)
    if kind is None:
        syn = synthesize_sampled(pwa, gainset=gs, phase2=False, prefer_box=warm.get("box"), lazy_boxes=True)
        out["certified"] = bool(syn.success)
        if syn.success:
            warm["box"] = syn.box
            out["box"] = syn.box
        else:
            out["why_not"] = syn.message
    out["seconds"] = time.perf_counter() - t0
    return out


def _brackets(evals: Sequence[dict[str, Any]]) -> dict[str, tuple[float, float]]:
    """Under monotonicity in the rate: certified_from lies in (highest uncertified rate below the lowest certified
    one, lowest certified], refuted_up_to in [highest refuted, lowest unrefuted rate above it)."""
    out: dict[str, tuple[float, float]] = {}
    cert = [e["rate_hz"] for e in evals if e["certified"]]
    if cert:
        below = [e["rate_hz"] for e in evals if not e["certified"] and e["rate_hz"] < min(cert)]
        if below:
            out["cert"] = (max(below), min(cert))
    ref = [e["rate_hz"] for e in evals if e["refuted"]]
    if ref:
        above = [e["rate_hz"] for e in evals if not e["refuted"] and e["rate_hz"] > max(ref)]
        if above:
            out["ref"] = (max(ref), min(above))
    return out


def _gaps(evals: Sequence[dict[str, Any]]) -> list[tuple[float, float]]:
    """The intervals where the bisection can still move an end: (highest refuted, lowest rate above it where neither
    was found) and (highest such rate, lowest certified), or (highest refuted, lowest certified) when no rate in
    between is undecided.  Under the monotonicity assumption a rate between two undecided ones is undecided too
    (refuted rates are closed downwards, certified ones upwards), so it is not evaluated."""
    ref = [e["rate_hz"] for e in evals if e["refuted"]]
    cert = [e["rate_hz"] for e in evals if e["certified"]]
    if not ref or not cert:
        return []
    a, b = max(ref), min(cert)
    mid = sorted(e["rate_hz"] for e in evals if a < e["rate_hz"] < b)
    return [(a, b)] if not mid else [(a, mid[0]), (mid[-1], b)]


def critical_rate(gs: GainSet, opts: Any, *, lo: float | None = None, hi: float | None = None, evaluations: int = 24,
                  starts: int = 60, steps: int = 1500, known: Sequence[dict[str, Any]] = (),
                  resolution: float = 1.01) -> CriticalRate:
    """Bisect (log scale) for the lowest certified and the highest refuted rate between ``lo`` and ``hi`` [Hz].

    Each evaluation runs the counterexample search first and the synthesis only if nothing was
    found (:func:`_evaluate_rate`), warm-started from the earlier evaluations (their orbits' cell sequences
    verified first, their certificate's box tried first).  ``known`` are evaluations already made (e.g. at the
    gain set's own rate by :func:`analyse_sampled`): they count towards ``evaluations``.  Monotonicity in the
    rate is assumed (stated): the bracket is [refuted_up_to, certified_from]; rates in between are "not
    established".  The bisection halves, in log scale, the widest interval between consecutive evaluated rates
    from refuted_up_to to certified_from until certified_from / refuted_up_to <= ``resolution`` or every such
    interval is narrower than ``resolution`` (the ends cannot meet: rates where neither was found lie between
    them, and ``reason`` says so) or the budget is spent.
    """
    t0 = time.perf_counter()
    f0 = opts.rate
    lo = lo or f0 / 4.0
    hi = hi or f0 * 8.0
    evals: list[dict[str, Any]] = [dict(e) for e in known]
    warm: dict[str, Any] = {}
    for e in evals:
        if e.get("orbit_cells"):
            warm.setdefault("orbits", (tuple(e["orbit_cells"]),))
        if e.get("box"):
            warm.setdefault("box", e["box"])

    def ev(f: float) -> None:
        if not any(math.isclose(e["rate_hz"], f, rel_tol=1e-9) for e in evals):
            evals.append(_evaluate_rate(gs, opts, f, starts=starts, steps=steps, warm=warm))

    if not any(e["refuted"] for e in evals):
        ev(lo)
    if not any(e["certified"] for e in evals):
        ev(hi)
    while len(evals) < evaluations:
        wide = [(b / a, a, b) for a, b in _gaps(evals) if b / a > resolution]
        if not wide:
            break
        _, a, b = max(wide)
        ev(math.sqrt(a * b))
    evals.sort(key=lambda e: e["rate_hz"])
    best_cert = min((e["rate_hz"] for e in evals if e["certified"]), default=None)
    best_ref = max((e["rate_hz"] for e in evals if e["refuted"]), default=None)
    spec = {m["mode"]: m["critical_rate_hz"] for m in mode_radii(gs, opts)}
    reason = None
    if best_cert is None:
        reason = f"no certificate up to {max(e['rate_hz'] for e in evals):.4g} Hz"
    elif best_ref is None:
        reason = f"nothing refuted down to {min(e['rate_hz'] for e in evals):.4g} Hz"
    elif best_cert / best_ref > resolution:
        neither = [e for e in evals if best_ref < e["rate_hz"] < best_cert]
        if neither and all(b / a <= resolution for a, b in _gaps(evals)):
            e = neither[0]
            rates = ", ".join(f"{x['rate_hz']:.4g}" for x in neither)
            reason = (f"the ends cannot meet: at {rates} Hz neither a "
                      f"verified counterexample (periodic orbit, unstable equilibrium, divergence, envelope violation "
                      f"in the search budget: {starts} starts x {steps} steps) nor a checked certificate "
                      f"({e.get('why_not', 'none of the boxes')})")
        else:
            reason = f"evaluation budget ({evaluations}) spent at width {best_cert / best_ref:.4g}"
    return CriticalRate(certified_from=best_cert, refuted_up_to=best_ref, evaluations=tuple(evals),
                        spectral_threshold_hz=spec, seconds=time.perf_counter() - t0, resolution=resolution,
                        reason=reason)


__all__ = ["critical_rate", "own_rate_evaluation", "with_critical_rate"]
