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
    # no thrust bearing: no load plots, no axial FRF
    assert list(s.figure_specs()) == ["campbell", "unbalance"]
    name, data = s.export_data("plots_zip")
    with zipfile.ZipFile(io.BytesIO(data)) as z:
        assert z.namelist() == ["campbell.png", "unbalance.png"]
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

    from explorer import plots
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
        assert hasattr(panel, "plots_folder")  # filled by explorer.linear_panels.PlotsUI
        assert plots.plot_names(coupled) == (
            ("campbell", "unbalance", "axial_frf", "sensitivity", "stability", "s_curve",
             "axial_frequency") if coupled else ("campbell", "unbalance")
        )  # fmt: skip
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


# ------------------------------------------------------------- interactive plots (issue 12)


@pytest.fixture(scope="module")
def two_disk_campbell():
    from explorer import compute

    am = compute.load_app_model(TWO_DISK)
    return am, compute.compute_campbell(am, n_speeds=13)


def test_campbell_figure_1x_line_crosses_at_the_solvers_critical_speeds(two_disk_campbell):
    """Each 1X critical speed of the figure lies on the 1X line, where the figure's own
    track data crosses it, and is the solver's (``CampbellResult.critical_speeds_rad_s``);
    its separation margin is (N_c − N_op) / N_op."""
    from explorer import figures, plots

    am, c = two_disk_campbell
    op = am.rotor.speed_rad_s
    spec = plots.campbell_figure(c, op)
    one_x = spec.trace("1X")
    np.testing.assert_allclose(one_x.y, one_x.x / 60.0)  # 1X: f [Hz] = rpm / 60
    rows = [r for r in spec.meta["critical_speeds"] if r["order"] == 1.0]
    solver = sorted(s for ss in c.critical_speeds_rad_s for s in ss)
    assert len(solver) >= 2  # the two-disk rotor has 1X crossings below 4000 rpm
    np.testing.assert_allclose(sorted(r["speed_rad_s"] for r in rows), solver, rtol=1e-12)
    rpm = 60.0 / (2 * math.pi)
    for r in rows:
        x = r["speed_rad_s"] * rpm
        assert r["frequency_hz"] == pytest.approx(x / 60.0, rel=1e-12)  # on the 1X line
        # the track's plotted data (forward and backward pieces) crosses 1X there
        pieces = [t for t in spec.traces if t.group == f"mode {r['track']}"]
        y = np.nanmax(np.array([t.y for t in pieces], float), axis=0)  # pieces share points
        k = int(np.searchsorted(one_x.x, x))
        d0, d1 = y[k - 1] - one_x.x[k - 1] / 60, y[k] - one_x.x[k] / 60
        assert d0 * d1 < 0
        root = one_x.x[k - 1] + d0 / (d0 - d1) * (one_x.x[k] - one_x.x[k - 1])
        assert root == pytest.approx(x, rel=1e-9)
        assert r["margin_pct"] == pytest.approx(100 * (r["speed_rad_s"] - op) / op)
    two_x = spec.trace("2X")
    np.testing.assert_allclose(two_x.y, 2 * two_x.x / 60.0)
    md = spec.meta["table_md"]
    assert "| 1X |" in md and "| 2X |" in md and f"{rows[0]['margin_pct']:+.1f} %" in md
    # 12 tracks, 12 different colours and marker symbols; the legend is outside the data
    styles = {(t.colour, t.symbol) for t in spec.traces if t.name.startswith("mode ")}
    assert len(styles) == c.n_tracks == 12 and len({s[0] for s in styles}) == 12
    fig = figures.to_plotly(spec)
    assert fig.layout.legend.y < 0 and fig.layout.legend.yanchor == "top"  # below the axes
    assert figures.to_plotly(spec, large=True).layout.legend.x > 1  # right of the axes


def _png_size(png: bytes) -> tuple[int, int]:
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    return int.from_bytes(png[16:20], "big"), int.from_bytes(png[20:24], "big")


def test_figure_exports_are_the_figure_data_csv_and_print_png(two_disk_campbell):
    import csv as csvmod

    from explorer import figures, plots

    am, c = two_disk_campbell
    spec = plots.campbell_figure(c, am.rotor.speed_rad_s)
    rows = list(csvmod.reader(io.StringIO(figures.to_csv(spec).decode())))
    data = [r for r in rows if r and not r[0].startswith("#")]
    head, body = data[0], data[1:]
    assert head[:3] == ["trace", "speed [rpm]", "y"]
    got = [(float(r[1]), float(r[2])) for r in body if r[0] == "mode 3" and r[2]]
    t = spec.trace("mode 3")
    want = [(x, y) for x, y in zip(t.x, t.y, strict=True) if np.isfinite(y)]
    np.testing.assert_allclose(got, want, rtol=1e-8)  # 9 significant digits
    # the Campbell's own numbers: mode 3's plotted frequencies are the tracked ones
    fw = c.whirl[:, 2] > 0
    np.testing.assert_allclose(np.array(t.y)[fw], c.frequency_hz[fw, 2])
    w, h = _png_size(plots.to_png(spec))
    assert w == figures.PNG_SIZE_IN[0] * figures.PRINT_DPI == 2400 and h >= 1200


def _sine_record(f0=16.3, amp=5e-6, fs=1000.0, seconds=10.0, meta=None):
    from solver.signals import TimeHistory

    t = np.arange(int(fs * seconds)) / fs
    y = amp * np.sin(2 * np.pi * f0 * t + 0.3)
    th = 2e-6 * np.cos(2 * np.pi * 60.0 * t)
    md = {"excitation_hz": {"axial": f0, "unbalance": 60.0}} if meta is None else meta
    return TimeHistory.from_channels(t, {"y_collar": y, "theta_collar": th},
                                     {"y_collar": "m", "theta_collar": "rad"}, md)  # fmt: skip


def _file_bytes(rec, name, tmp_path) -> bytes:
    from solver.signals import write_time_history

    return write_time_history(tmp_path / name, rec).read_bytes()


class _FakeSession:
    """What the upload panel reads of a session (no browser, work done in place)."""

    def __init__(self):
        self.errors, self.id, self.client = [], 1, MagicMock()
        self.s = MagicMock()
        self.s.plot_queue.submit = lambda owner, job, delay_s=0.0: job()


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_an_uploaded_sine_gives_a_labelled_peak_at_its_frequency_and_amplitude(tmp_path, suffix):
    from explorer import upload
    from explorer.linear_panels import PlotPanel, UploadUI

    f0, amp = 16.3, 5e-6  # between bins of the 0.1 Hz resolution
    data = _file_bytes(_sine_record(f0, amp), f"run{suffix}", tmp_path)
    gui = MagicMock()
    ui = UploadUI(gui, _FakeSession(), lambda g, name: PlotPanel(g, name, deliver=print))
    gui.add_dropdown.return_value.value = "y_collar"
    gui.add_text.return_value.value = ""  # excitations from the file's metadata
    ui.receive(f"some/dir/run{suffix}", data, wait=True)
    assert not ui.errors and ui.record.source == f"run{suffix}"
    a = ui.analysis
    res = a.result
    assert a.spectrum.meta["resolution_hz"] == pytest.approx(0.1)
    f, a_si, label = upload.nearest_peak(res, f0)
    assert abs(f - f0) <= 0.1 and label == "axial"  # within the resolution, named
    assert a_si == pytest.approx(amp, rel=2e-3)  # flat-top window + kernel fit
    peaks = a.spectrum.trace("peaks")  # the figure shows it in µm, labelled
    k = int(np.argmin(abs(peaks.x - f0)))
    assert peaks.y[k] == pytest.approx(amp * 1e6, rel=2e-3) and peaks.text[k].startswith("axial")
    assert any(x.text == "axial" and abs(x.x - f0) <= 0.1 for x in a.spectrum.annotations)
    assert "| axial |" in ui.status.content.replace("  ", " ") or "axial" in a.table_md
    # the spectrogram's strongest cell is at f0 in every segment
    sg = a.spectrogram.heatmap
    cols = np.argmax(sg.z, axis=1)
    res_sg = a.spectrogram.meta["resolution_hz"]
    assert np.all(np.abs(sg.x[cols] - f0) <= 0.5 * res_sg + 1e-9) and sg.z.max() == 0.0
    # given excitations win over the metadata; a bad one is named
    b = upload.analyse(ui.record, "theta_collar", upload.parse_excitations("unbalance=60"))
    with pytest.raises(ValueError, match="not a frequency in Hz: 'axial=16 Hz'"):
        upload.parse_excitations("axial=16 Hz, unbalance=60")
    assert upload.nearest_peak(b.result, 60.0)[2] == "unbalance"
    assert b.spectrum.trace("peaks").y.max() == pytest.approx(2.0, rel=2e-3)  # µrad


@pytest.mark.parametrize(
    ("name", "content", "expect"),
    [
        ("notes.txt", b"hello", "notes.txt: unknown file type '.txt'"),
        ("empty.csv", b"", "empty.csv: the file is empty"),
        ("junk.npz", b"PK\x03\x04 not really a zip", "junk.npz: not a readable .npz archive"),
        ("gap.csv", None, "gap.csv: time_s: not uniformly sampled"),
        ("units.csv", None, "units.csv: channel 'y_collar': unit 'um' is not an SI unit"),
    ],
)
def test_a_bad_upload_gives_a_notice_naming_the_file_and_the_problem(name, content, expect):
    from explorer.linear_panels import PlotPanel, UploadUI

    if content is None:
        t = np.arange(50) * 1e-3
        if name == "gap.csv":
            t[20:] += 1e-3  # one step twice as long
        unit = "m" if name == "gap.csv" else "um"
        rows = "\n".join(f"{ti:.17g},{np.sin(ti):.17g}" for ti in t)
        head = f"# ssv-time-history 1\n# metadata: {{}}\n# units: s,{unit}\n# time_s,y_collar\n"
        content = (head + rows + "\n").encode()
    sess = _FakeSession()
    ui = UploadUI(MagicMock(), sess, lambda g, n: PlotPanel(g, n, deliver=print))
    ui.receive(name, content, wait=True)
    assert ui.record is None and len(ui.errors) == 1 and ui.errors[0].startswith(expect)
    title, msg = sess.client.add_notification.call_args.args[:2]
    assert title == "Upload failed" and msg == ui.errors[0]
    assert sess.client.add_notification.call_args.kwargs["color"] == "red"


def test_the_axial_frf_peaks_at_the_axial_mode_of_the_coupled_point():
    """Direct harmonic solve vs eigenvalues: the receptance |y/F_y| peaks where the axial
    mode's eigenvalue says, ω_n sqrt(1 − 2h²) (ω_n = |λ|), for the coupled W501D point."""
    from explorer import compute, figures
    from solver.paths import default_model_path

    am = compute.load_app_model(default_model_path())
    p = compute.compute_point(am, -100e3, am.rotor.speed_rad_s)
    r = compute.compute_axial_frf(am, p)
    lam = p.modes.eigenvalues[p.axial_mode]
    h = p.modes.h[p.axial_mode]
    f_peak = abs(lam) / (2 * math.pi) * math.sqrt(max(1 - 2 * h * h, 0.0))
    got = r.freq_hz[np.argmax(np.abs(r.h[0]))]
    assert got == pytest.approx(f_peak, rel=0.03) and r.axial_mode_hz == pytest.approx(
        p.modes.frequency_hz[p.axial_mode]
    )
    spec = figures.frf_figure(r, r.axial_mode_hz, labels=r.labels)
    np.testing.assert_allclose(spec.trace(r.labels[0]).y, np.abs(r.h[0]))


def test_a_load_change_shows_a_surrogate_preview_then_the_reynolds_point(tmp_path):
    """With the Reynolds film asked for, the tab first shows the surrogate's point (busy
    still shown), then the Reynolds point replaces it; the preview agrees with Reynolds to
    the surrogate's accuracy (an independent solve of the film)."""
    from explorer import compute
    from explorer.app import ExplorerApp
    from explorer.jobs import PointKey
    from solver.paths import default_model_path

    app = ExplorerApp(default_model_path(), port=0, export_dir=tmp_path, sweep_points=0,
                      campbell_speeds=0)  # fmt: skip
    try:
        fast = compute.fast_force_model(app.am, "reynolds")
        assert fast in compute.FAST_FORCE_MODELS
        s = app.open_session()
        assert s.wait_idle(180) and s.shown.key.force_model == "reynolds"
        seen, real = [], s._apply

        def spy(res, preview=False):
            seen.append((res.key.force_model, preview))
            real(res, preview)

        s._apply = spy
        applied = s.applied
        s.set_load_kn(-120.0)
        assert "computing -120 kN" in s.status_md  # busy at once, before any computation
        assert s.wait_idle(180)
        assert seen == [(fast, True), ("reynolds", False)]
        assert s.previews == 1 and s.applied == applied + 1 and not s.busy
        pre = app.cache.get(PointKey.make(-120e3, s.speed_rad_s, fast)).point
        p = s.point
        assert p.load_n == -120e3 and s.shown.key.force_model == "reynolds"
        assert pre.y_m == pytest.approx(p.y_m, abs=2e-8)  # collar position, ~93 µm
        f_pre, f = pre.modes.frequency_hz[pre.axial_mode], p.modes.frequency_hz[p.axial_mode]
        assert f_pre == pytest.approx(f, rel=2e-3)
    finally:
        app.stop()
