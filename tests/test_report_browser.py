"""End-to-end: the HTML report opened in headless Chromium (Debian's chromium) over the DevTools protocol.

Checks that the page loads with no console error, no uncaught exception and no
network request other than the file itself, that the verdict box shows the
model's verdicts, and keeps a screenshot in test-artifacts/ (git-ignored).
"""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pytest

pytestmark = pytest.mark.browser

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "test-artifacts"
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser") or "/usr/bin/chromium"


class Cdp:
    """A minimal Chrome DevTools Protocol client on one page target (websocket-client)."""

    def __init__(self, ws_url: str) -> None:
        import websocket

        self.ws = websocket.create_connection(ws_url, timeout=60, suppress_origin=True)
        self.next_id = 0
        self.events: list[dict] = []

    def call(self, method: str, **params) -> dict:
        self.next_id += 1
        mid = self.next_id
        self.ws.send(json.dumps({"id": mid, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == mid:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_for(self, method: str, timeout: float = 60.0) -> dict:
        for ev in self.events:
            if ev.get("method") == method:
                return ev
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            msg = json.loads(self.ws.recv())
            self.events.append(msg)
            if msg.get("method") == method:
                return msg
        raise TimeoutError(method)

    def drain(self, seconds: float) -> None:
        self.ws.settimeout(0.2)
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            try:
                self.events.append(json.loads(self.ws.recv()))
            except Exception:
                pass
        self.ws.settimeout(60)

    def close(self) -> None:
        self.ws.close()


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.fail("chromium is not installed (.ci/run installs it); the browser test cannot run")
    pytest.importorskip("websocket", reason="websocket-client is in the test extra")
    profile = tempfile.mkdtemp(prefix="ppmc-chromium-")
    proc = subprocess.Popen(
        [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-extensions", "--disable-default-apps", "--mute-audio", "--hide-scrollbars",
         f"--user-data-dir={profile}", "--remote-debugging-port=0", "--window-size=1280,900", "about:blank"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    port_file = Path(profile) / "DevToolsActivePort"
    try:
        end = time.monotonic() + 60
        while not port_file.exists() or not port_file.read_text().strip():
            if proc.poll() is not None or time.monotonic() > end:
                pytest.fail("chromium did not start (no DevToolsActivePort)")
            time.sleep(0.1)
        port = int(port_file.read_text().split()[0])
        yield port
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def report():
    from test_report import session_report

    return session_report()


@pytest.fixture(scope="module")
def html(report) -> str:
    from test_report import session_html

    return session_html()


def _page_ws(port: int) -> str:
    import urllib.request

    # Loopback only: the DevTools endpoint of the browser this test started.
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
        targets = json.load(r)
    page = next(t for t in targets if t.get("type") == "page")
    return page["webSocketDebuggerUrl"]


def _open_and_check(port: int, path: Path, shot_name: str) -> dict:
    """Open ``path`` in the browser; assert no error and no request but the file; return what the page shows."""
    url = path.resolve().as_uri()
    cdp = Cdp(_page_ws(port))
    try:
        cdp.call("Network.enable")
        cdp.call("Runtime.enable")
        cdp.call("Log.enable")
        cdp.call("Page.enable")
        cdp.events.clear()
        cdp.call("Page.navigate", url=url)
        cdp.wait_for("Page.loadEventFired")
        cdp.drain(1.0)
        requests = [e["params"]["request"]["url"] for e in cdp.events if e.get("method") == "Network.requestWillBeSent"]
        others = [u for u in requests if u != url and not u.startswith("data:")]
        assert url in requests
        assert others == [], f"unexpected requests: {others[:5]}"
        failed = [e for e in cdp.events if e.get("method") == "Network.loadingFailed"]
        assert failed == []
        errors = [e for e in cdp.events if e.get("method") == "Runtime.exceptionThrown"]
        errors += [e for e in cdp.events if e.get("method") == "Runtime.consoleAPICalled" and e["params"].get("type") in ("error", "assert")]
        errors += [e for e in cdp.events if e.get("method") == "Log.entryAdded" and e["params"]["entry"].get("level") == "error"]
        assert errors == [], errors[:3]
        js = ("JSON.stringify(Array.from(document.querySelectorAll('tr.verdict')).map("
              "r => [r.dataset.verdict, r.querySelector('td.status').textContent.trim()]))")
        shown = json.loads(cdp.call("Runtime.evaluate", expression=js, returnByValue=True)["result"]["value"])
        n_svg = cdp.call("Runtime.evaluate", expression="document.querySelectorAll('figure svg').length", returnByValue=True)
        assert n_svg["result"]["value"] >= 5
        # every figure rendered with a non-zero size
        js = "Array.from(document.querySelectorAll('figure svg')).every(s => s.getBoundingClientRect().width > 100)"
        assert cdp.call("Runtime.evaluate", expression=js, returnByValue=True)["result"]["value"] is True
        shot = cdp.call("Page.captureScreenshot", format="png", captureBeyondViewport=True,
                        clip={"x": 0, "y": 0, "width": 1280, "height": 2400, "scale": 1})
        ARTIFACTS.mkdir(exist_ok=True)
        png = base64.b64decode(shot["data"])
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        (ARTIFACTS / shot_name).write_bytes(png)
        return {"verdicts": shown}
    finally:
        cdp.close()


def test_report_loads_offline_without_errors(browser, report, html, tmp_path: Path) -> None:
    path = tmp_path / "report.html"
    path.write_text(html, encoding="utf-8")
    seen = _open_and_check(browser, path, "report-screenshot.png")
    # the browser shows the model's verdicts
    assert seen["verdicts"] == [[v.claim, v.status.value] for v in report.verdicts]


def test_committed_report_loads_offline(browser) -> None:
    """The committed report of the paper's configuration (full pipeline) passes the same browser checks."""
    path = ROOT / "reports" / "paper-pmsm.html"
    if not path.exists():
        pytest.skip("reports/paper-pmsm.html not generated yet")
    seen = _open_and_check(browser, path, "committed-report-screenshot.png")
    assert [name for name, _ in seen["verdicts"]] == ["Prescribed performance (DSP rate)", "Theorem 1", "Theorem 2",
                                                      "Certificate", "Simulation", "Sampled stability (at rest)"]


def test_verdict_box_overall_above_the_fold(browser, report, html, tmp_path: Path) -> None:
    """At 1280 x 900 (a laptop browser window) the overall verdict and every claim's word are visible without scrolling."""
    path = tmp_path / "report.html"
    path.write_text(html, encoding="utf-8")
    cdp = Cdp(_page_ws(browser))
    try:
        cdp.call("Page.enable")
        cdp.call("Emulation.setDeviceMetricsOverride", width=1280, height=900, deviceScaleFactor=1, mobile=False)
        cdp.events.clear()
        cdp.call("Page.navigate", url=path.resolve().as_uri())
        cdp.wait_for("Page.loadEventFired")
        js = ("JSON.stringify({inner: [innerWidth, innerHeight], scroll: scrollY, "
              "overall: document.querySelector('#verdicts .overall').getBoundingClientRect().bottom, "
              "text: document.querySelector('#verdicts .overall').textContent, "
              "glance: Array.from(document.querySelectorAll('#verdicts ul.glance li')).map("
              "li => [li.textContent.trim(), li.getBoundingClientRect().bottom])})")
        seen = json.loads(cdp.call("Runtime.evaluate", expression=js, returnByValue=True)["result"]["value"])
        shot = cdp.call("Page.captureScreenshot", format="png")
        ARTIFACTS.mkdir(exist_ok=True)
        (ARTIFACTS / "report-above-the-fold.png").write_bytes(base64.b64decode(shot["data"]))
    finally:
        cdp.close()
    assert seen["inner"] == [1280, 900] and seen["scroll"] == 0
    assert f"Overall: {report.status.value}" in " ".join(seen["text"].split())
    assert 0 < seen["overall"] <= 900, seen
    # one entry per verdict, in order, each with its word, all above the fold
    assert [t for t, _ in seen["glance"]] == [f"{v.claim} {v.status.value}" for v in report.verdicts]
    assert all(0 < b <= 900 for _, b in seen["glance"]), seen["glance"]
