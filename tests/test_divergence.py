"""Counterexample kind "divergence": unbounded trajectories of PWA maps proved (ppmc_verify.sampled.divergence).

References written down by hand (not by the code):

* the drift map: cell right {x1 >= 0}: x1+ = x1 + x2, x2+ = x2/2 + 1 (x2 -> 2, x1 grows by x2 >= 1/2
  per step once x2 >= 1/2); cell left {x1 <= 0}: z+ = z/2 (contracting);
* the alternating map: x1+ = -2 x1 - 1 on {x1 >= 0}, x1+ = -2 x1 + 1 on {x1 <= 0}, x2+ = x2/2
  (1, -3, 7, -15, ...: |x1| grows by |x1| + 1 >= 2 per step from |x1| >= 1);
* a stable map (z+ = z/2 on both cells): no trajectory diverges.
"""

from __future__ import annotations

from dataclasses import replace
from fractions import Fraction as F

import numpy as np
import pytest

from ppmc_verify.sampled.divergence import DivergenceClaim, Phase, search_divergence, verify_divergence
from ppmc_verify.sampled.intervals import propagate_boxes
from ppmc_verify.sampled.exact_map import ExactMapData, TextbookMap

H = F(1, 2)


def _drift():
    return TextbookMap.of([
        ("right", [[1, 0, 0]], [[1, 1, 0], [0, H, 1], [0, 0, 1]]),
        ("left", [[-1, 0, 0]], [[H, 0, 0], [0, H, 0], [0, 0, 1]]),
    ])


def _alternating():
    return TextbookMap.of([
        ("pos", [[1, 0, 0]], [[-2, 0, -1], [0, H, 0], [0, 0, 1]]),
        ("neg", [[-1, 0, 0]], [[-2, 0, 1], [0, H, 0], [0, 0, 1]]),
    ])


def _stable():
    return TextbookMap.of([
        ("right", [[1, 0, 0]], [[H, 0, 0], [0, H, 0], [0, 0, 1]]),
        ("left", [[-1, 0, 0]], [[H, 0, 0], [0, H, 0], [0, 0, 1]]),
    ])


# S = right cell and 1/2 <= x2 <= 3; g = x1; the increment x2 >= 1/2 > 1/4
DRIFT_PHASE = Phase(cell=0, rows=((F(0), F(1), -H), (F(0), F(-1), F(3))), g=(F(1), F(0)))
DRIFT = DivergenceClaim(start=(F(1), F(0)), transient=(0,), cycle=(DRIFT_PHASE,), delta=F(1, 4))


def test_false_divergence_claims_are_rejected():
    d = _drift().exact_data()
    # delta <= 0 proves nothing
    for bad in (F(0), F(-1)):
        assert not verify_divergence(d, replace(DRIFT, delta=bad)).ok
    # the increment on S is only >= 1/2: delta = 1 is false
    chk = verify_divergence(d, replace(DRIFT, delta=F(1)))
    assert not chk.ok and "increment" in chk.message
    # x2 <= 3/2 is not invariant (x2+ = x2/2 + 1 reaches 7/4)
    narrow = replace(DRIFT_PHASE, rows=((F(0), F(1), -H), (F(0), F(-1), F(3, 2))))
    chk = verify_divergence(d, replace(DRIFT, cycle=(narrow,)))
    assert not chk.ok and "invariant" in chk.message
    # the trajectory is claimed to start in the wrong cell
    chk = verify_divergence(d, replace(DRIFT, transient=(1,)))
    assert not chk.ok and "cell" in chk.message
    # a start on the face x1 = 0 is not strictly inside its cell
    chk = verify_divergence(d, replace(DRIFT, start=(F(0), F(0)), transient=(0, 0)))
    assert not chk.ok
    # z_1 = (1, 1) is in S; z_0 = (1, 0) is not (x2 < 1/2)
    assert not verify_divergence(d, replace(DRIFT, transient=())).ok


def test_true_divergence_is_proved():
    chk = verify_divergence(_drift().exact_data(), DRIFT)
    assert chk.ok, chk.message
    assert chk.entry_index == 1 and chk.g_entry == F(1)  # z_1 = (1, 1), g = x1 = 1


def test_the_enclosure_radii_enter_the_proof():
    m = _drift()
    d = m.exact_data()
    r = [[F(0), F(1, 100), F(1, 100)], [F(0), F(1, 100), F(1, 100)], [F(0)] * 3]
    dr = ExactMapData(d.names, d.rows, d.A, (r, r))
    # |x2| enters the error term: without a bound on it the claim is not checkable
    chk = verify_divergence(dr, DRIFT)
    assert not chk.ok and "bound" in chk.message
    # a false bound |x2| <= 1 on S (x2 reaches 3) is rejected
    bad = replace(DRIFT_PHASE, abs_bounds=((1, (F(0), F(0), F(1))),))
    assert not verify_divergence(dr, replace(DRIFT, cycle=(bad,))).ok
    # |x2| < x2 + 1/1000 on S holds; x2 in [1/2, 3] stays invariant with the 1/100 radii
    ok = replace(DRIFT_PHASE, abs_bounds=((1, (F(0), F(1), F(1, 1000))),))
    chk = verify_divergence(dr, replace(DRIFT, cycle=(ok,)))
    assert chk.ok, chk.message
    # with radius 1 on the constant the true x2+ may be x2/2: 1/2 <= x2 is not invariant any more
    r2 = [[F(0), F(1, 100), F(1, 100)], [F(0), F(1, 100), F(1)], [F(0)] * 3]
    assert not verify_divergence(ExactMapData(d.names, d.rows, d.A, (r2, r2)), replace(DRIFT, cycle=(ok,))).ok


def test_interval_boxes_enclose_the_exact_trajectory():
    m = _drift()
    d = m.exact_data()
    boxes = propagate_boxes(d, (F(1), F(0)), (0, 0, 0))
    # by hand: (1, 0) -> (1, 1) -> (2, 3/2) -> (7/2, 7/4)
    for (c, rad), z in zip(boxes, [(1, 0), (1, 1), (2, F(3, 2)), (F(7, 2), F(7, 4))]):
        assert all(abs(ci - F(zi)) <= ri for ci, ri, zi in zip(c, rad, z))


def test_search_finds_drift_and_alternation_and_not_stability():
    rng = np.random.default_rng(1)
    starts = rng.uniform(0.5, 3.0, size=(8, 2))
    res = search_divergence(_drift(), _drift().exact_data(), starts, steps=200)
    assert res.claim is not None and res.check.ok, res.message
    assert [p.cell for p in res.claim.cycle] == [0]
    res = search_divergence(_alternating(), _alternating().exact_data(), starts, steps=30)
    assert res.claim is not None and res.check.ok, res.message
    assert sorted(p.cell for p in res.claim.cycle) == [0, 1]
    res = search_divergence(_stable(), _stable().exact_data(), rng.uniform(-3, 3, size=(20, 2)), steps=60)
    assert res.claim is None and res.diverging == 0


@pytest.mark.parametrize("steps", [5])
def test_growth_bound_is_honest(steps):
    """g(z_k) >= g(z_N) + (k - N) delta: checked against the exact iterates of the drift map."""
    m = _drift()
    chk = verify_divergence(m.exact_data(), DRIFT)
    z = [F(1), F(0)]
    for k in range(1, 40):
        z = [z[0] + z[1], z[1] / 2 + 1]
        assert z[0] >= chk.g_entry + (k - chk.entry_index) * DRIFT.delta


@pytest.fixture(scope="module")
def pmsm_250():
    from ppmc_verify.sampled.exact_map import exact_data_of_sampled
    from ppmc_verify.sampled.pwa import build_sampled_pwa
    from ppmc_verify.theory.implementation import options_for
    from ppmc_verify.theory.gainset import default_gainset

    g = default_gainset()
    o = options_for(g, rate=250.0)  # Euler observer: phi = 1 - L h = 1 - 1200/250 = -3.8, |phi| > 1
    pwa = build_sampled_pwa(g, o)
    return g, pwa, exact_data_of_sampled(pwa, g)


def test_pmsm_divergence_at_250_hz_is_proved_and_replayed(pmsm_250):
    from ppmc_verify.sampled.divergence import divergence_counterexample

    g, pwa, data = pmsm_250
    cx, srch = divergence_counterexample(g, pwa, data)
    assert cx is not None, srch.message
    assert cx["kind"] == "divergence" and cx["period"] is None and cx["verified"]
    # independent reference: the Euler observer alone multiplies d_hat by 1 - L h = -3.8 each sample, so the
    # growing quantity is d_hat with alternating sign, and the current alternates between the two saturations
    assert cx["growth"]["coordinate"] == "d_hat"
    assert {c.split("/")[1] for c in cx["cells"]} == {"sat+", "sat-"}
    assert cx["replay"]["replayed"], cx["replay"]["note"]
    cl = srch.claim
    from ppmc_verify.sampled.intervals import dyadic_data

    dd = dyadic_data(data)
    # false variants of the true claim are rejected: a growth rate 100x too large, g with the wrong sign
    assert not verify_divergence(dd, replace(cl, delta=cl.delta * 100), covering=True).ok
    flipped = tuple(replace(p, g=tuple(-x for x in p.g)) for p in cl.cycle)
    assert not verify_divergence(dd, replace(cl, cycle=flipped), covering=True).ok
    assert verify_divergence(dd, cl, covering=True).ok


def test_covering_mode_excludes_the_other_cells():
    d = _drift().exact_data()  # the two closed cells x1 >= 0, x1 <= 0 cover the plane
    slab = ((F(0), F(1), -H), (F(0), F(-1), F(3)))
    no_x1 = replace(DRIFT, cycle=(replace(DRIFT_PHASE, rows=slab),))
    chk = verify_divergence(d, no_x1, covering=True)
    assert not chk.ok and "meets cell left" in chk.message
    away = replace(DRIFT, cycle=(replace(DRIFT_PHASE, rows=slab + ((F(1), F(0), -F(1, 10)),)),))
    assert verify_divergence(d, away, covering=True).ok
