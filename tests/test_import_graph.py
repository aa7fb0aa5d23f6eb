"""The import graph: ``solver`` never needs the UI stack; ``explorer`` never needs the CLI.

The dependency goes one way, ``solver.cli`` → ``explorer`` (inside ``ssv explore``'s
handler only). Each check runs in a fresh interpreter so that nothing imported by the test
session itself can hide an import.
"""

from __future__ import annotations

import json
import pkgutil
import subprocess
import sys

import explorer
import solver

EXPLORER_MODULES = sorted(
    ["explorer"] + [f"explorer.{m.name}" for m in pkgutil.iter_modules(explorer.__path__)]
)
SOLVER_MODULES = sorted(
    m.name for m in pkgutil.walk_packages(solver.__path__, "solver.") if m.name != "solver.__main__"
)


def _loaded_after(imports: list[str], then: str = "") -> set[str]:
    """Names in ``sys.modules`` of a fresh interpreter after importing ``imports``, then
    running the statement ``then``."""
    code = (
        "import importlib, json, sys\n"
        f"mods = [importlib.import_module(name) for name in {imports!r}]\n"
        f"{then}\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(json.loads(out.stdout))


def _explorer_or_ui(loaded: set[str]) -> set[str]:
    return {m for m in loaded if m.split(".")[0] in {"explorer", "viser", "trimesh"}}


def test_explorer_does_not_import_the_cli():
    assert {"explorer.cli", "explorer.__main__", "explorer.app"} <= set(EXPLORER_MODULES)
    loaded = _loaded_after(EXPLORER_MODULES)
    assert set(EXPLORER_MODULES) <= loaded
    assert not {m for m in loaded if m == "solver.cli" or m.startswith("solver.cli.")}


def test_solver_does_not_import_viser_or_the_explorer():
    assert "solver.cli.explore" in SOLVER_MODULES and "solver.cli.main" in SOLVER_MODULES
    assert not _explorer_or_ui(_loaded_after(SOLVER_MODULES))


def test_the_ssv_parser_does_not_import_the_explorer():
    # `ssv explore` is registered like every subcommand; the explorer loads in its handler
    loaded = _loaded_after(["solver.cli.main"], then="mods[0].build_parser()")
    assert "solver.cli.explore" in loaded and not _explorer_or_ui(loaded)
