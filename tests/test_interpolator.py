"""The ``interpolator`` force model (issue 10, SPEC §7.2): its kernel on known functions
(exactness, measured order of convergence, monotonicity), the shipped grid against fresh
Reynolds states, the force protocol's contract, the analytic Jacobian, the build."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest

from solver.forces import ForceModel, fd_jacobian, fd_steps, make_force_model
from solver.forces import _interp_kernel as kernel
from solver.forces.interpolator import InterpolatorError, default_path, load
from solver.paths import default_model_path
from solver.status import Status
from solver.thrust import evaluate_many, load_thrust_bearing, static_equilibrium

SPEED = 3600 * math.pi / 30


@pytest.fixture(scope="module")
def spec():
    return load_thrust_bearing(default_model_path())


@pytest.fixture(scope="module")
def model(spec):
    return load(spec)


# ------------------------------------------------------------------------------- kernel
def _interpolate(f, n0, n1, n2, x, *, limit=(False, False)):
    """Interpolant of f(u0, u1, α) on [0, 1]² × [0, 2π) with (n0, n1, n2) nodes, at the
    points x (N, 3); returns values (N,) and gradients (3, N) per unit of x."""
    u0 = np.linspace(0, 1, n0)[:, None, None]
    u1 = np.linspace(0, 1, n1)[None, :, None]
    al = (2 * np.pi * np.arange(n2) / n2)[None, None, :]
    F = f(u0, u1, al)[..., None]
    P = kernel.cell_coefficients(kernel.node_data(F, limit=limit)).reshape(-1, 1, 64)
    i0, t0 = kernel.locate(x[:, 0] * (n0 - 1), n0)
    i1, t1 = kernel.locate(x[:, 1] * (n1 - 1), n1)
    i2, t2 = kernel.locate(x[:, 2] * n2 / (2 * np.pi), n2, periodic=True)
    v, g = kernel.evaluate_cells(P, (i0 * (n1 - 1) + i1) * n2 + i2, t0, t1, t2, gradient=True)
    scale = np.array([n0 - 1, n1 - 1, n2 / (2 * np.pi)])[:, None]
    return v[:, 0], g[:, :, 0] * scale


def _points(n=3000, seed=1):
    r = np.random.default_rng(seed)
    return np.column_stack([r.uniform(0, 1, n), r.uniform(0, 1, n), r.uniform(0, 2 * np.pi, n)])


def _smooth(u, v, a):  # extrema along every axis
    return np.exp(0.7 * u) * (1 + v * np.cos(a) + 0.5 * v**2 * np.sin(2 * a)) + np.sin(2 * u + v)


def _smooth_du(u, v, a):
    return 0.7 * np.exp(0.7 * u) * (1 + v * np.cos(a) + 0.5 * v**2 * np.sin(2 * a)) + 2 * np.cos(
        2 * u + v)  # fmt: skip


def test_kernel_reproduces_tensor_cubics_exactly():
    """Cubic Hermite with fourth-order node derivatives is exact for cubics along the
    bounded axes (and for a constant along the periodic one)."""
    f = lambda u, v, a: 1 + 2 * u - u**2 + 0.5 * u**3 * v - v**3 + u * v + 0 * a  # noqa: E731
    x = _points(500)
    v, g = _interpolate(f, 5, 4, 6, x)
    np.testing.assert_allclose(v, f(x[:, 0], x[:, 1], x[:, 2]), atol=1e-12)
    np.testing.assert_allclose(g[0], 2 - 2 * x[:, 0] + 1.5 * x[:, 0] ** 2 * x[:, 1] + x[:, 1],
                               atol=1e-11)  # fmt: skip
    np.testing.assert_allclose(g[2], 0.0, atol=1e-11)


def test_kernel_converges_at_fourth_order():
    x = _points()
    hs, err, gerr = [], [], []
    for n in (6, 11, 21):
        v, g = _interpolate(_smooth, n, n, 2 * (n - 1), x)
        hs.append(1.0 / (n - 1))
        err.append(np.abs(v - _smooth(*x.T)).max())
        gerr.append(np.abs(g[0] - _smooth_du(*x.T)).max())
    order = np.polyfit(np.log(hs), np.log(err), 1)[0]
    gorder = np.polyfit(np.log(hs), np.log(gerr), 1)[0]
    assert order > 3.9, order  # theory 4 (measured 4.6 on these grids)
    assert gorder > 2.9, gorder  # theory 3, one order per derivative (measured 4.3)


def test_limiter_keeps_a_steep_profile_monotone_and_smooth_data_at_fourth_order():
    x = np.column_stack([np.linspace(0, 1, 4001), np.full(4001, 0.3), np.zeros(4001)])
    step = lambda u, v, a: np.tanh(40 * (u - 0.5)) + 0 * v + 0 * a  # noqa: E731
    free, _ = _interpolate(step, 9, 3, 4, x)
    limited, _ = _interpolate(step, 9, 3, 4, x, limit=(True, True))
    assert free.max() > 1.05  # the unlimited cubic overshoots the step
    assert np.all(np.diff(limited) >= -1e-12) and limited.max() <= 1 + 1e-12
    # on a smooth strictly monotone function the limiter is inactive as h -> 0
    mono = lambda u, v, a: np.exp(u) * (2 + v + v**2) * (1.5 + np.cos(a))  # noqa: E731
    pts = _points()
    errs = [np.abs(_interpolate(mono, n, n, 2 * (n - 1), pts, limit=(True, True))[0]
                   - mono(*pts.T)).max() for n in (6, 11, 21)]  # fmt: skip
    assert np.polyfit(np.log([5, 10, 20]), np.log(errs), 1)[0] < -3.9


# ------------------------------------------------------------------- against Reynolds
def _fresh_states(model, n, seed, *, rates=False):
    """Random states inside the grid, not on its nodes (|y| ≤ 150 µm)."""
    r = np.random.default_rng(seed)
    y = r.uniform(-150e-6, 150e-6, n)
    phi = model.grid.tilt_radius_rad(y) * np.sqrt(r.uniform(0, 0.8, n))
    al = r.uniform(0, 2 * np.pi, n)
    q = np.zeros((n, 6))
    q[:, 0], q[:, 1], q[:, 2] = y, phi * np.cos(al), phi * np.sin(al)
    if rates:
        q[:, 3] = r.uniform(-0.05, 0.05, n)
        q[:, 4:] = r.uniform(-0.02, 0.02, (n, 2))
    return q


def test_shipped_grid_matches_fresh_reynolds_states(spec, model):
    q = _fresh_states(model, 8, seed=7)
    ref = evaluate_many(spec, q, SPEED)
    ok = ~ref.failed
    assert ok.sum() >= 5
    fb = model.evaluate(q[ok], SPEED)
    # measured: ~1e-4 relative at such states; a wrong cell, axis or sign is off by ≫ 1 %
    scale = np.abs(ref.forces[ok]) + np.array([100.0, 10.0, 10.0])
    assert np.all(np.abs(fb.forces - ref.forces[ok]) < 2e-3 * scale)


def test_load_path_damping_approximates_reynolds_at_small_rates(spec, model):
    """The reference's F_static − C(y) q̇ against Reynolds at small rates about aligned
    states: the rate part (F − F(q̇ = 0)) within 5 % (the fit is the zero-tilt
    linearization)."""
    ref_model = model.with_damping("load-path")
    assert ref_model.damping_mode == "load-path"
    q = np.zeros((3, 6))
    q[:, 0] = [-90e-6, 0.0, 110e-6]
    q[:, 3:] = [[0.02, 0.0, 0.0], [0.0, 0.01, -0.01], [-0.01, 0.005, 0.0]]
    still = q.copy()
    still[:, 3:] = 0.0
    ref = evaluate_many(spec, np.vstack([q, still]), SPEED).forces
    d_ref = ref[:3] - ref[3:]
    d_int = ref_model.evaluate(q, SPEED).forces - ref_model.evaluate(still, SPEED).forces
    big = np.abs(d_ref) > 0.05 * np.abs(d_ref).max(axis=1, keepdims=True)
    assert np.all(np.abs(d_int - d_ref)[big] < 0.05 * np.abs(d_ref)[big])


def test_state_damping_matches_reynolds_at_large_rates_where_c_of_y_cannot(spec, model):
    """The tabulated squeeze response (damping "state", the default) against fresh
    Reynolds states with rates over their whole ranges, tilted and near the walls: the
    rate part F − F(q̇ = 0) is nonlinear there (the opening film cavitates), which no
    linear damping represents; the tables follow it."""
    assert model.damping_mode == "state"
    q = np.array([
        [-140e-6, 2e-5, -1e-5, -0.3, 0.1, -0.05],  # closing the thin direct film fast
        [-140e-6, 2e-5, -1e-5, 0.3, -0.1, 0.05],  # opening it: cavitated, F_y collapses
        [135e-6, -3e-5, 4e-5, 0.35, 0.0, 0.12],
        [10e-6, 1e-4, 5e-5, -0.05, 0.15, -0.1],
        [-60e-6, -8e-5, 0.0, 0.012, -0.02, 0.03],
    ])  # fmt: skip
    still = q.copy()
    still[:, 3:] = 0.0
    ref = evaluate_many(spec, np.vstack([q, still]), SPEED)
    assert not ref.failed.any()
    d_ref = ref.forces[:5] - ref.forces[5:]
    fb = model.evaluate(q, SPEED)
    assert fb.ok.all()
    d_int = fb.forces - model.evaluate(still, SPEED).forces
    scale = np.abs(d_ref).max(axis=0)  # per output over these states
    err = np.abs(d_int - d_ref) / scale
    assert err.max() < 0.02, err  # measured 0.6 % (the fast closing at −140 µm)
    lin = model.with_damping("load-path").evaluate(q, SPEED).forces - model.evaluate(
        still, SPEED).forces  # fmt: skip
    # C(y) misses the nonlinear response (measured: 92 % off for the opening film)
    assert (np.abs(lin - d_ref) / scale).max() > 0.5


def test_axial_equilibrium_on_the_interpolator_is_reynolds(spec, model):
    from solver.forces.statics import axial_equilibrium

    for load_n, tilt in ((-100e3, 0.0), (0.0, 1e-4)):
        r = static_equilibrium(spec, load_n, SPEED, tilt)
        i = axial_equilibrium(model, spec, load_n, SPEED, tilt)
        assert i.status is Status.OK
        assert abs(i.y_m - r.y_m) < 0.1e-6  # SPEC target 2 µm; measured < 1 nm


# ------------------------------------------------------------------------- contract
def test_contract_shapes_order_statuses(spec, model):
    assert isinstance(model, ForceModel) and model.name == "interpolator"
    assert model.analytic_jacobian
    inside = _fresh_states(model, 4, seed=3, rates=True)
    y = 100e-6
    rho_barrel = (0.5 * spec.clearance_m - y - spec.failure_film_m) / spec.collar_outer_radius_m
    q = np.vstack([
        inside,
        [170e-6, 0, 0, 0, 0, 0],  # beyond |y| = 160 µm
        [y, 0.99 * rho_barrel, 0, 0, 0, 0],  # in the barrel, beyond the grid's tilt
        [0, 0, 0, 0.5, 0, 0],  # ydot beyond the fit's range
    ])  # fmt: skip
    fb = model.evaluate(q, SPEED, jacobian=True)
    assert fb.forces.shape == (7, 3) and fb.jacobian.shape == (7, 3, 6)
    assert fb.codes.shape == (7,) and len(fb.messages) == 7 and fb.min_film_m.shape == (7,)
    assert fb.ok[:4].all() and not fb.ok[4:].any()
    assert all(fb.status[i] is Status.OUTSIDE_DOMAIN for i in (4, 5, 6))
    assert "160" in fb.messages[4] and "grid" in fb.messages[5] and "ydot" in fb.messages[6]
    assert np.isnan(fb.forces[4:]).all()
    one = model.evaluate(inside[0], SPEED, jacobian=True)  # a single (6,) state
    np.testing.assert_allclose(one.forces[0], fb.forces[0], rtol=1e-12)
    np.testing.assert_allclose(one.jacobian[0], fb.jacobian[0], rtol=1e-10, atol=1e-9)
    # the orders of solver.collar: a positive θ gives a negative M_x, a higher y less F_y
    a = model.evaluate([[0, 1e-4, 0], [1e-6, 0, 0], [0, 0, 0]], SPEED).forces
    assert a[0, 1] < 0 and a[1, 0] < a[2, 0] and abs(a[0, 2]) < abs(a[0, 1])
    # another speed: every row flagged, never extrapolated
    other = model.evaluate(inside, 0.9 * SPEED)
    assert not other.ok.any() and np.isnan(other.forces).all()
    assert "speed" in other.messages[0]
    # a thin interpolated film is flagged as Reynolds flags it (forces kept)
    thin = model.evaluate([[-40e-6, 0.99 * model.grid.tilt_radius_rad(40e-6), 0]], SPEED)
    assert thin.status[0] is Status.FILM_FAILURE and np.isfinite(thin.forces).all()
    assert thin.min_film_m[0] <= spec.failure_film_m and "film" in thin.messages[0]


def test_speed_and_bounds_accept_rounding_and_refuse_other_values(model):
    """The trained speed computed another way (float32, 6 printed decimals) and states on
    the barrel's bounds up to last-bit rounding are inside; 3601 rpm and a state 1e-7
    beyond |y| = 160 µm are not, with messages whose digits show the difference."""
    q = _fresh_states(model, 3, seed=11, rates=True)
    exact = model.evaluate(q, SPEED).forces
    for speed in (float(np.float32(SPEED)), round(SPEED, 6), 3600 * 2 * math.pi / 60):
        fb = model.evaluate(q, speed)
        assert fb.ok.all(), fb.messages
        np.testing.assert_allclose(fb.forces, exact, rtol=1e-12)
    other = model.evaluate(q, 3601 * math.pi / 30)
    assert not other.ok.any() and np.isnan(other.forces).all()
    assert "3601.0000 rpm" in other.messages[0] and "3600.0000 rpm" in other.messages[0]
    assert not model.evaluate(q[0], 3601 * math.pi / 30).ok[0]  # the single-state path
    g = model.grid
    y_max = g.y_max_m
    phi = g.tilt_radius_rad(100e-6)
    edge = np.array([
        [y_max * (1 + 2e-16), 0, 0, 0, 0, 0],
        [-0.2 * 8e-4, 0, 0, 0, 0, 0],  # 160 µm computed another way
        [100e-6, phi * math.cos(0.3), phi * math.sin(0.3), 0, 0, 0],  # on the grid's tilt edge
        [0, 0, 0, -0.4 * (1 + 1e-15), 0.15, -0.15],
        [-y_max * (1 + 1e-7), 0, 0, 0, 0, 0],
        [100e-6, 1.001 * phi, 0, 0, 0, 0],
    ])  # fmt: skip
    fb = model.evaluate(edge, SPEED)
    assert all(s in (Status.OK, Status.FILM_FAILURE) for s in fb.status[:4]), fb.messages
    assert np.isfinite(fb.forces[:4]).all()
    assert fb.status[4] is Status.OUTSIDE_DOMAIN and fb.status[5] is Status.OUTSIDE_DOMAIN
    assert "160.000016 µm" in fb.messages[4]
    for row in edge[:4]:  # the single-state path agrees
        assert np.isfinite(model.evaluate(row, SPEED).forces).all()


def test_damping_off_has_no_rate_dependence(spec, model):
    undamped = make_force_model("interpolator", spec, damping=False)
    q = _fresh_states(model, 5, seed=4, rates=True)
    still = q.copy()
    still[:, 3:] = 0.0
    fb = undamped.evaluate(q, SPEED, jacobian=True)
    np.testing.assert_array_equal(fb.forces, undamped.evaluate(still, SPEED).forces)
    np.testing.assert_array_equal(fb.jacobian[:, :, 3:], 0.0)
    np.testing.assert_array_equal(model.evaluate(still, SPEED).forces, fb.forces)
    assert not np.allclose(model.evaluate(q, SPEED).forces, fb.forces)
    assert undamped.damping_mode == "off" and undamped.with_damping(True).damping_mode == "state"
    with pytest.raises(ValueError, match="state, load-path, off"):
        make_force_model("interpolator", spec, damping="linear")


def test_grid_of_another_bearing_is_refused(spec, tmp_path):
    text = open(spec.source).read()
    other = tmp_path / "thrust_bearing.toml"
    other.write_text(text + "\n# a changed file\n")
    with pytest.raises(InterpolatorError) as err:
        load(load_thrust_bearing(other), default_path(spec))
    from solver.doe.dataset import file_sha256

    assert file_sha256(spec.source) in str(err.value) and file_sha256(other) in str(err.value)


@pytest.mark.parametrize("mode", ["state", "load-path", "off"])
def test_analytic_jacobian_matches_central_differences_of_the_forces(model, mode):
    """The analytic ∂F/∂state (static gradient; "state": the rate tables' position
    derivatives from the Hermite basis, no differences inside the model) against central
    differences of the forces with collar-edge steps of 5 nm (truncation ~1e-9 of a row).

    Generic rows agree to 3e-5 of their largest entry (measured 6e-6 for "state", 2e-7
    otherwise: the differences' truncation, ∝ step²; a wrong term is off by ≫ 1e-3). Rows
    on a kink of the interpolant agree to 1e-3 only, where central differences average two
    one-sided slopes: the polar axis φ = 0 (the tables' slope leaving it is not exactly odd
    in α; the rate part's tilt columns are then the means of opposite directions, as the
    differences), and ẏ = 0 with tilt rates (C_t is linear between the squeeze levels,
    ẏ = 0 is a level)."""
    m = model.with_damping(mode)
    q = _fresh_states(m, 40, seed=5, rates=True)
    q = np.vstack([q, [[-50e-6, 0, 0, 0.1, 0.01, -0.02], [1e-7, 2e-9, 0, 0, 0, 0],
                       [-1e-7, 3e-5, -4e-5, 0, 0, 0.1],
                       [120e-6, 0, 0, -0.3, 0.1, 0.1]]])  # fmt: skip
    fb = m.evaluate(q, SPEED, jacobian=True)
    q = q[fb.ok]  # (film failures: forces kept, but a difference may cross the flag)
    assert q.shape[0] > 35
    J, codes, _ = fd_jacobian(m, q, SPEED, 0.01 * fd_steps(m.grid.collar_radius_m))
    assert (codes == 0).all()
    Ja = fb.jacobian[fb.ok]
    err = np.abs(Ja - J) / np.abs(Ja).max(axis=2, keepdims=True)
    kink = (np.hypot(q[:, 1], q[:, 2]) == 0) | (q[:, 3] == 0)
    assert err[~kink].max() < 3e-5, err[~kink].max()
    assert err.max() < 1e-3, err.max()
    if mode == "off":
        np.testing.assert_array_equal(Ja[:, :, 3:], 0.0)


def _mixed_states(model, spec):
    """Fresh states with rates, a batch large enough for the kernel's slab order, and the
    special rows: the polar axis, y = 0, flagged rows (outside, NaN, inf, a thin film)."""
    q = _fresh_states(model, 300, seed=9, rates=True)
    g = model.grid
    special = np.array([
        [0, 0, 0, 0.1, 0.01, -0.02], [-50e-6, 0, 0, -0.2, 0, 0.1], [1e-7, 2e-9, 0, 0.3, 0, 0],
        [159e-6, 1e-7, -1e-7, 0.39, 0.1, 0.1], [-159e-6, 0, 0, -0.4, -0.15, 0.15],
        [170e-6, 0, 0, 0, 0, 0], [0, 0, 0, 0.5, 0, 0], [0, 0, 0, 0, 0.2, 0],
        [np.nan, 0, 0, 0, 0, 0], [0, np.inf, 0, 0, 0, 0],
        [-40e-6, 0.99 * g.tilt_radius_rad(40e-6), 0, 0, 0, 0],
    ])  # fmt: skip
    return np.vstack([q[:150], special, q[150:]])


@pytest.mark.parametrize("mode", ["state", "off"])
def test_compiled_slab_order_is_the_stable_argsort_of_the_key(spec, model, mode):
    """The batches' row order (a compiled counting sort, ``_interp_kernel.slab_order``) is
    ``np.argsort(key, kind="stable")`` of the documented key, NaN, inf and outside rows
    included, and a permutation grouping the rows by slab."""
    m = model.with_damping(mode)
    q = np.vstack([_mixed_states(m, spec)] * 4)  # repeated keys: stability matters
    order = m._slab_order(q)
    np.testing.assert_array_equal(order, m._slab_order_numpy(q))
    assert sorted(order.tolist()) == list(range(len(q)))
    g = m.rates.grid if m.rates is not None else m.grid
    y = q[order, 0]
    ok = np.isfinite(y)
    slab = (np.minimum(np.abs(y[ok]), g.y_max_m) * ((g.n_a - 1) / g.y_max_m)).astype(int)
    slab += g.n_a * (y[ok] >= 0)
    assert (np.diff(slab) >= 0).all() and len(set(slab)) > 4  # grouped by slab


@pytest.mark.parametrize("mode", ["state", "load-path", "off"])
def test_compiled_kernel_equals_the_numpy_path(spec, model, mode):
    """The compiled evaluation (``_interp_kernel.evaluate_states``: one loop, rows in slab
    order) and the numpy path (``use_compiled(False)``, the fallback while the kernel
    compiles) give the same forces, Jacobians, films, statuses and messages, batch and
    single-state (measured: 3e-12 of a row for the forces, 2e-11 for the Jacobian; the
    rate part sums float32 data in another order)."""
    from solver.forces import interpolator as interp

    m = model.with_damping(mode)
    q = _mixed_states(m, spec)
    out = {}
    try:
        for flag in (True, False):
            interp.use_compiled(flag)
            out[flag] = m.evaluate(q, SPEED, jacobian=True), m.evaluate(q, SPEED)
            singles = [m.evaluate(q[i], SPEED, jacobian=True) for i in (0, 151, 155, 158, 160)]
            for i, one in zip((0, 151, 155, 158, 160), singles, strict=True):
                np.testing.assert_array_equal(one.codes[0], out[flag][0].codes[i])
                np.testing.assert_allclose(one.forces[0], out[flag][0].forces[i], rtol=1e-13)
    finally:
        interp.use_compiled(None)
    (cj, c), (pj, p) = out[True], out[False]
    assert cj.messages == pj.messages == c.messages == p.messages
    np.testing.assert_array_equal(cj.codes, pj.codes)
    assert set(cj.status) == {Status.OK, Status.OUTSIDE_DOMAIN, Status.FILM_FAILURE}
    assert cj.status[158] is Status.OUTSIDE_DOMAIN and cj.status[159] is Status.OUTSIDE_DOMAIN
    bad = cj.codes == 1  # outside: NaN everywhere on both paths
    assert np.isnan(cj.forces[bad]).all() and np.isnan(pj.jacobian[bad]).all()
    ok = ~bad
    row = np.abs(pj.forces[ok]).max(axis=1, keepdims=True)
    assert np.all(np.abs(cj.forces[ok] - pj.forces[ok]) <= 1e-11 * row)
    np.testing.assert_array_equal(c.forces[ok], cj.forces[ok])  # with or without Jacobian
    rowj = np.abs(pj.jacobian[ok]).max(axis=2, keepdims=True)
    assert np.all(np.abs(cj.jacobian[ok] - pj.jacobian[ok]) <= 1e-10 * rowj)
    np.testing.assert_allclose(cj.min_film_m[ok], pj.min_film_m[ok], rtol=1e-13)


def test_tiny_build_is_the_reynolds_solver_at_its_nodes(spec, tmp_path, capsys):
    """The documented command, in-process on a tiny grid (one worker: no cluster)."""
    from solver.doe.dataset import file_sha256
    from solver.forces.interpolator import main

    bearing = tmp_path / "thrust_bearing.toml"
    shutil.copy(spec.source, bearing)
    out = tmp_path / "tiny.npz"
    argv = ["build", "--model", str(bearing), "--out", str(out), "--grid", "5", "3", "4",
            "--damping-nodes", "5", "--rate-grid", "3", "3", "4", "--rate-levels", "1",
            "--workers", "1", "--quiet"]  # fmt: skip
    assert main(argv) == 0
    assert ("45 Reynolds states, 81 squeeze-rate states and 5 linearizations"
            in capsys.readouterr().out)  # fmt: skip
    assert not (tmp_path / "tiny.npz.parts").exists()
    tiny_spec = load_thrust_bearing(bearing)
    m = load(tiny_spec, out)
    meta = m.metadata
    assert meta["bearing"]["sha256"] == file_sha256(bearing)
    assert meta["grid"]["grid"] == [5, 3, 4] and meta["speed_rpm"] == pytest.approx(3600)
    assert meta["command"] == "python -m solver.forces.interpolator " + " ".join(argv)
    lo, hi = meta["damping"]["load_range_n"]
    assert lo < -200e3 and hi > 50e3  # the load path contains −200 … +50 kN
    node = m.grid.node_states()[1, 1, 1, 1]  # y = +80 µm, half the tilt limit, α = π/2
    ref = evaluate_many(tiny_spec, node[None, :], SPEED).forces[0]
    from solver.forces import interpolator as interp

    try:  # both paths reproduce the node's Reynolds forces
        for flag in (True, False):
            interp.use_compiled(flag)
            f = m.evaluate(node, SPEED).forces[0]
            np.testing.assert_allclose(f, ref, rtol=1e-9, atol=1e-6)
    finally:
        interp.use_compiled(None)
    # a rate-grid node at each squeeze level ẏ ∈ {−0.4, 0, 0.4} m/s with tilt rates:
    # the tables are Reynolds there (ΔF stored float32: ~1e-7 of ΔF)
    rnode = m.rates.grid.node_states()[1, 0, 1, 2]  # y = 0, half the tilt limit, α = π
    q = np.zeros((3, 6))
    q[:, :3] = rnode
    q[:, 3] = m.rates.axis.ydot_levels(q[:, 0])[0]
    q[:, 4:] = [0.1, -0.05]
    np.testing.assert_allclose(q[:, 3], [-0.4, 0.0, 0.4], atol=1e-15)
    ref = evaluate_many(tiny_spec, q, SPEED).forces
    fb = m.evaluate(q, SPEED)
    still = m.evaluate(np.c_[q[:, :3], np.zeros((3, 3))], SPEED).forces
    # the tilt-rate part is linear (C_t from the exact gradient), not exact: compare the
    # squeeze part at zero tilt rates exactly, and the rest within the linearization
    # (measured 2.5 % of the rate part here: edge speed 0.02 m/s on a 93 µm edge film)
    q0 = q.copy()
    q0[:, 4:] = 0.0
    ref0 = evaluate_many(tiny_spec, q0, SPEED).forces
    err0 = np.abs(m.evaluate(q0, SPEED).forces - ref0)
    assert np.all(err0 <= 1e-6 * np.abs(ref0 - still) + 1e-2), err0
    assert np.all(np.abs(fb.forces - ref) <= 0.05 * np.abs(ref - still) + 1e-2)
    # --static-from: the same static part, rate tables of another resolution, refused for
    # another grid
    out2 = tmp_path / "tiny2.npz"
    argv2 = ["build", "--model", str(bearing), "--out", str(out2), "--grid", "5", "3", "4",
             "--damping-nodes", "5", "--rate-grid", "3", "2", "4", "--rate-levels", "1",
             "--static-from", str(out), "--workers", "1", "--quiet"]  # fmt: skip
    assert main(argv2) == 0
    m2 = load(tiny_spec, out2)
    np.testing.assert_array_equal(m2.values, m.values)
    assert m2.metadata["static_from"]["sha256"] == file_sha256(out)
    bad = [a if a != "5" else "7" for a in argv2[:9]] + argv2[9:]
    assert main(bad) == 2 and "grid" in capsys.readouterr().err
    assert main(["build", "--grid", "4", "3", "4", "--out", str(out)]) == 2  # NY must be odd
