"""Simulation fidelity (issue 14): observer discretisation, fractional delay, current loop, dense output, window."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ppmc_verify.errors import InputError
from ppmc_verify.sim.controllers import DiscreteObserver
from ppmc_verify.sim.plant import PmsmPlantParameters, sample_plant, sample_plant_delayed
from ppmc_verify.sim.scenarios import LoadProfile, Scenario, builtin_case
from ppmc_verify.sim.simulate import simulate
from ppmc_verify.theory.gainset import default_gainset

GS = default_gainset()
H = 1e-3


# ---- the observer options against hand-iterated recursions of (8) --------------------------------------

def _inputs(n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    return rng.normal(size=n) * 3.0, rng.normal(size=n) * 50.0, rng.normal(size=n) * 2.0  # x2, f, u


def test_forward_euler_observer_is_the_hand_iterated_recursion_of_8() -> None:
    L, b, n = 1200.0, 2812.5, 200
    x2, f, u = _inputs(n)
    obs = DiscreteObserver(L, H, b, discretisation="euler")
    z = -L * x2[0]  # d_hat(0) = 0
    for k in range(n):
        assert obs.update(float(x2[k]), float(f[k])) == pytest.approx(z + L * x2[k], rel=1e-9, abs=1e-9)
        obs.hold(float(u[k]))
        z = z - H * L * (f[k] + b * u[k] + z + L * x2[k])  # z_{k+1} = z_k - h L (f_k + b u_k + z_k + L x2_k)


def test_tustin_observer_is_the_trapezoidal_rule_on_8_with_u_held() -> None:
    L, b, n = 1200.0, 2812.5, 200
    x2, f, u = _inputs(n, 2)
    obs = DiscreteObserver(L, H, b, discretisation="tustin")
    z = -L * x2[0]
    a = 0.5 * H * L
    for k in range(n):
        assert obs.update(float(x2[k]), float(f[k])) == pytest.approx(z + L * x2[k], rel=1e-9, abs=1e-9)
        obs.hold(float(u[k]))
        if k + 1 < n:  # z_{k+1} solves z+ = z + h/2 (g(z, k) + g(z+, k+1)) with u_k over the period
            z = (z * (1 - a) - a * (f[k] + f[k + 1] + 2 * b * u[k] + L * (x2[k] + x2[k + 1]))) / (1 + a)


def test_every_option_is_unbiased_for_a_constant_disturbance_and_euler_is_stable_below_lh_2() -> None:
    b, d = 2812.5, 500.0
    for L in (1200.0, 1900.0):  # L h = 1.2 and 1.9 < 2: forward Euler's pole 1 - L h is inside the unit circle
        for disc in ("euler", "exact-hold", "tustin"):
            obs = DiscreteObserver(L, H, b, discretisation=disc)
            x2 = 0.0
            for _ in range(400):
                obs.update(x2, 0.0)
                obs.hold(0.0)
                x2 += H * d
            assert obs.update(x2, 0.0) == pytest.approx(d, rel=1e-9), (L, disc)


# ---- measured: the default is the option closest to the continuous-time loop -----------------------------

@pytest.fixture(scope="module")
def fidelity():
    from ppmc_verify.sim.fidelity import observer_fidelity

    # short runs that still contain each case's steady state (t >= 0.83 s) and Case III's load switch at 10 s
    return observer_fidelity(GS, controllers=("baseline",), durations={"I": 2.0, "II": 2.0, "III": 10.3})


def test_default_observer_is_the_measured_closest(fidelity) -> None:
    assert fidelity.best == GS.implementation.observer_discretisation == "euler"
    assert fidelity.default_is_best and "euler" in fidelity.message
    # by a wide margin, not a tie, and in every (baseline) run
    assert fidelity.mean_ss["euler"] < 0.2 * min(fidelity.mean_ss["exact-hold"], fidelity.mean_ss["tustin"])
    assert fidelity.closest_in["euler"] == 3


def test_euler_metrics_agree_with_the_continuous_loop_exact_hold_does_not(fidelity) -> None:
    """Steady-state max|e| of the sampled loop against the continuous loop, Cases I-III.

    Derived prediction: a disturbance-dominated tracking error scales with the compensation lag
    (observer group delay at DC + period mean + hold, ``compensation_lag``), so
    ratio = max|e|_sampled / max|e|_continuous ~ L lag(option): 1 for Euler (its lag is exactly 1/L),
    1.72 for exact-hold, 1.6 for Tustin at L h = 1.2.  Tolerance: what the first-order argument
    neglects -- the held state feedback delays the loop by h/2, a relative perturbation of the error
    dynamics s^2 + k2 s + k1 near its bandwidth of (k2 + sqrt(k1)) h / 2.
    """
    from ppmc_verify.sim.fidelity import compensation_lag

    c = GS.controller
    tol = (c.k2 + math.sqrt(c.k1)) * H / 2  # 0.06
    for r in fidelity.rows:
        ratio = r.max_abs_error_ss / r.max_abs_error_ss_continuous
        predicted = c.L * compensation_lag(r.option, c.L, H)
        assert ratio == pytest.approx(predicted, abs=tol), (r.case, r.option, ratio, predicted)
        if r.option == "euler":
            assert abs(ratio - 1.0) <= tol, (r.case, ratio)
        if r.option == "exact-hold":  # the former default: 72 % above the continuous design in every case
            assert abs(ratio - 1.0) > 5 * tol, (r.case, ratio)
    assert {r.case for r in fidelity.rows} == {"I", "II", "III"}


# ---- fractional computation delay ---------------------------------------------------------------------------

def test_delay_map_at_0_and_1_sample_is_the_whole_sample_map_and_splits_in_between() -> None:
    p = PmsmPlantParameters.from_gainset(GS)
    scn = builtin_case("III")
    t = np.arange(50) * H + 9.98  # across the load switch at 10 s
    ref = sample_plant(p, scn.load, t, H, 10)
    for tau, (gp, gc) in ((0.0, (np.zeros(2), ref.Gamma)), (1.0, (ref.Gamma, np.zeros(2)))):
        m = sample_plant_delayed(p, scn.load, t, H, 10, tau=tau)
        np.testing.assert_allclose(m.Phi, ref.Phi, rtol=1e-14)
        np.testing.assert_allclose(m.Gp, gp, rtol=1e-13, atol=0)
        np.testing.assert_allclose(m.Gc, gc, rtol=1e-13, atol=0)
        np.testing.assert_allclose(m.F, ref.F, rtol=1e-12, atol=1e-18)
    # tau = 0.37: the inputs split the whole-sample Gamma, and Gc is the ZOH integral over (1 - tau) h
    from ppmc_verify.sampled.modes import zoh_plant_delayed

    m = sample_plant_delayed(p, scn.load, t, H, 10, tau=0.37)
    np.testing.assert_allclose(m.Gp + m.Gc, ref.Gamma, rtol=1e-9)
    _, Gp, Gc = zoh_plant_delayed(p.friction_true, p.b_true, H, 0.37)
    np.testing.assert_allclose(m.Gc, Gc, rtol=1e-8)
    np.testing.assert_allclose(m.Gp, Gp, rtol=1e-8)


def _whole_sample_replay(run, tau_whole: int) -> np.ndarray:
    """theta of x_{k+1} = Phi x_k + Gamma sat(u_{k - tau}) + F_k with the run's own commands (whole-sample delay)."""
    p = PmsmPlantParameters.from_gainset(GS)
    scn = builtin_case("I")
    sp = sample_plant(p, scn.load, run.t[:-1], H, 10)
    u = np.clip(run.u_cmd, -p.i_max, p.i_max)
    x = np.array([run.theta[0], run.omega[0]])
    out = [x[0]]
    for k in range(len(run.t) - 1):
        i = u[k] if tau_whole == 0 else (u[k - 1] if k > 0 else 0.0)
        x = sp.Phi @ x + sp.Gamma * i + sp.F[k]
        out.append(x[0])
    return np.array(out)


@pytest.mark.parametrize("tau", [0.0, 1.0])
def test_delay_0_and_1_sample_runs_equal_the_whole_sample_implementation(tau) -> None:
    r = simulate(GS, "I", "baseline", duration=0.5, delay_samples=tau)
    np.testing.assert_allclose(r.theta, _whole_sample_replay(r, int(tau)), rtol=0, atol=1e-10)
    # and the fractional implementation is continuous at both ends
    near = simulate(GS, "I", "baseline", duration=0.5, delay_samples=abs(tau - 1e-6))
    assert np.max(np.abs(near.e - r.e)) < 1e-4
    mid = simulate(GS, "I", "baseline", duration=0.5, delay_samples=0.5)
    assert np.max(np.abs(mid.e - r.e)) > 1e-4  # half a sample is a different loop


def test_delay_outside_0_1_is_refused() -> None:
    with pytest.raises(InputError, match="delay_samples"):
        simulate(GS, "I", "baseline", duration=0.1, delay_samples=1.5)
    from ppmc_verify.errors import GainSetError

    with pytest.raises(GainSetError, match="delay_samples"):
        GS.with_updates(**{"implementation.delay_samples": -0.1})


# ---- first-order current loop ------------------------------------------------------------------------------

def test_first_order_current_loop_converges_to_the_ideal_one() -> None:
    ideal = simulate(GS, "I", "baseline", duration=0.3)
    errs = []
    for tau_i in (1e-4, 1e-5, 1e-6):
        r = simulate(GS, "I", "baseline", duration=0.3, current_loop="first-order", current_loop_tau=tau_i)
        errs.append(np.max(np.abs(r.e - ideal.e)))
    # first order in tau_i: each decade of tau_i gains (about) a decade of agreement
    assert errs[0] > 3 * errs[1] > 9 * errs[2], errs
    assert errs[2] < 1e-4
    slow = simulate(GS, "I", "baseline", duration=0.3, current_loop="first-order", current_loop_tau=5e-4)
    assert not np.allclose(slow.i_q, slow.u_applied)  # the current lags its reference
    with pytest.raises(InputError, match="current_loop"):
        simulate(GS, "I", "baseline", duration=0.1, current_loop="first-order", continuous=True)


# ---- the envelope between samples ------------------------------------------------------------------------

def test_intersample_check_finds_a_violation_planted_between_samples() -> None:
    # a load torque that moves theta by -B sin^4(pi (t - 1)/h) over the period [1 s, 1 s + h) only:
    # theta, omega and T_L are (almost) unchanged at the samples, but theta dips by B = 0.4 rad in between
    J, B = 0.9 * GS.plant.J, 0.4
    K = J * B * (math.pi / H) ** 2
    x = "(pi*(t - 1)/0.001)"
    pulse = f"0.1 + {K!r}*(12*sin({x})**2*cos({x})**2 - 4*sin({x})**4)"  # J theta'' of the bump, T_L = 0.1 + that
    load = LoadProfile(starts=(0.0, 1.0, 1.0 + H), texts=("0.1", pulse, "0.1"))
    scn = Scenario(name="pulse", duration=1.2, load=load)
    r = simulate(GS, scn, "baseline", substeps=20)
    m = r.metrics
    assert m.max_violation == 0.0  # invisible at the samples
    assert m.max_violation_between_samples > 0.2 and m.periods_violated_between_samples == 1
    quiet = simulate(GS, Scenario(name="quiet", duration=1.2, load=LoadProfile(starts=(0.0,), texts=("0.1",))),
                     "baseline", substeps=20)
    assert quiet.metrics.max_violation_between_samples == 0.0


# ---- metric definitions ---------------------------------------------------------------------------------

def test_window_sets_the_steady_state_window() -> None:
    r = simulate(GS, "I", "baseline", duration=2.0, window=(1.5, 1.8))
    sel = (r.t >= 1.5) & (r.t <= 1.8)
    assert r.metrics.max_abs_error_ss == pytest.approx(np.max(np.abs(r.e[sel])))
    assert r.metrics.t_ss == 1.5 and r.metrics.t_ss_end == 1.8
    with pytest.raises(InputError, match="window"):
        simulate(GS, "I", "baseline", duration=1.0, window=(1.0, 0.5))


def test_cli_observer_discretisation_and_window(tmp_path) -> None:
    import json

    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    run = CliRunner().invoke
    args = ["simulate", "--case", "I", "--controller", "baseline", "--duration", "1.5", "--json"]
    a = json.loads(run(app, args + ["--observer-discretisation", "exact-hold", "--window", "1:1.5"]).stdout)
    b = json.loads(run(app, args + ["--delay", "0.5"]).stdout)
    assert a["runs"][0]["options"]["observer_discretisation"] == "exact-hold"
    assert a["runs"][0]["metrics"]["t_ss"] == 1.0
    assert b["runs"][0]["options"]["delay_samples"] == 0.5
    assert b["runs"][0]["options"]["observer_discretisation"] == "euler"
    modes = b["sampled"]["modes"]
    assert modes[-1]["model"].endswith("+delay(0.5)") and all("critical_rate_hz" in m for m in modes)
    for bad, needle in ((["--window", "5"], "--window"), (["--window", "a:b"], "--window"),
                        (["--observer-discretisation", "bilinear"], "observer_discretisation")):
        res = run(app, args + bad)
        assert res.exit_code == 2 and needle in res.output and "Traceback" not in res.output, res.output


def test_sweep_axis_observer_discretisation() -> None:
    from ppmc_verify.sweep.spec import AXIS_ALIASES

    assert AXIS_ALIASES["observer_discretisation"] == "implementation.observer_discretisation"
    from ppmc_verify.sim.batch import simulate_batch

    br = simulate_batch(GS.with_updates(**{"implementation.observer_discretisation": "exact-hold"}), "I", "baseline",
                        {"load_scale": [1.0]}, duration=1.5)
    single = simulate(GS, "I", "baseline", duration=1.5, observer_discretisation="exact-hold")
    assert br.max_abs_error_ss[0] == pytest.approx(single.metrics.max_abs_error_ss, rel=1e-9)
    if single.metrics.entry_time is None:
        assert np.isnan(br.entry_time[0])
    else:
        assert br.entry_time[0] == pytest.approx(single.metrics.entry_time)


# ---- Assumption 1 by segment --------------------------------------------------------------------------

def test_assumption1_steady_state_matches_the_inverse_model_and_splits_the_zoh_steps() -> None:
    import dataclasses

    from ppmc_verify.sim.assumption1 import analyse_run, steady_state_disturbance

    scn = dataclasses.replace(builtin_case("I"), duration=4.0)
    run = simulate(GS, scn, "baseline")
    a = analyse_run(GS, run, scn)
    ss = a.segment("steady state")
    d0, d1 = steady_state_disturbance(GS, scn)
    # the loop tracks: its steady-state d and d' are those of perfect tracking (independent: the inverse model)
    assert ss.max_abs_d == pytest.approx(d0, rel=0.01)
    assert ss.max_abs_d_dot == pytest.approx(d1, rel=0.01)
    assert a.segment("start-up").max_abs_d_dot > 10 * ss.max_abs_d_dot  # the large values are the start-up's
    assert ss.e_d_within_eps_fraction == 1.0
    # without inertia mismatch the current steps do not enter d: the ZOH part is exactly zero
    g0 = GS.with_updates(**{"plant.inertia_error": 0.0})
    a0 = analyse_run(g0, simulate(g0, scn, "baseline", duration=1.5), scn)
    assert all(s.max_abs_d_dot_zoh == 0.0 for s in a0.segments)


def test_assumption1_load_switch_is_its_own_segment() -> None:
    from ppmc_verify.sim.assumption1 import analyse_run

    iii = builtin_case("III")
    scn = Scenario(name="III-late", duration=1.5, load=iii.load, start_time=9.0, theta0=0.0, omega0=0.0)
    run = simulate(GS, scn, "baseline", observer_init="load")
    a = analyse_run(GS, run, scn)
    sw = a.segment("load switch")
    jump = 0.2 / (0.9 * GS.plant.J) / H  # T_L drops by 0.2 N m at t = 10 s
    assert sw is not None and sw.max_abs_d_dot == pytest.approx(jump, rel=0.05)
    assert a.segment("steady state") is None or a.segment("steady state").max_abs_d_dot < 0.1 * jump
    assert a.switch_window == pytest.approx(5 / 40.0)


def test_sensitivity_table_reports_default_and_alternatives() -> None:
    from ppmc_verify.sim.sensitivity import sensitivity_table

    choices = {"observer discretisation": [("exact-hold", {"observer_discretisation": "exact-hold"})],
               "sample rate": [("2000 Hz", {"gainset": {"controller.sample_rate": 2000.0}})]}
    tab = sensitivity_table(GS, ["I"], "baseline", duration_scale=1.5 / 20, choices=choices)
    row = next(r for r in tab.rows if r.metric == "max_abs_error_ss")
    ref = simulate(GS, "I", "baseline", duration=1.5)
    alt = simulate(GS, "I", "baseline", duration=1.5, observer_discretisation="exact-hold")
    assert row.default == ref.metrics.max_abs_error_ss
    assert row.ranges["observer discretisation"] == (alt.metrics.max_abs_error_ss,) * 2
    lo, hi = row.overall
    assert lo <= row.default <= hi and hi >= alt.metrics.max_abs_error_ss
    assert tab.default_labels["observer discretisation"] == "euler"


def test_cli_study_json_and_bad_study() -> None:
    import json

    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    run = CliRunner().invoke
    args = ["simulate", "--case", "I", "--controller", "baseline", "--duration", "1.5"]
    res = run(app, args + ["--json", "--study", "assumption1"])
    assert res.exit_code == 0, res.output
    st = json.loads(res.stdout)["studies"]["assumption1"]
    assert st["cases"][0]["case"] == "I" and {s["segment"] for s in st["cases"][0]["segments"]} == {"start-up",
                                                                                                    "steady state"}
    bad = run(app, args + ["--study", "everything"])
    assert bad.exit_code == 2 and "--study" in bad.output and "Traceback" not in bad.output
    txt = run(app, args + ["--study", "assumption1"])
    assert txt.exit_code == 0 and "no finite delta1" in txt.output.replace("\n", " ")
