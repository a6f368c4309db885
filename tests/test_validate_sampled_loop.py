"""The sampled loop's validation fails on a saturated oscillation (issue 12's must-show, the failing half).

The paper's gains at 1 kHz with the backward-difference velocity lock into a +-10 A oscillation. Independent
reference: the sampled loop simulated directly from the same start -- the applied current sits at +-i_max at
every sample of the tail and alternates in sign, and |e| does not converge -- not the validator's numbers.
The holding half (exact velocity, covered by its discrete certificate) is in test_sampled_verdict.py and
test_validate_cli.py.
"""

from __future__ import annotations

import numpy as np
import pytest

from ppmc_verify.sampled.orbits import default_starts
from ppmc_verify.sampled.pwa import build_sampled_pwa
from ppmc_verify.sampled.replay import replay_scenario
from ppmc_verify.theory.implementation import options_for, options_gainset
from ppmc_verify.sim.simulate import simulate
from ppmc_verify.sampled.validate import validate_sampled
from ppmc_verify.status import Status
from ppmc_verify.theory.gainset import default_gainset


@pytest.fixture(scope="module")
def paper():
    return default_gainset()


def test_backward_difference_oscillation_fails_the_validation(paper):
    o = options_for(paper, velocity="backward_difference", delay=0.0)
    pwa = build_sampled_pwa(paper, o)
    z = default_starts(pwa, 4, 1)[0]
    run = simulate(options_gainset(paper, o), replay_scenario(float(z[0]), float(z[1]), duration=0.6), "ppmc")
    tail = run.u_applied[int(0.8 * len(run.t)):]
    i_max = paper.plant.i_max
    assert np.allclose(np.abs(tail), i_max)  # saturated at every sample of the tail ...
    assert np.sum(np.diff(np.sign(tail)) != 0) > len(tail) // 4  # ... and alternating: an oscillation
    assert np.max(np.abs(run.e[int(0.8 * len(run.t)):])) > 1e-3  # not converging
    v = validate_sampled(paper, o, None, duration=0.6, spread=4)
    assert v.status is Status.FAILS, v.message
    r0 = v.runs[0]
    assert (r0.x1_0, r0.x2_0) == (float(z[0]), float(z[1]))  # the replayable start is the one simulated above
    assert r0.oscillating and not r0.converged and r0.max_abs_current_tail == pytest.approx(i_max)
    assert "oscillating" in v.message and r0.name in v.message


def test_the_pipeline_task_judges_the_gain_sets_own_sampled_loop(paper):
    # a gain set whose own implementation is the backward-difference velocity: the pipeline's sampled-loop
    # validation (no certificate for that loop) fails, and with it the Simulation claim's validation part
    from types import SimpleNamespace

    from ppmc_verify import verdicts as V
    from ppmc_verify.pipeline.run import _validate_sampled_task

    bd = paper.with_updates(**{"implementation.velocity": "backward_difference"})
    sv = _validate_sampled_task(bd, None)
    assert sv.status is Status.FAILS and any(r.oscillating for r in sv.runs)
    ok = SimpleNamespace(status=Status.HOLDS, message="continuous loop: every judged sample agrees")
    t = np.linspace(0, 1, 11)
    m = SimpleNamespace(diverged=False, diverged_at=None, first_entry_time=0.01, starts_inside=False,
                        violation_fraction=0.0, max_violation=0.0, d_within_delta0=True, d_dot_within_delta1=True)
    good = {c: SimpleNamespace(metrics=m, t=t, e=np.zeros_like(t), p1=np.ones_like(t), p2=np.ones_like(t))
            for c in ("I", "II", "III")}
    assert V.simulation(good, ok, sv).status is Status.FAILS
