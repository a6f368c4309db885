"""Prescribed performance at the DSP rate (issue 22): actuator authority, the ramp counterexample, `diverged`."""

from __future__ import annotations

import json
import math
from fractions import Fraction as F
from pathlib import Path

import numpy as np
import pytest

from ppmc_verify.checker.performance import authority_bound, exp_neg, plant_numbers, verify_authority_counterexample
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import load_gainset

ROOT = Path(__file__).resolve().parents[1]
SERVO = ROOT / "examples" / "servo-weak-motor.toml"
PAPER = ROOT / "examples" / "paper-pmsm.toml"


@pytest.fixture(scope="module")
def servo():
    return load_gainset(SERVO)


@pytest.fixture(scope="module")
def servo_result(servo):
    from ppmc_verify.sampled.performance import analyse_performance
    from ppmc_verify.theory.implementation import options_for

    return analyse_performance(servo, options_for(servo))


def _cx(res):
    return {"load_profile": res.counterexample["load_profile_exact"], "sigma": res.counterexample["sigma"],
            "t_star": res.counterexample["t_star_exact"]}


# ---------------------------------------------------------------- adversarial first
def test_a_load_outside_W_is_rejected(servo, servo_result):
    g = servo.normalised()
    good = _cx(servo_result)
    assert verify_authority_counterexample(g, good).success
    (t0, T0), (t1, T1) = good["load_profile"]
    steep = {**good, "load_profile": [[t0, T0], [str(F(t1) * F(99, 100)), T1]]}  # slope 1 % above J_true delta1
    big = {**good, "load_profile": [[t0, T0], [str(F(t1) * 2), str(F(T1) * F(1001, 1000) * 2)]]}  # |T_L| > J delta0
    jump = {**good, "load_profile": [["0", "1/1000"], [t1, T1]]}  # T_L(0) != 0
    for bad in (steep, big, jump):
        res = verify_authority_counterexample(g, bad)
        assert not res.success and res.failing == "load in W", res.message


def test_a_counterexample_at_a_time_it_does_not_prove_is_rejected(servo, servo_result):
    g = servo.normalised()
    good = _cx(servo_result)
    early = {**good, "t_star": "1"}  # the ramp has not even reached b_true i_max
    flipped = {**good, "sigma": -good["sigma"]}  # the wrong side of the envelope
    for bad in (early, flipped):
        res = verify_authority_counterexample(g, bad)
        assert not res.success and res.failing == "outside the envelope at t*", res.message


def test_a_configuration_with_authority_never_gets_a_ramp_proof_nor_holds():
    from ppmc_verify.sampled.performance import actuator_authority, analyse_performance, authority_counterexample
    from ppmc_verify.theory.implementation import options_for

    gs = load_gainset(PAPER)
    a = actuator_authority(gs)
    # hand-derived: b_true = 1.5 * 5 * 0.012 / (0.9 * 3.2e-5) = 3125 rad/s^2/A, i_max = 10 A
    assert a.holds and a.b_i_max == pytest.approx(31250.0) and a.worst_load == 8000.0
    assert authority_counterexample(gs) is None
    res = analyse_performance(gs, options_for(gs, velocity="backward_difference", delay=1))
    assert res.status is Status.NOT_ESTABLISHED and res.counterexample is None


# ---------------------------------------------------------------- the bound against independent references
@pytest.mark.parametrize("x", ["0", "1/3", "7/2", "34.72", "173.6", "300"])
def test_exp_neg_encloses_exp(x):
    import mpmath

    mpmath.mp.dps = 60
    iv = exp_neg(F(x))
    ref = mpmath.exp(-mpmath.mpf(F(x).numerator) / F(x).denominator)
    assert mpmath.mpf(iv.lo.numerator) / iv.lo.denominator <= ref <= mpmath.mpf(iv.hi.numerator) / iv.hi.denominator
    assert iv.hi - iv.lo < F(1, 2 ** 100)


def test_bound_matches_an_ode_solve_of_the_comparison_system(servo, servo_result):
    """The exact upper bound equals (to solver tolerance) scipy's solution of v' = -beta v + b i_max - alpha(t)."""
    from scipy.integrate import solve_ivp

    g = servo.normalised()
    P = {k: float(v) for k, v in plant_numbers(g).items()}
    cx = _cx(servo_result)
    knots = [(F(t), F(T)) for t, T in cx["load_profile"]]
    t1, T1 = float(knots[1][0]), float(knots[1][1])

    def rhs(t, z):
        T = T1 * min(t / t1, 1.0)
        return [z[1], -P["beta"] * z[1] + P["b_true"] * P["i_max"] - T / P["J_true"]]

    for ts in ("1/2", "2", "5"):
        sol = solve_ivp(rhs, (0, float(F(ts))), [0.0, 0.0], rtol=1e-11, atol=1e-9, max_step=1e-3)
        v, y = authority_bound(g, knots, 1, F(ts))
        assert float(y) == pytest.approx(sol.y[0, -1], rel=1e-7, abs=1e-6)
        assert float(v) == pytest.approx(sol.y[1, -1], rel=1e-7, abs=1e-6)


# ---------------------------------------------------------------- the servo of issue 22
def test_servo_fails_by_actuator_authority(servo_result):
    r = servo_result
    assert r.status is Status.FAILS
    assert not r.authority.holds
    assert r.authority.b_i_max == pytest.approx(0.12 / 5.76e-5 * 8)  # K_t / J_true * i_max = 16 666.7
    assert r.authority.worst_load == 20000.0
    cx = r.counterexample
    assert cx["kind"] == "envelope violation" and cx["verified"] and cx["for_all_t_after"]
    # the falsification horizon covers delta0/delta1 + the settling time
    assert r.horizon_s >= 20000 / 12000 + 5 / 6
    # the simulator (independent code) is below the bound at t*, and leaves the envelope before it
    rp = cx["replay_run"]
    assert rp["replayed"] and rp["t_exit"] < cx["t_star"]
    assert rp["e_at_t_star"] is None or rp["e_at_t_star"] < -0.1


def test_servo_counterexample_replays_in_simulate_case(servo_result, tmp_path):
    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    f = tmp_path / "cx.toml"
    f.write_text(servo_result.scenario_toml)
    res = CliRunner().invoke(app, ["simulate", str(SERVO), "--case", str(f), "--controller", "ppmc", "--json"])
    assert res.exit_code == 0, res.output
    run = json.loads(res.stdout)["runs"][0]
    assert run["metrics"]["diverged"] is True
    from ppmc_verify.sim.scenarios import load_scenario
    from ppmc_verify.sim.simulate import simulate

    sim = simulate(load_gainset(SERVO), load_scenario(f), "ppmc")
    e, p1, p2 = sim.e, sim.p1, sim.p2
    k = int(np.flatnonzero((e <= -p1) | (e >= p2))[0])
    cx = servo_result.counterexample
    h = 1 / 2000
    assert abs(k * h - cx["t_exit"]) <= h + 1e-12
    assert abs(e[k] - cx["e_exit"]) <= 1e-6


def test_diverged_means_the_error_left_the_stated_bound(servo, tmp_path):
    """issue 22: T_L = min(1.1, 0.55 t) is in W; the error leaves the envelope by far more than 10 x its width."""
    from ppmc_verify.sim.scenarios import loads_scenario
    from ppmc_verify.sim.simulate import simulate

    scn = loads_scenario('name = "ramp"\nduration = 4.0\n[[load]]\nfrom = 0.0\ntorque = "min(1.1, 0.55*t)"\n')
    r = simulate(servo, scn, "ppmc")
    m = r.metrics
    # independent: the distance outside the envelope from the traces and (7) typed here
    t = r.t
    p1 = 2 * math.pi * np.exp(-6 * t) + 0.1
    p2 = 0.4 * math.pi * np.exp(-6 * t) + 0.1
    out = np.maximum(np.maximum(-p1 - r.e, r.e - p2), 0)
    assert m.diverged and m.max_violation == pytest.approx(float(np.max(out)), rel=1e-9)
    assert m.max_violation > 100
    assert m.divergence_bound == pytest.approx(10 * (2 * math.pi + 0.1))
    k = int(np.flatnonzero(np.abs(r.e) > m.divergence_bound)[0])
    assert m.diverged_at == pytest.approx(t[k])


def test_a_bounded_run_is_not_diverged():
    from ppmc_verify.sim.simulate import simulate

    r = simulate(load_gainset(PAPER), "I", "ppmc", duration=1.0)
    assert not r.metrics.diverged and r.metrics.divergence_bound == pytest.approx(10 * (2 * math.pi + 0.1))


def test_an_encoder_gain_set_never_holds_on_the_map_without_quantisation():
    """velocity = "encoder": simulate quantises the angle, the certified map (backward difference) does not. The same
    gains with backward-difference velocity hold (committed report), so the encoder's verdict must say why it is
    not "holds" -- a proof of another loop is no proof of this one."""
    from ppmc_verify.sampled.performance import analyse_performance
    from ppmc_verify.theory.gainset import default_gainset
    from ppmc_verify.theory.implementation import options_for

    gs = default_gainset().with_updates({"implementation.velocity": "encoder"})
    res = analyse_performance(gs, options_for(gs), margins=False)
    assert res.status is not Status.HOLDS, res.reason
    assert "quantis" in res.reason and (res.certificate or {}).get("covers") != "all t >= 0"
    from ppmc_verify.verdicts import performance

    assert performance(res).status is not Status.HOLDS
