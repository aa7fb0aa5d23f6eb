"""Every Python block and every `$ ssv ...` line of the README runs (examples are docs CI runs)."""

from __future__ import annotations

import re
import shlex

import pytest

from solver.cli.main import main
from solver.paths import REPO_ROOT

README = (REPO_ROOT / "README.md").read_text()
PY_BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)
#: (command, README comment) of every `$ ssv ...` line
CLI_LINES = [
    tuple(part.strip() for part in (line.split("$", 1)[1].split("#", 1) + [""])[:2])
    for block in re.findall(r"```console\n(.*?)```", README, flags=re.S)
    for line in block.splitlines()
    if line.strip().startswith("$ ssv")
]
LONG_RUNNING = {"explore"}  # a server: exercised by the explorer's end-to-end test
#: exit status other than 0 that the README documents on the command's line. Only the
#: thrust-bearing calibration misses a target: f(-200 kN) with rigid pivots (see
#: docs/thrust_bearing.md); every other command, `ssv calibration` included, must succeed.
DOCUMENTED_EXIT = {"thrust-calibration": 1}
THRUST_CALIBRATION_MISS = "axial damped frequency at -200 kN"
#: examples that take ~5 s or more each on the 2-core CI machine (`pytest --durations`)
SLOW_PYTHON = {0, 1}  # Campbell + 500-speed unbalance sweep; coupled load sweep
SLOW_CLI = ("unbalance", "frf --in w@BRG1", "thrust-calibration", "load-sweep", "simulate")


def test_readme_has_examples():
    assert len(PY_BLOCKS) >= 2 and len(CLI_LINES) >= 10


@pytest.mark.parametrize(
    "code",
    [
        pytest.param(c, id=f"python{i}", marks=[pytest.mark.slow] if i in SLOW_PYTHON else [])
        for i, c in enumerate(PY_BLOCKS)
    ],
)
def test_readme_python_block(code, capsys):
    exec(compile(code, "README.md", "exec"), {})


def _cli_param(line: str, comment: str):
    slow = line.removeprefix("ssv ").startswith(SLOW_CLI)
    return pytest.param(line, comment, id=line, marks=[pytest.mark.slow] if slow else [])


@pytest.mark.parametrize("line, comment", [_cli_param(*lc) for lc in CLI_LINES])
def test_readme_cli_line(line, comment, tmp_path, monkeypatch, capsys):
    argv = shlex.split(line)[1:]
    if argv[0] in LONG_RUNNING:
        pytest.skip(f"ssv {argv[0]} is a long-running server (tested end to end elsewhere)")
    argv = [str(REPO_ROOT / a) if a.startswith("assets/") else a for a in argv]
    monkeypatch.chdir(tmp_path)  # --plot out/ lands in the temporary directory
    rc = main(argv)
    out = capsys.readouterr().out
    expected = DOCUMENTED_EXIT.get(argv[0], 0)
    assert rc == expected, out
    if expected:
        assert f"exit {expected}" in comment  # the README says so on the same line
    if argv[0] == "thrust-calibration":
        # exactly the documented target misses, and the table names it
        missed = [ln.strip() for ln in out.splitlines() if ln.rstrip().endswith("MISS")]
        assert len(missed) == 1 and missed[0].startswith(THRUST_CALIBRATION_MISS), out
