"""The transient of "Prescribed performance (DSP rate)" (issue 22, part B): the producer's side.

The trusted checker (:mod:`ppmc_verify.checker.transient`) propagates exact zonotopes of the sampled loop from
the gain set's initial state and decides every inclusion itself; the certificate carries only the parameters
(horizon N, rounding bits B, order limit K and the reduction direction v).  This module chooses them: v is the
load's steady-state direction of the asymptotic map (numpy; any v is sound, a good one keeps the observer's
tracking of the load through the order reduction), then the checker's own propagation is run with the handover
test at every sample from T0 on, and the first N that passes is the certificate's horizon.  The full document is
believed only after :func:`ppmc_verify.checker.dispatch.check_certificate` passes.
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import numpy as np

ORDER_LIMITS = (40, 120)
ROUNDING_BITS = 64


@dataclass(frozen=True, kw_only=True)
class TransientSearch:
    """The parameters found (``params``) or why none were (``message`` names the step, time and set size)."""

    ok: bool
    message: str
    params: dict[str, Any] | None = None
    seconds: float = 0.0
    numbers: dict[str, Any] = field(default_factory=dict)
    enclosure: dict[str, Any] | None = None
    """The producer's float view of the propagated enclosure (:func:`enclosure_view`), for the report's figures
    only: the verdict rests on the checker's exact re-run, never on these floats."""


def enclosure_view(tm: Any, recs: list[dict[str, Any]], B: int, *, verified: bool) -> dict[str, Any]:
    """Per sample k: t_k, the interval hull [e_lo, e_hi] of e = x1 and the envelope -p1(t_k), p2(t_k) (floats of the
    exact zonotopes the propagation produced, at the samples; between them the checker's vertex bound applies), and
    the last set's box in (e, e') = (x1, x2)."""
    from ppmc_verify.checker.transient import hull

    t, lo, hi = [], [], []
    for r in recs:
        (a, b), = hull({"c": r["c"][:1], "G": [v[:1] for v in r["G"]]}, B)
        t.append(float(r["t"]))
        lo.append(float(a))
        hi.append(float(b))
    sides = [{k: float(v) for k, v in sd.items() if k in ("p0", "p_inf", "a")} for sd in tm.sides]
    p1 = [sides[0]["p0"] * math.exp(-sides[0]["a"] * x) + sides[0]["p_inf"] for x in t]
    p2 = [sides[1]["p0"] * math.exp(-sides[1]["a"] * x) + sides[1]["p_inf"] for x in t]
    last = recs[-1]
    box = [[float(a), float(b)] for a, b in hull({"c": last["c"][:2], "G": [v[:2] for v in last["G"]]}, B)]
    return {"t": t, "e_lo": lo, "e_hi": hi, "p1": p1, "p2": p2, "final_box": box, "verified": verified,
            "note": "the producer's float view of the enclosure at the samples (the checker re-runs it exactly)"}


def steady_direction(tm: Any) -> list[Fraction]:
    """The states' response to a constant unit load a on the linear cell (u = u0), a-entry 1 (floats, rounded)."""
    V, m = tm.V, len(tm.states)

    def mid(f: list[Any]) -> np.ndarray:
        return np.array([float((x.lo + x.hi) / 2) for x in f])

    C = np.array([mid(r) for r in tm.succ])
    u0 = mid(tm.u0)
    M = C[:, :m] + np.outer(C[:, V.index("u_sat")] + C[:, V.index("u_cmd")], u0[:m])
    ia = tm.states.index("a")
    o = [i for i in range(m) if i != ia]
    v = np.zeros(m)
    v[o] = np.linalg.solve(np.eye(len(o)) - M[np.ix_(o, o)], M[o, ia])
    v[ia] = 1.0
    return [Fraction(float(f"{x:.12g}")) if i != ia else Fraction(1) for i, x in enumerate(v)]


def _round(T: np.ndarray) -> list[list[Fraction]]:
    return [[Fraction(float(f"{x:.12g}")) for x in row] for row in T]


def _candidates(tm: Any, P: list[list[Fraction]], R: list[Fraction], quick: bool = False) -> Any:
    """(order limit, name, basis) to try: the load's direction with the axes, then E's principal axes (in
    E's scaling), each with a small and a larger order limit."""
    from ppmc_verify.checker.transient import direction_basis

    m = len(tm.states)
    ia = tm.states.index("a")
    v = steady_direction(tm)
    Pf = np.array([[float(x) for x in r] for r in P])
    Rf = np.array([float(x) for x in R])
    w, U = np.linalg.eigh(Pf)
    TE = (Rf[:, None] * U) / np.sqrt(w)[None, :]  # columns: E's semi-axes in zeta coordinates
    for K in ORDER_LIMITS[:1] if quick else ORDER_LIMITS:
        yield K, "load direction and axes", direction_basis(v, ia)
    if quick:
        return
    for K in ORDER_LIMITS:
        yield K, "principal axes of E", _round(TE)
    del m


def _may_be_in_E(c: list[int], G: list[list[int]], B: int, Pf: np.ndarray, Rf: np.ndarray) -> bool:
    """The handover test of :func:`~ppmc_verify.checker.transient.in_ellipsoid` in floats, with a 1e-6 cushion:
    False only where the exact test certainly fails (it is the exact test, run after this one, that decides; the
    exact one costs O(generators^2) rational products at every step, most of a failing search)."""
    scale = 2.0 ** -B
    ch = np.array([float(x) for x in c]) * scale / Rf
    A = float(ch @ Pf @ ch)
    if not G:
        return A <= 1 + 1e-6
    Gh = np.array([[float(x) for x in v] for v in G]) * scale / Rf[None, :]
    Q = float(np.abs(Gh @ Pf @ Gh.T).sum())
    return math.sqrt(max(A, 0.0)) + math.sqrt(max(Q, 0.0)) <= 1 + 1e-6


def find_transient(doc: dict[str, Any], *, max_factor: float = 3.0, quick: bool = False) -> TransientSearch:
    """Parameters under which the checker's propagation from x(0) stays inside the envelope and enters E (the
    ``sampled-performance`` document ``doc`` of format 1, already checked) at a sample t_N >= T0.  ``quick``: one
    candidate (order limit 40, the load direction) up to 1.5 T0, for the margins' bisections."""
    from ppmc_verify.certificate.sampled import rational_text
    from ppmc_verify.checker.period import PeriodMap
    from ppmc_verify.checker.transient import hull, in_ellipsoid, propagate

    t0 = time.perf_counter()
    blk = doc["sampled"]
    tm = PeriodMap(doc["gainset"], blk["options"])
    P = [[Fraction(x) for x in r] for r in doc["variables"]["P"]]
    R = [Fraction(x) for x in blk["half_widths"]]
    T0 = Fraction(blk["T0"])
    k0 = math.ceil(T0 / tm.h)
    if quick:
        max_factor = min(max_factor, 1.5)
    kmax = math.ceil(k0 * max_factor)
    why = ""
    Pf = np.array([[float(x) for x in r] for r in P])
    Rf = np.array([float(x) for x in R])
    for K, name, T in _candidates(tm, P, R, quick):
        worst, last = None, None
        recs: list[dict[str, Any]] = []
        for r in propagate(tm, kmax, ROUNDING_BITS, K, R, T):
            last = r
            recs.append({"t": r["t"], "c": r["c"][:2], "G": [v[:2] for v in r["G"]]})
            if "stop" in r:
                break
            if r["k"] >= k0 and _may_be_in_E(r["c"], r["G"], ROUNDING_BITS, Pf, Rf):
                ok, A, Q = in_ellipsoid(r["c"], r["G"], ROUNDING_BITS, P, R)
                if ok:
                    params = {"method": "zonotope", "horizon_steps": r["k"], "rounding_bits": ROUNDING_BITS,
                              "order_limit": K, "reduction_basis": [[rational_text(x) for x in r] for r in T],
                              "notes": f"reduction basis: {name}",
                              "t_N": rational_text(r["t"])}
                    return TransientSearch(ok=True, message=f"Z_N in E at t_N = {float(r['t']):.6g} s", params=params,
                                           seconds=time.perf_counter() - t0,
                                           numbers={"t_N": float(r["t"]), "worst_room": float(worst),
                                                    "A": float(A), "Q": float(Q), "order_limit": K,
                                                    "basis": name},
                                           enclosure=enclosure_view(tm, recs, ROUNDING_BITS, verified=True))
            if r["k"] < kmax:
                worst = r["env_margin"] if worst is None else min(worst, r["env_margin"])
        size = ", ".join(f"{s} in [{float(lo):.4g}, {float(hi):.4g}]" for s, (lo, hi) in zip(tm.states, hull(last, ROUNDING_BITS)))
        if "stop" in last:
            why = (f"the enclosure stopped at step {last['k']} (t = {float(last['t']):.6g} s, order limit {K}, {name}): "
                   f"{last['stop']}; the set there: {size}")
        else:
            why = (f"the enclosure did not enter E by t = {float(last['t']):.6g} s (order limit {K}, {name}); the set "
                   f"there: {size}")
        view = enclosure_view(tm, recs, ROUNDING_BITS, verified=False)
    return TransientSearch(ok=False, message=why, seconds=time.perf_counter() - t0, enclosure=view)


def transient_certificate(doc: dict[str, Any], *, quick: bool = False) -> tuple[dict[str, Any] | None, Any, TransientSearch]:
    """(format-2 document, checker result, search): the invariant-set document ``doc`` with the transient, believed
    only after the exact check; (None, result or None, search) otherwise."""
    from ppmc_verify.certificate.performance import INTERPRETATION_FULL
    from ppmc_verify.checker.dispatch import check_certificate

    srch = find_transient(doc, quick=quick)
    if not srch.ok:
        return None, None, srch
    full = copy.deepcopy(doc)
    full["sampled"]["format_version"] = 2
    full["sampled"]["transient"] = srch.params
    full["interpretation"] = INTERPRETATION_FULL
    res = check_certificate(full)
    if not res.success:
        return None, res, TransientSearch(ok=False, message=f"the transient candidate was refused by the exact check "
                                          f"({res.message})", seconds=srch.seconds,
                                          enclosure=None if srch.enclosure is None else {**srch.enclosure,
                                                                                          "verified": False})
    return full, res, srch


__all__ = ["TransientSearch", "find_transient", "steady_direction", "transient_certificate", "enclosure_view", "ORDER_LIMITS"]
