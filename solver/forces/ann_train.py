"""Training of the ``ann`` force model (SPEC §7.3; ``ssv train``): the only module that
imports torch, and only when a training starts (``pip install torch==2.13.0``, or the
``ann`` extra).

The recipe of the reference study, as data (:class:`TrainConfig`): a tanh multilayer
perceptron (:class:`solver.forces.ann.Network`), inputs scaled to [−1, 1] from the ranges
of the dataset's ``ok`` rows, the outputs transformed (``asinh(F/c)`` by default, ``linear``
the reference's; :data:`solver.forces.ann.OUTPUT_TRANSFORMS`) and scaled to [−1, 1] from
their training ranges, a seeded random 0.80/0.15/0.05 split into
training, validation and test rows, the mean squared error of the scaled outputs, and
early stopping: training stops once the validation MSE has not improved for ``patience``
epochs (the reference: 100) and the weights of the best validation epoch are kept.

Optimizers (:data:`OPTIMIZERS`): ``lbfgs`` (default) — full-batch L-BFGS (scipy's
L-BFGS-B on torch's gradients; Nocedal & Wright 2006, alg. 7.5), one iteration per epoch:
a second-order-like method for a small smooth net on exact (noise-free) samples, as the
reference's Levenberg–Marquardt; ``adam`` — mini-batch Adam (Kingma & Ba 2015), one pass
per epoch (the study in docs/ann.md compares them). Everything runs in float64 on the CPU
with a fixed thread count, so a seed reproduces the weights.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from solver.forces.ann import (
    OUTPUT_TRANSFORMS,
    AnnError,
    Network,
    ranges_of,
    sidecar_units,
    to_unit,
    transform_outputs,
    write_ann,
)

TORCH_PIN = "torch==2.13.0"
OPTIMIZERS = ("lbfgs", "adam")
#: L-BFGS: curvature pairs kept (scipy's ``maxcor``; its default is 10).
LBFGS_HISTORY = 50
#: Adam: mini-batch size and learning rate (Kingma & Ba's default rate).
ADAM_BATCH = 256
ADAM_LR = 1e-3


def require_torch():
    """The torch module, or :class:`AnnError` saying how to install the CPU wheel."""
    try:
        import torch
    except ImportError:
        raise AnnError(
            f"training an ann needs torch, which is not installed: pip install {TORCH_PIN} "
            "(or pip install -e '.[ann]'); inference never needs it"
        ) from None
    return torch


@dataclass(frozen=True)
class TrainConfig:
    """How to train (defaults: SPEC §7.3 and the architecture study of docs/ann.md)."""

    hidden: tuple[int, ...] = (60, 60)
    seed: int = 0
    split: tuple[float, float, float] = (0.80, 0.15, 0.05)
    max_epochs: int = 3000
    patience: int = 100
    optimizer: str = "lbfgs"
    threads: int = 2
    output_transform: str = "asinh"

    def __post_init__(self) -> None:
        if not self.hidden or any(int(h) < 1 for h in self.hidden):
            raise ValueError(f"hidden layers must have >= 1 unit each, got {self.hidden}")
        if len(self.split) != 3 or min(self.split) <= 0 or abs(sum(self.split) - 1) > 1e-9:
            raise ValueError(f"split must be three positive fractions summing to 1: {self.split}")
        if self.optimizer not in OPTIMIZERS:
            raise ValueError(f"optimizer {self.optimizer!r}: expected one of {OPTIMIZERS}")
        if self.output_transform not in OUTPUT_TRANSFORMS:
            raise ValueError(
                f"output transform {self.output_transform!r}: expected one of {OUTPUT_TRANSFORMS}"
            )
        if self.max_epochs < 1 or self.patience < 1 or self.threads < 1:
            raise ValueError("max_epochs, patience and threads must be >= 1")
        object.__setattr__(self, "hidden", tuple(int(h) for h in self.hidden))


@dataclass(frozen=True)
class TrainResult:
    """A trained net: ``network`` in scaled units, the ranges ``x_lo, x_hi`` (d,),
    ``f_lo, f_hi`` (3,), the split's row indices, the MSEs (scaled units) at the best
    epoch, the validation history and the work done."""

    network: Network
    x_lo: np.ndarray
    x_hi: np.ndarray
    f_lo: np.ndarray
    f_hi: np.ndarray
    rows: dict[str, np.ndarray]
    mse: dict[str, float]
    epochs: int
    best_epoch: int
    stopped: str  #: "patience", "max_epochs", "converged" or "diverged"
    seconds: float
    val_history: np.ndarray
    config: TrainConfig
    output_scale: np.ndarray | None = None
    torch_version: str = ""
    counters: dict[str, int] = field(default_factory=dict)


def split_rows(n: int, split: Sequence[float], seed: int) -> dict[str, np.ndarray]:
    """A seeded random partition of ``range(n)`` into ``train``/``val``/``test`` rows in
    the fractions ``split`` (rounded down for val and test; at least one row each)."""
    perm = np.random.default_rng(seed).permutation(n)
    n_val = max(1, int(math.floor(split[1] * n)))
    n_test = max(1, int(math.floor(split[2] * n)))
    n_train = n - n_val - n_test
    if n_train < 1:
        raise ValueError(f"{n} rows are too few to split {tuple(split)}")
    return {
        "train": np.sort(perm[:n_train]),
        "val": np.sort(perm[n_train : n_train + n_val]),
        "test": np.sort(perm[n_train + n_val :]),
    }


class _FlatMLP:
    """The net as one flat float64 parameter vector ``theta`` (torch), layer by layer
    ``W_k`` (out, in) row-major then ``b_k``: one vector for scipy's L-BFGS and Adam."""

    def __init__(self, torch, sizes: Sequence[int], seed: int):
        self.torch = torch
        self.shapes = [(sizes[k + 1], sizes[k]) for k in range(len(sizes) - 1)]
        torch.manual_seed(seed)
        # torch's default init of Linear layers: U(-1/sqrt(in), 1/sqrt(in)) (He et al. 2015)
        layers = [torch.nn.Linear(i, o, dtype=torch.float64) for o, i in self.shapes]
        self.theta0 = torch.cat([t.detach().ravel() for m in layers for t in (m.weight, m.bias)])

    def unpack(self, theta):
        out, i = [], 0
        for o, n in self.shapes:
            out.append((theta[i : i + o * n].view(o, n), theta[i + o * n : i + o * n + o]))
            i += o * n + o
        return out

    def forward(self, theta, x):
        layers = self.unpack(theta)
        a = x
        for k, (w, b) in enumerate(layers):
            a = self.torch.addmm(b, a, w.T)
            if k < len(layers) - 1:
                a = self.torch.tanh(a)
        return a

    def network(self, theta) -> Network:
        ws, bs = zip(
            *[
                (w.detach().numpy().copy(), b.detach().numpy().copy())
                for w, b in self.unpack(theta)
            ],
            strict=True,
        )
        return Network(ws, bs)


class _Stop(Exception):
    """Early stopping from inside an optimizer callback."""


def train_network(
    inputs,
    outputs,
    config: TrainConfig = TrainConfig(),
    *,
    on_epoch: Callable[[int, float, float], None] | None = None,
) -> TrainResult:
    """Train a net on ``inputs`` (N, d) → ``outputs`` (N, m) (physical units).

    ``on_epoch(epoch, train_mse, val_mse)`` is called after every epoch (progress)."""
    torch = require_torch()
    x = np.asarray(inputs, float)
    f = np.asarray(outputs, float)
    if x.ndim != 2 or f.ndim != 2 or x.shape[0] != f.shape[0]:
        raise ValueError(f"inputs {x.shape} and outputs {f.shape} must be (N, d) and (N, m)")
    if not (np.isfinite(x).all() and np.isfinite(f).all()):
        raise ValueError("training data must be finite (drop the failed rows first)")
    x_lo, x_hi = ranges_of(x)
    scale = None
    if config.output_transform == "asinh":
        # the median magnitude: half the rows are in the linear part of asinh
        scale = np.median(np.abs(f), axis=0)
        scale = np.where(scale > 0, scale, 1.0)
    g = transform_outputs(f, config.output_transform, scale)
    f_lo, f_hi = ranges_of(g)
    rows = split_rows(x.shape[0], config.split, config.seed)
    xs = torch.from_numpy(to_unit(x, x_lo, x_hi))
    gs = torch.from_numpy(to_unit(g, f_lo, f_hi))
    part = {k: (xs[v], gs[v]) for k, v in rows.items()}
    xt, gt = part["train"]

    saved_threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    t0 = time.perf_counter()
    mlp = _FlatMLP(torch, (x.shape[1], *config.hidden, f.shape[1]), config.seed)
    mse = torch.nn.functional.mse_loss
    state = {
        "best": math.inf,
        "best_epoch": 0,
        "theta": mlp.theta0.clone(),
        "epoch": 0,
        "evals": 0,
        "history": [],
        "stopped": "max_epochs",
    }

    def end_of_epoch(theta, train_loss: float) -> None:
        """Validation, best weights, early stopping (raises _Stop)."""
        state["epoch"] += 1
        e = state["epoch"]
        with torch.no_grad():
            val = float(mse(mlp.forward(theta, part["val"][0]), part["val"][1]))
        state["history"].append(val)
        if on_epoch is not None:
            on_epoch(e, train_loss, val)
        if val < state["best"]:
            state.update(best=val, best_epoch=e, theta=theta.detach().clone())
        elif e - state["best_epoch"] >= config.patience:
            state["stopped"] = "patience"
            raise _Stop
        if not math.isfinite(train_loss):
            state["stopped"] = "diverged"
            raise _Stop
        if e >= config.max_epochs:
            raise _Stop

    try:
        if config.optimizer == "lbfgs":
            _lbfgs(torch, mlp, xt, gt, end_of_epoch, state)
        else:
            _adam(torch, mlp, xt, gt, end_of_epoch, state, config.seed)
        with torch.no_grad():
            final = {
                k: float(mse(mlp.forward(state["theta"], v[0]), v[1])) for k, v in part.items()
            }
    finally:
        torch.set_num_threads(saved_threads)
    return TrainResult(
        network=mlp.network(state["theta"]),
        x_lo=x_lo,
        x_hi=x_hi,
        f_lo=f_lo,
        f_hi=f_hi,
        rows=rows,
        mse=final,
        epochs=state["epoch"],
        best_epoch=state["best_epoch"],
        stopped=state["stopped"],
        seconds=time.perf_counter() - t0,
        val_history=np.array(state["history"]),
        config=config,
        output_scale=scale,
        torch_version=str(torch.__version__),
        counters={"loss_evaluations": state["evals"]},
    )


def _lbfgs(torch, mlp: _FlatMLP, xt, gt, end_of_epoch, state) -> None:
    """Full-batch L-BFGS (scipy's L-BFGS-B, Byrd, Lu, Nocedal & Zhu 1995; no bounds) on
    torch's gradient; one iteration is one epoch. (torch.optim.LBFGS was tried: its strong
    Wolfe search returned a zero step and stalled on these losses.)"""
    from scipy.optimize import minimize

    def fun(w: np.ndarray) -> tuple[float, np.ndarray]:
        state["evals"] += 1
        theta = torch.from_numpy(w).requires_grad_(True)
        loss = torch.nn.functional.mse_loss(mlp.forward(theta, xt), gt)
        (grad,) = torch.autograd.grad(loss, theta)
        return float(loss.detach()), grad.numpy().copy()

    def callback(intermediate_result) -> None:
        end_of_epoch(torch.from_numpy(intermediate_result.x.copy()), intermediate_result.fun)

    try:
        minimize(
            fun,
            mlp.theta0.numpy().copy(),
            jac=True,
            method="L-BFGS-B",
            callback=callback,
            options={
                "maxiter": 10**9,
                "maxcor": LBFGS_HISTORY,
                "ftol": 0.0,
                "gtol": 0.0,
                "maxfun": 10**9,
            },
        )
    except _Stop:
        return
    state["stopped"] = "converged"  # the line search can make no more progress


def _adam(torch, mlp: _FlatMLP, xt, gt, end_of_epoch, state, seed: int) -> None:
    """Mini-batch Adam (Kingma & Ba 2015), one pass over the training rows per epoch."""
    theta = mlp.theta0.clone().requires_grad_(True)
    opt = torch.optim.Adam([theta], lr=ADAM_LR)
    gen = torch.Generator().manual_seed(seed)
    mse = torch.nn.functional.mse_loss
    try:
        while True:
            perm = torch.randperm(xt.shape[0], generator=gen)
            total = 0.0
            for s in range(0, xt.shape[0], ADAM_BATCH):
                idx = perm[s : s + ADAM_BATCH]
                opt.zero_grad()
                loss = mse(mlp.forward(theta, xt[idx]), gt[idx])
                loss.backward()
                opt.step()
                state["evals"] += 1
                total += float(loss.detach()) * idx.shape[0]
            end_of_epoch(theta.detach(), total / xt.shape[0])
    except _Stop:
        return


# ------------------------------------------------------------------------ from a dataset
def training_data(ds, *, speed_input: bool) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """Inputs (N, d), forces (N, 3) and the speed range (rad/s) of a dataset's ``ok``
    rows (FAILED and outside-domain rows are never learnt)."""
    ok = ds.training()
    if len(ok) == 0:
        raise AnnError("the dataset has no ok rows to train on")
    speeds = np.unique(ok.speed_rad_s)
    if not speed_input and speeds.size > 1:
        raise AnnError(
            f"the dataset holds {speeds.size} speeds "
            f"({speeds.min():.2f} … {speeds.max():.2f} rad/s): train with the "
            "speed as an input (--speed-input) or on one speed"
        )
    if speed_input and speeds.size < 2:
        raise AnnError(
            f"--speed-input needs a dataset over a speed range; this one holds the "
            f"single speed {speeds[0]:.2f} rad/s (ssv dataset --speed-rpm LO:HI)"
        )
    return ok.inputs(speed=speed_input), ok.forces, (float(speeds.min()), float(speeds.max()))


def train_from_dataset(
    dataset_paths: str | Path | Sequence[str | Path],
    spec,
    out: str | Path,
    config: TrainConfig = TrainConfig(),
    *,
    speed_input: bool = False,
    command: str = "",
    on_epoch: Callable[[int, float, float], None] | None = None,
) -> tuple[TrainResult, dict[str, Any]]:
    """Train on the ``ok`` rows of one or more ``ssv-dataset`` files made for ``spec``
    (e.g. a Latin hypercube and an ends-dense design, in order) and write ``out`` (.npz)
    and its sidecar (docs/ann.md). Returns the result and the sidecar record."""
    from solver.doe.dataset import file_sha256, read_dataset

    if isinstance(dataset_paths, str | Path):
        dataset_paths = [dataset_paths]
    paths = [Path(p) for p in dataset_paths]
    if not paths:
        raise ValueError("no dataset given")
    sets = [read_dataset(p, spec) for p in paths]
    solvers = [ds.metadata["solver"] for ds in sets]
    if any(s != solvers[0] for s in solvers[1:]):
        raise AnnError(
            "the datasets were made with different solver settings: "
            + "; ".join(f"{p}: {s}" for p, s in zip(paths, solvers, strict=True))
        )
    parts = [training_data(ds, speed_input=speed_input) for ds in sets]
    x = np.concatenate([pt[0] for pt in parts])
    f = np.concatenate([pt[1] for pt in parts])
    speeds = [pt[2] for pt in parts]
    speed_range = (min(s[0] for s in speeds), max(s[1] for s in speeds))
    if not speed_input and speed_range[0] != speed_range[1]:
        raise AnnError(
            f"the datasets hold different speeds {speeds} rad/s: train with the "
            "speed as an input (--speed-input) or on one speed"
        )
    res = train_network(x, f, config, on_epoch=on_epoch)
    meta = sets[0].metadata
    files = [
        {
            "path": str(p),
            "sha256": file_sha256(p),
            "rows": len(ds),
            "training_rows": int(pt[0].shape[0]),
            "excluded_rows": {k: v for k, v in ds.counts().items() if k != "ok" and v},
            "design": ds.metadata["design"]["text"],
            "seed": ds.metadata.get("seed"),
            "command": ds.metadata.get("command"),
        }
        for p, ds, pt in zip(paths, sets, parts, strict=True)
    ]
    sidecar = {
        "model": "ann",
        **sidecar_units(x.shape[1]),
        "input_min": res.x_lo.tolist(),
        "input_max": res.x_hi.tolist(),
        "output_min": res.f_lo.tolist(),
        "output_max": res.f_hi.tolist(),
        "output_transform": {
            "kind": config.output_transform,
            "scale": None if res.output_scale is None else res.output_scale.tolist(),
        },
        "speed_input": bool(speed_input),
        "speed_rad_s": list(speed_range),
        "bearing": {**meta["bearing"], "path": _repo_relative(meta["bearing"]["path"])},
        "solver": dict(meta["solver"]),
        "dataset": {
            "rows": sum(d["rows"] for d in files),
            "training_rows": int(x.shape[0]),
            "files": files,
        },
        "training": {
            **{k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()},
            "sizes": {k: int(v.size) for k, v in res.rows.items()},
            "epochs": res.epochs,
            "best_epoch": res.best_epoch,
            "stopped": res.stopped,
            "seconds": round(res.seconds, 2),
            "loss_evaluations": res.counters["loss_evaluations"],
            "torch": res.torch_version,
        },
        "mse": res.mse,
        "mse_units": "scaled outputs in [-1, 1], mean over rows and the 3 outputs",
        "command": command,
        "dataset_command": [d["command"] for d in files],
    }
    write_ann(out, res.network, sidecar)
    return res, sidecar


def _repo_relative(path: str) -> str:
    """A path inside the checkout as relative to its root (portable provenance)."""
    from solver.paths import REPO_ROOT

    p = Path(path).resolve()
    return str(p.relative_to(REPO_ROOT)) if p.is_relative_to(REPO_ROOT) else str(path)


__all__ = [
    "OPTIMIZERS",
    "TORCH_PIN",
    "TrainConfig",
    "TrainResult",
    "require_torch",
    "split_rows",
    "train_from_dataset",
    "train_network",
    "training_data",
]
