"""Counterexamples ranked by what they tell the user (issue 23).

Independent references: the simulator (``simulate``), not the map -- at 500 Hz the simulated loop runs away
(|e| ~ 1000 rad), so a saddle orbit of amplitude 2e-4 rad must not be what is shown; a neutral ±i_max family that random
starts lock into in the simulator is an attracting set.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from ppmc_verify.sampled.analysis import analyse_sampled
from ppmc_verify.sampled.exact_map import exact_data_of_sampled
from ppmc_verify.sampled.orbits import default_starts, sampled_describe, search_orbits
from ppmc_verify.sampled.pwa import build_sampled_pwa
from ppmc_verify.sampled.replay import replay_scenario
from ppmc_verify.sim.simulate import simulate
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.implementation import options_for, options_gainset


@pytest.fixture(scope="module")
def paper():
    return default_gainset()


def test_divergence_is_shown_before_a_saddle_orbit_at_500_hz(paper):
    o = options_for(paper, rate=500.0)
    run = simulate(paper.with_updates(**{"controller.sample_rate": 500.0}), "I", "ppmc")
    assert np.nanmax(np.abs(run.e)) > 100.0  # the reference: the simulator runs away (the observer diverges)
    assert math.isfinite(run.metrics.max_current) and run.metrics.max_current > paper.plant.i_max  # was null
    res = analyse_sampled(paper, o, starts=20, steps=600)
    cx = res.counterexample
    assert res.verdict == "fails"
    assert cx["kind"] == "divergence", (cx["kind"], res.message)
    assert any("unstable equilibrium" in a for a in cx.get("also_found", ()))


def test_neutral_saturated_family_is_described_as_an_attracting_set(paper):
    """Backward-difference velocity at 1 kHz: every sample at ±i_max, the position neutral (monodromy radius 1):
    the orbit alone is not attracting, the family is -- the simulator locks into it."""
    o = options_for(paper, velocity="backward_difference")
    pwa = build_sampled_pwa(paper, o)
    data = exact_data_of_sampled(pwa, paper)
    s = search_orbits(pwa, data, default_starts(pwa, 20), steps=1500, enumerate_up_to=1, describe=sampled_describe(pwa))
    fam = [x for x in s.orbits if x.neutral]
    assert fam, [x.cell_names for x in s.orbits]
    f = fam[0]
    d = f.to_dict()
    assert d["family"]["attracting"] and 0 < d["family"]["attracts_starts"] <= d["family"]["starts"] == 20
    assert d["family"]["description"].startswith("neutral family; attracts ")
    assert s.orbits[0].attracting or s.orbits[0].family_attracting  # an attracting set leads
    run = simulate(options_gainset(paper, o), replay_scenario(f.start[0], f.start[1], duration=2.0), "ppmc")
    tail = np.abs(run.u_applied[-50:])
    assert np.allclose(tail, paper.plant.i_max)  # the simulator's tail is saturated at every sample: in the family
