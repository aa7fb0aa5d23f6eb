"""The README's two set-up commands stay true, CI runs the test one, and nothing pulls CUDA."""

from __future__ import annotations

import re
import tomllib

from solver.paths import REPO_ROOT

README = (REPO_ROOT / "README.md").read_text()
CI = (REPO_ROOT / ".ci" / "run").read_text()
PYPROJECT = (REPO_ROOT / "pyproject.toml").read_text()
#: the only torch a dependency may name: the CPU wheel (README: "no GPU, no CUDA download")
TORCH_CPU_PIN = "torch==2.13.0"


def readme_commands() -> list[str]:
    return re.findall(r"```bash\n(.*?)\n```", README, flags=re.S)[:2]


def ci_commands() -> list[str]:
    """Top-level command lines of .ci/run (not comments, not the chromium set-up block)."""
    out, depth = [], 0
    for line in CI.splitlines():
        s = line.strip()
        if not s or s.startswith("#"):
            continue
        depth += s.startswith("if ") - (s == "fi")
        if depth == 0 and s != "fi" and not s.startswith(("set ", "cd ")):
            out.append(s)
    return out


def test_readme_starts_with_two_commands():
    blocks = re.findall(r"```(\w*)\n(.*?)\n```", README, flags=re.S)
    assert [lang for lang, _ in blocks[:2]] == ["bash", "bash"]
    assert all(body.count("\n") == 0 for _, body in blocks[:2])  # one command each
    assert README.index("```bash") < README.index("\n## ")  # before any section
    run, test = readme_commands()
    venv = "python3 -m venv .venv && "
    assert run == venv + ".venv/bin/pip install -e . && .venv/bin/ssv explore"
    assert test == venv + '.venv/bin/pip install -e ".[test]" && .venv/bin/python -m pytest'


def test_ci_runs_exactly_the_readme_test_command():
    # the one command CI runs is the README's second command, character for character
    assert ci_commands() == [readme_commands()[1]]


def _requirements() -> list[str]:
    py = tomllib.loads(PYPROJECT)
    reqs = list(py["build-system"]["requires"]) + list(py["project"]["dependencies"])
    for extra in py["project"].get("optional-dependencies", {}).values():
        reqs += extra
    return reqs


def test_no_unpinned_or_cuda_torch():
    reqs = _requirements()
    names = [re.match(r"[A-Za-z0-9_.-]+", r).group(0).lower() for r in reqs]
    assert {"numpy", "scipy", "pytest"} <= set(names)  # the parse really saw the dependencies
    # any torch requirement is exactly the CPU pin; none is the usual state
    torch = [r.replace(" ", "") for r, n in zip(reqs, names, strict=True) if n == "torch"]
    assert set(torch) <= {TORCH_CPU_PIN}, torch
    # and the text holds no other torch spelling (a comment, an index, a [tool] table)
    assert set(re.findall(r"\btorch\b[^\s\"',\]]*", PYPROJECT)) <= {TORCH_CPU_PIN}
    # no CUDA wheels by another route: no nvidia-* packages, no CUDA package index
    assert not [n for n in names if n.startswith("nvidia") or "cuda" in n]
    for text in (PYPROJECT, CI):
        assert "download.pytorch.org/whl/cu" not in text
        assert "--extra-index-url" not in text and "--index-url" not in text
