"""The critical sampling rate (issue 12): bisection brackets, both sides verified, the report's rate table.

References independent of the code under test: hand-made evaluation lists for the bracket rule; the
per-mode ZOH spectral radius of :mod:`ppmc_verify.sampled.modes` (its own closed-form loop matrix, not the
PWA map) -- below the baseline mode's threshold the equilibrium of the switched loop is unstable, so a
refutation must be found there; the exact checker for every certificate the bisection counts.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from ppmc_verify.checker.dispatch import check_certificate
from ppmc_verify.lmi.discrete import synthesize_sampled
from ppmc_verify.pipeline.sampled import add_critical_rates, analyse_option_sets
from ppmc_verify.sampled.analysis import CriticalRate, mode_radii
from ppmc_verify.sampled.critical_rate import _brackets, _evaluate_rate, critical_rate, own_rate_evaluation
from ppmc_verify.report.sampled_section import rate_blocks
from ppmc_verify.sampled.pwa import build_sampled_pwa
from ppmc_verify.theory.implementation import options_for
from ppmc_verify.theory.gainset import default_gainset

KW = dict(starts=60, steps=1500)


def _e(f: float, c: bool, r: bool) -> dict:
    return {"rate_hz": f, "certified": c, "refuted": r}


def test_brackets_follow_the_monotone_rule():
    ev = [_e(250, False, True), _e(500, False, True), _e(700, False, False), _e(1000, True, False), _e(8000, True, False)]
    assert _brackets(ev) == {"cert": (700, 1000), "ref": (500, 700)}
    # nothing certified or nothing refuted: no bracket on that side
    assert _brackets([_e(250, False, True), _e(8000, False, True)]) == {}
    assert _brackets([_e(250, False, False), _e(8000, True, False)]) == {"cert": (250, 8000)}
    # an uncertified rate above the lowest certified one does not move the certified bracket (monotonicity is
    # assumed, the evaluations are still all reported)
    assert _brackets([_e(300, False, False), _e(500, True, False), _e(900, False, False)])["cert"] == (300, 500)


@pytest.fixture(scope="module")
def paper():
    return default_gainset()


@pytest.fixture(scope="module")
def bracket(paper):
    o = options_for(paper, velocity="exact", delay=0.0)
    return o, critical_rate(paper, o, evaluations=6, **KW)


def test_bracket_is_consistent_and_brackets_the_heuristic_error(paper, bracket):
    o, cr = bracket
    assert cr.certified_from is not None and cr.refuted_up_to is not None
    assert cr.refuted_up_to < cr.certified_from
    assert not any(e["certified"] and e["refuted"] for e in cr.evaluations)
    # every refuted rate lies below every certified one (a non-monotone outcome would show here)
    assert max(e["rate_hz"] for e in cr.evaluations if e["refuted"]) < min(
        e["rate_hz"] for e in cr.evaluations if e["certified"])
    assert len(cr.evaluations) <= 6 and cr.evaluations[0]["rate_hz"] == pytest.approx(o.rate / 4)
    assert cr.spectral_threshold_hz == {m["mode"]: m["critical_rate_hz"] for m in mode_radii(paper, o)}


def test_refuted_below_the_origin_modes_threshold(paper, bracket):
    """Below the rate where the baseline mode's ZOH loop (the origin cell Omega0, unsaturated) loses Schur
    stability, the equilibrium is unstable: the bisection's refutation test must say so."""
    o, cr = bracket
    f_base = cr.spectral_threshold_hz["baseline"]
    e = _evaluate_rate(paper, o, 0.9 * f_base, **KW)
    assert e["refuted"] and not e["certified"]


def test_certified_end_is_an_exactly_checked_certificate(paper, bracket):
    o, cr = bracket
    pwa = build_sampled_pwa(paper, replace(o, rate=cr.certified_from))
    syn = synthesize_sampled(pwa, gainset=paper, phase2=False)
    assert syn.success
    res = check_certificate(syn.certificate)  # the trusted checker, not the synthesis' own check
    assert res.success, res.message


def test_known_evaluations_count_and_are_not_repeated(paper, monkeypatch):
    import ppmc_verify.sampled.critical_rate as ps

    calls: list[float] = []

    def fake(gs, opts, rate, *, starts, steps, warm=None):  # a monotone truth: refuted below 600 Hz, certified from 900 Hz
        calls.append(rate)
        return _e(rate, rate >= 900, rate < 600)

    monkeypatch.setattr(ps, "_evaluate_rate", fake)
    o = options_for(paper, velocity="exact", delay=0.0)
    cr = critical_rate(paper, o, evaluations=20, known=(_e(1000.0, True, False),), resolution=1.05)
    assert 1000.0 not in calls and len(cr.evaluations) == len(calls) + 1 < 20  # converged inside the budget
    assert 600 / 1.05 <= cr.refuted_up_to < 600 and 900 <= cr.certified_from <= 900 * 1.05
    # a small budget stops early, with the brackets found so far
    calls.clear()
    small = critical_rate(paper, o, evaluations=4, known=(_e(1000.0, True, False),))
    assert len(small.evaluations) == 4 and small.refuted_up_to < 600 and small.certified_from >= 900


def test_add_critical_rates_bisects_a_shared_result_once(paper, monkeypatch):
    import ppmc_verify.pipeline.sampled as ps

    sets = (("exact velocity", {"velocity": "exact", "delay": 0.0}),)
    results = analyse_option_sets(paper, sets, starts=10, steps=200)  # own options == exact velocity: one object
    assert results[0][1] is results[1][1]
    seen: list[int] = []

    def fake(gs, opts, res, **kw):
        seen.append(id(res))
        return replace(res, critical_rate=CriticalRate(certified_from=1.0, refuted_up_to=0.5))

    monkeypatch.setattr(ps, "with_critical_rate", fake)
    out = add_critical_rates(paper, results, sets)
    assert len(seen) == 1 and out[0][1] is out[1][1] and out[0][1].critical_rate.certified_from == 1.0
    own = own_rate_evaluation(results[0][1])
    assert own["rate_hz"] == 1000.0 and own["certified"] != own["refuted"]
    assert own["refuted_by"] == (None if results[0][1].counterexample is None else results[0][1].counterexample["kind"])
    with pytest.raises(ValueError):
        add_critical_rates(paper, results[:1], sets)


class _R:  # a stand-in result: only what the table reads
    def __init__(self, verdict, cr):
        self.verdict, self.critical_rate, self.options = verdict, cr, {"rate_hz": 1000.0}


def test_rate_table_shows_each_bracket_once():
    cr = CriticalRate(certified_from=1139.0, refuted_up_to=823.0, spectral_threshold_hz={"baseline": 647.0},
                      evaluations=(_e(250.0, False, True), _e(823.0, False, True), _e(917.0, False, False),
                                   _e(1139.0, True, False)))
    shared = _R("holds", cr)
    (table,) = rate_blocks([("own", shared), ("exact velocity", shared), ("delay", _R("fails", None))])
    assert len(table.rows) == 1
    row = dict(zip(table.columns, table.rows[0]))
    assert row["option set"] == "own = exact velocity" and row["verdict at the gain set's rate"] == "holds at 1000 Hz"
    assert row["refuted up to [Hz]"] == "823" and row["certified from [Hz]"] == "1139"
    assert row["evaluations (C certified, R refuted, – neither)"] == "250 R, 823 R, 917 –, 1139 C"
    (note,) = rate_blocks([("delay", _R("fails", None))])
    assert "not run" in note.text


def test_nominal_inertia_twins_are_computed_once_when_inertia_error_is_zero(paper, monkeypatch):
    """Issue 23: with inertia_error = 0 the 'nominal inertia' sets are the same loop (J_true = J): one computation,
    one object; with the paper's inertia_error = -0.1 they are different loops."""
    import ppmc_verify.pipeline.sampled as ps
    from ppmc_verify.pipeline.sampled import PAPER_OPTION_SETS
    from ppmc_verify.sampled.pwa import build_sampled_pwa

    calls: list[dict] = []

    def fake(gs, o, **kw):
        calls.append(o.to_dict())
        return object()

    monkeypatch.setattr(ps, "analyse_sampled", fake)
    g0 = paper.with_updates(**{"plant.inertia_error": 0.0})
    out = analyse_option_sets(g0, PAPER_OPTION_SETS, own_first=False)
    assert len(calls) == 3 and len(out) == 6
    for k in range(3):
        assert out[k][1] is out[k + 3][1]
        # the twins really are the same map (an independent check of the key's claim)
        a = build_sampled_pwa(g0, options_for(g0, **PAPER_OPTION_SETS[k][1]))
        b = build_sampled_pwa(g0, options_for(g0, **PAPER_OPTION_SETS[k + 3][1]))
        assert all(np.array_equal(x.Phibar, y.Phibar) for x, y in zip(a.cells, b.cells))
    calls.clear()
    out = analyse_option_sets(paper, PAPER_OPTION_SETS, own_first=False)
    assert len(calls) == 6


def test_bracket_to_one_percent_with_both_ends_verified(paper):
    """Issue 23: the bisection runs until certified_from / refuted_up_to <= 1.01; the lower end is re-refuted and
    the upper end re-certified (trusted checker) independently of the bisection's own bookkeeping."""
    from ppmc_verify.sampled.analysis import refuted_at

    o = options_for(paper, velocity="exact", delay=0.0)
    cr = critical_rate(paper, o, lo=800.0, hi=1000.0, evaluations=12, **KW)
    assert cr.width is not None and cr.width <= 1.01 and cr.reason is None, (cr.reason, cr.evaluations)
    assert refuted_at(paper, build_sampled_pwa(paper, replace(o, rate=cr.refuted_up_to)), **KW) is not None
    syn = synthesize_sampled(build_sampled_pwa(paper, replace(o, rate=cr.certified_from)), gainset=paper, phase2=False)
    assert syn.success and check_certificate(syn.certificate).success


def test_ends_that_cannot_meet_say_why(paper, monkeypatch):
    import ppmc_verify.sampled.critical_rate as ps

    def fake(gs, opts, rate, *, starts, steps, warm=None):  # refuted below 600 Hz, certified from 900, neither between
        return dict(_e(rate, rate >= 900, rate < 600), why_not="no positive margin")

    monkeypatch.setattr(ps, "_evaluate_rate", fake)
    o = options_for(paper, velocity="exact", delay=0.0)
    cr = critical_rate(paper, o, evaluations=40, resolution=1.01)
    assert 600 / 1.01 <= cr.refuted_up_to < 600 and 900 <= cr.certified_from <= 900 * 1.01
    assert cr.reason.startswith("the ends cannot meet") and "no positive margin" in cr.reason
    small = critical_rate(paper, o, evaluations=5, resolution=1.01)
    assert small.reason.startswith("evaluation budget (5) spent")
