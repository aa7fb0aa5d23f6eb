"""Headless Chromium for the explorer's end-to-end test and benchmark (Debian package).

Software WebGL (SwiftShader) flags as measured in ``shared/VISER_NOTES.md``; the browser
is the system one at ``CHROMIUM`` (never a downloaded build). ``software_compositing``
(``--disable-gpu-compositing``, what ``benchmarks/explorer.py`` measures): the page is
composited in software, as Chromium does on a machine without a usable GPU; against
compositing through SwiftShader (the default here, what the end-to-end tests use) the page
loads 1–4 s sooner and draws ~35 % more frames for ~25 % less CPU each, but each drawn
frame holds the page's main thread longer, and a click on a pad in the bearing view was
not picked in 3 of 8 end-to-end runs with it (0 of 3 without; docs/explorer.md, "Browser
side: where a load change and a frame spend their time").
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = (
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--no-sandbox",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
)
VIEWPORT = {"width": 1280, "height": 800}


def available() -> bool:
    """True when both the Debian chromium and the playwright package are present."""
    try:
        import playwright.sync_api  # noqa: F401
    except ImportError:
        return False
    return CHROMIUM.exists()


SOFTWARE_COMPOSITING = "--disable-gpu-compositing"


def launch(pw, viewport: dict | None = None, software_compositing: bool = False):
    """A persistent headless Chromium context with a fresh profile; returns (context, page).
    ``software_compositing``: composite the page in software (module docstring)."""
    profile = tempfile.mkdtemp(prefix="ssv-chromium-")
    ctx = pw.chromium.launch_persistent_context(
        profile,
        executable_path=str(CHROMIUM),
        headless=True,
        args=list(FLAGS) + ([SOFTWARE_COMPOSITING] if software_compositing else []),
        viewport=viewport or VIEWPORT,
    )
    page = ctx.pages[0] if ctx.pages else ctx.new_page()
    return ctx, page


def wait_until(pred, what: str, timeout: float, poll_s: float = 0.1) -> None:
    """Poll ``pred()`` every ``poll_s`` until it is true; :class:`TimeoutError` naming
    ``what`` after ``timeout`` seconds (generous limits: the tests run on busy machines)."""
    t_end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > t_end:
            raise TimeoutError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(poll_s)


def fill(page, label: str, value: str) -> None:
    """Type ``value`` into the page's input labelled ``label`` and press Enter."""
    box = page.get_by_label(label, exact=True)
    box.fill(value)
    box.press("Enter")
