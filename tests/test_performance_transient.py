"""Part B of "Prescribed performance (DSP rate)" (issue 22): the verified transient from x(0) into E.

Adversarial first: a tampered transient (horizon shortened so that t_N < T0 or the handover fails, a grid too
coarse, the reduction direction dropped, the order limit cut, the gain set's initial state or rate changed) is
rejected; a gain set whose e(0) is outside the envelope never gets "holds".  Independent references: the
checker's law (u = u0 - min(s1, 0)/b + min(s2, 0)/b, saturated) against the simulator's (the derivation's KKT
solution) along runs through the constrained and saturated cells, and the checker's zonotopes against dense
simulations under random loads in W at every sample.
"""

from __future__ import annotations

import copy
import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest

from ppmc_verify.checker.dispatch import check_certificate
from ppmc_verify.checker.period import PeriodMap
from ppmc_verify.checker.transient import direction_basis, hull, propagate
from ppmc_verify.sampled.performance import run_gainset
from ppmc_verify.sampled.transient import steady_direction, transient_certificate
from ppmc_verify.theory.gainset import load_gainset
from ppmc_verify.theory.implementation import options_for

from test_performance_cert import _load_toml, _random_knots, _states_from_run

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def paper():
    return load_gainset(ROOT / "examples" / "paper-pmsm.toml")


@pytest.fixture(scope="module")
def e_doc():
    """The shipped invariant-set certificate of the paper (own options; format 1, re-checked elsewhere)."""
    return json.loads((ROOT / "certificates" / "paper-pmsm-performance.json").read_text())


@pytest.fixture(scope="module")
def full(e_doc):
    doc, res, srch = transient_certificate(e_doc)
    assert doc is not None, srch.message
    return doc


def _tampered(doc, **changes):
    d = copy.deepcopy(doc)
    d["sampled"]["transient"].update(changes)
    return d


def _with_gainset(doc, path, value):
    from ppmc_verify.checker.ppmc import gainset_sha256

    d = copy.deepcopy(doc)
    node = d["gainset"]
    *head, last = path.split(".")
    for k in head:
        node = node[k]
    node[last] = value
    d["gainset_sha256"] = gainset_sha256(d["gainset"])  # a consistent hash: only the mathematics can refuse it
    return d


def test_the_paper_transient_holds(full):
    res = check_certificate(full)
    assert res.success, res.message
    names = {c.name for c in res.checks}
    assert {"transient: horizon", "transient: envelope", "transient: handover Z_N in E", "invariance"} <= names
    assert "ALL t >= 0" in res.covers


def test_a_horizon_before_T0_is_rejected(full):
    res = check_certificate(_tampered(full, horizon_steps=800))
    assert not res.success and res.failing == "transient: horizon"


def test_a_horizon_where_the_set_is_not_yet_in_E_is_rejected(e_doc):
    """E re-certified from T0 = 0.1 s (its cell test holds there too); at 0.1 s the transient is far from E."""
    doc, _, srch = transient_certificate(e_doc)
    d = copy.deepcopy(doc)
    d["sampled"]["T0"] = "1/10"
    d["sampled"]["transient"]["horizon_steps"] = 100
    res = check_certificate(d)
    assert not res.success and res.failing == "transient: handover Z_N in E", res.message


def test_a_coarse_grid_is_rejected(full):
    res = check_certificate(_tampered(full, rounding_bits=24))
    assert not res.success and res.failing.startswith("transient")


def test_a_finer_grid_still_holds(full):
    """Sound in both directions: more bits is a tighter enclosure, never a refusal."""
    assert check_certificate(_tampered(full, rounding_bits=128)).success


def test_the_reduction_direction_dropped_is_rejected(full):
    res = check_certificate(_tampered(full, reduction_basis=[[str(int(i == j)) for j in range(4)] for i in range(4)]))
    assert not res.success and res.failing.startswith("transient"), res.message


def test_an_order_limit_cut_is_rejected(full):
    # too few generators: the set grows until it reaches the envelope (or, cut less, misses E at t_N)
    res = check_certificate(_tampered(full, order_limit=9))
    assert not res.success and res.failing in ("transient: propagation", "transient: handover Z_N in E"), res.message


@pytest.mark.parametrize("bad", [{"rounding_bits": 100000}, {"order_limit": 2}, {"horizon_steps": -1},
                                 {"method": "box"}, {"reduction_basis": [["1", "0"], ["0", "1"]]}, {"reduction_basis": [["0"] * 4] * 4}])
def test_malformed_transient_parameters_are_format_errors(full, bad):
    from ppmc_verify.errors import CertificateFormatError

    with pytest.raises(CertificateFormatError):
        check_certificate(_tampered(full, **bad))


def test_the_initial_state_outside_the_envelope_is_rejected(full):
    # e(0) = theta(0) - A = -2 - 1.5 pi < -p1(0) = -(2 pi + 0.1)
    res = check_certificate(_with_gainset(full, "initial.theta", -2.0))
    assert not res.success and res.failing == "transient: propagation"
    assert "step 0 " in res.message


def test_a_changed_initial_state_without_a_new_hash_is_rejected(full):
    d = copy.deepcopy(full)
    d["gainset"]["initial"]["omega"] = 5.0
    res = check_certificate(d)
    assert not res.success and res.failing == "gainset hash"


def test_a_changed_rate_is_rejected(full):
    d = copy.deepcopy(full)
    d["sampled"]["options"]["rate_hz"] = 500.0
    res = check_certificate(d)
    assert not res.success  # E's map and the transient's both move: some inclusion fails


def test_a_gain_set_with_e0_outside_the_envelope_never_holds(paper):
    from ppmc_verify.sampled.performance import analyse_performance

    gs = paper.with_updates(**{"initial.theta": -2.0})
    res = analyse_performance(gs, options_for(gs), margins=False)
    assert res.verdict != "holds"


def test_the_checkers_law_is_the_simulators_through_every_cell(paper):
    """Independent reference: the simulator's command (derivation's KKT law) against the checker's forms
    u = u0 - min(s1, 0)/b + min(s2, 0)/b with sigma_i(t_k), along a run that starts outside the envelope
    (C1 active, saturation) and settles (Omega0)."""
    from ppmc_verify.sim.scenarios import loads_scenario
    from ppmc_verify.sim.simulate import simulate

    gs = paper.with_updates(**{"initial.theta": -2.0, "initial.omega": -50.0})
    o = options_for(gs)
    g = run_gainset(gs, o)
    tm = PeriodMap(g.normalised(), o.to_dict())
    run = simulate(g, loads_scenario(_load_toml(_random_knots(gs, np.random.default_rng(2), 0.4, o.h), 0.4),
                                     source="t"), "ppmc")

    class PM:
        states = tm.states

    Z = _states_from_run(run, gs, o, PM)
    A, W = g.reference.amplitude, g.reference.omega
    t = np.asarray(run.t)
    mid = lambda f: np.array([float((x.lo + x.hi) / 2) for x in f])  # noqa: E731
    u0f, s1f, s2f = mid(tm.u0), mid(tm.s_lin[0]), mid(tm.s_lin[1])
    ix = {s: i for i, s in enumerate(tm.V)}
    m = len(tm.states)
    seen = set()
    for k in range(len(t) - 1):
        x = np.zeros(len(tm.V))
        x[:m] = Z[k]
        x[ix["v"]], x[ix["alpha"]] = -A * W * np.sin(W * t[k]), -A * W * W * np.cos(W * t[k])
        sig = []
        for sd in tm.sides:
            e = float(sd["p0"]) * np.exp(-float(sd["a"]) * t[k])
            p, dp, ddp = e + float(sd["p_inf"]), -float(sd["a"]) * e, float(sd["a"]) ** 2 * e
            l1, l2 = g.controller.l1, g.controller.l2
            eps = float(tm.eps[0]) * np.exp(-float(tm.eps[2]) * t[k]) + float(tm.eps[1])
            sig.append(l1 * l2 * p + (l1 + l2) * dp + ddp - eps)
        s1, s2 = s1f @ x + sig[0], s2f @ x + sig[1]
        u = u0f @ x - min(s1, 0.0) / float(tm.b) + min(s2, 0.0) / float(tm.b)
        assert abs(u - run.u_cmd[k]) <= 1e-9 * max(1.0, abs(u)) + 1e-9, (k, u, run.u_cmd[k])
        us = max(-float(tm.i_max), min(float(tm.i_max), u))
        seen.add((int(run.mode[k]), us != u))
    assert {(1, True), (0, False)} <= seen, seen  # C1 active and saturated, and the linear cell, both exercised


@pytest.mark.parametrize("which", ["own", "delay"])
def test_the_zonotopes_contain_dense_simulations(paper, which):
    """Random loads in W (simulate): every simulated state at every sample lies in the checker's set's hull."""
    from ppmc_verify.sim.scenarios import loads_scenario
    from ppmc_verify.sim.simulate import simulate

    o = options_for(paper, **({"delay": 1.0} if which == "delay" else {}))
    g = run_gainset(paper, o)
    tm = PeriodMap(g.normalised(), o.to_dict())
    B, N = 64, 400
    H = []
    for r in propagate(tm, N, B, 40, [Fraction(1)] * len(tm.states), direction_basis(steady_direction(tm), tm.states.index("a"))):
        H.append(np.array([[float(lo), float(hi)] for lo, hi in hull(r, B)]))
        if "stop" in r:
            break
    H = np.array(H)
    assert len(H) > 90  # with a sample of delay the set reaches the envelope at about step 96 (0.096 s)
    rng = np.random.default_rng(11)

    class PM:
        states = tm.states

    inner = 0.0
    for _ in range(3):
        run = simulate(g, loads_scenario(_load_toml(_random_knots(paper, rng, N * o.h, o.h), N * o.h), source="t"),
                       "ppmc")
        Z = _states_from_run(run, paper, o, PM)
        n = min(len(Z), len(H))
        lo, hi = H[:n, :, 0], H[:n, :, 1]
        tol = 1e-9 * (1 + np.abs(Z[:n]))
        assert np.all(Z[:n] >= lo - tol) and np.all(Z[:n] <= hi + tol)
        inner = max(inner, float(np.max(np.abs(Z[1:n, 0] - (lo[1:, 0] + hi[1:, 0]) / 2) / (hi[1:, 0] - lo[1:, 0]))))
    assert inner > 0.05  # the sets are not vacuous: the simulations come near their edges in e


def test_the_handover_test_is_sound_and_not_vacuous():
    """Independent reference: every vertex of random small zonotopes accepted by the test lies in E (P = diag);
    a set whose centre alone is outside E (A > 1) is never accepted, however thin."""
    import itertools

    from ppmc_verify.checker.transient import in_ellipsoid

    rng = np.random.default_rng(5)
    B = 32
    P = [[Fraction(2), Fraction(0)], [Fraction(0), Fraction(1, 2)]]
    R = [Fraction(1), Fraction(1)]
    accepted = 0
    for _ in range(200):
        c = [int(x) for x in rng.integers(-(1 << 31), 1 << 31, size=2)]
        G = [[int(x) for x in rng.integers(-(1 << 28), 1 << 28, size=2)] for _ in range(3)]
        ok, A, Q = in_ellipsoid(c, G, B, P, R)
        if ok:
            accepted += 1
            for s in itertools.product((-1, 1), repeat=3):
                z = [Fraction(c[i] + sum(si * g[i] for si, g in zip(s, G)), 1 << B) for i in range(2)]
                assert 2 * z[0] ** 2 + z[1] ** 2 / 2 <= 1
    assert accepted > 10
    assert not in_ellipsoid([3 << B, 0], [[1, 0]], B, P, R)[0]  # centre at zeta = (3, 0): A = 18 > 1


def test_the_float_prefilter_never_skips_a_set_the_exact_test_accepts():
    """The producer's float pre-test (it only skips the exact handover test) against the exact test on random sets
    around E's boundary (a full 3x3 P, off-grid radii): accepted exactly => passed by the prefilter; and the
    prefilter is not vacuous (it rejects most sets the exact test rejects)."""
    from ppmc_verify.checker.transient import in_ellipsoid
    from ppmc_verify.sampled.transient import _may_be_in_E

    rng = np.random.default_rng(11)
    B = 40
    M = rng.normal(size=(3, 3))
    Pq = [[Fraction(float(x)).limit_denominator(1 << 20) for x in r] for r in (M @ M.T + 0.5 * np.eye(3))]
    P = [[(Pq[i][j] + Pq[j][i]) / 2 for j in range(3)] for i in range(3)]
    R = [Fraction(3, 7), Fraction(5), Fraction(1, 1000)]
    Pf = np.array([[float(x) for x in r] for r in P])
    Rf = np.array([float(x) for x in R])
    agree = rejected = 0
    for k in range(400):
        scale = 10 ** rng.uniform(-1.5, 0.2)
        c = [int(x * float(r) * scale * (1 << B)) for x, r in zip(rng.normal(size=3), R)]
        G = [[int(x * float(r) * scale * (1 << B) / 4) for x, r in zip(rng.normal(size=3), R)]
             for _ in range(k % 5)]
        exact = in_ellipsoid(c, G, B, P, R)[0]
        pre = _may_be_in_E(c, G, B, Pf, Rf)
        assert pre or not exact, (c, G)
        agree += exact
        rejected += (not pre) and (not exact)
    assert agree > 20 and rejected > 100
