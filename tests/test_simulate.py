"""Simulation: scenarios, metrics, sampled vs continuous, the paper's cases."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ppmc_verify.errors import InputError
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import build_model
from ppmc_verify.sim.scenarios import ScenarioError, builtin_case, load_scenario, loads_scenario
from ppmc_verify.sim.simulate import compute_metrics, model_for, simulate

GS = default_gainset()


def test_case_iii_load_switch_at_10s() -> None:
    r = simulate(GS, "III", "baseline", duration=10.5)
    k = int(np.argmin(np.abs(r.t - 10.0)))
    assert r.t[k] == pytest.approx(10.0)
    before = 0.05 + 0.15 * math.sin(3 * math.pi / 2 * r.t[k - 1] - math.pi / 2)
    assert r.T_L[k - 1] == pytest.approx(before)
    assert r.T_L[k] == pytest.approx(-0.05 - 0.05 * math.cos(3 * math.pi / 2 * 10.0), abs=1e-12)
    # the jump of d at the switch is the jump of -T_L/J_true (0.2 N m), the largest step of the run
    J_true = 0.9 * GS.plant.J
    jumps = np.abs(np.diff(r.d))
    assert int(np.argmax(jumps)) == k - 1
    assert np.diff(r.d)[k - 1] == pytest.approx(0.2 / J_true, rel=0.05)


def test_case_ii_starts_outside_and_ppc_is_not_applicable() -> None:
    r = simulate(GS, "II", "ppc", duration=1.0)
    assert not r.applicable and "not applicable" in r.message
    # no metrics, only the reason and the time (issue 14): not the held-command run's 'violation fraction 1'
    assert r.metrics is None and r.not_applicable_at == 0.0 and "t = 0 s" in r.message
    doc = r.to_dict()
    assert doc["metrics"] is None and doc["not_applicable_at"] == 0.0
    assert np.all(np.isnan(r.theta[1:]))  # the run stopped where the law became undefined
    b = simulate(GS, "II", "baseline", duration=3.0)
    assert not b.metrics.starts_inside and b.metrics.entry_time is not None
    # entry time = the last sample outside; the first sample inside is one of its own
    k = int(np.flatnonzero(b.t == b.metrics.entry_time)[0])
    assert (b.e[k] < -b.p1[k] or b.e[k] > b.p2[k]) and np.all((b.e[k + 1:] >= -b.p1[k + 1:]) & (b.e[k + 1:] <= b.p2[k + 1:]))
    assert b.metrics.first_entry_time == pytest.approx(b.metrics.entry_time + 1e-3)  # never left again
    assert b.e[0] == pytest.approx(-1.5 * math.pi)


def test_case_ii_uses_its_performance_functions() -> None:
    r = simulate(GS, "II", "baseline", duration=0.5)
    np.testing.assert_allclose(r.p1, 0.4 * math.pi * np.exp(-6 * r.t) + 0.1)
    np.testing.assert_allclose(r.p2, r.p1)


def test_sampled_approaches_continuous_as_sample_rate_grows() -> None:
    # the same controller at 20 kHz ZOH and in continuous time: trajectories nearly coincide
    gs = GS.with_updates(**{"controller.sample_rate": 20000})
    a = simulate(gs, "I", "baseline", duration=1.0, substeps=2)
    c = simulate(gs, "I", "baseline", duration=1.0, continuous=True, substeps=2)
    slow = simulate(GS, "I", "baseline", duration=1.0)
    err_fast = np.max(np.abs(a.e - c.e))
    err_slow = np.max(np.abs(slow.e - np.interp(slow.t, c.t, c.e)))
    assert err_fast < 0.1 * err_slow
    assert err_fast < 2e-3


def test_metrics_on_a_handmade_trace() -> None:
    m = build_model(GS)
    t = np.arange(11) * 0.5
    p1 = np.full(11, 1.0)
    p2 = np.full(11, 0.5)
    e = np.array([-2.0, -1.5, 0.0, 0.6, 0.0, 0.0, 0.1, -0.2, 0.0, 0.0, 0.0])
    zeros = np.zeros(11)
    met = compute_metrics(model=m, t=t, e=e, p1=p1, p2=p2, u_cmd=np.linspace(-12, 1, 11), mode=np.zeros(11, int),
                          feasible=np.ones(11, bool), d=zeros, d_dot=zeros, d_dot_smooth=zeros, i_max=10.0,
                          controller="baseline", ill_defined_at=None, diverged_at=None, valid=np.ones(11, bool),
                          apriori=(1.0, 2.0))
    assert not met.starts_inside and met.first_entry_time == 1.0
    assert met.entry_time == 1.5  # the last sample outside (0.6 > p2 = 0.5 at t = 1.5)
    # from entry (index 2) on: 9 samples, one (0.6 > 0.5) outside by 0.1
    assert met.violation_fraction == pytest.approx(1 / 9)
    assert met.max_violation == pytest.approx(0.1)
    assert met.t_ss == pytest.approx(2.0)  # max(5/6, entry + 1)
    ss = np.abs(e[t >= 2.0])
    assert met.max_abs_error_ss == pytest.approx(0.2)
    assert met.rms_error_ss == pytest.approx(np.sqrt(np.mean(ss**2)))
    assert met.max_current == 12.0 and met.saturated_fraction == pytest.approx(2 / 11)


def test_options_are_validated() -> None:
    with pytest.raises(InputError, match="velocity"):
        simulate(GS, "I", "baseline", velocity="radar")
    with pytest.raises(InputError, match="controller"):
        simulate(GS, "I", "lqr")
    with pytest.raises(InputError, match="unknown"):
        simulate(GS, "I", "baseline", nonsense=1)


def test_implementation_choices_change_the_run() -> None:
    gs = GS.with_updates(**{"plant.i_max": 2.0})  # so that the current saturates and the observer choice matters
    ref = simulate(gs, "I", "baseline", duration=2.0)
    assert ref.metrics.saturated_fraction > 0
    for kw in ({"velocity": "encoder"}, {"velocity": "backward_difference"}, {"delay_samples": 1},
               {"observer_current": "commanded"}):
        r = simulate(gs, "I", "baseline", duration=2.0, **kw)
        assert np.max(np.abs(r.e - ref.e)) > 1e-6, kw
        assert not r.metrics.diverged


def test_user_scenario_toml(tmp_path) -> None:
    p = tmp_path / "s.toml"
    p.write_text('name = "step"\nduration = 1.0\n[initial]\ntheta = "-0.5*pi"\n[[load]]\nfrom = 0\ntorque = 0.1\n'
                 '[[load]]\nfrom = 0.5\ntorque = "-0.1 + 0*t"\n')
    s = load_scenario(p)
    assert s.theta0 == pytest.approx(-0.5 * math.pi)
    np.testing.assert_allclose(s.load(np.array([0.0, 0.4999, 0.5, 0.9])), [0.1, 0.1, -0.1, -0.1])
    r = simulate(GS, s, "baseline")
    assert r.case == "step" and r.t[-1] == pytest.approx(1.0)


@pytest.mark.parametrize(
    "text, needle",
    [
        ('name = "x"\nduration = 1\n[[load]]\nfrom = 1\ntorque = "t"\n', "must start at 0"),
        ('name = "x"\nduration = 1\n[[load]]\nfrom = 0\ntorque = "__import__(1)"\n', "load[0].torque"),
        ('name = "x"\nduration = 0\n[[load]]\nfrom = 0\ntorque = "t"\n', "duration = 0"),
        ('name = "x"\nduration = 1\nloud = 3\n[[load]]\nfrom = 0\ntorque = "t"\n', "unknown key 'loud'"),
        ('name = "x"\nduration = 1\n[[load]]\nfrom = 0\ntorque = "t"\n[[load]]\nfrom = 0\ntorque = "1"\n',
         "strictly increasing"),
    ],
)
def test_bad_scenarios_give_one_line_errors(text, needle) -> None:
    with pytest.raises(ScenarioError) as exc:
        loads_scenario(text)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_builtin_cases() -> None:
    assert all(builtin_case(c).duration == 20.0 for c in ("i", "II", "III"))  # the paper's horizon
    assert builtin_case("III").load.switch_times == (10.0,)
    with pytest.raises(ScenarioError):
        builtin_case("IV")


# ---- PPMC: the closed-form law along whole runs ---------------------------------------------------

TIGHT = GS.with_updates(**{"performance.p1.p_inf": 0.01, "performance.p2.p_inf": 0.01})  # constraints often active


def _law_inputs(gs, case, r):
    m = model_for(gs, builtin_case(case))  # the scenario's p_i (Case II overrides them)
    f = -(gs.plant.B / gs.plant.J) * r.omega - m.reference(r.t, 2)
    return m, (r.t, r.e, r.e_dot, f, r.d_hat)


def test_ppmc_controller_equals_closedloop_law_along_runs() -> None:
    # replay each recorded run's law inputs through ClosedLoop.law (vectorised, one call)
    from ppmc_verify.theory.closedloop import closed_loop

    for gs, case, dur, kw in ((GS, "II", 10.0, {}), (TIGHT, "III", 2.0, {}), (TIGHT, "III", 2.0, {"current_bound_in_qp": True})):
        r = simulate(gs, case, "ppmc", duration=dur, **kw)
        m, args = _law_inputs(gs, case, r)
        out = closed_loop(m).law(*args, u_bound=gs.plant.i_max if kw else None)
        np.testing.assert_allclose(r.u_cmd, out.u, rtol=1e-12, atol=1e-10)
        assert np.mean(r.mode == out.mode) > 0.999  # may differ only on the switching surface (u continuous)
        assert np.any(r.mode != 0)
    # and a closed-loop run through ClosedLoop.law itself stays close to the fast path
    fast = simulate(GS, "II", "ppmc", duration=2.0)
    ref = simulate(GS, "II", "ppmc", duration=2.0, exact_law=True)
    np.testing.assert_allclose(fast.e, ref.e, atol=1e-9)


def test_ppmc_law_equals_per_step_qp_along_a_run() -> None:
    cp = pytest.importorskip("cvxpy")
    # the exact-hold observer lags more, so the constraints are active often in 1.2 s (the point of this test)
    r = simulate(TIGHT, "III", "ppmc", duration=1.2, observer_discretisation="exact-hold")
    m = build_model(TIGHT)
    assert np.sum(r.mode != 0) > 50
    # the QP (21) with (16) and (22) written from the paper, solved per step
    b, k1, k2, l1, l2 = m.b, m.k1, m.k2, m.l1, m.l2
    t = r.t
    P1, DP1, DDP1 = m.p1.p(t), m.p1.dp(t), m.p1.ddp(t)
    P2, DP2, DDP2 = m.p2.p(t), m.p2.dp(t), m.p2.ddp(t)
    eps = m.eps(t)
    x1, x2 = r.e, r.e_dot
    f = -(TIGHT.plant.B / TIGHT.plant.J) * r.omega - m.reference(t, 2)
    dh = r.d_hat
    h1, dh1, h2, dh2 = x1 + P1, x2 + DP1, P2 - x1, DP2 - x2
    alpha1 = f + (l1 + l2) * dh1 + l1 * l2 * h1 + DDP1 + dh - eps
    alpha2 = -f + (l1 + l2) * dh2 + l1 * l2 * h2 + DDP2 - dh - eps
    v = -(k1 * x1 + k2 * x2 + f + dh) / b
    u = cp.Variable()
    pv, pa1, pa2 = cp.Parameter(), cp.Parameter(), cp.Parameter()
    # C1, C2 divided by b > 0 (same feasible set, better scaled data for the solver)
    prob = cp.Problem(cp.Minimize(0.5 * cp.square(u - pv)), [pa1 / b + u >= 0, pa2 / b - u >= 0])
    worst = 0.0
    for k in range(0, len(t), 3):
        pv.value, pa1.value, pa2.value = v[k], alpha1[k], alpha2[k]
        prob.solve(solver=cp.CLARABEL, tol_gap_abs=1e-10, tol_gap_rel=1e-10, tol_feas=1e-10)
        assert prob.status == cp.OPTIMAL
        worst = max(worst, abs(u.value - r.u_cmd[k]) / max(1.0, abs(r.u_cmd[k])))
    assert worst < 2e-5  # interior-point accuracy; the closed form is exact


def test_case_ii_ppmc_enters_and_stays() -> None:
    r = simulate(GS, "II", "ppmc")
    met = r.metrics
    assert not met.starts_inside and met.entry_time is not None and met.entry_time < 0.5
    assert met.violation_fraction == 0.0
    assert met.active_fraction > 0
    assert not met.diverged


# ---- CLI ----------------------------------------------------------------------------------------------

def test_cli_json_contract_and_traces(tmp_path) -> None:
    import json

    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    runner = CliRunner()
    res = runner.invoke(app, ["simulate", "--case", "II", "--controller", "baseline", "--json", "--out", str(tmp_path),
                              "--duration", "10"])
    assert res.exit_code == 0, res.output
    doc = json.loads(res.stdout)
    run = doc["runs"][0]
    assert run["case"] == "II" and run["controller"] == "baseline" and run["continuous"] is False
    for key in ("violation_fraction", "max_violation", "entry_time", "max_abs_error_ss", "rms_error_ss", "max_current",
                "saturated_fraction", "active_fraction", "ill_defined_at", "max_abs_d", "max_abs_d_dot", "diverged"):
        assert key in run["metrics"]
    assert doc["sampled_data"]["active_spectral_radius"] > 1
    assert "baseline_spectral_radius" in doc["sampled_data"]
    csv = tmp_path / "case-II_baseline.csv"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (10001, 16)
    assert csv.read_text().startswith("t [s],theta [rad]")
    # an existing trace is not replaced without --force
    res2 = runner.invoke(app, ["simulate", "--case", "II", "--controller", "baseline", "--out", str(tmp_path), "--duration", "10"])
    assert res2.exit_code == 2 and "--force" in res2.output
    res3 = runner.invoke(app, ["simulate", "--case", "II", "--controller", "baseline", "--out", str(tmp_path),
                               "--force", "--format", "npz", "--duration", "10"])
    assert res3.exit_code == 0
    assert np.load(tmp_path / "case-II_baseline.npz")["e"].shape == (10001,)


def test_cli_bad_input_exits_2(tmp_path) -> None:
    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\nduration = 1\n[[load]]\nfrom = 0\ntorque = "open(1)"\n')
    for args in (["--case", "IV"], ["--controller", "lqr"], ["--case", str(bad)], ["--format", "xls"]):
        res = CliRunner().invoke(app, ["simulate", *args])
        assert res.exit_code == 2, (args, res.output)
        assert "Traceback" not in res.output


def test_example_scenarios_load() -> None:
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "examples" / "scenarios"
    files = sorted(root.glob("*.toml"))
    assert files
    for f in files:
        s = load_scenario(f)
        assert s.duration > 0


# ---- batch ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("controller", ["baseline", "ppmc", "ppc"])
def test_batch_equals_single_runs_variant_by_variant(controller) -> None:
    from ppmc_verify.sim.scenarios import LoadProfile, Scenario
    from ppmc_verify.sim.batch import simulate_batch

    var = {"plant.inertia_error": [-0.1, 0.0, 0.2], "load_scale": [1.0, 2.0, 0.5], "controller.k1": [1600, 1600, 900]}
    gs = TIGHT if controller == "ppmc" else GS  # tight envelope: the PPMC constraints are active
    br = simulate_batch(gs, "III", controller, var, duration=1.5, record_traces=True)
    base = builtin_case("III")
    for i in range(3):
        g = gs.with_updates(**{"plant.inertia_error": var["plant.inertia_error"][i], "controller.k1": var["controller.k1"][i]})
        scaled = Scenario(name="III", duration=base.duration, load=LoadProfile(
            starts=base.load.starts, texts=tuple(f"({x})*{var['load_scale'][i]}" for x in base.load.texts)))
        r = simulate(g, scaled, controller, duration=1.5)
        # with the chattering active mode (spectral radius > 1) rounding differences grow: looser for ppmc
        np.testing.assert_allclose(br.traces["e"][i], r.e, atol=1e-6 if controller == "ppmc" else 1e-9)
        m = r.metrics
        assert br.max_abs_error_ss[i] == pytest.approx(m.max_abs_error_ss, rel=1e-6)
        assert br.violation_fraction[i] == pytest.approx(m.violation_fraction, abs=1e-3)
        assert br.max_abs_d[i] == pytest.approx(m.max_abs_d, rel=1e-9)
        assert br.max_current[i] == pytest.approx(m.max_current, rel=1e-9)
        assert bool(br.d_within_delta0[i]) == m.d_within_delta0
        assert bool(br.d_dot_within_delta1[i]) == m.d_dot_within_delta1
        if controller == "ppmc":
            assert br.active_fraction[i] == pytest.approx(m.active_fraction, abs=2e-3)
            assert br.infeasible_fraction[i] == pytest.approx(m.infeasible_fraction, abs=1e-12)


def test_batch_rejects_unknown_keys_and_bad_values() -> None:
    from ppmc_verify.sim.batch import simulate_batch

    with pytest.raises(InputError, match="variant key"):
        simulate_batch(GS, "I", "baseline", {"controller.kx": [1.0]})
    with pytest.raises(InputError, match="k1"):
        simulate_batch(GS, "I", "baseline", {"controller.k1": [1.0, -1.0]}, duration=0.1)


def test_continuous_mode_runs_all_controllers() -> None:
    for ctrl in ("baseline", "ppmc", "ppc"):
        r = simulate(GS, "I", ctrl, continuous=True, duration=0.3, substeps=5)
        assert r.continuous and not r.metrics.diverged and np.all(np.isfinite(r.e))
    r = simulate(GS, "II", "ppmc", continuous=True, duration=0.3, substeps=5)
    assert r.metrics.entry_time is not None and r.metrics.entry_time < 0.1


def test_late_start_scenario_and_observer_init() -> None:
    from ppmc_verify.sim.scenarios import loads_scenario

    s = loads_scenario('name = "late"\nduration = 0.5\nstart = 4.0\n[initial]\ntheta = 0.2\n[[load]]\nfrom = 0\n'
                       'torque = "0.1"\n')
    assert s.start_time == 4.0
    gs = GS.with_updates(**{"plant.inertia_error": 0.0})
    # exact-hold: the mean-of-d filter with trapezoidal f, whose discretisation error is bounded below
    r0 = simulate(gs, s, "baseline", observer_discretisation="exact-hold")
    r1 = simulate(gs, s, "baseline", observer_init="load", observer_discretisation="exact-hold")
    assert r0.t[0] == pytest.approx(4.0) and r0.t[-1] == pytest.approx(4.5)
    assert r0.theta[0] == pytest.approx(0.2)
    assert r0.p1[0] == pytest.approx(2 * math.pi * math.exp(-24) + 0.1)
    # nominal inertia, constant load: d = -T_L / J exactly; the "load" initialisation starts there
    J = GS.plant.J
    np.testing.assert_allclose(r1.d, -0.1 / J, rtol=1e-12)
    assert r1.d_hat[0] == pytest.approx(-0.1 / J) and r0.d_hat[0] == 0.0
    # the converged estimate stays within the discretisation error of the mean-of-d filter (trapezoidal f)
    assert np.max(np.abs(r1.d - r1.d_hat)) < 1e-3 * 0.1 / J < np.max(np.abs(r0.d - r0.d_hat))
    with pytest.raises(InputError, match="observer_init"):
        simulate(gs, s, "baseline", observer_init="magic")


def test_batch_reports_ppc_not_applicable_in_case_ii() -> None:
    from ppmc_verify.sim.batch import simulate_batch

    br = simulate_batch(GS, "II", "ppc", {"load_scale": [1.0, 0.5]}, duration=0.2)
    assert not br.applicable.any()
    assert all(row["applicable"] is False for row in br.metrics_dicts())


def test_ppc_ill_defined_instant_stops_the_run() -> None:
    from ppmc_verify.sim.scenarios import LoadProfile, Scenario

    # a load kick at t = 2 s pushes the error out of a tight envelope
    tight = GS.with_updates(**{"performance.p1.p_inf": 0.01, "performance.p2.p_inf": 0.01})
    s = Scenario(name="kick", duration=3.0, load=LoadProfile(starts=(0.0, 2.0), texts=("0.1", "0.6")))
    r = simulate(tight, s, "ppc")
    ill = np.flatnonzero(r.mode == -1)
    assert ill.size == 1  # the run stops at the first sample where eta is undefined
    k = int(ill[0])
    # the first ill-defined sample is the first one with the (exactly measured) error outside (-p1, p2)
    outside = (r.e <= -r.p1) | (r.e >= r.p2)
    assert k == int(np.flatnonzero(outside)[0])
    assert r.not_applicable_at == pytest.approx(r.t[k]) and r.t[k] >= 2.0
    assert not r.applicable and r.metrics is None and f"t = {r.t[k]:.4g} s" in r.message
    assert np.all(np.isnan(r.theta[k + 1:])) and np.all(np.isfinite(r.theta[:k + 1]))
    # the PPMC in the same situation keeps a defined command and does not diverge
    p = simulate(tight, s, "ppmc")
    assert not p.metrics.diverged and np.all(np.isfinite(p.u_cmd))
