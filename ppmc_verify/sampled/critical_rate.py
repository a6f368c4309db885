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
    """The bisection point that :func:`analyse_sampled` already decided at its own rate."""
    return {"rate_hz": float(res.options["rate_hz"]), "certified": res.certificate is not None and
            res.counterexample is None, "refuted": res.counterexample is not None,
            "refuted_by": None if res.counterexample is None else str(res.counterexample["kind"]), "seconds": res.seconds}


def with_critical_rate(gs: GainSet, opts: Any, res: SampledResult, **kw: Any) -> SampledResult:
    """``res`` (the :func:`analyse_sampled` result for ``opts``) with its critical-rate bracket; the verdict at
    its own rate counts as one evaluation of the bisection."""
    from dataclasses import replace

    cr = critical_rate(gs, opts, known=(own_rate_evaluation(res),), **kw)
    return replace(res, critical_rate=cr, seconds=res.seconds + cr.seconds)


def _evaluate_rate(gs: GainSet, opts: Any, rate: float, *, starts: int, steps: int) -> dict[str, Any]:
    """One bisection point: the counterexample search first, the synthesis (feasibility only: no region-of-attraction
    phase, the bracket needs existence) only if nothing was refuted.  Both sides are believed only when verified
    (orbits exactly, certificates by the exact check inside :func:`~ppmc_verify.lmi.discrete.synthesize_sampled`)."""
    from dataclasses import replace

    from ppmc_verify.lmi.discrete import synthesize_sampled
    from ppmc_verify.sampled.pwa import build_sampled_pwa

    t0 = time.perf_counter()
    pwa = build_sampled_pwa(gs, replace(opts, rate=float(rate)))
    kind = refuted_at(gs, pwa, starts=starts, steps=steps)
    certified = False if kind else synthesize_sampled(pwa, gainset=gs, phase2=False).success
    return {"rate_hz": float(rate), "certified": bool(certified), "refuted": kind is not None, "refuted_by": kind,
            "seconds": time.perf_counter() - t0}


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


def critical_rate(gs: GainSet, opts: Any, *, lo: float | None = None, hi: float | None = None, evaluations: int = 8,
                  starts: int = 60, steps: int = 1500, known: Sequence[dict[str, Any]] = (),
                  resolution: float = 1.05) -> CriticalRate:
    """Bisect (log scale) for the lowest certified and the highest refuted rate between ``lo`` and ``hi`` [Hz].

    Each evaluation runs the counterexample search first and the synthesis only if nothing was
    found (:func:`_evaluate_rate`).  ``known`` are evaluations already made (e.g. at the gain set's own
    rate by :func:`analyse_sampled`): they narrow the brackets and count towards ``evaluations``.
    Monotonicity in the rate is assumed (stated): the bracket is [refuted_up_to, certified_from]; rates in
    between are "not established".  The bisection halves, in log scale, the wider of the two brackets until
    both are narrower than ``resolution`` or the budget is spent.
    """
    t0 = time.perf_counter()
    f0 = opts.rate
    lo = lo or f0 / 4.0
    hi = hi or f0 * 8.0
    evals: list[dict[str, Any]] = [dict(e) for e in known]

    def ev(f: float) -> None:
        if not any(math.isclose(e["rate_hz"], f, rel_tol=1e-9) for e in evals):
            evals.append(_evaluate_rate(gs, opts, f, starts=starts, steps=steps))

    ev(lo)
    ev(hi)
    while len(evals) < evaluations:
        wide = [(b / a, a, b) for a, b in _brackets(evals).values() if b / a > resolution]
        if not wide:
            break
        _, a, b = max(wide)
        ev(math.sqrt(a * b))
    evals.sort(key=lambda e: e["rate_hz"])
    best_cert = min((e["rate_hz"] for e in evals if e["certified"]), default=None)
    best_ref = max((e["rate_hz"] for e in evals if e["refuted"]), default=None)
    spec = {m["mode"]: m["critical_rate_hz"] for m in mode_radii(gs, opts)}
    return CriticalRate(certified_from=best_cert, refuted_up_to=best_ref, evaluations=tuple(evals),
                        spectral_threshold_hz=spec, seconds=time.perf_counter() - t0)


__all__ = ["critical_rate", "own_rate_evaluation", "with_critical_rate"]
