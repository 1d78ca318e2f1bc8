"""The HTML report in a real browser: headless Chromium over the DevTools protocol (websocket-client).

Renders without console errors or exceptions, sorts the per-sequence table by clicking a header (twice:
descending), and saves a full-page screenshot (to ``$NIGHTTRACK_SCREENSHOT`` when set, which is how
docs/images/report_html.png is made). Skipped when no Chromium/Chrome is installed.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import subprocess
import time
from pathlib import Path

import pytest

from nighttrack.reports import report
from nighttrack.reports.html import auto_comparisons, recompute_thumbnails, write_html

from .html_fixture import build

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage", "--remote-debugging-port=0", "--window-size=1400,900")  # fmt: skip


def _browser() -> str:
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    pytest.skip("no Chromium or Chrome installed (apt-get install chromium)")


class DevTools:
    """A minimal CDP client over one page's websocket: commands, and the events seen so far."""

    def __init__(self, url: str):
        import websocket

        self.ws = websocket.create_connection(url, timeout=30, suppress_origin=True)
        self.next_id, self.events = 0, []

    def call(self, method: str, **params):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": method, "params": params}))
        while True:
            msg = json.loads(self.ws.recv())
            if msg.get("id") == self.next_id:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_for(self, method: str, timeout: float = 30.0) -> dict:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for ev in self.events:
                if ev.get("method") == method:
                    return ev
            self.events.append(json.loads(self.ws.recv()))
        raise TimeoutError(method)

    def js(self, expression: str):
        res = self.call("Runtime.evaluate", expression=expression, returnByValue=True, awaitPromise=True)
        if "exceptionDetails" in res:
            raise RuntimeError(res["exceptionDetails"])
        return res["result"].get("value")

    def click(self, selector: str) -> None:
        """A real mouse click at the centre of the element (scrolled into view first)."""
        where = (
            f"(() => {{ const e = document.querySelector({json.dumps(selector)}); "
            "e.scrollIntoView({block: 'center'}); const r = e.getBoundingClientRect(); "
            "return [r.x + r.width / 2, r.y + r.height / 2]; })()"
        )
        x, y = self.js(where)
        self.call("Input.dispatchMouseEvent", type="mouseMoved", x=x, y=y)
        for kind in ("mousePressed", "mouseReleased"):
            self.call("Input.dispatchMouseEvent", type=kind, x=x, y=y, button="left", clickCount=1)


def _page_socket(profile: Path, proc: subprocess.Popen) -> str:
    import urllib.request

    port_file = profile / "DevToolsActivePort"
    end = time.monotonic() + 60
    while not port_file.is_file() or not port_file.read_text().strip():
        if proc.poll() is not None or time.monotonic() > end:
            pytest.fail(f"Chromium did not start: {proc.stderr.read().decode(errors='replace')[-2000:]}")
        time.sleep(0.1)
    port = port_file.read_text().split()[0]
    while True:
        pages = json.load(urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10))
        pages = [p for p in pages if p.get("type") == "page"]
        if pages:
            return pages[0]["webSocketDebuggerUrl"]
        if time.monotonic() > end:
            pytest.fail("Chromium opened no page")
        time.sleep(0.1)


@pytest.mark.slow
def test_report_renders_sorts_and_screenshots_in_chromium(tmp_path):
    browser = _browser()
    pytest.importorskip("websocket", reason="websocket-client not installed (pip install websocket-client)")
    bench, results = build(tmp_path)
    rep = report(results, bench, attributes=True)
    page = write_html(
        rep, tmp_path / "out", bench, auto_comparisons(rep), recompute_thumbnails(results, bench, rep.evals)
    )
    profile = tmp_path / "profile"
    profile.mkdir()
    proc = subprocess.Popen([browser, *FLAGS, f"--user-data-dir={profile}", "about:blank"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    try:
        cdp = DevTools(_page_socket(profile, proc))
        for domain in ("Page", "Runtime", "Log"):
            cdp.call(f"{domain}.enable")
        cdp.call("Page.navigate", url=page.resolve().as_uri())
        cdp.wait_for("Page.loadEventFired")
        assert cdp.js("document.title").startswith("OPE on UAVDark135")
        loaded = "Array.from(document.images).filter(i => i.complete && i.naturalWidth > 0).length"
        assert cdp.js("document.images.length") == cdp.js(loaded) > 0

        rows = "Array.from(document.querySelectorAll('#sequences tbody tr'))"
        heads = "#sequences thead tr:last-child th"
        header = cdp.js(f"Array.from(document.querySelectorAll('{heads}')).map(h => h.textContent)")
        index = header.index("AUC")  # the first run's AUC (its name is in the row above)
        th = f"#sequences thead tr:last-child th:nth-child({index + 1})"
        cdp.click(th)
        up = [float(v) for v in cdp.js(f"{rows}.map(r => r.cells[{index}].getAttribute('data-v'))")]
        assert up == sorted(up) and len(set(up)) > 1
        assert cdp.js(f"document.querySelector('{th}').getAttribute('aria-sort')") == "ascending"
        cdp.click(th)
        down = [float(v) for v in cdp.js(f"{rows}.map(r => r.cells[{index}].getAttribute('data-v'))")]
        assert down == sorted(up, reverse=True)
        cdp.click("#sequences thead tr:last-child th:nth-child(1)")  # a text column
        names = cdp.js(f"{rows}.map(r => r.cells[0].textContent)")
        assert names == sorted(names)

        def is_error(e: dict) -> bool:
            method, params = e.get("method"), e.get("params", {})
            return (
                method == "Runtime.exceptionThrown"
                or (method == "Runtime.consoleAPICalled" and params["type"] in ("error", "assert"))
                or (method == "Log.entryAdded" and params["entry"]["level"] == "error")
            )

        errors = [e for e in cdp.events if is_error(e)]
        assert not errors, errors

        # at 1400 px the page never scrolls sideways (the per-sequence table fits; wider ones scroll in
        # their own box), and every plot is shown at its own size (legends legible at 100 %)
        assert cdp.js("document.documentElement.scrollWidth") <= cdp.js("window.innerWidth")
        shown = "Array.from(document.querySelectorAll('.plots img')).map(i => i.width === i.naturalWidth)"
        assert all(cdp.js(shown))
        height = cdp.js("document.documentElement.scrollHeight")
        clip = {"x": 0, "y": 0, "width": 1400, "height": min(height, 4000), "scale": 1}
        shot = cdp.call("Page.captureScreenshot", format="png", captureBeyondViewport=True, clip=clip)
        data = base64.b64decode(shot["data"])
        assert data[:8] == b"\x89PNG\r\n\x1a\n"
        target = Path(os.environ.get("NIGHTTRACK_SCREENSHOT") or tmp_path / "report.png")
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes(data)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
