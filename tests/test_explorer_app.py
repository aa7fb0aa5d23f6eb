"""The explorer app without a browser: launch, robustness, exports, README commands."""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request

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


def test_failed_computation_is_reported_and_the_app_stays_usable(small_app, monkeypatch):
    import explorer.compute as compute

    app = small_app
    assert app.point is not None and not app.point.coupled
    real = compute.compute_point

    def broken(*args, **kwargs):
        raise RuntimeError("solver exploded on purpose")

    monkeypatch.setattr(compute, "compute_point", broken)
    applied = app.applied
    app.speed_slider.value = 2000.0
    assert app.wait_idle(20)
    assert app.applied == applied and any("exploded on purpose" in e for e in app.errors)
    assert "Error" in app.status_md.content
    monkeypatch.setattr(compute, "compute_point", real)
    app.speed_slider.value = 2500.0
    assert app.wait_idle(20)
    assert app.applied == applied + 1
    assert app.point.speed_rad_s == pytest.approx(2500 * 2 * 3.141592653589793 / 60)


def test_mode_selection_and_exports(small_app, tmp_path):
    app = small_app
    app.select_mode(2)
    assert app.selected == 2
    p0, _ = app.pose(0.0)
    p1, _ = app.pose(1.5)
    assert abs(p1 - p0).max() > 1e-3  # the selected mode animates
    t_end = time.monotonic() + 30
    while app.campbell is None and time.monotonic() < t_end:
        time.sleep(0.1)
    assert app.campbell is not None
    paths = app.export_plots()
    assert sorted(p.name.split("-")[0] for p in paths) == sorted(
        ["campbell", "sensitivity", "stability", "s_curve", "axial_frequency"]
    )
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in paths)
    from explorer import export

    d = json.loads(export.modes_json(app.point))
    assert d["modes"][2]["frequency_hz"] == pytest.approx(app.point.modes.frequency_hz[2])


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
