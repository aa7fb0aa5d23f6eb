"""The ``ann`` force model (SPEC §7.3, issue 10): numpy inference against torch, the film
coordinates, the decomposition (static and rate parts vanish where they must), the fused
single-state net against the per-net path, the analytic Jacobian against finite
differences, training reproducibility, the domain, the learnt film (film failures
flagged), the bearing check, the shipped net against fresh Reynolds states, ``ssv train``
and the import boundary (torch only when training)."""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import evaluation_paths

from solver.cli.main import main as ssv
from solver.doe.dataset import Dataset, file_sha256, read_dataset, solver_settings, write_dataset
from solver.forces import BarrelDomain, ann, fd_jacobian, fd_steps, make_force_model
from solver.forces.ann import (
    SIDECAR_KEYS,
    STAGES,
    AnnError,
    AnnForceModel,
    FilmCoordinates,
    Network,
    Stage,
    from_unit,
    inverse_outputs,
    load,
    read_ann,
    sidecar_path,
    to_unit,
    transform_outputs,
    write_ann,
)
from solver.forces.base import FILM, OK, OUTSIDE
from solver.paths import REPO_ROOT, default_model_path
from solver.thrust import evaluate_many, load_thrust_bearing

SPEED = 3600 * 2 * math.pi / 60
SPEC = load_thrust_bearing(default_model_path() / "thrust_bearing.toml")
BOX = np.array([160e-6, 2e-4, 2e-4, 0.4, 0.15, 0.15])  # SPEC §3 feasible box
H, R = 0.5 * SPEC.clearance_m, SPEC.collar_outer_radius_m
COORDS = FilmCoordinates(H, R)


def random_network(sizes, seed=0) -> Network:
    rng = np.random.default_rng(seed)
    ws = [
        rng.normal(0, 1 / math.sqrt(sizes[k]), (sizes[k + 1], sizes[k]))
        for k in range(len(sizes) - 1)
    ]
    return Network(tuple(ws), tuple(rng.normal(0, 0.3, s) for s in sizes[1:]))


def _feature_box(d):
    """Ranges of the features over the box (ζ, τ of |y| <= 160 µm, tilts 2e-4)."""
    z = math.log((H + 160e-6) / (H - 160e-6))
    t = 2e-4 * R * H / (H * H - 160e-6**2)
    hi = np.array([z, t, t, 0.4, 0.15, 0.15, 1.1 * SPEED][:d])
    lo = -hi
    if d == 7:
        lo[6] = 0.8 * SPEED
    return lo, hi


def random_model(transform="asinh", hidden=(7, 5), speed_input=False, seeds=(0, 1, 2),
                 film_bias=3.0, rate_hidden=None, saturation=0.0) -> AnnForceModel:  # fmt: skip
    d = 7 if speed_input else 6
    f_lo, f_hi = _feature_box(d)
    stages = []
    for k, seed in enumerate(seeds):
        cols = list(STAGES[k][1]) + ([6] if speed_input else [])
        gate = STAGES[k][2] or ()
        h = rate_hidden if (k == 2 and rate_hidden) else hidden
        net = random_network((len(cols), *h, 4 * max(1, len(gate))), seed)
        if k == 0:  # g ranges of the base net; the film output centred on film_bias
            g_lo = np.array([-4.0, -9, -8, film_bias - 1])
            g_hi = np.array([6.0, 9, 8, film_bias + 1])
        else:
            g_hi = np.array([0.5, 1.0, 1.0, 0.2])
            g_lo = -g_hi
        k_sat = np.full(len(gate), saturation if k == 2 else 0.0)
        stages.append(Stage(net, f_lo[cols], f_hi[cols], g_lo, g_hi, f_hi[list(gate)], k_sat))
    x_lo, x_hi = -BOX, BOX.copy()
    if speed_input:
        x_lo, x_hi = np.append(x_lo, 0.8 * SPEED), np.append(x_hi, 1.1 * SPEED)
    lo, hi = (x_lo[6], x_hi[6]) if speed_input else (SPEED, SPEED)
    dom = BarrelDomain.of(SPEC, speed_min_rad_s=lo, speed_max_rad_s=hi)
    return AnnForceModel(tuple(stages), COORDS, x_lo, x_hi, dom, SPEC.failure_film_m,
                         transform, [3e4, 700, 700])  # fmt: skip


path = evaluation_paths(ann)  # a test with this fixture runs on each evaluation path


@pytest.fixture
def numpy_path():
    """The numpy paths only (the fused forward mode and the per-net reverse sweeps, which
    the compiled kernel would otherwise replace)."""
    previous = ann._SWITCH.flag
    ann.use_compiled(False)
    yield
    ann.use_compiled(previous)


def inside_states(n, seed=1, frac=0.6):
    """States well inside the barrel (|y| <= frac * 160 µm, small tilts)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, 6)) * BOX * np.array([frac, 0.4, 0.4, 1, 1, 1])


# ------------------------------------------------------------------------------ numerics
def test_numpy_inference_equals_torch_forward():
    torch = pytest.importorskip("torch")
    torch.manual_seed(3)
    seq = torch.nn.Sequential(
        torch.nn.Linear(6, 11, dtype=torch.float64),
        torch.nn.Tanh(),
        torch.nn.Linear(11, 7, dtype=torch.float64),
        torch.nn.Tanh(),
        torch.nn.Linear(7, 3, dtype=torch.float64),
    )
    lin = [m for m in seq if isinstance(m, torch.nn.Linear)]
    net = Network(
        tuple(m.weight.detach().numpy() for m in lin), tuple(m.bias.detach().numpy() for m in lin)
    )
    x = np.random.default_rng(0).uniform(-1, 1, (257, 6))
    ref = seq(torch.from_numpy(x)).detach().numpy()
    np.testing.assert_allclose(net.forward(x), ref, rtol=0, atol=1e-12)
    np.testing.assert_allclose(net.forward(x[5]), ref[5], rtol=0, atol=1e-12)  # one state
    assert net.n_parameters == 6 * 11 + 11 + 11 * 7 + 7 + 7 * 3 + 3
    assert random_network((6, 60, 60, 3)).n_parameters == 4263  # the reference's 60-60


def test_scaling_and_output_transforms_round_trip():
    rng = np.random.default_rng(2)
    lo, hi = np.array([-3.0, 1e-4, 5.0]), np.array([2.0, 3e-4, 9.0])
    x = rng.uniform(lo, hi, (50, 3))
    s = to_unit(x, lo, hi)
    assert s.min() >= -1 and s.max() <= 1
    np.testing.assert_allclose(to_unit(np.array([lo, hi]), lo, hi), [[-1] * 3, [1] * 3])
    np.testing.assert_allclose(from_unit(s, lo, hi), x, rtol=1e-14)
    F = rng.normal(0, 1, (40, 3)) * 10.0 ** rng.integers(0, 8, (40, 3))  # many decades
    c = np.array([3e4, 700.0, 700.0])
    g = transform_outputs(F, "asinh", c)
    back, dF = inverse_outputs(g, "asinh", c)
    np.testing.assert_allclose(back, F, rtol=1e-12, atol=1e-9)
    h = 1e-6
    np.testing.assert_allclose(
        dF,
        (inverse_outputs(g + h, "asinh", c)[0] - inverse_outputs(g - h, "asinh", c)[0]) / (2 * h),
        rtol=1e-6,
    )
    assert inverse_outputs(F, "linear", None)[0] is F


def test_film_coordinates_take_out_the_similarity_law_and_have_exact_derivatives():
    # the aligned similarity law of both sides, F_y = c_d/(H + y)² − c_r/(H − y)², times
    # w(y) is the quadratic (c_d (H − y)² − c_r (H + y)²)/H⁴: a degree-2 fit is exact
    y = np.linspace(-0.99 * H, 0.99 * H, 41)
    cd, cr = 7.3e-4, 5.1e-4
    Fy = cd / (H + y) ** 2 - cr / (H - y) ** 2
    G = Fy * COORDS.weight(y)
    coef = np.polyfit(y / H, G, 2)
    np.testing.assert_allclose(np.polyval(coef, y / H), G, rtol=1e-10, atol=1e-12 * np.abs(G).max())
    assert abs(np.ptp(Fy) / np.ptp(G)) > 1e3  # the stiffening that was taken out
    # ζ, τ and their Jacobian against central differences; w′/w likewise
    x = inside_states(6, seed=3, frac=0.95)
    f = COORDS.features(x)
    np.testing.assert_allclose(np.tanh(f[:, 0] / 2), x[:, 0] / H, rtol=1e-12)  # ζ = 2 atanh(y/H)
    np.testing.assert_array_equal(f[:, 3:], x[:, 3:])
    J = COORDS.features_jacobian(x)
    steps = np.array([1e-9, 1e-9, 1e-9])
    for j in range(3):
        p, m = x.copy(), x.copy()
        p[:, j] += steps[j]
        m[:, j] -= steps[j]
        fd = (COORDS.features(p)[:, :3] - COORDS.features(m)[:, :3]) / (2 * steps[j])
        np.testing.assert_allclose(J[:, :, j], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    yy = x[:, 0]
    fd = (np.log(COORDS.weight(yy + 1e-9)) - np.log(COORDS.weight(yy - 1e-9))) / 2e-9
    np.testing.assert_allclose(COORDS.weight_log_derivative(yy), fd, rtol=1e-6)


def test_rate_and_tilt_parts_vanish_at_their_reference_points():
    # the decomposition: at rest the (rate-gated) rate net contributes nothing (forces and
    # their derivatives in the positions), at rest without tilt neither does the
    # (tilt-gated) static net; swapping those nets for others leaves these answers unchanged
    a = random_model()
    b = random_model(seeds=(0, 1, 7))  # another rate net
    c = random_model(seeds=(0, 8, 7))  # another static net too
    rest = inside_states(10, seed=5, frac=0.9)
    rest[:, 3:] = 0.0
    fa, fb_ = a.evaluate(rest, SPEED, jacobian=True), b.evaluate(rest, SPEED, jacobian=True)
    np.testing.assert_allclose(fb_.forces, fa.forces, rtol=1e-12)
    np.testing.assert_allclose(fb_.min_film_m, fa.min_film_m, rtol=1e-12)
    np.testing.assert_allclose(fb_.jacobian[:, :, :3], fa.jacobian[:, :, :3], rtol=1e-9,
                               atol=1e-9 * np.abs(fa.jacobian[:, :, :3]).max())  # fmt: skip
    aligned = rest.copy()
    aligned[:, 1:3] = 0.0
    np.testing.assert_allclose(c.evaluate(aligned, SPEED).forces, a.evaluate(aligned, SPEED).forces,
                               rtol=1e-12)  # fmt: skip
    # ... and they do change the answer in motion (the test above is not vacuous)
    moving = inside_states(10, seed=5, frac=0.9)
    assert np.abs(b.evaluate(moving, SPEED).forces - a.evaluate(moving, SPEED).forces).min() > 0


def test_saturating_rate_gates_keep_the_damping_at_rest_and_change_the_motion():
    # z = asinh(k u)/k: slope 1 at rest (the damping at rest of the same nets is that of
    # the linear gates), z ≈ u − k²u³/6 near rest, and the closed form at u = 1
    z, dz = ann.gate_multipliers(np.array([0.0, 1e-4, 1.0, -1.0]), np.array([6.0] * 4))
    np.testing.assert_allclose(z, [0.0, 1e-4 - 36e-12 / 6, math.asinh(6) / 6,
                                   -math.asinh(6) / 6], rtol=1e-12)  # fmt: skip
    np.testing.assert_allclose(dz, [1.0, 1 / math.sqrt(1 + 36e-8), 1 / math.sqrt(37),
                                    1 / math.sqrt(37)], rtol=1e-12)  # fmt: skip
    lin, sat = random_model(), random_model(saturation=6.0)
    rest = inside_states(6, seed=9, frac=0.9)
    rest[:, 3:] = 0.0
    a, b = lin.evaluate(rest, SPEED, jacobian=True), sat.evaluate(rest, SPEED, jacobian=True)
    np.testing.assert_allclose(b.forces, a.forces, rtol=1e-12)
    np.testing.assert_allclose(b.jacobian, a.jacobian, rtol=1e-10,
                               atol=1e-12 * np.abs(a.jacobian).max())  # fmt: skip
    moving = inside_states(6, seed=9, frac=0.9)
    assert np.abs(sat.evaluate(moving, SPEED).forces - lin.evaluate(moving, SPEED).forces).min() > 0


@pytest.mark.parametrize("saturation", [0.0, 6.0])
def test_fused_single_state_net_equals_the_per_net_path(monkeypatch, numpy_path, saturation):
    m = random_model(saturation=saturation)
    assert m.fused is not None
    assert m.fused.n_inputs == 6 and m.fused.n_outputs == 4 * (1 + 2 + 3)  # line, 2 + 3 gates
    q = inside_states(12, seed=6, frac=0.95)
    small = m.evaluate(q, SPEED, jacobian=True)  # the fused net in forward mode (12 rows)
    with monkeypatch.context() as mp:
        mp.setattr(ann, "SMALL_JACOBIAN_ROWS", 0)
        batch = m.evaluate(q, SPEED, jacobian=True)  # per net, reverse sweeps
    np.testing.assert_array_equal(small.codes, batch.codes)
    np.testing.assert_allclose(small.forces, batch.forces, rtol=1e-12)
    np.testing.assert_allclose(small.min_film_m, batch.min_film_m, rtol=1e-12)
    scale = np.abs(batch.jacobian).max(axis=2, keepdims=True)  # per state and force
    assert (np.abs(small.jacobian - batch.jacobian) <= 1e-10 * scale).all()
    for i in range(len(q)):
        one = m.evaluate(q[i], SPEED, jacobian=True)  # the fused net
        np.testing.assert_allclose(one.forces[0], batch.forces[i], rtol=1e-12)
        np.testing.assert_allclose(one.min_film_m[0], batch.min_film_m[i], rtol=1e-12)
        np.testing.assert_allclose(one.jacobian[0], batch.jacobian[i], rtol=1e-10,
                                   atol=1e-12 * np.abs(batch.jacobian[i]).max())  # fmt: skip
        np.testing.assert_allclose(m.evaluate(q[i], SPEED).forces[0], batch.forces[i], rtol=1e-12)
    # nets of different depths are not fused and give the same numbers per net
    u = random_model(rate_hidden=(6, 5, 4))
    assert u.fused is None
    np.testing.assert_allclose(u.evaluate(q[0], SPEED).forces[0], u.evaluate(q, SPEED).forces[0],
                               rtol=1e-12)  # fmt: skip
    # large batches run the nets in float32: within 1e-5 of the float64 singles
    big = inside_states(1100, seed=7, frac=0.95)
    fb = m.evaluate(big, SPEED)
    ref = np.array([m.evaluate(big[i], SPEED).forces[0] for i in range(0, 1100, 10)])
    dev = np.abs(fb.forces[::10] - ref) / (np.abs(ref) + 1e-3 * np.abs(ref).max(axis=0))
    assert 0 < dev.max() < 1e-5, dev.max()  # float32, not the float64 numbers


@pytest.mark.parametrize(
    "transform,speed_input,saturation",
    [("asinh", False, 0.0), ("linear", True, 0.0), ("asinh", False, 6.0)],
)
def test_compiled_kernel_equals_the_numpy_paths(transform, speed_input, saturation):
    """The compiled evaluation (``_ann_kernel.evaluate_states``: domain test, film
    coordinates, the fused net block by block in forward mode, gates, transform, learnt
    film) gives the numpy paths' forces, films, Jacobians, codes and messages (states
    inside, outside every limit and film failures; batches and single states), and its
    float32 batches (the rational ``tanh``) numpy's float32 batches within 2e-6."""
    m = random_model(transform, speed_input=speed_input, saturation=saturation, film_bias=0.0)
    w = 1.05 * SPEED if speed_input else SPEED
    rng = np.random.default_rng(21)
    q = np.vstack([inside_states(150, seed=22, frac=0.95),
                   rng.uniform(-1.1, 1.1, (60, 6)) * BOX])  # fmt: skip
    out = {}
    previous = ann._SWITCH.flag
    try:
        for flag in (True, False):
            ann.use_compiled(flag)
            out[flag] = (m.evaluate(q, w, jacobian=True), m.evaluate(q, w),
                         [m.evaluate(q[i], w, jacobian=True) for i in range(0, len(q), 5)],
                         [m.evaluate(q[i], w) for i in range(0, len(q), 5)])  # fmt: skip
        ann.use_compiled(True)
        big = inside_states(1500, seed=23, frac=0.95)
        fast = m.evaluate(big, w)
        ann.use_compiled(False)
        slow = m.evaluate(big, w)
    finally:
        ann.use_compiled(previous)
    (cj, c, cj1, c1), (pj, p, pj1, p1) = out[True], out[False]
    assert set(cj.codes) == {OK, OUTSIDE, FILM}  # every kind of row is compared
    assert cj.messages == pj.messages == c.messages == p.messages
    np.testing.assert_array_equal(cj.codes, pj.codes)
    np.testing.assert_array_equal(c.codes, p.codes)
    np.testing.assert_allclose(cj.forces, pj.forces, rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(c.forces, p.forces, rtol=1e-12, equal_nan=True)
    np.testing.assert_allclose(cj.min_film_m, pj.min_film_m, rtol=1e-12, equal_nan=True)
    ok = cj.ok
    scale = np.abs(pj.jacobian[ok]).max(axis=2, keepdims=True)
    assert (np.abs(cj.jacobian[ok] - pj.jacobian[ok]) <= 1e-10 * scale).all()
    assert np.isnan(cj.jacobian[~ok]).all() and np.isnan(pj.jacobian[~ok]).all()
    for a, b, a1, b1 in zip(cj1, pj1, c1, p1, strict=True):
        assert a.messages == b.messages == a1.messages == b1.messages
        np.testing.assert_allclose(a.forces, b.forces, rtol=1e-12, equal_nan=True)
        np.testing.assert_allclose(a1.forces, b1.forces, rtol=1e-12, equal_nan=True)
        top = np.nanmax(np.abs(b.jacobian), initial=0.0)
        np.testing.assert_allclose(a.jacobian, b.jacobian, rtol=1e-10, atol=1e-12 * top,
                                   equal_nan=True)  # fmt: skip
    np.testing.assert_array_equal(fast.codes, slow.codes)
    ok = fast.ok
    dev = np.abs(fast.forces[ok] - slow.forces[ok]) / (
        np.abs(slow.forces[ok]) + 1e-3 * np.abs(slow.forces[ok]).max(axis=0)
    )
    assert 0 < dev.max() < 2e-6, dev.max()  # another float32 tanh, not another answer


def test_rational_tanh_is_accurate():
    """The compiled batches' ``tanh`` (``_ann_kernel.TANH_P / TANH_Q``): within 2.1e-8
    relative of ``tanh`` in float64 on 2e6 points of [−12, 12] (odd, |t| ≤ 1), and the
    float32 bias-and-tanh pass within 3.2e-7 relative of ``tanh(a + b)``."""
    from solver.forces import _ann_kernel as k

    x = np.linspace(-12.0, 12.0, 2_000_001)
    t = np.array([k.tanh_rational(v) for v in x[::97]])
    ref = np.tanh(x[::97])
    rel = np.abs(t - ref) / np.maximum(np.abs(ref), 1e-300)
    assert rel.max() <= 2.1e-8, rel.max()
    assert (np.abs(t) <= 1.0).all()
    np.testing.assert_array_equal(t, -np.array([k.tanh_rational(-v) for v in x[::97]]))
    rng = np.random.default_rng(3)
    a = (rng.normal(0.0, 4.0, (2000, 37))).astype(np.float32)
    b = rng.normal(0.0, 1.0, 37).astype(np.float32)
    ref = np.tanh(a.astype(float) + b.astype(float))
    k.bias_tanh32(a, b)
    rel = np.abs(a.astype(float) - ref) / np.abs(ref)
    assert a.dtype == np.float32 and rel.max() <= 3.2e-7, rel.max()


@pytest.mark.parametrize(
    "transform,speed_input,saturation",
    [("asinh", False, 0.0), ("linear", True, 0.0), ("asinh", False, 6.0)],
)
def test_analytic_jacobian_equals_finite_differences(path, transform, speed_input, saturation):
    m = random_model(transform, speed_input=speed_input, saturation=saturation)
    assert m.analytic_jacobian
    q = inside_states(8, seed=4)
    w = 1.05 * SPEED if speed_input else SPEED
    fb = m.evaluate(q, w, jacobian=True)
    assert fb.ok.all() and fb.jacobian.shape == (8, 3, 6)
    # the protocol's steps, refined 10x: central differences err by O(step²)
    steps = fd_steps(SPEC.collar_outer_radius_m) / 10
    J, codes, _ = fd_jacobian(m, q, w, steps)
    assert (codes == OK).all()
    scale = np.abs(J).max(axis=(0, 1))  # per state column
    np.testing.assert_allclose(fb.jacobian / scale, J / scale, rtol=0, atol=5e-6)
    J2 = fd_jacobian(m, q, w, 2 * steps)[0]  # the difference shrinks as step² (analytic)
    e1, e2 = np.abs(fb.jacobian - J).max(), np.abs(fb.jacobian - J2).max()
    assert 2.5 < e2 / e1 < 6
    one = m.evaluate(q[2], w, jacobian=True)  # the fused single-state path
    np.testing.assert_allclose(one.jacobian[0] / scale, J[2] / scale, rtol=0, atol=5e-6)


# ------------------------------------------------------------------------------ training
def _quadratic_map(x):
    A = np.array(
        [
            [1.0, -0.5, 0.3, 0.2, 0.0, 0.1],
            [0.0, 0.8, -0.4, 0.0, 0.5, -0.2],
            [0.3, 0.0, 0.6, -0.7, 0.1, 0.4],
        ]
    )
    return x @ A.T + 0.3 * x[:, [0]] * x[:, [1, 2, 3]] + 0.1


def test_tiny_fits_are_reproducible_and_a_differenced_fit_vanishes_at_rest():
    pytest.importorskip("torch")
    from solver.forces.ann import ranges_of
    from solver.forces.ann_train import TrainConfig, fit_mlp

    x = np.random.default_rng(5).uniform(-1, 1, (400, 6))
    f = to_unit(_quadratic_map(x), *ranges_of(_quadratic_map(x)))  # scaled as in training
    cfg = TrainConfig(seed=7, max_epochs=300, patience=50, threads=1, output_transform="linear")
    a = fit_mlp(x, f, (10,), cfg)
    assert a.mse["val"] < 3e-5 and a.mse["test"] < 3e-5, a.mse
    assert a.epochs <= 300 and a.best_epoch >= 100
    assert {k: v.size for k, v in a.rows.items()} == {"train": 320, "val": 60, "test": 20}
    b = fit_mlp(x, f, (10,), cfg)
    for wa, wb in zip(
        a.network.weights + a.network.biases, b.network.weights + b.network.biases, strict=True
    ):
        np.testing.assert_array_equal(wa, wb)
    c = fit_mlp(x, f, (10,), TrainConfig(**{**cfg.__dict__, "seed": 8, "max_epochs": 3}))
    assert not np.array_equal(a.network.weights[0], c.network.weights[0])
    # the rate part of the map (what changes with the last three inputs) learnt as a
    # gated net Σ_j x_j out_j(x): it fits, and it is exactly zero at rest
    x0 = x.copy()
    x0[:, 3:] = 0.0
    target = f - to_unit(_quadratic_map(x0), *ranges_of(_quadratic_map(x)))
    d = fit_mlp(x, target, (10,), cfg, gates=x[:, 3:])
    assert d.mse["val"] < 3e-5, d.mse
    assert d.network.n_outputs == 9
    pred = np.einsum("nj,njk->nk", x[:, 3:], d.network.forward(x).reshape(-1, 3, 3))
    assert np.abs(pred - target).max() < 0.05 * np.abs(target).max()
    # a masked-out target entry does not pull the fit
    mask = np.ones(f.shape, bool)
    mask[:50, 0] = False
    bad = f.copy()
    bad[:50, 0] = 1e6
    e = fit_mlp(x, bad, (10,), cfg, mask=mask)
    assert e.mse["val"] < 3e-5, e.mse


def test_training_without_torch_says_how_to_install(monkeypatch):
    from solver.forces import ann_train

    monkeypatch.setitem(sys.modules, "torch", None)  # import torch -> ImportError
    with pytest.raises(AnnError, match=r"pip install torch==2\.13\.0"):
        ann_train.require_torch()


# -------------------------------------------------------------------------------- domain
def _with_box(m, lo, hi):
    return AnnForceModel(m.stages, m.coords, lo, hi, m.domain, m.failure_film_m,
                         m.output_transform, m.output_scale)  # fmt: skip


def test_domain_flags_training_ranges_barrel_and_speed(path):
    m = random_model()
    narrow = _with_box(m, m.x_lo * 0.5, m.x_hi * 0.5)
    q = np.array(
        [
            [10e-6, 0, 0, 0, 0, 0],  # inside
            [90e-6, 0, 0, 0, 0, 0],  # outside the narrow training range of y, in barrel
            [0, 0, 0, 0.3, 0, 0],  # ydot beyond the narrow range
            [150e-6, 0, 0, 0, 0, 0],  # beyond the narrow range (and inside the barrel)
            [165e-6, 0, 0, 0, 0, 0],  # outside the barrel (|y| > 160 µm)
            [140e-6, 1.4e-4, 1.4e-4, 0, 0, 0],  # collar-edge film below h_min
        ]
    )
    fb = narrow.evaluate(q, SPEED)
    assert list(fb.codes) == [OK, OUTSIDE, OUTSIDE, OUTSIDE, OUTSIDE, OUTSIDE]
    assert np.isfinite(fb.forces[0]).all() and np.isnan(fb.forces[1:]).all()
    assert np.isnan(fb.min_film_m[1:]).all()
    assert "training ranges: y" in fb.messages[1] and "ydot" in fb.messages[2]
    assert "160 µm" in fb.messages[4] and "collar-edge film" in fb.messages[5]
    # another speed than the trained one
    other = m.evaluate(q[:1], 0.9 * SPEED, jacobian=True)
    assert other.codes[0] == OUTSIDE and "speed" in other.messages[0]
    assert np.isnan(other.forces).all() and np.isnan(other.jacobian).all()
    # with the speed as an input, speeds in the trained range are in the domain
    ms = random_model(speed_input=True)
    assert ms.evaluate(q[:1], 1.05 * SPEED).ok.all()
    assert ms.evaluate(q[:1], 1.2 * SPEED).codes[0] == OUTSIDE


def test_fast_domain_path_agrees_with_the_full_checks():
    # states on both sides of every limit: |y|, the collar-edge film, ydot, tilt rates,
    # the (narrowed) training range of theta; one by one (the float path) and in batches
    m = random_model()
    m = _with_box(m, m.x_lo * [1, 0.8, 1, 1, 1, 1], m.x_hi)
    rng = np.random.default_rng(11)
    q = rng.uniform(-1.08, 1.08, (400, 6)) * BOX
    ref_dom, _ = m.domain.check(q, SPEED)
    in_box = ((q >= m.x_lo) & (q <= m.x_hi)).all(axis=1)
    ref = np.where((ref_dom == OK) & in_box, OK, OUTSIDE)
    assert 50 < np.count_nonzero(ref == OK) < 350  # both kinds present
    one = np.array([m.check(q[i], SPEED)[0][0] for i in range(len(q))])
    np.testing.assert_array_equal(one, ref)
    np.testing.assert_array_equal(m.check(q, SPEED)[0], ref)
    inside = q[ref == OK]
    assert m._inside(inside, SPEED) and not m._inside(q, SPEED)
    assert not m._inside(inside[:1], 1.01 * SPEED)
    # the compiled kernel's own domain test (batch and one by one), against the same codes
    previous = ann._SWITCH.flag
    try:
        ann.use_compiled(True)
        np.testing.assert_array_equal(m.evaluate(q, SPEED).codes, ref)
        one = np.array([m.evaluate(q[i], SPEED).codes[0] for i in range(0, len(q), 7)])
        np.testing.assert_array_equal(one, ref[::7])
    finally:
        ann.use_compiled(previous)


def test_learnt_film_at_or_below_the_failure_film_is_a_film_failure(path):
    # the film output g₄ = ln(h/h_fail): a net whose film output sits near 0 fails some
    # states; exactly those with h <= h_fail, with NaN forces and the film reported
    m = random_model(film_bias=0.0)
    q = inside_states(200, seed=9, frac=0.9)
    fb = m.evaluate(q, SPEED, jacobian=True)
    h = SPEC.failure_film_m * np.exp(m.learnt(q)[:, 3])
    np.testing.assert_allclose(fb.min_film_m, h, rtol=1e-12)
    fail = h <= SPEC.failure_film_m
    assert 10 < fail.sum() < 190
    np.testing.assert_array_equal(fb.codes == FILM, fail)
    assert np.isnan(fb.forces[fail]).all() and np.isfinite(fb.forces[~fail]).all()
    assert np.isnan(fb.jacobian[fail]).all()
    i = int(np.flatnonzero(fail)[0])
    assert "film failure" in fb.messages[i] and f"{h[i] * 1e6:.2f} µm" in fb.messages[i]
    one = m.evaluate(q[i], SPEED)
    assert one.codes[0] == FILM and np.isnan(one.forces).all()


# --------------------------------------------------------------------------------- files
def _sidecar_for(m: AnnForceModel, spec, **extra):
    return {
        "inputs": ["y", "theta", "psi", "ydot", "thetadot", "psidot"],
        "outputs": ["fy", "mx", "mz"],
        "input_min": m.x_lo.tolist(),
        "input_max": m.x_hi.tolist(),
        "film_coordinates": {"half_clearance_m": H, "collar_radius_m": R},
        "stages": {
            name: {
                "input_min": st.x_lo.tolist(),
                "input_max": st.x_hi.tolist(),
                "output_min": st.g_lo.tolist(),
                "output_max": st.g_hi.tolist(),
                "gate_scale": st.gate_scale.tolist(),
                "gate_saturation": st.gate_saturation.tolist(),
            }
            for (name, _, _), st in zip(STAGES, m.stages, strict=True)
        },  # fmt: skip
        "output_transform": {"kind": "asinh", "scale": [3e4, 700, 700]},
        "failure_film_m": spec.failure_film_m,
        "speed_rad_s": [SPEED, SPEED],
        "bearing": {"path": spec.source, "sha256": file_sha256(spec.source)},
        "solver": solver_settings(spec),
        **extra,
    }


def test_files_round_trip_and_wrong_bearing_is_refused(tmp_path):
    q = inside_states(3)
    sat = random_model(saturation=5.0)  # the gate saturation travels in the sidecar
    write_ann(tmp_path / "sat.npz", [st.network for st in sat.stages], _sidecar_for(sat, SPEC))
    np.testing.assert_allclose(load(SPEC, path=tmp_path / "sat.npz").evaluate(q, SPEED).forces,
                               sat.evaluate(q, SPEED).forces, rtol=1e-13)  # fmt: skip
    m = random_model()
    path = tmp_path / "ann.npz"
    write_ann(path, [st.network for st in m.stages], _sidecar_for(m, SPEC))
    back = load(SPEC, path=path)
    np.testing.assert_allclose(back.evaluate(q, SPEED).forces, m.evaluate(q, SPEED).forces,
                               rtol=1e-13)  # fmt: skip
    # another bearing file: both hashes named
    other = tmp_path / "thrust_bearing.toml"
    other.write_text(open(SPEC.source).read() + "\n# another bearing\n")
    spec2 = load_thrust_bearing(other)
    with pytest.raises(AnnError) as exc:
        load(spec2, path=path)
    assert file_sha256(SPEC.source) in str(exc.value) and file_sha256(other) in str(exc.value)
    # the same file with other solver settings (viscosity) is another bearing too
    with pytest.raises(AnnError, match="solver settings"):
        load(SPEC.with_viscosity(0.02), path=path)
    # a version-1 sidecar (one net) is refused with what to do
    side = json.loads(sidecar_path(path).read_text())
    sidecar_path(path).write_text(json.dumps({**side, "version": 1}))
    with pytest.raises(AnnError, match="version 1.*retrain"):
        read_ann(path)
    sidecar_path(path).write_text(json.dumps(side))
    # weights that are not the sidecar's
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    arrays["rate_W0"] = arrays["rate_W0"] * 2
    np.savez(path, **arrays)
    with pytest.raises(AnnError, match="sha256"):
        read_ann(path)


# ---------------------------------------------------------------------------- shipped net
def test_shipped_net_matches_fresh_reynolds_states():
    m = make_force_model("ann", SPEC)
    assert isinstance(m, AnnForceModel) and m.fused is not None
    assert m.network.hidden == tuple(m.sidecar["architecture"]["rate"]["hidden"])
    # fresh states (not design points): at rest on and off the S-curve's path, in motion
    q = np.array(
        [
            [3.3e-6, 0.0, 0.0, 0.0, 0.0, 0.0],
            [-87.1e-6, 0.0, 0.0, 0.0, 0.0, 0.0],
            [101.7e-6, 1e-4, 0.0, 0.0, 0.0, 0.0],
            [-80e-6, 5.3e-5, 1.1e-5, 0.0, 0.0, 0.0],
            [60e-6, 0.0, -8e-5, 0.05, 0.0, 0.0],
            [-40e-6, 2e-5, 3e-5, -0.02, 0.03, -0.02],
            [110e-6, -3e-5, 0.0, 0.0, 0.05, 0.0],
        ]
    )
    ref = evaluate_many(SPEC, q, SPEED)
    fb = m.evaluate(q, SPEED, jacobian=True)
    assert fb.ok.all() and not ref.failed.any()
    # at rest the static nets: F_y within 1 % + 100 N (a wrong film weight, transform or
    # stage sum is off by 10–1000 %); moments and states in motion within 5 % + 300 N m,
    # F_y in motion within 5 % + 5 kN (the net's absolute F_y error at moderate states in
    # motion: median 1.0 kN, p95 4.1 kN, docs/ann.md; 3e-5 of F_y's range over the barrel)
    rest = np.abs(q[:, 3:]).max(axis=1) == 0
    err = np.abs(fb.forces - ref.forces)
    static_tol = 0.01 * np.abs(ref.forces[rest, 0]) + 100.0
    assert (err[rest, 0] <= static_tol).all(), (fb.forces, ref.forces)
    tol = 0.05 * np.abs(ref.forces) + [5e3, 300.0, 300.0]
    assert (err <= tol).all(), (fb.forces, ref.forces)
    # the learnt film within 15 % + 1 µm of the solver's
    assert (np.abs(fb.min_film_m - ref.min_film_m) <= 0.15 * ref.min_film_m + 1e-6).all()
    # axial stiffness at rest against a central difference of the Reynolds solver
    i = 1
    dy = 0.5e-6
    pm = np.array([q[i] + [dy, 0, 0, 0, 0, 0], q[i] - [dy, 0, 0, 0, 0, 0]])
    k_ref = -np.diff(evaluate_many(SPEC, pm, SPEED).forces[::-1, 0])[0] / (2 * dy)
    assert abs(-fb.jacobian[i, 0, 0] / k_ref - 1) < 0.03


def test_shipped_net_single_state_jacobian_equals_finite_differences(monkeypatch, path):
    """The single-state forward-mode Jacobian (the integrators' call: one state, every
    other step) of the shipped net against central differences of its forces, which
    converge as step² (a dropped product-rule or chain-rule term is off by O(1)), and
    against the per-net reverse sweep of the batched path."""
    m = make_force_model("ann", SPEC)
    q = np.array(
        [
            [3.3e-6, 0.0, 0.0, 0.0, 0.0, 0.0],  # at rest: line net only (gates zero)
            [101.7e-6, 1e-4, 0.0, 0.0, 0.0, 0.0],
            [-40e-6, 2e-5, 3e-5, -0.02, 0.03, -0.02],
            [110e-6, -3e-5, 0.0, 0.0, 0.05, 0.0],
            [-120e-6, 4e-5, -6e-5, 0.08, -0.04, 0.06],
        ]
    )
    with monkeypatch.context() as mp:
        mp.setattr(ann, "SMALL_JACOBIAN_ROWS", 0)
        batch = m.evaluate(q, SPEED, jacobian=True)  # per net, reverse sweeps
    small = m.evaluate(q, SPEED, jacobian=True)  # the fused net in forward mode (5 rows)
    assert batch.ok.all() and small.ok.all()
    scale = np.abs(batch.jacobian).max(axis=2, keepdims=True)
    assert (np.abs(small.jacobian - batch.jacobian) <= 1e-10 * scale).all()
    steps = fd_steps(SPEC.collar_outer_radius_m) / 10
    J1, codes, _ = fd_jacobian(m, q, SPEED, steps)
    J2 = fd_jacobian(m, q, SPEED, 2 * steps)[0]
    assert (codes == OK).all()
    for i in range(len(q)):
        one = m.evaluate(q[i], SPEED, jacobian=True)  # the fused forward-mode path
        J = one.jacobian[0]
        scale = np.abs(J1[i]).max(axis=1, keepdims=True)  # per force
        dev = np.abs(J - batch.jacobian[i]) / scale
        assert dev.max() < 1e-10, (i, dev.max())
        np.testing.assert_allclose(one.forces[0], batch.forces[i], rtol=1e-12)
        e1, e2 = np.abs(J - J1[i]) / scale, np.abs(J - J2[i]) / scale
        # 3e-7 .. 8e-5 of each force's largest entry (the last state, near the wall and
        # fast, is the most curved), a quarter of that at half the step
        assert e1.max() < 3e-4, (i, e1.max())
        assert 3.5 < e2.max() / e1.max() < 4.5, (i, e1.max(), e2.max())


def test_shipped_net_flags_fresh_film_failures():
    # states the Reynolds solver fails (films of 2–3.5 µm at the thin trailing edges near
    # the walls, tilted, in motion) come back as film_failure; states with films of
    # 9–10 µm (twice the threshold) and the centre as ok
    m = make_force_model("ann", SPEC)
    q = np.array(
        [
            [-159.61e-6, 3.067e-05, 2.376e-05, 0.1959, 0.1418, 0.1390],
            [-146.36e-6, -6.412e-05, 6.687e-05, 0.3393, 0.1120, -0.1069],
            [-128.99e-6, 1.4493e-4, -1.0589e-4, 0.0350, -0.1198, 0.1027],
            [-117.27e-6, 1.116e-4, 1.0435e-4, 0.1854, 0.1253, -0.1171],
            [-121.02e-6, -1.0855e-4, 1.2237e-4, -0.3712, 0.1007, -0.0539],
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ]
    )
    ref = evaluate_many(SPEC, q, SPEED)
    fb = m.evaluate(q, SPEED)
    np.testing.assert_array_equal(fb.codes == FILM, ref.failed), (ref.min_film_m, fb.min_film_m)
    assert ref.failed[:3].all() and not ref.failed[3:].any()
    assert np.isnan(fb.forces[:3]).all() and np.isfinite(fb.forces[3:]).all()


def test_shipped_sidecar_has_the_documented_keys_and_reproduction_commands():
    path = default_model_path() / "surrogates" / "ann.npz"
    _, meta = read_ann(path)
    assert set(SIDECAR_KEYS) <= set(meta)
    assert meta["command"].startswith("ssv train ") and "--seed" in meta["command"]
    assert meta["dataset_command"] and all(
        c.startswith("ssv dataset ") for c in meta["dataset_command"]
    )
    # each training file is identified by its rows too (its file hash changes with the time
    # stamps of every regeneration)
    assert all(re.fullmatch(r"[0-9a-f]{64}", f["data_sha256"]) for f in meta["dataset"]["files"])
    doc = (REPO_ROOT / "docs" / "ann.md").read_text()
    assert meta["command"] in doc and all(c in doc for c in meta["dataset_command"])
    for key in SIDECAR_KEYS:
        assert f"`{key}`" in doc, key


# ----------------------------------------------------------------------------- ssv train
def _tiny_dataset(tmp_path, n=420):
    """Synthetic rows of the three kinds: aligned at rest, tilted at rest, in motion; a
    few film failures (film learnt, forces not)."""
    rng = np.random.default_rng(9)
    x = rng.uniform(-1, 1, (n, 6)) * BOX * [0.7, 0.5, 0.5, 1, 1, 1]
    x[:60, 1:] = 0.0
    x[60:180, 3:] = 0.0
    f = _quadratic_map(x / BOX) * [1e5, 1e3, 1e3]
    h = 40e-6 * (1 - x[:, 0] / 2e-4) - 0.1 * np.abs(x[:, 1]) * R
    codes = np.zeros(n, np.int8)
    codes[::60] = FILM  # film_failure rows: their forces are never trained on
    f[::60] = np.nan
    meta = {
        "format": "ssv-dataset",
        "version": 1,
        "bearing": {"path": SPEC.source, "sha256": file_sha256(SPEC.source)},
        "solver": solver_settings(SPEC),
        "seed": 1,
        "design": {"text": "custom"},
        "command": "ssv dataset --design lhs:420 --seed 1 --out tiny.npz",
    }
    ds = Dataset(x, np.full(n, SPEED), f, codes, h, np.zeros(n, np.int16), ("custom",), meta)
    return write_dataset(tmp_path / "tiny.npz", ds)


def test_ssv_train_writes_weights_and_sidecar(tmp_path, capsys):
    pytest.importorskip("torch")
    data = _tiny_dataset(tmp_path)
    out = tmp_path / "net" / "ann.npz"
    rc = ssv(["train", "--dataset", str(data), "--arch", "8,4", "--static-arch", "6,4",
              "--line-arch", "4,4", "--max-epochs", "40", "--patience", "10", "--seed", "3",
              "--threads", "1", "--out", str(out)])  # fmt: skip
    assert rc == 0
    text = capsys.readouterr().out
    assert "MSE (scaled)" in text and all(name in text for name, _, _ in STAGES)
    meta = json.loads(sidecar_path(out).read_text())
    assert set(SIDECAR_KEYS) <= set(meta)
    arch = meta["architecture"]
    assert arch["rate"] == {
        "inputs": 6,
        "hidden": [8, 4],
        "outputs": 12,  # 4 learnt outputs per rate gate (ydot, thetadot, psidot)
        "activation": "tanh",
        "output_activation": "linear",
        "parameters": 6 * 8 + 8 + 8 * 4 + 4 + 4 * 12 + 12,
    }
    assert arch["line"]["inputs"] == 1 and arch["static"]["inputs"] == 3
    assert meta["dataset"]["rows"] == 420 and meta["dataset"]["training_rows"] == 413
    assert (meta["dataset"]["line_rows"], meta["dataset"]["static_rows"],
            meta["dataset"]["rate_rows"]) == (60, 120, 240)  # fmt: skip
    (record,) = meta["dataset"]["files"]
    assert record["sha256"] == file_sha256(data) and record["path"] == str(data)
    assert record["data_sha256"] == read_dataset(data, SPEC).content_sha256()
    assert record["excluded_rows"] == {"film_failure": 7} and record["film_rows"] == 420
    assert meta["bearing"]["sha256"] == file_sha256(SPEC.source)
    assert meta["training"]["seed"] == 3 and meta["training"]["split"] == [0.8, 0.15, 0.05]
    assert sum(meta["training"]["rate"]["sizes"].values()) == 240
    assert set(meta["mse"]) == {"line", "static", "rate"}
    assert "--arch 8,4" in meta["command"] and "--seed 3" in meta["command"]
    assert meta["dataset_command"] == ["ssv dataset --design lhs:420 --seed 1 --out tiny.npz"]
    m = load(SPEC, path=out)
    assert m.fused is not None and m.evaluate(inside_states(2), SPEED).codes.max() <= FILM
    # a single-speed dataset cannot train a speed input
    assert ssv(["train", "--dataset", str(data), "--speed-input", "--out", str(out)]) == 2


def test_ssv_train_needs_rows_at_rest(tmp_path):
    pytest.importorskip("torch")
    from solver.forces.ann_train import train_network

    x = inside_states(100, seed=2)  # all in motion
    with pytest.raises(AnnError, match="factorial-ends:61x9x9x1x1x1"):
        train_network(x, _quadratic_map(x / BOX), np.full(100, 3e-5), SPEC)


# -------------------------------------------------------------------------------- imports
def test_inference_never_imports_torch():
    code = (
        "import sys, solver, solver.forces, solver.forces.ann, solver.cli.main as m\n"
        "from solver.forces import make_force_model\n"
        "from solver.thrust import load_thrust_bearing\n"
        "from solver.paths import default_model_path\n"
        "spec = load_thrust_bearing(default_model_path() / 'thrust_bearing.toml')\n"
        "make_force_model('ann', spec).evaluate([[0, 0, 0, 0, 0, 0]], 376.99111843077515)\n"
        "m.build_parser()\n"
        "print('torch' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_docs_python_example_runs():
    import re

    doc = (REPO_ROOT / "docs" / "ann.md").read_text()
    (block,) = re.findall(r"```python\n(.*?)\n```", doc, flags=re.S)
    env: dict = {}
    exec(compile(block, "docs/ann.md", "exec"), env)
    fb = env["fb"]
    assert fb.ok.all() and fb.forces.shape == (1, 3) and fb.jacobian.shape == (1, 3, 6)
    assert fb.min_film_m.shape == (1,)


def _reynolds_rows(tmp_path):
    """A tiny real dataset (the Reynolds solver): 25 aligned states and 26 tilted states
    at rest, 120 states in motion with |ydot| >= 0.1 m/s (none near rest)."""
    rng = np.random.default_rng(4)
    line = np.zeros((25, 6))
    line[:, 0] = np.linspace(-120e-6, 120e-6, 25)
    static = np.zeros((26, 6))
    static[:, 0] = np.tile(np.linspace(-120e-6, 120e-6, 13), 2)
    static[:, 1] = np.repeat([-5e-5, 5e-5], 13)
    moving = np.zeros((120, 6))
    moving[:, 0] = rng.uniform(-120e-6, 120e-6, 120)
    moving[:, 1:3] = rng.uniform(-5e-5, 5e-5, (120, 2))
    moving[:, 3] = rng.choice([-1.0, 1.0], 120) * rng.uniform(0.1, 0.4, 120)
    moving[:, 4:6] = rng.uniform(-0.05, 0.05, (120, 2))
    x = np.concatenate([line, static, moving])
    ref = evaluate_many(SPEC, x, SPEED)
    assert not ref.failed.any()
    meta = {
        "format": "ssv-dataset",
        "version": 1,
        "bearing": {"path": SPEC.source, "sha256": file_sha256(SPEC.source)},
        "solver": solver_settings(SPEC),
        "seed": 4,
        "design": {"text": "custom"},
        "command": "ssv dataset --design custom --seed 4 --out reynolds.npz",
    }
    n = len(x)
    ds = Dataset(x, np.full(n, SPEED), ref.forces, np.zeros(n, np.int8), ref.min_film_m,
                 np.zeros(n, np.int16), ("custom",), meta)  # fmt: skip
    return write_dataset(tmp_path / "reynolds.npz", ds)


def test_damping_at_rest_is_the_reynolds_linearization(tmp_path):
    """``ssv train --damping-at-rest``: the rate net's R_j(x, 0) are fitted to the exact
    linearization's C at the 51 rows at rest, so the trained net's damping at rest
    ``−∂F/∂v`` at fresh static states equals solver.thrust.linearize's C (its rows in
    motion have |ydot| >= 0.1 m/s: without these rows the damping at rest is an
    extrapolation, 15–80 % off on this set). A wrong sign, gate scale, output transform
    derivative or film weight in the targets is off by O(1)."""
    pytest.importorskip("torch")
    from solver.thrust import linearize

    data = _reynolds_rows(tmp_path)
    out = tmp_path / "ann.npz"
    rc = ssv(["train", "--dataset", str(data), "--arch", "10,10", "--static-arch", "6,6",
              "--line-arch", "6,6", "--max-epochs", "150", "--rate-max-epochs", "400",
              "--patience", "100", "--seed", "0", "--threads", "1", "--damping-at-rest",
              "--damping-weight", "10", "--out", str(out)])  # fmt: skip
    assert rc == 0
    meta = json.loads(sidecar_path(out).read_text())
    assert meta["dataset"]["damping_rows"] == 51 and meta["training"]["damping_at_rest"]
    assert "--damping-at-rest --damping-weight 10" in meta["command"]
    q = np.zeros((4, 6))
    q[:, 0] = [-95e-6, -33e-6, 41e-6, 87e-6]
    q[:, 1] = [0.0, 2e-5, 0.0, -3e-5]
    C = np.array([linearize(SPEC, r[0], SPEED, r[1], r[2]).C for r in q])
    fb = load(SPEC, path=out).evaluate(q, SPEED, jacobian=True)
    assert fb.ok.all()
    # C_yy (0.24–3.8 MN s/m here) within 10 % (these tiny nets reach 0.4–5 %; with weight
    # 1 or without the rows at rest 15–80 %; the tilt dampings, small against the
    # moments' scale, are learnt to ~35 %)
    np.testing.assert_allclose(-fb.jacobian[:, 0, 3], C[:, 0, 0], rtol=0.10)
