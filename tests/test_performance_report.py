"""The report section "Prescribed performance (DSP rate)": its figures and bracket table (issue 22, Interface).

The figures draw the stage's float views (``PerformanceResult.plot_data``); these tests check that the section
carries them, that the views agree with independent runs of the simulator, and that a missing stage or a failing
drawing degrades to a sentence."""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
import pytest

from ppmc_verify.report import model as B
from ppmc_verify.status import Status

SERVO = Path(__file__).resolve().parent.parent / "examples" / "servo-weak-motor.toml"


@functools.lru_cache(maxsize=None)
def servo_result():
    from ppmc_verify.sampled.performance import analyse_performance
    from ppmc_verify.theory.gainset import load_gainset
    from ppmc_verify.theory.implementation import options_for

    gs = load_gainset(SERVO)
    return analyse_performance(gs, options_for(gs), margins=False)


def _section(report, sid="performance"):
    return next(s for s in report.sections if s.id == sid)


def test_paper_section_has_the_figures_and_the_bracket_table():
    from test_report import session_report, session_run

    res = session_run().performance
    sec = _section(session_report())
    figs = {b.id: b for b in sec.blocks if isinstance(b, B.FigureBlock)}
    tables = [b for b in sec.blocks if isinstance(b, B.Table) and b.columns[0] == "margin"]
    assert len(tables) == 1
    rows = {r[0]: r for r in tables[0].rows}
    assert set(rows) == {"sample rate [Hz]", "disturbance scale (δ0, δ1 together)", "delay τ [samples]"}
    for key, label in (("sample_rate_hz", "sample rate [Hz]"), ("delay_samples", "delay τ [samples]")):
        m = res.margins[key]
        assert rows[label][1] == ("—" if m["certified"] is None else rows[label][1])
        if m["certified"] is not None:
            assert float(rows[label][1]) == pytest.approx(m["certified"], rel=1e-5)
    if res.status is Status.HOLDS:
        assert {"fig-performance-enclosure", "fig-performance-invariant"} <= set(figs)
        for f in figs.values():
            assert f.svg.startswith("<svg") and len(f.png) > 1000


def test_paper_enclosure_contains_a_simulated_load_in_W_and_the_envelope_contains_it():
    """The plotted enclosure against an independent simulation (the falsification's ramp run) at the samples."""
    from test_report import session_run

    res = session_run().performance
    enc, run = (res.plot_data or {}).get("enclosure"), (res.plot_data or {}).get("run")
    if enc is None or not enc["verified"]:
        pytest.skip(f"no verified transient for the paper's gains ({res.status.value})")
    t, lo, hi = (np.asarray(enc[k]) for k in ("t", "e_lo", "e_hi"))
    assert np.all(lo <= hi)
    assert np.all(hi < np.asarray(enc["p2"])) and np.all(-np.asarray(enc["p1"]) < lo)
    rt, re = np.asarray(run["t"]), np.asarray(run["e"])
    k = np.searchsorted(t, rt)
    at = (k < t.size) & (np.abs(t[np.minimum(k, t.size - 1)] - rt) < 1e-9)
    assert at.sum() > 50
    kk = k[at]
    tol = 1e-9 + 1e-6 * np.abs(re[at])
    assert np.all(lo[kk] - tol <= re[at]) and np.all(re[at] <= hi[kk] + tol)
    # the last box is the hull of a set inside E: its centre is inside E's projection
    S = np.asarray(res.plot_data["ellipse"]["shape"])
    c = np.mean(np.asarray(enc["final_box"]), axis=1)
    assert c @ np.linalg.solve(S, c) <= 1.0


def test_servo_counterexample_figure_shows_the_replay_leaving_the_envelope():
    from ppmc_verify.report.performance_section import _bracket_table, _figures

    res = servo_result()
    assert res.status is Status.FAILS
    blocks = _figures(res)
    assert [b.id for b in blocks if isinstance(b, B.FigureBlock)] == ["fig-performance-counterexample"]
    rp = res.plot_data["replay"]
    t, e, p1, p2 = (np.asarray(rp[k]) for k in ("t", "e", "p1", "p2"))
    out = (e <= -p1) | (e >= p2)
    assert out.any() and t[np.flatnonzero(out)[0]] >= res.counterexample["t_exit"] - 1e-12
    assert np.all(~out[t < res.counterexample["t_exit"] - 1e-12])
    assert isinstance(_bracket_table(res.margins), B.Paragraph)  # margins=False: stated, not an empty table


def test_a_failing_drawing_degrades_to_a_sentence(monkeypatch):
    import ppmc_verify.report.performance_figures as PF
    from ppmc_verify.report.performance_section import _figures

    def boom(*a, **k):
        raise RuntimeError("synthetic drawing failure")

    monkeypatch.setattr(PF, "replay_figure", boom)
    blocks = _figures(servo_result())
    assert len(blocks) == 1 and isinstance(blocks[0], B.Paragraph)
    assert "synthetic drawing failure" in blocks[0].text


def test_report_with_the_stage_skipped_renders():
    from ppmc_verify.pipeline.run import STAGE_NAMES
    from ppmc_verify.report import build_report, render_html

    rep = build_report(skip=tuple(s for s in STAGE_NAMES if s != "conditions"), workers=0, cache=False)
    sec = _section(rep)
    assert sec.available is False
    assert not any(isinstance(b, B.FigureBlock) for b in sec.blocks)
    html = render_html(rep)
    assert 'id="performance"' in html


def test_the_paper_option_sets_each_have_a_design_verdict_with_evidence():
    """Issue 22 must-show: own options, backward-difference velocity and one-sample delay, a verdict each; a holding
    row's certificate passes the exact checker again here (independently of the pipeline's own check)."""
    from ppmc_verify.checker.dispatch import check_certificate

    from test_report import session_report, session_run

    run = session_run()
    sets = run.performance_sets
    assert sets[0][1] is run.performance and sets[0][0].startswith("gain set's own options")
    names = " = ".join(n for n, _ in sets)
    for want in ("exact velocity", "backward-difference velocity", "one-sample delay"):
        assert want in names, want
    for name, res in sets:
        if res.status is Status.HOLDS:
            chk = check_certificate(res.certificate_document)
            assert chk.success and chk.covers.startswith("the sampled loop"), (name, chk.message)
            assert chk.sha256 == res.certificate_document["gainset_sha256"]
        assert res.status is not Status.FAILS or res.counterexample is not None, name
        if name != sets[0][0]:
            assert not res.margins  # brackets for the first row only
    table = next(b for b in _section(session_report()).blocks if isinstance(b, B.Table) and b.columns[0] == "option set")
    assert [(r[0], r[1]) for r in table.rows] == [(n, r.status.value) for n, r in sets]
    # the same rows in the report's --json (scripts read them there): options, verdict, evidence, reason
    rows = session_report().to_dict()["performance_option_sets"]
    assert [(d["options"], d["verdict"]) for d in rows] == [(n, r.status.value) for n, r in sets]
    assert [d["evidence"] for d in rows] == [r[2] for r in table.rows] and [d["reason"] for d in rows] == [r.reason for _, r in sets]
    assert rows[0]["verdict"] == session_report().verdict_set["Prescribed performance (DSP rate)"].status.value
