"""The report fits its page: in Chromium at 1280 and 800 px, and in the PDF (WeasyPrint's layout).

No displayed equation and no figure is wider than the text column; no line of text (a
SHA-256, a path) runs past the right margin of a PDF page.  Screenshots of both widths go
to test-artifacts/ (git-ignored), beside those of test_report_browser.py.
"""

from __future__ import annotations

import base64
import json
from pathlib import Path

import pytest

from test_report_browser import ARTIFACTS, Cdp, _page_ws, browser  # noqa: F401  (the fixture)

pytestmark = pytest.mark.browser

_MEASURE = r"""(() => {
  const body = document.body.getBoundingClientRect();
  const pad = parseFloat(getComputedStyle(document.body).paddingRight) || 0;
  const right = Math.min(body.right - pad, document.documentElement.clientWidth);
  const boxes = Array.from(document.querySelectorAll('.math-body svg, .math-body code, figure svg, table.matrix'));
  const over = boxes.map(e => [e.closest('[id]') ? e.closest('[id]').id : '', e.getBoundingClientRect().right - right])
                    .filter(x => x[1] > 0.5);
  // a number in a table cell is never broken over two lines
  const num = /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/;
  const split = Array.from(document.querySelectorAll('td')).filter(td => num.test(td.textContent.trim()))
    .filter(td => { const r = document.createRange(); r.selectNodeContents(td);
                    const tops = new Set(Array.from(r.getClientRects()).map(x => Math.round(x.top)));
                    return tops.size > 1; })
    .map(td => td.textContent.trim());
  return JSON.stringify({n: boxes.length, over: over, scroll: document.documentElement.scrollWidth,
                         client: document.documentElement.clientWidth, split: split});
})()"""


@pytest.fixture(scope="module")
def report_html(tmp_path_factory) -> Path:
    from test_report import session_html

    path = tmp_path_factory.mktemp("layout") / "report.html"
    path.write_text(session_html(), encoding="utf-8")
    return path


@pytest.mark.parametrize("width", [1280, 800])
def test_equations_and_figures_fit_the_browser_width(browser, report_html: Path, width: int) -> None:  # noqa: F811
    cdp = Cdp(_page_ws(browser))
    try:
        cdp.call("Page.enable")
        cdp.call("Emulation.setDeviceMetricsOverride", width=width, height=900, deviceScaleFactor=1, mobile=False)
        cdp.events.clear()
        cdp.call("Page.navigate", url=report_html.resolve().as_uri())
        cdp.wait_for("Page.loadEventFired")
        res = json.loads(cdp.call("Runtime.evaluate", expression=_MEASURE, returnByValue=True)["result"]["value"])
        height = cdp.call("Runtime.evaluate", expression="document.documentElement.scrollHeight",
                          returnByValue=True)["result"]["value"]
        shot = cdp.call("Page.captureScreenshot", format="png", captureBeyondViewport=True,
                        clip={"x": 0, "y": 0, "width": width, "height": min(int(height), 16000), "scale": 1})
        ARTIFACTS.mkdir(exist_ok=True)
        (ARTIFACTS / f"report-{width}px.png").write_bytes(base64.b64decode(shot["data"]))
    finally:
        cdp.call("Emulation.clearDeviceMetricsOverride")
        cdp.close()
    assert res["n"] > 20  # the equations and figures were found
    assert res["over"] == [], f"wider than the text column at {width} px: {res['over'][:5]}"
    assert res["scroll"] <= res["client"], "the page scrolls sideways"
    assert res["split"] == [], f"numbers broken over two lines at {width} px: {res['split'][:5]}"


def test_pdf_pages_hold_every_equation_and_line(report_html: Path) -> None:
    import logging

    import weasyprint

    from ppmc_verify.report.render import _url_fetcher, render_html
    from test_report import session_report

    logging.getLogger("weasyprint").setLevel(logging.ERROR)
    doc = weasyprint.HTML(string=render_html(session_report(), for_pdf=True), url_fetcher=_url_fetcher()).render()

    def walk(box):
        yield box
        for child in getattr(box, "children", None) or ():
            yield from walk(child)

    over, n_math = [], 0
    for k, page in enumerate(doc.pages, start=1):
        root = page._page_box.children[0]  # the html box: its content edge is the text column
        right = root.position_x + root.margin_width()
        for box in walk(root):
            kind = type(box).__name__
            if kind in ("InlineReplacedBox", "BlockReplacedBox", "TextBox"):
                n_math += kind != "TextBox"
                edge = box.position_x + box.margin_width()
                if edge > right + 0.5:
                    over.append((k, kind, getattr(box, "text", "")[:40], round(edge - right, 1)))
    assert n_math > 20
    assert over == [], f"past the right margin of a PDF page: {over[:5]}"


def _pdf_pages(pdf: bytes, tmp: Path) -> list[str]:
    """The text of every PDF page (poppler's pdftotext), whitespace removed and NFKC-normalised, for searching."""
    import shutil
    import subprocess
    import unicodedata

    exe = shutil.which("pdftotext")
    if exe is None:
        pytest.fail("pdftotext (poppler-utils) is not installed; the PDF layout test cannot run")
    f = tmp / "report.pdf"
    f.write_bytes(pdf)
    out = subprocess.run([exe, "-enc", "UTF-8", str(f), "-"], capture_output=True, text=True, timeout=120, check=True).stdout
    return ["".join(unicodedata.normalize("NFKC", page).split()) for page in out.split("\f")]


def _pages_of(pages: list[str], text: str) -> list[int]:
    import unicodedata

    needle = "".join(unicodedata.normalize("NFKC", text).split())
    return [k for k, p in enumerate(pages, start=1) if needle in p]


def test_pdf_keeps_headings_figures_and_captions_together(tmp_path: Path) -> None:
    """Issue 25: a case's heading and its figure on one page; no caption split over two pages (poppler's text)."""
    from test_report import session_pdf, session_report

    rep = session_report()
    pages = _pdf_pages(session_pdf(), tmp_path)
    captions, checked = [], 0
    for s in rep.sections:
        for b in s.blocks:
            if b.block in ("figure", "table") and b.caption:
                captions.append(b.caption)
    assert len(captions) > 10
    for cap in captions:
        words = cap.split()
        head, tail = " ".join(words[:8]), " ".join(words[-8:])
        where_head, where_tail = _pages_of(pages, head), _pages_of(pages, tail)
        if not where_head or not where_tail:
            continue  # text the PDF's fonts spell differently (math): the others decide
        checked += 1
        assert set(where_head) & set(where_tail), f"caption split over pages {where_head} / {where_tail}: {head!r}"
    assert checked >= 0.8 * len(captions), (checked, len(captions))
    # every sub-heading (the cases) is on the page of its figure's caption, i.e. with its figure
    n = 0
    for s in rep.sections:
        blocks = list(s.blocks)
        for i, b in enumerate(blocks):
            if b.block != "heading":
                continue
            fig = next((x for x in blocks[i + 1:] if x.block == "figure"), None)
            if fig is None or any(x.block == "heading" for x in blocks[i + 1:blocks.index(fig)]):
                continue
            at = _pages_of(pages, b.text)
            cap = _pages_of(pages, " ".join(fig.caption.split()[:8]))
            assert at and cap and at[0] in cap, f"{b.text!r} on page {at}, its figure's caption on {cap}"
            n += 1
    assert n >= 3  # Cases I, II, III
    # a section heading is never the last line of its page
    for k, s in enumerate(rep.sections, start=1):
        title = f"{k}. {s.title}"
        for pg in _pages_of(pages, title):
            body = pages[pg - 1]
            after = body[body.index("".join(title.split())) + len("".join(title.split())):]
            assert len(after.replace("ppmc-verifyreport—page", "")) > 60, f"{title!r} ends page {pg}"
