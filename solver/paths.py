"""Locations of shipped assets."""

from __future__ import annotations

import os
from pathlib import Path

#: Repository root (the package is installed in editable mode from the checkout).
REPO_ROOT = Path(__file__).resolve().parent.parent
#: Shipped models, datasets and trained surrogates; ``SSV_ASSETS`` overrides.
ASSETS = Path(os.environ.get("SSV_ASSETS", REPO_ROOT / "assets"))


def default_model_path() -> Path:
    """The shipped W501D-class model directory."""
    return ASSETS / "w501d"
