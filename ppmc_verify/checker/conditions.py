"""The checker's own decision of the gain conditions of Theorems 1 and 2 (standard library only).

Trust base: Python's integers and :mod:`fractions`, this file, :mod:`ppmc_verify.errors` and
:mod:`ppmc_verify.status`.  Nothing is read from a stored verdict: every condition is rebuilt
from the gain-set numbers (JSON numbers are binary floats, hence exact dyadic rationals).

Conditions (the paper's equation numbers):

* (17) for i = 1, 2: ``l1 l2 p_i + (l1 + l2) p_i' + p_i'' - eps >= 0`` for all t >= 0
  (sigma_i(t) >= 0 of (25); p_i of (7), eps of (11));
* sigma-sum: ``sigma_1 + sigma_2 >= 0`` (the exact feasibility condition of the QP (21));
* x(0) in C-bar: h1(0), h2(0) of (12) and phi1(0), psi1(0) of (13) > 0 -- exact rationals,
  with theta_d(0) = A and theta_d'(0) = 0 exactly for theta_d = A cos(w t);
* (28) for i = 1, 2: ``k1 p_i + k2 p_i' + p_i'' > (1 + m) eps`` with the smallest admissible
  ``m = 4 lambda_max(P_G) ||E_1||``; P_G is the exact rational solution of
  ``G^T P_G + P_G G = -I`` (G of (26)); lambda_max and ||E_1|| are square roots, enclosed by
  integer square roots; (28) is decreasing in m (eps > 0), so "holds" is proved with the upper
  end of m, "fails" with the lower end.

Deciding ``f(t) = sum_j c_j exp(-r_j t) >= 0`` (or ``> 0``) on [0, inf) rigorously
(:func:`decide`): the limit t -> inf is exact (the rate-0 coefficient); beyond a time T chosen
so that ``sum_{j>=1} |c_j| e^{-s_1 T} <= 2^-64 |c_0|`` (after factoring out the slowest
exponential) the tail is bounded analytically; [0, T] is covered by branch and bound on
intervals whose endpoints are dyadic rationals: an interval is resolved when an interval
enclosure of f' excludes 0 (f monotone: its minimum is an endpoint value), when the enclosure
of f lies above the best value found (it cannot hold the minimum), or when f'' has one sign
and f' changes sign at the ends (exactly one simple stationary point, refined by bracketing
secant steps; the value there is enclosed by the mean-value form with the monotone f' bounded
by its end values).  The number of stationary points so isolated never exceeds the sign
changes of the coefficients of f' (Descartes' rule for exponential sums, Polya-Szego), which
is checked.  Every exponential is enclosed by a Taylor sum with remainder after reduction
by ln 2 (itself enclosed by its series), in integers with W fraction bits.

The result carries an enclosure [lo, hi] of inf f and of the worst t; "holds" needs lo >= 0
(strict: f > 0 at every t: the finite part's lower bound > 0 and the tail positive), "fails"
needs a witness t with f(t) enclosed below 0 (strict: <= 0).  Otherwise the precision is
raised (:data:`PRECISIONS`); at the last precision the row is "not established".
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.status import PROOF_WORDS, Status
from ppmc_verify.status import combine as _combine  # "all must hold": the one rule (ppmc_verify/status.py)

PRECISIONS = (96, 192, 384)
"""Working bits tried in turn; the documented limit is the last.  Resolution: a condition whose
infimum is farther than about 2^-(W-20) times the size of its terms from 0 is decided at W bits;
only an infimum that is exactly 0 at a finite t > 0 (a tangency) stays 'not established'."""
MAX_NODES = 4000
"""Most intervals of the branch and bound per decision (a bound on the work per condition)."""
_TAIL_BITS = 64
_UNDERFLOW = Fraction(-20000)  # e^x < 2^-28853 below this: enclosed by [0, 2^-28000]
_TINY = Fraction(1, 1 << 28000)

Terms = list[tuple[Fraction, Fraction]]  # (coefficient c_j, rate r_j >= 0)


# ---------------------------------------------------------------- exponentials, enclosed
_LN2: dict[int, tuple[int, int]] = {}


def _ln2(W: int) -> tuple[int, int]:
    """Integers lo <= ln 2 * 2^W <= hi from ln 2 = sum_{k>=1} 1 / (k 2^k) (each term floored; tail < 1 ulp)."""
    if W not in _LN2:
        G = 16
        S = W + G
        n = S + 4
        s = sum((1 << (S - k)) // k for k in range(1, n + 1) if S - k >= 0)
        # each floor loses < 1, the tail sum_{k>n} 2^(S-k)/k < 2^(S-n) < 1
        _LN2[W] = (s >> G, ((s + n + 2) >> G) + 1)
    return _LN2[W]


def _exp_fixed(Z: int, W: int) -> tuple[int, int]:
    """lo, hi with lo <= e^z 2^W <= hi for z = Z / 2^W, |z| <= 1/2 (Taylor sum, every rounding counted)."""
    G = 16
    S = W + G
    Zs = Z << G
    one = 1 << S
    term, total, n = one, one, 1
    while True:
        term = (term * Zs) >> S
        term = term // n if term >= 0 else -((-term) // n)
        if term == 0:
            break
        total += term
        n += 1
    # E_n = (E_{n-1} z + d1) / n + d2 with |d1|, |d2| < 1 and |z| <= 1/2 gives |E_n| < 3 ulp per
    # term; after the first vanishing computed term the exact tail is < 2 * 3 ulp: 3 n + 8 covers it
    err = 3 * n + 8
    return (total - err) >> G, ((total + err) >> G) + 1


def _exp_int(x: Fraction, W: int) -> tuple[int, int]:
    """Integers lo <= e^x 2^W <= hi for a rational x <= 0 (absolute width a few units)."""
    if x == 0:
        return 1 << W, 1 << W
    if x > 0:
        raise ValueError("exp bounds: x must be <= 0")
    if x < -(W + 2) * _LN2_LOW:  # e^x < 2^-(W+2)
        return 0, 1
    k = -round(float(x) / math.log(2.0))  # any integer k >= 0 works; this one makes |y| small
    k = max(k, 0)
    L2lo, L2hi = _ln2(W)
    X = (x.numerator << W) // x.denominator  # floor(x 2^W)
    # y = x + k ln2 lies in [Y, Yhi] / 2^W; e^x = 2^-k e^y
    Y, Yhi = X + k * L2lo, X + 1 + k * L2hi
    if abs(Yhi) > (1 << (W - 1)) or abs(Y) > (1 << (W - 1)):  # pragma: no cover - |y| <= ln2/2 + rounding
        raise ArithmeticError("exp bounds: argument reduction failed")
    lo, hi0 = _exp_fixed(Y, W)
    # e^{y'} <= e^{y} (1 + 2 (y' - y)) for 0 <= y' - y <= 1/2 (the width of the reduced argument)
    hi = hi0 + ((hi0 * 2 * (Yhi - Y)) >> W) + 1
    return max(lo, 0) >> k, -((-hi) >> k)


_LN2_LOW = Fraction(693147, 1000000)  # < ln 2


def exp_bounds(x: Fraction, W: int) -> tuple[Fraction, Fraction]:
    """Rational bounds lo <= e^x <= hi for a rational x <= 0 (absolute width about 2^-(W-2))."""
    lo, hi = _exp_int(Fraction(x), W)
    return Fraction(lo, 1 << W), Fraction(hi, 1 << W)


# ---------------------------------------------------------------- enclosures of sums, in integers
IntIv = tuple[int, int]


def _scaled(q: Fraction, shift: int) -> IntIv:
    """[floor, ceil] of q 2^shift."""
    n, d = q.numerator, q.denominator
    if shift >= 0:
        n <<= shift
    else:
        d <<= -shift
    lo = n // d
    return lo, lo if lo * d == n else lo + 1


class _Lin:
    """sum_j q_j e^{-r_j t} with each q_j held as an integer interval at scale 2^-(W + shift)."""

    def __init__(self, q: list[Fraction], W: int) -> None:
        top = max((abs(x) for x in q), default=Fraction(1)) or Fraction(1)
        e = top.numerator.bit_length() - top.denominator.bit_length()
        self.shift = W - e  # q_j 2^shift has about W bits
        self.q = [_scaled(x, self.shift) for x in q]
        self.den = 1 << (W + self.shift)  # value = integer / den

    def at(self, e: list[IntIv]) -> IntIv:
        """[lo, hi] (integers over ``den``) of the sum for e_j in [e_j.lo, e_j.hi], 0 <= lo <= hi."""
        lo = hi = 0
        for (ql, qh), (el, eh) in zip(self.q, e):
            lo += ql * (el if ql >= 0 else eh)
            hi += qh * (eh if qh >= 0 else el)
        return lo, hi

    def over(self, ea: list[IntIv], eb: list[IntIv]) -> IntIv:
        """Over t in [a, b]: e_j(t) in [e_j(b).lo, e_j(a).hi] (decreasing in t)."""
        return self.at([(b[0], a[1]) for a, b in zip(ea, eb)])

    def frac(self, v: int) -> Fraction:
        return Fraction(v, self.den)


class _Fn:
    """f, f', f'' at dyadic points, with cached exponential enclosures."""

    def __init__(self, terms: Terms, W: int) -> None:
        self.W = W
        self.r = [r for _, r in terms]
        self.f = _Lin([c for c, _ in terms], W)
        self.d1 = _Lin([-r * c for c, r in terms], W)
        self.d2 = _Lin([r * r * c for c, r in terms], W)
        self.cache: dict[Fraction, list[IntIv]] = {}

    def exps(self, t: Fraction) -> list[IntIv]:
        e = self.cache.get(t)
        if e is None:
            e = [_exp_int(-r * t, self.W) for r in self.r]
            self.cache[t] = e
        return e


def normalise(terms: Any) -> Terms:
    """Merge equal rates, drop zero coefficients, sort by rate (rates >= 0)."""
    merged: dict[Fraction, Fraction] = {}
    for c, r in terms:
        c, r = Fraction(c), Fraction(r)
        if r < 0:
            raise ValueError(f"rate {r} < 0")
        merged[r] = merged.get(r, Fraction(0)) + c
    return [(c, r) for r, c in sorted(merged.items()) if c != 0]


def sign_changes(values: list[Fraction]) -> int:
    """Sign changes of a sequence (zeros skipped): Descartes' bound on the real roots of sum_j v_j e^{-r_j t}."""
    s = [v > 0 for v in values if v != 0]
    return sum(1 for a, b in zip(s, s[1:]) if a != b)


@dataclass(frozen=True)
class Decision:
    """A rigorous decision of ``f >= 0`` (or ``> 0``) on [0, inf).

    ``lo <= inf f <= hi``; ``t_lo <= worst t <= t_hi`` (both ``None`` for the limit t -> inf,
    then ``limit`` is True); ``witness_t`` a t with f(t) <= ``witness_value_hi`` (< 0 or <= 0 for a
    refutation); ``stationary`` the number of stationary points isolated; ``bits`` the precision.
    """

    status: Status
    lo: Fraction
    hi: Fraction
    t_lo: Fraction | None
    t_hi: Fraction | None
    limit: bool
    witness_t: Fraction | None
    witness_value_hi: Fraction | None
    stationary: int
    bits: int
    reason: str = ""


def _dyadic(x: Fraction, lo: Fraction, hi: Fraction, bits: int) -> Fraction:
    """A dyadic rational near x strictly inside (lo, hi) (the midpoint if rounding leaves the interval)."""
    y = Fraction(round(x * (1 << bits)), 1 << bits)
    return y if lo < y < hi else (lo + hi) / 2


def _refine_min(fn: _Fn, a: Fraction, b: Fraction, tbits: int) -> tuple[Fraction, int, Fraction, Fraction, Fraction]:
    """[a, b] holds one simple minimum of f (f' < 0 at a, > 0 at b, f'' > 0): shrink it.

    Returns (lo, hi, m, a, b): lo (a Fraction) bounds f on [a, b] below by the mean-value form with
    |f'| <= max(|f'(a)|, |f'(b)|) (f' is monotone there); hi (an integer of fn.f) is the value at m.
    """
    tol = max(b, Fraction(1)) / (1 << tbits)
    da, db = fn.d1.at(fn.exps(a)), fn.d1.at(fn.exps(b))
    for _ in range(200):
        w = b - a
        if w <= tol:
            break
        ma, mb = da[0] + da[1], db[0] + db[1]
        s = a + w * Fraction(-ma, mb - ma) if mb != ma else (a + b) / 2
        s = _dyadic(s, a, b, tbits + 8)
        eps = w / 256
        shrunk = False
        if a < s - eps and s + eps < b:
            dl, dr = fn.d1.at(fn.exps(s - eps)), fn.d1.at(fn.exps(s + eps))
            if dl[1] < 0 < dr[0]:
                a, b, da, db = s - eps, s + eps, dl, dr
                shrunk = True
        if not shrunk:
            m = (a + b) / 2 if abs(s - (a + b) / 2) > w / 4 else s
            dm = fn.d1.at(fn.exps(m))
            if dm[1] < 0:
                a, da = m, dm
            elif dm[0] > 0:
                b, db = m, dm
            else:
                break  # f'(m) not separated from 0 at this precision: [a, b] is as good as it gets
    m = (a + b) / 2
    fm = fn.f.at(fn.exps(m))
    slope = fn.d1.frac(max(abs(da[0]), abs(da[1]), abs(db[0]), abs(db[1])))
    return fn.f.frac(fm[0]) - slope * (b - a) / 2, fm[1], m, a, b


def _tail_time(terms: Terms, W: int, bits: int) -> tuple[Fraction, Fraction]:
    """T > 0 with R e^{-s1 T} <= 2^-bits |c0| (R = sum_{j>=1} |c_j|, s1 = r_1 - r_0), and R e^{-s1 T} (upper)."""
    c0, r0 = terms[0]
    s1 = terms[1][1] - r0
    R = sum((abs(c) for c, _ in terms[1:]), Fraction(0))
    target = abs(c0) / (1 << bits)

    def flog(q: Fraction) -> float:
        return math.log(q.numerator) - math.log(q.denominator)

    guess = max((flog(R) - flog(target)) / float(s1), 0.0) + 1.0 / float(s1)
    T = Fraction(math.ceil(guess * 1024), 1024)
    Wt = W + bits + max(0, (R.numerator.bit_length() - R.denominator.bit_length()) - (
        abs(c0).numerator.bit_length() - abs(c0).denominator.bit_length()))
    for _ in range(64):
        bound = R * Fraction(_exp_int(-s1 * T, Wt)[1], 1 << Wt)
        if bound <= target:
            return T, bound
        T = 2 * T + 1
    raise ArithmeticError("no tail time found")  # pragma: no cover


def _bnb(terms: Terms, strict: bool, W: int) -> Decision:
    """Branch and bound for g with a nonzero constant term c0 (rate 0): see the module docstring."""
    c0 = terms[0][0]
    fn = _Fn(terms, W)
    F = fn.f
    T, tail_err = _tail_time(terms, W, _TAIL_BITS)
    tail_lo = c0 - tail_err
    tail_pos = tail_lo > 0
    max_stat = sign_changes([-r * c for c, r in terms])  # Descartes / Polya-Szego on f'
    tbits = W // 2 + 8
    f0 = F.at(fn.exps(Fraction(0)))
    best_hi, best_t, witness_t = f0[1], (Fraction(0), Fraction(0)), Fraction(0)
    finite_lo: Fraction | None = None
    stationary = 0
    stack = [(Fraction(0), T)]
    nodes = 0
    min_w = T / (1 << (W // 2))

    def lower(v: Fraction) -> None:
        nonlocal finite_lo
        if finite_lo is None or v < finite_lo:
            finite_lo = v

    def upper(v: int, t: Fraction, where: tuple[Fraction, Fraction]) -> None:
        nonlocal best_hi, best_t, witness_t
        if v < best_hi:
            best_hi, best_t, witness_t = v, where, t

    while stack:
        a, b = stack.pop()
        nodes += 1
        ea, eb = fn.exps(a), fn.exps(b)
        fa, fb = F.at(ea), F.at(eb)
        upper(fa[1], a, (a, a))
        upper(fb[1], b, (b, b))
        dI = fn.d1.over(ea, eb)
        if dI[0] > 0:
            lower(F.frac(fa[0]))
            continue
        if dI[1] < 0:
            lower(F.frac(fb[0]))
            continue
        fI = F.over(ea, eb)
        if fI[0] > best_hi:
            lower(F.frac(fI[0]))
            continue
        ddI = fn.d2.over(ea, eb)
        if ddI[0] > 0 or ddI[1] < 0:  # f' strictly monotone on [a, b]
            da, db = fn.d1.at(ea), fn.d1.at(eb)
            if da[0] > 0 and db[0] > 0:
                lower(F.frac(fa[0]))
                continue
            if da[1] < 0 and db[1] < 0:
                lower(F.frac(fb[0]))
                continue
            if ddI[0] > 0 and da[1] < 0 < db[0]:  # one simple minimum inside
                stationary += 1
                lo, hi, m, ra, rb = _refine_min(fn, a, b, tbits)
                lower(max(lo, F.frac(fI[0])))
                upper(hi, m, (ra, rb))
                continue
            if ddI[1] < 0 and da[0] > 0 > db[1]:  # one simple maximum inside: the minimum is at an end
                stationary += 1
                lower(F.frac(min(fa[0], fb[0])))
                continue
        if b - a <= min_w or nodes > MAX_NODES:
            # give up refining here: the mean-value form is a (loose) rigorous lower bound
            m = (a + b) / 2
            fm = F.at(fn.exps(m))
            upper(fm[1], m, (m, m))
            slope = fn.d1.frac(max(abs(dI[0]), abs(dI[1])))
            lower(max(F.frac(fI[0]), F.frac(fm[0]) - slope * (b - a) / 2))
            continue
        m = (a + b) / 2
        stack.append((m, b))
        stack.append((a, m))
    if stationary > max_stat:  # pragma: no cover - would contradict Descartes' rule: a bug, not a verdict
        raise ArithmeticError(f"{stationary} stationary points isolated, more than the bound {max_stat}")
    assert finite_lo is not None
    hi_f = F.frac(best_hi)
    lo = min(finite_lo, tail_lo)
    at_limit = c0 <= hi_f
    hi = min(hi_f, c0)
    if strict:
        holds, fails = finite_lo > 0 and tail_pos, hi_f <= 0
    else:
        holds, fails = lo >= 0, hi_f < 0
    status = Status.HOLDS if holds else Status.FAILS if fails else Status.NOT_ESTABLISHED
    t_lo, t_hi = (None, None) if at_limit else best_t
    return Decision(status, lo, hi, t_lo, t_hi, at_limit, witness_t if fails else None, hi_f if fails else None,
                    stationary, W, "" if status is not Status.NOT_ESTABLISHED else "the enclosure contains 0")


def _decide_at(terms: Terms, strict: bool, W: int) -> Decision:
    c0, r0 = terms[0]
    if len(terms) == 1 and r0 == 0:  # a constant
        ok = c0 > 0 if strict else c0 >= 0
        st = Status.HOLDS if ok else Status.FAILS
        return Decision(st, c0, c0, Fraction(0), Fraction(0), False, None if ok else Fraction(0),
                        None if ok else c0, 0, W)
    if len(terms) == 1:  # c e^{-r t}, r > 0: monotone towards 0
        if c0 > 0:
            return Decision(Status.HOLDS, Fraction(0), Fraction(0), None, None, True, None, None, 0, W)
        return Decision(Status.FAILS, c0, c0, Fraction(0), Fraction(0), False, Fraction(0), c0, 0, W)
    if r0 == 0:
        return _bnb(terms, strict, W)
    # the limit is exactly 0: decide the sign of g = e^{r0 t} f (same sign, constant term c0)
    g = _bnb([(c, r - r0) for c, r in terms], True, W)
    if g.status is Status.HOLDS:  # f > 0 at every t, inf f = 0 (the limit, not attained)
        return Decision(Status.HOLDS, Fraction(0), Fraction(0), None, None, True, None, None, g.stationary, W)
    if g.status is Status.FAILS and g.witness_t is not None and g.witness_value_hi is not None and (
            g.witness_value_hi < 0 or strict):
        # f(t_w) = e^{-r0 t_w} g(t_w) <= e_lo g_hi (g_hi <= 0); inf f >= min(inf g, 0) as 0 < e^{-r0 t} <= 1
        e_lo = exp_bounds(-r0 * g.witness_t, W)[0]
        hi = e_lo * g.witness_value_hi
        if hi < 0 or (strict and hi <= 0):
            return Decision(Status.FAILS, min(g.lo, Fraction(0)), hi, g.t_lo, g.t_hi, False, g.witness_t, hi,
                            g.stationary, W)
    if not strict:
        # g >= 0 may still hold with a zero of g (inf f = 0 attained): decide g >= 0 itself
        g2 = _bnb([(c, r - r0) for c, r in terms], False, W)
        if g2.status is Status.HOLDS:
            return Decision(Status.HOLDS, Fraction(0), Fraction(0), None, None, True, None, None, g2.stationary, W)
    return Decision(Status.NOT_ESTABLISHED, min(g.lo, Fraction(0)), Fraction(0), None, None, True, None, None,
                    g.stationary, W, "the sign of f near its zero limit is not resolved")


def decide(terms: Any, *, strict: bool) -> Decision:
    """Decide ``sum_j c_j e^{-r_j t} >= 0`` (``> 0`` if strict) for every t >= 0, rigorously.

    ``terms``: pairs (c_j, r_j) of rationals (anything :class:`~fractions.Fraction` accepts), r_j >= 0.
    The precision is raised through :data:`PRECISIONS` until the decision is made.
    """
    t = normalise(terms)
    if not t:  # f = 0
        st = Status.FAILS if strict else Status.HOLDS
        z = Fraction(0)
        return Decision(st, z, z, z, z, False, z if strict else None, z if strict else None, 0, 0)
    d = None
    for W in PRECISIONS:
        d = _decide_at(t, strict, W)
        if d.status is not Status.NOT_ESTABLISHED:
            return d
    assert d is not None
    return d


# ---------------------------------------------------------------- the gain set's conditions
def isqrt_bounds(q: Fraction, bits: int = 200) -> tuple[Fraction, Fraction]:
    """lo <= sqrt(q) <= hi, rational, q >= 0 (integer square root of q's numerator times denominator)."""
    if q < 0:
        raise ValueError("sqrt of a negative number")
    n = q.numerator * q.denominator * (1 << (2 * bits))
    s = math.isqrt(n)
    den = q.denominator << bits
    return Fraction(s, den), Fraction(s if s * s == n else s + 1, den)


def _num(data: Any, path: str) -> Fraction:
    node = data
    for key in path.split("."):
        if not isinstance(node, dict) or key not in node:
            raise CertificateFormatError(f"gainset.{path}: missing")
        node = node[key]
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise CertificateFormatError(f"gainset.{path} = {str(node)[:40]!r}: must be a number")
    if isinstance(node, float) and not math.isfinite(node):
        raise CertificateFormatError(f"gainset.{path} = {node!r}: must be finite")
    return Fraction(node)


@dataclass(frozen=True)
class GainData:
    """The exact numbers of a gain set that Theorems 1 and 2 use."""

    k1: Fraction
    k2: Fraction
    l1: Fraction
    l2: Fraction
    L: Fraction
    delta0: Fraction
    delta1: Fraction
    perf: tuple[tuple[Fraction, Fraction, Fraction], tuple[Fraction, Fraction, Fraction]]  # (p0, p_inf, a)
    x0: tuple[Fraction, Fraction]


def gain_data(gainset: Any) -> GainData:
    """The exact gain-set numbers; the domain rules of (7), (11), (22) are checked (else a format error)."""
    g = {k: _num(gainset, f"controller.{k}") for k in ("k1", "k2", "l1", "l2", "L")}
    d0, d1 = _num(gainset, "disturbance.delta0"), _num(gainset, "disturbance.delta1")
    perf = tuple((_num(gainset, f"performance.p{i}.p0"), _num(gainset, f"performance.p{i}.p_inf"),
                  _num(gainset, f"performance.p{i}.a")) for i in (1, 2))
    for k, v in g.items():
        if v <= 0:
            raise CertificateFormatError(f"gainset.controller.{k} = {float(v)!r}: must be > 0")
    if d0 <= 0 or d1 < 0:
        raise CertificateFormatError("gainset.disturbance: needs delta0 > 0 and delta1 >= 0")
    for i, (p0, pinf, a) in enumerate(perf, 1):
        if not (p0 > pinf > 0 and a > 0):
            raise CertificateFormatError(f"gainset.performance.p{i}: needs p0 > p_inf > 0 and a > 0 (7)")
    amp = _num(gainset, "reference.amplitude")
    _num(gainset, "reference.omega")
    theta = _num(gainset, "initial.theta") if isinstance(gainset.get("initial"), dict) and "theta" in gainset["initial"] else Fraction(0)
    omega = _num(gainset, "initial.omega") if isinstance(gainset.get("initial"), dict) and "omega" in gainset["initial"] else Fraction(0)
    # theta_d = A cos(w t): theta_d(0) = A, theta_d'(0) = -A w sin(0) = 0 exactly
    return GainData(g["k1"], g["k2"], g["l1"], g["l2"], g["L"], d0, d1, perf, (theta - amp, omega))  # type: ignore[arg-type]


def P_G(l1: Fraction, l2: Fraction) -> list[list[Fraction]]:
    """The exact solution of G^T P + P G = -I, G = [[0, 1], [-l1 l2, -(l1 + l2)]] of (26) (verified)."""
    a, b = l1 * l2, l1 + l2
    p12 = 1 / (2 * a)
    p22 = (1 + a) / (2 * a * b)
    p11 = (1 + a) / (2 * b) + b / (2 * a)
    P = [[p11, p12], [p12, p22]]
    G = [[Fraction(0), Fraction(1)], [-a, -b]]
    for i in range(2):
        for j in range(2):
            v = sum(G[k][i] * P[k][j] + P[i][k] * G[k][j] for k in range(2))
            if v != (-1 if i == j else 0):  # pragma: no cover - the closed form is exact
                raise ArithmeticError("P_G does not solve the Lyapunov equation")
    return P


def m_bounds(d: GainData, bits: int = 200) -> tuple[Fraction, Fraction]:
    """lo <= m = 4 lambda_max(P_G) ||E_1|| <= hi (E_1 = [l1 l2 - k1, l1 + l2 - k2] of (25))."""
    P = P_G(d.l1, d.l2)
    tr2 = (P[0][0] + P[1][1]) / 2
    disc = ((P[0][0] - P[1][1]) / 2) ** 2 + P[0][1] ** 2
    s_lo, s_hi = isqrt_bounds(disc, bits)
    e = (d.l1 * d.l2 - d.k1) ** 2 + (d.l1 + d.l2 - d.k2) ** 2
    n_lo, n_hi = isqrt_bounds(e, bits)
    return 4 * (tr2 + s_lo) * n_lo, 4 * (tr2 + s_hi) * n_hi


def _lhs(d: GainData, i: int, kind: str) -> Terms:
    p0, pinf, a = d.perf[i - 1]
    if kind == "17":  # l1 l2 p + (l1 + l2) p' + p''
        return [(p0 * (d.l1 * d.l2 - (d.l1 + d.l2) * a + a * a), a), (d.l1 * d.l2 * pinf, Fraction(0))]
    return [(p0 * (d.k1 - d.k2 * a + a * a), a), (d.k1 * pinf, Fraction(0))]  # k1 p + k2 p' + p''


def _eps(d: GainData, scale: Fraction) -> Terms:
    """-scale * eps(t), eps = (delta0 - delta1/L) e^{-Lt} + delta1/L of (11)."""
    return [(-scale * (d.delta0 - d.delta1 / d.L), d.L), (-scale * d.delta1 / d.L, Fraction(0))]


PROOF = PROOF_WORDS  # the one vocabulary (ppmc_verify/status.py)


@dataclass(frozen=True)
class Row:
    """One re-checked condition: its status, the infimum enclosure of lhs - rhs, the worst t, a witness."""

    key: str
    equation: str
    i: int | None
    name: str
    status: Status
    strict: bool
    lo: Fraction
    hi: Fraction
    worst_t: tuple[Fraction, Fraction] | None  # None: the limit t -> inf
    witness_t: Fraction | None
    detail: str

    @property
    def proof(self) -> str:
        return PROOF[self.status]

    def to_dict(self) -> dict[str, Any]:
        return {"key": self.key, "equation": self.equation, "i": self.i, "name": self.name,
                "status": self.status.value, "proof": self.proof, "strict": self.strict,
                "infimum_enclosure": [dec(self.lo, "down"), dec(self.hi, "up")],
                "worst_t_enclosure": None if self.worst_t is None else [dec(self.worst_t[0], "down"),
                                                                        dec(self.worst_t[1], "up")],
                "worst_t_is_limit": self.worst_t is None,
                "witness_t": None if self.witness_t is None else dec(self.witness_t, "near"),
                "detail": self.detail}


def dec(q: Fraction, direction: str = "near", digits: int = 17) -> str:
    """A decimal string for q: rounded down / up (so an enclosure stays an enclosure) or to nearest."""
    if q == 0:
        return "0"
    e = len(str(abs(q.numerator))) - len(str(q.denominator))
    shift = digits - e
    scaled = q * Fraction(10) ** shift
    n = math.floor(scaled) if direction == "down" else math.ceil(scaled) if direction == "up" else round(scaled)
    s = f"{abs(n)}"
    exp10 = -shift + len(s) - 1
    mant = s[0] + ("." + s[1:].rstrip("0") if s[1:].rstrip("0") else "")
    return f"{'-' if n < 0 else ''}{mant}e{exp10:+d}" if n != 0 else "0"


def _row(key: str, eq: str, i: int | None, name: str, dec_: Decision, strict: bool, extra: str = "") -> Row:
    wt = None if dec_.limit or dec_.t_lo is None else (dec_.t_lo, dec_.t_hi)
    where = "the limit t -> inf" if wt is None else f"t in [{dec(wt[0], 'down', 8)}, {dec(wt[1], 'up', 8)}] s"
    detail = (f"inf of lhs - rhs in [{dec(dec_.lo, 'down', 8)}, {dec(dec_.hi, 'up', 8)}] at {where}; "
              f"{dec_.stationary} stationary point(s) isolated; {dec_.bits} bits")
    if dec_.status is Status.FAILS and dec_.witness_t is not None:
        detail += f"; witness t = {dec(dec_.witness_t, 'near', 12)} s with lhs - rhs <= {dec(dec_.witness_value_hi, 'up', 6)}"  # type: ignore[arg-type]
    return Row(key, eq, i, name, dec_.status, strict, dec_.lo, dec_.hi, wt, dec_.witness_t, detail + extra)


@dataclass(frozen=True)
class ConditionsCheck:
    """The checker's verdict on the gain conditions of one gain set."""

    rows: tuple[Row, ...]
    x0_in_C_bar: bool
    initial: dict[str, Fraction]
    m: tuple[Fraction, Fraction]

    def row(self, key: str) -> Row:
        return next(r for r in self.rows if r.key == key)

    def theorem1(self) -> Status:
        """Theorem 1's hypotheses (17) for i = 1, 2 (sigma-sum is shown as the exact QP condition)."""
        return _combine([self.row("17_1").status, self.row("17_2").status])

    def theorem2_conditions(self) -> Status:
        return _combine([self.row("28_1").status, self.row("28_2").status])

    def to_dict(self) -> dict[str, Any]:
        return {"rows": [r.to_dict() for r in self.rows], "x0_in_C_bar": self.x0_in_C_bar,
                "initial": {k: dec(v) for k, v in self.initial.items()},
                "m_enclosure": [dec(self.m[0], "down"), dec(self.m[1], "up")],
                "theorem1_17": self.theorem1().value, "theorem2_28": self.theorem2_conditions().value}


def check_gainset_conditions(gainset: Any) -> ConditionsCheck:
    """(17) i = 1, 2, sigma-sum, x(0) in C-bar and (28) i = 1, 2 with the smallest m, from the gain set alone."""
    from ppmc_verify.checker.domain import check_gainset

    check_gainset(gainset)  # the gain-set format's domain rules, before any arithmetic
    d = gain_data(gainset)
    rows: list[Row] = []
    for i in (1, 2):
        f = _lhs(d, i, "17") + _eps(d, Fraction(1))
        rows.append(_row(f"17_{i}", "(17)", i, f"sigma_{i}(t) >= 0", decide(f, strict=False), False))
    f = _lhs(d, 1, "17") + _lhs(d, 2, "17") + _eps(d, Fraction(2))
    rows.append(_row("sigma", "sigma-sum", None, "sigma_1 + sigma_2 >= 0", decide(f, strict=False), False))
    x1, x2 = d.x0
    (p01, pi1, a1), (p02, pi2, a2) = d.perf
    h1 = x1 + p01 + pi1
    h2 = p02 + pi2 - x1
    init = {"h1(0)": h1, "h2(0)": h2, "phi1(0)": x2 - a1 * p01 + d.l1 * h1, "psi1(0)": -a2 * p02 - x2 + d.l1 * h2}
    inside = all(v > 0 for v in init.values())
    rows.append(Row("x0", "initial", None, "x(0) in C-bar: h1, h2, phi1, psi1 > 0 at t = 0",
                    Status.HOLDS if inside else Status.FAILS, True, min(init.values()), min(init.values()),
                    (Fraction(0), Fraction(0)), None if inside else Fraction(0),
                    "exact: " + ", ".join(f"{k} = {dec(v, 'near', 10)}" for k, v in init.items())))
    m_lo, m_hi = m_bounds(d)
    for i in (1, 2):
        up = decide(_lhs(d, i, "28") + _eps(d, 1 + m_hi), strict=True)  # the harder condition: proves holds
        if up.status is Status.HOLDS:
            res = up
        else:
            res = decide(_lhs(d, i, "28") + _eps(d, 1 + m_lo), strict=True)  # the easier one: refutes
            if res.status is Status.HOLDS:  # between the ends of m: not decided (m's enclosure is 2^-200 wide)
                res = Decision(Status.NOT_ESTABLISHED, up.lo, res.hi, None, None, True, None, None,
                               res.stationary, res.bits, "m's enclosure straddles the boundary")
            else:
                res = Decision(res.status, up.lo, res.hi, res.t_lo, res.t_hi, res.limit, res.witness_t,
                               res.witness_value_hi, res.stationary, res.bits, res.reason)
        rows.append(_row(f"28_{i}", "(28)", i, f"k1 p_{i} + k2 p_{i}' + p_{i}'' > (1 + m) eps", res, True,
                         f"; m in [{dec(m_lo, 'down', 10)}, {dec(m_hi, 'up', 10)}]"))
    return ConditionsCheck(tuple(rows), inside, init, (m_lo, m_hi))
