"""Mutation testing of checker/conditions.py (issue 20): its helpers against hand values, its decisions on
exponential sums whose infimum is known in closed form, and its rows' JSON shape."""

from __future__ import annotations

import copy
import json
import math
from fractions import Fraction as Q
from pathlib import Path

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
