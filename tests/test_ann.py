"""The ``ann`` force model (SPEC §7.3, issue 10): numpy inference against torch, the
analytic Jacobian against finite differences, training reproducibility, scalings, the
domain, the bearing check, the shipped net against fresh Reynolds states, ``ssv train``
and the import boundary (torch only when training)."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from solver.cli.main import main as ssv
from solver.doe.dataset import Dataset, file_sha256, solver_settings, write_dataset
from solver.forces import BarrelDomain, fd_jacobian, fd_steps, make_force_model
from solver.forces.ann import (
    SIDECAR_KEYS,
    AnnError,
    AnnForceModel,
    Network,
    from_unit,
    inverse_outputs,
    load,
    read_ann,
    sidecar_path,
    to_unit,
    transform_outputs,
    write_ann,
)
from solver.forces.base import OK, OUTSIDE
from solver.paths import REPO_ROOT, default_model_path
from solver.thrust import evaluate_many, load_thrust_bearing

SPEED = 3600 * 2 * math.pi / 60
SPEC = load_thrust_bearing(default_model_path() / "thrust_bearing.toml")
BOX = np.array([160e-6, 2e-4, 2e-4, 0.4, 0.15, 0.15])  # SPEC §3 feasible box


def random_network(sizes, seed=0) -> Network:
    rng = np.random.default_rng(seed)
    ws = [
        rng.normal(0, 1 / math.sqrt(sizes[k]), (sizes[k + 1], sizes[k]))
        for k in range(len(sizes) - 1)
    ]
    return Network(tuple(ws), tuple(rng.normal(0, 0.3, s) for s in sizes[1:]))


def random_model(transform="asinh", hidden=(12, 9), speed_input=False) -> AnnForceModel:
    d = 7 if speed_input else 6
    x_lo, x_hi = -BOX, BOX.copy()
    if speed_input:
        x_lo, x_hi = np.append(x_lo, 0.8 * SPEED), np.append(x_hi, 1.1 * SPEED)
    lo, hi = (x_lo[6], x_hi[6]) if speed_input else (SPEED, SPEED)
    dom = BarrelDomain.of(SPEC, speed_min_rad_s=lo, speed_max_rad_s=hi)
    return AnnForceModel(
        random_network((d, *hidden, 3)),
        x_lo,
        x_hi,
        [-4.0, -9, -8],
        [6.0, 9, 8],
        dom,
        transform,
        [3e4, 700, 700],
    )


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


def test_folded_physical_network_equals_explicit_scaling():
    m = random_model()
    q = inside_states(20)
    g = from_unit(m.network.forward(to_unit(q, m.x_lo, m.x_hi)), m.f_lo, m.f_hi)
    F = inverse_outputs(g, "asinh", m.output_scale)[0]
    np.testing.assert_allclose(m.evaluate(q, SPEED).forces, F, rtol=1e-11)
    np.testing.assert_allclose(m.evaluate(q[3], SPEED).forces[0], F[3], rtol=1e-11)


@pytest.mark.parametrize("transform,speed_input", [("asinh", False), ("linear", True)])
def test_analytic_jacobian_equals_finite_differences(transform, speed_input):
    m = random_model(transform, speed_input=speed_input)
    assert m.analytic_jacobian
    q = inside_states(8, seed=4)
    w = 1.05 * SPEED if speed_input else SPEED
    fb = m.evaluate(q, w, jacobian=True)
    assert fb.ok.all() and fb.jacobian.shape == (8, 3, 6)
    # the protocol's steps, refined 10x: central differences err by O(step²) (1e-6 here)
    steps = fd_steps(SPEC.collar_outer_radius_m) / 10
    J, codes, _ = fd_jacobian(m, q, w, steps)
    assert (codes == OK).all()
    scale = np.abs(J).max(axis=(0, 1))  # per state column
    np.testing.assert_allclose(fb.jacobian / scale, J / scale, rtol=0, atol=5e-6)
    J2 = fd_jacobian(m, q, w, 2 * steps)[0]  # the difference shrinks as step² (analytic)
    e1, e2 = np.abs(fb.jacobian - J).max(), np.abs(fb.jacobian - J2).max()
    assert 2.5 < e2 / e1 < 6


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


def test_tiny_training_fits_a_smooth_map_and_is_reproducible():
    pytest.importorskip("torch")
    from solver.forces.ann_train import TrainConfig, train_network

    x = np.random.default_rng(5).uniform(-1, 1, (400, 6))
    f = _quadratic_map(x)
    cfg = TrainConfig(
        hidden=(10,), seed=7, max_epochs=300, patience=50, threads=1, output_transform="linear"
    )
    a = train_network(x, f, cfg)
    assert a.mse["val"] < 3e-5 and a.mse["test"] < 3e-5, a.mse
    assert a.epochs <= 300 and a.best_epoch >= 100
    assert {k: v.size for k, v in a.rows.items()} == {"train": 320, "val": 60, "test": 20}
    b = train_network(x, f, cfg)
    for wa, wb in zip(
        a.network.weights + a.network.biases, b.network.weights + b.network.biases, strict=True
    ):
        np.testing.assert_array_equal(wa, wb)
    c = train_network(x, f, TrainConfig(**{**cfg.__dict__, "seed": 8, "max_epochs": 3}))
    assert not np.array_equal(a.network.weights[0], c.network.weights[0])


def test_training_without_torch_says_how_to_install(monkeypatch):
    from solver.forces import ann_train

    monkeypatch.setitem(sys.modules, "torch", None)  # import torch -> ImportError
    with pytest.raises(AnnError, match=r"pip install torch==2\.13\.0"):
        ann_train.require_torch()


# -------------------------------------------------------------------------------- domain
def test_domain_flags_training_ranges_barrel_and_speed():
    m = random_model()
    narrow = AnnForceModel(
        m.network,
        m.x_lo * 0.5,
        m.x_hi * 0.5,
        m.f_lo,
        m.f_hi,
        m.domain,
        m.output_transform,
        m.output_scale,
    )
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
    m = AnnForceModel(m.network, m.x_lo * [1, 0.8, 1, 1, 1, 1], m.x_hi, m.f_lo, m.f_hi,
                      m.domain, m.output_transform, m.output_scale)  # fmt: skip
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


# --------------------------------------------------------------------------------- files
def _sidecar_for(spec, **extra):
    return {
        "inputs": ["y", "theta", "psi", "ydot", "thetadot", "psidot"],
        "outputs": ["fy", "mx", "mz"],
        "input_min": (-BOX).tolist(),
        "input_max": BOX.tolist(),
        "output_min": [-4.0, -9, -8],
        "output_max": [6.0, 9, 8],
        "output_transform": {"kind": "asinh", "scale": [3e4, 700, 700]},
        "speed_rad_s": [SPEED, SPEED],
        "bearing": {"path": spec.source, "sha256": file_sha256(spec.source)},
        "solver": solver_settings(spec),
        **extra,
    }


def test_files_round_trip_and_wrong_bearing_is_refused(tmp_path):
    net = random_network((6, 5, 3))
    path = tmp_path / "ann.npz"
    write_ann(path, net, _sidecar_for(SPEC))
    m = load(SPEC, path=path)
    q = inside_states(3)
    np.testing.assert_allclose(
        m.evaluate(q, SPEED).forces, random_model_from(net).evaluate(q, SPEED).forces, rtol=1e-13
    )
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
    # weights that are not the sidecar's
    np.savez(
        path,
        **{
            "W0": net.weights[0] * 2,
            "b0": net.biases[0],
            "W1": net.weights[1],
            "b1": net.biases[1],
        },
    )
    with pytest.raises(AnnError, match="sha256"):
        read_ann(path)


def random_model_from(net):
    dom = BarrelDomain.of(SPEC, speed_min_rad_s=SPEED, speed_max_rad_s=SPEED)
    return AnnForceModel(net, -BOX, BOX, [-4.0, -9, -8], [6.0, 9, 8], dom, "asinh", [3e4, 700, 700])


# ---------------------------------------------------------------------------- shipped net
def test_shipped_net_matches_fresh_reynolds_states():
    m = make_force_model("ann", SPEC)
    assert isinstance(m, AnnForceModel) and m.network.hidden == tuple(
        m.sidecar["architecture"]["hidden"]
    )
    q = np.array(
        [
            [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            [-80e-6, 5e-5, 0.0, 0.0, 0.0, 0.0],
            [60e-6, 0.0, -8e-5, 0.05, 0.0, 0.0],
            [-40e-6, 2e-5, 3e-5, -0.02, 0.03, -0.02],
            [110e-6, -3e-5, 0.0, 0.0, 0.05, 0.0],
        ]
    )
    ref = evaluate_many(SPEC, q, SPEED).forces
    fb = m.evaluate(q, SPEED, jacobian=True)
    assert fb.ok.all()
    # the net's error floor near the centre is ~1e3 N and ~400 N m (docs/ann.md); a broken
    # net (scalings, layer order, transform) is off by 1e4–1e8
    tol = 0.1 * np.abs(ref) + [5e3, 600.0, 600.0]
    assert (np.abs(fb.forces - ref) <= tol).all(), (fb.forces, ref)
    # axial stiffness sign and size: a broken net fails this
    kyy = -fb.jacobian[:, 0, 0]
    assert (kyy > 0).all()


def test_shipped_sidecar_has_the_documented_keys_and_reproduction_commands():
    path = default_model_path() / "surrogates" / "ann.npz"
    net, meta = read_ann(path)
    assert set(SIDECAR_KEYS) <= set(meta)
    assert meta["command"].startswith("ssv train ") and "--seed" in meta["command"]
    assert meta["dataset_command"] and all(
        c.startswith("ssv dataset ") for c in meta["dataset_command"]
    )
    doc = (REPO_ROOT / "docs" / "ann.md").read_text()
    assert meta["command"] in doc and all(c in doc for c in meta["dataset_command"])
    for key in SIDECAR_KEYS:
        assert f"`{key}`" in doc, key


# ----------------------------------------------------------------------------- ssv train
def _tiny_dataset(tmp_path, n=300):
    x = np.random.default_rng(9).uniform(-1, 1, (n, 6)) * BOX * [0.7, 0.5, 0.5, 1, 1, 1]
    f = _quadratic_map(x / BOX) * [1e5, 1e3, 1e3]
    codes = np.zeros(n, np.int8)
    codes[:7] = 2  # film_failure rows: never trained on
    f[:7] = np.nan
    meta = {
        "format": "ssv-dataset",
        "version": 1,
        "bearing": {"path": SPEC.source, "sha256": file_sha256(SPEC.source)},
        "solver": solver_settings(SPEC),
        "seed": 1,
        "design": {"text": "lhs:300"},
        "command": "ssv dataset --design lhs:300 --seed 1 --out tiny.npz",
    }
    ds = Dataset(
        x, np.full(n, SPEED), f, codes, np.full(n, 1e-5), np.zeros(n, np.int16), ("lhs:300",), meta
    )
    return write_dataset(tmp_path / "tiny.npz", ds)


def test_ssv_train_writes_weights_and_sidecar(tmp_path, capsys):
    pytest.importorskip("torch")
    data = _tiny_dataset(tmp_path)
    out = tmp_path / "net" / "ann.npz"
    rc = ssv(
        [
            "train",
            "--dataset",
            str(data),
            "--arch",
            "8,4",
            "--max-epochs",
            "40",
            "--patience",
            "10",
            "--seed",
            "3",
            "--threads",
            "1",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "MSE (scaled)" in text and "train" in text and "val" in text and "test" in text
    meta = json.loads(sidecar_path(out).read_text())
    assert set(SIDECAR_KEYS) <= set(meta)
    assert meta["architecture"] == {
        "inputs": 6,
        "hidden": [8, 4],
        "outputs": 3,
        "activation": "tanh",
        "output_activation": "linear",
        "parameters": 6 * 8 + 8 + 8 * 4 + 4 + 4 * 3 + 3,
    }
    assert meta["dataset"]["rows"] == 300 and meta["dataset"]["training_rows"] == 293
    (record,) = meta["dataset"]["files"]
    assert record["sha256"] == file_sha256(data) and record["path"] == str(data)
    assert record["excluded_rows"] == {"film_failure": 7}
    assert meta["bearing"]["sha256"] == file_sha256(SPEC.source)
    assert meta["training"]["seed"] == 3 and meta["training"]["split"] == [0.8, 0.15, 0.05]
    assert sum(meta["training"]["sizes"].values()) == 293
    assert set(meta["mse"]) == {"train", "val", "test"}
    assert "--arch 8,4" in meta["command"] and "--seed 3" in meta["command"]
    assert meta["dataset_command"] == ["ssv dataset --design lhs:300 --seed 1 --out tiny.npz"]
    assert load(SPEC, path=out).evaluate(inside_states(2), SPEED).ok.all()
    # a single-speed dataset cannot train a speed input
    assert ssv(["train", "--dataset", str(data), "--speed-input", "--out", str(out)]) == 2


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
