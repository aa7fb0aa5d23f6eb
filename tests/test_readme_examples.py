"""Every Python block and every `$ ssv ...` line of the README runs (examples are docs CI runs)."""

from __future__ import annotations

import re
import shlex

import pytest

from solver.cli.main import main
from solver.paths import REPO_ROOT

README = (REPO_ROOT / "README.md").read_text()
PY_BLOCKS = re.findall(r"```python\n(.*?)```", README, flags=re.S)
CLI_LINES = [
    line.split("$", 1)[1].split("#", 1)[0].strip()
    for block in re.findall(r"```console\n(.*?)```", README, flags=re.S)
    for line in block.splitlines()
    if line.strip().startswith("$ ssv")
]
LONG_RUNNING = {"explore"}  # a server: exercised by the explorer's end-to-end test


def test_readme_has_examples():
    assert len(PY_BLOCKS) >= 2 and len(CLI_LINES) >= 10


@pytest.mark.parametrize("code", PY_BLOCKS, ids=[f"python{i}" for i in range(len(PY_BLOCKS))])
def test_readme_python_block(code, capsys):
    exec(compile(code, "README.md", "exec"), {})


@pytest.mark.parametrize("line", CLI_LINES)
def test_readme_cli_line(line, tmp_path, monkeypatch, capsys):
    argv = shlex.split(line)[1:]
    if argv[0] in LONG_RUNNING:
        pytest.skip(f"ssv {argv[0]} is a long-running server (tested end to end elsewhere)")
    argv = [str(REPO_ROOT / a) if a.startswith("assets/") else a for a in argv]
    monkeypatch.chdir(tmp_path)  # --plot out/ lands in the temporary directory
    rc = main(argv)
    if argv[0].endswith("calibration"):  # exit 1 reports a missed target (documented in README)
        assert rc in (0, 1) and "calibration" in capsys.readouterr().out.lower()
    else:
        assert rc == 0
