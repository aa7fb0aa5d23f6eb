"""Shared test helpers: build small rotor models through the real TOML loader."""

from __future__ import annotations

from pathlib import Path

import pytest

from solver.model.rotor import load_rotor

STEEL = {"E": 2.1e11, "G": 2.1e11 / 2.6, "rho": 7800.0}


def evaluation_paths(module):
    """A fixture running a test on each evaluation path of a force model with a compiled
    kernel (``module.use_compiled``: "compiled", then "numpy"); the choice is restored."""

    @pytest.fixture(params=["compiled", "numpy"])
    def path(request):
        previous = module._SWITCH.flag
        module.use_compiled(request.param == "compiled")
        yield request.param
        module.use_compiled(previous)

    return path


def beam_toml(
    n_el: int,
    L: float,
    d: float,
    *,
    bearings: str = "pinned",
    k_bearing: float = 1e13,
    disks: str = "",
    speed_rpm: float = 1000.0,
    d_in: float = 0.0,
    extra: str = "",
) -> str:
    """TOML text of a uniform beam; bearings 'pinned' (stiff springs at both ends) or 'free'."""
    els = ",\n".join(
        f"  {{ length_m = {L / n_el!r}, od_m = {d!r}, id_m = {d_in!r} }}" for _ in range(n_el)
    )
    brg = ""
    if bearings == "pinned":
        for name, node in (("A", 0), ("B", n_el)):
            brg += f"""
[[journal_bearings]]
name = "{name}"
node = {node}
speed_rpm = [0.0]
kxx_n_m = {k_bearing!r}
kzz_n_m = {k_bearing!r}
cxx_n_s_m = 0.0
czz_n_s_m = 0.0
"""
    return f"""
[model]
name = "test beam"

[operating]
speed_rpm = {speed_rpm!r}

[[materials]]
name = "steel"
E_pa = {STEEL["E"]!r}
G_pa = {STEEL["G"]!r}
rho_kg_m3 = {STEEL["rho"]!r}

[shaft]
elements = [
{els}
]
{brg}
{disks}
{extra}
"""


@pytest.fixture
def make_model(tmp_path: Path):
    """Write TOML text to a temporary rotor.toml and load it."""
    counter = iter(range(10_000))

    def _make(text: str):
        d = tmp_path / f"m{next(counter)}"
        d.mkdir()
        (d / "rotor.toml").write_text(text)
        return load_rotor(d)

    return _make
