"""The rotor CLI: JSON contracts (keys other tools script against) and plots."""

from __future__ import annotations

import json

import numpy as np
import pytest

from solver.cli.main import main
from solver.paths import ASSETS

EXAMPLE = str(ASSETS / "examples" / "two_disk")


def run_json(capsys, *argv):
    rc = main([*argv, "--json"])
    out = capsys.readouterr().out
    return rc, json.loads(out)


def test_modes_json_contract(capsys):
    rc, d = run_json(capsys, "modes", "--speed-rpm", "3600")
    assert rc == 0
    modes = d["modes"]
    assert len(modes) == 12
    f = [m["frequency_hz"] for m in modes]
    assert f == sorted(f)
    for m in modes:
        assert {"frequency_hz", "h", "direction", "axial_participation", "whirl"} <= set(m)
        assert m["direction"] in ("horizontal", "vertical", "both", "axial")
        assert 0 < m["h"] < 1
    assert d["speed_rad_s"] == pytest.approx(3600 * np.pi / 30)


def test_modes_shapes_per_direction(capsys):
    rc, d = run_json(
        capsys,
        "modes",
        "--model",
        EXAMPLE,
        "--n-modes",
        "2",
        "--shapes",
        "--normalize",
        "per-direction",
    )
    s = d["modes"][0]["shape"]
    w = np.hypot(s["w"]["re"], s["w"]["im"])
    assert max(w.max(), np.hypot(s["axial_v"]["re"], s["axial_v"]["im"])) == pytest.approx(1.0)


def test_static_json_contract(capsys):
    rc, d = run_json(capsys, "static")
    assert rc == 0
    assert len(d["nodes"]) == 42
    assert {"index", "axial_position_m", "u_m", "w_m", "theta_rad", "psi_rad"} <= set(d["nodes"][0])
    names = [r["bearing"] for r in d["reactions"]]
    assert names == ["BRG1", "BRG2", "BRG3", "BRG4"]
    for r in d["reactions"]:
        assert {"bearing", "node", "fx_n", "fz_n"} <= set(r)
    total = sum(r["fz_n"] for r in d["reactions"])
    assert total == pytest.approx(d["weight_n"], rel=1e-9)
    assert d["weight_n"] == pytest.approx(48_758 * 9.81, rel=5e-3)


def test_campbell_unbalance_frf_model_commands(capsys, tmp_path):
    rc, d = run_json(capsys, "campbell", "--model", EXAMPLE, "--n-speeds", "8", "--n-modes", "4")
    assert rc == 0 and len(d["modes"]) == 4 and len(d["speed_rad_s"]) == 8
    assert set(d["modes"][0]["whirl"]) <= {"forward", "backward"}
    rc, d = run_json(
        capsys, "unbalance", "--model", EXAMPLE, "--n-speeds", "20", "--rpm-max", "5000"
    )
    assert rc == 0 and d["orbits"][0]["major_m"] >= d["orbits"][0]["minor_m"]
    rc, d = run_json(
        capsys, "frf", "--model", EXAMPLE, "--in", "w@2", "--out", "w@4", "--n-freq", "300"
    )
    assert rc == 0 and len(d["amplitude"]) == 300 and len(d["peaks_hz"]) >= 1
    rc, d = run_json(capsys, "model", "--model", EXAMPLE)
    assert rc == 0 and d["n_nodes"] == 7 and all(e["ok"] for e in d["element_check"])


def test_plots_are_written(capsys, tmp_path):
    for cmd in (
        ["modes", "--n-modes", "2"],
        ["campbell", "--n-speeds", "5", "--n-modes", "3"],
        ["unbalance", "--n-speeds", "10"],
        ["static"],
        ["frf", "--n-freq", "50"],
    ):
        assert main([*cmd, "--model", EXAMPLE, "--plot", str(tmp_path)]) == 0
    names = {p.name for p in tmp_path.glob("*.png")}
    assert {
        "mode_01.png",
        "campbell.png",
        "unbalance_response.png",
        "orbits.png",
        "static.png",
        "frf.png",
    } <= names
    capsys.readouterr()


def test_tables_print_and_bad_model_exit_code(capsys, tmp_path):
    assert main(["modes", "--model", EXAMPLE]) == 0
    assert "damped modes" in capsys.readouterr().out
    bad = tmp_path / "rotor.toml"
    bad.write_text('[model]\nname = "x"\n')
    assert main(["modes", "--model", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "missing required field" in err
