"""Craig–Bampton reduction (SPEC §6): exact identities, static exactness, convergence."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from solver.coupled import coupled_system, load_machine
from solver.fe.assembly import linear_system
from solver.linear.harmonic import dynamic_stiffness, frf, steady_response, unbalance_force
from solver.linear.mac import match_modes
from solver.linear.modal import modal_analysis
from solver.paths import default_model_path
from solver.reduction import (
    ReductionError,
    craig_bampton,
    craig_bampton_basis,
    default_masters,
    initial_coordinates,
    master_dofs,
    resolve_masters,
)
from solver.thrust import Linearization

JOURNALS = ("BRG1", "BRG2", "BRG3", "BRG4")
# Film K, C over (y, θ, ψ) of the shipped bearing at 0 kN static load (analyze_load, Reynolds),
# frozen here so that these tests exercise the reduction, not the film solver.
K_FILM_0KN = np.array(
    [[3.631e8, 7.459e6, 0.0], [7.514e6, 4.798e6, 0.0], [0.0, 0.0, 4.547e6]]
)  # N/m, N/rad, N m/m, N m/rad
C_FILM_0KN = np.array(
    [[2.475e5, 2.091e3, -9.94e1], [2.078e3, 3.337e3, 3.360e2], [0.0, -3.274e2, 3.207e3]]
)
# Max |Δf| / |Δh| over the coupled modes < 120 Hz at 40 modes, measured on two calibrations
# of the shipped W501D at 0 kN (benchmarks/reduction.py, docs/reduction.md): 1.10 % / 1.72 %
# and 0.006 / 0.014 with SPEC's 7 masters, 0.091 % / 0.063 % and 0.0010 / 0.0005 with the
# journals as masters too. With SPEC's masters the journal dampers (c ~ 1e6 N s/m) act on
# slave DOFs, so no constraint mode carries their local static deflection and the strongly
# damped modes (h 0.15–0.4) converge slowly; on masters they are statically exact. The bounds
# leave about 1.7x (calibrations of the model still move).
MAX_DF_40 = {"spec": 3e-2, "journals": 2e-3}
MAX_DH_40 = {"spec": 3e-2, "journals": 3e-3}
# Unbalance response at the running speed, journals and collar, 40 modes: measured ≤ 5.1 %
# (SPEC masters, w@BRG4, the smallest amplitude) and ≤ 0.22 % (with journals as masters).
MAX_UNBALANCE_40 = {"spec": 0.1, "journals": 1e-2}


@pytest.fixture(scope="module")
def machine():
    return load_machine(default_model_path())


@pytest.fixture(scope="module")
def op(machine):
    return linear_system(machine.rotor)


@pytest.fixture(scope="module")
def film():
    return Linearization(np.zeros(3), np.zeros(3), K_FILM_0KN, C_FILM_0KN, False, 0, 0)


@pytest.fixture(scope="module")
def full(machine, film):
    return coupled_system(machine, film)


@pytest.fixture(scope="module")
def full_modes(full):
    return modal_analysis(full, fmax_hz=120.0)


def coupled_errors(machine, op, film, full_modes, masters, n):
    """Max relative |Δf| and |Δh| of the full model's modes < 120 Hz, paired by MAC."""
    red = coupled_system(machine, film, operator=craig_bampton(op, masters, n))
    mr = modal_analysis(red, fmax_hz=200.0)
    order, mac_v = match_modes(full_modes.shapes, mr.shapes)
    assert np.all(order >= 0)
    df = np.abs(mr.frequency_hz[order] / full_modes.frequency_hz - 1)
    return df.max(), np.abs(mr.h[order] - full_modes.h).max(), mac_v.min()


def test_default_masters_are_the_spec_seven(machine):
    names = default_masters(machine)
    assert names == ("axial", "theta@22", "psi@22", "u@6", "w@6", "u@37", "w@37")
    assert default_masters(machine.rotor) == names
    extra = default_masters(machine, ("BRG3", "u@BRG1", "w@6"))  # w@6 already there
    assert extra == names + ("u@32", "w@32", "u@3")
    moved = replace(machine, rotor=replace(machine.rotor, collar_node=18))
    assert default_masters(moved)[:3] == ("axial", "theta@18", "psi@18")


def test_master_names_resolve_through_the_dof_map(op):
    d = op.dofs
    assert resolve_masters(d, ["BRG3", "theta@thrust", 5]) == (128, 129, 90, 5)
    with pytest.raises(ReductionError, match="more than once"):
        resolve_masters(d, ["u@6", 24])
    with pytest.raises(ReductionError, match="unknown node or station"):
        resolve_masters(d, ["u@nowhere"])


def test_complete_basis_is_the_full_model(machine, op, film, full, full_modes):
    """CB with every slave mode kept: H square and invertible, an exact change of
    coordinates — eigenvalues and FRF equal the full model's."""
    masters = default_masters(machine)
    n_all = op.n_dof - len(masters)
    red = coupled_system(machine, film, operator=craig_bampton(op, masters, n_all))
    assert red.basis.shape == (op.n_dof, op.n_dof)
    mr = modal_analysis(red, fmax_hz=120.0)
    assert len(mr) == len(full_modes)
    lam_f = full_modes.eigenvalues
    np.testing.assert_array_less(np.abs(mr.eigenvalues - lam_f) / np.abs(lam_f), 1e-9)
    f = np.linspace(1.0, 120.0, 60)
    ax = machine.axial_dof
    outs = [ax, *machine.thrust_dofs[1:], 4 * 32, 4 * 32 + 1]
    for inp in (ax, 4 * 6 + 1, 4 * 17):  # axial, a master lateral, a slave (BRG2 u)
        Hf = frf(full, inp, outs, f).H
        Hr = frf(red, inp, outs, f).H
        assert np.abs(Hr - Hf).max() <= 1e-9 * np.abs(Hf).max()


def test_masters_are_reduced_coordinates(machine, op):
    masters = default_masters(machine)
    red = craig_bampton(op, masters, 20)
    idx = resolve_masters(op.dofs, masters)
    n_m = len(idx)
    assert red.name == "cb:20" and red.n_dof == n_m + 20 and red.dofs == op.dofs
    assert red.M_phys is op.M
    np.testing.assert_array_equal(red.basis[list(idx)], np.eye(n_m, red.n_dof))
    assert master_dofs(red) == idx
    # the collar state (y, θ, ψ) is the first three coordinates
    np.testing.assert_array_equal(red.rows(machine.thrust_dofs), np.eye(3, red.n_dof))
    # unbalance forces act on masters: Hᵀ F is F on the master coordinates, unchanged
    F = unbalance_force(op.n_dof, machine.rotor.unbalances, op.speed_rad_s)
    f_red = red.project(F)
    np.testing.assert_array_equal(f_red[:n_m], F[list(idx)])
    np.testing.assert_array_equal(f_red[n_m:], 0.0)


@pytest.mark.parametrize("skew", [0.0, 2e7])
def test_constraint_modes_are_statically_exact(machine, op, skew):
    """(HᵀKH)_mm is the Guyan condensation K_mm − K_ms K_ss⁻¹ K_sm, also for a
    non-symmetric K (journal cross terms k_xz ≠ k_zx), and the modal block is decoupled."""
    K = op.K.copy()
    for b in machine.rotor.bearings:
        u, w = 4 * b.node, 4 * b.node + 1
        K[u, w] += skew
        K[w, u] -= skew
    op_k = replace(op, K=K)
    masters = default_masters(machine, ("BRG3",))
    basis = craig_bampton_basis(op_k, masters, 30)
    red = basis.reduce(op_k)
    m, s = list(basis.masters), list(basis.slaves)
    guyan = K[np.ix_(m, m)] - K[np.ix_(m, s)] @ np.linalg.solve(K[np.ix_(s, s)], K[np.ix_(s, m)])
    n_m = len(m)
    scale = np.abs(guyan).max()
    assert np.abs(red.K[:n_m, :n_m] - guyan).max() <= 1e-9 * scale
    # Φᵀ(K_sm + K_ss B) = 0 exactly: the modes do not load the constraint modes statically
    assert np.abs(red.K[n_m:, :n_m]).max() <= 1e-9 * scale
    # mass-normalized fixed-interface modes: the modal block of m is the identity
    np.testing.assert_allclose(red.M[n_m:, n_m:], np.eye(30), atol=1e-10)
    if skew == 0.0:
        k_modal = np.diag(red.K[n_m:, n_m:])
        np.testing.assert_allclose(np.sqrt(k_modal) / (2 * np.pi), basis.frequencies_hz)


@pytest.mark.parametrize("masters_kind", ["spec", "journals"])
def test_modal_convergence(machine, op, film, full_modes, masters_kind):
    extra = JOURNALS if masters_kind == "journals" else ()
    masters = default_masters(machine, extra)
    errs = [coupled_errors(machine, op, film, full_modes, masters, n) for n in (10, 20, 40)]
    df = [e[0] for e in errs]
    assert df[0] > df[1] > df[2], df
    assert df[2] < MAX_DF_40[masters_kind]
    assert errs[2][1] < MAX_DH_40[masters_kind]
    assert errs[2][2] > 0.95  # every mode pairs with its reduced twin by MAC


def test_reduced_matrices_keep_their_symmetries(machine, op):
    red = craig_bampton(op, default_masters(machine), 40)
    for A in (red.M, red.K):
        assert np.abs(A - A.T).max() <= 1e-12 * np.abs(A).max()
    assert np.abs(red.G + red.G.T).max() <= 1e-12 * np.abs(red.G).max()
    assert np.all(np.linalg.eigvalsh(0.5 * (red.M + red.M.T)) > 0)
    # C = C_d + Ω G is projected term by term
    assert red.G is not None and red.speed_rad_s == op.speed_rad_s
    np.testing.assert_allclose(
        red.C, red.basis.T @ op.C @ red.basis, rtol=0, atol=1e-12 * np.abs(red.C).max()
    )


def test_initial_coordinates(machine, op, film, full):
    red = craig_bampton(op, default_masters(machine), 40)
    m = list(master_dofs(red))
    rng = np.random.default_rng(1)
    x = rng.standard_normal((2, op.n_dof))
    q = initial_coordinates(red, x)
    assert q.shape == (2, red.n_dof)
    np.testing.assert_array_equal(q[:, : len(m)], x[:, m])  # masters copied exactly
    # anything in the span of H comes back exactly
    q0 = rng.standard_normal(red.n_dof)
    np.testing.assert_allclose(initial_coordinates(red, red.expand(q0)), q0, atol=1e-9)
    # a physical static line under forces on the masters (here with the film on the
    # collar masters): the constraint modes reproduce it, x = H [x_m; 0]
    f = np.zeros(op.n_dof)
    f[m[0]], f[m[1]], f[m[4]] = 1e5, 2e4, -3e5  # F_y, M_x and a force on w@6
    x_static = np.linalg.solve(full.K, f)
    q_static = initial_coordinates(red, x_static)
    assert np.abs(q_static[len(m) :]).max() <= 1e-9 * np.abs(q_static).max()
    np.testing.assert_allclose(red.expand(q_static), x_static, atol=1e-12 * np.abs(x_static).max())


@pytest.mark.parametrize("masters_kind", ["spec", "journals"])
def test_reduced_unbalance_response(machine, op, film, full, masters_kind):
    """The same forcing through Hᵀ and back through H (steady state at the running speed)."""
    extra = JOURNALS if masters_kind == "journals" else ()
    red = craig_bampton(op, default_masters(machine, extra), 40)
    red = coupled_system(machine, film, operator=red)
    F = unbalance_force(op.n_dof, machine.rotor.unbalances, op.speed_rad_s)
    Xf = steady_response(dynamic_stiffness(full, op.speed_rad_s), F)
    Xr = red.expand(steady_response(dynamic_stiffness(red, op.speed_rad_s), red.project(F)))
    dofs = [d for b in machine.rotor.bearings for d in (4 * b.node, 4 * b.node + 1)]
    dofs += list(machine.thrust_dofs)
    err = np.abs(Xr[dofs] - Xf[dofs]) / np.abs(Xf[dofs])
    assert err.max() < MAX_UNBALANCE_40[masters_kind], err


def test_clear_errors(machine, op):
    with pytest.raises(ReductionError, match="axial DOF has no stiffness"):
        craig_bampton(op, ["theta@22", "psi@22", "u@6", "w@6"], 10)
    with pytest.raises(ReductionError, match="slave partition has 162 modes"):
        craig_bampton(op, default_masters(machine), 200)
    red = craig_bampton(op, default_masters(machine), 10)
    with pytest.raises(ReductionError, match="already reduced"):
        craig_bampton(red, default_masters(machine), 10)
    with pytest.raises(ValueError, match="differs"):
        coupled_system(machine, None, speed_rad_s=1.0, operator=red)


def test_docs_example_runs():
    """The Python example of docs/reduction.md (STYLE: examples are documentation CI runs)."""
    text = (Path(__file__).resolve().parent.parent / "docs" / "reduction.md").read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    exec(compile(blocks[0], "reduction.md", "exec"), {})
