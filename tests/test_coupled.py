"""Coupled rotor + thrust bearing: equilibrium, linearized model, load sweep (SPEC §4)."""

from __future__ import annotations

import json
import math
import tomllib

import numpy as np
import pytest

from solver.cli.main import main
from solver.coupled import (
    analyze_load,
    coupled_equilibrium,
    coupled_system,
    hinged_context,
    load_machine,
    load_sweep,
)
from solver.fe.assembly import linear_system
from solver.linear.modal import modal_analysis
from solver.paths import default_model_path
from solver.thrust import Linearization, static_equilibrium
from solver.thrust.equilibrium import axial_frequency


def rotor_mass_from_file(model_dir) -> float:
    """Σ ρ π/4 (od² − id²) L over the shaft elements (mass diameters) + Σ disc masses,
    read straight from ``rotor.toml`` (docs/model_format.md), without the loader."""
    d = tomllib.loads((model_dir / "rotor.toml").read_text())
    rho = {mat["name"]: mat["rho_kg_m3"] for mat in d["materials"]}
    first = d["materials"][0]["name"]
    shaft = sum(
        rho[e.get("material", first)]
        * math.pi / 4 * (e["od_m"] ** 2 - e.get("id_m", 0.0) ** 2)
        * e["length_m"]
        for e in d["shaft"]["elements"]
    )  # fmt: skip
    return shaft + sum(disk.get("mass_kg", 0.0) for disk in d.get("disks", []))


@pytest.fixture(scope="module")
def machine():
    return load_machine(default_model_path())


@pytest.fixture(scope="module")
def ctx(machine):
    return hinged_context(machine)


@pytest.fixture(scope="module")
def p200(machine, ctx):
    return analyze_load(machine, -200e3, context=ctx)


def test_equilibrium_satisfies_the_coupled_equations(machine, ctx, p200):
    eq = p200.equilibrium
    st = ctx.structure
    n_lat = 4 * st.n_nodes
    f = ctx.W.copy()
    a, b = ctx.collar_dofs
    f[a] += eq.mx_nm
    f[b] += eq.mz_nm
    r = st.K[:n_lat, :n_lat] @ eq.q[:n_lat] - f[:n_lat]
    np.testing.assert_allclose(r[ctx.statics.free], 0.0, atol=1e-6 * np.abs(f).max())
    assert eq.fy_n == pytest.approx(200e3, rel=1e-8)  # F_s + F_y = 0
    assert eq.theta_rad == pytest.approx(eq.q[a], abs=1e-10)
    assert eq.psi_rad == pytest.approx(eq.q[b], abs=1e-10)
    # the film moment is restoring: it reduces the gravity tilt of the collar
    assert np.sign(eq.mx_nm) == -np.sign(eq.theta_rad)
    assert abs(eq.theta_rad) < abs(ctx.q0[a])
    # the thrust bearing adds moments, not vertical force: reactions still carry the weight
    assert eq.reactions_n[:, 1].sum() == pytest.approx(
        st.total_mass_kg * machine.rotor.gravity_m_s2, rel=1e-9
    )


def test_large_load_matches_bearing_only_equilibrium(machine, p200):
    eq = p200.equilibrium
    omega = machine.rotor.speed_rad_s
    same_tilt = static_equilibrium(machine.thrust, -200e3, omega, eq.theta_rad, eq.psi_rad)
    assert eq.y_m == pytest.approx(same_tilt.y_m, abs=1e-9)
    tilt_free = static_equilibrium(machine.thrust, -200e3, omega)
    assert eq.y_m == pytest.approx(tilt_free.y_m, rel=0.02)


def test_coupled_K_nonsymmetric_exactly_at_the_bearing(machine, p200):
    sys0 = linear_system(machine.rotor)
    K, C = p200.system.K, p200.system.C
    asym = np.abs(K - K.T) > 1e-9 * np.abs(K).max()
    asym0 = np.abs(sys0.K - sys0.K.T) > 1e-9 * np.abs(K).max()
    assert not asym0.any()  # journal cross terms are symmetric in this model
    idx = set(machine.thrust_dofs)
    rows, cols = np.nonzero(asym)
    assert rows.size > 0
    assert set(rows) <= idx and set(cols) <= idx
    # the film adds stiffness and damping only where it acts: the collar tilts and axial DOF
    outside = np.ones(K.shape, bool)
    outside[np.ix_(list(idx), list(idx))] = False
    assert not (K - sys0.K)[outside].any() and not (C - sys0.C)[outside].any()


def synthetic_film(K3, C3=None) -> Linearization:
    """A film linearization with given 3 x 3 K, C over (y, θ, ψ), rows (F_y, M_x, M_z)."""
    C3 = np.zeros((3, 3)) if C3 is None else np.asarray(C3, float)
    return Linearization(np.zeros(3), np.zeros(3), np.asarray(K3, float), C3, False, 0, 0)


def test_synthetic_axial_film_is_a_rigid_rotor_on_a_spring(machine):
    """K_yy = k, C_yy = c only: the axial DOF is ``m ÿ + c ẏ + k y = 0`` with m the rotor's
    mass, decoupled from bending: static y = F/k; λ = ω_n(−ζ ± i√(1 − ζ²))."""
    m = rotor_mass_from_file(default_model_path())
    wn, zeta = 2 * np.pi * 30.0, 0.1  # chosen: 30 Hz, 10 % damping
    k, c = m * wn**2, 2 * zeta * m * wn
    sys = coupled_system(machine, synthetic_film(np.diag([k, 0, 0]), np.diag([c, 0, 0])))
    f = np.zeros(sys.n_dof)
    f[machine.axial_dof] = 1.0  # 1 N axial
    x = np.linalg.solve(sys.K, f)
    assert x[machine.axial_dof] == pytest.approx(1 / k, rel=1e-12)
    assert np.abs(np.delete(x, machine.axial_dof)).max() < 1e-12 / k
    modes = modal_analysis(sys, n_modes=16)
    exact = wn * (-zeta + 1j * np.sqrt(1 - zeta**2))
    j = int(np.argmin(np.abs(modes.eigenvalues - exact)))
    assert modes.eigenvalues[j] == pytest.approx(exact, rel=1e-9)
    assert modes.direction[j] == "axial" and modes.axial_participation[j] > 1 - 1e-9


@pytest.mark.parametrize("row, col", [(1, 0), (0, 1), (2, 0), (0, 2)])
def test_film_cross_coupling_acts_as_a_load_on_the_other_motion(machine, row, col):
    """One cross term of the film (F = F0 − K Δq): K[i, y] = b makes an axial displacement y
    load the shaft with the collar moment −b y; K[y, j] = a makes a collar tilt q_j load the
    rotor axially with −a q_j. With K_yy = k, superposition on the thrust-free rotor gives
    the coupled static response to a unit load on the driving DOF exactly."""
    k, b = 2.0e9, 3.0e7
    K3 = np.diag([k, 0.0, 0.0])
    K3[row, col] = b
    sys = coupled_system(machine, synthetic_film(K3))
    dofs = machine.thrust_dofs
    ax = n_lat = machine.axial_dof  # the axial DOF follows the 4 n lateral DOFs
    K_lat = linear_system(machine.rotor).K[:n_lat, :n_lat]  # thrust-free shaft + bearings
    f = np.zeros(sys.n_dof)
    f[dofs[col]] = 1.0
    x = np.linalg.solve(sys.K, f)
    expect = np.zeros(sys.n_dof)
    if col == 0:  # unit axial force: y = 1/k, the moment −b y bends the shaft
        expect[ax] = 1 / k
        m = np.zeros(n_lat)
        m[dofs[row]] = -b / k
        expect[:n_lat] = np.linalg.solve(K_lat, m)
    else:  # unit collar moment: the shaft tilts as without film, the film pushes axially
        m = np.zeros(n_lat)
        m[dofs[col]] = 1.0
        expect[:n_lat] = np.linalg.solve(K_lat, m)
        expect[ax] = -b * expect[dofs[col]] / k
    np.testing.assert_allclose(x, expect, rtol=1e-9, atol=1e-12 * np.abs(expect).max())


def test_removing_the_bearing_recovers_thrust_free_modes(machine, p200):
    zero = Linearization(
        p200.linearization.q0, np.zeros(3), np.zeros((3, 3)), np.zeros((3, 3)), False, 0, 0
    )
    a = modal_analysis(coupled_system(machine, zero), n_modes=12)
    b = modal_analysis(linear_system(machine.rotor), n_modes=12)
    np.testing.assert_allclose(a.eigenvalues, b.eigenvalues, rtol=1e-10)
    assert np.all(a.axial_participation == 0)


def test_axial_mode_matches_rigid_rotor_on_the_film(machine, p200):
    for p in (p200, analyze_load(machine, 0.0)):
        K, C = p.linearization.K, p.linearization.C
        m = p.system.M[machine.axial_dof, machine.axial_dof]
        assert m == pytest.approx(rotor_mass_from_file(default_model_path()), rel=1e-12)
        fd, zeta, fn = axial_frequency(K[0, 0], C[0, 0], m)
        assert p.modes.direction[p.axial_mode] == "axial"
        assert p.modes.axial_participation[p.axial_mode] > 0.95
        assert p.axial_frequency_hz == pytest.approx(fd, rel=0.03)  # weak coupling
        assert p.axial_frequency_hz == pytest.approx(fn, rel=0.06)
        assert p.axial_h == pytest.approx(zeta, rel=0.10)


def test_continuation_is_path_independent(machine, ctx):
    direct = coupled_equilibrium(machine, -60e3, context=ctx)
    down = None
    for F in (0.0, -30e3, -60e3):
        down = coupled_equilibrium(machine, F, start=down, context=ctx)
    up = None
    for F in (-120e3, -90e3, -60e3):
        up = coupled_equilibrium(machine, F, start=up, context=ctx)
    for e in (down, up):
        assert e.y_m == pytest.approx(direct.y_m, abs=1e-10)
        assert e.theta_rad == pytest.approx(direct.theta_rad, abs=1e-11)


def test_load_sweep_tracks_modes_and_axial_frequency(machine):
    loads = np.array([-200e3, -100e3, -20e3, 0.0, 50e3])
    sw = load_sweep(machine, loads)
    np.testing.assert_array_equal(sw.load_n, np.sort(loads))
    assert np.all(np.diff(sw.y_m) > 0)  # S-curve is monotonic
    # axial frequency: stiff at high load, softest near zero load (SPEC §3/§4)
    assert sw.axial_frequency_hz[0] > 2.5 * sw.axial_frequency_hz[2]
    # tracks open where a mode enters the lowest 12 and close where it leaves (issue 9)
    assert sw.frequency_hz.shape[0] == 5 and sw.frequency_hz.shape[1] >= 12
    assert np.all(np.isfinite(sw.frequency_hz).sum(axis=1) >= 12)
    # weak coupling: a track that stays lateral keeps its frequency within a few % over the
    # whole load range; a tracking error (swapped modes) would jump between branches
    full = np.all(np.isfinite(sw.frequency_hz), axis=0)
    lateral = full & (np.nanmax(sw.axial_participation, axis=0) < 0.05)
    assert lateral.sum() >= 8
    f = sw.frequency_hz[:, lateral]
    assert np.max(np.abs(f / np.median(f, axis=0) - 1)) < 0.03
    assert set(sw.timings_s) == {"equilibrium", "linearization", "modes", "unbalance"}


def test_alternative_collar_node(machine):
    m18 = load_machine(default_model_path(), collar_node=18)
    e22 = coupled_equilibrium(machine, 0.0)
    e18 = coupled_equilibrium(m18, 0.0)
    assert abs(e18.theta_rad) > abs(e22.theta_rad)  # SPEC §1: larger tilt at node 18


def run_json(capsys, *argv):
    assert main([*argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.slow  # four coupled CLI runs, two of them load sweeps
def test_cli_contracts(capsys, tmp_path):
    d = run_json(capsys, "equilibrium", "--load-kn", "-100")
    assert {"load_n", "y_m", "theta_rad", "psi_rad", "mx_nm", "mz_nm", "reactions"} <= set(d)
    assert d["load_n"] == -100e3 and len(d["pads"]) == 29
    d = run_json(
        capsys, "load-sweep", "--n-loads", "3", "--load-min-kn", "-100", "--load-max-kn", "20"
    )
    pts = d["points"]
    assert [p["load_n"] for p in pts] == [-100e3, -40e3, 0.0, 20e3]  # 0 kN added for continuation
    for p in pts:
        assert {"load_n", "y_m", "theta_rad", "psi_rad", "axial_frequency_hz", "modes"} <= set(p)
        assert {"frequency_hz", "h", "direction", "axial_participation"} <= set(p["modes"][0])
        assert np.array(p["K"]).shape == (3, 3)
    d = run_json(capsys, "modes", "--load-kn", "-200")
    assert d["thrust_bearing"] and max(m["axial_participation"] for m in d["modes"]) > 0.9
    assert "axial" in [m["direction"] for m in d["modes"]]
    d = run_json(
        capsys, "frf", "--load-kn", "0", "--in", "axial", "--out", "axial", "--fmax-hz", "40"
    )
    assert d["peaks_hz"] and d["thrust_bearing"]
    assert (
        main(
            [
                "load-sweep",
                "--n-loads",
                "2",
                "--load-min-kn",
                "-50",
                "--load-max-kn",
                "0",
                "--plot",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert (tmp_path / "sensitivity_stability_maps.png").is_file()
    capsys.readouterr()
