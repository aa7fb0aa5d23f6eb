"""End-to-end: the explorer in headless Chromium (Debian package, software WebGL).

One app on the shipped W501D (a three-load background sweep whose middle load is made to
fail), two browser tabs. Through the real page: the scene is built and animates; the load
slider (found by its accessible name) recomputes tab 1's coupled point while tab 2 keeps
its own load, status and scene; the failed sweep load is marked and the sweep completes;
a failed point keeps the scene and reverts the slider; the bearing view hides the machine
and shows both pad rings (pixels of the render at the projected pad centres); a click on a
pad gives its readout; an export downloads in the browser; the screenshot shows the machine.

Correctness only: every wait polls a condition up to a generous deadline, so a loaded
machine makes the test slower, not red. Frame rates, latencies and idle CPU are measured by
``python benchmarks/explorer.py``.
"""

from __future__ import annotations

import json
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
DEADLINE_S = 150.0  # any one condition; seconds unloaded, more when both cores are busy
ACTION_TIMEOUT_MS = int(DEADLINE_S * 1e3)  # playwright clicks, key presses, navigation
SWEEP_POINTS = 3  # -200, -75, +50 kN
FAILING_LOAD_N = -75e3
RENDER_SIZE = (480, 800)  # (height, width) of the renders checked here

# names of the scene nodes the browser holds (viser's test hook, see shared/VISER_NOTES.md)
JS_SCENE_NODES = "() => Object.keys(window.__viserSceneTree?.getState() ?? {})"
JS_VISIBLE = """(names) => { const s = window.__viserSceneTree?.getState() ?? {};
  return names.map(n => s[n]?.effectiveVisibility ?? null); }"""
# the batched pad poses the browser holds for a node (its props as received)
JS_PROPS = """(name) => { const n = window.__viserSceneTree?.getState()[name];
  if (!n) return null; const p = n.message.props;
  const b = (x) => x ? Array.from(new Uint8Array(x.buffer ?? x)).join(",") : "";
  return b(p.batched_positions) + "|" + b(p.batched_wxyzs); }"""
# positions of every bone of every skinned shaft part the browser has applied
JS_BONE_POSITIONS = """() => JSON.stringify(Object.values(
    window.__viserMutable?.skinnedMeshState ?? {}).map(e => e.poses.map(p => p.position)))"""
JS_TEXT = "() => document.body.innerText"


def _wait(pred, what: str, timeout: float = DEADLINE_S) -> None:
    headless.wait_until(pred, what, timeout, poll_s=0.1)


def _animates_in(page) -> bool:
    """True once the browser applies a new pose of the shaft (waits up to the deadline)."""
    first = page.evaluate(JS_BONE_POSITIONS)
    t_end = time.monotonic() + DEADLINE_S
    while time.monotonic() < t_end:
        time.sleep(0.2)
        if page.evaluate(JS_BONE_POSITIONS) != first:
            return True
    return False


def _camera_still(client, quiet_s: float = 1.0) -> bool:
    """True when the camera the page reports has not moved for ``quiet_s``."""

    def pose():
        c = client.camera
        return np.concatenate([c.position, c.look_at, [c.fov, c.image_width, c.image_height]])

    before = pose()
    time.sleep(quiet_s)
    return bool(np.allclose(pose(), before, rtol=0, atol=1e-9))


def _drawn(img: np.ndarray) -> np.ndarray:
    """Pixels of a render that show something (not the empty background)."""
    rgb = img[..., :3].astype(float)
    return (img[..., 3] > 0) & (np.abs(rgb - 255).sum(-1) > 30)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    import explorer.compute as compute
    from explorer.app import ExplorerApp
    from solver.paths import default_model_path
    from solver.status import SolverError, Status

    real = compute.compute_point

    def fails_at_one_load(am, load_n, speed_rad_s, start=None, force_model="reynolds"):
        if am.coupled and abs(load_n - FAILING_LOAD_N) < 1.0:
            raise SolverError("no film equilibrium (made to fail by the test)", Status.NO_ROOT)
        return real(am, load_n, speed_rad_s, start, force_model)

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(compute, "compute_point", fails_at_one_load)
        mp.setattr("explorer.session.RENDER_TIMEOUT_S", DEADLINE_S)
        a = ExplorerApp(
            default_model_path(),
            port=0,
            export_dir=tmp_path_factory.mktemp("export"),
            sweep_points=SWEEP_POINTS,
            campbell_speeds=4,
        )
        yield a
        a.stop()


def test_browser_drives_the_server(app):
    from playwright.sync_api import sync_playwright

    from explorer.scene import CameraPose, project

    with sync_playwright() as pw:
        ctx, page = headless.launch(pw, VIEWPORT)
        ctx.set_default_timeout(ACTION_TIMEOUT_MS)
        ctx.set_default_navigation_timeout(ACTION_TIMEOUT_MS)
        try:
            page.goto(app.url)
            s1 = app.wait_session(timeout=DEADLINE_S)

            # the browser holds the machine: every shaft part, the disks, housings, pads
            want = {f"/rotor/{part.name}" for part in app.geom.shaft}
            want |= {"/rotor/disks", "/rotor/collar"}
            want |= {f"/housings/{h.name}" for h in app.geom.housings}
            want |= {f"/thrust/{s.side}/pads" for s in app.geom.pads}
            assert len(want) > 10
            _wait(lambda: want <= set(page.evaluate(JS_SCENE_NODES)), "the scene in the browser")
            assert s1.wait_idle(DEADLINE_S) and s1.point.coupled and not s1.placeholder
            # the mode-shape animation reaches the browser (the server pushes bone poses)
            assert s1.play
            assert _animates_in(page), "the browser never applied a new shaft pose"
            # paused, the animation clock stops: no frames, no CPU
            s1.set_play(False)
            time.sleep(0.5)
            ticks = app.animator.ticks
            time.sleep(1.0)
            assert app.animator.ticks == ticks

            page2 = ctx.new_page()
            page2.goto(app.url)
            _wait(lambda: len(app.server.get_clients()) >= 2, "the second tab to connect")
            c2 = next(c for c in app.server.get_clients() if c != s1.id)
            s2 = app.wait_session(c2, timeout=DEADLINE_S)
            assert s2 is not s1 and s2.wait_idle(DEADLINE_S)
            s2.set_play(False)
            _wait(lambda: page2.evaluate(JS_PROPS, "/thrust/direct/pads"), "tab 2's pads")
            time.sleep(1.0)
            pads2 = page2.evaluate(JS_PROPS, "/thrust/direct/pads")
            pads1 = page.evaluate(JS_PROPS, "/thrust/direct/pads")

            # load slider of tab 1 through the keyboard, found by its accessible name; the
            # arrow keys move the slider, not the camera (viser's keyboard camera controls
            # turn the view while an arrow key is held, without the explorer's page script)
            _wait(lambda: _camera_still(s1.client), "the camera to settle")
            cam0 = s1.client.camera
            pose0 = np.concatenate([cam0.position, cam0.look_at])
            applied = s1.applied
            slider = page.get_by_role("slider", name="Axial load (kN)", exact=True)
            slider.focus()
            for _ in range(LOAD_STEPS - 1):
                slider.press("ArrowLeft")
            page.keyboard.down("ArrowLeft")  # the last step held for a second, as a user may
            time.sleep(1.0)
            page.keyboard.up("ArrowLeft")
            target = -float(LOAD_STEPS)
            # on a loaded machine the panel may re-render while the keys go in (focus or a
            # key lost): more key presses, each step still from the page to the server
            t_end = time.monotonic() + DEADLINE_S
            while s1.load_kn != target and time.monotonic() < t_end:
                before = s1.load_kn
                time.sleep(2.0)
                if s1.load_kn == before and before != target:
                    slider.focus()
                    slider.press("ArrowLeft" if before > target else "ArrowRight")
            assert s1.load_kn == target, "the slider value never reached the server"
            time.sleep(1.0)  # a camera the keys had turned would be reported by now
            cam1 = s1.client.camera
            moved = np.abs(np.concatenate([cam1.position, cam1.look_at]) - pose0).max()
            assert moved < 1e-9, f"the arrow keys on the slider moved the camera by {moved:.3g} m"
            # the Reynolds point of the target (an intermediate load's Reynolds point and
            # the target's surrogate preview may come first: the tab is then still busy)
            _wait(
                lambda: s1.applied > applied and s1.point.load_n == target * 1e3 and not s1.busy,
                "the recomputed point",
            )
            assert s1.point.coupled and s1.point.status == "ok"
            assert s1.shown.key.force_model == s1.force_model
            assert s1.point.y_m < 73e-6  # pushed toward the direct side (y = 74 µm at 0 kN)
            _wait(lambda: f"Showing {target:.0f} kN" in page.evaluate(JS_TEXT), "tab 1's status")
            _wait(lambda: page.evaluate(JS_PROPS, "/thrust/direct/pads") != pads1, "new pads")
            # tab 2 keeps its own load, status and scene
            time.sleep(1.0)
            assert s2.load_kn == 0.0 and s2.point.load_n == 0.0
            slider2 = page2.get_by_role("slider", name="Axial load (kN)", exact=True)
            assert slider2.get_attribute("aria-valuenow") == "0"
            text2 = page2.evaluate(JS_TEXT)
            assert "Showing 0 kN" in text2 and f"{target:.0f} kN" not in text2
            assert page2.evaluate(JS_PROPS, "/thrust/direct/pads") == pads2
            page2.close()
            _wait(lambda: len(app.server.get_clients()) == 1, "the second tab to disconnect")
            _wait(lambda: s2.closed, "tab 2's session to close")

            # the background sweep marks its failed load and finishes
            _wait(
                lambda: "done" in s1.progress_md and "1 failed (-75 kN)" in s1.progress_md,
                "the sweep to finish with its failed load marked",
            )
            _wait(lambda: "1 failed (-75 kN)" in page.evaluate(JS_TEXT), "the progress line")
            st = app.sweeps.load_sweep(s1.speed_rad_s, s1.force_model)
            np.testing.assert_allclose(st.view.failed_load_n, [FAILING_LOAD_N])
            assert st.view.load_n.size == SWEEP_POINTS - 1
            assert s1.wait_plots(DEADLINE_S)
            assert all(key[0] != "placeholder" for key, _ in s1.figure_specs().values())
            # asking for the failed load: the scene keeps its point, the slider goes back
            s1.set_load_kn(FAILING_LOAD_N / 1e3)
            assert s1.wait_idle(DEADLINE_S)
            assert s1.point.load_n == target * 1e3 and s1.load_kn == target
            assert "-75 kN, 3600 rpm (reynolds) failed (no_root)" in s1.status_md
            _wait(lambda: slider.get_attribute("aria-valuenow") == f"{target:g}", "the revert")
            _wait(lambda: "made to fail by the test" in page.evaluate(JS_TEXT), "the failure")

            # pick mode 4 from the dropdown (its accessible name is its label)
            page.get_by_role("combobox", name="Mode", exact=True).click()
            name = s1.panel.mode.options[3]
            page.get_by_role("option", name=name).click()
            _wait(lambda: s1.selected == 3, "the selected mode")

            # bearing view from its button: the machine hidden, both pad rings in the render
            page.get_by_role("button", name="Thrust bearing view").click()
            _wait(lambda: s1.view == "bearing", "the bearing view")
            hidden = [f"/housings/{h.name}" for h in app.geom.housings] + ["/rotor/disks"]
            shown = ["/thrust/direct/pads", "/thrust/reverse/pads", "/rotor/collar"]
            _wait(
                lambda: (
                    page.evaluate(JS_VISIBLE, hidden + shown)
                    == [False] * len(hidden) + [True] * len(shown)
                ),
                "the bearing view's visibility in the browser",
            )
            time.sleep(2.0)  # the camera move and a few renders
            _wait(lambda: _camera_still(s1.client), "the camera to settle")
            cam = s1.client.camera
            pose = CameraPose(
                np.array(cam.position), np.array(cam.look_at), np.array(cam.up_direction), 0.0
            )
            h, w = RENDER_SIZE
            img = s1.client.get_render(
                height=h, width=w, transport_format="png", timeout=DEADLINE_S
            )
            for side in ("direct", "reverse"):
                px, depth = project(s1.scene.pad_centres_world(side), pose, cam.fov, w, h)
                assert (depth > 0).all()
                inside = (px[:, 0] >= 0) & (px[:, 0] < w) & (px[:, 1] >= 0) & (px[:, 1] < h)
                assert inside.all(), f"{side} pads outside the bearing view"
                ij = np.round(px).astype(int)
                rgb = img[ij[:, 1], ij[:, 0], :3].astype(float)
                coloured = (img[ij[:, 1], ij[:, 0], 3] > 0) & (np.ptp(rgb, axis=1) > 25)
                assert coloured.mean() > 0.7, f"{side} pads not drawn: {coloured.mean():.0%}"

            # a click on a pad gives its readout (the pixel from the camera the page last
            # reported; on a loaded machine that report can lag a frame: click again)
            t_end = time.monotonic() + DEADLINE_S
            while s1.picked != ("direct", 5) and time.monotonic() < t_end:
                cam = s1.client.camera
                pose = CameraPose(np.array(cam.position), np.array(cam.look_at),
                                  np.array(cam.up_direction), 0.0)  # fmt: skip
                px, _ = project(s1.scene.pad_centres_world("direct"), pose, cam.fov,
                                cam.image_width, cam.image_height)  # fmt: skip
                page.mouse.click(float(px[5, 0]), float(px[5, 1]))
                t_click = time.monotonic() + 10.0
                while s1.picked != ("direct", 5) and time.monotonic() < t_click:
                    time.sleep(0.1)
            assert s1.picked == ("direct", 5), f"the clicked pad: {s1.picked}"
            _wait(lambda: "direct pad 6" in page.evaluate(JS_TEXT), "the pad readout")
            assert "min film" in s1.pad_md and "MPa" in s1.pad_md

            # an export downloads in the browser; its notice closes itself
            with page.expect_download(timeout=ACTION_TIMEOUT_MS) as dl:
                page.get_by_role("button", name="Modes (JSON)").click()
            d = dl.value
            assert d.suggested_filename.endswith(f"{target:+.0f}kN-3600rpm-modes.json")
            doc = json.loads(open(d.path(), encoding="utf-8").read())
            assert doc["load_n"] == target * 1e3 and len(doc["modes"]) == 12
            copies = [p for p in app.export_dir.iterdir() if "-modes-" in p.name]
            assert len(copies) == 1 and copies[0].read_bytes() == open(d.path(), "rb").read()
            _wait(lambda: "Downloaded" not in page.evaluate(JS_TEXT), "the notice to close", 30)

            # machine view again; the screenshot shows the machine, not a blank canvas
            page.get_by_role("button", name="Machine view").click()
            _wait(lambda: s1.view == "machine", "the machine view")
            time.sleep(1.0)
            path, img = s1.screenshot(size=RENDER_SIZE)
            assert path.is_file() and path.stat().st_size > 10_000
            drawn = _drawn(img)
            assert drawn.mean() > 0.05, f"only {drawn.mean():.1%} of the view is drawn"
            assert img[..., :3][drawn].astype(float).std() > 20  # shaded, not one flat fill
            assert "mode 4" in s1.caption()
            # the only error is the load made to fail
            assert s1.errors and all("made to fail" in e for e in s1.errors)
        finally:
            ctx.close()
