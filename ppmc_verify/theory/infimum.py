"""Deciding ``f(t) >= 0`` (or ``> 0``) on [0, inf) for a finite sum of exponentials, by root isolation.

The decision every "for all t >= 0" condition of the conditions stage reduces to
(interpretation 2): the infimum of ``f = sum_j c_j exp(-r_j t)`` is attained at t = 0, at a
stationary point (found by root isolation, not on a time grid) or approached as t -> inf.
A margin within rounding of zero is ``NOT_ESTABLISHED``.  A module of its own: it knows
nothing of the paper's conditions (:mod:`ppmc_verify.theory.conditions` builds them).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ppmc_verify.errors import SolverError
from ppmc_verify.status import Status
from ppmc_verify.theory.model import ExpSum

MACHINE_EPS = float(np.finfo(float).eps)
ROUNDING_FACTOR = 64.0
"""|margin| <= ROUNDING_FACTOR * eps_machine * sum_j |c_j| is 'within rounding'."""


# --------------------------------------------------------------------------- root isolation


def _sign(x: float) -> int:
    return (x > 0) - (x < 0)


def _shifted(f: ExpSum) -> ExpSum:
    """g(t) = e^{r0 t} f(t): same roots and signs as f, constant term c0, no underflow at large t."""
    r0 = f.terms[0][1]
    return ExpSum(tuple((c, r - r0) for c, r in f.terms))


def _upper_bracket(g: ExpSum, lo: float) -> float:
    """A finite T >= lo with sign g(T) = sign(c0), g = c0 + sum_{j>=1} c_j e^{-s_j t}, 0 < s_1 < ...

    |g(t) - c0| <= (sum_{j>=1} |c_j|) e^{-s_1 t} < |c0| once t > ln(sum |c_j| / |c0|) / s_1.
    """
    c0 = g.terms[0][0]
    s1 = g.terms[1][1]
    rest = sum(abs(c) for c, _ in g.terms[1:])
    # log of a difference, not of the ratio: rest/|c0| overflows for a subnormal c0
    T = max(lo, (math.log(rest) - math.log(abs(c0))) / s1) + 1.0 / s1
    for _ in range(200):
        if _sign(float(g(T))) == _sign(c0):
            return T
        T = 2.0 * T + 1.0 / s1  # rounding near the bound: move further out
    raise SolverError(f"no finite bracket for the last root of {g}")  # pragma: no cover


def exp_roots(f: ExpSum) -> tuple[float, ...]:
    """The sign-changing roots of f(t) = sum_j c_j exp(-r_j t) in (0, inf), ascending.

    Exact recursion (module docstring): closed form for two terms, otherwise the
    roots of (e^{r0 t} f)' split [0, inf) into monotone pieces, each bracketed and
    solved with Brent's method to relative precision ~1e-15.  A root where f touches
    zero without changing sign is returned when it falls exactly on a piece end.
    """
    terms = f.terms
    n = len(terms)
    if n <= 1:
        return ()
    if n == 2:
        (c0, r0), (c1, r1) = terms
        ratio = -c1 / c0
        if ratio <= 0.0:
            return ()
        t = math.log(ratio) / (r1 - r0)
        return (t,) if t > 0.0 and math.isfinite(t) else ()
    g = _shifted(f)
    c0 = g.terms[0][0]
    pieces = [0.0, *exp_roots(g.derivative())]
    out: list[float] = []
    for k, lo in enumerate(pieces):
        glo = float(g(lo))
        if glo == 0.0:
            if lo > 0.0:
                out.append(lo)
            continue
        if k + 1 < len(pieces):
            hi = pieces[k + 1]
            ghi = float(g(hi))
            if ghi == 0.0 or _sign(ghi) == _sign(glo):
                continue
        else:
            if _sign(c0) == _sign(glo):
                continue
            hi = _upper_bracket(g, lo)
        from scipy.optimize import brentq  # local: keeps `import ppmc_verify.cli` light

        out.append(float(brentq(g, lo, hi, xtol=1e-300, rtol=4.0 * MACHINE_EPS, maxiter=400)))
    return tuple(sorted(set(out)))


def stationary_points(f: ExpSum) -> tuple[float, ...]:
    """The sign-changing roots of f' in (0, inf): the candidates for interior extrema of f."""
    return exp_roots(f.derivative())


@dataclass(frozen=True, kw_only=True)
class Infimum:
    """inf_{t >= 0} f(t) and where it is attained.

    Attributes
    ----------
    value : float
        The infimum.
    t : float
        A minimiser in [0, inf), or ``math.inf`` when the infimum is the limit as
        t -> inf and is not attained at any finite t.
    attained : bool
        False exactly when ``t`` is ``inf``.
    candidates : tuple of float
        The finite points examined: 0 and every stationary point of f.
    scale : float
        sum_j |c_j|, the size of the terms (sets the rounding tolerance).
    """

    value: float
    t: float
    attained: bool
    candidates: tuple[float, ...]
    scale: float

    @property
    def tolerance(self) -> float:
        return ROUNDING_FACTOR * MACHINE_EPS * self.scale


def infimum(f: ExpSum) -> Infimum:
    """The infimum of an exponential sum over [0, inf), decided exactly (no time grid).

    The minimum of f over [0, inf] is attained at 0, at a stationary point (found by
    :func:`stationary_points`) or at infinity; when the limit is strictly below every
    finite candidate it is reported with ``t = inf, attained = False``.
    """
    scale = float(sum(abs(c) for c, _ in f.terms))
    if not f.terms or all(r == 0.0 for _, r in f.terms):
        return Infimum(value=f.limit, t=0.0, attained=True, candidates=(0.0,), scale=scale)
    cands = (0.0, *stationary_points(f))
    vals = [float(v) for v in f(np.array(cands))]
    k = int(np.argmin(vals))
    lim = f.limit
    if lim < vals[k]:
        return Infimum(value=lim, t=math.inf, attained=False, candidates=cands, scale=scale)
    return Infimum(value=vals[k], t=cands[k], attained=True, candidates=cands, scale=scale)


def raw_holds(inf: Infimum, strict: bool) -> bool:
    """The decision in exact terms: f >= 0, or f > 0 (a non-attained infimum 0 still gives f > 0)."""
    if strict:
        return inf.value > 0.0 or (inf.value == 0.0 and not inf.attained)
    return inf.value >= 0.0


def decide(f: ExpSum, *, strict: bool) -> tuple[Status, Infimum]:
    """Decide ``f(t) >= 0`` (``> 0`` if ``strict``) for all t >= 0.

    HOLDS / FAILS when the infimum is farther than the rounding tolerance from 0,
    NOT_ESTABLISHED inside it.
    """
    inf = infimum(f)
    if inf.value > inf.tolerance:
        return Status.HOLDS, inf
    if inf.value < -inf.tolerance:
        return Status.FAILS, inf
    return Status.NOT_ESTABLISHED, inf


__all__ = ["ROUNDING_FACTOR", "Infimum", "decide", "exp_roots", "infimum", "stationary_points"]
