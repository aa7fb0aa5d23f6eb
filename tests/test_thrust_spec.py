"""Thrust-bearing model file: loader validation, viscosity law, pad inertia."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from solver.model.tomlread import ModelError
from solver.paths import default_model_path
from solver.thrust import load_thrust_bearing
from solver.thrust import viscosity as visc

SHIPPED = default_model_path() / "thrust_bearing.toml"


def test_shipped_file_loads_from_file_or_directory():
    a = load_thrust_bearing(SHIPPED)
    b = load_thrust_bearing(default_model_path())
    assert a == b
    assert a.direct.n_pads == 11 and a.reverse.n_pads == 18  # SPEC §3
    assert a.clearance_m == pytest.approx(350e-6)
    assert a.collar_outer_radius_m == pytest.approx(0.2)
    assert a.direct.pivot_fraction == pytest.approx(0.6)


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "thrust_bearing.toml"
    p.write_text(text)
    return p


@pytest.mark.parametrize(
    "old,new,entry",
    [
        ("pad_thickness_m = 0.030", "pad_thickness_m = 0.03\npad_thicknes_m = 0.03",
         "direct.pad_thicknes_m"),  # a typo is an unknown key, not a silent default
        ("inner_radius_m = 0.140", "inner_radius_m = 0.25", "direct.inner_radius_m"),
        ("\nouter_radius_m = 0.200", "\nouter_radius_m = 0.300", "direct.outer_radius_m"),
        ("pad_arc_deg = 29.7", "pad_arc_deg = 40.0", "direct.pad_arc_deg"),
        ("pivot_fraction = 0.6 ", "pivot_fraction = 0.4 ", "direct.pivot_fraction"),
        ("total_clearance_m = 350e-6", "total_clearance_m = -1.0", "bearing.total_clearance_m"),
        ('temperature_mode = "linear"', 'temperature_mode = "hot"', "oil.temperature_mode"),
        ("kinematic_viscosities_cst = [46.0, 6.8]", "kinematic_viscosities_cst = [6.8, 46.0]",
         "oil.kinematic_viscosities_cst"),
        ("radial_intervals = 20", "radial_intervals = 1", "grid.radial_intervals"),
    ],
)  # fmt: skip
def test_bad_files_raise_model_errors_naming_the_entry(tmp_path, old, new, entry):
    text = SHIPPED.read_text()
    assert old in text
    p = _write(tmp_path, text.replace(old, new, 1))
    with pytest.raises(ModelError) as exc:
        load_thrust_bearing(p)
    assert exc.value.entry == entry
    assert str(p) in str(exc.value)


def test_missing_file_and_missing_table(tmp_path):
    with pytest.raises(ModelError, match="file not found"):
        load_thrust_bearing(tmp_path / "nope.toml")
    text = SHIPPED.read_text()
    p = _write(tmp_path, text[: text.index("[reverse]")])
    with pytest.raises(ModelError) as exc:
        load_thrust_bearing(p)
    assert exc.value.entry == "reverse"


def test_walther_law_reproduces_its_points_and_the_spec_value():
    a, b = visc.walther_coefficients(40.0, 32.0, 100.0, 5.4)
    assert visc.kinematic_viscosity_cst(40.0, a, b) == pytest.approx(32.0, rel=1e-12)
    assert visc.kinematic_viscosity_cst(100.0, a, b) == pytest.approx(5.4, rel=1e-12)
    # SPEC §3: nu ~ 15.2 cSt at 60 °C, mu ~ 0.013 Pa s, rho 845 kg/m^3
    assert visc.kinematic_viscosity_cst(60.0, a, b) == pytest.approx(15.2, rel=0.02)
    spec = load_thrust_bearing(SHIPPED)
    oil = spec.oil
    # SPEC §3 allows ISO VG 32 or 46 class: nu(40 °C) within ISO 3448's +-10 % of a grade
    assert oil.t1_c == 40.0
    assert any(abs(oil.nu_t1_cst / g - 1.0) <= 0.10 for g in (32.0, 46.0))
    a, b = visc.walther_coefficients(oil.t1_c, oil.nu_t1_cst, oil.t2_c, oil.nu_t2_cst)
    nu_mean = visc.kinematic_viscosity_cst(oil.mean_temperature_c, a, b) * 1e-6
    rho_mean = visc.density_kg_m3(
        oil.mean_temperature_c, oil.density_ref_kg_m3, oil.density_ref_temperature_c,
        oil.density_alpha_per_k,
    )  # fmt: skip
    assert oil.mean_viscosity_pa_s == pytest.approx(rho_mean * nu_mean, rel=1e-9)
    assert 0.011 < oil.mean_viscosity_pa_s < 0.021  # VG 32 .. VG 46 at the mean 60 °C
    t = np.linspace(30, 110, 9)
    assert np.all(np.diff(spec.oil.viscosity_pa_s(t)) < 0)


def test_pad_inertia_matches_the_closed_form():
    """J about the pivot line on the back face of a solid sector of thickness t:
    rho t (r_o^4 - r_i^4)/4 * int sin^2 + rho t^3/3 * area."""
    spec = load_thrust_bearing(SHIPPED)
    for s in spec.sides:
        t, ri, ro = s.thickness_m, s.r_inner_m, s.r_outer_m
        a1 = -s.pivot_fraction * s.arc_rad
        a2 = (1 - s.pivot_fraction) * s.arc_rad

        def isin2(x):
            return x / 2 - math.sin(2 * x) / 4

        j = s.density_kg_m3 * (
            t * (ro**4 - ri**4) / 4 * (isin2(a2) - isin2(a1)) + t**3 / 3 * s.pad_area_m2
        )
        assert s.computed_inertia_kg_m2() == pytest.approx(j, rel=1e-4)
        assert s.pad_inertia_kg_m2 == s.computed_inertia_kg_m2()
