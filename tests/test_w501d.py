"""The shipped representative W501D-class model: SPEC §1 facts and the calibration."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from solver.calibration import calibration_table
from solver.fe.assembly import assemble_structure
from solver.fe.checks import element_length_check
from solver.fe.static import static_deflection
from solver.model.rotor import RPM, load_rotor
from solver.paths import default_model_path


@pytest.fixture(scope="module")
def model():
    return load_rotor(default_model_path())


def test_spec_facts(model):
    assert len(model.elements) == 41 and model.n_nodes == 42 and model.n_dof == 169
    assert model.length_m == pytest.approx(17.52, abs=1e-9)
    assert max(e.length_m for e in model.elements) <= 1.0
    assert assemble_structure(model).total_mass_kg == pytest.approx(48_758, rel=5e-3)
    assert model.bearing("BRG1").node == 3 and model.bearing("BRG3").node == 32
    assert model.collar_node == 22
    b2, b4 = model.bearing("BRG2").node, model.bearing("BRG4").node
    assert b2 < 22 < 32 < b4 < 41  # collar between BRG2 and BRG3, exciter overhung
    assert {u.node: u.me_kg_m for u in model.unbalances} == {6: 0.3, 37: 0.2}
    assert model.speed_rad_s == pytest.approx(3600 * RPM)
    assert model.stations["turbine_stage_1"] == 10


def test_vertical_bearings_stiffer_than_horizontal(model):
    for b in model.bearings:
        k, c = b.coefficients(model.speed_rad_s)
        assert k[1, 1] > k[0, 0]
        assert abs(k[0, 1]) < 0.1 * k[0, 0]


def test_reactions_sum_to_weight_and_balance_moments(model):
    r = static_deflection(model)
    st = assemble_structure(model)
    assert r.reactions_n[:, 1].sum() == pytest.approx(
        st.total_mass_kg * model.gravity_m_s2, rel=1e-9
    )
    np.testing.assert_allclose(r.reactions_n[:, 0], 0.0, atol=1e-6)
    assert np.all(r.reactions_n[:, 1] > 0)
    # moment balance about y = 0: Σ R_b y_b equals the first moment of the weight
    y = model.node_y_m
    yb = y[list(r.bearing_nodes)]
    shaft = sum(
        e.material.rho_kg_m3
        * np.pi
        / 4
        * (e.od_m**2 - e.id_m**2)
        * e.length_m
        * (y[i] + e.length_m / 2)
        for i, e in enumerate(model.elements)
    )
    disks = sum(d.mass_kg * y[d.node] for d in model.disks)
    assert (r.reactions_n[:, 1] * yb).sum() == pytest.approx(
        (shaft + disks) * model.gravity_m_s2, rel=1e-9
    )
    assert np.all(r.w_m[list(r.bearing_nodes)] == 0.0)


def test_element_length_criterion(model):
    chk = element_length_check(model)
    assert chk.ok.all(), chk.length_m / chk.critical_length_m


def test_calibration_against_reference(model):
    res = calibration_table(model)
    bad = [
        (r.ref.number, r.frequency_hz, r.error, r.direction, r.region) for r in res.rows if not r.ok
    ]
    assert not bad, bad
    assert res.collar.node == model.collar_node == 22
    assert res.collar.model_rad == pytest.approx(1.06e-4, rel=0.10)  # SPEC §1, gravity
    assert res.ok


#: SPEC §1: non-dimensional damping h of the reference's thrust-free modes 1–8 at 3600 rpm.
REFERENCE_H = {1: 0.03, 2: 0.04, 3: 0.05, 4: 0.06, 5: 0.13, 6: 0.16, 7: 0.27, 8: 0.06}


def test_modal_damping_against_reference(model):
    """Issue 9: h of each shape-matched mode 1–8 within ±0.03 of the reference."""
    h = {r.ref.number: r.h for r in calibration_table(model).rows}
    miss = {n: (round(h[n], 3), ref) for n, ref in REFERENCE_H.items() if abs(h[n] - ref) > 0.03}
    assert not miss, miss


def test_collar_rotation_is_read_at_the_model_collar_node(model):
    moved = calibration_table(replace(model, collar_node=18))
    assert [(c.name, c.node) for c in moved.rotations] == [("collar", 18)]
    assert moved.collar.model_rad == pytest.approx(
        calibration_table(model).collar_rotation_rad[18], rel=1e-12
    )
    with pytest.raises(ValueError, match="thrust_collar"):
        calibration_table(replace(model, collar_node=None))
