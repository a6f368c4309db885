"""Kill tests for the one-period map of the sampled loop (issue 20, ppmc_verify/checker/period.py).

Independent reference: a hand-built gain set without friction (B = 0), for which the period is polynomial and written
here in rationals from the plant e'' = b_true u + a - theta_d'' (ZOH, u held; a and theta_d'' linear over the period
up to the remainder inputs q1, q2), the observer updates of docs (Euler: phi = 1 - L h; Tustin: phi = (1 - L h/2) /
(1 + L h/2); exact hold: phi = e^{-L h}), the law u0 of (24) on the linear cell, sigma_i's constants of (11) and the
input bounds of the module docstring, each computed by hand.  The map's interval forms are evaluated at random
rational points and must contain the hand value within 2^-90.
"""

from __future__ import annotations

import copy
import math
import random
from fractions import Fraction as F

import pytest

from ppmc_verify.checker.discrete import Iv
from ppmc_verify.checker.period import PeriodMap
from ppmc_verify.errors import CertificateFormatError

# K_t = 3/2 * 2 * 1/30 = 1/10, b = K_t / J = 10; with the mismatch J_true = 5/4 J: b_true = 8
GS = {"plant": {"J": "1/100", "B": 0, "n_p": 2, "psi_f": "1/30", "inertia_error": "1/4", "i_max": 5},
      "controller": {"k1": 100, "k2": 20, "l1": 30, "l2": 4, "L": 50},
      "disturbance": {"delta0": 3, "delta1": 7}, "reference": {"amplitude": -2, "omega": 3},
      "initial": {"theta": "1/2", "omega": -1},
      "performance": {"p1": {"p0": 3, "p_inf": "1/10", "a": 2}, "p2": {"p0": 4, "p_inf": "1/5", "a": 5}}}
OPTS = {"rate_hz": 100, "velocity": "exact", "delay_samples": 0, "observer_current": "saturated",
        "current_bound_in_qp": False, "observer_discretisation": "euler", "inertia_mismatch": False}
H = F(1, 100)
TOL = F(1, 2 ** 90)


def pm(gs=None, **opts) -> PeriodMap:
    return PeriodMap(copy.deepcopy(gs or GS), {**OPTS, **opts})


def value(m: PeriodMap, form, pt) -> Iv:
    acc = Iv(0)
    for c, name in zip(form, m.V):
        acc = acc + c * pt.get(name, F(1) if name == "one" else F(0))
    return acc


def near(iv: Iv, x: F) -> bool:
    return iv.lo - TOL <= x <= iv.hi + TOL and iv.hi - iv.lo <= TOL


def points(m, n=6, seed=3):
    rng = random.Random(seed)
    for _ in range(n):
        yield {v: F(rng.randint(-999, 999), rng.randint(1, 97)) for v in m.V if v != "one"}


def test_bounds_inputs_states_and_constants_by_hand():
    m = pm()
    A, W, d1 = F(2), F(3), F(7)
    M2 = A * W ** 4  # beta_true = 0
    assert m.bounds == {"s": d1, "v": A * W, "alpha": A * W ** 2, "j": A * W ** 3,
                        "q1": d1 * H ** 3 / 4 + M2 * H ** 4 / 24, "q2": d1 * H ** 2 / 4 + M2 * H ** 3 / 6,
                        "cw": 0, "cf": H * A * W ** 3}
    assert m.inputs == ["s", "v", "alpha", "j", "q1", "q2", "cf"]  # cw = 0: exact velocity
    assert m.states == ["x1", "x2", "d_hat", "a"]
    assert m.V == m.states + ["u_sat", "u_cmd"] + m.inputs + ["one"]
    assert m.h == H and m.b == 10 and m.i_max == 5 and m.delta0 == 3 and m.delta1 == 7
    assert m.rem == H ** 3 / 6 * (d1 + A * W ** 3)
    assert m.eps == (3 - F(7, 50), F(7, 50), 50)
    assert m.sides == [{"p0": 3, "p_inf": F(1, 10), "a": 2, "c": 3 * (120 - 34 * 2 + 4), "base": 120 * F(1, 10)},
                       {"p0": 4, "p_inf": F(1, 5), "a": 5, "c": 4 * (120 - 34 * 5 + 25), "base": 120 * F(1, 5)}]
    assert m.x0 == [F(1, 2) + 2, -1, 0, 0]  # x1 = theta(0) - A (A = -2), x2 = omega(0), no d_hat, no load
    assert m.opts["rate_hz"] == 100


@pytest.mark.parametrize("mismatch, betat", [(False, F(1, 10)), (True, F(2, 25))])
def test_friction_enters_the_remainder_bounds_with_the_true_inertia(mismatch, betat):
    g = copy.deepcopy(GS)
    g["plant"]["B"] = "1/1000"  # beta = B / J = 1/10; J_true = 5/4 J: beta_true = 2/25
    m = pm(g, inertia_mismatch=mismatch)
    A, W, d1 = F(2), F(3), F(7)
    M2 = A * W ** 4 + betat * A * W ** 3
    assert m.bounds["q1"] == d1 * H ** 3 / 4 + M2 * H ** 4 / 24
    assert m.bounds["q2"] == d1 * H ** 2 / 4 + M2 * H ** 3 / 6
    assert m.bounds["cf"] == H * (A * W ** 3 + F(1, 10) * A * W ** 2)  # the nominal beta: the law's own model
    assert m.rem == H ** 3 / 6 * (d1 + A * W ** 3 + betat * A * W ** 2)


def test_backward_difference_adds_the_measured_velocity_and_its_reference_error():
    m = pm(velocity="backward_difference")
    assert m.states == ["x1", "x2", "w_meas", "d_hat", "a"]
    assert m.bounds["cw"] == H * 2 * 9 and "cw" in m.inputs
    for pt in points(m):
        # w_meas+ = (x1+ - x1) / h + cw
        x1n = value(m, m.succ[0], pt)
        assert near(value(m, m.succ[2], pt), (x1n.lo - pt["x1"]) / H + pt["cw"])
        # the law reads the measured velocity: u0 = (-k1 x1 - k2 w_meas + alpha - d_hat) / b (B = 0)
        assert near(value(m, m.u0, pt), (-100 * pt["x1"] - 20 * pt["w_meas"] + pt["alpha"] - pt["d_hat"]) / 10)


def test_a_load_free_reference_at_rest_has_no_inputs_but_s():
    g = copy.deepcopy(GS)
    g["reference"] = {"amplitude": 0, "omega": 0}
    m = pm(g)
    assert m.inputs == ["s", "q1", "q2"]  # v, alpha, j, cf vanish; q1, q2 keep delta1's part
    assert m.bounds["q1"] == 7 * H ** 3 / 4 and m.bounds["q2"] == 7 * H ** 2 / 4
    g["disturbance"]["delta1"] = 0
    assert pm(g).inputs == []


@pytest.mark.parametrize("mismatch", [False, True])
def test_the_period_without_friction_by_hand(mismatch):
    m = pm(inertia_mismatch=mismatch)
    b, bt = F(10), F(8) if mismatch else F(10)
    for pt in points(m):
        acc0, acc1 = pt["a"] - pt["alpha"], pt["s"] - pt["j"]  # beta = 0
        x1n = pt["x1"] + H * pt["x2"] + bt * H ** 2 / 2 * pt["u_sat"] + H ** 2 / 2 * acc0 + H ** 3 / 6 * acc1 + pt["q1"]
        x2n = pt["x2"] + bt * H * pt["u_sat"] + H * acc0 + H ** 2 / 2 * acc1 + pt["q2"]
        # Euler observer fed the saturated current: d+ = (1 - L h) d + L h ((x2+ - x2)/h - f - b u), f = -alpha
        dn = (1 - 50 * H) * pt["d_hat"] + 50 * H * ((x2n - pt["x2"]) / H + pt["alpha"] - b * pt["u_sat"])
        an = pt["a"] + H * pt["s"]
        for form, ref in zip(m.succ, [x1n, x2n, dn, an]):
            assert near(value(m, form, pt), ref), (mismatch, form, ref)
        u0 = (-100 * pt["x1"] - 20 * pt["x2"] + pt["alpha"] - pt["d_hat"]) / b
        assert near(value(m, m.u0, pt), u0)
        # sigma-parts of the law: E1 = [l1 l2 - k1, l1 + l2 - k2] = [20, 14]
        assert near(value(m, m.s_lin[0], pt), 20 * pt["x1"] + 14 * pt["x2"])
        assert near(value(m, m.s_lin[1], pt), -20 * pt["x1"] - 14 * pt["x2"])


@pytest.mark.parametrize("disc, phi, w", [("tustin", F(3, 5), F(1, 2)), ("exact-hold", None, F(1, 2))])
def test_the_other_observer_discretisations(disc, phi, w):
    m = pm(observer_discretisation=disc)
    ix = m.V.index("d_hat")
    c = m.succ[m.states.index("d_hat")][ix]
    if phi is None:  # e^{-L h} = e^{-1/2}
        assert c.lo <= F(math.exp(-0.5)) * (1 + F(1, 10 ** 15)) and c.hi >= F(math.exp(-0.5)) * (1 - F(1, 10 ** 15))
        assert c.hi - c.lo < F(1, 2 ** 80)
        phi = (c.lo + c.hi) / 2
    else:
        assert c.lo == c.hi == phi
    b = F(10)
    for pt in points(m, 3):
        acc0, acc1 = pt["a"] - pt["alpha"], pt["s"] - pt["j"]
        x2n = pt["x2"] + b * H * pt["u_sat"] + H * acc0 + H ** 2 / 2 * acc1 + pt["q2"]
        f, fn = -pt["alpha"], -pt["alpha"] - pt["cf"]
        dn = phi * pt["d_hat"] + (1 - phi) * ((x2n - pt["x2"]) / H - w * fn + (w - 1) * f - b * pt["u_sat"])
        got = value(m, m.succ[m.states.index("d_hat")], pt)
        assert got.lo - F(1, 2 ** 60) * (1 + abs(dn)) <= dn <= got.hi + F(1, 2 ** 60) * (1 + abs(dn))


@pytest.mark.parametrize("cur, inqp, states", [
    ("saturated", False, ["x1", "x2", "d_hat", "u_prev_sat", "a"]),
    ("commanded", False, ["x1", "x2", "d_hat", "u_prev", "u_prev_sat", "a"]),
    ("commanded", True, ["x1", "x2", "d_hat", "u_prev_sat", "a"]),
])
def test_a_delay_splits_the_hold_by_hand(cur, inqp, states):
    tau = F(1, 4)
    m = pm(delay_samples="1/4", observer_current=cur, current_bound_in_qp=inqp)
    assert m.states == states
    b = F(10)
    for pt in points(m, 3):
        acc0, acc1 = pt["a"] - pt["alpha"], pt["s"] - pt["j"]
        ps, us = pt["u_prev_sat"], pt["u_sat"]
        # u_prev_sat for tau h, then u_sat for (1 - tau) h
        gp0 = b * (tau * H) ** 2 / 2 + (1 - tau) * H * b * tau * H
        x1n = pt["x1"] + H * pt["x2"] + gp0 * ps + b * ((1 - tau) * H) ** 2 / 2 * us + H ** 2 / 2 * acc0 \
            + H ** 3 / 6 * acc1 + pt["q1"]
        x2n = pt["x2"] + b * tau * H * ps + b * (1 - tau) * H * us + H * acc0 + H ** 2 / 2 * acc1 + pt["q2"]
        assert near(value(m, m.succ[0], pt), x1n) and near(value(m, m.succ[1], pt), x2n)
        if cur == "saturated":
            u_obs = tau * ps + (1 - tau) * us
        elif inqp:
            u_obs = tau * ps + (1 - tau) * us
        else:
            u_obs = tau * pt["u_prev"] + (1 - tau) * pt["u_cmd"]
        dn = (1 - 50 * H) * pt["d_hat"] + 50 * H * ((x2n - pt["x2"]) / H + pt["alpha"] - b * u_obs)
        assert near(value(m, m.succ[m.states.index("d_hat")], pt), dn)
        assert near(value(m, m.succ[m.states.index("u_prev_sat")], pt), us)
        if "u_prev" in states:
            assert near(value(m, m.succ[m.states.index("u_prev")], pt), pt["u_cmd"])


def test_the_commanded_observer_without_delay_reads_the_command():
    for inqp, u in ((False, "u_cmd"), (True, "u_sat")):
        m = pm(observer_current="commanded", current_bound_in_qp=inqp)
        for pt in points(m, 2):
            x2n = pt["x2"] + 10 * H * pt["u_sat"] + H * (pt["a"] - pt["alpha"]) + H ** 2 / 2 * (pt["s"] - pt["j"]) \
                + pt["q2"]
            dn = (1 - 50 * H) * pt["d_hat"] + 50 * H * ((x2n - pt["x2"]) / H + pt["alpha"] - 10 * pt[u])
            assert near(value(m, m.succ[2], pt), dn)


@pytest.mark.parametrize("delay", [0, "1/4"])
def test_the_intersample_vertices_by_hand(delay):
    m = pm(delay_samples=delay)
    h2 = H * H / 2
    corners = [(0, 0)] + ([(h2, 0)] if delay else []) + [(0, h2)]
    assert len(m.vertices) == 2 * len(corners)
    k = 0
    for g1 in (0, H):
        for cp, cu in corners:
            form, rem = m.vertices[k]
            k += 1
            assert rem == (0 if (g1, cp, cu) == (0, 0, 0) else m.rem)
            for pt in points(m, 2):
                ps = pt.get("u_prev_sat", 0)
                ref = pt["x1"] + g1 * pt["x2"] + 10 * cp * ps + 10 * cu * pt["u_sat"] + (cp + cu) * (pt["a"] - pt["alpha"])
                assert near(value(m, form, pt), ref)


def test_on_linear_cell_substitutes_the_law_by_hand():
    m = pm()
    cols = m.states + m.inputs
    u0 = {v: m.u0[m.V.index(v)] for v in cols}
    form = [Iv(0)] * len(m.V)
    form[m.V.index("x1")] = Iv(2)
    form[m.V.index("u_sat")] = Iv(0, 3)  # an interval coefficient that touches 0 is still substituted
    form[m.V.index("u_cmd")] = Iv(-1, 0)
    out = m.on_linear_cell(form)
    assert len(out) == len(cols)
    for v, got in zip(cols, out):
        ref = (Iv(2) if v == "x1" else Iv(0)) + Iv(0, 3) * u0[v] + Iv(-1, 0) * u0[v]
        assert (got.lo, got.hi) == (ref.lo, ref.hi), v
    bad = list(form)
    bad[m.V.index("one")] = Iv(0, 1)
    with pytest.raises(CertificateFormatError) as e:
        m.on_linear_cell(bad)
    assert str(e.value) == "internal: a period form has a constant term"


@pytest.mark.parametrize("path, value, mismatch", [
    ("plant.psi_f", 0, False), ("plant.J", 0, False), ("plant.J", "-1/100", False), ("plant.B", -1, False),
    ("plant.inertia_error", -1, True), ("plant.inertia_error", "-3/2", True),
])
def test_plant_parameters_must_be_positive(path, value, mismatch):
    g = copy.deepcopy(GS)
    sec, key = path.split(".")
    g[sec][key] = value
    with pytest.raises(CertificateFormatError) as e:
        pm(g, inertia_mismatch=mismatch)
    assert str(e.value) == "certificate: gainset plant parameters must be positive"


def test_the_nominal_inertia_error_is_ignored_without_the_mismatch():
    g = copy.deepcopy(GS)
    g["plant"]["inertia_error"] = -1  # J_true = 0 only if the mismatch is modelled
    assert pm(g).b == 10


@pytest.mark.parametrize("side, key, value", [("p1", "p0", 0), ("p2", "p_inf", 0), ("p1", "a", 0), ("p2", "a", -1)])
def test_envelope_parameters_must_be_positive(side, key, value):
    g = copy.deepcopy(GS)
    g["performance"][side][key] = value
    with pytest.raises(CertificateFormatError) as e:
        pm(g)
    assert str(e.value) == f"certificate: gainset.performance.{side}: p0, p_inf, a must be > 0"


@pytest.mark.parametrize("disc, phi", [("tustin", F(3, 5)), ("euler", F(1, 2))])
def test_the_observer_with_friction_by_hand(disc, phi):
    # B = 1/1000: beta = 1/10; f = -beta w - (alpha + beta v) now, f+ = -beta w+ - (alpha + beta v) - cf (Tustin: w = 1/2)
    g = copy.deepcopy(GS)
    g["plant"]["B"] = "1/1000"
    m = pm(g, observer_discretisation=disc)
    beta, w = F(1, 10), (F(1, 2) if disc == "tustin" else F(0))
    for pt in points(m, 3):
        x2n = value(m, m.succ[1], pt)  # the plant's row (checked by hand above and against simulation elsewhere)
        assert x2n.hi - x2n.lo < F(1, 2 ** 60)
        x2n = (x2n.lo + x2n.hi) / 2
        gn = pt["alpha"] + beta * pt["v"]
        f, fn = -beta * pt["x2"] - gn, -beta * x2n - gn - pt["cf"]
        dn = phi * pt["d_hat"] + (1 - phi) * ((x2n - pt["x2"]) / H - w * fn + (w - 1) * f - 10 * pt["u_sat"])
        got = value(m, m.succ[2], pt)
        assert got.lo - F(1, 2 ** 50) <= dn <= got.hi + F(1, 2 ** 50)
        assert near(value(m, m.u0, pt), (-100 * pt["x1"] - 20 * pt["x2"] - f - pt["d_hat"]) / 10)


def test_envelope_parameters_below_one_are_accepted():
    g = copy.deepcopy(GS)
    g["performance"]["p1"].update(p0="1/2", a="1/2")
    g["performance"]["p2"].update(p0="1/3", p_inf="1/7", a="1/100")
    m = pm(g)
    assert [(s["p0"], s["p_inf"], s["a"]) for s in m.sides] == [(F(1, 2), F(1, 10), F(1, 2)),
                                                                (F(1, 3), F(1, 7), F(1, 100))]
    assert m.sides[0]["c"] == F(1, 2) * (120 - 34 * F(1, 2) + F(1, 4))
