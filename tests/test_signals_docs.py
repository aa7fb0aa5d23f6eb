"""Every example in docs/signals.md and docs/time_history_format.md runs and prints as shown."""

import re
import shlex
from pathlib import Path

import pytest

from solver.cli.main import main

DOCS = Path(__file__).resolve().parent.parent / "docs"


def blocks(name, lang):
    return re.findall(rf"```{lang}\n(.*?)```", (DOCS / name).read_text(), re.S)


@pytest.mark.parametrize("doc", ["signals.md", "time_history_format.md"])
def test_python_examples_run(doc, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code = blocks(doc, "python")
    assert code
    for block in code:
        exec(compile(block, doc, "exec"), {})


def test_cli_examples_run_and_print_the_documented_table(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks("signals.md", "python")[0], "signals.md", "exec"), {})
    capsys.readouterr()
    commands = [
        line[2:]
        for line in blocks("signals.md", "console")[0].splitlines()
        if line.startswith("$ ")
    ]
    assert len(commands) == 2
    outputs = []
    for cmd in commands:
        argv = shlex.split(cmd)
        assert argv[0] == "ssv"
        assert main(argv[1:]) == 0
        outputs.append(capsys.readouterr().out)
    documented = blocks("signals.md", "text")[0]
    assert outputs[0].strip() == documented.strip()
    assert '"unbalance": 60.0' in outputs[1]
