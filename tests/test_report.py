"""The verification report (issue 6): structure, verdicts against the stage APIs, escaping, PDF, CLI.

The report is built once per session with reduced simulation durations
(``duration_scale``); the committed report under reports/ is the full pipeline
(checked by ``test_committed_report_is_full_pipeline``).
"""

from __future__ import annotations

import functools
import json
import re
from html.parser import HTMLParser
from io import BytesIO
from pathlib import Path

import pytest
from typer.testing import CliRunner

from ppmc_verify.theory.gainset import default_gainset
from ppmc_verify.theory.model import build_model
from ppmc_verify.report import SECTION_IDS, VERDICT_NAMES, build_report, render_html, render_pdf, report_from_run, write_report
from ppmc_verify.report import model as B
from ppmc_verify.pipeline.run import STAGE_NAMES, run_pipeline
from ppmc_verify.status import Status

ROOT = Path(__file__).resolve().parents[1]
SCALE = 0.1
NOT_CONDITIONS = tuple(s for s in STAGE_NAMES if s != "conditions")
"""Every stage but the conditions: for tests of the report's presentation that need no other stage's result."""


class _Collector(HTMLParser):
    """Independent reading of the HTML: element ids, verdict rows, sections, scripts, external references."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.ids: list[str] = []
        self.verdicts: dict[str, str] = {}
        self.sections: dict[str, dict[str, str]] = {}
        self.scripts = 0
        self.external: list[str] = []
        self.text: list[str] = []
        self._section: str | None = None
        self.section_text: dict[str, list[str]] = {}
        self.title = ""
        self._in_title = False

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        a = dict(attrs)
        if "id" in a and a["id"] is not None:
            self.ids.append(a["id"])
        if tag == "script":
            self.scripts += 1
        if tag == "title":
            self._in_title = True
        for key in ("src", "href", "xlink:href"):
            v = a.get(key)
            if v and not v.startswith("#"):
                self.external.append(v)
        if tag == "link":
            self.external.append(str(a))
        if tag == "tr" and "data-verdict" in a:
            self.verdicts[str(a["data-verdict"])] = str(a["data-status"])
        if tag == "section" and a.get("id"):
            self._section = a["id"]
            self.sections[a["id"]] = {k: str(v) for k, v in a.items()}
            self.section_text[a["id"]] = []

    def handle_endtag(self, tag: str) -> None:
        if tag == "section":
            self._section = None
        if tag == "title":
            self._in_title = False

    def handle_data(self, data: str) -> None:
        self.text.append(data)
        if self._in_title:
            self.title += data
        if self._section:
            self.section_text[self._section].append(data)


def _parse(html: str) -> _Collector:
    c = _Collector()
    c.feed(html)
    c.close()
    return c


@functools.lru_cache(maxsize=None)
def session_run():
    """One pipeline run per test session (reduced durations; the critical-rate bisection, ~2 min of synthesis, is
    tested in test_critical_rate.py and checked in the committed full report below)."""
    from conftest import PAPER_SCALE, paper_pipeline_run

    assert PAPER_SCALE == SCALE
    return paper_pipeline_run()


@functools.lru_cache(maxsize=None)
def session_report():
    """One report per test session, shared with test_report_browser.py."""
    return report_from_run(session_run(), command="pytest")


@functools.lru_cache(maxsize=None)
def session_html() -> str:
    return render_html(session_report())


@pytest.fixture(scope="session")
def report():
    return session_report()


@pytest.fixture(scope="session")
def html(report) -> str:
    return session_html()


@functools.lru_cache(maxsize=None)
def session_pdf() -> bytes:
    """The PDF of the session report, rendered once (shared with test_report_layout.py)."""
    return render_pdf(session_report())


@pytest.fixture(scope="session")
def pdf(report, html) -> bytes:
    return session_pdf()


def test_html_parses_and_holds_every_section(report, html: str) -> None:
    doc = _parse(html)
    for sid in ("verdicts", *SECTION_IDS):
        assert sid in doc.sections, f"section {sid} missing"
    for sid in SECTION_IDS:
        text = " ".join(doc.section_text[sid]).strip()
        assert len(text) > 40, f"section {sid} is (nearly) empty"
    # order of issue 6
    order = [s for s in doc.sections if s in SECTION_IDS]
    assert order == list(SECTION_IDS)
    # ids unique although several SVG documents are inlined
    dup = {i for i in doc.ids if doc.ids.count(i) > 1}
    assert not dup, f"duplicate ids: {sorted(dup)[:5]}"
    # self-contained: no script, no external reference
    assert doc.scripts == 0
    assert doc.external == [], doc.external[:3]
    assert "http://" not in re.sub(r'xmlns(:\w+)?="[^"]*"', "", html).replace("http://www.w3.org", "")
    # figures: conditions, phase plane, one per case
    for fid in ("fig-conditions", "fig-phase-plane", "fig-case-I", "fig-case-II", "fig-case-III"):
        assert fid in doc.ids
    assert html.count("<svg") >= 5


def test_html_verdicts_equal_model(report, html: str) -> None:
    doc = _parse(html)
    assert list(doc.verdicts) == list(VERDICT_NAMES)
    for v in report.verdicts:
        assert doc.verdicts[v.claim] == v.status.value


# The paper's configuration (Section IV), pinned: these are findings, each backed below by a
# witness or proof taken from the stage results themselves, not by the verdict rules.
PAPER_VERDICTS = {"Prescribed performance (DSP rate)": Status.HOLDS, "Theorem 1": Status.HOLDS,
                  "Theorem 2": Status.FAILS, "Certificate": Status.HOLDS, "Simulation": Status.HOLDS,
                  "Sampled stability (at rest)": Status.HOLDS}
# Prescribed performance (issue 22): the actuator authority holds (b_true i_max = 31 250 > delta0 = 8000), and the
# sampled-performance certificate (robust invariant ellipsoid + the exact zonotope transient from x(0)) passes the
# exact check: holds.  The overall verdict is gated by it.
# Simulation (issue 12): the PPMC keeps the envelope in Cases I-III, and each loop is validated by its own certificate:
# the continuous certificate on continuous-loop runs and the own options' discrete certificate on sampled-loop runs,
# every sample judged or counted outside the hypotheses, judged fraction above the minimum.  (Formerly "not
# established": sampled runs were judged against the continuous certificate -- the model gap, now information.)


def test_paper_verdicts_pinned_and_backed_by_stage_results(report) -> None:
    import math

    import numpy as np

    from ppmc_verify.checker.core import check_certificate

    assert {v.claim: v.status for v in report.verdicts} == PAPER_VERDICTS
    assert report.status is Status.HOLDS and report.success  # gated by the design verdict
    assert report.gate == ("Prescribed performance (DSP rate)",) and report.status_all is Status.FAILS
    perf = session_run().performance
    assert perf.authority.holds and perf.counterexample is None
    # the whole chain is checked: the invariant set and the transient into it cover all t >= 0
    assert perf.certificate is not None and perf.certificate["covers"] == "all t >= 0"
    assert perf.certificate["valid"] is True and perf.certificate["check"].startswith("valid")
    from ppmc_verify.checker.dispatch import check_certificate as recheck

    assert recheck(json.loads(json.dumps(perf.certificate_document))).success  # re-checked here
    run = session_run()
    model = build_model(default_gainset())
    # Theorem 1: (17) has positive margins for i = 1, 2; x(0) inside C-bar by hand: e(0) = -1.5 pi, p1(0) = 2 pi + 0.1
    rows = {(r.equation, r.i): r for r in run.conditions.rows}
    assert rows[("(17)", 1)].margin > 0 and rows[("(17)", 2)].margin > 0
    e0 = model.x0[0]
    assert math.isclose(e0, -1.5 * math.pi) and e0 + 2 * math.pi + 0.1 > 0 and 0.4 * math.pi + 0.1 - e0 > 0
    # Theorem 2 fails: (28) has a negative infimum at a stated t (the witness), evaluated here independently
    r28 = rows[("(28)", 2)]
    p = model.performance(2)
    t = r28.worst_t
    lhs = model.k1 * float(p.p(t)) + model.k2 * float(p.dp(t)) + float(p.ddp(t))
    assert lhs - (1 + run.conditions.m) * float(model.eps(t)) < 0
    # Certificate: the file text the report carries passes the solver-free exact checker
    assert check_certificate(json.loads(report.certificate_json)).success
    # Simulation: every PPMC trace enters -p1 <= e <= p2 and never leaves it (raw traces, not the metrics) ...
    for case, cr in run.simulation.items():
        r = cr.runs["ppmc"]
        inside = (r.e >= -r.p1) & (r.e <= r.p2)
        first = int(np.argmax(inside))
        assert inside[first] and inside[first:].all(), case
    # ... the validation by simulation judged the continuous loop by the continuous certificate and the sampled loop
    # by its own discrete certificate: every run accounted for sample by sample, enough of them judged, none against
    from ppmc_verify.sim.validate import MIN_JUDGED_FRACTION

    cv, sv = run.validation, run.sampled_validation
    assert cv.continuous and all(r.continuous for r in cv.runs)
    assert all(r.judged + r.outside_hypotheses + r.below_level == r.samples for r in cv.runs)
    assert cv.judged / (cv.judged + cv.outside_hypotheses) >= MIN_JUDGED_FRACTION
    assert not any(r.V_increases or r.V_negative for r in cv.runs)
    assert sv.judged_fraction >= MIN_JUDGED_FRACTION and all(r.converged and r.V_increases == 0 for r in sv.runs)
    # the sampled runs judged by the continuous certificate: V does increase (the model gap, information only)
    assert sum(r.V_increases for r in run.model_gap.runs) > 0
    # Sampled data holds: the discrete-time certificate of the DSP loop (the gain set's own options) passes the
    # solver-free exact checker -- although a mode's ZOH loop has spectral radius > 1 (information, recomputed here)
    from ppmc_verify.sampled.modes import sampled_data_analysis

    own = run.sampled_verdicts[0][1]
    assert own.counterexample is None and check_certificate(json.loads(json.dumps(own.certificate))).success
    sd = sampled_data_analysis(default_gainset())
    assert any(row.configuration == "full" and row.spectral_radius > 1 for row in sd.rows)
    # ... and the one-sample delay row is a verified, replayed +-10 A orbit
    delayed = dict(run.sampled_verdicts)["one-sample delay"]
    assert delayed.counterexample["verified"] and delayed.counterexample["replay"]["replayed"]


def test_parallel_build_equals_serial(report) -> None:
    """The forked-worker path (the session's run, default) gives the same verdicts and run metrics as everything in
    this process (workers=0).  The sampled stages' tasks are compared on the option set that decides the Sampled
    data claim (the other five sets are the same task with other options)."""
    from ppmc_verify.pipeline.run import SAMPLED_SEARCH
    from ppmc_verify.sampled.analysis import analyse_sampled
    from ppmc_verify.theory.implementation import options_for

    assert session_run().records and any(r.name == "sampled verdict" and r.outcome == "ok" for r in session_run().records)
    # the serial run skips, besides the sampled stages, every stage nothing below compares (prescribed performance,
    # implementation variants, fidelity: ~10 s): the verdicts, the validation and the cases table compared here read
    # only conditions, certificate, simulation and validation, which still run serially
    ser_run = run_pipeline(duration_scale=SCALE, workers=0, cache=False,
                           skip=("sampled data", "sampled verdict", "critical rates", "prescribed performance",
                                 "implementation variants", "fidelity"))
    ser = report_from_run(ser_run, command="pytest")
    same = ("Theorem 1", "Theorem 2", "Certificate")  # Simulation and Sampled data read the skipped sampled stages
    assert [(v.claim, v.status, v.reason, v.evidence) for v in ser.verdicts if v.claim in same] == [
        (v.claim, v.status, v.reason, v.evidence) for v in report.verdicts if v.claim in same
    ]

    def judged(v):
        d = v.to_dict()
        d.pop("seconds", None)
        for r in d.get("runs", []):
            r.pop("seconds", None)
        return d

    assert judged(ser_run.validation) == judged(session_run().validation)  # the continuous validation, run by run
    assert ser_run.sampled_validation is None
    tp = next(b for b in ser.section("cases").blocks if isinstance(b, B.Table))
    ts = next(b for b in report.section("cases").blocks if isinstance(b, B.Table))
    assert tp.rows == ts.rows
    gs = default_gainset()
    here = analyse_sampled(gs, options_for(gs), **SAMPLED_SEARCH)
    there = dict(session_run().sampled_verdicts)["gain set's own options"]
    assert (here.status, here.message, here.counterexample) == (there.status, there.message, there.counterexample)
    # both certificates passed the exact check (the solver's digits may differ between processes)
    assert (here.certificate is None) == (there.certificate is None)
    assert here.certificate is None or (here.check.success and there.check.success)


def test_conditions_table_matches_api(report) -> None:
    from ppmc_verify.theory.conditions import check_conditions

    cond = check_conditions(build_model(default_gainset()))
    sec = report.section("conditions")
    table = next(b for b in sec.blocks if isinstance(b, B.Table))
    assert len(table.rows) == len(cond.rows)
    for row, r in zip(table.rows, cond.rows):
        assert row[0] == r.equation
        assert row[2] == r.status.value


def test_script_in_gainset_name_is_escaped() -> None:
    evil = "<script>alert('x')</script> & \"q\""
    gs = default_gainset().with_updates(name=evil)
    # escaping needs a report, not its stages: every stage but the conditions skipped, in this process (workers=0)
    rep = build_report(gs, skip=NOT_CONDITIONS, workers=0, cache=False)
    text = render_html(rep)
    assert "<script>" not in text
    assert "&lt;script&gt;alert(" in text
    doc = _parse(text)
    assert doc.scripts == 0
    assert evil in doc.title  # the parser unescapes back to the user's string
    # the skipped stages are stated, never silently empty
    assert rep.verdict("Simulation").status is Status.NOT_ESTABLISHED
    assert "skipped" in rep.verdict("Simulation").reason
    assert rep.section("cases").available is False
    # default file names are made safe
    from ppmc_verify.report import default_paths

    h, p, c = default_paths(evil)
    assert "/" not in h.name and "<" not in h.name and h.suffix == ".html" and p.suffix == ".pdf"


def test_initial_state_outside_envelope_fails_at_t0() -> None:
    """e(0) outside the envelope (h1(0) < 0): the conclusion fails at t = 0 with that witness (issue 20; was
    'not established' under the earlier reading of docs/interpretations.md item 13), never 'holds'."""
    import math

    gs = default_gainset().with_updates(**{"performance.p1.p0": 1.0})
    # by hand: e(0) = 0 - 1.5 pi, p1(0) = 1.0 + 0.1, so h1(0) = e(0) + p1(0) < 0
    assert -1.5 * math.pi + 1.1 < 0
    rep = build_report(gs, skip=NOT_CONDITIONS, workers=0, cache=False)  # Theorem 1 reads the conditions stage only
    v = rep.verdict("Theorem 1")
    assert v.status is Status.FAILS
    assert "outside" in v.reason and "h1(0)" in v.reason and "t = 0" in v.reason
    assert f"{-1.5 * math.pi + 1.1:.4g}" in v.evidence


def test_missing_or_failing_stage_is_stated(monkeypatch) -> None:
    import ppmc_verify.sampled.modes as sampled
    import ppmc_verify.theory.conditions as conditions

    def boom(*a, **k):
        raise RuntimeError("synthetic failure")

    monkeypatch.setattr(sampled, "sampled_data_analysis", boom)
    monkeypatch.setattr(conditions, "check_conditions", boom)
    # Only the two failing stages and the sampled verdict stage (which must state the failure of the stage it needs)
    # run; everything else is skipped.  workers=0: tasks run on demand, so the sampled verdict's analysis (formerly
    # ~40 s in forked workers, with its critical rates, then discarded) is never computed -- and must not be taken:
    import ppmc_verify.pipeline.run as pipeline_run

    monkeypatch.setattr(pipeline_run, "_analyse_set", lambda *a, **k: (_ for _ in ()).throw(
        AssertionError("the sampled verdict was computed although the sampled data stage failed")))
    keep = ("conditions", "sampled data", "sampled verdict")
    rep = build_report(skip=tuple(s for s in STAGE_NAMES if s not in keep), workers=0, cache=False)
    assert rep.verdict("Sampled stability (at rest)").status is Status.NOT_ESTABLISHED
    assert "synthetic failure" in rep.verdict("Sampled stability (at rest)").reason
    assert rep.verdict("Theorem 1").status is Status.NOT_ESTABLISHED
    assert "synthetic failure" in rep.verdict("Theorem 1").reason
    text = render_html(rep)
    doc = _parse(text)
    assert doc.sections["sampled-data"]["data-available"] == "no"
    assert "failed" in " ".join(doc.section_text["sampled-data"])
    assert "synthetic failure" in " ".join(doc.section_text["conditions"])
    assert rep.status is not Status.HOLDS


def test_pdf_pages_and_text(report, pdf: bytes) -> None:
    from pypdf import PdfReader

    assert pdf[:5] == b"%PDF-"
    reader = PdfReader(BytesIO(pdf))
    assert 5 <= len(reader.pages) <= 80
    text = " ".join(page.extract_text() or "" for page in reader.pages)
    flat = re.sub(r"\s+", " ", text)
    for v in report.verdicts:
        assert v.claim in flat
    first = re.sub(r"\s+", " ", reader.pages[0].extract_text() or "")
    for v in report.verdicts:
        assert re.search(re.escape(v.claim) + r" " + re.escape(v.status.value), first), (v.claim, v.status.value)


def test_write_report_refuses_existing(tmp_path: Path, report) -> None:
    from ppmc_verify.errors import OutputExistsError

    h, p, c = tmp_path / "r.html", tmp_path / "r.pdf", tmp_path / "r.cert.json"
    h.write_text("old")
    with pytest.raises(OutputExistsError):
        write_report(report, html=h, pdf=None, certificate=c, force=False)
    assert h.read_text() == "old" and not c.exists()
    out = write_report(report, html=h, pdf=None, certificate=c, force=True)
    assert out[0] == h and h.read_text().startswith("<!DOCTYPE html>")
    if report.certificate_json is not None:
        from ppmc_verify.checker.core import check_file

        assert check_file(c).success  # the certificate written next to the report passes the exact check
        import hashlib

        digest = hashlib.sha256(c.read_bytes()).hexdigest()
        kv = [b for b in report.section("certificate").blocks if isinstance(b, B.KeyValues)][0]
        assert dict(kv.items)["certificate SHA-256 (of the file's bytes)"] == digest


def test_verdicts_bundle_beside_the_report_is_rechecked(tmp_path: Path, report) -> None:
    """The bundle written with the report: check-cert recomputes every verdict and agrees with it."""
    from ppmc_verify.cli import app

    v = tmp_path / "r.verdicts.json"
    write_report(report, html=tmp_path / "r.html", pdf=None, certificate=tmp_path / "r.certificate.json", verdicts=v)
    res = CliRunner().invoke(app, ["check-cert", str(v), "--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout)
    assert data["valid"] and {r["key"] for r in data["conditions"]["rows"]} == {"17_1", "17_2", "sigma", "x0", "28_1", "28_2"}
    assert all(r["proof"] in ("proved", "refuted", "not established") for r in data["conditions"]["rows"])
    if report.certificate_json is not None:
        assert data["certificate"]["valid"]  # the embedded certificate of (29) passed the exact check too
    kv = [b for b in report.section("reproducibility").blocks if isinstance(b, B.KeyValues)][0]
    text = dict(kv.items)["re-check every verdict"]
    # the fixture is a library build without file names; `ppmc-verify report` names the bundle beside the report
    assert ("ppmc-verify check-cert" in text) if report.certificate_file else ("`ppmc-verify report` writes one" in text)
    from ppmc_verify.report.sections import _recheck

    named = _recheck(type("Run", (), {"certificate_file": str(tmp_path / "r.certificate.json")})())
    assert named.startswith(f"ppmc-verify check-cert {tmp_path / 'r.verdicts.json'}")


def test_cli_refuses_before_work_and_json(tmp_path: Path, report, monkeypatch) -> None:
    from ppmc_verify.cli import app
    import ppmc_verify.report as R

    runner = CliRunner()
    h = tmp_path / "x.html"
    h.write_text("keep")

    def must_not_run(*a, **k):
        raise AssertionError("build_report ran although the output exists")

    monkeypatch.setattr(R, "build_report", must_not_run)
    res = runner.invoke(app, ["report", "--html", str(h), "--pdf", str(tmp_path / "x.pdf")])
    assert res.exit_code == 2
    assert "exists" in res.output and "--force" in res.output
    assert h.read_text() == "keep"
    # with --force and --json: paths and verdicts; exit code from the verdicts
    monkeypatch.setattr(R, "build_report", lambda *a, **k: report)
    res = runner.invoke(app, ["report", "--html", str(h), "--no-pdf", "--cert", str(tmp_path / "c.json"), "--force", "--json"])
    data = json.loads(res.stdout)
    assert res.exit_code == (0 if report.success else 1)
    assert data["html"] == str(h) and data["pdf"] is None
    assert [v["name"] for v in data["verdicts"]] == list(VERDICT_NAMES)
    assert [v["status"] for v in data["verdicts"]] == [v.status.value for v in report.verdicts]
    assert data["gate"] == ["Prescribed performance (DSP rate)"]
    # --gate (issue 22): all = every claim; a claim name; a bad word is one line, exit 2
    res = runner.invoke(app, ["report", "--html", str(h), "--no-pdf", "--cert", str(tmp_path / "c.json"), "--force",
                              "--gate", "all"])
    assert res.exit_code == (0 if report.status_all is Status.HOLDS else 1), res.output
    assert "gated by: " + ", ".join(VERDICT_NAMES) in res.output
    res = runner.invoke(app, ["report", "--html", str(h), "--no-pdf", "--cert", str(tmp_path / "c.json"), "--force",
                              "--gate", "theorem 1", "--json"])
    assert res.exit_code == (0 if report.verdict("Theorem 1").holds else 1)
    assert json.loads(res.stdout)["gate"] == ["Theorem 1"]
    res = runner.invoke(app, ["report", "--gate", "Theorem 3"])
    assert res.exit_code == 2 and "--gate" in res.output and "Traceback" not in res.output
    assert h.read_text().startswith("<!DOCTYPE html>")


def test_cli_bad_gainset_exit_2(tmp_path: Path) -> None:
    from ppmc_verify.cli import app

    res = CliRunner().invoke(app, ["report", str(tmp_path / "missing.toml"), "--html", str(tmp_path / "a.html")])
    assert res.exit_code == 2
    assert "does not exist" in res.output
    assert "Traceback" not in res.output


def test_bad_duration_scale() -> None:
    from ppmc_verify.errors import InputError

    with pytest.raises(InputError, match="duration_scale"):
        build_report(duration_scale=0.0)
    with pytest.raises(InputError, match="skip"):
        build_report(skip=("nonsense",))


def test_committed_report_states_the_critical_rates_per_option_set() -> None:
    """Issue 12: the report gives, per implementation option set, the verdict and the critical-rate bracket."""
    import re

    from ppmc_verify.pipeline.sampled import REPORT_OPTION_SETS

    path = ROOT / "reports" / "paper-pmsm.html"
    if not path.exists():
        pytest.skip("reports/paper-pmsm.html not generated yet")
    text = path.read_text(encoding="utf-8")
    i = text.find("Critical sample rate")
    assert i > 0, "the rate table is missing: regenerate reports/ with the full pipeline"
    table = text[text.rfind("<table", 0, i):text.find("</table>", i)]
    heads = [re.sub(r"<[^>]+>", "", h).strip() for h in re.findall(r"<th[^>]*>(.*?)</th>", table, re.S)]
    body = table[table.find("<tbody"):]
    rows = [[re.sub(r"<[^>]+>", "", c).strip() for c in re.findall(r"<td[^>]*>(.*?)</td>", tr, re.S)]
            for tr in re.findall(r"<tr>(.*?)</tr>", body, re.S)]
    assert rows and all(len(r) == len(heads) for r in rows), (heads, rows)
    col = {h.split(" [")[0].split(" (")[0]: k for k, h in enumerate(heads)}
    names = " = ".join(r[0] for r in rows)
    for name, _ in REPORT_OPTION_SETS:
        assert name in names, name
    for r in rows:
        ref, cert = r[col["refuted up to"]], r[col["certified from"]]
        assert float(ref) < float(cert), r  # the highest refuted rate lies below the lowest certified one
        marks = dict(re.findall(r"([0-9.]+) ([CR–])", r[col["evaluations"]]))
        assert marks[ref] == "R" and marks[cert] == "C", r


def test_committed_report_is_full_pipeline() -> None:
    """The committed report of the paper's configuration comes from the default (full-duration) pipeline."""
    path = ROOT / "reports" / "paper-pmsm.html"
    if not path.exists():
        pytest.skip("reports/paper-pmsm.html not generated yet")
    text = path.read_text(encoding="utf-8")
    doc = _parse(text)
    # the durations' note of a scaled run, "(scaled by 0.1 from 20 s)", must not be there
    assert not re.search(r"\(scaled by [^)]* from [^)]* s\)", " ".join(doc.section_text.get("cases", [])))
    assert list(doc.verdicts) == list(VERDICT_NAMES)
    assert (ROOT / "reports" / "paper-pmsm.pdf").exists()
    # not stale: its verdicts equal those of the report built now -- the session's report (these four verdicts read
    # the conditions, prescribed performance, certificate and sampled verdict stages, which do not depend on the
    # simulated durations; formerly a second build of those stages, ~45 s)
    now = session_report()
    for name in ("Prescribed performance (DSP rate)", "Theorem 1", "Certificate", "Sampled stability (at rest)"):
        assert doc.verdicts[name] == now.verdict(name).status.value, f"{name}: regenerate reports/ (ppmc-verify report --force)"


def test_report_cli_refuses_an_unknown_stage_before_any_work(tmp_path: Path) -> None:
    from typer.testing import CliRunner

    from ppmc_verify.cli import app

    # (issue 25: 'critical-rates' is now an accepted spelling of the stage 'critical rates', tests/test_names.py)
    res = CliRunner().invoke(app, ["report", "--skip", "critical-ratez", "--html", str(tmp_path / "r.html")])
    assert res.exit_code == 2 and "--skip = 'critical-ratez'" in res.output and "'critical rates'" in res.output
    assert "Traceback" not in res.output and not list(tmp_path.iterdir())
    # the help names every stage (it is written out there so that --help needs no pipeline import)
    from ppmc_verify.pipeline.run import STAGE_NAMES

    help_text = " ".join(CliRunner().invoke(app, ["report", "--help"], env={"COLUMNS": "200"}).output.split())
    assert "--skip STAGE" in help_text and all(name in help_text for name in STAGE_NAMES)


def test_scaled_durations_are_stated_in_the_cases_section(html: str) -> None:
    """The session report runs at SCALE: its cases section says so, in the form the full-pipeline check rejects."""
    doc = _parse(html)
    assert re.search(r"\(scaled by [^)]* from [^)]* s\)", " ".join(doc.section_text["cases"]))
