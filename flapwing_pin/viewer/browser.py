"""Screenshots of viewer pages with headless Chromium (Debian package ``chromium``).

Used by the tests and ``scripts/viewer_screenshot.py`` to check what a person would see: an
exported HTML file (``file://…#t=0.5`` opens it paused at simulated time 0.5 s) or a live
viewer's URL. WebGL runs on Chromium's software renderer, so no GPU or display is needed.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from ..errors import FlapwingError

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
INSTALL_HINT = "install it with: apt-get update && apt-get install -y chromium"


class BrowserError(FlapwingError, RuntimeError):
    """Chromium is missing or did not produce a screenshot."""


def find_chromium() -> str | None:
    """Path of a Chromium executable: ``$FLAPWING_CHROMIUM``, else the first on ``PATH``."""
    override = os.environ.get("FLAPWING_CHROMIUM")
    if override:
        return shutil.which(override)
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def file_url(path, time: float | None = None) -> str:
    """``file://`` URL of an exported HTML file, paused at simulated ``time`` [s] if given."""
    url = Path(path).resolve().as_uri()
    return url if time is None else f"{url}#t={time:.9g}"


def _run_chromium(url: str, extra: list, *, width: int, height: int, budget_ms: int,
                  timeout: float) -> subprocess.CompletedProcess:
    chromium = find_chromium()
    if chromium is None:
        raise BrowserError(f"no Chromium found (looked for {', '.join(CHROMIUM_NAMES)}); "
                           f"{INSTALL_HINT}")
    with tempfile.TemporaryDirectory(prefix="flapwing-chromium-") as profile:
        args = [
            chromium, "--headless", "--no-sandbox", "--disable-gpu",
            "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
            "--disable-background-networking", "--disable-component-update", "--disable-sync",
            "--no-first-run", "--no-default-browser-check", "--hide-scrollbars",
            f"--user-data-dir={profile}", *extra,
            f"--window-size={int(width)},{int(height)}",
            f"--virtual-time-budget={int(budget_ms)}", url,
        ]
        try:
            return subprocess.run(args, capture_output=True, text=True, timeout=timeout,
                                  stdin=subprocess.DEVNULL, check=False)
        except subprocess.TimeoutExpired as err:
            raise BrowserError(f"Chromium took more than {timeout:g} s on {url}") from err


def screenshot(url: str, png, *, width: int = 800, height: int = 600,
               budget_ms: int = 4000, timeout: float = 120.0) -> Path:
    """Load ``url`` in headless Chromium and save what it shows as a PNG; return its path.

    Parameters
    ----------
    url
        A ``file://`` URL (see :func:`file_url`) or a live viewer's ``http://127.0.0.1`` URL.
    png
        Output file; replaced if it exists.
    width, height
        Window size [px].
    budget_ms
        Virtual time the page runs before the capture [ms]: loading the scene and, for an
        animation without ``#t=``, playing it for that long.
    timeout
        Wall-clock limit for Chromium [s].

    Raises
    ------
    BrowserError
        No Chromium found, or it wrote no image.
    """
    png = Path(png).resolve()
    png.parent.mkdir(parents=True, exist_ok=True)
    png.unlink(missing_ok=True)
    done = _run_chromium(url, [f"--screenshot={png}"], width=width, height=height,
                         budget_ms=budget_ms, timeout=timeout)
    if done.returncode != 0 or not png.is_file():
        tail = "\n".join((done.stderr or "").strip().splitlines()[-5:])
        raise BrowserError(f"Chromium wrote no screenshot of {url} (exit code "
                           f"{done.returncode}): {tail}")
    return png


def page_text(url: str, *, budget_ms: int = 4000, timeout: float = 120.0) -> str:
    """The document of ``url`` as headless Chromium has it after ``budget_ms``, as HTML.

    What the page's scripts wrote (the legend's time readout, say) is in it; see
    :func:`screenshot` for the parameters.
    """
    done = _run_chromium(url, ["--dump-dom"], width=800, height=600, budget_ms=budget_ms,
                         timeout=timeout)
    if done.returncode != 0:
        tail = "\n".join((done.stderr or "").strip().splitlines()[-5:])
        raise BrowserError(f"Chromium could not load {url} (exit code {done.returncode}): "
                           f"{tail}")
    return done.stdout
