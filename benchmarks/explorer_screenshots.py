"""Screenshots of the explorer in headless Chromium (docs/explorer.md, "Screenshots").

    python benchmarks/explorer_screenshots.py [--out docs/figures] [--width 1600 --height 1000]

Starts the explorer on the shipped W501D (no start-up sweeps), and through the page:
the thrust bearing view at −200 kN (``explorer_bearing_m200.png``); a 1 s similarity
simulation with a 20 kN, 25 Hz axial sine and the unbalances, its orbit trails in the
machine view (``explorer_simulation_orbits.png``) and its labelled spectrum of y_collar
(``explorer_simulation_spectrum.png``). Software WebGL (SwiftShader), 1600 × 1000.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the package, not benchmarks/explorer.py beside this script

from explorer import headless  # noqa: E402

DEADLINE_S = 300.0


def _wait(pred, what: str, timeout: float = DEADLINE_S) -> None:
    headless.wait_until(pred, what, timeout, poll_s=0.2)


def _dismiss_webgl_notice(page) -> None:
    """Close viser's "Software WebGL rendering detected" notice (true here, noise in a figure)."""
    notice = page.locator(".mantine-Notification-root", has_text="Software WebGL")
    try:
        notice.first.wait_for(timeout=10_000)
    except Exception:  # not shown (a GPU, or another viser): nothing to close
        return
    notice.first.locator("button").first.click()
    notice.first.wait_for(state="detached", timeout=10_000)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "figures")
    ap.add_argument("--width", type=int, default=1600)
    ap.add_argument("--height", type=int, default=1000)
    args = ap.parse_args(argv)
    from playwright.sync_api import sync_playwright

    from explorer.app import ExplorerApp
    from solver.paths import default_model_path

    args.out.mkdir(parents=True, exist_ok=True)
    app = ExplorerApp(default_model_path(), port=0, export_dir=args.out / "explorer-export",
                      sweep_points=0, campbell_speeds=0)  # fmt: skip
    try:
        with sync_playwright() as pw:
            ctx, page = headless.launch(pw, {"width": args.width, "height": args.height})
            ctx.set_default_timeout(DEADLINE_S * 1e3)
            page.goto(app.url)
            s = app.wait_session(timeout=DEADLINE_S)
            _wait(lambda: s.sim is not None and s.point.coupled, "the coupled point")
            _dismiss_webgl_notice(page)
            s.set_load_kn(-200.0)
            s.wait_idle(DEADLINE_S)
            page.get_by_role("button", name="Thrust bearing view", exact=True).click()
            time.sleep(8.0)  # the camera move and the pads' pressure fields
            page.screenshot(path=args.out / "explorer_bearing_m200.png")
            _wait(
                lambda: "measured here" in page.evaluate("() => document.body.textContent"),
                "the Reynolds estimate",
            )
            page.get_by_role("combobox", name="Simulation force model", exact=True).click()
            page.get_by_role("option", name="Similarity", exact=True).click()
            headless.fill(page, "Duration (s)", "1")
            headless.fill(page, "Axial sine amplitude (kN)", "20")
            headless.fill(page, "Axial sine frequency (Hz)", "25")
            page.get_by_role("button", name="Machine view", exact=True).click()
            page.get_by_role("button", name="Simulate", exact=True).click()
            _wait(lambda: "run 1: ok" in page.evaluate("() => document.body.innerText"), "the run")
            time.sleep(6.0)  # a few playback frames: the trails
            page.screenshot(path=args.out / "explorer_simulation_orbits.png")
            page.get_by_role("tab", name="Spectrum", exact=True).click()
            time.sleep(4.0)
            page.screenshot(path=args.out / "explorer_simulation_spectrum.png")
            ctx.close()
    finally:
        app.stop()
    print(f"wrote the screenshots into {args.out}")


if __name__ == "__main__":
    main()
