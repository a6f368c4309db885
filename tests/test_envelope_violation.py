"""Counterexample kind "envelope violation": a disturbance within Assumption 1 drives e out of (-p1_inf, p2_inf).

Independent references: the simulator (``simulate``: RK4 substeps of (30) with the scenario's load
profile, its own observer and law) for the load columns of the map and for the replay of the
witness; hand-written bounds of Assumption 1 for the refusals.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from fractions import Fraction as F

import numpy as np
import pytest

from ppmc_verify.sampled.envelope import EnvelopeClaim, envelope_counterexample, load_columns_exact, load_scenario_of, search_envelope_violation, verify_envelope_violation
from ppmc_verify.sampled.intervals import dyadic_data
from ppmc_verify.sampled.exact_map import exact_data_of_sampled
from ppmc_verify.sampled.pwa import build_sampled_pwa, load_columns
from ppmc_verify.sampled.replay import states_from_run
from ppmc_verify.theory.implementation import options_for, options_gainset
from ppmc_verify.sim.simulate import simulate
from ppmc_verify.theory.gainset import default_gainset


@pytest.fixture(scope="module")
def weak():
    """i_max = 2 A: b i_max = 5625 rad/s^2 < delta0 = 8000, so a load within Assumption 1 overpowers the motor."""
    g = default_gainset().with_updates(**{"plant.i_max": 2.0})
    o = options_for(g, velocity="exact", delay=0.0)
    pwa = build_sampled_pwa(g, o)
    data = exact_data_of_sampled(pwa, g)
    srch = search_envelope_violation(pwa, data, g)
    return g, o, pwa, data, srch


def _bounds(g):
    return dict(rate=F(1000), delta0=F(8000), delta1=F(12000), p1_inf=F(1, 10), p2_inf=F(1, 10))


@pytest.mark.parametrize("kw", [dict(velocity="exact", delay=0.0), dict(velocity="backward_difference", delay=0.0),
                                dict(velocity="exact", delay=1.0, observer_discretisation="exact-hold")])
def test_load_columns_match_the_simulator(kw):
    g = default_gainset()
    o = options_for(g, **kw)
    pwa = build_sampled_pwa(g, o, plant="rk4")
    rng = np.random.default_rng(3)
    a = np.concatenate([[0.0], np.cumsum(rng.uniform(-12.0, 12.0, 60))])  # slopes within delta1 h
    claim = EnvelopeClaim(a=tuple(F(float(x)) for x in a), cells=(0,) * 60)
    J_true = (1.0 + g.plant.inertia_error) * g.plant.J
    scn, _ = load_scenario_of(claim, rate=o.rate, J_true=J_true)
    run = simulate(options_gainset(g, o), scn, "ppmc")
    Zs = states_from_run(pwa, run)
    D = load_columns(pwa)
    z = Zs[0]
    for k in range(60):
        c = pwa.cells[pwa.cell_of(z)]
        z = c.Phi @ z + c.gamma + D @ np.array([a[k], (a[k + 1] - a[k]) * o.rate])
        np.testing.assert_allclose(z, Zs[k + 1], rtol=1e-7, atol=1e-10)
    # the rigorous enclosure contains the float columns
    Dq, Dr = load_columns_exact(g, o.to_dict())
    for i in range(pwa.n):
        for j in range(2):
            assert abs(float(Dq[i][j]) - D[i, j]) <= float(Dr[i][j]) + 1e-12 * (1 + abs(D[i, j]))


def test_false_witnesses_are_refused(weak):
    g, o, pwa, data, srch = weak
    assert srch.claim is not None, srch.message
    cl = srch.claim
    dd = dyadic_data(data)
    Dq, Dr = load_columns_exact(g, o.to_dict())
    b = _bounds(g)
    # one slope of 12001 rad/s^3 > delta1: refused as a witness, whatever the trajectory does
    a = list(cl.a)
    a[1] = F(12001, 1000)
    chk = verify_envelope_violation(dd, Dq, Dr, replace(cl, a=tuple(a)), **b)
    assert not chk.ok and "delta1" in chk.message
    # |d| beyond delta0
    a = [F(0)] + [F(8001)] * (len(cl.a) - 1)
    chk = verify_envelope_violation(dd, Dq, Dr, EnvelopeClaim(a=tuple(a), cells=cl.cells), **b)
    assert not chk.ok
    # the same witness stopped 60 samples early has not left the envelope yet
    N = len(cl.cells)
    short = EnvelopeClaim(a=cl.a[:N - 59], cells=cl.cells[:N - 60])
    chk = verify_envelope_violation(dd, Dq, Dr, short, **b)
    assert not chk.ok and "not strictly outside" in chk.message
    # a wrong cell claimed for the last step
    bad = replace(cl, cells=cl.cells[:-1] + ((cl.cells[-1] + 1) % 9,))
    assert not verify_envelope_violation(dd, Dq, Dr, bad, **b).ok
    # a larger envelope (p_inf = 0.2) is not left by this witness
    assert not verify_envelope_violation(dd, Dq, Dr, cl, **{**b, "p2_inf": F(1, 5), "p1_inf": F(1, 5)}).ok


def test_violation_found_verified_and_replayed(weak):
    g, o, pwa, data, srch = weak
    chk = srch.check
    assert chk.ok and chk.max_abs_d <= 8000 and chk.max_abs_d_dot <= 12000
    lo, hi = chk.e_final
    assert lo > F(1, 10) or hi < -F(1, 10)
    cx, _ = envelope_counterexample(g, pwa, data)
    assert cx["kind"] == "envelope violation" and cx["inside_envelope"] is False and cx["period"] is None
    rp = cx["replay"]
    assert rp["replayed"], rp["note"]
    # the simulator (RK4, its own law and observer) leaves the envelope at the same sample, give or take one
    assert abs(rp["first_exit_sample"] - cx["steps"]) <= 1


def test_paper_configuration_reports_its_closest_approach():
    """No violation at the paper's 1 kHz; the closest approach matches the continuous-time estimate.

    Reference (by hand, continuous time, nominal inertia): under the steepest ramp d' = delta1 the observer
    (8) lags by e_d = delta1 / L = 10 rad/s^2 and the baseline loop e'' + k2 e' + k1 e = -e_d settles at
    |e| = delta1 / (L k1) = 12000 / (1200 * 1600) = 6.25e-3 rad, 6.25 % of p_inf.
    """
    g = default_gainset()
    o = options_for(g, velocity="exact", delay=0.0, inertia_mismatch=False)
    pwa = build_sampled_pwa(g, o)
    srch = search_envelope_violation(pwa, exact_data_of_sampled(pwa, g), g)
    assert srch.claim is None
    assert 0.0 < srch.best_ratio < 1.0 and "closest approach" in srch.message
    assert srch.best_e == pytest.approx(12000 / (1200 * 1600), rel=0.05)


def test_certify_sampled_fails_with_the_violation_and_writes_its_scenario(weak, tmp_path):
    """analyse_sampled through the CLI: verdict, JSON keys, message, and a replay scenario file that parses."""
    import json

    from typer.testing import CliRunner

    from ppmc_verify.cli import app
    from ppmc_verify.sim.scenarios import loads_scenario

    src = (Path(__file__).resolve().parents[1] / "ppmc_verify" / "data" / "paper-pmsm.toml").read_text()
    gfile = tmp_path / "weak.toml"
    gfile.write_text(src.replace("i_max = 10.0", "i_max = 2.0"))
    out = tmp_path / "cert.json"
    res = CliRunner().invoke(app, ["certify", "--sampled", str(gfile), "--velocity", "exact", "--delay", "0", "-o",
                                   str(out), "--json"], catch_exceptions=False)
    assert res.exit_code == 1, res.output
    doc = json.loads(res.output)
    st = doc["sampled"]["stability"]  # issue 22: today's at-rest block
    cx = st["counterexample"]
    assert cx["kind"] == "envelope violation" and cx["period"] is None and cx["verified"]
    assert cx["inside_envelope"] is False and cx["replay"]["replayed"]
    assert st["verdict"] == "fails" and "Assumption 1" in st["message"]
    assert st["envelope_search"]["found"]
    # b_true i_max = 6250 < delta0 = 8000: the design verdict fails by actuator authority too
    perf = doc["sampled"]["performance"]
    assert doc["sampled"]["verdict"] == perf["verdict"] == "fails" and not perf["actuator_authority"]["holds"]
    scn_files = [f for f in doc["files"] if f.endswith(".toml")]
    assert scn_files
    text = Path(scn_files[0]).read_text()
    scn = loads_scenario(text)
    # the file's load is the witness: T_L = -J_true a at the knots
    g = weak[0]
    J_true = (1.0 + g.plant.inertia_error) * g.plant.J
    a = cx["disturbance"]["knots"]
    t = scn.start_time + np.arange(len(a)) / 1000.0
    np.testing.assert_allclose(scn.load(t[1:-1]), -J_true * np.array(a[1:-1]), rtol=1e-9, atol=1e-12)
