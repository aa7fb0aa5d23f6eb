"""The ``similarity`` force model (docs/similarity.md): the reduction is exact on the shipped
pad solver, a small table built here reproduces the Reynolds solver, so do the shipped
tables, and the model keeps the force-model contract."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest
from conftest import evaluation_paths

from solver._blas import single_thread_blas
from solver.forces import ForceModel, fd_jacobian, fd_steps, make_force_model
from solver.forces import similarity as sim
from solver.forces._similarity_build import bearing_hash, build_tables
from solver.forces._similarity_table import pad_variables
from solver.forces.similarity import SimilarityError, SimilarityForceModel, default_path, load
from solver.paths import default_model_path
from solver.status import Status
from solver.thrust import evaluate_many, load_thrust_bearing, pad
from solver.thrust.bearing import side_grid

OMEGA = 3600 * math.pi / 30


@pytest.fixture(scope="module")
def spec():
    return load_thrust_bearing(default_model_path())


@pytest.fixture(scope="module")
def shipped(spec):
    return load(spec)


path = evaluation_paths(sim)  # a test with this fixture runs on each evaluation path


def _solve(spec, side, planes, omega):
    with single_thread_blas():
        return pad.solve_pads(side_grid(spec, side), planes, omega, spec.oil.viscosity_along_arc)


def _pad_planes(side, rng, n):
    """Random loaded pads: pivot film 30-150 µm, radial slope, tangential slope and small
    squeeze rates (a pad far from unloading has one tilt equilibrium)."""
    r_m, r_o = side.pivot_radius_m, side.r_outer_m
    h_p = rng.uniform(30e-6, 150e-6, n)
    g_xi = rng.uniform(-2.0, 0.4, n) * h_p / r_o
    g_eta = rng.uniform(-1.0, 1.0, n) * h_p / r_o
    rates = rng.uniform(-0.2, 0.2, (3, n)) * OMEGA * h_p
    g_xid, g_etad = rates[1] / r_o, rates[2] / r_o
    return (h_p - g_xi * r_m, g_xi, g_eta, rates[0] - g_xid * r_m, g_xid, g_etad)


@pytest.mark.parametrize("side_name", ["direct", "reverse"])
def test_reduction_is_exact_on_the_pad_solver(spec, side_name):
    """W h² is invariant under h -> λh (films, slopes and rates scaled together), the tilt
    scales with λ and absorbs any tangential slope, and at fixed rates/Ω the load scales
    with Ω: the pad is a function of the four table variables (SPEC §7.5)."""
    side = getattr(spec, side_name)
    rng = np.random.default_rng(7)
    planes = _pad_planes(side, rng, 12)
    base = _solve(spec, side, planes, OMEGA)
    lam, kappa = 2.0, 0.6
    g_eta2 = rng.uniform(-1.0, 1.0, 12) * lam * (planes[0] + planes[1] * side.pivot_radius_m)
    g_eta2 /= side.r_outer_m
    scaled = tuple(lam * a for a in planes)
    scaled = scaled[:2] + (g_eta2,) + scaled[3:]
    s2 = _solve(spec, side, scaled, OMEGA)
    slow = planes[:3] + tuple(kappa * a for a in planes[3:])
    s3 = _solve(spec, side, slow, kappa * OMEGA)
    assert base.converged.all() and s2.converged.all() and s3.converged.all()
    assert np.all(base.load_n > 0)
    np.testing.assert_allclose(s2.load_n * lam**2, base.load_n, rtol=1e-6)
    np.testing.assert_allclose(s2.s_xi * lam**2, base.s_xi, rtol=1e-6)
    np.testing.assert_allclose(s2.beta + g_eta2, lam * (base.beta + planes[2]), rtol=1e-6)
    np.testing.assert_allclose(s2.min_film_m, lam * base.min_film_m, rtol=1e-6)
    np.testing.assert_allclose(s3.load_n, kappa * base.load_n, rtol=1e-6)
    np.testing.assert_allclose(s3.beta, base.beta, rtol=1e-6)
    # the table variables see none of the three changes
    r = (side.pivot_radius_m, side.r_outer_m)
    h1, x1 = pad_variables(*r, planes, OMEGA)
    h2, x2 = pad_variables(*r, scaled, OMEGA)
    _, x3 = pad_variables(*r, slow, kappa * OMEGA)
    np.testing.assert_allclose(h2, lam * h1, rtol=1e-12)
    np.testing.assert_allclose(x2, x1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(x3, x1, rtol=1e-12, atol=1e-15)


def _states(rng, n, *, y_max=120e-6, tilt=1e-4, rates=0.0):
    q = np.zeros((n, 6))
    q[:, 0] = rng.uniform(-y_max, y_max, n)
    q[:, 1:3] = rng.uniform(-tilt, tilt, (n, 2))
    q[:, 3:] = rng.uniform(-rates, rates, (n, 3))
    return q


@pytest.mark.parametrize(
    ("resolution", "ranges", "rates", "tol"),
    [
        # static states: the rate axes only need the node 0 (tiny ranges)
        ((12, 2, 2, 2), {"squeeze": (-1e-3, 1e-3), "slope_rate_xi": (-1e-3, 1e-3),
                         "slope_rate_eta": (-1e-3, 1e-3)}, 0.0, 1e-3),
        # slow squeeze (|ḣ_p/(Ω h_p)| < 1): 9 squeeze nodes
        ((10, 9, 2, 3), {"squeeze": (-1.5, 1.5), "slope_rate_xi": (-0.3, 0.3),
                         "slope_rate_eta": (-0.3, 0.3)}, 0.01, 0.02),
    ],
)  # fmt: skip
def test_a_small_table_built_here_reproduces_reynolds(spec, resolution, ranges, rates, tol):
    built = build_tables(spec, resolution, show_progress=False, ranges=ranges)
    model = SimilarityForceModel.from_tables(spec, built.tables, built.metadata)
    q = _states(np.random.default_rng(11), 8, rates=rates)
    ref = evaluate_many(spec, q, OMEGA)
    fb = model.evaluate(q, OMEGA)
    assert fb.ok.all() and not ref.failed.any()
    err = np.abs(fb.forces - ref.forces).max(axis=0) / np.abs(ref.forces).max(axis=0)
    assert np.all(err < tol), err  # M_x, M_z come from the pads' slopes alone


@pytest.fixture(scope="module")
def fresh_reynolds(spec):
    """States not in any table (random, seeded), clearance ends included, and Reynolds."""
    rng = np.random.default_rng(20261216)
    q = _states(rng, 10, y_max=150e-6, tilt=6e-5, rates=0.0)
    q[:, 3] = rng.uniform(-0.2, 0.2, 10)
    q[:, 4:] = rng.uniform(-0.1, 0.1, (10, 2))
    q[:2, 0] = [-145e-6, 140e-6]
    return q, evaluate_many(spec, q, OMEGA)


def test_shipped_tables_reproduce_fresh_reynolds_states(path, shipped, fresh_reynolds):
    """States not in any table (random, seeded), clearance ends included."""
    q, ref = fresh_reynolds
    fb = shipped.evaluate(q, OMEGA)
    ok = ~ref.failed
    assert ok.sum() >= 8 and np.array_equal(fb.ok[ok], ok[ok])
    span = np.ptp(ref.forces[ok], axis=0)
    err = np.abs(fb.forces[ok] - ref.forces[ok]) / span
    assert np.all(err < 2e-3), err  # SPEC-style error relative to the set's range
    rel = np.abs(fb.forces[ok, 0] - ref.fy_n[ok]) / np.abs(ref.fy_n[ok])
    assert np.median(rel) < 0.01, rel  # the worst lie near a pad's unloading (the kink)


def test_speed_enters_through_the_scales_only(path, shipped):
    """F(q with rates × κ, κΩ) = κ F(q, Ω) by construction: every speed is served."""
    q = _states(np.random.default_rng(3), 6, rates=0.05)
    f1 = shipped.evaluate(q, OMEGA)
    kappa = 0.75
    q2 = q.copy()
    q2[:, 3:] *= kappa
    f2 = shipped.evaluate(q2, kappa * OMEGA)
    assert f1.ok.all() and f2.ok.all()
    np.testing.assert_allclose(f2.forces, kappa * f1.forces, rtol=1e-9)


def test_contract_shapes_order_and_signs(path, spec, shipped):
    assert isinstance(shipped, ForceModel) and shipped.name == "similarity"
    assert isinstance(make_force_model("similarity", spec), SimilarityForceModel)
    one = shipped.evaluate([-100e-6, 0.0, 0.0, 0.0, 0.0, 0.0], OMEGA)
    assert one.forces.shape == (1, 3) and one.ok.all()
    assert one.forces[0, 0] > 0  # thin direct film pushes +y
    tilted = shipped.evaluate(np.array([[0.0, 1e-4, 0.0]]), OMEGA)  # rates omitted: zero
    assert tilted.forces.shape == (1, 3) and tilted.forces[0, 1] < 0  # restoring M_x
    many = shipped.evaluate(_states(np.random.default_rng(1), 5), OMEGA, jacobian=True)
    assert many.forces.shape == (5, 3) and many.jacobian.shape == (5, 3, 6)
    assert many.min_film_m.shape == (5,) and many.counters["evaluations"] == 5


def test_outside_the_tables_is_nan_and_named(path, shipped):
    q = np.array([
        [165e-6, 0.0, 0.0, 0.0, 0.0, 0.0],  # beyond the barrel's |y|
        [-150e-6, 0.0, 0.0, 0.3, 0.0, 0.0],  # fine at 3600 rpm; at 200 rpm: squeeze too fast
    ])  # fmt: skip
    fb = shipped.evaluate(q, OMEGA)
    assert fb.status[0] is Status.OUTSIDE_DOMAIN and np.isnan(fb.forces[0]).all()
    assert "|y|" in fb.messages[0]
    assert fb.status[1] is Status.OK
    slow = shipped.evaluate(q, 200 * math.pi / 30)
    assert slow.status[1] is Status.OUTSIDE_DOMAIN and np.isnan(slow.forces[1]).all()
    assert "squeeze" in slow.messages[1]
    stopped = shipped.evaluate(q[1], 0.0)
    assert stopped.status[0] is Status.OUTSIDE_DOMAIN


def test_film_failure_near_the_wall_agrees_with_reynolds(path, spec, shipped):
    # collar edge 7 µm inside the barrel; the tilted pads' trailing films go below 5 µm
    y = -150e-6
    tilt = (0.5 * spec.clearance_m - abs(y) - 7e-6) / spec.collar_outer_radius_m
    q = np.array([[y, tilt, 0.0, 0.0, 0.0, 0.0], [y, 0.0, 0.0, 0.0, 0.0, 0.0]])
    fb = shipped.evaluate(q, OMEGA)
    ref = evaluate_many(spec, q, OMEGA)
    assert ref.failed[0] and not ref.failed[1]
    assert fb.status[0] is Status.FILM_FAILURE and np.isnan(fb.forces[0]).all()
    assert "minimum film" in fb.messages[0]
    assert fb.status[1] is Status.OK
    np.testing.assert_allclose(fb.min_film_m, ref.min_film_m, rtol=0.05)


@pytest.fixture(scope="module")
def jacobian_states(spec):
    """Four moving states and the Reynolds solver's central-difference Jacobian there."""
    q = _states(np.random.default_rng(5), 4, rates=0.05)
    steps = fd_steps(spec.collar_outer_radius_m)
    return q, fd_jacobian(make_force_model("reynolds", spec), q, OMEGA, steps)[0]


def test_analytic_jacobian_is_the_interpolants_derivative(path, spec, shipped, jacobian_states):
    q, J_rey = jacobian_states
    fb = shipped.evaluate(q, OMEGA, jacobian=True)
    steps = fd_steps(spec.collar_outer_radius_m)
    J_fd, codes, _ = fd_jacobian(shipped, q, OMEGA, 0.1 * steps)  # float32 tables: not smaller
    assert (codes == 0).all()
    row = np.abs(J_fd).max(axis=2, keepdims=True)  # per state and force, over the state
    assert np.all(np.abs(fb.jacobian - J_fd) <= 1e-3 * row)
    # and it is the bearing's: all 18 terms against the Reynolds solver's central differences
    assert np.all(np.abs(fb.jacobian - J_rey) <= 0.03 * row)


def test_refuses_tables_of_another_bearing(spec, tmp_path):
    other = tmp_path / "thrust_bearing.toml"
    shutil.copy(spec.source, other)
    other.write_text(other.read_text() + "\n# a changed file\n")
    spec2 = load_thrust_bearing(other)
    with pytest.raises(SimilarityError) as err:
        load(spec2, path=default_path(spec))
    msg = str(err.value)
    assert bearing_hash(spec) in msg and bearing_hash(spec2) in msg
    with pytest.raises(SimilarityError, match="other solver settings"):
        load(spec.with_grid(10, 16))
    with pytest.raises(SimilarityError, match="no similarity tables"):
        load(spec, path=tmp_path / "missing.npz")


def test_batches_and_single_states_agree(path, spec, shipped):
    """Large batches and single states take different code paths (sorting network and
    film bound vs argsort and row-by-row films): same answers."""
    q = np.vstack([_states(np.random.default_rng(9), 80, y_max=150e-6, rates=0.1),
                       _states(np.random.default_rng(10), 20, y_max=60e-6, tilt=4e-4,
                               rates=0.3)])  # fmt: skip
    big = shipped.evaluate(q, OMEGA, jacobian=True)
    assert q.shape[0] * spec.n_pads > 2048  # the batch path
    for i in range(0, len(q), 7):
        one = shipped.evaluate(q[i], OMEGA, jacobian=True)
        assert one.codes[0] == big.codes[i]
        np.testing.assert_allclose(one.min_film_m[0], big.min_film_m[i], rtol=1e-12)
        if one.ok[0]:
            np.testing.assert_allclose(one.forces[0], big.forces[i], rtol=1e-6, atol=1e-6)
            np.testing.assert_allclose(one.jacobian[0], big.jacobian[i], rtol=1e-6, atol=1e-3)


def test_one_matrix_product_gives_the_table_variables(shipped):
    """The model's variables (a linear map probed from film.pad_planes) are pad_variables'."""
    q = _states(np.random.default_rng(4), 6, rates=0.2)
    pads = shipped._pads
    h_p, x = pads.variables(q, OMEGA)
    h_ref, x_ref = pad_variables(pads.r_m, pads.r_o, pads.planes(q), OMEGA)
    np.testing.assert_allclose(h_p, h_ref, rtol=1e-12)
    np.testing.assert_allclose(x, x_ref, rtol=1e-9, atol=1e-12)


def test_build_command_is_reproducible(spec, tmp_path, capsys):
    from solver.forces.similarity import main

    paths = [tmp_path / "a.npz", tmp_path / "b.npz"]
    for p in paths:
        assert main(["build", "--out", str(p), "--resolution", "3,2,2,2"]) == 0
    assert "pad solves" in capsys.readouterr().out
    a, b = (load(spec, path=p) for p in paths)
    for ta, tb in zip(a.tables, b.tables, strict=True):
        np.testing.assert_array_equal(ta.values, tb.values)  # deterministic
    meta = json.loads(paths[0].with_suffix(".json").read_text())
    assert meta["bearing_sha256"] == bearing_hash(spec) == a.metadata["bearing_sha256"]
    assert meta["resolution"] == [3, 2, 2, 2] and "build" in meta["command"]


def _mixed_states(spec, n, seed):
    """Barrel states of every kind: uniform (moving: pads unloaded by a separating squeeze,
    some with the start tilt outside the solver's bracket), static (table variables on the
    nodes at zero rate), near the wall (film failures), outside the barrel."""
    rng = np.random.default_rng(seed)
    R, e = spec.collar_outer_radius_m, 0.5 * spec.clearance_m
    q = np.zeros((n, 6))
    q[:, 0] = rng.uniform(-160e-6, 160e-6, n)
    phi = rng.uniform(0, 1, n) * (e - np.abs(q[:, 0]) - spec.failure_film_m) / R
    ang = rng.uniform(0, 2 * np.pi, n)
    q[:, 1], q[:, 2] = phi * np.cos(ang), phi * np.sin(ang)
    q[:, 3] = rng.uniform(-0.4, 0.4, n)
    q[:, 4:] = rng.uniform(-0.15, 0.15, (n, 2))
    q[: n // 4, 3:] = 0.0  # static
    q[-3:] = [[165e-6, 0, 0, 0, 0, 0], [0, 0, 0, 0.5, 0, 0], [-150e-6, 2e-4, 0, 0, 0, 0]]
    return q


def _one_by_one(model, q, speed):
    from solver.forces.base import ForceBatch

    fbs = [model.evaluate(s, speed, jacobian=True) for s in q]
    return ForceBatch(np.vstack([f.forces for f in fbs]), np.concatenate([f.codes for f in fbs]),
                      sum((f.messages for f in fbs), ()), {},
                      np.vstack([f.jacobian for f in fbs]),
                      np.concatenate([f.min_film_m for f in fbs]))  # fmt: skip


@pytest.mark.parametrize("n", [1, 40, 400])
def test_compiled_kernel_gives_the_numpy_paths_answers(spec, shipped, n):
    """The hook's promise (``use_compiled``): both paths give the same forces, Jacobians,
    films, statuses and messages, to rounding (the kernel repeats the interpolant's float32
    operations, including the cell search near nodes and the tie order of the sort).
    ``n = 1``: 16 states one call each, static and moving."""
    q = _mixed_states(spec, 400, 21)  # static: rows 0 to 99
    q = {1: q[92:108], 40: np.vstack([q[80:117], q[-3:]]), 400: q}[n]
    previous = sim._SWITCH.flag
    try:
        for speed in (OMEGA, 200 * math.pi / 30):  # at 200 rpm fast states leave the tables
            out = {}
            for flag in (True, False):
                sim.use_compiled(flag)
                if n == 1:
                    out[flag] = _one_by_one(shipped, q, speed)
                else:
                    out[flag] = shipped.evaluate(q, speed, jacobian=True)
            a, b = out[True], out[False]
            assert b.ok.sum() >= 0.6 * len(q)
            np.testing.assert_array_equal(a.codes, b.codes)
            assert a.messages == b.messages
            ok = b.ok  # NaN elsewhere, on both paths
            assert np.isnan(a.forces[~ok]).all() and np.isnan(a.jacobian[~ok]).all()
            scale = np.abs(b.forces[ok]).max(initial=1.0)  # M_x, M_z vanish at zero tilt
            np.testing.assert_allclose(a.forces[ok], b.forces[ok], rtol=1e-12, atol=1e-14 * scale)
            row = np.abs(b.jacobian[ok]).max(axis=2, keepdims=True)
            assert np.all(np.abs(a.jacobian[ok] - b.jacobian[ok]) <= 1e-12 * row)
            np.testing.assert_allclose(a.min_film_m, b.min_film_m, rtol=1e-12)
    finally:
        sim.use_compiled(previous)
    if n == 400:
        assert set(a.status) >= {Status.OK, Status.FILM_FAILURE, Status.OUTSIDE_DOMAIN}


def test_use_compiled_takes_only_true_false_or_none():
    with pytest.raises(ValueError, match="True, False or None"):
        sim.use_compiled("yes")
    assert sim.precompile() >= 0.0 and sim.compiled_ready()


def test_cell_buckets_find_the_last_node_below_every_float32(shipped):
    """The kernel's cell search (``_similarity_kernel.cell_buckets``): the bucket of a
    float32's top bits plus ``n_steps`` node comparisons is the last node <= x, on random
    values over each axis, at every node and 1 to 64 ulps either side, and at ±0."""
    from solver.forces._similarity_kernel import KEY_SHIFT, cell_buckets

    axes = [ax for tab in shipped.tables for ax in tab.axes]
    bucket, search, n_steps = cell_buckets(axes)
    rng = np.random.default_rng(2)
    for r, ax in enumerate(axes):
        nodes = ax.nodes.astype(np.float32)
        ulps = np.concatenate([np.arange(-64, 65), [-(2**20), 2**20]])
        near = nodes.view(np.int32)[:, None] + np.sign(nodes)[:, None].astype(int) * ulps
        x = np.concatenate([rng.uniform(1.1 * ax.lo, 1.1 * ax.hi, 20_000).astype(np.float32),
                            near.astype(np.int32).view(np.float32).ravel(),
                            np.array([0.0, -0.0], np.float32)])  # fmt: skip
        j = bucket[r, x.view(np.uint32) >> KEY_SHIFT].astype(int)
        for _ in range(n_steps):
            j += search[r, j + 1] <= x
        expect = np.clip(np.searchsorted(nodes[:-1], x, side="right") - 1, 0, ax.n - 2)
        np.testing.assert_array_equal(j, expect)
