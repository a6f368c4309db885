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
