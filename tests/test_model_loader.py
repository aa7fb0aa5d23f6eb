"""Model-file validation: every error names the file, the entry and the problem."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from solver.model.rotor import load_rotor
from solver.model.tomlread import ModelError
from solver.paths import ASSETS

GOOD = (ASSETS / "examples" / "two_disk" / "rotor.toml").read_text()


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "rotor.toml"
    p.write_text(text)
    return p


CASES = [
    # (substitution: old -> new, expected entry, expected problem regex)
    (
        ("[operating]\nspeed_rpm = 3000.0", "[operating]"),
        "operating.speed_rpm",
        "missing required field",
    ),
    (
        ("length_m = 0.25, od_m", "length_m = -0.25, od_m"),
        "shaft.elements[0].length_m",
        "must be > 0",
    ),
    (
        ('name = "disc 1 (280 mm)"\nnode = 2', 'name = "disc 1 (280 mm)"\nnode = 17'),
        "disks[0].node",
        "must be <= 6",
    ),
    (
        (
            "speed_rpm = [0.0, 6000.0]\nkxx_n_m = 1.0e6",
            "speed_rpm = [6000.0, 0.0]\nkxx_n_m = 1.0e6",
        ),
        "journal_bearings[0] (left).speed_rpm",
        "strictly increasing",
    ),
    (
        ("gravity_m_s2 = 9.81", "gravity_m_s2 = 9.81\nsped_rpm = 3"),
        "operating.sped_rpm",
        "unknown key",
    ),
    (
        ("od_m = 0.05, label", "od_m = 0.05, id_m = 0.06, label"),
        "shaft.elements[0].id_m",
        "must be smaller",
    ),
    (("E_pa = 2.11e11", 'E_pa = "stiff"'), "materials[0].E_pa", "expected a number"),
    (
        ("speed_rpm = 3000.0", "speed_rpm = 9000.0"),
        "journal_bearings (left).speed_rpm",
        "outside the table",
    ),
    (
        (
            "kxx_n_m = 1.0e6\nkzz_n_m = 1.0e6\ncxx_n_s_m = 100.0",
            "kxx_n_m = [1.0e6, 2e6, 3e6]\nkzz_n_m = 1.0e6\ncxx_n_s_m = 100.0",
        ),
        "journal_bearings[0] (left).kxx_n_m",
        "expected 2 values",
    ),
    (('name = "right"', 'name = "left"'), "journal_bearings", "duplicate bearing names"),
]


@pytest.mark.parametrize("sub,entry,problem", CASES, ids=[c[1] for c in CASES])
def test_bad_file_errors_name_file_entry_problem(tmp_path, sub, entry, problem):
    old, new = sub
    assert old in GOOD, old
    p = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(ModelError) as exc:
        load_rotor(p)
    msg = str(exc.value)
    assert str(p) in msg
    assert exc.value.entry == entry, msg
    assert re.search(problem, exc.value.problem), msg


def test_unknown_material_and_missing_file(tmp_path):
    p = write(
        tmp_path,
        GOOD.replace("od_m = 0.05, label", 'od_m = 0.05, material = "unobtainium", label', 1),
    )
    with pytest.raises(ModelError, match="unknown material 'unobtainium'"):
        load_rotor(p)
    with pytest.raises(ModelError, match="file not found"):
        load_rotor(tmp_path / "nope.toml")
    (tmp_path / "bad.toml").write_text("[model\nname=")
    with pytest.raises(ModelError, match="not valid TOML"):
        load_rotor(tmp_path / "bad.toml")


def test_missing_thrust_bearing_file_is_named(tmp_path):
    p = write(tmp_path, GOOD + '\n[thrust_collar]\nnode = 3\nbearing_file = "tb.toml"\n')
    with pytest.raises(ModelError, match=r"thrust_collar.bearing_file: file not found"):
        load_rotor(p)


def test_good_file_loads_with_si_units():
    m = load_rotor(ASSETS / "examples" / "two_disk")
    assert m.n_nodes == 7 and len(m.disks) == 2 and len(m.bearings) == 2
    assert m.speed_rad_s == pytest.approx(3000 * 3.141592653589793 / 30)
    assert m.length_m == pytest.approx(1.5)
    assert m.stations["left"] == 0 and m.node_of("right") == 6


def test_node_references_resolve_alike_in_the_model_and_its_dof_map():
    """RotorModel.node_of and DofMap.node are one resolution (solver.model.rotor.resolve_node):
    an index, a digit string, a numpy integer, a station / bearing name; errors name the
    reference and the valid range."""
    import numpy as np

    from solver.fe.dofs import DofMap

    m = load_rotor(ASSETS / "examples" / "two_disk")  # 7 nodes, bearings "left"@0, "right"@6
    dofs = DofMap.of(m)
    for ref, node in ((3, 3), (" 4 ", 4), (np.int64(5), 5), ("left", 0), ("right", 6)):
        assert m.node_of(ref) == dofs.node(ref) == node
    for bad, problem in ((7, r"node 7 out of range 0\.\.6"), ("mid", r"'mid' \(stations: left")):
        for resolve in (m.node_of, dofs.node):
            with pytest.raises(ValueError, match=problem):
                resolve(bad)
