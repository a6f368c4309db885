"""The sampled-performance certificate (issue 22): the robust invariant set of the asymptotic loop.

Adversarial first: tampered certificates (set shrunk or grown, a multiplier dropped, the gain set or the rate
changed) are rejected; the configuration with a known violation never gets "holds".  Independent references:
the checker's map against ``simulate`` step by step (its own plant sampling and the derivation's law), and
simulated trajectories under loads in W that, once in E, stay in E.
"""

from __future__ import annotations

import copy
import json
import math
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from ppmc_verify.checker.dispatch import bind, check_certificate
from ppmc_verify.checker.performance_cert import performance_map
from ppmc_verify.theory.gainset import load_gainset
from ppmc_verify.sampled.performance import run_gainset as options_gainset
from ppmc_verify.theory.implementation import options_for

ROOT = Path(__file__).resolve().parents[1]
OPTION_SETS = {"own": {}, "backward": {"velocity": "backward_difference"}, "delay": {"delay": 1.0}}


@pytest.fixture(scope="module")
def paper():
    return load_gainset(ROOT / "examples" / "paper-pmsm.toml")


@pytest.fixture(scope="module")
def cert(paper):
    from ppmc_verify.certificate.performance import performance_certificate
    from ppmc_verify.lmi.invariant import synthesise

    o = options_for(paper)
    sol = synthesise(paper.normalised(), o.to_dict(), T0=Fraction(1))
    assert sol.ok, sol.message
    return json.loads(json.dumps(performance_certificate(paper, o, sol)))


def _scaled_P(doc, factor):
    d = copy.deepcopy(doc)
    d["variables"]["P"] = [[str(Fraction(x) * factor) for x in row] for row in d["variables"]["P"]]
    return d


def test_the_paper_certificate_holds(cert):
    res = check_certificate(cert)
    assert res.success, res.message
    assert {c.name for c in res.checks} >= {"invariance", "cell: |u0| < i_max (unsaturated)", "envelope[vertex 0]"}


def test_a_shrunk_set_is_not_invariant(cert):
    res = check_certificate(_scaled_P(cert, 10 ** 4))  # E shrunk 100x: the load pushes the state out
    assert not res.success and res.failing == "invariance"


def test_a_grown_set_leaves_the_envelope_or_the_cell(cert):
    res = check_certificate(_scaled_P(cert, Fraction(1, 4)))  # E grown 2x
    assert not res.success and (res.failing.startswith("envelope") or res.failing.startswith("cell"))


@pytest.mark.parametrize("key", ["mu", "nu"])
def test_a_dropped_multiplier_fails(cert, key):
    d = copy.deepcopy(cert)
    m = d["sampled"]["multipliers"]
    m[key] = ["0"] * len(m[key]) if isinstance(m[key], list) else "0"
    assert not check_certificate(d).success


def test_an_inflated_multiplier_breaks_the_constant(cert):
    d = copy.deepcopy(cert)
    d["sampled"]["multipliers"]["lambda"] = "1"
    res = check_certificate(d)
    assert not res.success and res.failing == "S-procedure constant"


def test_a_changed_gain_set_is_rejected(cert, paper):
    d = copy.deepcopy(cert)
    d["gainset"]["controller"]["k1"] = 400.0  # hash no longer matches
    assert not check_certificate(d).success
    from ppmc_verify.checker.ppmc import gainset_sha256

    d["gainset_sha256"] = gainset_sha256(d["gainset"])  # consistent, but the loop is another: the proof fails
    assert not check_certificate(d).success


def test_a_changed_rate_is_rejected(cert, paper):
    d = copy.deepcopy(cert)
    d["sampled"]["options"]["rate_hz"] = 250.0
    res = check_certificate(d)
    bound = bind(res, kind="sampled-performance", sha256=paper.sha256(), what="paper", gainset=paper.normalised())
    assert not bound.success  # the binding names the rate even if the set happened to pass at 250 Hz
    assert "rate_hz" in bound.message or not res.success


def test_the_servo_never_holds():
    from ppmc_verify.sampled.performance import analyse_performance

    gs = load_gainset(ROOT / "examples" / "servo-weak-motor.toml")
    res = analyse_performance(gs, options_for(gs))
    assert res.verdict != "holds"


def _states_from_run(run, gs, o, pm):
    """zeta_k of the checker's map from the simulator's traces (a = -T_L / J_true)."""
    p = gs.plant
    Jt = (1 + p.inertia_error) * p.J
    A, W = gs.reference.amplitude, gs.reference.omega
    t = np.asarray(run.t)
    v = -A * W * np.sin(W * t)
    cols = {"x1": run.e, "x2": run.omega - v, "d_hat": run.d_hat, "a": -np.asarray(run.T_L) / Jt,
            "u_prev_sat": run.u_applied}
    if "w_meas" in pm.states:  # backward-difference velocity (any spelling)
        th = np.asarray(run.theta)
        cols["w_meas"] = np.concatenate([[run.omega[0] - v[0]], np.diff(th) / o.h - v[1:]])
    return np.column_stack([np.asarray(cols[s], dtype=float) for s in pm.states])


def _load_toml(knots, duration):
    from ppmc_verify.sampled.performance import scenario_toml

    return scenario_toml([[repr(t), repr(T)] for t, T in knots], duration, "w-load")


def _random_knots(gs, rng, duration, h):
    """A piecewise linear load in W with knots on the sample grid (so the map's load columns are exact)."""
    p, d = gs.plant, gs.disturbance
    Jt = (1 + p.inertia_error) * p.J
    t, T, knots = 0.0, 0.0, [(0.0, 0.0)]
    while t < duration:
        dt = h * int(rng.integers(20, 300))
        T = float(np.clip(T + rng.uniform(-1, 1) * 0.999 * Jt * d.delta1 * dt, -0.999 * Jt * d.delta0,
                          0.999 * Jt * d.delta0))
        t += dt
        knots.append((round(t, 9), T))
    return knots


@pytest.mark.parametrize("which", sorted(OPTION_SETS))
def test_the_checkers_map_is_the_simulators_loop(paper, which):
    """Independent reference: simulate (RK4 plant sampling, the derivation's law) against the checker's map."""
    from ppmc_verify.sim.scenarios import loads_scenario
    from ppmc_verify.sim.simulate import simulate

    o = options_for(paper, **OPTION_SETS[which])
    pm = performance_map(paper.normalised(), o.to_dict(), Fraction(1))
    C = np.array([[float((x.lo + x.hi) / 2) for x in f] for f in pm.succ])
    run = simulate(options_gainset(paper, o), loads_scenario(_load_toml(_random_knots(paper, np.random.default_rng(1),
                                                                                        1.6, o.h), 1.6), source="t"),
                   "ppmc")
    Z = _states_from_run(run, paper, o, pm)
    A, W, h = paper.reference.amplitude, paper.reference.omega, o.h
    beta = paper.plant.B / paper.plant.J
    t = np.asarray(run.t)
    checked = 0
    m = len(pm.states)
    qcols = [m + pm.inputs.index(q) for q in ("q1", "q2")]
    A_, W_, h_ = abs(paper.reference.amplitude), paper.reference.omega, o.h
    M2 = A_ * W_ ** 4 + paper.plant.B / ((1 + paper.plant.inertia_error) * paper.plant.J) * A_ * W_ ** 3
    qb = np.array([M2 * h_ ** 4 / 24, M2 * h_ ** 3 / 6])  # the load is linear between samples: only the reference's
    for k in range(len(t) - 2):
        if t[k] < 1.0 or run.mode[k] != 0 or abs(run.u_cmd[k]) >= paper.plant.i_max:
            continue
        tk, tn = t[k], t[k + 1]
        val = {"s": (Z[k + 1, -1] - Z[k, -1]) / h, "v": -A * W * math.sin(W * tk), "alpha": -A * W * W * math.cos(W * tk),
               "j": A * W ** 3 * math.sin(W * tk), "q1": 0.0, "q2": 0.0,
               "cw": (A * math.cos(W * tn) - A * math.cos(W * tk)) / h + A * W * math.sin(W * tn),
               "cf": (-A * W * W * math.cos(W * tn) - beta * A * W * math.sin(W * tn))
               - (-A * W * W * math.cos(W * tk) - beta * A * W * math.sin(W * tk))}
        w = np.array([val[i] for i in pm.inputs])
        pred = C @ np.concatenate([Z[k], w])
        # the residual must be what the remainder inputs q1, q2 allow (the reference's curvature over a period)
        tol = np.abs(C[:, qcols]) @ qb + 1e-7 * np.abs(Z[k + 1]) + 1e-9
        assert np.all(np.abs(pred - Z[k + 1]) <= tol), (k, pred, Z[k + 1], tol)
        checked += 1
    assert checked > 300


def test_simulated_loads_in_W_from_E_stay_in_E(paper, cert):
    """Dense simulation: random loads in W; every state in E at t >= T0 is followed by states in E (and |e| < p)."""
    from ppmc_verify.sim.scenarios import loads_scenario
    from ppmc_verify.sim.simulate import simulate

    o = options_for(paper)
    pm = performance_map(paper.normalised(), o.to_dict(), Fraction(1))
    P = np.array([[float(Fraction(x)) for x in r] for r in cert["variables"]["P"]])
    R = np.array([float(Fraction(x)) for x in cert["sampled"]["half_widths"]])
    rng = np.random.default_rng(7)
    entered = 0
    for _ in range(3):
        run = simulate(options_gainset(paper, o), loads_scenario(_load_toml(_random_knots(paper, rng, 3.0, o.h), 3.0),
                                                                 source="t"), "ppmc")
        Z = _states_from_run(run, paper, o, pm) / R
        V = np.einsum("ki,ij,kj->k", Z, P, Z)
        t = np.asarray(run.t)
        first = np.flatnonzero((t >= 1.0) & (V <= 1.0))
        if first.size:
            entered += 1
            k0 = first[0]
            assert np.all(V[k0:] <= 1.0 + 1e-9)
            assert np.all(np.abs(run.e[k0:]) < 0.1)
    assert entered >= 1


def test_disturbance_scale_refuted_end_is_a_verified_ramp_just_above_the_authority_limit():
    """The refuted end: b_true i_max < scale delta0 (hand-derived: 1.5 n_p psi_f / J_true i_max / delta0), the
    counterexample at that scale checked exactly; below the limit the ramp proves nothing (None)."""
    from ppmc_verify.sampled.brackets import _scaled, brackets
    from ppmc_verify.sampled.performance import authority_counterexample, run_gainset

    gs = load_gainset(ROOT / "examples" / "servo-weak-motor.toml")
    o = options_for(gs)
    g = run_gainset(gs, o)
    p = gs.plant
    limit = 1.5 * p.n_p * p.psi_f / ((1 + p.inertia_error) * p.J) * p.i_max / gs.disturbance.delta0
    b = brackets(g, o, invariant_ok=False, refute=authority_counterexample)["disturbance_scale"]
    assert limit < b["refuted"] <= limit * 1.0021
    cx = authority_counterexample(_scaled(g, b["refuted"]), t_cap=3600.0)
    assert cx is not None and cx["check"].success
    assert authority_counterexample(_scaled(g, limit * 0.99)) is None
    assert b["certified"] is None and "not verified" in b["reason"]
