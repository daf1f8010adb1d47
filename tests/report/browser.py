"""A headless Chromium driven over the DevTools protocol on a pipe (no extra packages).

``with Browser() as b: page = b.load(path)`` opens a file in a fresh profile and returns
what a person would see: console messages and errors, every ``<img>``'s size on screen,
and a full-page PNG screenshot. The pipe (``--remote-debugging-pipe``: commands on the
child's fd 3, answers on fd 4, each a JSON text ending in NUL) needs no port and no
websocket library; ``CHROMIUM`` overrides the executable (default ``/usr/bin/chromium``).
"""

from __future__ import annotations

import json
import os
import select
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--hide-scrollbars", "--mute-audio", "--remote-debugging-pipe"]


def chromium_path() -> str | None:
    exe = os.environ.get("CHROMIUM", "/usr/bin/chromium")
    return exe if os.path.exists(exe) else shutil.which("chromium")


@dataclass
class Page:
    """What the browser saw of one page."""

    console: list[dict[str, Any]] = field(default_factory=list)
    images: list[dict[str, Any]] = field(default_factory=list)
    sections: list[dict[str, Any]] = field(default_factory=list)
    screenshot: bytes = b""
    size: tuple[int, int] = (0, 0)

    @property
    def errors(self) -> list[str]:
        """Console errors, uncaught exceptions and failed loads."""
        return [f"{m['source']}: {m['text']}" for m in self.console
                if m["level"] in ("error", "assert")]


class Browser:
    """One headless Chromium with a fresh profile; close() (or ``with``) ends it."""

    def __init__(self, width: int = 1280, height: int = 900, timeout: float = 60.0) -> None:
        exe = chromium_path()
        if exe is None:
            raise FileNotFoundError("chromium not found")
        self.width, self.height, self.timeout = width, height, timeout
        self.profile = tempfile.mkdtemp(prefix="fprlog-chromium-")
        to_child_r, self._w = os.pipe()
        self._r, from_child_w = os.pipe()

        def wire():  # in the child: the pipe ends onto fds 3 and 4 (temporaries first,
            a, b = os.dup(to_child_r), os.dup(from_child_w)  # in case they are 3 or 4)
            os.dup2(a, 3)
            os.dup2(b, 4)

        # close_fds=False: it would close fds 3 and 4 after wire(); every other fd of
        # ours is close-on-exec anyway
        self.proc = subprocess.Popen(
            [exe, *FLAGS, f"--user-data-dir={self.profile}",
             f"--window-size={width},{height}", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            close_fds=False, preexec_fn=wire)
        os.close(to_child_r)
        os.close(from_child_w)
        self._buf = b""
        self._id = 0
        self.events: list[dict[str, Any]] = []

    # ------------------------------------------------------------ protocol
    def _send(self, method: str, params: dict | None = None, session: str | None = None) -> int:
        self._id += 1
        msg: dict[str, Any] = {"id": self._id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        os.write(self._w, json.dumps(msg).encode() + b"\0")
        return self._id

    def _read(self, deadline: float) -> dict[str, Any]:
        while b"\0" not in self._buf:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([self._r], [], [], left)[0]:
                raise TimeoutError("chromium did not answer")
            chunk = os.read(self._r, 1 << 20)
            if not chunk:
                raise RuntimeError("chromium closed the DevTools pipe")
            self._buf += chunk
        raw, self._buf = self._buf.split(b"\0", 1)
        return json.loads(raw)

    def call(self, method: str, params: dict | None = None, session: str | None = None) -> dict:
        mid = self._send(method, params, session)
        deadline = time.monotonic() + self.timeout
        while True:
            msg = self._read(deadline)
            if msg.get("id") == mid:
                if "error" in msg:
                    raise RuntimeError(f"{method}: {msg['error']}")
                return msg.get("result", {})
            self.events.append(msg)

    def wait_event(self, method: str, session: str) -> dict:
        deadline = time.monotonic() + self.timeout
        for i, ev in enumerate(self.events):
            if ev.get("method") == method and ev.get("sessionId") == session:
                return self.events.pop(i)
        while True:
            msg = self._read(deadline)
            if msg.get("method") == method and msg.get("sessionId") == session:
                return msg
            self.events.append(msg)

    # ------------------------------------------------------------ use
    def load(self, path: str | os.PathLike, settle_s: float = 0.5) -> Page:
        """Open a local file, wait for its load event, and look at it."""
        url = Path(path).resolve().as_uri()
        target = self.call("Target.createTarget", {"url": "about:blank"})["targetId"]
        s = self.call("Target.attachToTarget", {"targetId": target, "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log"):
            self.call(f"{domain}.enable", session=s)
        self.call("Emulation.setDeviceMetricsOverride",
                  {"width": self.width, "height": self.height, "deviceScaleFactor": 1,
                   "mobile": False}, session=s)
        self.call("Page.navigate", {"url": url}, session=s)
        self.wait_event("Page.loadEventFired", s)
        time.sleep(settle_s)
        page = Page()
        page.images = self.call("Runtime.evaluate", {"returnByValue": True, "expression": """
            [...document.images].map(i => { i.scrollIntoView(); const r = i.getBoundingClientRect();
              const st = getComputedStyle(i);
              return {alt: i.alt, complete: i.complete, natural_width: i.naturalWidth,
                      natural_height: i.naturalHeight, width: r.width, height: r.height,
                      visible: st.visibility !== 'hidden' && st.display !== 'none'
                               && r.width > 0 && r.height > 0}; })"""},
            session=s)["result"]["value"]
        page.sections = self.call("Runtime.evaluate", {"returnByValue": True, "expression": """
            [...document.querySelectorAll('section')].map(e => ({id: e.id,
              height: e.getBoundingClientRect().height}))"""}, session=s)["result"]["value"]
        self.call("Runtime.evaluate", {"expression": "window.scrollTo(0, 0)"}, session=s)
        metrics = self.call("Page.getLayoutMetrics", session=s)
        size = metrics.get("cssContentSize") or metrics["contentSize"]
        w, h = int(size["width"]), int(size["height"])
        page.size = (w, h)
        import base64

        shot = self.call("Page.captureScreenshot",
                         {"format": "png", "captureBeyondViewport": True,
                          "clip": {"x": 0, "y": 0, "width": w, "height": h, "scale": 1}},
                         session=s)
        page.screenshot = base64.b64decode(shot["data"])
        # drain what arrived meanwhile, then sort out the console
        self.call("Runtime.evaluate", {"expression": "1"}, session=s)
        for ev in self.events:
            if ev.get("sessionId") != s:
                continue
            m, p = ev.get("method"), ev.get("params", {})
            if m == "Runtime.consoleAPICalled":
                text = " ".join(str(a.get("value", a.get("description", "")))
                                for a in p.get("args", []))
                page.console.append({"source": "console", "level": p.get("type"),
                                     "text": text})
            elif m == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                page.console.append({"source": "exception", "level": "error",
                                     "text": d.get("text", "") + " " + str(
                                         d.get("exception", {}).get("description", ""))})
            elif m == "Log.entryAdded":
                e = p.get("entry", {})
                page.console.append({"source": e.get("source", "log"),
                                     "level": e.get("level"), "text": e.get("text", "")})
        self.events = [ev for ev in self.events if ev.get("sessionId") != s]
        self.call("Target.closeTarget", {"targetId": target})
        return page

    def close(self) -> None:
        try:
            self.call("Browser.close")
        except Exception:  # noqa: BLE001 - it is going anyway
            pass
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
        for fd in (self._w, self._r):
            try:
                os.close(fd)
            except OSError:
                pass
        shutil.rmtree(self.profile, ignore_errors=True)

    def __enter__(self) -> "Browser":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def blankness(png: bytes) -> dict[str, float]:
    """How much of a screenshot is drawn: fraction of pixels not near white, colours used."""
    import io

    import numpy as np
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=np.int16)
    ink = np.any(img < 235, axis=2)
    small = img[::4, ::4].reshape(-1, 3).astype(np.int64)
    colours = len(np.unique(small[:, 0] * 65536 + small[:, 1] * 256 + small[:, 2]))
    return {"ink": float(ink.mean()), "colours": float(colours),
            "height": float(img.shape[0]), "width": float(img.shape[1])}
