"""Headless Chromium for screenshots and browser tests: Debian's /usr/bin/chromium driven by
playwright (never a downloaded browser), with the flags that render WebGL on SwiftShader and
keep it off the network."""

from __future__ import annotations

import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path

from ckanio.utils.errors import CkanioError

CHROMIUM_ARGS = ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-gpu",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync",
                 "--no-first-run", "--disable-quic"]


def chromium_path() -> str:
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    raise CkanioError("chromium not found: install Debian's package (`apt-get install chromium`)")


@contextmanager
def browser_page(width: int = 1600, height: int = 1000):
    """A playwright page in headless system Chromium with a fresh profile."""
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise CkanioError("playwright is not installed (`pip install playwright`; no browser download is needed)") from None
    profile = tempfile.mkdtemp(prefix="ckanio-chromium-")
    try:
        with sync_playwright() as p:
            ctx = p.chromium.launch_persistent_context(profile, executable_path=chromium_path(), headless=True,
                                                       args=CHROMIUM_ARGS, viewport={"width": width, "height": height})
            try:
                yield ctx.pages[0] if ctx.pages else ctx.new_page()
            finally:
                ctx.close()
    finally:
        shutil.rmtree(profile, ignore_errors=True)


def screenshot(url: str, out: Path, wait_s: float = 45.0, width: int = 1600, height: int = 1000) -> Path:
    """Load ``url``, wait ``wait_s`` seconds (the Rerun viewer needs ~40 s on SwiftShader), save a PNG."""
    with browser_page(width, height) as page:
        page.goto(url, wait_until="load", timeout=60_000)
        page.wait_for_timeout(wait_s * 1000)
        page.screenshot(path=str(out))
    return Path(out)
