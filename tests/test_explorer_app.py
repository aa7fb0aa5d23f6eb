"""The explorer app without a browser: launch, robustness, exports, README commands."""

from __future__ import annotations

import io
import json
import math
import os
import re
import signal
import subprocess
import sys
import threading
import time
import urllib.request
import zipfile
from unittest.mock import MagicMock

import numpy as np
import pytest

from solver.cli.main import main
from solver.paths import ASSETS, REPO_ROOT

TWO_DISK = ASSETS / "examples" / "two_disk"


@pytest.fixture()
def small_app(tmp_path):
    from explorer.app import ExplorerApp

    a = ExplorerApp(TWO_DISK, port=0, export_dir=tmp_path, campbell_speeds=5)
    yield a
    a.stop()


def _wait(pred, timeout: float = 60.0) -> bool:
    t_end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > t_end:
            return False
        time.sleep(0.02)
    return True


def test_failed_computation_is_reported_and_the_app_stays_usable(small_app, monkeypatch):
    import explorer.compute as compute

    s = small_app.open_session()
    assert s.point is not None and not s.point.coupled and not s.busy
    real = compute.compute_point

    def broken(*args, **kwargs):
        raise RuntimeError("solver exploded on purpose")

    monkeypatch.setattr(compute, "compute_point", broken)
    applied, shown = s.applied, s.point.speed_rad_s
    s.set_speed_rpm(2000.0)
    assert "computing 2000 rpm" in s.status_md  # busy at once, before any computation
    assert s.wait_idle(20)
    assert s.applied == applied and any("exploded on purpose" in e for e in s.errors)
    # the tab says what failed, keeps the point it shows, and its inputs show that point
    assert "2000 rpm failed (RuntimeError)" in s.status_md and "exploded on purpose" in s.status_md
    assert s.point.speed_rad_s == shown and s.speed_rpm == pytest.approx(shown * 60 / (2 * math.pi))
    monkeypatch.setattr(compute, "compute_point", real)
    s.set_speed_rpm(2500.0)
    assert s.wait_idle(20)
    assert s.applied == applied + 1 and "failed" not in s.status_md
    assert s.point.speed_rad_s == pytest.approx(2500 * 2 * math.pi / 60)


def test_tabs_keep_their_own_state_and_share_the_cache(small_app):
    a, b = small_app.open_session(), small_app.open_session()
    a.set_speed_rpm(2000.0)
    a.select_mode(3)
    assert a.wait_idle(20)
    assert a.point.speed_rad_s == pytest.approx(2000 * 2 * math.pi / 60) and a.selected == 3
    assert b.point.speed_rad_s == pytest.approx(3000 * 2 * math.pi / 60) and b.selected == 0
    computed = small_app.cache.computed
    b.set_speed_rpm(2000.0)  # the same point: from the cache, at once
    assert b.wait_idle(20) and small_app.cache.computed == computed
    assert b.point is a.point or b.shown is a.shown


def test_mode_selection_and_exports(small_app, tmp_path):
    from explorer import export

    s = small_app.open_session()
    s.select_mode(2)
    assert s.selected == 2
    p0, _ = s.pose(0.0)
    p1, _ = s.pose(1.5)
    assert abs(p1 - p0).max() > 1e-3  # the selected mode animates
    # the amplitude is physical: 20 µm peak (no collar in this model), drawn ×1000
    assert s.motion.reference == "peak" and s.motion.peak_m == pytest.approx(20e-6)
    assert abs(p1 - p0).max() <= 2 * 20e-6 * s.magnification * (1 + 1e-9)
    assert _wait(lambda: small_app.sweeps.campbell.finished, 30)
    assert list(s.figure_specs()) == ["campbell"]  # no thrust bearing: no load plots
    name, data = s.export_data("plots_zip")
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        assert z.namelist() == ["campbell.png"]
        assert z.read("campbell.png")[:8] == b"\x89PNG\r\n\x1a\n"
    name, data = s.export_data("modes_json")
    assert name.endswith("3000rpm-modes.json")
    d = json.loads(data)
    assert d["modes"][2]["frequency_hz"] == pytest.approx(s.point.modes.frequency_hz[2])
    assert len(d["modes"]) == len(s.point.modes) == 12
    path = small_app.exporter.deliver(None, name, data)  # no browser: the server copy only
    assert path.parent == tmp_path.resolve() and path.read_bytes() == data
    assert small_app.exporter.deliver(None, name, data) != path  # never overwritten
    png = export.captioned_png(np.zeros((60, 80, 4), np.uint8), s.caption())
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and "3000 rpm, thrust-free" in s.caption()


def test_a_thrust_free_model_shows_only_what_it_has():
    from unittest.mock import MagicMock

    from explorer.panels import EXPORTS, Panel, PanelSpec

    def labels(gui, method):
        return [c.args[0] for c in getattr(gui, method).call_args_list]

    for coupled in (False, True):
        gui = MagicMock()
        spec = PanelSpec(coupled, (-200.0, 50.0), (100.0, 4000.0), 3000.0, "/tmp/x",
                         ("reynolds", "ann"))  # fmt: skip
        panel = Panel(gui, spec, MagicMock(), np.zeros((4, 4, 3), np.uint8))
        sliders = labels(gui, "add_slider")
        buttons = labels(gui, "add_button")
        assert ("Axial load (kN)" in sliders) is coupled
        assert ("Pad tilt ×" in sliders) is coupled
        assert ("Thrust bearing view" in buttons) is coupled
        assert ("Equilibrium (JSON)" in buttons) is coupled
        assert ("Force model" in labels(gui, "add_dropdown")) is coupled
        assert list(panel.plots) == (
            ["campbell", "sensitivity", "stability", "s_curve", "axial_frequency"]
            if coupled
            else ["campbell"]
        )
        assert len(panel.exports) == len([e for e in EXPORTS if coupled or not e[2]])
        assert "µm" in next(sl for sl in sliders if sl.startswith("Amplitude"))


def test_the_panel_forwards_only_what_the_user_does():
    from unittest.mock import MagicMock

    from explorer.panels import _user

    got = []
    cb = _user(got.append)
    target = MagicMock(value=-15.0)
    cb(MagicMock(client=None, target=target))  # the server assigned it: an echo
    cb(MagicMock(client=object(), target=target))
    assert got == [-15.0]


def test_texts_say_what_the_solver_says():
    from explorer.panels import WHIRL_TEXT, units

    assert units("minimum film 3.20 um <= 5.0um") == "minimum film 3.20 µm <= 5.0 µm"
    assert units("drum of 5 umbrellas") == "drum of 5 umbrellas"
    assert "backward" not in WHIRL_TEXT["axial"] and "no whirl" in WHIRL_TEXT["planar"]
    assert set(WHIRL_TEXT) == {"forward", "backward", "mixed", "planar", "axial"}


# ---------------------------------------------------------------------- background jobs


def _fake_point(load_n, speed_rad_s, modes, coupled=True):
    from solver.operating import OperatingPoint

    return OperatingPoint(load_n, speed_rad_s, modes, coupled, y_m=1e-9 * load_n)


@pytest.fixture(scope="module")
def two_disk_modes():
    from solver.fe.assembly import linear_system
    from solver.linear.modal import modal_analysis
    from solver.model.rotor import load_rotor

    return modal_analysis(linear_system(load_rotor(TWO_DISK)), n_modes=8)


def test_the_cache_computes_each_key_once_and_keeps_failures(monkeypatch, two_disk_modes):
    import explorer.compute as compute
    from explorer.jobs import PointCache, PointKey
    from solver.status import SolverError, Status

    calls = []

    def fake(am, load, speed, start=None, fm="reynolds"):
        calls.append(load)
        time.sleep(0.2)
        if load < -100e3:
            raise SolverError("no film equilibrium", Status.NO_ROOT)
        return _fake_point(load, speed, two_disk_modes)

    monkeypatch.setattr(compute, "compute_point", fake)
    cache = PointCache(am=None)
    key = PointKey.make(-10e3, 300.0)
    out = []
    threads = [
        threading.Thread(target=lambda: out.append(cache.get_or_compute(key))) for _ in range(3)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert calls == [-10e3] and len({id(r) for r in out}) == 1 and out[0].ok
    bad = cache.get_or_compute(PointKey.make(-150e3, 300.0))
    assert not bad.ok and bad.status is Status.NO_ROOT and "no film" in bad.message
    assert cache.get_or_compute(PointKey.make(-150e3, 300.0)) is bad and len(calls) == 2
    assert PointKey.make(-10e3 + 0.2, 300.0) == key  # loads within 1 N share an entry


def test_the_latest_request_wins():
    from explorer.jobs import LatestQueue

    stop = threading.Event()
    q = LatestQueue("test", stop)
    ran = []
    for k in range(5):
        q.submit("tab", lambda k=k: ran.append(k), delay_s=0.2)
    q.submit("other", lambda: ran.append("other"))
    assert q.wait_owner("tab", 10) and q.wait_owner("other", 10)
    assert sorted(ran, key=str) == [4, "other"]
    stop.set()
    q.stop()


def test_a_failed_load_is_marked_and_the_sweep_finishes(monkeypatch, two_disk_modes):
    import explorer.compute as compute
    from explorer.jobs import Background, LatestQueue, PointCache, Sweeps
    from explorer.panels import progress_text
    from solver.status import SolverError, Status

    loads = compute.sweep_loads(4)  # -200, -116.7, -33.3, +50 kN
    starts = {}

    def fake(am, load, speed, start=None, fm="reynolds"):
        starts[round(load)] = None if start is None else round(start.load_n)
        if abs(load - loads[1]) < 1.0:
            raise SolverError("no film equilibrium on purpose", Status.NO_ROOT)
        return _fake_point(load, speed, two_disk_modes)

    monkeypatch.setattr(compute, "compute_point", fake)
    am = MagicMock(coupled=True)
    stop = threading.Event()
    interactive = LatestQueue("test", stop)
    bg = Background(stop, yield_to=interactive)
    sweeps = Sweeps(am, PointCache(am), bg, sweep_points=4, campbell_speeds=0)
    seen = []
    sweeps.subscribe(seen.append)
    st = sweeps.want("tab", 300.0, "reynolds")
    assert st.job.done.wait(30) and st.finished and not st.error
    v = st.view
    np.testing.assert_allclose(v.failed_load_n, [loads[1]])
    np.testing.assert_allclose(v.load_n, loads[[0, 2, 3]])
    assert "on purpose" in v.failed_messages[0] and v.frequency_hz.shape[0] == 3
    # the continuation skips the failed load: -200 kN starts from -33 kN, the last good point
    assert starts[round(loads[0])] == round(loads[2])
    value, text = progress_text(sweeps.campbell, st)
    assert value == 100.0 and "done: 3/4 loads" in text and "1 failed (-117 kN)" in text
    assert seen[-1] is st and st.n_done == 4
    stop.set()
    bg.stop()
    interactive.stop()


def test_the_animation_clock_sleeps_while_nobody_plays():
    from explorer.animation import Animator

    class Tab:
        playing = False
        frames = 0

        def wants_frames(self):
            return self.playing

        def frame(self, dt):
            self.frames += 1

    stop = threading.Event()
    anim = Animator(stop, frame_rate_hz=50.0)
    tab = Tab()
    anim.add(tab)
    time.sleep(0.3)
    assert anim.ticks == 0 and tab.frames == 0
    tab.playing = True
    anim.wake()
    assert _wait(lambda: tab.frames >= 5, 10)
    tab.playing = False
    time.sleep(0.2)
    ticks = anim.ticks
    time.sleep(0.4)
    assert anim.ticks == ticks  # paused: no frames, no polling
    stop.set()
    anim.stop()


def test_bad_model_gives_the_loader_error_at_launch(tmp_path, capsys):
    bad = tmp_path / "rotor.toml"
    bad.write_text('[model]\nname = "x"\n[operating]\nspeed_rpm = -5\n')
    assert main(["explore", "--model", str(bad), "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "model error" in err and "rotor.toml" in err


def test_solver_stays_importable_without_viser():
    code = "import sys, solver.cli.main as m; m.build_parser(); print('viser' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def _readme_explorer_commands() -> list[str]:
    text = (REPO_ROOT / "README.md").read_text()
    sec = text.split("## Explorer", 1)[1].split("\n## ", 1)[0]
    block = re.search(r"```console\n(.*?)\n```", sec, flags=re.S).group(1)
    return [ln[2:].split("#")[0].strip() for ln in block.splitlines() if ln.startswith("$ ")]


def test_readme_explorer_commands_serve_and_stop_on_ctrl_c(tmp_path):
    """Every explorer command of the README starts, serves the page, stops on SIGINT."""
    cmds = _readme_explorer_commands()
    assert any(c.startswith("ssv explore") for c in cmds) and any("-m explorer" in c for c in cmds)
    bindir = os.path.dirname(sys.executable)
    for cmd in cmds:
        argv = cmd.split()
        argv = (
            [os.path.join(bindir, "ssv")] + argv[1:]
            if argv[0] == "ssv"
            else [sys.executable] + argv[1:]
        )
        if "--port" in argv:
            argv[argv.index("--port") + 1] = "0"
        else:
            argv += ["--port", "0"]
        argv += ["--export-dir", str(tmp_path)]
        proc = subprocess.Popen(
            argv, cwd=REPO_ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True
        )
        try:
            url = None
            t_end = time.monotonic() + 60
            while url is None and time.monotonic() < t_end:
                line = proc.stdout.readline()
                if not line and proc.poll() is not None:
                    break
                m = re.search(r"serving at (http://127\.0\.0\.1:\d+)", line)
                url = m.group(1) if m else None
            assert url is not None, f"{cmd}: no URL printed; stderr: {proc.stderr.read()[-2000:]}"
            with urllib.request.urlopen(url, timeout=10) as r:
                assert r.status == 200 and b"<html" in r.read(2000).lower()
            proc.send_signal(signal.SIGINT)
            assert proc.wait(timeout=20) == 0, proc.stderr.read()[-2000:]
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait()
