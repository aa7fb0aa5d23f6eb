"""The README's two set-up commands stay true, and CI runs the test one."""

from __future__ import annotations

import re

from solver.paths import REPO_ROOT


def readme_commands() -> list[str]:
    text = (REPO_ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.*?)\n```", text, flags=re.S)[:2]


def test_readme_starts_with_two_commands():
    text = (REPO_ROOT / "README.md").read_text()
    blocks = re.findall(r"```(\w*)\n(.*?)\n```", text, flags=re.S)
    assert [lang for lang, _ in blocks[:2]] == ["bash", "bash"]
    assert all(body.count("\n") == 0 for _, body in blocks[:2])  # one command each
    run, test = readme_commands()
    assert "pip install" in run and "ssv" in run
    assert "pip install" in test and "pytest" in test
    assert text.index("```bash") < text.index("\n## ")


def test_ci_runs_the_readme_test_command():
    ci = (REPO_ROOT / ".ci" / "run").read_text()
    assert readme_commands()[1] in ci


def test_pyproject_never_pulls_cuda_torch():
    py = (REPO_ROOT / "pyproject.toml").read_text()
    for line in py.splitlines():
        if re.match(r'\s*"torch', line):
            assert "==2.13.0" in line, line
