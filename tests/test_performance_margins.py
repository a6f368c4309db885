"""The margins of "Prescribed performance (DSP rate)" (issue 22, item 5): each bracket end backed by evidence.

The paper's margins come from the session's pipeline run (test_report.session_run, which computes them).  Every
``certified`` end is re-done independently of the bisection that found it: the invariant set and the transient
into it at that parameter value, the whole document re-checked by the exact checker; every ``refuted`` end is a
ramp counterexample the exact checker verifies.  Adversarial: one step beyond the certified rate (where the
bisection found no invariant set) the invariant-set synthesis finds none either, so the bracket is not vacuous.
"""

from __future__ import annotations

import dataclasses

import pytest

from ppmc_verify.checker.dispatch import check_certificate
from ppmc_verify.sampled.invariant_set import certificate_T0, invariant_certificate
from ppmc_verify.sampled.transient import transient_certificate
from ppmc_verify.status import Status
from ppmc_verify.theory.implementation import options_for


@pytest.fixture(scope="module")
def run():
    from test_report import session_run

    r = session_run()
    if r.performance is None or r.performance.status is not Status.HOLDS:
        pytest.skip("the paper's design verdict does not hold here: no certified margins to test")
    return r


def _whole_claim(gs, opts, T0):
    doc = invariant_certificate(gs, opts, T0)[0]
    assert doc is not None
    full = transient_certificate(doc, quick=True)[0]
    assert full is not None
    res = check_certificate(full)  # independent of the producer's own check
    assert res.success and res.covers.startswith("the sampled loop"), res.message
    return full


def test_the_certified_disturbance_scale_is_a_checked_certificate(run):
    gs = run.gainset
    m = run.performance.margins["disturbance_scale"]
    s = m["certified"]
    assert s is not None and s >= 1.0
    g = gs.with_updates(**{"disturbance.delta0": gs.disturbance.delta0 * s,
                           "disturbance.delta1": gs.disturbance.delta1 * s})
    full = _whole_claim(g, options_for(g), certificate_T0(gs))
    assert full["gainset"]["disturbance"]["delta0"] == pytest.approx(gs.disturbance.delta0 * s)
    # the bracket is ordered: certified below the invariant set's reach below the refuted ramp scale
    assert s <= m["invariant_set_certified"] < m["invariant_set_refuted_search"] <= m["refuted"]
    assert m["refuted"] > m["authority_limit"]  # the ramp needs b_true i_max < scale delta0


def test_the_certified_rate_is_a_checked_certificate_and_below_it_no_set_was_found(run):
    gs = run.gainset
    o = options_for(gs)
    m = run.performance.margins["sample_rate_hz"]
    r = m["certified"]
    assert r is not None and r <= gs.controller.sample_rate
    g = gs.with_updates(**{"controller.sample_rate": r})
    _whole_claim(g, dataclasses.replace(o, rate=r), certificate_T0(gs))
    bad = m["invariant_set_refuted_search"]
    assert bad < m["invariant_set_certified"] <= r
    gb = gs.with_updates(**{"controller.sample_rate": bad})
    assert invariant_certificate(gb, dataclasses.replace(o, rate=bad), certificate_T0(gs))[0] is None


def test_the_certified_delay_is_a_checked_certificate(run):
    gs = run.gainset
    o = options_for(gs)
    d = run.performance.margins["delay_samples"]["certified"]
    assert d is not None and 0 <= d <= 1
    _whole_claim(gs, dataclasses.replace(o, delay_samples=d), certificate_T0(gs))
