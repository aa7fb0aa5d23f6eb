"""CLI contract of ``ssv thrust``/``thrust-curve``/``thrust-calibration`` and the examples
of docs/thrust_bearing.md (every example there is run here)."""

from __future__ import annotations

import json
import re
import shlex

import pytest

from solver.cli.main import main
from solver.paths import REPO_ROOT

DOC = REPO_ROOT / "docs" / "thrust_bearing.md"


def run_json(capsys, argv):
    rc = main(argv)
    out = capsys.readouterr().out
    return rc, json.loads(out)


def test_thrust_json_contract(capsys):
    rc, d = run_json(capsys, ["thrust", "--y-um", "-50", "--theta", "1e-4", "--json"])
    assert rc == 0
    for key in ("fy_n", "mx_nm", "mz_nm", "failed", "min_film_m", "pads"):
        assert key in d
    assert len(d["pads"]) == 29
    for key in ("side", "index", "tilt_rad", "load_n", "min_film_m"):
        assert key in d["pads"][0]
    assert d["failed"] is False and d["mx_nm"] < 0
    assert {p["side"] for p in d["pads"]} == {"direct", "reverse"}


def test_thrust_failed_state_and_plots(capsys, tmp_path):
    rc, d = run_json(capsys, ["thrust", "--y-um", "-172", "--json", "--plot", str(tmp_path)])
    assert d["failed"] is True and d["status"] == "film_failure"
    assert len(list(tmp_path.glob("*.png"))) == 4


def test_thrust_curve_json_contract(capsys, tmp_path):
    rc, d = run_json(
        capsys, ["thrust-curve", "--loads-kn", "-200", "0", "--json", "--plot", str(tmp_path)]
    )
    assert rc == 0
    assert len(d["points"]) == 2
    for p in d["points"]:
        for key in ("load_n", "y_m", "K", "C"):
            assert key in p
        assert len(p["K"]) == 3 and all(len(row) == 3 for row in p["K"])
        assert len(p["C"]) == 3 and all(len(row) == 3 for row in p["C"])
    assert d["points"][0]["y_m"] < d["points"][1]["y_m"]
    assert (tmp_path / "thrust_s_curve.png").is_file()


def test_speed_option_and_help_mention_the_default(capsys):
    rc, d = run_json(capsys, ["thrust", "--speed-rpm", "1800", "--json"])
    assert d["speed_rad_s"] == pytest.approx(1800 * 2 * 3.141592653589793 / 60)
    with pytest.raises(SystemExit):
        main(["thrust", "--help"])
    assert "3600 rpm" in " ".join(capsys.readouterr().out.split())


def _blocks(kind):
    return re.findall(rf"```{kind}\n(.*?)```", DOC.read_text(), flags=re.S)


def test_docs_cli_examples_run(capsys):
    lines = [ln[2:] for b in _blocks("console") for ln in b.splitlines() if ln.startswith("$ ")]
    assert len(lines) >= 4
    for line in lines:
        argv = shlex.split(line)
        assert argv[0] == "ssv"
        rc = main(argv[1:])
        out = capsys.readouterr().out
        assert rc == 0, line
        if "--json" in argv:
            json.loads(out)


def test_docs_python_example_runs(capsys):
    blocks = _blocks("python")
    assert blocks
    for code in blocks:
        exec(compile(code, str(DOC), "exec"), {})
    assert "K_yy" in capsys.readouterr().out
