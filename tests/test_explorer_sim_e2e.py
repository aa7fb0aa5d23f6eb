"""End-to-end: a simulation through the explorer's page in headless Chromium.

One app on the shipped W501D (no background sweeps: the run has the two cores), two tabs.
Tab 1 is set to −100 kN on the server; then, through the real page, it picks the linear
force model, sets a 0.3 s run with an axial sine of 20 kN at 25 Hz and the model's
unbalances, clicks Simulate and sees the progress
in simulated time; the run ends ok; the browser's scene holds the orbit trails at BRG1–BRG4
and the collar and they move; the labelled spectrum of y_collar names its 25 Hz peak
"axial" in the page; the record downloads and parses as an ``ssv-time-history`` file equal
to the run's record; a second tab has its own settings, no run and no trails.

Correctness only: every wait polls a condition up to a generous deadline, so a loaded
machine makes the test slower, not red. "1 s simulated → first playback frame" is measured
by ``python benchmarks/explorer.py``.
"""

from __future__ import annotations

import re
import shutil
import time

import numpy as np
import pytest

from explorer import headless

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(
        not headless.available(),
        reason=f"needs {headless.CHROMIUM} (apt-get install chromium) and the playwright package",
    ),
]

VIEWPORT = {"width": 1100, "height": 800}
DEADLINE_S = 240.0  # any one condition; seconds unloaded, more when both cores are busy
ACTION_TIMEOUT_MS = int(DEADLINE_S * 1e3)
DURATION_S = 0.3
LOAD_KN = -100.0  # toward the direct pads
SINE_KN, SINE_HZ = 20.0, 25.0
ORBITS = ("BRG1", "BRG2", "BRG3", "BRG4", "collar")
PROGRESS_PAUSE_S = 0.05  # per progress report of the run (every 200 steps: 15 of them)

JS_SCENE_NODES = "() => Object.keys(window.__viserSceneTree?.getState() ?? {})"
# the points the browser holds for a line-segments node (its props as received)
JS_POINTS = """(name) => { const n = window.__viserSceneTree?.getState()[name];
  if (!n) return null; const p = n.message.props.points;
  return p ? Array.from(new Uint8Array(p.buffer ?? p)).join(",") : null; }"""
JS_TEXT = "() => document.body.innerText"
# texts of every plotly annotation in the page (peak labels of a spectrum)
JS_PLOTLY_ANNOTATIONS = """() => Array.from(document.querySelectorAll(
  '.js-plotly-plot .annotation-text')).map(e => e.textContent)"""
JS_PROGRESS = """() => Array.from(document.querySelectorAll('[role=progressbar]'))
  .map(e => Number(e.getAttribute('aria-valuenow')))"""


def _wait(pred, what: str, timeout: float = DEADLINE_S) -> None:
    headless.wait_until(pred, what, timeout, poll_s=0.1)


@pytest.fixture(scope="module")
def app(tmp_path_factory):
    from explorer.app import ExplorerApp
    from solver.paths import default_model_path

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("explorer.run_panels.RENDER_TIMEOUT_S", DEADLINE_S)
        a = ExplorerApp(
            default_model_path(), port=0, export_dir=tmp_path_factory.mktemp("export"),
            sweep_points=0, campbell_speeds=0,
        )  # fmt: skip
        yield a
        a.stop()


def _paced(simulate, pause_s: float = PROGRESS_PAUSE_S):
    """``simulate`` whose progress reports each wait ``pause_s``: a 0.3 s linear run can
    finish between two polls of the page (seen once, in a fresh-clone CI run),
    so the run is held long enough for its progress to be seen; the numbers are the
    same."""

    def run(*args, progress=None, **kwargs):
        def paced(t_s):
            progress(t_s)
            time.sleep(pause_s)

        return simulate(*args, progress=None if progress is None else paced, **kwargs)

    return run


def test_simulation_through_the_page(app, tmp_path, monkeypatch):
    from playwright.sync_api import sync_playwright

    import solver.transient

    monkeypatch.setattr(solver.transient, "simulate", _paced(solver.transient.simulate))

    from solver.signals import read_time_history
    from solver.status import Status

    with sync_playwright() as pw:
        ctx, page = headless.launch(pw, VIEWPORT)
        ctx.set_default_timeout(ACTION_TIMEOUT_MS)
        ctx.set_default_navigation_timeout(ACTION_TIMEOUT_MS)
        try:
            page.goto(app.url)
            s1 = app.wait_session(timeout=DEADLINE_S)
            _wait(lambda: s1.sim is not None and s1.point.coupled, "tab 1's coupled point")
            sim = s1.sim
            # the operating point (the load slider itself is driven by tests/test_explorer_e2e.py)
            s1.set_load_kn(LOAD_KN)
            assert s1.wait_idle(DEADLINE_S) and s1.point.load_n == LOAD_KN * 1e3

            # the force model from its dropdown, the run's settings in their number boxes; first
            # the Reynolds time estimate (measured in the plot worker): it rewrites the
            # dropdown's options, which closes the list if it is open
            _wait(
                lambda: "measured here" in page.evaluate("() => document.body.textContent"),
                "the Reynolds estimate in the page",
            )
            page.get_by_role("combobox", name="Simulation force model", exact=True).click()
            page.get_by_role("option", name="Linear", exact=True).click()
            _wait(lambda: sim.settings.force_model == "linear", "the force model on the server")
            headless.fill(page, "Duration (s)", f"{DURATION_S:g}")
            headless.fill(page, "Axial sine amplitude (kN)", f"{SINE_KN:g}")
            headless.fill(page, "Axial sine frequency (Hz)", f"{SINE_HZ:g}")
            headless.fill(page, "Excitations start (s)", "0.02")
            _wait(
                lambda: (
                    (sim.settings.duration_s, sim.settings.axial_sine_n, sim.settings.start_s)
                    == (DURATION_S, SINE_KN * 1e3, 0.02)
                ),
                "the settings on the server",
            )

            # Simulate: the page shows the progress in simulated time, then the outcome
            page.get_by_role("button", name="Simulate", exact=True).click()
            partial = []  # simulated times the page showed while running (status line, bar)
            t_end = time.monotonic() + DEADLINE_S
            while time.monotonic() < t_end:
                text = page.evaluate(JS_TEXT)
                m = re.search(r"run 1: running, ([0-9.]+) of ([0-9.]+) s simulated", text)
                if m and 0 < float(m[1]) < float(m[2]):
                    partial.append(float(m[1]))
                partial += [v / 100 * DURATION_S for v in page.evaluate(JS_PROGRESS) if 0 < v < 100]
                if "run 1: ok" in text:
                    break
                time.sleep(0.05)
            assert "run 1: ok" in page.evaluate(JS_TEXT), page.evaluate(JS_TEXT)
            assert partial, "the page never showed a partial simulated time"
            run = sim.simulator.current
            assert run.result.status is Status.OK
            assert run.record.metadata["static_load_n"] == LOAD_KN * 1e3
            assert abs(run.record.time_s[-1] - DURATION_S) < 1e-9

            # the orbit trails are in the browser's scene and move with the playback
            names = [f"/simulation/orbits/{o}" for o in ORBITS]
            _wait(lambda: set(names) <= set(page.evaluate(JS_SCENE_NODES)), "the orbit trails")
            assert sim.owns_scene and sim.playing
            first = [page.evaluate(JS_POINTS, n) for n in names]
            _wait(
                lambda: all(
                    page.evaluate(JS_POINTS, n) != f for n, f in zip(names, first, strict=True)
                ),
                "the trails to move",
            )
            assert sim.frames > 0 and not sim.errors

            # the labelled spectrum: the 25 Hz axial peak named "axial" on the server and page
            _wait(lambda: "spectrum" in sim.specs, "the run's plots")
            spec = sim.specs["spectrum"]
            peaks = spec.trace("peaks")
            at_sine = [t for x, t in zip(peaks.x, peaks.text, strict=True) if abs(x - SINE_HZ) < 1]
            assert at_sine and at_sine[0].startswith("axial"), list(
                zip(peaks.x, peaks.text, strict=True)
            )
            page.get_by_role("tab", name="Spectrum", exact=True).click()
            _wait(
                lambda: "axial" in page.evaluate(JS_PLOTLY_ANNOTATIONS),
                "the spectrum's peak labels in the page",
            )

            # the record downloads and parses as an ssv-time-history file
            with page.expect_download(timeout=ACTION_TIMEOUT_MS) as dl:
                page.get_by_role("button", name="Record (npz)", exact=True).click()
            d = dl.value
            assert d.suggested_filename.endswith(".npz")
            path = tmp_path / d.suggested_filename
            shutil.copy(d.path(), path)
            rec = read_time_history(path)
            assert rec.channel_names == run.record.channel_names
            np.testing.assert_array_equal(rec.channel("y_collar"), run.record.channel("y_collar"))
            assert rec.metadata["force_model"] == "linear"
            assert rec.excitation_hz["axial"] == SINE_HZ

            # a second tab keeps its own state: default settings, no run, no trails
            page2 = ctx.new_page()
            page2.goto(app.url)
            _wait(lambda: len(app.server.get_clients()) >= 2, "the second tab to connect")
            c2 = next(c for c in app.server.get_clients() if c != s1.id)
            s2 = app.wait_session(c2, timeout=DEADLINE_S)
            _wait(lambda: s2.sim is not None, "tab 2's simulation panel")
            _wait(lambda: "No run yet." in page2.evaluate(JS_TEXT), "tab 2's own status")
            assert s2.sim.simulator.current is None and not s2.sim.owns_scene
            assert s2.sim.settings.force_model != "linear"
            assert s2.sim.settings.duration_s != DURATION_S
            time.sleep(1.0)
            assert not any(n.startswith("/simulation") for n in page2.evaluate(JS_SCENE_NODES))
            assert "run 1: ok" not in page2.evaluate(JS_TEXT)
            # tab 1 still plays its run
            assert sim.owns_scene and sim.simulator.current is run
            page2.close()
        finally:
            ctx.close()
