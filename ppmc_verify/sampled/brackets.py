"""Margins of "Prescribed performance (DSP rate)" as brackets (issue 22, item 5).

Each margin is {``certified``, ``refuted``}: ``refuted`` is a parameter value at which a *verified* counterexample
exists, ``certified`` one at which the claim holds by a checked certificate: the invariant set *and* the transient
from x(0) into it (:func:`ppmc_verify.sampled.transient.transient_certificate`), found by bisection between the
gain set's own value (when the whole chain verifies there; else ``certified`` is null with the reason) and the
first value where no invariant set was found.  ``invariant_set_certified`` states how far the checked partial
proof (the robust invariant set of the asymptotic loop alone) reaches:

* ``disturbance_scale`` (delta0 and delta1 scaled together): ``refuted`` = the actuator-authority ramp's scale
  s_r, a 5-digit decimal just above s* = b_true i_max / delta0 (for s > s*, b_true i_max < s delta0), with the
  counterexample verified exactly at s_r; ``invariant_set_certified`` = the largest scale (bisection) with a
  checked invariant set;
* ``sample_rate_hz``: ``invariant_set_certified`` = the lowest rate (bisection) with a checked invariant set;
  ``refuted``: the authority counterexample is controller-independent, so it refutes every rate when it exists and
  none otherwise;
* ``delay_samples`` (tau in [0, 1]): the largest delay with a checked invariant set; ``refuted`` as for the rate.
"""

from __future__ import annotations

import dataclasses
import math
from fractions import Fraction
from typing import Any, Callable

BISECTIONS = 7
CHAIN_BISECTIONS = 5  # each step of the whole chain runs the transient propagation (seconds)


def _scaled(gs: Any, s: float) -> Any:
    d = gs.disturbance
    return gs.with_updates(**{"disturbance.delta0": d.delta0 * s, "disturbance.delta1": d.delta1 * s})


def _bisect(ok: Callable[[float], bool], good: float, bad: float, steps: int = BISECTIONS) -> tuple[float | None, float]:
    """(last good, first bad) after ``steps`` halvings; good = None if ``good`` itself fails."""
    if not ok(good):
        return None, good
    for _ in range(steps):
        mid = (good + bad) / 2
        good, bad = (mid, bad) if ok(mid) else (good, mid)
    return good, bad


def brackets(gs_run: Any, opts: Any, *, invariant_ok: bool,
             refute: Callable[..., dict[str, Any] | None]) -> dict[str, dict[str, Any]]:
    """The ``margins`` block (module docstring) for the gain set as run and its options; ``refute`` is
    :func:`ppmc_verify.sampled.performance.authority_counterexample` (passed in: that module calls this one)."""
    from ppmc_verify.checker.performance import plant_numbers
    from ppmc_verify.sampled.invariant_set import certificate_T0, invariant_certificate

    g = gs_run.normalised()
    P = plant_numbers(g)
    s_star = P["b_true"] * P["i_max"] / P["delta0"]
    e = math.floor(math.log10(float(s_star))) - 4
    s_r = Fraction(math.ceil(float(s_star) * 1.002 / 10 ** e)) * Fraction(10) ** e
    cx = refute(_scaled(gs_run, float(s_r)), t_cap=3600.0)
    refuted = float(s_r) if cx is not None and cx["check"].success else None
    T0 = certificate_T0(gs_run)

    seen: dict[tuple[str, str, str], bool] = {}  # the gain set's own point starts all three chain bisections

    def memo(kind: str, gs: Any, o: Any, fn: Callable[[], bool]) -> bool:
        key = (kind, gs.sha256(), repr(o))
        if key not in seen:
            seen[key] = fn()
        return seen[key]

    def inv(gs: Any, o: Any) -> bool:
        return memo("inv", gs, o, lambda: invariant_certificate(gs, o, T0)[0] is not None)

    def chain(gs: Any, o: Any) -> bool:
        """The whole claim: E and the transient into it, both checked exactly."""
        from ppmc_verify.sampled.transient import transient_certificate

        def run() -> bool:
            doc = invariant_certificate(gs, o, T0)[0]
            return doc is not None and transient_certificate(doc, quick=True)[0] is not None

        return memo("chain", gs, o, run)

    no_transient = "the transient from x(0) is not verified at this configuration, so no value is certified"
    own_ok = chain(gs_run, opts) if invariant_ok else False  # quick search: a bracket may start null although
    # the verdict (the full search) holds; the reason says so
    top = float(s_r) if refuted is not None else 2.0 * float(s_star)
    s_good, s_bad = _bisect(lambda s: inv(_scaled(gs_run, s), opts), 1.0 if invariant_ok else 0.05, top)
    out: dict[str, dict[str, Any]] = {}
    width = None if s_good is None or refuted is None else (refuted - s_good) / refuted
    c_good = _bisect(lambda s: chain(_scaled(gs_run, s), opts), 1.0, s_bad, steps=CHAIN_BISECTIONS)[0] \
        if own_ok and s_good is not None else None
    out["disturbance_scale"] = {
        "certified": c_good, "refuted": refuted, "invariant_set_certified": s_good,
        "invariant_set_refuted_search": s_bad, "authority_limit": float(s_star),
        "reason": ((f"the whole claim (E and the transient) is certified up to scale {c_good:.4g}" if c_good is not None
                    else no_transient) + f"; refuted at scale {float(s_r):.6g} by the verified ramp counterexample "
                   f"(b_true i_max < scale delta0 for scale > {float(s_star):.6g})"
                   + ("" if refuted is not None else ": the counterexample was NOT verified")
                   + ("" if s_good is None else f"; the robust invariant set is certified up to scale {s_good:.4g}")
                   + ("" if width is None else f"; invariant-set bracket width {100 * width:.3g} % of the refuted end"))}
    every = cx is not None and float(s_r) <= 1.0
    ref_reason = ("the authority counterexample is controller-independent: it refutes every value" if every else
                  "no verified counterexample at any value (the actuator authority holds at scale 1; the ramp bound "
                  "is independent of the rate and the delay)")
    rate = opts.rate
    r_good, r_bad = _bisect(lambda r: inv(gs_run.with_updates(**{"controller.sample_rate": r}),
                                          dataclasses.replace(opts, rate=r)), rate, rate / 20.0)
    rc = _bisect(lambda r: chain(gs_run.with_updates(**{"controller.sample_rate": r}), dataclasses.replace(opts, rate=r)),
                 rate, r_bad, steps=CHAIN_BISECTIONS)[0] if own_ok and r_good is not None else None
    out["sample_rate_hz"] = {"certified": rc, "refuted": None, "invariant_set_certified": r_good,
                             "invariant_set_refuted_search": r_bad,
                             "reason": (f"the whole claim is certified down to {rc:.5g} Hz" if rc is not None else
                                        no_transient) + f"; {ref_reason}" + (
                                 "" if r_good is None else f"; the robust invariant set is certified down to "
                                 f"{r_good:.5g} Hz (bisection, none found at {r_bad:.5g} Hz)")}
    d_good, d_bad = _bisect(lambda d: inv(gs_run, dataclasses.replace(opts, delay_samples=d)),
                            float(opts.delay_samples), 1.0, steps=5)
    dc = _bisect(lambda d: chain(gs_run, dataclasses.replace(opts, delay_samples=d)), float(opts.delay_samples), d_bad,
                 steps=CHAIN_BISECTIONS)[0] if own_ok and d_good is not None else None
    out["delay_samples"] = {"certified": dc, "refuted": None, "invariant_set_certified": d_good,
                            "invariant_set_refuted_search": d_bad,
                            "reason": (f"the whole claim is certified up to a delay of {dc:.4g} samples" if dc is not None
                                       else no_transient) + f"; {ref_reason}" + (
                                "" if d_good is None else f"; the robust invariant set is certified up to a delay of "
                                f"{d_good:.4g} samples")}
    return out


__all__ = ["brackets"]
