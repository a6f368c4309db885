"""Validated decisions of the gain conditions with ball arithmetic (python-flint ``arb``).

The pipeline's rigorous path (the checker has its own, in integers and fractions:
:mod:`ppmc_verify.checker.conditions`).  Each "for all t >= 0" condition of Theorems 1 and 2 is
``f(t) = sum_j c_j exp(-r_j t) >= 0`` (``> 0`` for (28)) with exact rational rates r_j (the gain
set's floats are exact dyadic rationals) and coefficients ``a_j + b_j (1 + m)``: a_j, b_j exact
rationals, m the smallest admissible m of Theorem 2, enclosed in a ball (P_G is the exact rational
solution of G^T P_G + P_G G = -I of (26); lambda_max(P_G) and ||E_1|| are ball square roots).

Decision (same design as the checker's, different arithmetic): the limit t -> inf is the exact
rate-0 coefficient; past a time T where the faster terms are below 2^-64 of it the tail is bounded
analytically; [0, T] is covered by branch and bound on intervals with dyadic ends: resolved when
the ball enclosure of f' over the interval excludes 0 (f monotone), when f's enclosure lies above
the best value found, or when f'' has one sign and f' changes sign at the ends (one simple
stationary point: bracketed by secant steps, its value enclosed by the mean-value form).  The
stationary points isolated never exceed the sign changes of f''s coefficients (Descartes' rule
for exponential sums).  A limit exactly 0 is decided on ``e^{r0 t} f`` (same sign, a nonzero
constant term).

"holds" needs the infimum's lower bound >= 0 (strict: f > 0 at every t), "fails" a witness t with
f(t) enclosed below 0 (strict: <= 0); otherwise the precision is raised through
:data:`PRECISIONS`, and at the last one the answer is "not established".  Resolution: margins
larger than about 2^-(W-20) times the size of the terms are decided at W bits; only a zero
attained at a finite t > 0 (a tangency) stays open.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from ppmc_verify.status import PROOF_WORDS as PROOF_WORD  # the one vocabulary (status.py)
from ppmc_verify.status import Status

__all__ = ["PRECISIONS", "Proof", "decide", "condition_terms", "m_ball", "prove_conditions", "PROOF_WORD"]

PRECISIONS = (96, 192, 384)
"""Working precisions (bits) tried in turn; the last is the documented limit."""
MAX_NODES = 4000
_TAIL_BITS = 64

# (a, b, r): coefficient a + b (1 + m), rate r -- all exact rationals
Term = tuple[Fraction, Fraction, Fraction]


def _flint():
    import flint  # local: python-flint is needed only by the rigorous path

    return flint


class _Prec:
    """Set flint's working precision for a block (flint's context is global)."""

    def __init__(self, bits: int) -> None:
        self.bits = bits

    def __enter__(self) -> None:
        fl = _flint()
        self.old = fl.ctx.prec
        fl.ctx.prec = self.bits

    def __exit__(self, *exc: object) -> None:
        _flint().ctx.prec = self.old


def _q(x: Fraction):
    fl = _flint()
    return fl.arb(fl.fmpq(x.numerator, x.denominator))


def _frac(a) -> Fraction:
    """An exact arb point (e.g. ``ball.lower()``) as a Fraction."""
    man, exp = a.man_exp()
    man, exp = int(man), int(exp)
    return Fraction(man * (1 << exp)) if exp >= 0 else Fraction(man, 1 << -exp)


@dataclass(frozen=True)
class Proof:
    """A validated decision of ``f >= 0`` (``> 0`` if strict) for all t >= 0.

    ``lo <= inf f <= hi``; the worst t lies in ``[t_lo, t_hi]`` (both None: the limit t -> inf);
    ``witness_t``: a t with f(t) <= ``witness_hi`` (< 0, or <= 0 when strict) for a refutation.
    """

    status: Status
    lo: Fraction
    hi: Fraction
    t_lo: Fraction | None
    t_hi: Fraction | None
    witness_t: Fraction | None
    witness_hi: Fraction | None
    stationary: int
    bits: int
    reason: str = ""

    @property
    def proof(self) -> str:
        return PROOF_WORD[self.status]

    @property
    def limit(self) -> bool:
        return self.t_lo is None


def _merge(terms: list[Term]) -> list[Term]:
    out: dict[Fraction, tuple[Fraction, Fraction]] = {}
    for a, b, r in terms:
        a0, b0 = out.get(Fraction(r), (Fraction(0), Fraction(0)))
        out[Fraction(r)] = (a0 + Fraction(a), b0 + Fraction(b))
    return [(a, b, r) for r, (a, b) in sorted(out.items()) if a != 0 or b != 0]


class _Fn:
    def __init__(self, coefs: list, rates: list[Fraction]) -> None:
        self.r = rates
        self.c = coefs
        self.d1 = [-_q(r) * c for c, r in zip(coefs, rates)]
        self.d2 = [_q(r * r) * c for c, r in zip(coefs, rates)]
        self.cache: dict[Fraction, list] = {}

    def exps(self, t: Fraction) -> list:
        e = self.cache.get(t)
        if e is None:
            e = [(_q(-r * t)).exp() for r in self.r]
            self.cache[t] = e
        return e

    @staticmethod
    def at(q: list, e: list):
        s = q[0] * e[0]
        for c, x in zip(q[1:], e[1:]):
            s += c * x
        return s

    @staticmethod
    def over(q: list, ea: list, eb: list):
        return _Fn.at(q, [b.union(a) for a, b in zip(ea, eb)])


def _lo(x) -> Fraction:
    return _frac(x.lower())


def _hi(x) -> Fraction:
    return _frac(x.upper())


def _refine_min(fn: _Fn, a: Fraction, b: Fraction, tbits: int):
    tol = max(b, Fraction(1)) / (1 << tbits)
    da, db = fn.at(fn.d1, fn.exps(a)), fn.at(fn.d1, fn.exps(b))
    for _ in range(200):
        w = b - a
        if w <= tol:
            break
        ma, mb = _frac(da.mid()), _frac(db.mid())
        s = a + w * (-ma) / (mb - ma) if mb != ma else (a + b) / 2
        s = Fraction(round(s * (1 << (tbits + 8))), 1 << (tbits + 8))
        if not a < s < b:
            s = (a + b) / 2
        eps = w / 256
        shrunk = False
        if a < s - eps and s + eps < b:
            dl, dr = fn.at(fn.d1, fn.exps(s - eps)), fn.at(fn.d1, fn.exps(s + eps))
            if dl < 0 and dr > 0:
                a, b, da, db = s - eps, s + eps, dl, dr
                shrunk = True
        if not shrunk:
            m = (a + b) / 2 if abs(s - (a + b) / 2) > w / 4 else s
            dm = fn.at(fn.d1, fn.exps(m))
            if dm < 0:
                a, da = m, dm
            elif dm > 0:
                b, db = m, dm
            else:
                break
    m = (a + b) / 2
    fm = fn.at(fn.c, fn.exps(m))
    slope = max(abs(_lo(da)), abs(_hi(da)), abs(_lo(db)), abs(_hi(db)))
    return _lo(fm) - slope * (b - a) / 2, _hi(fm), m, a, b


def _sign_changes(coefs: list) -> int:
    signs = []
    for c in coefs:
        if c > 0:
            signs.append(True)
        elif c < 0:
            signs.append(False)
        else:
            return len(coefs)  # a coefficient of unknown sign: no usable bound
    return sum(1 for x, y in zip(signs, signs[1:]) if x != y)


def _bnb(coefs: list, rates: list[Fraction], strict: bool, W: int) -> Proof:
    """Branch and bound for sum_j c_j e^{-r_j t} with r_0 = 0 and c_0 of known sign."""
    fn = _Fn(coefs, rates)
    c0 = coefs[0]
    c0_lo, c0_hi = _lo(c0), _hi(c0)
    R = sum((max(abs(_lo(c)), abs(_hi(c))) for c in coefs[1:]), Fraction(0))
    s1 = rates[1]
    target = min(abs(c0_lo), abs(c0_hi)) / (1 << _TAIL_BITS)
    if target == 0:
        return Proof(Status.NOT_ESTABLISHED, Fraction(0), Fraction(0), None, None, None, None, 0, W,
                     "the sign of the limit is not resolved")
    T = Fraction(math.ceil((max(math.log(float(R / target)), 0.0) / float(s1) + 1.0 / float(s1)) * 1024), 1024)
    for _ in range(64):
        tail_err = R * _hi((_q(-s1 * T)).exp())
        if tail_err <= target:
            break
        T = 2 * T + 1
    tail_lo = c0_lo - tail_err
    tail_pos = tail_lo > 0
    max_stat = _sign_changes(fn.d1[1:])
    tbits = W // 2 + 8
    f0 = fn.at(fn.c, fn.exps(Fraction(0)))
    best_hi, best_t, witness_t = _hi(f0), (Fraction(0), Fraction(0)), Fraction(0)
    finite_lo: Fraction | None = None
    stationary = 0
    stack = [(Fraction(0), T)]
    nodes = 0
    min_w = T / (1 << (W // 2))

    def lower(v: Fraction) -> None:
        nonlocal finite_lo
        if finite_lo is None or v < finite_lo:
            finite_lo = v

    def upper(v: Fraction, t: Fraction, where: tuple[Fraction, Fraction]) -> None:
        nonlocal best_hi, best_t, witness_t
        if v < best_hi:
            best_hi, best_t, witness_t = v, where, t

    while stack:
        a, b = stack.pop()
        nodes += 1
        ea, eb = fn.exps(a), fn.exps(b)
        fa, fb = fn.at(fn.c, ea), fn.at(fn.c, eb)
        upper(_hi(fa), a, (a, a))
        upper(_hi(fb), b, (b, b))
        dI = fn.over(fn.d1, ea, eb)
        if dI > 0:
            lower(_lo(fa))
            continue
        if dI < 0:
            lower(_lo(fb))
            continue
        fI = fn.over(fn.c, ea, eb)
        if _lo(fI) > best_hi:
            lower(_lo(fI))
            continue
        ddI = fn.over(fn.d2, ea, eb)
        if ddI > 0 or ddI < 0:
            da, db = fn.at(fn.d1, ea), fn.at(fn.d1, eb)
            if da > 0 and db > 0:
                lower(_lo(fa))
                continue
            if da < 0 and db < 0:
                lower(_lo(fb))
                continue
            if ddI > 0 and da < 0 and db > 0:
                stationary += 1
                lo, hi, m, ra, rb = _refine_min(fn, a, b, tbits)
                lower(max(lo, _lo(fI)))
                upper(hi, m, (ra, rb))
                continue
            if ddI < 0 and da > 0 and db < 0:
                stationary += 1
                lower(min(_lo(fa), _lo(fb)))
                continue
        if b - a <= min_w or nodes > MAX_NODES:
            m = (a + b) / 2
            fm = fn.at(fn.c, fn.exps(m))
            upper(_hi(fm), m, (m, m))
            slope = max(abs(_lo(dI)), abs(_hi(dI)))
            lower(max(_lo(fI), _lo(fm) - slope * (b - a) / 2))
            continue
        m = (a + b) / 2
        stack.append((m, b))
        stack.append((a, m))
    if stationary > max_stat:  # pragma: no cover - Descartes' rule violated: a bug, not a verdict
        raise ArithmeticError(f"{stationary} stationary points isolated, more than the bound {max_stat}")
    assert finite_lo is not None
    lo = min(finite_lo, tail_lo)
    at_limit = c0_hi <= best_hi
    hi = min(best_hi, c0_hi)
    if strict:
        holds, fails = finite_lo > 0 and tail_pos, best_hi <= 0
    else:
        holds, fails = lo >= 0, best_hi < 0
    status = Status.HOLDS if holds else Status.FAILS if fails else Status.NOT_ESTABLISHED
    t_lo, t_hi = (None, None) if at_limit else best_t
    return Proof(status, lo, hi, t_lo, t_hi, witness_t if fails else None, best_hi if fails else None,
                 stationary, W, "" if status is not Status.NOT_ESTABLISHED else "the enclosure contains 0")


def _decide_at(terms: list[Term], M, strict: bool, W: int) -> Proof:
    coefs = [_q(a) + _q(b) * M if b != 0 else _q(a) for a, b, _ in terms]
    rates = [r for _, _, r in terms]
    r0, c0 = rates[0], coefs[0]
    z = Fraction(0)
    if len(terms) == 1:
        if r0 == 0:  # a constant
            if (c0 > 0) if strict else (c0 >= 0):
                return Proof(Status.HOLDS, _lo(c0), _hi(c0), z, z, None, None, 0, W)
            if (c0 <= 0) if strict else (c0 < 0):
                return Proof(Status.FAILS, _lo(c0), _hi(c0), z, z, z, _hi(c0), 0, W)
            return Proof(Status.NOT_ESTABLISHED, _lo(c0), _hi(c0), z, z, None, None, 0, W, "constant near 0")
        if c0 > 0:  # c e^{-r t}, r > 0: positive, tending to 0
            return Proof(Status.HOLDS, z, z, None, None, None, None, 0, W)
        if c0 < 0:
            return Proof(Status.FAILS, _lo(c0), _hi(c0), z, z, z, _hi(c0), 0, W)
        return Proof(Status.NOT_ESTABLISHED, _lo(c0), _hi(c0), z, z, None, None, 0, W, "coefficient near 0")
    if r0 == 0:
        return _bnb(coefs, rates, strict, W)
    # limit exactly 0: the sign of g = e^{r0 t} f decides; g has the constant term c0
    shifted = [r - r0 for r in rates]
    g = _bnb(coefs, shifted, True, W)
    if g.status is Status.HOLDS:
        return Proof(Status.HOLDS, z, z, None, None, None, None, g.stationary, W)
    if g.status is Status.FAILS and g.witness_t is not None and g.witness_hi is not None:
        e_lo = _lo((_q(-r0 * g.witness_t)).exp())
        hi = e_lo * g.witness_hi
        if hi < 0 or (strict and hi <= 0):
            return Proof(Status.FAILS, min(g.lo, z), hi, g.t_lo, g.t_hi, g.witness_t, hi, g.stationary, W)
    if not strict:
        g2 = _bnb(coefs, shifted, False, W)
        if g2.status is Status.HOLDS:
            return Proof(Status.HOLDS, z, z, None, None, None, None, g2.stationary, W)
    return Proof(Status.NOT_ESTABLISHED, min(g.lo, z), z, None, None, None, None, g.stationary, W,
                 "the sign near the zero limit is not resolved")


def decide(terms: list[Term] | list[tuple[Any, Any]], *, strict: bool, m: tuple[Fraction, Fraction, Fraction] | None = None
           ) -> Proof:
    """Decide ``sum_j (a_j + b_j (1 + m)) e^{-r_j t} >= 0`` (``> 0`` if strict) for all t >= 0.

    ``terms``: (a, b, r) triples or (c, r) pairs of rationals.  ``m``: the data of m (see
    :func:`m_ball`: the exact P_G entries' trace half, discriminant and ||E_1||^2), recomputed as a
    ball at each precision; None when no term has b != 0.
    """
    tt = [(Fraction(x[0]), Fraction(0), Fraction(x[1])) if len(x) == 2 else tuple(Fraction(v) for v in x) for x in terms]
    t = _merge(tt)  # type: ignore[arg-type]
    if not t:
        z = Fraction(0)
        return Proof(Status.FAILS if strict else Status.HOLDS, z, z, z, z, z if strict else None, z if strict else None, 0, 0)
    p = None
    for W in PRECISIONS:
        with _Prec(W):
            M = None if m is None else 1 + m_ball(*m)
            p = _decide_at(t, M, strict, W)
        if p.status is not Status.NOT_ESTABLISHED:
            return p
    assert p is not None
    return p


# ---------------------------------------------------------------- the gain conditions
def m_data(l1: float, l2: float, k1: float, k2: float) -> tuple[Fraction, Fraction, Fraction]:
    """(tr/2, disc, ||E_1||^2) of the exact P_G: lambda_max = tr/2 + sqrt(disc), m = 4 lambda_max ||E_1||."""
    L1, L2, K1, K2 = (Fraction(x) for x in (l1, l2, k1, k2))
    a, b = L1 * L2, L1 + L2
    p12, p22 = 1 / (2 * a), (1 + a) / (2 * a * b)
    p11 = (1 + a) / (2 * b) + b / (2 * a)
    return (p11 + p22) / 2, ((p11 - p22) / 2) ** 2 + p12**2, (a - K1) ** 2 + (b - K2) ** 2


def m_ball(half_trace: Fraction, disc: Fraction, e2: Fraction):
    """m = 4 (tr/2 + sqrt(disc)) sqrt(||E_1||^2) as an arb ball at the current precision."""
    return 4 * (_q(half_trace) + _q(disc).sqrt()) * _q(e2).sqrt()


def m_enclosure(model: Any, bits: int = 128) -> tuple[Fraction, Fraction]:
    """[lo, hi] of the smallest admissible m of Theorem 2 (exact P_G, ball square roots)."""
    with _Prec(bits):
        b = m_ball(*m_data(model.l1, model.l2, model.k1, model.k2))
        return _lo(b), _hi(b)


def condition_terms(model: Any, key: str) -> tuple[list[Term], bool]:
    """The exponential sum of condition ``key`` (17_1, 17_2, sigma, 28_1, 28_2) of a model, exactly; strict?"""
    F = Fraction
    k1, k2, l1, l2, L = (F(getattr(model, k)) for k in ("k1", "k2", "l1", "l2", "L"))
    d0, d1 = F(model.delta0), F(model.delta1)
    eps = [(d0 - d1 / L, L), (d1 / L, F(0))]  # (11)

    def lhs(i: int, g1: Fraction, g2: Fraction) -> list[tuple[Fraction, Fraction]]:
        p = model.performance(i)
        p0, pinf, a = F(p.p0), F(p.p_inf), F(p.a)
        return [(p0 * (g1 - g2 * a + a * a), a), (g1 * pinf, F(0))]  # g1 p + g2 p' + p'' of (7)

    if key in ("17_1", "17_2"):
        return [(c, F(0), r) for c, r in lhs(int(key[-1]), l1 * l2, l1 + l2)] + [(-c, F(0), r) for c, r in eps], False
    if key == "sigma":
        s = lhs(1, l1 * l2, l1 + l2) + lhs(2, l1 * l2, l1 + l2)
        return [(c, F(0), r) for c, r in s] + [(-2 * c, F(0), r) for c, r in eps], False
    i = int(key[-1])
    return [(c, F(0), r) for c, r in lhs(i, k1, k2)] + [(F(0), -c, r) for c, r in eps], True


KEYS = ("17_1", "17_2", "sigma", "28_1", "28_2")


def prove_condition(model: Any, key: str) -> Proof:
    """The validated decision of one condition of a model (see :func:`condition_terms`)."""
    terms, strict = condition_terms(model, key)
    m = m_data(model.l1, model.l2, model.k1, model.k2) if key.startswith("28") else None
    return decide(terms, strict=strict, m=m)


def prove_conditions(model: Any) -> dict[str, Proof]:
    """Validated decisions of (17) i = 1, 2, sigma-sum and (28) i = 1, 2 for a model."""
    return {k: prove_condition(model, k) for k in KEYS}


def dec(q: Fraction | None, direction: str = "near", digits: int = 17) -> str | None:
    """A decimal string of q rounded down / up / to nearest (so an enclosure stays an enclosure)."""
    if q is None:
        return None
    if q == 0:
        return "0"
    e = len(str(abs(q.numerator))) - len(str(q.denominator))
    shift = digits - e
    scaled = q * Fraction(10) ** shift
    n = math.floor(scaled) if direction == "down" else math.ceil(scaled) if direction == "up" else round(scaled)
    if n == 0:
        return "0"
    s = str(abs(n))
    exp10 = -shift + len(s) - 1
    tail = s[1:].rstrip("0")
    return f"{'-' if n < 0 else ''}{s[0]}{'.' + tail if tail else ''}e{exp10:+d}"
