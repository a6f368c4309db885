"""The continuous loop's PPMC fast path (sim/continuous.py, Ppmc.node_law) equals the generated law.

The law (24)-(25) split as time part + gain-only coefficients (Derivation.affine_split, proved by sympy)
must give the same command, mode and feasibility as the generated functions (command_tv) -- the
independent reference is sympy's lambdify of the unsplit expressions -- and a continuous run on the fast path
must follow the same modes as the run on command_tv.
"""

from __future__ import annotations

import numpy as np
import pytest

from ppmc_verify.sim.controllers import Ppmc
from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import build_model


@pytest.fixture(scope="module")
def ppmc():
    return Ppmc(build_model(default_gainset()))


def test_every_law_expression_splits(ppmc) -> None:
    D = ppmc.loop.derivation
    for name in ("sigma_sum", "s1", "s2", "u0", "u1", "u2"):
        assert D.affine_split(name) is not None, name


def test_node_law_equals_the_generated_functions(ppmc) -> None:
    rng = np.random.default_rng(7)
    t = np.sort(rng.uniform(0.0, 3.0, 200))
    terms = ppmc.node_terms(t)
    assert terms is not None
    law = ppmc.node_law(terms)
    tvs = list(zip(*ppmc.time_values(t)))
    modes = set()
    for i, tt in enumerate(t):
        for _ in range(5):
            x1, x2 = rng.normal(0, 0.5), rng.normal(0, 20.0)
            f, dh = rng.normal(0, 50.0), rng.normal(0, 500.0)
            ref = ppmc.command_tv(float(tt), x1, x2, f, dh, tvs[i])
            got = law(float(tt), x1, x2, f, dh, i)
            assert got[1:] == ref[1:]
            assert got[0] == pytest.approx(ref[0], rel=1e-9, abs=1e-9)
            modes.add(ref[1])
    assert {0, 1, 2} <= modes  # every branch of (24) was exercised


def test_continuous_run_follows_the_same_modes_on_both_paths(monkeypatch) -> None:
    from ppmc_verify.sim.scenarios import builtin_case
    from ppmc_verify.sim.simulate import simulate

    gs = default_gainset()
    scn = builtin_case("II")
    fast = simulate(gs, scn, "ppmc", continuous=True, duration=0.3)
    monkeypatch.setattr(Ppmc, "node_terms", lambda self, t: None)  # the generated functions' path
    slow = simulate(gs, scn, "ppmc", continuous=True, duration=0.3)
    assert np.array_equal(fast.mode, slow.mode)
    assert np.allclose(fast.theta, slow.theta, rtol=0, atol=1e-10)
