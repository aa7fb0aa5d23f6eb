"""End-to-end: the explorer in headless Chromium (Debian package, software WebGL).

Opens the page in two tabs, moves the axial-load slider and picks a mode through the real
UI, checks that the server followed (recomputed the coupled point at the new load, selected
the mode, both tabs see it), and renders a screenshot that shows the machine.
"""

from __future__ import annotations

import time

import numpy as np
import pytest

from explorer import headless

pytestmark = pytest.mark.skipif(
    not headless.available(),
    reason=f"needs {headless.CHROMIUM} (apt-get install chromium) and the playwright package",
)

LOAD_STEPS = 15  # ArrowLeft presses on the 1 kN-step load slider
VIEWPORT = {"width": 960, "height": 600}  # software WebGL: a small canvas keeps the test fast


def _wait(pred, timeout: float, what: str) -> None:
    t_end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > t_end:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.05)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from explorer.app import ExplorerApp
    from solver.paths import default_model_path

    a = ExplorerApp(
        default_model_path(),
        port=0,
        export_dir=tmp_path_factory.mktemp("export"),
        sweep_points=3,
        campbell_speeds=4,
    )
    yield a
    a.stop()


def test_browser_drives_the_server(app):
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        ctx, page = headless.launch(pw, VIEWPORT)
        try:
            page.goto(app.url)
            _wait(lambda: len(app.server.get_clients()) >= 1, 30, "the first tab to connect")
            assert app.wait_idle(60) and app.point.coupled
            page2 = ctx.new_page()
            page2.goto(app.url)
            _wait(lambda: len(app.server.get_clients()) >= 2, 30, "the second tab to connect")
            # software WebGL in two tabs cannot keep up with the animation *and* the clicks:
            # pause it (server side) while driving the controls, resume it below
            app.play.value = False

            # load slider through the keyboard, as a user would
            applied = app.applied
            slider = page.get_by_role("slider").first
            slider.focus()
            for _ in range(LOAD_STEPS):
                slider.press("ArrowLeft")
            target = -float(LOAD_STEPS)
            _wait(
                lambda: app.load_slider.value == target, 10, "the slider value to reach the server"
            )
            _wait(
                lambda: app.applied > applied and app.point.load_n == target * 1e3,
                40,
                "the recomputed point",
            )
            assert app.point.coupled and app.point.status == "ok"
            assert app.point.y_m < 73e-6  # pushed toward the direct side (y = 74 µm at 0 kN)
            assert not app.errors
            # the second tab shows the new load
            _wait(
                lambda: (
                    page2.get_by_role("slider").first.get_attribute("aria-valuenow")
                    == f"{target:g}"
                ),
                10,
                "the second tab to follow",
            )
            page2.close()

            # pick mode 4 from the dropdown
            page.get_by_role("combobox").first.click()
            want = app.mode_dropdown.options[3]
            page.get_by_role("option", name=want).click()
            _wait(lambda: app.selected == 3, 10, "the selected mode")
            app.play.value = True
            frames = app.frames
            time.sleep(2.0)
            assert app.frames - frames >= 50  # >= 25 frames/s pushed with a client attached
            app.play.value = False

            # screenshot of the 3D view: the machine, not a blank canvas
            time.sleep(1.0)
            client = next(iter(app.server.get_clients().values()))
            path, img = app.screenshot(client, size=(480, 800))
            assert path.is_file() and path.stat().st_size > 10_000
            rgb = img[..., :3].astype(float)
            drawn = (img[..., 3] > 0) & (np.abs(rgb - 255).sum(-1) > 30)
            assert drawn.mean() > 0.05, f"only {drawn.mean():.1%} of the view is drawn"
            assert rgb[drawn].std() > 20  # shaded colours, not one flat fill
        finally:
            ctx.close()
