"""Mutation testing of checker/conditions.py (issue 20): its helpers against hand values and mpmath, its decisions on
exponential sums whose infimum is known in closed form, and its rows' JSON shape."""

from __future__ import annotations

import copy
import json
import math
from fractions import Fraction as Q
from pathlib import Path

import mpmath as mp  # test extras: the independent 60-200-digit reference
import pytest

from ppmc_verify.checker import conditions as cc
from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.status import Status

GS = json.loads((Path(__file__).resolve().parents[1] / "reports" / "paper-pmsm.verdicts.json").read_text())["gainset"]


@pytest.mark.parametrize("q, direction, digits, text", [
    (Q(0), "near", 17, "0"), (Q(1, 3), "down", 5, "3.3333e-1"), (Q(1, 3), "up", 5, "3.3334e-1"),
    (Q(1, 3), "near", 5, "3.3333e-1"), (Q(2, 3), "near", 3, "6.67e-1"), (Q(-2, 3), "near", 3, "-6.67e-1"),
    (Q(-1, 3), "down", 3, "-3.34e-1"), (Q(-1, 3), "up", 3, "-3.33e-1"), (Q(1000), "near", 17, "1e+3"),
    (Q(5, 2), "down", 2, "2.5e+0"), (Q(1, 1000), "up", 4, "1e-3"), (Q(123456), "down", 3, "1.234e+5"),
])
def test_dec_by_hand(q, direction, digits, text) -> None:
    assert cc.dec(q, direction, digits) == text
    assert Q(cc.dec(q, "down")) <= q <= Q(cc.dec(q, "up"))  # an enclosure stays an enclosure


def test_small_helpers_by_hand() -> None:
    assert cc.isqrt_bounds(Q(4)) == (2, 2) and cc.isqrt_bounds(Q(9, 4)) == (Q(3, 2), Q(3, 2))
    lo, hi = cc.isqrt_bounds(Q(2), 10)
    assert lo * lo <= 2 <= hi * hi and hi - lo == Q(1, 1 << 10) and lo == Q(1448, 1024)
    with pytest.raises(ValueError):
        cc.isqrt_bounds(Q(-1, 10**9))
    assert cc.sign_changes([Q(1), Q(0), Q(-1), Q(2)]) == 2 and cc.sign_changes([]) == 0
    assert cc.sign_changes([Q(0), Q(0)]) == 0 and cc.sign_changes([Q(-1), Q(-2)]) == 0
    assert cc.normalise([(1, 2), (2, 2), (0, 1), (-1, 0), (1, 3), (-1, 3)]) == [(-1, 0), (3, 2)]
    assert cc.normalise([]) == []
    with pytest.raises(ValueError):
        cc.normalise([(1, -1)])
    P = cc.P_G(Q(2), Q(3))  # G = [[0, 1], [-6, -5]]
    assert P == [[Q(67, 60), Q(1, 12)], [Q(1, 12), Q(7, 60)]]  # solved by hand: G^T P + P G = -I
    with pytest.raises(ValueError):
        cc.exp_bounds(Q(1, 10**9), 64)  # the enclosures are for e^x, x <= 0 (every rate is >= 0)
    for x in (Q(-30), Q(-3), Q(-1, 7), Q(0)):
        for W in (64, 128):
            lo, hi = cc.exp_bounds(x, W)
            assert lo <= Q(math.exp(x)) * (1 + Q(1, 10**15)) and Q(math.exp(x)) * (1 - Q(1, 10**15)) <= hi
            assert 0 <= hi - lo <= Q(1, 1 << (W - 12)) * max(1, hi)


def test_decisions_with_a_known_infimum() -> None:
    one_minus = [(1, 0), (-1, 1)]  # 1 - e^{-t}: inf 0 at t = 0
    d = cc.decide(one_minus, strict=False)
    assert d.status is Status.HOLDS and d.lo <= 0 <= d.hi and d.t_lo == 0
    s = cc.decide(one_minus, strict=True)
    assert s.status is Status.FAILS and s.witness_t == 0 and s.witness_value_hi <= 0
    assert cc.decide([], strict=False).status is Status.HOLDS and cc.decide([], strict=True).status is Status.FAILS
    z = cc.decide([(1, 1), (-1, 1)], strict=True)  # f = 0 exactly
    assert (z.status, z.lo, z.hi, z.witness_t) == (Status.FAILS, 0, 0, 0)
    assert cc.decide([(1, 1)], strict=True).status is Status.HOLDS  # e^{-t} > 0 everywhere, inf 0 only as a limit
    lim = cc.decide([(-1, 0), (3, 1)], strict=False)  # 3 e^{-t} - 1 -> -1
    assert lim.status is Status.FAILS and lim.limit and lim.hi <= -1 + Q(1, 10**6) and lim.witness_t is not None
    # 2 e^{-2t} - e^{-t}: minimum -1/8 at t = ln 4 (f' = 0 <=> e^{-t} = 1/4)
    dip = cc.decide([(2, 2), (-1, 1)], strict=False)
    assert dip.status is Status.FAILS and dip.lo <= Q(-1, 8) <= dip.hi < 0  # a refutation stops at its witness
    wt = float(dip.witness_t)
    assert dip.witness_value_hi < 0 and 2 * math.exp(-2 * wt) - math.exp(-wt) <= float(dip.witness_value_hi)
    # shifted up by 1/8 + 2^-20: holds, the enclosure near 2^-20
    up = cc.decide([(2, 2), (-1, 1), (Q(1, 8) + Q(1, 1 << 20), 0)], strict=True)
    assert up.status is Status.HOLDS and up.lo <= Q(1, 1 << 20) <= up.hi and up.lo > 0


def test_gain_data_refuses_each_rule() -> None:
    def bad(edit, msg):
        g = copy.deepcopy(GS)
        edit(g)
        with pytest.raises(CertificateFormatError) as e:
            cc.gain_data(g)
        assert str(e.value) == msg

    bad(lambda g: g["controller"].pop("k2"), "gainset.controller.k2: missing")
    bad(lambda g: g.pop("controller"), "gainset.controller.k1: missing")
    bad(lambda g: g["controller"].update(k1=True), "gainset.controller.k1 = 'True': must be a number")
    bad(lambda g: g["controller"].update(k1="1600"), "gainset.controller.k1 = '1600': must be a number")
    bad(lambda g: g["controller"].update(l2=float("inf")), "gainset.controller.l2 = inf: must be finite")
    bad(lambda g: g["controller"].update(L=0), "gainset.controller.L = 0.0: must be > 0")
    bad(lambda g: g["disturbance"].update(delta0=0.0), "gainset.disturbance: needs delta0 > 0 and delta1 >= 0")
    bad(lambda g: g["disturbance"].update(delta1=-1.0), "gainset.disturbance: needs delta0 > 0 and delta1 >= 0")
    bad(lambda g: g["performance"]["p2"].update(p_inf=2.0), "gainset.performance.p2: needs p0 > p_inf > 0 and a > 0 (7)")
    bad(lambda g: g["performance"]["p1"].update(p_inf=0.0), "gainset.performance.p1: needs p0 > p_inf > 0 and a > 0 (7)")
    bad(lambda g: g["performance"]["p1"].update(a=0.0), "gainset.performance.p1: needs p0 > p_inf > 0 and a > 0 (7)")
    bad(lambda g: g["reference"].pop("omega"), "gainset.reference.omega: missing")
    g = copy.deepcopy(GS)
    g["disturbance"]["delta1"] = 0.0  # delta1 = 0 is allowed
    assert cc.gain_data(g).delta1 == 0
    g["initial"] = {"theta": 0.5, "omega": 2.0}
    assert cc.gain_data(g).x0 == (Q(0.5) - Q(GS["reference"]["amplitude"]), Q(2))
    del g["initial"]
    assert cc.gain_data(g).x0 == (-Q(GS["reference"]["amplitude"]), Q(0))  # theta(0) = omega(0) = 0 by default


def test_the_paper_gain_set_rows_and_shape() -> None:
    c = cc.check_gainset_conditions(GS)
    st = {r.key: r.status for r in c.rows}
    # the committed bundle (the untrusted side's rigorous rows): (17), sigma-sum, x0 proved; (28) refuted
    assert st == {"17_1": Status.HOLDS, "17_2": Status.HOLDS, "sigma": Status.HOLDS, "x0": Status.HOLDS,
                  "28_1": Status.FAILS, "28_2": Status.FAILS}
    assert c.theorem1() is Status.HOLDS and c.theorem2_conditions() is Status.FAILS and c.x0_in_C_bar
    # x(0) by hand: e(0) = theta(0) - A, e'(0) = 0; h1 = e + p1(0), h2 = p2(0) - e, phi1 = e' - a1 p01 + l1 h1, ...
    A, l1 = Q(GS["reference"]["amplitude"]), Q(GS["controller"]["l1"])
    p = GS["performance"]
    p1 = Q(p["p1"]["p0"]) + Q(p["p1"]["p_inf"])
    p2 = Q(p["p2"]["p0"]) + Q(p["p2"]["p_inf"])
    h1, h2 = -A + p1, p2 + A
    assert c.initial == {"h1(0)": h1, "h2(0)": h2, "phi1(0)": -Q(p["p1"]["a"]) * Q(p["p1"]["p0"]) + l1 * h1,
                         "psi1(0)": -Q(p["p2"]["a"]) * Q(p["p2"]["p0"]) + l1 * h2}
    x0 = c.row("x0")
    assert (x0.lo, x0.hi, x0.worst_t, x0.witness_t, x0.strict) == (h1, h1, (0, 0), None, True)
    assert x0.detail.startswith("exact: h1(0) = ") and x0.name == "x(0) in C-bar: h1, h2, phi1, psi1 > 0 at t = 0"
    r28 = c.row("28_2")
    assert r28.strict and r28.witness_t is not None and r28.hi < 0 and "; m in [" in r28.detail
    assert "witness t = " in r28.detail and r28.equation == "(28)" and r28.i == 2
    r17 = c.row("17_1")
    assert not r17.strict and r17.lo >= 0 and r17.name == "sigma_1(t) >= 0" and r17.witness_t is None
    m_lo, m_hi = c.m
    assert 0 < m_lo <= m_hi and m_hi - m_lo < Q(1, 10**40)
    d = c.to_dict()
    assert d["theorem1_17"] == "holds" and d["theorem2_28"] == "fails" and d["x0_in_C_bar"] is True
    assert d["m_enclosure"] == [cc.dec(m_lo, "down"), cc.dec(m_hi, "up")] and set(d["initial"]) == set(c.initial)
    row = d["rows"][0]
    assert row["key"] == "17_1" and row["status"] == "holds" and row["proof"] == "proved" and row["strict"] is False
    assert row["infimum_enclosure"] == [cc.dec(r17.lo, "down"), cc.dec(r17.hi, "up")]
    assert row["worst_t_is_limit"] is (r17.worst_t is None) and row["witness_t"] is None and row["detail"] == r17.detail
    w = [x for x in d["rows"] if x["key"] == "28_2"][0]
    assert w["witness_t"] == cc.dec(r28.witness_t, "near") and w["proof"] == "refuted"
    assert w["worst_t_enclosure"] == (None if r28.worst_t is None else [cc.dec(r28.worst_t[0], "down"),
                                                                          cc.dec(r28.worst_t[1], "up")])


# ---------------------------------------------------------------- issue 20, second round: the survivors of mutmut
D = cc.Decision
H, F, N = Status.HOLDS, Status.FAILS, Status.NOT_ESTABLISHED


def _mp(q) -> mp.mpf:
    q = Q(q)
    return mp.mpf(q.numerator) / q.denominator


def _f(terms, t) -> mp.mpf:
    return mp.fsum(_mp(c) * mp.exp(-_mp(r) * t) for c, r in terms)


def test_ln2_enclosure_against_mpmath() -> None:
    saved = dict(cc._LN2)
    cc._LN2.clear()  # the cache would hide a wrong series: compute afresh (and restore the good values after)
    try:
        with mp.workdps(200):
            for W in (1, 2, 7, 30, 53, 64, 96, 100, 161, 192, 384, 400):
                lo, hi = cc._ln2(W)
                assert cc._ln2(W) == (lo, hi) and W in cc._LN2  # cached
                true = mp.log(2) * mp.mpf(2) ** W
                assert lo <= true <= hi, W
                assert true - lo < 1 + mp.mpf(2) ** -8 and hi - true < 1 + mp.mpf(2) ** -8, W  # a unit each side
    finally:
        cc._LN2.clear()
        cc._LN2.update(saved)


def test_exp_enclosures_against_mpmath() -> None:
    """_exp_int: lo <= e^x 2^W <= hi at 2^W scale, at most a few units wide; the underflow edge is exact."""
    xs = [Q(-1, 3), Q(-7, 5), Q(-1, 10**9), Q(-1, 2), Q(-3, 4), Q(-100), Q(-1003, 10), Q(-5, 7), Q(-2)]
    xs += [Q(-k, 37) for k in range(1, 400, 3)]  # many reductions (k = 0 .. 8) and many roundings
    with mp.workdps(150):
        for W in (64, 96, 100, 192):
            for x in xs + [-(W - Q(3, 2)) * Q(693147, 10**6), -(W + 2) * cc._LN2_LOW - Q(1, 10**6)]:
                lo, hi = cc._exp_int(x, W)
                true = mp.exp(_mp(x)) * mp.mpf(2) ** W
                assert isinstance(lo, int) and lo <= true <= hi, (x, W)
                assert hi - lo <= (1 if true < 1 else 6), (x, W, hi - lo)
            assert cc._exp_int(Q(0), W) == (1 << W, 1 << W)
            assert cc._exp_int(Q(-(W + 3)), W) == (0, 1)  # e^x 2^W < 1/4: [0, 1]
        for Z in range(-(1 << 20), (1 << 20) + 1, 4099):  # _exp_fixed on |z| <= 1/2 directly, W = 21
            lo, hi = cc._exp_fixed(Z, 21)
            true = mp.exp(mp.mpf(Z) / 2 ** 21) * 2 ** 21
            assert lo <= true <= hi and hi - lo <= 2, Z
    with pytest.raises(ValueError, match=r"^exp bounds: x must be <= 0$"):
        cc._exp_int(Q(1, 10**9), 64)


def test_scaled_and_lin_by_hand() -> None:
    assert cc._scaled(Q(1, 3), 0) == (0, 1) and cc._scaled(Q(1, 3), 2) == (1, 2) and cc._scaled(Q(3), 1) == (6, 6)
    assert cc._scaled(Q(-1, 3), 2) == (-2, -1) and cc._scaled(Q(5), -1) == (2, 3) and cc._scaled(Q(4), -1) == (2, 2)
    assert cc._scaled(Q(-5), -1) == (-3, -2) and cc._scaled(Q(7, 8), 3) == (7, 7) and cc._scaled(Q(1), 0) == (1, 1)
    lin = cc._Lin([Q(3), Q(-1, 3)], 8)  # top 3: e = 2 - 1 = 1, shift 7, den 2^15
    assert (lin.shift, lin.den, lin.q) == (7, 1 << 15, [(384, 384), (-43, -42)])
    assert lin.at([(2, 3), (5, 7)]) == (384 * 2 - 43 * 7, 384 * 3 - 42 * 5)  # every sign picks its own end
    assert lin.over([(9, 10), (9, 10)], [(1, 2), (3, 4)]) == (384 * 1 - 43 * 10, 384 * 10 - 42 * 3)
    neg = cc._Lin([Q(-2), Q(1, 5)], 4)
    assert neg.at([(1, 2), (1, 2)]) == (neg.q[0][0] * 2 + neg.q[1][0] * 1, neg.q[0][1] * 1 + neg.q[1][1] * 2)
    zero = cc._Lin([Q(0), Q(0)], 8)  # all zero: the scale of 1
    assert (zero.shift, zero.q) == (8, [(0, 0), (0, 0)])
    assert cc._Lin([], 8).shift == 8 and cc._Lin([Q(1, 2)], 8).shift == 9
    fn = cc._Fn([(Q(2), Q(3)), (Q(-1), Q(1))], 16)
    assert fn.d1.q == [(-6 << fn.d1.shift,) * 2, (1 << fn.d1.shift,) * 2]  # f' = -6 e^{-3t} + e^{-t}
    assert fn.d2.q == [(18 << fn.d2.shift,) * 2, (-1 << fn.d2.shift,) * 2]  # f'' = 18 e^{-3t} - e^{-t}
    e = fn.exps(Q(1, 2))
    assert fn.exps(Q(1, 2)) is e and fn.cache[Q(1, 2)] is e and e == [cc._exp_int(Q(-3, 2), 16), cc._exp_int(Q(-1, 2), 16)]


def test_dyadic_by_hand() -> None:
    assert cc._dyadic(Q(1, 3), Q(0), Q(1), 4) == Q(5, 16)  # round(16/3) = 5
    assert cc._dyadic(Q(1, 3), Q(1, 3), Q(1), 4) == Q(2, 3) and cc._dyadic(Q(1, 3), Q(5, 16), Q(11, 32), 4) == Q(21, 64)
    assert cc._dyadic(Q(1, 3), Q(0), Q(5, 16), 4) == Q(5, 32)  # 5/16 is not strictly inside: the midpoint
    assert cc._dyadic(Q(-1, 3), Q(-1), Q(1), 2) == Q(-1, 4)
    assert cc._dyadic(Q(7, 3), Q(2), Q(3), 0) == Q(5, 2)  # round(7/3) = 2 = lo: the midpoint


def test_tail_time_bounds_the_tail() -> None:
    """T with R e^{-s1 T} <= 2^-bits |c0| (R, s1 by hand), and the bound returned is an upper bound of R e^{-s1 T}."""
    with mp.workdps(60):
        for terms, R, s1 in (([(Q(1, 3), Q(1, 2)), (Q(-2), Q(3, 2)), (Q(5, 7), Q(4))], Q(19, 7), Q(1)),
                             ([(Q(-10**6), Q(0)), (Q(1, 10**6), Q(1, 1000))], Q(1, 10**6), Q(1, 1000)),
                             ([(Q(1, 10**9), Q(0)), (Q(10**6), Q(7))], Q(10**6), Q(7))):
            c0 = abs(terms[0][0])
            for bits in (8, 64):
                T, bound = cc._tail_time(terms, 96, bits)
                true = _mp(R) * mp.exp(-_mp(s1) * _mp(T))
                assert T > 0 and true <= _mp(bound) <= _mp(c0) / 2 ** bits
                assert _mp(bound) - true <= true * mp.mpf(2) ** -60  # the enclosure's width, not a loose bound
                # and not absurdly late: twice the exact time plus the 1/s1 margin, 1/1024 rounding
                exact = mp.log(_mp(R) * 2 ** bits / _mp(c0)) / _mp(s1)
                assert _mp(T) <= max(exact, 0) * 2 + 4 / _mp(s1) + 1, (T, exact)


def _families(s):
    """Sums whose infimum is s (exactly, in closed form), with the worst t and the number of stationary points."""
    third = Q(1, 3)
    return [  # (terms, worst t (None: the limit), stationary points of f on (0, inf))
        ([(third + s, 0), (-third, 1)], mp.mpf(0), 0),  # increasing from f(0) = s
        ([(s, 0), (third, 1)], None, 0),  # decreasing to the limit s
        ([(Q(2, 3), 2), (-third, 1), (Q(1, 24) + s, 0)], mp.log(4), 1),  # (2 e^{-2t} - e^{-t}) / 3: min -1/24 at ln 4
        ([(Q(2, 3) + s, 0), (third, 1), (Q(-1), 2)], mp.mpf(0), 1),  # up to a maximum at ln 6, then down to 2/3 + s
        # x = e^{-t}: P(x) = c0 - 7x/32 + 9x^2/16 - x^3/3, P'(x) = -(x - 1/4)(x - 7/8): f rises to a maximum at
        # ln(8/7), falls to its minimum P(1/4) = c0 - 19/768 at ln 4 (below f(0) = c0 + 1/96), rises to c0
        ([(Q(19, 768) + s, 0), (Q(-7, 32), 1), (Q(9, 16), 2), (-third, 3)], mp.log(4), 2),
        # P'(x) = (x - 3/4)(x - 11/20)(x - 1/4): minima at ln(4/3) and (lower) ln 4, a maximum at ln(20/11)
        ([(_H(Q(1, 4)) * -1 + s, 0), (Q(-33, 320), 1), (Q(59, 160), 2), (Q(-31, 60), 3), (Q(1, 4), 4)], mp.log(4), 3),
        # f(0) = s, up to a maximum at ln(100/33), down to 17/300 + s; f' > 0 and f'' < 0 on the first interval
        # [0, T/64] while the interval enclosure of f' there is not positive (its bound is taken at t = 0)
        ([(Q(17, 300) + s, 0), (Q(11, 100), 1), (Q(-1, 6), 2)], mp.mpf(0), 1),
    ]


def _H(x):
    """P(x) - c0 of the two-minima family."""
    return x**4 / 4 - Q(31, 60) * x**3 + Q(59, 160) * x**2 - Q(33, 320) * x


EXACT_STAT = (2, 4, 5)  # the families whose every stationary point (simple minima and maxima) is isolated


def _check(d, terms, strict, inf, worst, nstat, tight=True):
    """The decision's claims against the truth: never a wrong status, a sound and tight enclosure, a replayed witness."""
    truth = H if (inf > 0 or (inf == 0 and (not strict or worst is None))) else F
    assert d.status in (truth, N), (terms, strict, d)
    assert _mp(d.lo) <= inf <= _mp(d.hi), (terms, d)
    assert isinstance(d.stationary, int) and 0 <= d.stationary <= nstat and d.bits in cc.PRECISIONS
    assert d.reason == ("" if d.status is not N else "the enclosure contains 0")
    if d.status is F:
        w, v = d.witness_t, d.witness_value_hi
        assert w is not None and w >= 0 and (v <= 0 if strict else v < 0) and _f(terms, _mp(w)) <= _mp(v)
    else:
        assert d.witness_t is None and d.witness_value_hi is None
    scale = max(abs(c) for c, _ in terms)
    assert not tight or _mp(d.hi) - _mp(d.lo) <= _mp(scale) * mp.mpf(2) ** (24 - d.bits) + (abs(inf) if d.limit else 0), d
    if worst is None:
        assert d.limit and d.t_lo is None and d.t_hi is None
    elif d.status is not N and tight:
        assert not d.limit and _mp(d.t_lo) <= worst <= _mp(d.t_hi) and d.t_hi - d.t_lo <= Q(1, 1 << 20), d


@pytest.mark.parametrize("k", [12, 30, 60])
def test_decisions_next_to_the_boundary_against_closed_forms(k) -> None:
    """inf f = +-10^-k: the decision is right (or not established below the precision's resolution), never wrong."""
    with mp.workdps(150):
        for sign in (1, -1):
            s = sign * Q(1, 10**k)
            for n, (terms, worst, nstat) in enumerate(_families(s)):
                if k == 60 and n in (1, 3, 5):
                    continue  # (time) the limit and the maximum are covered at 1e-12 and 1e-30
                for strict in (False, True):
                    d = cc.decide(terms, strict=strict)
                    _check(d, terms, strict, _mp(s), worst, nstat)
                    assert n not in EXACT_STAT or d.stationary == nstat, (terms, d)
                    if k <= 60:  # 2^-(W - 20) of the terms' size: decided within PRECISIONS
                        assert d.status is not N and d.bits <= (96 if k <= 12 else 192 if k <= 30 else 384), (terms, d)


def test_decisions_on_the_boundary_are_never_wrong() -> None:
    with mp.workdps(150):
        for terms, worst, nstat in _families(Q(0)):
            for strict in (False, True):
                _check(cc.decide(terms, strict=strict), terms, strict, mp.mpf(0), worst, nstat)
    tangent = cc.decide(_families(Q(0))[2][0], strict=False)  # a tangency at ln 4: undecidable, says so
    assert tangent.status is N and tangent.bits == 384


def test_decisions_with_a_zero_limit() -> None:
    """f = e^{-t/2} g: the same sign as g; every branch of the limit-0 reduction, the plumbing by hand."""
    with mp.workdps(150):
        for sign in (1, -1):
            s = sign * Q(1, 10**12)
            for terms, worst, nstat in _families(s)[::2] + _families(s)[3:]:
                f = [(c, r + Q(1, 2)) for c, r in terms]
                for strict in (False, True):
                    d = cc.decide(f, strict=strict)
                    assert d.status is (H if sign > 0 else F) and d.bits == 96, (f, d)
                    if sign > 0:
                        assert (d.lo, d.hi, d.t_lo, d.t_hi, d.limit, d.witness_t, d.witness_value_hi) == (
                            0, 0, None, None, True, None, None)
                    else:
                        w, v = d.witness_t, d.witness_value_hi
                        assert not d.limit and d.t_lo is not None and d.t_lo <= d.t_hi and v < 0 and d.hi == v
                        assert _f(f, _mp(w)) <= _mp(v) and _mp(d.lo) <= min(_f(f, _mp(w)), _f(f, worst)) and d.lo <= 0
                    assert isinstance(d.stationary, int) and 0 <= d.stationary <= nstat and d.reason == ""
    bump = [(Q(1), Q(1)), (Q(-1), Q(2))]  # e^{-t} - e^{-2t} = e^{-t} (1 - e^{-t}): >= 0, = 0 only at t = 0
    assert cc.decide(bump, strict=False) == D(H, Q(0), Q(0), None, None, True, None, None, 0, 96)
    assert cc.decide(bump, strict=True) == D(F, Q(0), Q(0), Q(0), Q(0), False, Q(0), Q(0), 0, 96)
    # a tangency times e^{-t}: not established, said so, in both senses
    tan = [(c, r + 1) for c, r in _families(Q(0))[2][0]]
    for strict in (False, True):
        d = cc.decide(tan, strict=strict)
        assert (d.status, d.hi, d.t_lo, d.t_hi, d.limit, d.witness_t, d.witness_value_hi, d.bits) == (
            N, 0, None, None, True, None, None, 384)
        assert d.lo <= 0 and isinstance(d.stationary, int) and 0 <= d.stationary <= 1
        assert d.reason == "the sign of f near its zero limit is not resolved"
    # g < 0 only far out (its witness at the tail time T, where e^{-10 T} underflows): a witness value of 0 is no
    # refutation of f >= 0; the strict sense may use it (f(T) <= 0)
    far = [(Q(-1, 3), Q(10)), (Q(1), Q(11))]  # f < 0 for t > ln 3
    d = cc.decide(far, strict=False)
    assert d.status in (F, N) and (d.status is N or (d.witness_value_hi < 0 and _f(far, _mp(d.witness_t)) <= _mp(d.witness_value_hi)))


def test_constants_and_single_exponentials_by_hand() -> None:
    for c in (Q(2), Q(1, 3)):
        for strict in (False, True):
            assert cc.decide([(c, 0)], strict=strict) == D(H, c, c, Q(0), Q(0), False, None, None, 0, 96)
            assert cc.decide([(-c, 0)], strict=strict) == D(F, -c, -c, Q(0), Q(0), False, Q(0), -c, 0, 96)
            assert cc.decide([(c, 1)], strict=strict) == D(H, Q(0), Q(0), None, None, True, None, None, 0, 96)
            assert cc.decide([(-c, Q(1, 2))], strict=strict) == D(F, -c, -c, Q(0), Q(0), False, Q(0), -c, 0, 96)
    z = cc._decide_at([(Q(0), Q(0))], True, 96)  # a zero constant (normalise drops it; _decide_at is exact anyway)
    assert z == D(F, Q(0), Q(0), Q(0), Q(0), False, Q(0), Q(0), 0, 96)
    assert cc._decide_at([(Q(0), Q(0))], False, 96) == D(H, Q(0), Q(0), Q(0), Q(0), False, None, None, 0, 96)
    assert cc._decide_at([(Q(1), Q(1))], False, 192).bits == 192 and cc._decide_at([(Q(5), Q(0))], False, 192).bits == 192
    for strict in (False, True):
        assert cc.decide([], strict=strict) == D(F if strict else H, Q(0), Q(0), Q(0), Q(0), False,
                                                 Q(0) if strict else None, Q(0) if strict else None, 0, 0)


def test_row_detail_and_json_by_hand() -> None:
    """_row and Row.to_dict: every number's direction and digits, written out by hand (1/3, 2/3 round apart)."""
    d = D(F, Q(-10, 3), Q(-2, 3), Q(2, 3), Q(4, 3), False, Q(1, 3), Q(-2, 3), 3, 192)
    r = cc._row("28_1", "(28)", 1, "a name", d, True, "; extra")
    assert r == cc.Row("28_1", "(28)", 1, "a name", F, True, Q(-10, 3), Q(-2, 3), (Q(2, 3), Q(4, 3)), Q(1, 3),
                       "inf of lhs - rhs in [-3.3333334e+0, -6.6666666e-1] at t in [6.6666666e-1, 1.33333334e+0] s; "
                       "3 stationary point(s) isolated; 192 bits; witness t = 3.33333333333e-1 s with lhs - rhs <= "
                       "-6.66666e-1; extra")
    assert r.to_dict() == {"key": "28_1", "equation": "(28)", "i": 1, "name": "a name", "status": "fails",
                           "proof": "refuted", "strict": True,
                           "infimum_enclosure": ["-3.3333333333333334e+0", "-6.6666666666666666e-1"],
                           "worst_t_enclosure": ["6.6666666666666666e-1", "1.33333333333333334e+0"],
                           "worst_t_is_limit": False, "witness_t": "3.3333333333333333e-1", "detail": r.detail}
    lim = cc._row("17_2", "(17)", 2, "n", D(H, Q(1, 3), Q(2, 3), None, None, True, None, None, 0, 96), False)
    assert (lim.worst_t, lim.witness_t, lim.status, lim.strict) == (None, None, H, False)
    assert lim.detail == ("inf of lhs - rhs in [3.3333333e-1, 6.6666667e-1] at the limit t -> inf; "
                          "0 stationary point(s) isolated; 96 bits")
    j = lim.to_dict()
    assert (j["worst_t_enclosure"], j["worst_t_is_limit"], j["witness_t"], j["proof"], j["i"]) == (None, True, None,
                                                                                                    "proved", 2)
    # a limit flag wins over a finite t; a failure without a witness (not from decide) has no witness text
    flag = cc._row("k", "e", None, "n", D(N, Q(-1), Q(1), Q(0), Q(1), True, None, None, 1, 384), True)
    assert flag.worst_t is None and flag.detail == ("inf of lhs - rhs in [-1e+0, 1e+0] at the limit t -> inf; "
                                                    "1 stationary point(s) isolated; 384 bits")
    bare = cc._row("k", "e", None, "n", D(F, Q(-1), Q(-1), Q(0), Q(0), False, None, None, 0, 96), True)
    assert bare.detail == "inf of lhs - rhs in [-1e+0, -1e+0] at t in [0, 0] s; 0 stationary point(s) isolated; 96 bits"
    c = cc.ConditionsCheck((r, lim, cc._row("17_1", "(17)", 1, "n", d, False), cc._row("28_2", "(28)", 2, "n", d, True)),
                           True, {"h1(0)": Q(1, 3)}, (Q(2, 3), Q(4, 3)))
    cd = c.to_dict()
    assert cd == {"rows": [x.to_dict() for x in c.rows], "x0_in_C_bar": True, "initial": {"h1(0)": "3.3333333333333333e-1"},
                  "m_enclosure": ["6.6666666666666666e-1", "1.33333333333333334e+0"],
                  "theorem1_17": "fails", "theorem2_28": "fails"}
    assert cc.dec(Q(1)) == "1e+0" and cc.dec(Q(-1)) == "-1e+0" and cc.dec(Q(1), "down", 3) == "1e+0"


def _hand_gainset(k1=1.0, omega=3.0):
    """l1 = l2 = 1, p_i = 4 e^{-t/2} + 1, eps = 2 e^{-t/2} (delta1 = 0, L = 1/2): (17) is 1 - e^{-t/2} >= 0, inf 0
    at t = 0; k1 = 1, k2 = 2 make E_1 = 0, so m = 0 exactly and (28) is 1 - e^{-t/2} > 0: fails at t = 0."""
    g = copy.deepcopy(GS)
    g["controller"].update(k1=k1, k2=2.0, l1=1.0, l2=1.0, L=0.5)
    g["performance"] = {"p1": {"p0": 4.0, "p_inf": 1.0, "a": 0.5}, "p2": {"p0": 4.0, "p_inf": 1.0, "a": 0.5}}
    g["disturbance"] = {"delta0": 2.0, "delta1": 0.0}
    g["reference"]["amplitude"] = 1.0
    g["initial"] = {"theta": 1 / 3, "omega": omega}
    return g


def test_hand_gainset_rows_by_hand() -> None:
    c = cc.check_gainset_conditions(_hand_gainset())
    at0 = "at t in [0, 0] s; 0 stationary point(s) isolated; 96 bits"
    for key in ("17_1", "17_2", "sigma"):
        r = c.row(key)
        assert (r.status, r.strict, r.lo, r.hi, r.worst_t, r.witness_t) == (H, False, 0, 0, (0, 0), None), key
        assert r.detail == "inf of lhs - rhs in [0, 0] " + at0
    assert c.row("sigma").name == "sigma_1 + sigma_2 >= 0" and c.row("sigma").equation == "sigma-sum"
    assert c.m == (0, 0)
    for i in (1, 2):
        r = c.row(f"28_{i}")
        assert (r.status, r.strict, r.lo, r.hi, r.worst_t, r.witness_t) == (F, True, 0, 0, (0, 0), 0)
        assert r.name == f"k1 p_{i} + k2 p_{i}' + p_{i}'' > (1 + m) eps"
        assert r.detail == "inf of lhs - rhs in [0, 0] " + at0 + "; witness t = 0 s with lhs - rhs <= 0; m in [0, 0]"
    # x(0): x1 = float(1/3) - 1, x2 = 3: h1 = x1 + 5, h2 = 5 - x1, phi1 = x2 - 2 + h1, psi1 = -2 - x2 + h2
    x1 = Q(1 / 3) - 1
    assert c.initial == {"h1(0)": x1 + 5, "h2(0)": 5 - x1, "phi1(0)": x1 + 6, "psi1(0)": -x1}
    x0 = c.row("x0")
    assert (x0.status, x0.lo, x0.hi, x0.witness_t) == (H, -x1, -x1, None) and c.x0_in_C_bar  # psi1 = 0.67 in (0, 1]
    # dec's digits count from len(numerator) - len(denominator): 78062393541088597 / 2^54 (17 and 17 digits) gets 11
    assert x0.detail == ("exact: h1(0) = 4.3333333333e+0, h2(0) = 5.666666667e+0, phi1(0) = 5.3333333333e+0, "
                         "psi1(0) = 6.666666667e-1")
    out = cc.check_gainset_conditions(_hand_gainset(omega=3.75))  # psi1 = 2/3 - 3/4 < 0
    x0 = out.row("x0")
    assert (x0.status, x0.witness_t, out.x0_in_C_bar, x0.lo) == (F, 0, False, -x1 - Q(3, 4))


def test_m_enclosure_straddling_the_boundary(monkeypatch) -> None:
    """(28) holds at m = 0 and fails at m = 10: with m in [0, 10] the row is not established, nothing else."""
    monkeypatch.setattr(cc, "m_bounds", lambda d: (Q(2, 3), Q(10)))
    c = cc.check_gainset_conditions(_hand_gainset(k1=2.0))  # (28): 5 e^{-t/2} + 2 - 2 (1 + m) e^{-t/2}
    for i in (1, 2):
        r = c.row(f"28_{i}")
        # lo: m = 10 gives 2 - 17 e^{-t/2}, inf -15 at t = 0; hi: m = 2/3 gives 2 + 5/3 e^{-t/2}, inf 2 (the limit)
        assert (r.status, r.lo, r.hi, r.worst_t, r.witness_t) == (N, -15, 2, None, None)
        assert r.detail == ("inf of lhs - rhs in [-1.5e+1, 2e+0] at the limit t -> inf; 0 stationary point(s) "
                            "isolated; 96 bits; m in [6.666666666e-1, 1e+1]")  # m's lower end rounded down
    monkeypatch.setattr(cc, "m_bounds", lambda d: (Q(2, 3), Q(4, 3)))  # holds at both ends: proved with m's upper end
    r = cc.check_gainset_conditions(_hand_gainset(k1=2.0)).row("28_1")
    assert (r.status, r.hi, r.worst_t) == (H, 2, None) and r.detail.endswith("; m in [6.666666666e-1, 1.3333333334e+0]")


def test_a_flat_minimum_is_never_decided_wrongly() -> None:
    """f - s = (e^{-t} - 1/2)^4: a minimum of order four at ln 2 (f', f'' vanish there), so the branch and bound
    cannot isolate it and gives up on small intervals with the mean-value form: sound, if loose."""
    with mp.workdps(150):
        for s, strict in ((Q(-1, 10**12), False), (Q(-1, 10**12), True)):
            terms = [(s + Q(1, 16), 0), (Q(-1, 2), 1), (Q(3, 2), 2), (Q(-2), 3), (Q(1), 4)]
            d = cc.decide(terms, strict=strict)
            _check(d, terms, strict, _mp(s), mp.log(2), 1, tight=False)
            assert not d.limit and d.lo <= d.hi
            assert d.status is F


def test_small_rules_and_messages_by_hand() -> None:
    d = cc.gain_data(GS)
    L, d0, d1 = Q(GS["controller"]["L"]), Q(GS["disturbance"]["delta0"]), Q(GS["disturbance"]["delta1"])
    assert cc._eps(d, Q(2)) == [(-2 * (d0 - d1 / L), L), (-2 * d1 / L, Q(0))]  # -2 eps(t) of (11), by hand
    g = copy.deepcopy(GS)
    g["performance"]["p1"]["p_inf"] = g["performance"]["p1"]["p0"]  # p0 = p_inf: (7) needs p0 > p_inf
    with pytest.raises(CertificateFormatError, match=r"^gainset\.performance\.p1: needs p0 > p_inf > 0 and a > 0 \(7\)$"):
        cc.gain_data(g)
    g = copy.deepcopy(GS)
    g["controller"]["k1"] = "x" * 60
    with pytest.raises(CertificateFormatError) as e:
        cc.gain_data(g)
    assert str(e.value) == f"gainset.controller.k1 = {'x' * 40!r}: must be a number"
    with pytest.raises(ValueError, match=r"^sqrt of a negative number$"):
        cc.isqrt_bounds(Q(-1))
    assert cc.isqrt_bounds(Q(0)) == (0, 0) and cc.isqrt_bounds(Q(1, 4)) == (Q(1, 2), Q(1, 2))
    with pytest.raises(ValueError, match=r"^rate -1 < 0$"):
        cc.normalise([(1, -1)])


def test_refine_min_with_a_coarse_tolerance() -> None:
    """_refine_min on [1, 2] around the minimum ln 4 of (2 e^{-2t} - e^{-t}) / 3, stopped early (tbits small): the
    bracket holds ln 4, hi is an upper bound of f(m), lo is the mean-value bound with the end slopes, by hand."""
    terms = [(Q(2, 3), Q(2)), (Q(-1, 3), Q(1))]
    fn = cc._Fn(terms, 96)
    with mp.workdps(60):
        for tbits in (1, 2, 3, 6):
            lo, hi, m, a, b = cc._refine_min(fn, Q(1), Q(2), tbits)
            assert 1 <= a < m < b <= 2 and m == (a + b) / 2 and _mp(a) < mp.log(4) < _mp(b), tbits
            assert _f(terms, _mp(m)) <= _mp(fn.f.frac(hi)) <= _f(terms, _mp(m)) + mp.mpf(2) ** -80
            fmin = mp.mpf(-1) / 24
            slope = max(abs(mp.diff(lambda t: _f(terms, t), _mp(x))) for x in (a, b))
            bound = _f(terms, _mp(m)) - slope * _mp(b - a) / 2  # the mean-value form, |f'| at most its end values
            assert _mp(lo) <= fmin and abs(_mp(lo) - bound) <= mp.mpf(2) ** -80, (tbits, lo, bound)
            assert b - a <= max(b, 1) / (1 << tbits) or tbits == 1


@pytest.mark.parametrize("limit", [0, 3, 12])
def test_the_work_limit_gives_sound_bounds(limit, monkeypatch) -> None:
    """With MAX_NODES small every unresolved interval ends in the mean-value form over a wide interval: still never
    a wrong decision, and the enclosure still holds the infimum."""
    monkeypatch.setattr(cc, "MAX_NODES", limit)
    with mp.workdps(60):
        for s in (Q(1, 10**3), Q(-1, 10**3)):
            for terms, worst, nstat in _families(s)[2:]:
                for strict in (False, True):
                    d = cc.decide(terms, strict=strict)
                    _check(d, terms, strict, _mp(s), worst, nstat, tight=False)


# ---------------------------------------------------------------- issue 20, third round: the bounds no test reached
def test_exp_fixed_next_to_zero_against_mpmath() -> None:
    """_exp_fixed for |z| a few units of 2^-W: the Taylor loop stops after one or two terms, so the error budget
    3 n + 8 is at its smallest; the enclosure must still hold e^z 2^W (mpmath, 60 digits)."""
    with mp.workdps(60):
        for W in (16, 20, 21, 32, 64, 96):
            for Z in range(-40, 41):
                lo, hi = cc._exp_fixed(Z, W)
                true = mp.exp(mp.mpf(Z) / 2**W) * 2**W
                assert lo <= true <= hi and hi - lo <= 2, (W, Z, lo, hi)


def test_an_exact_value_with_an_inexact_slope_at_t0() -> None:
    """f = (x - 1 + 2e)^2 / 4 - e^2 with x = e^{-4t/19}, e = 2^-97: inf f = -e^2 (exactly) at x = 1 - 2e, just
    right of t = 0.  f(0) = 0 is exact at 96 bits, f'(0) = -8e/19 is not: its enclosure straddles 0, so the
    interval [0, b] must not be resolved as 'increasing from t = 0'.  Never holds; the enclosure holds -e^2."""
    e = Q(1, 1 << 97)
    terms = [(Q(1, 4) - e, 0), (-(Q(1, 2) - e), Q(4, 19)), (Q(1, 4), Q(8, 19))]
    assert [4 * c for c, _ in terms] == [1 - 4 * e, -2 * (1 - 2 * e), 1]  # (x - 1 + 2e)^2 - 4e^2, expanded by hand
    fn = cc._Fn(terms, 96)  # the path: f(0) exact, f'(0)'s enclosure straddles 0
    d0, f0 = fn.d1.at(fn.exps(Q(0))), fn.f.at(fn.exps(Q(0)))
    assert d0[0] < 0 < d0[1] and f0 == (0, 0)
    inf = -e * e
    with mp.workdps(150):
        for strict in (False, True):
            for d in (cc.decide(terms, strict=strict), cc._bnb(cc.normalise(terms), strict, 96)):
                assert d.status is not H and d.lo <= inf <= d.hi, (strict, d)
                if d.status is F:
                    assert d.witness_t is not None and _f(terms, _mp(d.witness_t)) <= _mp(d.witness_value_hi) <= 0


def test_a_maximum_on_the_first_interval_above_an_inexact_minimum_at_t0() -> None:
    """f = (1 - x)(17 x^2 + 22 x + 2) / 12, x = e^{-t}: f(0) = 0 is the only zero (f > 0 for t > 0), f rises to a
    maximum and falls to 1/6.  The coefficients 5/3, -5/12, -17/12 make f(0)'s enclosure straddle 0 at every
    precision, and the first interval [0, b] is concave around the maximum: its bound is min(f(a), f(b)) from below."""
    terms = [(Q(1, 6), 0), (Q(5, 3), 1), (Q(-5, 12), 2), (Q(-17, 12), 3)]
    # (1 - x)(17x^2 + 22x + 2) = 2 + 20x - 5x^2 - 17x^3, by hand
    assert [12 * c for c, _ in terms] == [2, 20, -5, -17]
    for shift in (Q(0), Q(-1, 10**12), Q(1, 10**12)):
        t = [(terms[0][0] + shift, 0)] + terms[1:]
        for strict in (False, True):
            d = cc.decide(t, strict=strict)
            assert d.lo <= shift <= d.hi, (shift, strict, d)
            truth = H if shift > 0 or (shift == 0 and not strict) else F
            assert d.status in (truth, N), (shift, strict, d)
            if d.status is F:
                assert d.witness_t is not None and _f(t, _mp(d.witness_t)) <= _mp(d.witness_value_hi)


# (c0, A, B, rho, MAX_NODES): f = c0 + A x + B x^2, x = e^{-rho t}, B > 0 < -A < 2B: inf = c0 - A^2 / (4B) at
# x = -A / (2B); the work limits are ones at which the give-up branch's midpoint and mean-value form decide
_GIVE_UP = [(Q(-5, 3), Q(-4), Q(35, 12), Q(1), n) for n in (5, 6, 7, 8)] + [(Q(5, 3), Q(-7, 12), Q(39, 4), Q(1, 2), 11)]


@pytest.mark.parametrize("c0, A, B, rho, limit", _GIVE_UP)
def test_the_give_up_bound_and_witness_against_the_closed_form(c0, A, B, rho, limit, monkeypatch) -> None:
    """With MAX_NODES small the intervals left give up with the mean-value form about their midpoint, and the best
    point seen may be such a midpoint: the enclosure still holds the exact infimum, a refutation carries a witness
    that replays, a proof is right."""
    monkeypatch.setattr(cc, "MAX_NODES", limit)
    terms = [(c0, 0), (A, rho), (B, 2 * rho)]
    inf = c0 - A * A / (4 * B)
    with mp.workdps(60):
        for strict in (False, True):
            d = cc.decide(terms, strict=strict)
            assert d.lo <= inf <= d.hi, (strict, d)
            assert d.status in ((H if inf > 0 else F), N), d
            if d.status is F:
                w, v = d.witness_t, d.witness_value_hi
                assert w is not None and _f(terms, _mp(w)) <= _mp(v) and (v <= 0 if strict else v < 0)


@pytest.mark.parametrize("terms, a, b, W, tbits", [
    ([(Q(2, 3), Q(2)), (Q(-1, 3), Q(1))], Q(1), Q(2), 96, 120),  # the bracket as narrow as f' allows at 96 bits
    ([(Q(21, 2), Q(2)), (Q(-2), Q(1))], Q(9, 8), Q(47, 16), 24, 60),
    ([(Q(17, 2), Q(2)), (Q(-2), Q(1))], Q(13, 8), Q(37, 16), 20, 60),
])
def test_refine_min_at_the_precision_limit(terms, a, b, W, tbits) -> None:
    """c2 e^{-2t} + c1 e^{-t}: one minimum at x = e^{-t} = -c1 / (2 c2), value -c1^2 / (4 c2).  With tbits beyond
    what W resolves, the bracket shrinks until f' is not separated from 0: it must still hold the minimiser."""
    (c2, _), (c1, _) = terms
    fmin = -c1 * c1 / (4 * c2)
    with mp.workdps(60):
        tstar = mp.log(_mp(-2 * c2 / c1))
        assert _mp(a) < tstar < _mp(b) < tstar + mp.log(2)  # f'' > 0 on [a, b] (x > x*/2)
        fn = cc._Fn(terms, W)
        lo, hi, m, ra, rb = cc._refine_min(fn, a, b, tbits)
        assert a <= ra < m < rb <= b and m == (ra + rb) / 2
        assert _mp(ra) <= tstar <= _mp(rb), (float(ra), float(rb), tstar)
        assert lo <= fmin and _f(terms, _mp(m)) <= _mp(fn.f.frac(hi))


@pytest.mark.parametrize("xs, limit", [(Q(1, 640), 3), (Q(1, 600), 3), (Q(1, 20), 4)])
def test_the_give_up_slope_bounds_a_steep_descent(xs, limit, monkeypatch) -> None:
    """f = 1 - x + x^4 / (4 xs^3), x = e^{-t/4}: a steep descent (the fast x^4 term) into the minimum 1 - 3 xs / 4
    at x = xs (by hand: P'(x) = -1 + x^3 / xs^3), then a slow rise to 1.  A wide interval holding the minimum gives
    up under the work limit; there f' ranges far more below 0 than above it, and the mean-value slope must be
    the larger of |f'|'s two enclosure ends."""
    monkeypatch.setattr(cc, "MAX_NODES", limit)
    terms = [(Q(1), 0), (Q(-1), Q(1, 4)), (1 / (4 * xs**3), Q(1))]
    inf = 1 - Q(3, 4) * xs
    for strict in (False, True):
        d = cc.decide(terms, strict=strict)
        assert d.lo <= inf <= d.hi and d.status in (H, N), (strict, d)


def test_refine_min_slope_with_a_wide_enclosure_at_the_right_end() -> None:
    """f = -4096 e^{-t/4096} + 2203 e^{-10t} + 2^88 e^{-128t} on [1, 2] (tbits = 0: the bracket is kept): f' =
    e^{-t/4096} - 22030 e^{-10t} - 2^95 e^{-128t} rises from -4e-4 at t = 1 to ~1 at once (the minimum sits just
    right of 1) and stays ~1, so f(3/2) is ~0.4 above the minimum.  The 2^88 e^{-128t} term is below 2^-96 on
    [1, 2], but at 96 bits its enclosure makes f'(2)'s 1/2 wide: the mean-value slope needs that end's upper value."""
    terms = [(Q(-4096), Q(1, 4096)), (Q(2203), Q(10)), (Q(2**88), Q(128))]
    a, b = Q(1), Q(2)
    with mp.workdps(60):
        # f'' = -e^{-t/4096} / 4096 + 220300 e^{-10t} + 2^102 e^{-128t} > -1/4096 + 220300 e^{-20} > 0 on [1, 2]
        assert mp.mpf(1) / 4096 < 220300 * mp.exp(-20)
        fn = cc._Fn(terms, 96)
        da, db = fn.d1.at(fn.exps(a)), fn.d1.at(fn.exps(b))
        assert da[1] < 0 < db[0] and fn.d1.frac(db[1] - db[0]) > Q(1, 4)  # the path: a wide enclosure at b
        lo, hi, m, ra, rb = cc._refine_min(fn, a, b, 0)
        assert a <= ra < m < rb <= b and m == (ra + rb) / 2
        fmin = min(_f(terms, _mp(a) + k * _mp(b - a) / 400) for k in range(401))  # >= the true minimum on [a, b]
        assert _mp(lo) <= fmin and _f(terms, _mp(m)) <= _mp(fn.f.frac(hi)), (float(lo), fmin)


def test_positive_everywhere_with_an_inexact_midpoint_value() -> None:
    """f = 2 (e^{-t} - 1/4)^2 + 2^47 e^{-128t} - e^{-2^48 t} / 2 > 0 for t >= 0 (2^47 e^{-128t} > e^{-2^48 t} / 2),
    inf f <= f(ln 4) < 2^47 / 4^128.  At 96 bits the two fast terms are below a unit near ln 4, but their
    enclosures are not: f's is 2^-49 wide upwards, f'' is 1/2 wide downwards (so the minimum is never isolated:
    the intervals around ln 4 give up at the smallest width).  The give-up bound must start from f(m)'s lower end."""
    terms = [(Q(1, 8), 0), (Q(-1), 1), (Q(2), 2), (Q(2) ** 47, 128), (Q(-1, 2), 2**48)]
    up = Q(2) ** 47 / Q(4) ** 128
    for strict in (False, True):
        for d in (cc.decide(terms, strict=strict), cc._bnb(cc.normalise(terms), strict, 96)):
            assert d.status in (H, N) and d.lo <= up and 0 <= d.hi, (strict, d)


@pytest.mark.parametrize("rho, R, delta, limit", [(Q(1, 1024), Q(64), Q(1, 64), n) for n in (5, 8, 11)]
                         + [(Q(1, 256), Q(16), Q(1, 16), 7)])
def test_the_give_up_radius_is_half_the_interval(rho, R, delta, limit, monkeypatch) -> None:
    """f' = e^{-rho t} - (1 - delta) e^{-R t} > 0 (e^{-rho t} >= e^{-R t}), f(0) = 0: f increases from its minimum 0 at
    t = 0, at once nearly at the slope 1 (R large, rho small).  Under the work limit the first interval [0, w]
    gives up; the mean-value form about w/2 must use the radius w/2 (f(0) = f(w/2) - ~w/2)."""
    monkeypatch.setattr(cc, "MAX_NODES", limit)
    cr, cR = -1 / rho, (1 - delta) / R  # f' = -rho cr e^{-rho t} - R cR e^{-R t}
    terms = [(-(cr + cR), 0), (cr, rho), (cR, R)]
    for strict in (False, True):
        d = cc.decide(terms, strict=strict)
        assert d.lo <= 0 <= d.hi and d.status in ((F if strict else H), N), (strict, d)
        if d.status is F:
            assert d.witness_t is not None and _f(terms, _mp(d.witness_t)) <= _mp(d.witness_value_hi) <= 0


def test_refine_min_slope_with_a_wide_enclosure_at_the_left_end() -> None:
    """f' = e^{-t/4096} (-1 + 16 (1 - 2 e^{-t})^6) + (a term below 2^-96 on [0.7, 1.7]): -1 at t = 0.7 (1 - 2e^{-0.7}
    ~ 0.007), flat, then rising late (the sixth power) through 0 near 1.69 to 0.045 at 1.7, so f(1.2) is ~0.4 above
    the minimum on [0.7, 1.7].  The last term, -15 2^71 e^{-2^20 t}, widens f''s enclosures upwards by 15/32 at
    both ends (tbits = 0: the bracket is kept): the mean-value radius needs the lower end of f'(0.7)."""
    from math import comb

    rho = Q(1, 4096)
    dd = [Q(15)] + [16 * comb(6, j) * Q(-2) ** j for j in range(1, 7)]  # f' = sum_j dd_j e^{-(rho + j) t}
    terms = [(-c / (rho + j), rho + j) for j, c in enumerate(dd)] + [(-15 * Q(2) ** 71, Q(2**20))]
    a, b = Q(7, 10), Q(17, 10)
    with mp.workdps(60):
        grid = [_mp(a) + k * _mp(b - a) / 400 for k in range(401)]

        def fp(t):
            return mp.fsum(-_mp(r * c) * mp.exp(-_mp(r) * t) for c, r in terms)

        assert abs(fp(_mp(a)) + 1) < mp.mpf(1) / 1000 and 0 < fp(_mp(b)) < mp.mpf(1) / 20
        for t in grid[::20]:  # the expansion, term by term, is the product form
            assert abs(fp(t) - mp.exp(-_mp(rho) * t) * (-1 + 16 * (1 - 2 * mp.exp(-t)) ** 6)) < mp.mpf(10) ** -40
        assert min(mp.fsum(_mp(r * r * c) * mp.exp(-_mp(r) * t) for c, r in terms) for t in grid) > 0  # f'' > 0
        fn = cc._Fn(terms, 96)
        da, db = fn.d1.at(fn.exps(a)), fn.d1.at(fn.exps(b))
        assert da[1] < 0 < db[0] and fn.d1.frac(da[1] - da[0]) > Q(7, 16)  # the path: a wide enclosure at a
        lo, hi, m, ra, rb = cc._refine_min(fn, a, b, 0)
        assert a <= ra < m < rb <= b and m == (ra + rb) / 2
        fmin = min(_f(terms, t) for t in grid)  # >= the true minimum on [a, b]
        assert _mp(lo) <= fmin and _f(terms, _mp(m)) <= _mp(fn.f.frac(hi)), (float(lo), fmin)


@pytest.mark.parametrize("terms", [
    [(Q(3, 63544) - Q(2, 7), 0), (Q(-1, 13), Q(5, 7)), (Q(94, 3), Q(10, 7))],
    [(Q(1, 20956), 0), (Q(-1, 13), Q(3, 2)), (Q(31), Q(3))],  # 20956 = 4 13^2 31: inf = 0, a tangency
])
def test_one_minimum_is_counted_once_at_a_coarse_precision(terms) -> None:
    """c0 + c1 x + c2 x^2, x = e^{-r t}, c1 < 0 < c2: one stationary point (x = -c1 / (2 c2)), inf = c0 - c1^2 / (4 c2)
    (-2/7 and 0, by hand).  At 20 bits f''s enclosures are wide: an interval whose right end
    has f' only not separated from 0 must not claim the minimum, or the interval that really isolates it counts it
    a second time (more than Descartes' bound: the checker's own guard raises)."""
    (c0, _), (c1, _), (c2, _) = terms
    inf = c0 - c1 * c1 / (4 * c2)
    assert cc.sign_changes([-r * c for c, r in cc.normalise(terms)]) == 1
    with mp.workdps(60):
        for strict in (False, True):
            d = cc._bnb(cc.normalise(terms), strict, 20)
            truth = H if inf > 0 or (inf == 0 and not strict) else F
            assert d.stationary <= 1 and d.lo <= inf <= d.hi and d.status in (truth, N), (strict, d)
            if d.status is F:
                w, v = d.witness_t, d.witness_value_hi
                assert w is not None and _f(terms, _mp(w)) <= _mp(v) and (v <= 0 if strict else v < 0)
