"""Headless Chromium for the tests that look at a page as a reader would.

Chromium renders the page (its scripts run), then hands back the DOM it built
and a screenshot.  Pages are served from a folder on the loopback address, as a
reader's browser would fetch them, not opened as files.  The tests that use it
skip where no Chromium is installed (``apt-get install chromium``); ``.ci/run``
installs it.
"""

from __future__ import annotations

import contextlib
import functools
import http.server
import shutil
import subprocess
import tempfile
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "chrome")
# the machine's network is closed: Chromium's own background connections only
# slow it down and fill its log
FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
)


def chromium() -> str | None:
    """The path of an installed Chromium, or None."""
    for name in CHROMIUM_NAMES:
        found = shutil.which(name)
        if found:
            return found
    return None


needs_chromium = pytest.mark.skipif(chromium() is None, reason="no Chromium installed")


@contextlib.contextmanager
def served(folder: str | Path) -> Iterator[str]:
    """Serve ``folder`` over HTTP on 127.0.0.1; yields the base URL."""
    handler = functools.partial(_QuietHandler, directory=str(folder))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        yield f"http://127.0.0.1:{server.server_address[1]}/"
    finally:
        server.shutdown()
        server.server_close()


class _QuietHandler(http.server.SimpleHTTPRequestHandler):
    def log_message(self, format, *args):  # the test's output is for the test
        pass


def render(url: str, screenshot: str | Path, width: int = 1280, height: int = 2000) -> str:
    """The DOM of ``url`` after Chromium has rendered it; its screenshot to ``screenshot``.

    Two Chromium runs (one for the DOM, one for the picture): the headless
    shell takes one of ``--dump-dom`` and ``--screenshot`` per run.
    """
    binary = chromium()
    if binary is None:
        raise RuntimeError("no Chromium installed (apt-get install chromium)")
    common = [binary, *FLAGS, f"--window-size={width},{height}", "--virtual-time-budget=5000"]
    with tempfile.TemporaryDirectory() as profile:
        dom = subprocess.run(
            [*common, f"--user-data-dir={profile}", "--dump-dom", url],
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        ).stdout
    with tempfile.TemporaryDirectory() as profile:
        subprocess.run(
            [*common, f"--user-data-dir={profile}", f"--screenshot={screenshot}", url],
            capture_output=True,
            timeout=120,
            check=True,
        )
    return dom
