"""A page in a real headless Chromium: its DOM after the scripts ran, its console, a screenshot.

The browser is Debian's ``chromium`` (``HMAPSEARCH_CHROMIUM`` names another binary), run as
a subprocess from the command line (``--dump-dom``, ``--screenshot``): no driver package, no
network (``--disable-background-networking`` and friends), a fresh profile folder each time.
The page's console reaches Chromium's log on standard error (``--enable-logging=stderr``),
from which :func:`console_messages` picks the page's messages.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

from hmapsearch.errors import HmapsearchError

#: Seconds a page may take to load, run and be dumped.
TIMEOUT_S = 120
FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--disable-default-apps", "--disable-extensions", "--mute-audio",
         "--enable-logging=stderr", "--v=0", "--virtual-time-budget=3000")


def chromium() -> str | None:
    """The Chromium binary: ``HMAPSEARCH_CHROMIUM``, else ``chromium`` on the PATH."""
    return os.environ.get("HMAPSEARCH_CHROMIUM") or shutil.which("chromium") or shutil.which(
        "chromium-browser")


@dataclass(frozen=True)
class Loaded:
    """A page as Chromium left it: the serialised DOM and the browser's log."""

    dom: str
    log: str


def _run(args: list[str]) -> subprocess.CompletedProcess:
    exe = chromium()
    if exe is None:
        raise HmapsearchError("no Chromium found: install Debian's chromium package "
                              "(apt-get install chromium) or set HMAPSEARCH_CHROMIUM")
    with tempfile.TemporaryDirectory() as profile:
        try:
            return subprocess.run([exe, *FLAGS, f"--user-data-dir={profile}", *args],
                                  capture_output=True, text=True, timeout=TIMEOUT_S,
                                  check=False)
        except subprocess.TimeoutExpired:
            raise HmapsearchError(f"Chromium did not finish within {TIMEOUT_S} s") from None


def load(page: Path) -> Loaded:
    """Load ``page`` from disk and return its DOM after the scripts ran."""
    r = _run(["--dump-dom", Path(page).resolve().as_uri()])
    if r.returncode != 0 or "<html" not in r.stdout:
        raise HmapsearchError(f"Chromium failed on {page} (exit {r.returncode}): "
                              f"{r.stderr.strip().splitlines()[-1:]}")
    return Loaded(dom=r.stdout, log=r.stderr)


_CONSOLE = re.compile(r":[A-Z]+:CONSOLE[^\]]*\] \"(.*)\", source: (.*)")


def console_messages(log: str) -> list[str]:
    """Every message the page wrote to its console, uncaught exceptions included (Chromium's
    log gives them all one level, so a page that logs nothing when it works is checked for
    none at all)."""
    return [m.group(1) for m in map(_CONSOLE.search, log.splitlines()) if m]


def screenshot(page: Path, png: Path, size: tuple[int, int] = (1500, 1250)) -> Path:
    """A screenshot of ``page`` (``size`` pixels) written to ``png``."""
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    r = _run([f"--screenshot={png}", f"--window-size={size[0]},{size[1]}",
              "--hide-scrollbars", Path(page).resolve().as_uri()])
    if r.returncode != 0 or not png.is_file():
        raise HmapsearchError(f"Chromium could not take a screenshot of {page} (exit "
                              f"{r.returncode})")
    return png
