"""End-to-end: the explorer in headless Chromium (Debian package, software WebGL).

Opens the page in two tabs, checks that the browser built the machine's scene and receives
the animation, moves the axial-load slider and picks a mode through the real UI, checks
that the server followed (recomputed the coupled point at the new load, selected the mode,
both tabs see it), and renders a screenshot that shows the machine.

Correctness only: every wait polls a condition up to a generous deadline, so a loaded
machine makes the test slower, not red. Frame rates and latencies are measured by
``python benchmarks/explorer.py``.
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
DEADLINE_S = 120.0  # any one condition; seconds unloaded, more when both cores are busy
ACTION_TIMEOUT_MS = int(DEADLINE_S * 1e3)  # playwright clicks, key presses, navigation

# names of the scene nodes the browser holds (viser's test hook, see shared/VISER_NOTES.md)
JS_SCENE_NODES = "() => Object.keys(window.__viserSceneTree?.getState() ?? {})"
# positions of every bone of every skinned shaft part the browser has applied
JS_BONE_POSITIONS = """() => JSON.stringify(Object.values(
    window.__viserMutable?.skinnedMeshState ?? {}).map(e => e.poses.map(p => p.position)))"""


def _wait(pred, what: str, timeout: float = DEADLINE_S) -> None:
    t_end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > t_end:
            raise AssertionError(f"timed out after {timeout:g} s waiting for {what}")
        time.sleep(0.1)


def _animates_in(page) -> bool:
    """True once the browser applies a new pose of the shaft (waits up to the deadline)."""
    first = page.evaluate(JS_BONE_POSITIONS)
    t_end = time.monotonic() + DEADLINE_S
    while time.monotonic() < t_end:
        time.sleep(0.2)
        if page.evaluate(JS_BONE_POSITIONS) != first:
            return True
    return False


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


def test_browser_drives_the_server(app, monkeypatch):
    from playwright.sync_api import sync_playwright

    # the first render of a software-WebGL canvas takes seconds unloaded, more when busy
    monkeypatch.setattr("explorer.app.RENDER_TIMEOUT_S", DEADLINE_S)
    with sync_playwright() as pw:
        ctx, page = headless.launch(pw, VIEWPORT)
        ctx.set_default_timeout(ACTION_TIMEOUT_MS)
        ctx.set_default_navigation_timeout(ACTION_TIMEOUT_MS)
        try:
            page.goto(app.url)
            _wait(lambda: len(app.server.get_clients()) >= 1, "the first tab to connect")

            # the browser holds the machine: every shaft part, the disks, housings, pads
            want = {f"/rotor/{part.name}" for part in app.geom.shaft}
            want |= {"/rotor/disks"} if app.geom.disks else set()
            want |= {f"/housings/{h.name}" for h in app.geom.housings}
            want |= {f"/thrust/pads_{s.side}" for s in app.geom.pads}
            assert len(want) > 10
            _wait(lambda: want <= set(page.evaluate(JS_SCENE_NODES)), "the scene in the browser")
            assert app.wait_idle(DEADLINE_S) and app.point.coupled
            # the mode-shape animation reaches the browser (the server pushes bone poses)
            assert app.play.value
            assert _animates_in(page), "the browser never applied a new shaft pose"

            # software WebGL in two tabs cannot keep up with the animation *and* the clicks:
            # pause it (server side) while driving the controls, resume it below
            app.play.value = False
            page2 = ctx.new_page()
            page2.goto(app.url)
            _wait(lambda: len(app.server.get_clients()) >= 2, "the second tab to connect")

            # load slider through the keyboard, as a user would
            applied = app.applied
            slider = page.get_by_role("slider").first
            slider.focus()
            for _ in range(LOAD_STEPS):
                slider.press("ArrowLeft")
            target = -float(LOAD_STEPS)
            _wait(lambda: app.load_slider.value == target, "the slider value to reach the server")
            _wait(
                lambda: app.applied > applied and app.point.load_n == target * 1e3,
                "the recomputed point",
            )
            assert app.point.coupled and app.point.status == "ok"
            assert app.point.y_m < 73e-6  # pushed toward the direct side (y = 74 µm at 0 kN)
            assert not app.errors
            # the second tab shows the new load
            slider2 = page2.get_by_role("slider").first
            _wait(
                lambda: slider2.get_attribute("aria-valuenow") == f"{target:g}",
                "the second tab to follow",
            )
            page2.close()
            _wait(lambda: len(app.server.get_clients()) == 1, "the second tab to disconnect")

            # pick mode 4 from the dropdown
            page.get_by_role("combobox").first.click()
            name = app.mode_dropdown.options[3]
            page.get_by_role("option", name=name).click()
            _wait(lambda: app.selected == 3, "the selected mode")
            # the selected mode animates again once resumed
            app.play.value = True
            assert _animates_in(page), "the browser never applied a pose of the new mode"
            app.play.value = False

            # screenshot of the 3D view: the machine, not a blank canvas
            client = next(iter(app.server.get_clients().values()))
            path, img = app.screenshot(client, size=(480, 800))
            assert path.is_file() and path.stat().st_size > 10_000
            rgb = img[..., :3].astype(float)
            drawn = (img[..., 3] > 0) & (np.abs(rgb - 255).sum(-1) > 30)
            assert drawn.mean() > 0.05, f"only {drawn.mean():.1%} of the view is drawn"
            assert rgb[drawn].std() > 20  # shaded colours, not one flat fill
            assert not app.errors
        finally:
            ctx.close()
