"""The verdict box reads at a glance: information rows say so, nothing repeats, and the row decided by the gain
set's own options says that the other option sets only compare (issue 25)."""

from __future__ import annotations

import re
from html.parser import HTMLParser

import pytest

from ppmc_verify.report.verdict_box import INFORMATION, verdict_box
from ppmc_verify.status import Status
from ppmc_verify.verdicts import Verdict, Verdicts


class _Parts(HTMLParser):
    """The text of every bullet of the verdict box, with its data-status."""

    def __init__(self) -> None:
        super().__init__()
        self.parts: list[list[str]] = []
        self.notes: list[str] = []
        self._in: list | None = None
        self._note = False

    def handle_starttag(self, tag, attrs):  # type: ignore[no-untyped-def]
        a = dict(attrs)
        if tag == "li" and "data-part" in a:
            self._in = [str(a["data-status"]), ""]
            self.parts.append(self._in)
        if tag == "p" and a.get("class") == "box-note":
            self._note = True
            self.notes.append("")

    def handle_endtag(self, tag):  # type: ignore[no-untyped-def]
        if tag == "li":
            self._in = None
        if tag == "p":
            self._note = False

    def handle_data(self, data):  # type: ignore[no-untyped-def]
        if self._in is not None:
            self._in[1] += data
        if self._note:
            self.notes[-1] += data


@pytest.fixture(scope="module")
def report():
    from test_report import session_report

    return session_report()


@pytest.fixture(scope="module")
def html(report) -> str:
    from test_report import session_html

    return session_html()


def _box(html: str) -> _Parts:
    p = _Parts()
    p.feed(html[html.index('<section id="verdicts"'):html.index("</section>")])
    return p


def test_box_from_synthetic_verdicts() -> None:
    """Independent of the pipeline: three invented claims, one with option sets, one with an information row."""
    info = Verdict(claim="mode A, full implementation (information)", status=Status.SKIPPED, reason="radius",
                   evidence="spectral radius 1.2")
    sets = Verdict(claim="Claim X", status=Status.HOLDS, reason="own: ok", parts=(
        Verdict(claim="own", status=Status.HOLDS, reason="ok"), Verdict(claim="other", status=Status.FAILS, reason="orbit"),
        info))
    labelled = Verdict(claim="Claim Y", status=Status.HOLDS, reason="r", parts=(
        Verdict(claim="(17), i = 1", status=Status.HOLDS, reason="r", evidence="(17), i = 1: margin 3"),))
    plain = Verdict(claim="Claim Z", status=Status.FAILS, reason="z")

    class Run:
        sampled_verdicts = [("own", object()), ("other", object())]

    rows = verdict_box(Verdicts(items=(sets, labelled, plain)), Run())
    assert [r.claim for r in rows] == ["Claim X", "Claim Y", "Claim Z"]
    x = rows[0]
    assert [(p.label, p.word, p.group) for p in x.parts] == [
        ("own", "holds", "decides"), ("other", "fails", "comparison"), ("mode A, full implementation", INFORMATION, "information")]
    assert "Only “own” decides" in x.note and "comparison" in x.note
    assert rows[1].parts[0].evidence == "margin 3" and rows[1].note == ""
    assert rows[2].parts == () and rows[2].note == ""
    # without option sets nothing is grouped
    assert all(p.group in ("", "information") for p in verdict_box(Verdicts(items=(sets,)))[0].parts)


def test_report_box_has_no_skipped_information_and_no_repeats(report, html: str) -> None:
    box = _box(html)
    assert box.parts, "the verdict box has no bullets"
    for status, text in box.parts:
        text = " ".join(text.split())
        # an information row is labelled so, never "skipped" (it ran: it decides nothing)
        if "information" in text or status == INFORMATION:
            assert status == INFORMATION and text.startswith(INFORMATION + " "), text
            assert "(information)" not in text
        # no label repeated as the start of its own evidence: "(17), i = 1 — (17), i = 1: margin"
        if " — " in text:
            label, evidence = text.split(" — ", 1)
            label = re.sub(r"^\S+( established)? ", "", label).replace(" (decides)", "")
            assert not evidence.startswith(label), text
    assert any(s == INFORMATION for s, _ in box.parts), "the per-mode radii should be shown as information"
    # the row decided by the own options while other option sets fail says only the own options decide
    rows = [r for r in report.box_rows if any(p.group == "comparison" for p in r.parts)]
    assert rows, "no verdict with option sets for comparison"
    for r in rows:
        if any(p.word == "fails" for p in r.parts if p.group == "comparison") and r.status is not Status.FAILS:
            assert r.note.startswith("Only “gain set's own options” decides this verdict")
            assert any("Only “gain set" in n for n in box.notes)


def test_roundoff_is_not_shown_as_data(report, html: str) -> None:
    """x(0) = [-3π/2, ė(0)] with ė(0) = sin's rounding (~1e-16): printed as 0, the other entry to 6 digits."""
    import math

    from ppmc_verify.report.model import matrix_text

    assert matrix_text([[-1.5 * math.pi, -4.53254e-16]], 6, relative=True) == "[-4.71239, 0]"
    assert matrix_text([[1.0, 1e-15]]) == "[1, 0]"  # 64 ulp of the scale: round-off in any matrix
    assert matrix_text([[1e5, 1e-3], [2.0, 3.0]]) == "[100000, 0.001; 2, 3]"  # a small entry that is data stays
    assert matrix_text([[0.0, 0.0]]) == "[0, 0]"
    tables = [b for s in report.sections for b in s.blocks if b.block == "table"]
    x0 = [row[1] for t in tables for row in t.rows if row and str(row[0]).startswith("x(0)")]
    assert x0 and all("e-1" not in v for v in x0), x0
    assert not re.search(r"x\(0\) = [[(][^\])]*e-1[5-7]", html)  # the derived quantities and the conditions table


def test_hypothesis_parts_do_not_repeat_their_row_name() -> None:
    """A Certificate claim's hypothesis part is labelled 'hypothesis (17), i = 1' and its evidence is the conditions
    row's margin text '(17), i = 1: margin ...': the box shows the margin once, without the repeated name."""
    from ppmc_verify.report.verdict_box import strip_label

    assert strip_label("hypothesis (17), i = 1", "(17), i = 1: margin 9990, relative 999") == "margin 9990, relative 999"
    assert strip_label("hypothesis sigma-sum", "sigma-sum: margin 2e4") == "margin 2e4"
    assert strip_label("(17), i = 1", "(17), i = 1: margin 9990") == "margin 9990"
    # a label that merely shares a word keeps the evidence whole
    assert strip_label("hypothesis sigma-sum", "margin 2e4 (sigma-sum)") == "margin 2e4 (sigma-sum)"


def test_sampled_rows_describe_a_neutral_family_as_what_it_is() -> None:
    """Issue 23: a +-10 A family (monodromy eigenvalue 1) is not 'not attracting' when random starts lock into it;
    the report's rate-table row says what it is."""
    from ppmc_verify.report.sampled_section import _attractivity

    fam = {"kind": "neutral family", "attracting": True, "attracts_starts": 58, "starts": 60,
           "description": "neutral family; attracts 58 of 60 random starts in simulation"}
    assert _attractivity({"attracting": False, "family": fam}) == fam["description"]
    assert _attractivity({"attracting": True, "family": None}) == "attracting"
    assert _attractivity({"attracting": False, "family": None}) == "not attracting"
