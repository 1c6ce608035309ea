"""A small Chrome DevTools Protocol client: open a page in headless Chromium, read what it did.

    with HeadlessChromium() as browser:
        page = browser.open(path.as_uri())
        assert page.errors() == []
        images = page.evaluate("[...document.images].map(i => i.naturalWidth)")

Chromium is started with ``--remote-debugging-port=0`` (it picks a free port
and prints ``DevTools listening on ws://...`` on stderr) and a throw-away
profile; the client speaks CDP over that WebSocket with the ``websockets``
package's synchronous client, attaches to one new tab per page (flat
sessions) and enables Runtime, Log and Page there. Every event is kept, so
``errors()`` lists uncaught exceptions (``Runtime.exceptionThrown``), console
errors and assertion failures (``Runtime.consoleAPICalled``) and browser log
errors (``Log.entryAdded``: failed loads, blocked resources).
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import shutil
import subprocess
import tempfile
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from websockets.sync.client import ClientConnection, connect

DEVTOOLS_LINE = re.compile(r"DevTools listening on (ws://\S+)")


class CdpError(RuntimeError):
    """A CDP command failed or timed out: the method, its parameters and the reply."""

    def __init__(self, method: str, params: dict[str, Any], reply: Any) -> None:
        super().__init__(f"{method}({json.dumps(params)[:200]}): {reply}")
        self.method, self.params, self.reply = method, params, reply


@dataclass
class Page:
    """One tab: its CDP session and the events it produced."""

    browser: HeadlessChromium
    session: str
    events: list[dict[str, Any]] = field(default_factory=list)

    def evaluate(self, expression: str, await_promise: bool = False) -> Any:
        """The value of a JavaScript expression in the page; raises CdpError if it throws."""
        reply = self.browser.send("Runtime.evaluate", {"expression": expression,
                                  "returnByValue": True, "awaitPromise": await_promise},
                                  self.session)  # fmt: skip
        if "exceptionDetails" in reply:
            raise CdpError("Runtime.evaluate", {"expression": expression},
                           reply["exceptionDetails"])  # fmt: skip
        return reply["result"].get("value")

    def errors(self) -> list[str]:
        """Uncaught exceptions, console errors and browser log errors, one line each."""
        out = []
        for ev in self.events:
            method, p = ev["method"], ev.get("params", {})
            if method == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                out.append(
                    f"exception: {d.get('text')} {d.get('exception', {}).get('description')}"
                )
            elif method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                args = " ".join(
                    str(a.get("value", a.get("description"))) for a in p.get("args", [])
                )
                out.append(f"console.{p['type']}: {args}")
            elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                entry = p["entry"]
                out.append(
                    f"log ({entry.get('source')}): {entry.get('text')} {entry.get('url', '')}"
                )
        return out


class HeadlessChromium:
    """Debian's ``chromium``, headless, driven over CDP (module doc); a context manager."""

    def __init__(self, executable: str | None = None, timeout_s: float = 60.0) -> None:
        self.executable = executable or shutil.which("chromium") or shutil.which("chromium-browser")
        if self.executable is None:
            raise FileNotFoundError("chromium is missing: run ./bringup_scripts/setup as root")
        self.timeout_s = timeout_s
        self._next_id = 0
        self._pending: list[dict[str, Any]] = []  # events not yet handed to their page
        self.pages: dict[str, Page] = {}
        self.stderr_lines: list[str] = []

    def __enter__(self) -> HeadlessChromium:
        self._profile = tempfile.TemporaryDirectory(prefix="cdp-profile-")
        self.process = subprocess.Popen(
            [self.executable, "--headless", "--remote-debugging-port=0", "--no-sandbox",
             "--disable-gpu", "--no-first-run", "--no-default-browser-check",
             f"--user-data-dir={self._profile.name}", "--window-size=1280,1000", "about:blank"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
            text=True,
            # Its singleton socket directories (org.chromium.Chromium.*) go in the profile,
            # removed with it, not in /tmp where every test run left some behind.
            env={**os.environ, "TMPDIR": self._profile.name},
        )  # fmt: skip
        found = threading.Event()
        url: list[str] = []

        def read_stderr() -> None:
            assert self.process.stderr is not None
            for line in self.process.stderr:
                self.stderr_lines.append(line.rstrip())
                if not url and (m := DEVTOOLS_LINE.search(line)):
                    url.append(m.group(1))
                    found.set()

        threading.Thread(target=read_stderr, daemon=True).start()
        if not found.wait(self.timeout_s):
            self.close()
            raise TimeoutError(f"no 'DevTools listening on' line from chromium in "
                               f"{self.timeout_s} s; stderr: {self.stderr_lines[-10:]}")  # fmt: skip
        self._socket = contextlib.ExitStack()  # connect() wants to be a context manager
        self.ws: ClientConnection = self._socket.enter_context(
            connect(url[0], max_size=None, open_timeout=self.timeout_s)
        )
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the socket, stop the browser we started (its own pid) and drop the profile."""
        socket = getattr(self, "_socket", None)
        if socket is not None:
            socket.close()
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(10)
        self._profile.cleanup()

    def _dispatch(self, message: dict[str, Any]) -> None:
        session = message.get("sessionId")
        if session in self.pages:
            self.pages[session].events.append(message)
        else:
            self._pending.append(message)

    def send(self, method: str, params: dict[str, Any] | None = None,
             session: str | None = None) -> dict[str, Any]:  # fmt: skip
        """Send one command and return its result; events that arrive meanwhile are kept."""
        self._next_id += 1
        ident, params = self._next_id, params or {}
        message: dict[str, Any] = {"id": ident, "method": method, "params": params}
        if session is not None:
            message["sessionId"] = session
        self.ws.send(json.dumps(message))
        deadline = time.monotonic() + self.timeout_s
        while True:
            reply = json.loads(self.ws.recv(timeout=max(deadline - time.monotonic(), 0.01)))
            if reply.get("id") == ident:
                if "error" in reply:
                    raise CdpError(method, params, reply["error"])
                return reply.get("result", {})
            self._dispatch(reply)

    def wait_event(self, page: Page, method: str) -> dict[str, Any]:
        """Block until ``page`` has an event ``method`` (already received ones count)."""
        deadline = time.monotonic() + self.timeout_s
        while not any(ev["method"] == method for ev in page.events):
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError(f"no {method} within {self.timeout_s} s")
            self._dispatch(json.loads(self.ws.recv(timeout=remaining)))
        return next(ev for ev in page.events if ev["method"] == method)

    def open(self, url: str) -> Page:
        """A new tab with Runtime, Log and Page enabled, navigated to ``url`` and loaded."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target, "flatten": True})
        page = Page(self, session["sessionId"])
        self.pages[page.session] = page
        for domain in ("Runtime", "Log", "Page"):
            self.send(f"{domain}.enable", {}, page.session)
        page.events.clear()  # what about:blank did is not the report's
        reply = self.send("Page.navigate", {"url": url}, page.session)
        if reply.get("errorText"):
            raise CdpError("Page.navigate", {"url": url}, reply["errorText"])
        self.wait_event(page, "Page.loadEventFired")
        # every image decoded (a broken data: URI rejects here)
        page.evaluate("Promise.allSettled([...document.images].map(i => i.decode()))", True)
        return page


# What a report test checks, read in the page after it loaded.
PAGE_FACTS = """(() => {
  const box = el => el.getBoundingClientRect();
  const shown = el => { const r = box(el), s = getComputedStyle(el);
    return r.width > 0 && r.height > 0 && s.visibility !== 'hidden' && s.display !== 'none'; };
  return {
    title: document.title,
    images: [...document.images].map(i => ({alt: i.alt, naturalWidth: i.naturalWidth,
      naturalHeight: i.naturalHeight, width: box(i).width, height: box(i).height,
      shown: shown(i)})),
    tables: Object.fromEntries([...document.querySelectorAll('table[id]')].map(
      t => [t.id, {rows: t.querySelectorAll('tr').length - 1, shown: shown(t)}])),
    scripts: document.scripts.length,
    external: [...document.querySelectorAll('[src], link[href]')]
      .map(e => e.getAttribute('src') || e.getAttribute('href'))
      .filter(u => !u.startsWith('data:')),
  };
})()"""


def page_facts(page: Page) -> dict[str, Any]:
    """Title, every image's natural and laid-out size, every table's row count, scripts."""
    return page.evaluate(PAGE_FACTS)
