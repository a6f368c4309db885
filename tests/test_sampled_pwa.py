"""The sampled-data PWA map (ppmc_verify.sampled.pwa) against the simulator, step by step.

The reference is `simulate` (RK4 substeps for the plant, the controller's own code path for the
observer and the KKT law); the map is built independently from the derived law's coefficients
and the closed-form ZOH.  The same state sequence must come out of both.
"""

from __future__ import annotations

import itertools
import json

import numpy as np
import pytest

from ppmc_verify.errors import InputError
from ppmc_verify.sampled.pwa import build_sampled_pwa, REGIONS, SATURATIONS
from ppmc_verify.sampled.replay import replay_scenario, states_from_run
from ppmc_verify.theory.implementation import at_rest_gainset, options_for
from ppmc_verify.sim.simulate import simulate
from ppmc_verify.theory.gainset import default_gainset

# (velocity, delay, inertia mismatch, observer current, bound in QP): every velocity x delay x
# mismatch combination, the two observer inputs and the QP bound spread over them
OPTION_SETS = [
    (vel, delay, mis, oc, bq, od)
    for (vel, delay, mis), (oc, bq), od in zip(
        itertools.product(("exact", "backward-difference"), (0.0, 1.0, 0.4), (True, False)),
        itertools.cycle([("saturated", False), ("commanded", True), ("commanded", False), ("saturated", True)]),
        itertools.cycle(["euler", "exact-hold", "tustin"]))
]


def _gs(vel, delay, mis, oc, bq, od="euler"):
    g = at_rest_gainset(default_gainset())
    return g.with_updates(**{"implementation.velocity": vel, "implementation.delay_samples": delay,
                             "implementation.observer_discretisation": od,
                             "implementation.observer_current": oc, "implementation.current_bound_in_qp": bq,
                             "plant.inertia_error": g.plant.inertia_error if mis else 0.0})


VISITED: set[int] = set()


@pytest.mark.parametrize("vel,delay,mis,oc,bq,od", OPTION_SETS)
def test_map_equals_simulate_step_by_step(vel, delay, mis, oc, bq, od):
    g = _gs(vel, delay, mis, oc, bq, od)
    P = build_sampled_pwa(g, plant="rk4")  # the simulator's plant arithmetic; ZOH vs RK4 below
    assert P.options.velocity == vel and P.options.delay_samples == delay and P.options.observer_discretisation == od
    for x1, x2 in ((0.09, -40.0), (-0.05, 25.0)):  # starts in saturation and in an active region
        run = simulate(g, replay_scenario(x1, x2, duration=0.15), "ppmc")
        n = len(run.t) - 1
        # the simulator's state at every sample, in the map's coordinates
        Zsim = states_from_run(P, run)
        # one step of the map from each simulated state gives the next simulated state
        for k in range(n):
            z_next, c = P.step(Zsim[k])
            VISITED.add(int(c))
            scale = 1.0 + np.abs(Zsim[k + 1])
            assert np.all(np.abs(z_next - Zsim[k + 1]) <= 1e-9 * scale), (k, P.states, z_next - Zsim[k + 1])
            # the applied current and (without the QP bound) the law's mode agree too
            assert abs(P.current(Zsim[k]) - run.u_applied[k]) <= 1e-9 * (1 + P.params.i_max)
            if not bq:
                assert REGIONS.index(P.cells[c].region) == run.mode[k]
        # iterated from z_0 the map reproduces the whole sequence until rounding is amplified
        # (the oscillating loops amplify 1e-16 by ~1.5 per step): the first 25 samples
        Z, _ = P.iterate(P.initial_state(x1, x2), 25)
        assert np.all(np.abs(Z - Zsim[:26]) <= 1e-9 * (1.0 + np.abs(Zsim[:26])))


def test_exact_zoh_map_is_the_rk4_map_within_truncation():
    g = _gs("backward-difference", 0.4, True, "saturated", False)
    Pz, Pr = build_sampled_pwa(g), build_sampled_pwa(g, plant="rk4")
    for cz, cr in zip(Pz.cells, Pr.cells):
        # RK4 truncation (~(beta h_s)^4 / 120 per substep), amplified by the observer's 1/h difference
        assert np.allclose(cz.Phibar, cr.Phibar, rtol=1e-9, atol=1e-9)
        assert np.array_equal(cz.E, cr.E)


def test_every_cell_is_exercised():
    if len(VISITED) < 9:  # the parametrised test above runs first in file order
        for args in OPTION_SETS:
            g = _gs(*args)
            P = build_sampled_pwa(g)
            for x1, x2 in ((0.09, -40.0), (-0.05, 25.0)):
                _, C = P.iterate(P.initial_state(x1, x2), 150)
                VISITED.update(int(c) for c in C)
    assert VISITED == set(range(9)), sorted(VISITED)


def test_batch_iteration_equals_single():
    g = _gs("backward-difference", 1, True, "saturated", False)
    P = build_sampled_pwa(g)
    rng = np.random.default_rng(3)
    Z0 = np.array([P.initial_state(rng.uniform(-0.1, 0.1), rng.uniform(-40, 40)) for _ in range(5)])
    # einsum and @ round differently and the oscillating loop amplifies that: a short horizon
    Zb, Cb = P.iterate_batch(Z0, 30)
    for i in range(5):
        Z, C = P.iterate(Z0[i], 30)
        assert np.array_equal(C, Cb[i]) and np.allclose(Z, Zb[i], rtol=1e-9, atol=1e-9)



def test_batch_iteration_freezes_huge_and_non_finite_states():
    g = _gs("backward-difference", 1, True, "saturated", False)
    P = build_sampled_pwa(g)
    rng = np.random.default_rng(4)
    good = np.array([P.initial_state(rng.uniform(-0.1, 0.1), rng.uniform(-40, 40)) for _ in range(3)])
    huge, nan = good[0] * 0 + 2e12, good[1] * np.nan
    Zb, Cb = P.iterate_batch(np.vstack([good[:1], huge, good[1:2], nan, good[2:]]), 30)
    Zr, Cr = P.iterate_batch(good, 30)
    assert np.all(np.isnan(Zb[[1, 3], 1:])) and np.all(Cb[[1, 3]] == -1)  # frozen from the first step on
    assert np.array_equal(Cb[[0, 2, 4]], Cr) and np.allclose(Zb[[0, 2, 4]], Zr, rtol=1e-12, atol=1e-12)


def test_cells_cover_and_export():
    g = _gs("exact", 0, True, "saturated", False)
    P = build_sampled_pwa(g)
    assert [c.name for c in P.cells] == [f"{r}/{s}" for r in REGIONS for s in SATURATIONS]
    rng = np.random.default_rng(1)
    for _ in range(200):  # the cell the rules pick satisfies that cell's rows (closed cells)
        z = np.array([rng.uniform(-0.2, 0.2), rng.uniform(-80, 80), rng.uniform(-3e4, 3e4)])
        c = P.cells[P.cell_of(z)]
        assert np.all(c.E @ np.append(z, 1.0) >= -1e-9)
    d = json.loads(json.dumps(P.to_pwa_dict()))
    assert d["time"] == "discrete" and d["sample_time"] == pytest.approx(1e-3) and d["n"] == 4
    assert len(d["modes"]) == 9 and d["modes"][0]["contains_origin"] is True
    assert all(not m["contains_origin"] for m in d["modes"][1:])
    assert d["constant_coordinate"] == 3 and all(row[-1] == (1.0 if i == 3 else row[-1]) for m in d["modes"]
                                                 for i, row in enumerate(m["A"]))
    # the continuous-time reader refuses a discrete map with the rule (never runs the wrong LMIs on it)
    from ppmc_verify.theory.pwa import PwaFormatError, pwa_from_dict

    with pytest.raises(PwaFormatError, match="time = 'discrete'"):
        pwa_from_dict(d)


def test_bad_options_are_input_errors():
    g = default_gainset()
    with pytest.raises(InputError, match="velocity"):
        options_for(g, velocity="magic")
    with pytest.raises(InputError, match="rate"):
        options_for(g, rate=-5.0)
    with pytest.raises(InputError, match="delay"):
        options_for(g, delay=3)
