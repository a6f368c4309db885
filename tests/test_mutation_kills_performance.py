"""Kill tests for the actuator-authority counterexample checker (issue 20, ppmc_verify/checker/performance.py).

Independent references: a hand-built plant with J = 1, B = 0 (beta = 0: the comparison system is polynomial and
its solution is written here in rationals), the same plant with B = 1 against a fine RK4 solve in floats, e^{-x}
from ``decimal`` at 50 digits, and W's rules applied by hand to profiles on and just past their edges.
"""

from __future__ import annotations

import copy
import math
from decimal import Decimal, getcontext
from fractions import Fraction as F

import pytest

from ppmc_verify.checker import performance as perf
from ppmc_verify.checker.discrete import TAYLOR_BITS
from ppmc_verify.checker.discrete import Iv
from ppmc_verify.errors import CertificateFormatError
from ppmc_verify.status import Status

from conftest import edited_at

# K_t = 3/2 n_p psi_f = 3/2 * 1 * (2/3) = 1; J_true = J = 1; b_true = 1; c = b_true i_max = 1; delta0 = 10, delta1 = 100
G0 = {"plant": {"model": "pmsm", "J": 1, "B": 0, "n_p": 1, "psi_f": "2/3", "inertia_error": 0, "i_max": 1},
      "disturbance": {"delta0": 10, "delta1": 100}, "reference": {"amplitude": 0, "omega": 0},
      "initial": {"theta": 0, "omega": 0},
      "performance": {"p1": {"p0": 1, "p_inf": "1/2", "a": 1}, "p2": {"p0": 2, "p_inf": "1/4", "a": 3}}}
RAMP = [["0", "0"], ["1/10", "10"]]  # slope 100 = J delta1 and |T_L| = 10 = J delta0: both on the edge of W


def gs(**upd) -> dict:
    g = copy.deepcopy(G0)
    for dotted, v in upd.items():
        g = edited_at(g, tuple(dotted.split("__")), v)
    return g


def hand_vy(sigma_T: F, t: F) -> tuple[F, F]:
    """beta = 0, c = 1, alpha = sigma T_L: ramp to sigma_T at 1/10, then held (the profile RAMP scaled)."""
    s = sigma_T * 10  # slope of alpha
    t1 = min(t, F(1, 10))
    v, y = t1 - s * t1 ** 2 / 2, t1 ** 2 / 2 - s * t1 ** 3 / 6
    tau = t - t1
    if tau > 0:
        c = 1 - sigma_T
        v, y = v + c * tau, y + v * tau + c * tau ** 2 / 2
    return v, y


def dexp(x: F) -> Decimal:
    getcontext().prec = 50
    return (-(Decimal(x.numerator) / Decimal(x.denominator))).exp()


# ---------------------------------------------------------------- exp_neg and the outward rounding
@pytest.mark.parametrize("x", [F(0), F(1, 3), F(1, 2), F(1), F(3, 2), F(2), F(5, 2), F(4), F(7), F(30), F(100)])
def test_exp_neg_encloses_e_to_the_minus_x_tightly(x):
    e = perf.exp_neg(x)
    ref = dexp(x)
    assert Decimal(e.lo.numerator) / Decimal(e.lo.denominator) <= ref <= Decimal(e.hi.numerator) / Decimal(e.hi.denominator)
    assert e.lo >= 0
    assert e.hi - e.lo <= F(1, 2 ** 80) * max(1, 1)  # tight: far below anything a decision here depends on
    if x == 0:
        assert e.lo <= 1 <= e.hi


def test_exp_neg_refuses_a_negative_argument():
    with pytest.raises(CertificateFormatError) as exc:
        perf.exp_neg(F(-1, 2))
    assert str(exc.value).startswith("exp_neg needs x >= 0, got -")


@pytest.mark.parametrize("q", [F(1, 3), F(-1, 3), F(2, 7), F(-5, 3), F(0), F(1, 2 ** 200)])
def test_round_out_rounds_outward_to_the_grid(q):
    s = 2 ** TAYLOR_BITS
    r = perf._round_out(Iv(q, q))
    assert r.lo <= q <= r.hi
    assert (r.lo * s).denominator == 1 and (r.hi * s).denominator == 1
    assert r.hi - r.lo <= F(1, s)
    r2 = perf._round_out(Iv(q - 1, q + 1))
    assert r2.lo <= q - 1 and r2.hi >= q + 1 and r2.hi - r2.lo <= 2 + F(2, s)


# ---------------------------------------------------------------- the plant's numbers
def test_plant_numbers_by_hand():
    g = gs(plant__J="1/2", plant__B="1/4", plant__inertia_error="1/2", plant__n_p=2, plant__psi_f="1/3",
           plant__i_max=3, disturbance__delta0=7, disturbance__delta1=11)
    P = perf.plant_numbers(g)
    # J_true = 3/2 * 1/2 = 3/4; K_t = 3/2 * 2 * 1/3 = 1
    assert P == {"J_true": F(3, 4), "beta": F(1, 3), "b_true": F(4, 3), "i_max": F(3), "delta0": F(7),
                 "delta1": F(11)}


@pytest.mark.parametrize("plant", [{"model": "generic"}, None, 5, {"J": 1}])
def test_plant_numbers_needs_the_pmsm_model(plant):
    g = copy.deepcopy(G0)
    g["plant"] = plant
    with pytest.raises(CertificateFormatError) as exc:
        perf.plant_numbers(g)
    assert str(exc.value) == "gainset.plant.model must be 'pmsm' (the authority bound needs K_t and i_max)"


# ---------------------------------------------------------------- W
@pytest.mark.parametrize("knots, ok, needle", [
    ([(F(0), F(0))], True, ""),
    ([(F(0), F(0)), (F(1, 10), F(10))], True, ""),  # both edges of W exactly
    ([(F(0), F(0)), (F(1, 10), F(-10)), (F(2, 10), F(0))], True, ""),
    ([], False, "the profile must start at (t, T_L) = (0, 0): T_L(0) = 0"),
    ([(F(0), F(1, 1000))], False, "the profile must start at (t, T_L) = (0, 0): T_L(0) = 0"),
    ([(F(1, 1000), F(0))], False, "the profile must start at (t, T_L) = (0, 0): T_L(0) = 0"),
    ([(F(0), F(0)), (F(0), F(0))], False, "knot times must increase strictly (0 then 0)"),
    ([(F(0), F(0)), (F(1, 10), F(1)), (F(1, 20), F(1))], False, "knot times must increase strictly"),
    ([(F(0), F(0)), (F(1, 10), F(10) + F(1, 10**6))], False, "|dT_L/dt| = 100.00001 on [0, 0.1] s exceeds J_true "
                                                           "delta1 = 100 N m/s"),
    ([(F(0), F(0)), (F(1, 10), F(-10) - F(1, 10**6))], False, "exceeds J_true delta1"),
    ([(F(0), F(0)), (F(1, 10), F(5)), (F(2, 10), F(15) + F(1, 10**5))], False,  # the second piece is too steep
     "|dT_L/dt| = 100.0001 on [0.1, 0.2] s exceeds J_true delta1 = 100 N m/s"),
    ([(F(0), F(0)), (F(1, 10), F(10)), (F(1), F(10) + F(1, 10**6))], False,
     "|T_L| reaches 10.000001 > J_true delta0 = 10 N m"),
    ([(F(0), F(0)), (F(1, 10), F(-10)), (F(1), F(-10) - F(1, 10**6))], False, "|T_L| reaches 10.000001"),
])
def test_profile_in_W_by_hand(knots, ok, needle):
    res, detail = perf.profile_in_W(knots, F(1), F(10), F(100))
    assert res is ok, detail
    assert needle in detail
    if needle.startswith(("the profile", "|dT_L/dt|")):
        assert detail == needle
    if ok:
        worst = max(abs(T) for _, T in knots)
        assert detail == (f"T_L(0) = 0, |T_L| <= {float(worst):.9g} <= J_true delta0 = 10 N m, every slope within "
                          "J_true delta1 = 100 N m/s (exact)")


def test_W_scales_with_the_true_inertia():
    knots = [(F(0), F(0)), (F(1, 10), F(20))]  # slope 200, |T_L| 20: in W for J_true = 2, not for J_true = 1
    assert perf.profile_in_W(knots, F(2), F(10), F(100))[0]
    assert not perf.profile_in_W(knots, F(1), F(20), F(200) - 1)[0]
    assert not perf.profile_in_W(knots, F(1), F(20) - F(1, 10**9), F(200))[0]


# ---------------------------------------------------------------- the comparison system
@pytest.mark.parametrize("tau", [F(0), F(1, 10), F(1, 2), F(1)])
def test_piece_without_friction_is_the_polynomial(tau):
    v0, y0, c0, s = F(1, 3), F(-2, 7), F(5), F(40)
    v, y = perf._piece(v0, y0, c0, s, F(0), tau)
    assert v == v0 + c0 * tau - s * tau ** 2 / 2
    assert y == y0 + v0 * tau + c0 * tau ** 2 / 2 - s * tau ** 3 / 6


def rk4(v0, y0, c0, s, beta, tau, n=4000):
    h, v, y, t = tau / n, v0, y0, 0.0

    def f(t, v):
        return -beta * v + c0 - s * t
    for _ in range(n):
        k1 = f(t, v)
        k2 = f(t + h / 2, v + h / 2 * k1)
        k3 = f(t + h / 2, v + h / 2 * k2)
        k4 = f(t + h, v + h * k3)
        l1, l2, l3, l4 = v, v + h / 2 * k1, v + h / 2 * k2, v + h * k3
        v, y, t = v + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4), y + h / 6 * (l1 + 2 * l2 + 2 * l3 + l4), t + h
    return v, y


@pytest.mark.parametrize("v0, y0, c0, s, beta, tau", [
    (F(1, 3), F(-2, 7), F(5), F(40), F(1), F(1, 2)), (F(-1), F(1, 5), F(2), F(-3), F(1, 4), F(2)),
    (F(0), F(0), F(1), F(100), F(3), F(1, 10)), (F(2), F(1), F(0), F(0), F(5, 2), F(3, 2)),
    (F(1, 2), F(0), F(1), F(2), F(1, 3), F(1)),
])
def test_piece_with_friction_against_rk4(v0, y0, c0, s, beta, tau):
    v, y = perf._piece(v0, y0, c0, s, beta, tau)
    rv, ry = rk4(float(v0), float(y0), float(c0), float(s), float(beta), float(tau))
    assert math.isclose(float(v), rv, rel_tol=1e-9, abs_tol=1e-10)
    assert math.isclose(float(y), ry, rel_tol=1e-9, abs_tol=1e-10)


@pytest.mark.parametrize("sigma_T, t", [(F(10), F(6, 10)), (F(10), F(1, 20)), (F(10), F(1, 10)), (F(10), F(2)),
                                        (F(-10), F(6, 10)), (F(5), F(3, 10))])
def test_authority_bound_without_friction_by_hand(sigma_T, t):
    for sigma in (1, -1):
        knots = [(F(0), F(0)), (F(1, 10), sigma * sigma_T)]
        assert perf.authority_bound(G0, knots, sigma, t) == hand_vy(sigma_T, t)


def test_authority_bound_starts_from_the_initial_state_with_its_sign():
    g = gs(initial__theta="1/5", initial__omega="-3/7")
    knots = [(F(0), F(0))]  # no load: v = omega0 sigma + t, y = theta0 sigma + omega0 sigma t + t^2/2
    t = F(1, 2)
    for sigma in (1, -1):
        v0, y0 = sigma * F(-3, 7), sigma * F(1, 5)
        assert perf.authority_bound(g, knots, sigma, t) == (v0 + t, y0 + v0 * t + t ** 2 / 2)


def test_authority_bound_with_friction_against_rk4_over_the_pieces():
    g = gs(plant__B=1)  # beta = 1
    knots = [(F(0), F(0)), (F(1, 10), F(8)), (F(3, 10), F(-2)), (F(1, 2), F(3))]
    for t in (F(1, 20), F(2, 10), F(4, 10), F(1)):
        v, y = perf.authority_bound(g, knots, 1, t)
        # RK4 of v' = -v + 1 - T_L(t), y' = v, T_L piecewise linear through the knots, held after the last
        kt = [(float(a), float(b)) for a, b in knots]

        def T(x):
            for (ta, Ta), (tb, Tb) in zip(kt, kt[1:]):
                if x <= tb:
                    return Ta + (Tb - Ta) * (x - ta) / (tb - ta)
            return kt[-1][1]
        n, vv, yy, x = 20000, 0.0, 0.0, 0.0
        h = float(t) / n
        for _ in range(n):
            f = lambda xx, w: -w + 1 - T(xx)  # noqa: E731
            k1 = f(x, vv)
            k2 = f(x + h / 2, vv + h / 2 * k1)
            k3 = f(x + h / 2, vv + h / 2 * k2)
            k4 = f(x + h, vv + h * k3)
            yy += h / 6 * (vv + 2 * (vv + h / 2 * k1) + 2 * (vv + h / 2 * k2) + vv + h * k3)
            vv += h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            x += h
        assert math.isclose(float(v), vv, rel_tol=1e-6, abs_tol=1e-8), (t, float(v), vv)
        assert math.isclose(float(y), yy, rel_tol=1e-6, abs_tol=1e-8), (t, float(y), yy)


# ---------------------------------------------------------------- the counterexample's decision
def cx(sigma=1, t_star="3/5", prof=None):
    p = prof if prof is not None else [[t, str(sigma * F(T))] for t, T in RAMP]
    return {"load_profile": p, "sigma": sigma, "t_star": t_star}


def test_the_hand_ramp_refutes_the_envelope_forever():
    # y(3/5) = -7/600 - 1/5 - 9/8 = -1.33667; p1(3/5) = e^-0.6 + 1/2 = 1.04881: bound -0.288 < 0
    res = perf.verify_authority_counterexample(G0, cx())
    assert res.status is Status.HOLDS and res.kind == "authority-counterexample", res.message
    assert [c.name for c in res.checks] == ["load in W", "t* > 0", "outside the envelope at t*"]
    assert res.checks[0].detail == ("T_L(0) = 0, |T_L| <= 10 <= J_true delta0 = 10 N m, every slope within "
                                    "J_true delta1 = 100 N m/s (exact)")
    assert res.checks[1].detail == "t* = 0.6 s"
    assert res.notes == ("for all t >= t*: the velocity bound stays <= 0 (b_true i_max <= the held load "
                         "acceleration), so the error stays outside",)
    assert res.covers == perf.COVERS_AUTHORITY
    # p2 = 2 e^{-3t} + 1/4 on the other side: y(3/5) + p2(3/5) = -1.33667 + 0.58060 < 0
    res = perf.verify_authority_counterexample(G0, cx(sigma=-1))
    assert res.success, res.message


@pytest.mark.parametrize("t_star", ["1/5", "1/10", "1/20"])
def test_too_early_a_time_is_no_proof(t_star):
    # t* = 1/5: y = -7/600 - 1/25 - 9/200 = -0.0967, p1 = e^-0.2 + 1/2 = 1.3187 > 0.0967
    res = perf.verify_authority_counterexample(G0, cx(t_star=t_star))
    assert not res.success and res.failing == "outside the envelope at t*"
    assert res.notes == ("at t* (not claimed for all later t)",)


def test_the_bound_uses_each_side_its_own_envelope():
    # at t* = 0.45: y = -7/600 - 0.35 * 0.4 - 4.5 * 0.35^2 = -0.70292; p1 = e^-0.45 + 1/2 = 1.1376 (no proof),
    # p2 = 2 e^-1.35 + 1/4 = 0.76853 (no proof); at 0.5: y = -0.87167, p2 = 0.69626 (proof), p1 = 1.1065 (none)
    assert not perf.verify_authority_counterexample(G0, cx(sigma=1, t_star="1/2")).success
    assert perf.verify_authority_counterexample(G0, cx(sigma=-1, t_star="1/2")).success
    assert not perf.verify_authority_counterexample(G0, cx(sigma=-1, t_star="9/20")).success


def test_the_reference_amplitude_counts_with_its_magnitude():
    # |A| = 1/4 moves the bound at t* = 0.6 from -0.288 to -0.038 (proof); |A| = 1/2 to +0.212 (none), either sign
    for A, ok in (("1/4", True), ("-1/4", True), ("1/2", False), ("-1/2", False)):
        res = perf.verify_authority_counterexample(gs(reference__amplitude=A), cx())
        assert res.success is ok, (A, res.message)


def test_the_load_must_lie_in_W():
    steep = [["0", "0"], ["1/10", "10.001"]]
    res = perf.verify_authority_counterexample(G0, cx(prof=steep))
    assert not res.success and res.failing == "load in W"
    assert [c.name for c in res.checks] == ["load in W", "t* > 0"]  # no bound computed for a load outside W
    # the same profile in W of a plant with twice the inertia is a proof again (W scales with J_true)
    big = gs(plant__J=2, plant__psi_f="4/3")  # b_true = 1 still
    assert perf.verify_authority_counterexample(big, cx(prof=[["0", "0"], ["1/10", "20"]])).success
    assert not perf.verify_authority_counterexample(G0, cx(prof=[["0", "0"], ["1/10", "20"]])).success


@pytest.mark.parametrize("t_star", ["0", "-1/2"])
def test_t_star_must_be_positive(t_star):
    res = perf.verify_authority_counterexample(G0, cx(t_star=t_star))
    assert not res.success and res.failing == "t* > 0"
    assert [c.name for c in res.checks] == ["load in W", "t* > 0"]
    assert res.kind == "authority-counterexample" and res.covers == perf.COVERS_AUTHORITY


def test_every_result_names_its_kind_and_what_it_covers():
    for c in (cx(), cx(t_star="1/5"), cx(prof=[["0", "0"], ["1/10", "10.001"]])):
        res = perf.verify_authority_counterexample(G0, c)
        assert res.kind == "authority-counterexample" and res.covers == perf.COVERS_AUTHORITY


def test_the_envelope_check_says_which_side_and_the_numbers():
    # sigma = +1, t* = 3/5: sigma e <= y = -7/600 - 1/5 - 9/8; p1_hi = e^-0.6 + 1/2 (to 9 digits)
    y = F(-7, 600) - F(1, 5) - F(9, 8)
    res = perf.verify_authority_counterexample(G0, cx())
    assert res.checks[2].detail == (f"sigma e(t*) <= {float(y):.9g} rad < -p1(t*) >= -{math.exp(-0.6) + 0.5:.9g} rad: "
                                    "e(t*) < -p1(t*)")
    res = perf.verify_authority_counterexample(G0, cx(sigma=-1))
    assert res.checks[2].detail == (f"sigma e(t*) <= {float(y):.9g} rad < -p2(t*) >= -{2 * math.exp(-1.8) + 0.25:.9g} "
                                    "rad: e(t*) > p2(t*)")
    # |A| = 1/4 enters the printed bound of sigma e(t*) too
    res = perf.verify_authority_counterexample(gs(reference__amplitude="-1/4"), cx())
    assert res.checks[2].detail.startswith(f"sigma e(t*) <= {float(y + F(1, 4)):.9g} rad < -p1(t*)")


def test_a_bound_between_0_and_1_is_no_proof_and_no_forever():
    # sigma = +1, t* = 9/20: y = -0.70292, p1 = e^-0.45 + 1/2 = 1.13763: bound 0.4347 (every "forever" condition holds)
    y = F(-7, 600) - F(35, 100) * F(4, 10) - F(9, 2) * F(35, 100) ** 2
    res = perf.verify_authority_counterexample(G0, cx(t_star="9/20"))
    assert not res.success
    assert res.checks[2].detail == (f"the bound sigma theta(t*) + |A| + p1(t*) = {float(y) + math.exp(-0.45) + 0.5:.6g} "
                                    "rad is not < 0 (no proof at this t*)")
    assert res.notes == ("at t* (not claimed for all later t)",)


def test_forever_holds_with_the_velocity_bound_exactly_zero():
    # omega(0) = 49/10 makes v(3/5) = 4.9 - 0.4 - 9/2 = 0 exactly; theta(0) = -5 keeps the proof (y = -3.3967)
    g = gs(initial__omega="49/10", initial__theta=-5)
    v, _ = perf.authority_bound(g, [(F(0), F(0)), (F(1, 10), F(10))], 1, F(3, 5))
    assert v == 0
    r = perf.verify_authority_counterexample(g, cx())
    assert r.success and r.notes[0].startswith("for all t >= t*"), r.message
    # omega(0) = 27/5: v(3/5) = 1/2 > 0: still a proof at t*, but the error may come back: no "forever"
    r = perf.verify_authority_counterexample(gs(initial__omega="27/5", initial__theta=-5), cx())
    assert r.success and r.notes == ("at t* (not claimed for all later t)",), r.message


def test_forever_compares_b_true_i_max_with_the_held_load_acceleration():
    # J = 2, K_t = 1: b_true = 1/2, i_max = 2: b_true i_max = 1; held T_L = 3/2: acceleration 3/4 < 1: only at t*
    # (b_true / i_max = 1/4 or T_L J = 3 would both claim "forever")
    g = gs(plant__J=2, plant__i_max=2)
    prof = [["0", "0"], ["1/10", "20"], ["3/5", "20"], ["7/10", "3/2"]]
    r = perf.verify_authority_counterexample(g, cx(prof=prof, t_star="3/4"))
    assert r.success and r.notes == ("at t* (not claimed for all later t)",), r.message
    prof[-1][1] = "2"  # acceleration 1 = b_true i_max: forever
    r = perf.verify_authority_counterexample(g, cx(prof=prof, t_star="3/4"))
    assert r.success and r.notes[0].startswith("for all t >= t*"), r.message


def test_forever_needs_the_held_load_above_the_authority_and_t_star_past_the_last_knot():
    # held sigma T_L = 1 = b_true i_max: still "forever" (<=); held 1/2 < 1: only at t*
    # down to sigma T_L = 1 = c at 1/5: v(1/5) = -0.4 + 0.1 - 0.55 = -0.85 and v' = 0 after: y(3) = -2.42 < -p1(3)
    prof = [["0", "0"], ["1/10", "10"], ["1/5", "1"]]
    res = perf.verify_authority_counterexample(G0, cx(prof=prof, t_star="3"))
    assert res.success and res.notes[0].startswith("for all t >= t*"), res.message
    prof2 = [["0", "0"], ["1/10", "10"], ["3/5", "10"], ["7/10", "1"]]
    r = perf.verify_authority_counterexample(G0, cx(prof=prof2, t_star="3/4"))
    assert r.success and r.notes[0].startswith("for all t >= t*"), r.message
    prof3 = [["0", "0"], ["1/10", "10"], ["3/5", "10"], ["3/4", "1/2"]]
    r = perf.verify_authority_counterexample(G0, cx(prof=prof3, t_star="3/4"))
    assert r.success and r.notes == ("at t* (not claimed for all later t)",), r.message
    # t* before the last knot: only at t*
    prof4 = [["0", "0"], ["1/10", "10"], ["1", "10"]]
    r = perf.verify_authority_counterexample(G0, cx(prof=prof4, t_star="3/5"))
    assert r.success and r.notes == ("at t* (not claimed for all later t)",), r.message
    r = perf.verify_authority_counterexample(G0, cx(prof=prof4, t_star="1"))
    assert r.success and r.notes[0].startswith("for all t >= t*"), r.message


def test_forever_needs_a_nonpositive_velocity_bound():
    # omega(0) = 20 pushes v above 0 at t* = 1/2: v = 20 + 0.1 - 0.5 - 9 * 0.4 = 16; y ... positive: no proof at all;
    # theta(0) = -30 keeps the proof: y = -30 + ... < 0 with v > 0: only at t*
    g = gs(initial__omega=20, initial__theta=-30)
    r = perf.verify_authority_counterexample(g, cx(t_star="1/2"))
    assert r.success and r.notes == ("at t* (not claimed for all later t)",), r.message


@pytest.mark.parametrize("bad, needle", [
    ({"load_profile": None}, "counterexample.load_profile must be a list of 1..64 [t, T_L] pairs"),
    ({"load_profile": []}, "counterexample.load_profile must be a list of 1..64 [t, T_L] pairs"),
    ({"load_profile": [["0", "0"]] * 65}, "counterexample.load_profile must be a list of 1..64 [t, T_L] pairs"),
    ({"load_profile": [["0", "0", "1"]]}, "counterexample.load_profile must be a list of 1..64 [t, T_L] pairs"),
    ({"load_profile": [("0", "0")]}, "counterexample.load_profile must be a list of 1..64 [t, T_L] pairs"),
    ({"load_profile": [["0", "0"], "ab"]}, "counterexample.load_profile must be a list of 1..64 [t, T_L] pairs"),
    ({"load_profile": [["x", "0"]]}, "load_profile.t = 'x'"),
    ({"load_profile": [["0", "x"]]}, "load_profile.T_L = 'x'"),
    ({"sigma": 0}, "counterexample.sigma must be 1 (e below -p1) or -1 (e above p2)"),
    ({"sigma": True}, "counterexample.sigma must be 1 (e below -p1) or -1 (e above p2)"),
    ({"sigma": 2}, "counterexample.sigma must be 1 (e below -p1) or -1 (e above p2)"),
    ({"sigma": "1"}, "counterexample.sigma must be 1 (e below -p1) or -1 (e above p2)"),
    ({"t_star": "x"}, "counterexample.t_star = 'x'"),
    ({"t_star": None}, "counterexample.t_star = None"),
])
def test_malformed_counterexamples_are_format_errors(bad, needle):
    with pytest.raises(CertificateFormatError) as exc:
        perf.verify_authority_counterexample(G0, {**cx(), **bad})
    assert str(exc.value).startswith(needle), str(exc.value)


def test_64_knots_are_allowed():
    prof = [["0", "0"]] + [[f"{k}/100", "1"] for k in range(1, 64)]  # slope 100 on the first piece only
    assert len(prof) == 64
    res = perf.verify_authority_counterexample(G0, cx(prof=prof, t_star="1"))
    assert res.checks[0].name == "load in W" and res.checks[0].passed
