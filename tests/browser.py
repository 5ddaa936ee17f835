"""Drive headless Chromium from tests with nothing but the standard library.

Chromium is started with ``--remote-debugging-pipe``: it then reads DevTools-protocol
commands from file descriptor 3 and writes replies and events to descriptor 4, one JSON
message per NUL-terminated chunk.  That avoids both a network port and a websocket
client (and so any extra Python dependency such as selenium).

``open_page(url)`` loads a page, waits until a JavaScript condition holds, and returns
what a test wants to know: JavaScript exceptions and console errors, every network
request the page made, the value of a probe expression, and a PNG screenshot.
"""

from __future__ import annotations

import base64
import fcntl
import json
import os
import queue
import shutil
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field

CANDIDATES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable", "chrome")

# --disable-gpu turns hardware GL off; WebGL then needs a software implementation.
# SwiftShader through ANGLE is what Chromium ships for this (the "unsafe" flag only
# lifts the warning that software WebGL is slow).
BASE_FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
    "--disable-component-update", "--disable-sync", "--no-first-run", "--no-default-browser-check",
    "--disable-extensions", "--disable-dev-shm-usage", "--mute-audio", "--hide-scrollbars",
    "--use-angle=swiftshader", "--use-gl=angle", "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist",
)


def find_chromium() -> str | None:
    """Path of a Chromium/Chrome binary ($UAVPLAN_CHROMIUM first), or None."""
    env = os.environ.get("UAVPLAN_CHROMIUM")
    if env:
        return env if os.access(env, os.X_OK) else shutil.which(env)
    for name in CANDIDATES:
        path = shutil.which(name)
        if path:
            return path
    return None


class BrowserError(RuntimeError):
    pass


@dataclass
class PageReport:
    url: str
    ready: bool  # the wait condition became true before the timeout
    probe: object  # value of the probe expression (JSON-compatible)
    js_errors: list = field(default_factory=list)  # exceptions and console.error messages
    requests: list = field(default_factory=list)  # URLs of every request the page made
    screenshot: bytes = b""  # PNG
    steps: object = None  # what the ``steps`` callable returned
    log: list = field(default_factory=list)  # every console / log entry, for diagnostics


class Browser:
    """One headless Chromium process spoken to over the DevTools pipe."""

    def __init__(self, binary: str | None = None, width: int = 1200, height: int = 900,
                 extra_flags=()):
        self.binary = binary or find_chromium()
        if not self.binary:
            raise BrowserError("no Chromium binary found (install the Debian package 'chromium')")
        self.width, self.height = width, height
        self._profile = tempfile.mkdtemp(prefix="uavplan-chromium-")
        cmd_r, self._cmd_w = os.pipe()
        self._resp_r, resp_w = os.pipe()
        # park the child's ends above the stdio range so the dup2 calls below cannot
        # overwrite one another
        hi_cmd_r = fcntl.fcntl(cmd_r, fcntl.F_DUPFD, 10)
        hi_resp_w = fcntl.fcntl(resp_w, fcntl.F_DUPFD, 10)
        os.close(cmd_r)
        os.close(resp_w)

        def to_3_and_4():
            os.dup2(hi_cmd_r, 3)
            os.dup2(hi_resp_w, 4)

        args = [self.binary, *BASE_FLAGS, *extra_flags, f"--user-data-dir={self._profile}",
                f"--window-size={width},{height}", "--remote-debugging-pipe", "about:blank"]
        self._stderr = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(args, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                     stderr=self._stderr, pass_fds=(3, 4), preexec_fn=to_3_and_4)
        os.close(hi_cmd_r)
        os.close(hi_resp_w)
        self._next_id = 0
        self._replies: dict[int, queue.Queue] = {}
        self._events: queue.Queue = queue.Queue()
        self._lock = threading.Lock()
        self._reader = threading.Thread(target=self._read_loop, daemon=True)
        self._reader.start()

    # ------------------------------------------------------------------ transport
    def _read_loop(self):
        buf = b""
        while True:
            try:
                chunk = os.read(self._resp_r, 1 << 16)
            except OSError:
                break
            if not chunk:
                break
            buf += chunk
            while b"\0" in buf:
                raw, buf = buf.split(b"\0", 1)
                msg = json.loads(raw)
                if "id" in msg:
                    with self._lock:
                        q = self._replies.get(msg["id"])
                    if q is not None:
                        q.put(msg)
                else:
                    self._events.put(msg)
        self._events.put(None)  # the browser went away

    def send(self, method: str, params: dict | None = None, session: str | None = None,
             timeout: float = 30.0) -> dict:
        with self._lock:
            self._next_id += 1
            mid = self._next_id
            q = self._replies[mid] = queue.Queue()
        msg = {"id": mid, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._cmd_w, json.dumps(msg).encode() + b"\0")
        try:
            reply = q.get(timeout=timeout)
        except queue.Empty:
            raise BrowserError(f"no reply to {method} within {timeout} s{self._stderr_tail()}") from None
        finally:
            with self._lock:
                self._replies.pop(mid, None)
        if "error" in reply:
            raise BrowserError(f"{method}: {reply['error']}")
        return reply.get("result", {})

    def _stderr_tail(self) -> str:
        self._stderr.seek(0)
        tail = self._stderr.read()[-2000:].decode("utf-8", "replace").strip()
        return f"; chromium stderr: {tail}" if tail else ""

    def _drain(self, report: PageReport, session: str, until: float, stop=None) -> bool:
        """Handle events until ``stop(event)`` is true (returns True) or the deadline passes."""
        while True:
            left = until - time.monotonic()
            if left <= 0:
                return False
            try:
                ev = self._events.get(timeout=min(left, 0.2))
            except queue.Empty:
                continue
            if ev is None:
                raise BrowserError("chromium exited" + self._stderr_tail())
            if ev.get("sessionId") not in (None, session):
                continue
            self._record(report, ev)
            if stop is not None and stop(ev):
                return True

    @staticmethod
    def _record(report: PageReport, ev: dict):
        method, p = ev.get("method"), ev.get("params", {})
        if method == "Runtime.exceptionThrown":
            d = p.get("exceptionDetails", {})
            text = d.get("exception", {}).get("description") or d.get("text", "exception")
            report.js_errors.append(f"exception: {text}")
        elif method == "Runtime.consoleAPICalled":
            text = " ".join(str(a.get("value", a.get("description", ""))) for a in p.get("args", []))
            report.log.append(f"console.{p.get('type')}: {text}")
            if p.get("type") in ("error", "assert"):
                report.js_errors.append(f"console.{p.get('type')}: {text}")
        elif method == "Log.entryAdded":
            e = p.get("entry", {})
            report.log.append(f"log.{e.get('level')}: {e.get('text')} {e.get('url', '')}")
            if e.get("level") == "error":
                report.js_errors.append(f"log: {e.get('text')} {e.get('url', '')}".strip())
        elif method == "Network.requestWillBeSent":
            report.requests.append(p.get("request", {}).get("url", ""))

    # ------------------------------------------------------------------ pages
    def open_page(self, url: str, ready_js: str = "document.readyState === 'complete'",
                  probe_js: str = "null", steps=None, timeout: float = 60.0,
                  settle_s: float = 0.5) -> PageReport:
        """Load ``url``; wait until ``ready_js`` is true; evaluate ``probe_js`` and take a
        screenshot; then call ``steps(control)`` (a :class:`PageControl`: run scripts, move
        the mouse, take more screenshots) and keep what it returns in ``report.steps``."""
        report = PageReport(url=url, ready=False, probe=None)
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Runtime", "Log", "Network", "Page"):
            self.send(f"{domain}.enable", session=session)
        self.send("Emulation.setDeviceMetricsOverride",
                  {"width": self.width, "height": self.height, "deviceScaleFactor": 1, "mobile": False},
                  session=session)
        self.send("Page.navigate", {"url": url}, session=session)
        deadline = time.monotonic() + timeout
        self._drain(report, session, deadline, stop=lambda ev: ev.get("method") == "Page.loadEventFired")
        while time.monotonic() < deadline:
            if self.evaluate(ready_js, session) is True:
                report.ready = True
                break
            self._drain(report, session, min(deadline, time.monotonic() + 0.25))
        # let the last animation frames render and late errors arrive
        self._drain(report, session, time.monotonic() + settle_s)
        report.probe = self.evaluate(probe_js, session)
        control = PageControl(self, session, report, timeout)
        report.screenshot = control.screenshot()
        if steps is not None:
            report.steps = steps(control)
        self._drain(report, session, time.monotonic() + 0.1)
        self.send("Target.closeTarget", {"targetId": target})
        return report

    def evaluate(self, expression: str, session: str):
        r = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                           "awaitPromise": True}, session=session)
        if "exceptionDetails" in r:
            raise BrowserError(f"evaluating {expression[:60]!r}: {r['exceptionDetails'].get('text')}")
        return r.get("result", {}).get("value")

    # ------------------------------------------------------------------ lifetime
    def close(self):
        if self.proc.poll() is None:
            try:
                self.send("Browser.close", timeout=5)
            except (BrowserError, OSError):
                pass
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for fd in (self._cmd_w, self._resp_r):
            try:
                os.close(fd)
            except OSError:
                pass
        self._stderr.close()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class PageControl:
    """What ``open_page(steps=...)`` hands to its callable, for one open page."""

    def __init__(self, browser: Browser, session: str, report: PageReport, timeout: float):
        self._b, self._s, self._report, self._timeout = browser, session, report, timeout

    def evaluate(self, expression: str):
        return self._b.evaluate(expression, self._s)

    def wait(self, seconds: float):
        """Let the page run (render, answer events) for ``seconds``, recording its errors."""
        self._b._drain(self._report, self._s, time.monotonic() + seconds)

    def move_mouse(self, x: float, y: float):
        self._b.send("Input.dispatchMouseEvent", {"type": "mouseMoved", "x": x, "y": y}, session=self._s)

    def screenshot(self) -> bytes:
        shot = self._b.send("Page.captureScreenshot", {"format": "png"}, session=self._s, timeout=self._timeout)
        return base64.b64decode(shot["data"])


def image_stats(png: bytes) -> dict:
    """Size, grey-level standard deviation and number of distinct colours of a PNG."""
    import io

    from PIL import Image, ImageStat

    im = Image.open(io.BytesIO(png)).convert("RGB")
    grey = im.convert("L")
    colours = im.getcolors(maxcolors=1 << 20)
    return {"size": im.size, "std": ImageStat.Stat(grey).stddev[0],
            "colours": len(colours) if colours is not None else 1 << 20}
