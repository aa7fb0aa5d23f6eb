"""Issue 9: nothing is dropped silently — strongly damped modes, modes that appear along a
Campbell sweep, honest whirl labels, which eigen-solver path ran, BLAS threads per call."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

from solver.fe.assembly import linear_system
from solver.linear.campbell import campbell
from solver.linear.modal import classify_whirl, modal_analysis
from solver.model.rotor import RPM, load_rotor
from tests.conftest import beam_toml

ROOT = Path(__file__).resolve().parent.parent
FRISWELL_595 = ROOT / "assets" / "examples" / "friswell_595"


def test_friswell_5_9_5_strongly_damped_mode_is_listed():
    """Friswell et al. (2010) Ex. 5.9.5 at 4000 rev/min: a mode at 105.66 Hz, ζ = 0.709."""
    m = load_rotor(FRISWELL_595)
    modes = modal_analysis(linear_system(m, 4000 * RPM), n_modes=12)
    k = int(np.argmin(np.abs(modes.frequency_hz - 105.66)))
    assert modes.frequency_hz[k] == pytest.approx(105.66, rel=2e-3)
    assert modes.h[k] == pytest.approx(0.709, abs=2e-3)
    # the explicit filter removes it and says so
    hidden = modal_analysis(linear_system(m, 4000 * RPM), n_modes=12, h_max=2**-0.5)
    assert np.min(np.abs(hidden.frequency_hz - 105.66)) > 0.5
    assert hidden.n_filtered == 1
    # Arnoldi subset and dense path agree on the listed set
    dense = modal_analysis(linear_system(m, 4000 * RPM))
    assert dense.method == "dense" and dense.outcome.counters["dense_eig"] == 1
    np.testing.assert_allclose(dense.eigenvalues[:12], modes.eigenvalues, rtol=1e-9)


def test_cli_modes_lists_the_mode_and_reports_the_filter():
    run = lambda *a: subprocess.run(  # noqa: E731
        [sys.executable, "-m", "solver.cli.main", "modes", "--model", str(FRISWELL_595),
         "--speed-rpm", "4000", *a], capture_output=True, text=True, check=True,
    )  # fmt: skip
    out = run().stdout
    assert "105.7" in out and "0.7089" in out
    js = json.loads(run("--json", "--h-max", "0.707").stdout)
    assert js["roots"]["n_removed_by_h_max"] == 1 and js["roots"]["h_max"] == 0.707
    assert all(abs(r["frequency_hz"] - 105.66) > 0.5 for r in js["modes"])
    assert "removed 1 oscillating root" in run("--h-max", "0.707").stdout


def _late_mode_rotor(make_model):
    """Rigid-ish disc rotor on bearings whose damping falls with speed: its bounce modes are
    overdamped at low speed and oscillate above ~1000 rpm."""
    bearings = "".join(
        f"""
[[journal_bearings]]
name = "{name}"
node = {node}
speed_rpm = [0.0, 1000.0, 2000.0, 3000.0]
kxx_n_m = [2e6, 2e6, 2e6, 2e6]
kzz_n_m = [3e6, 3e6, 3e6, 3e6]
cxx_n_s_m = [2e5, 2e4, 5e2, 5e2]
czz_n_s_m = [2e5, 2e4, 5e2, 5e2]
"""
        for name, node in (("A", 0), ("B", 6))
    )  # two identical bearings, one at each end
    text = beam_toml(6, 0.6, 0.08, bearings="free", speed_rpm=3000.0, disks="""
[[disks]]
node = 3
mass_kg = 50.0
Id_kg_m2 = 0.5
Ip_kg_m2 = 0.9
""", extra=bearings)  # fmt: skip
    return make_model(text)


def test_campbell_opens_a_track_when_a_mode_appears(make_model):
    m = _late_mode_rotor(make_model)
    low = modal_analysis(linear_system(m, 10 * RPM), fmax_hz=60)
    high = modal_analysis(linear_system(m, 3000 * RPM), fmax_hz=60)
    assert len(low) < len(high)  # modes that only oscillate at speed
    speeds = np.linspace(10, 3000, 151) * RPM
    res = campbell(m, speeds, n_modes=len(high))
    # the modes that oscillate at the top speed but not at the first: tracks opened on the way
    late = [
        j for j in range(res.n_tracks)
        if np.isnan(res.frequency_hz[0, j]) and np.isfinite(res.frequency_hz[-1, j])
    ]  # fmt: skip
    assert late, "a mode that appears along the sweep must get its own track"
    for j in late:  # once open, the track follows its mode to the end without a gap
        present = np.flatnonzero(np.isfinite(res.frequency_hz[:, j]))
        assert np.all(np.diff(present) == 1)
    # every mode of the last speed is on some track, at the direct modal frequency
    np.testing.assert_allclose(
        np.sort(res.frequency_hz[-1][np.isfinite(res.frequency_hz[-1])])[: len(high)],
        high.frequency_hz, rtol=1e-9,
    )  # fmt: skip
    # a late track's 1X crossing equals the direct root of f(Ω) = Ω/2π
    for j in late:
        for c in res.critical_speeds_rad_s[j]:
            f_last = res.frequency_hz[-1, j]

            def g(w, f_last=f_last):
                r = modal_analysis(linear_system(m, w), fmax_hz=2 * f_last)
                return r.frequency_hz[np.argmin(np.abs(r.frequency_hz - w / (2 * np.pi)))] - w / (
                    2 * np.pi
                )

            lo = speeds[speeds < c].max()
            hi = speeds[speeds > c].min()
            assert c == pytest.approx(brentq(g, lo, hi, xtol=1e-8), rel=2e-3)


def test_whirl_classes():
    assert classify_whirl(0.98, 0.0) == "forward"
    assert classify_whirl(0.0, 0.9) == "backward"
    assert classify_whirl(0.03, 0.02) == "planar"
    assert classify_whirl(0.4, 0.3) == "mixed"
    assert classify_whirl(0.9, 0.0, axial_share=0.99) == "axial"


def test_planar_modes_at_zero_speed_and_circular_whirl_at_speed(make_model):
    disk = "\n[[disks]]\nnode = 6\nmass_kg = 20.0\nId_kg_m2 = 0.6\nIp_kg_m2 = 1.2\n"
    m = make_model(beam_toml(12, 1.2, 0.05, disks=disk, speed_rpm=1.0, k_bearing=1e7))
    # anisotropic supports at 0 rpm: every orbit is a line
    text = beam_toml(12, 1.2, 0.05, disks=disk, speed_rpm=1.0, bearings="free", extra="""
[[journal_bearings]]
name = "A"
node = 0
speed_rpm = [0.0]
kxx_n_m = 1e7
kzz_n_m = 2e7
cxx_n_s_m = 0.0
czz_n_s_m = 0.0

[[journal_bearings]]
name = "B"
node = 12
speed_rpm = [0.0]
kxx_n_m = 1e7
kzz_n_m = 2e7
cxx_n_s_m = 0.0
czz_n_s_m = 0.0
""")  # fmt: skip
    aniso = make_model(text)
    r0 = modal_analysis(linear_system(aniso, 0.0), n_modes=4)
    assert set(r0.whirl) == {"planar"}
    np.testing.assert_allclose(r0.whirl_ratio, 0.0, atol=1e-9)
    r = modal_analysis(linear_system(m, 6000 * RPM), n_modes=4)
    assert r.whirl[2] == "backward" and r.whirl[3] == "forward"
    assert r.whirl_ratio[3] == pytest.approx(1.0, abs=1e-6)  # isotropic: circular


def test_modal_result_says_which_path_ran():
    from solver.paths import default_model_path

    sys_ = linear_system(load_rotor(default_model_path()))
    sub = modal_analysis(sys_, n_modes=6)
    assert sub.method == "arnoldi" and sub.outcome.counters["arnoldi_rounds"] == 1
    assert sub.outcome.counters["operator_applications"] > 0
    assert sub.outcome.counters["dense_eig"] == 0
    small = modal_analysis(linear_system(load_rotor(FRISWELL_595)), n_modes=4)
    assert small.method == "dense"  # 4 of 56 roots: Arnoldi's k would be 40 % of them
    assert "dense eig" in small.outcome.message and "share" in small.outcome.message


def test_importing_solver_leaves_blas_threads_alone():
    code = """
import json
from threadpoolctl import threadpool_info
import numpy, scipy.linalg
before = {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
import solver, solver.thrust, solver.coupled, solver.linear.modal
after = {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
from solver._blas import single_thread_blas, pinning_available
with single_thread_blas():
    inside = {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
again = {i["filepath"]: i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"}
print(json.dumps([before, after, inside, again, pinning_available()]))
"""
    env = {"OPENBLAS_NUM_THREADS": "2", "PATH": "/usr/bin:/bin"}
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env,
        cwd=ROOT,
    )  # fmt: skip
    before, after, inside, again, available = json.loads(out.stdout)
    assert before == after == again
    if available and before:
        assert set(inside.values()) == {1}


def test_absurd_model_value_stops_at_the_loader(tmp_path):
    """A well-formed but absurd diameter is a model error naming file, entry and range."""
    text = (ROOT / "assets" / "examples" / "two_disk" / "rotor.toml").read_text()
    old = 'od_m = 0.05, label = "shaft" },  # nodes 2-3'
    bad = text.replace(old, old.replace("0.05", "1e-300"), 1)
    assert bad != text
    (tmp_path / "rotor.toml").write_text(bad)
    out = subprocess.run(
        [sys.executable, "-m", "solver.cli.main", "modes", "--model", str(tmp_path)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 2
    assert "shaft.elements[2].od_m" in out.stderr and ">= 0.001" in out.stderr
    assert "Traceback" not in out.stderr


def test_solver_failure_is_one_line_exit_2():
    """No physical equilibrium (load far beyond the film's capacity): a one-line error."""
    out = subprocess.run(
        [sys.executable, "-m", "solver.cli.main", "equilibrium", "--load-kn", "-3000"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert out.returncode == 2
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ssv: equilibrium: ")
    assert "no_root" in lines[0] or "film_failure" in lines[0]
