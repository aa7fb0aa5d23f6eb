"""Training of the ``ann`` force model (SPEC §7.3; ``ssv train``): the only module that
imports torch, and only when a training starts (``pip install torch==2.13.0``, or the
``ann`` extra).

The recipe of the reference study, as data (:class:`TrainConfig`), applied to the three
nets of :mod:`solver.forces.ann` in turn (:func:`train_network`):

1. the **line net** ``L(ζ)`` on the dataset rows at rest without tilt (e.g.
   ``factorial-ends:201x1x1x1x1x1``);
2. the **static net** on the other rows at rest (e.g. ``factorial-ends:61x9x9x1x1x1``),
   learning the residual ``g − L`` as ``Σ_j (τ_j/a_j) S_j`` (zero without tilt);
3. the **rate net** on the rows in motion (e.g. ``ends:9000,lhs:7000``), learning the
   residual of the first two as ``Σ_j (v_j/a_j) R_j`` (zero at rest).

For each: a tanh multilayer perceptron (:class:`solver.forces.ann.Network`) on the film
coordinates, inputs scaled to [−1, 1] from the ranges of its rows, outputs
``g = (T(w F), ln(h_min/h_fail))`` (``asinh(wF/c)`` by default, ``linear``;
:data:`solver.forces.ann.OUTPUT_TRANSFORMS`) scaled to [−1, 1] (the line net from the
ranges of ``g`` over all rows, the gated nets by their largest residual), a seeded random
0.80/0.15/0.05 split into training, validation and test rows, the mean squared error of
the scaled outputs over the entries that have a target (the forces of ``ok`` rows, the film
of ``ok`` and ``film_failure`` rows; FAILED forces are never learnt), and early stopping:
training stops once the validation MSE has not improved for ``patience`` epochs (the
reference: 100) and the weights of the best validation epoch are kept.

Optimizers (:data:`OPTIMIZERS`): ``lbfgs`` (default) — full-batch L-BFGS (scipy's
L-BFGS-B on torch's gradients; Nocedal & Wright 2006, alg. 7.5), one iteration per epoch:
a second-order-like method for a small smooth net on exact (noise-free) samples, as the
reference's Levenberg–Marquardt; ``adam`` — mini-batch Adam (Kingma & Ba 2015), one pass
per epoch. Everything runs in float64 on the CPU with a fixed thread count, so a seed
reproduces the weights.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from solver.forces.ann import (
    LEARNT,
    OUTPUT_TRANSFORMS,
    STAGES,
    AnnError,
    FilmCoordinates,
    Network,
    Stage,
    film_output,
    gate_multipliers,
    ranges_of,
    sidecar_units,
    stage_columns,
    to_unit,
    transform_outputs,
    write_ann,
)

TORCH_PIN = "torch==2.13.0"
#: Names of the features the nets read (:class:`solver.forces.ann.FilmCoordinates`).
FEATURES = ("zeta", "tau_theta", "tau_psi", "ydot", "thetadot", "psidot", "speed")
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
    """How to train (defaults: SPEC §7.3 and the architecture study of docs/ann.md).
    ``hidden``: the rate net's hidden layers; ``static_hidden``, ``line_hidden``: the
    static and the line net's."""

    hidden: tuple[int, ...] = (60, 60)
    static_hidden: tuple[int, ...] = (32, 32)
    line_hidden: tuple[int, ...] = (16, 16)
    seed: int = 0
    split: tuple[float, float, float] = (0.80, 0.15, 0.05)
    max_epochs: int = 3000
    rate_max_epochs: int | None = None  #: the rate net's limit (None: max_epochs)
    patience: int = 100
    optimizer: str = "lbfgs"
    threads: int = 1
    output_transform: str = "asinh"
    #: weight of the damping-at-rest rows in the rate net's loss (relative to a row of
    #: forces; used only when damping states are given, :func:`train_network`)
    damping_weight: float = 1.0
    #: the damping rows' states: |y| at most this (m; None: all rows at rest)
    damping_y_max_m: float | None = None
    #: saturation k of the rate net's gates, ``z_j = asinh(k v_j/a_j)/k``
    #: (:func:`solver.forces.ann.gate_multipliers`; 0: the linear gates ``v_j/a_j``)
    rate_gate_saturation: float = 0.0

    def __post_init__(self) -> None:
        for name in ("hidden", "static_hidden", "line_hidden"):
            h = getattr(self, name)
            if not h or any(int(u) < 1 for u in h):
                raise ValueError(f"{name} layers must have >= 1 unit each, got {h}")
            object.__setattr__(self, name, tuple(int(u) for u in h))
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
        if self.rate_max_epochs is not None and self.rate_max_epochs < 1:
            raise ValueError("rate_max_epochs must be >= 1 (or None)")
        if self.damping_y_max_m is not None and not self.damping_y_max_m > 0:
            raise ValueError(f"damping_y_max_m must be > 0 (or None), got {self.damping_y_max_m}")
        if not (math.isfinite(self.damping_weight) and self.damping_weight > 0):
            raise ValueError(f"damping_weight must be a positive number, got {self.damping_weight}")
        k = self.rate_gate_saturation
        if not (math.isfinite(k) and k >= 0):
            raise ValueError(f"rate_gate_saturation must be a number >= 0, got {k}")


@dataclass(frozen=True)
class Fit:
    """One trained net: ``network`` in scaled units, its split's row indices (into the
    rows it was given), the MSEs (scaled units) at the best epoch, the validation history
    and the work done."""

    network: Network
    rows: dict[str, np.ndarray]
    mse: dict[str, float]
    epochs: int
    best_epoch: int
    stopped: str  #: "patience", "max_epochs", "converged" or "diverged"
    seconds: float
    val_history: np.ndarray
    loss_evaluations: int


@dataclass(frozen=True)
class TrainResult:
    """The nets of :data:`solver.forces.ann.STAGES` with their scalings (``stages``), one
    :class:`Fit` per stage (``fits``), the film coordinates, the raw input box ``x_lo,
    x_hi``, the force scale ``output_scale`` (asinh) and the rows per stage."""

    stages: tuple[Stage, ...]
    fits: tuple[Fit, ...]
    coords: FilmCoordinates
    x_lo: np.ndarray
    x_hi: np.ndarray
    config: TrainConfig
    output_scale: np.ndarray | None = None
    torch_version: str = ""
    counters: dict[str, int] = field(default_factory=dict)

    @property
    def seconds(self) -> float:
        return sum(f.seconds for f in self.fits)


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


def fit_mlp(
    inputs,
    targets,
    hidden: Sequence[int],
    config: TrainConfig,
    *,
    mask=None,
    gates=None,
    weights=None,
    on_epoch: Callable[[int, float, float], None] | None = None,
) -> Fit:
    """Train one tanh net on scaled ``inputs`` (N, d) → scaled ``targets`` (N, m).

    ``mask`` (N, m) bool: the entries that have a target (the loss is the mean squared
    error over them; default all). With ``gates`` (N, G) the net has ``G·m`` outputs and its
    prediction is ``Σ_j gates_j · out_j`` (``out_j`` the j-th group of m outputs): a gated
    stage, zero where its gates are. ``weights`` (N,) > 0: per-row weights of the squared
    errors (the loss is ``Σ w r² / Σ w`` over the masked-in entries; default 1).
    ``on_epoch(epoch, train_mse, val_mse)`` after every epoch."""
    torch = require_torch()
    x = np.asarray(inputs, float)
    t = np.asarray(targets, float)
    m = np.ones(t.shape, bool) if mask is None else np.asarray(mask, bool)
    if x.ndim != 2 or t.ndim != 2 or x.shape[0] != t.shape[0] or m.shape != t.shape:
        raise ValueError(f"inputs {x.shape}, targets {t.shape}, mask {m.shape}: expected "
                         "(N, d), (N, m), (N, m)")  # fmt: skip
    if not (np.isfinite(x).all() and np.isfinite(t[m]).all()):
        raise ValueError("training data must be finite where masked in (drop the failed rows)")
    t = np.where(m, t, 0.0)
    wt = np.ones(x.shape[0]) if weights is None else np.asarray(weights, float)
    if wt.shape != (x.shape[0],) or not (np.isfinite(wt).all() and (wt > 0).all()):
        raise ValueError(f"weights {wt.shape}: expected (N,) = ({x.shape[0]},), finite, > 0")
    rows = split_rows(x.shape[0], config.split, config.seed)
    gated = gates is not None
    X = torch.from_numpy(x)
    X0 = torch.from_numpy(np.asarray(gates, float)) if gated else None
    n_gates = X0.shape[1] if gated else 1
    T, M = torch.from_numpy(t), torch.from_numpy(m.astype(float) * wt[:, None])
    part = {k: (X[v], None if X0 is None else X0[v], T[v], M[v]) for k, v in rows.items()}
    for k, (_, _, _, mk) in part.items():
        if float(mk.sum()) == 0:
            raise ValueError(f"the {k} rows have no target entries")

    saved_threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    t0 = time.perf_counter()
    mlp = _FlatMLP(torch, (x.shape[1], *hidden, n_gates * t.shape[1]), config.seed)

    def predict(theta, xa, xb):
        out = mlp.forward(theta, xa)
        if xb is None:
            return out
        return torch.einsum("nj,njk->nk", xb, out.view(xa.shape[0], n_gates, -1))

    def loss_of(theta, p):
        xa, xb, ta, ma = p
        r = predict(theta, xa, xb) - ta
        return (r * r * ma).sum() / ma.sum()

    state = {"best": math.inf, "best_epoch": 0, "theta": mlp.theta0.clone(), "epoch": 0,
             "evals": 0, "history": [], "stopped": "max_epochs"}  # fmt: skip

    def end_of_epoch(theta, train_loss: float) -> None:
        """Validation, best weights, early stopping (raises _Stop)."""
        state["epoch"] += 1
        e = state["epoch"]
        with torch.no_grad():
            val = float(loss_of(theta, part["val"]))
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

    train = part["train"]
    try:
        if config.optimizer == "lbfgs":
            _lbfgs(torch, mlp, lambda th: loss_of(th, train), end_of_epoch, state)
        else:
            _adam(torch, mlp, train, loss_of, end_of_epoch, state, config.seed)
        with torch.no_grad():
            final = {k: float(loss_of(state["theta"], v)) for k, v in part.items()}
    finally:
        torch.set_num_threads(saved_threads)
    return Fit(
        network=mlp.network(state["theta"]),
        rows=rows,
        mse=final,
        epochs=state["epoch"],
        best_epoch=state["best_epoch"],
        stopped=state["stopped"],
        seconds=time.perf_counter() - t0,
        val_history=np.array(state["history"]),
        loss_evaluations=state["evals"],
    )


def _lbfgs(torch, mlp: _FlatMLP, loss_fn, end_of_epoch, state) -> None:
    """Full-batch L-BFGS (scipy's L-BFGS-B, Byrd, Lu, Nocedal & Zhu 1995; no bounds) on
    torch's gradient; one iteration is one epoch. (torch.optim.LBFGS was tried: its strong
    Wolfe search returned a zero step and stalled on these losses.)"""
    from scipy.optimize import minimize

    def fun(w: np.ndarray) -> tuple[float, np.ndarray]:
        state["evals"] += 1
        theta = torch.from_numpy(w).requires_grad_(True)
        loss = loss_fn(theta)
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


def _adam(torch, mlp: _FlatMLP, train, loss_of, end_of_epoch, state, seed: int) -> None:
    """Mini-batch Adam (Kingma & Ba 2015), one pass over the training rows per epoch."""
    theta = mlp.theta0.clone().requires_grad_(True)
    opt = torch.optim.Adam([theta], lr=ADAM_LR)
    gen = torch.Generator().manual_seed(seed)
    xa, xb, ta, ma = train
    try:
        while True:
            perm = torch.randperm(xa.shape[0], generator=gen)
            total = 0.0
            for s in range(0, xa.shape[0], ADAM_BATCH):
                idx = perm[s : s + ADAM_BATCH]
                batch = (xa[idx], None if xb is None else xb[idx], ta[idx], ma[idx])
                if float(batch[3].sum()) == 0:
                    continue
                opt.zero_grad()
                loss = loss_of(theta, batch)
                loss.backward()
                opt.step()
                state["evals"] += 1
                total += float(loss.detach()) * idx.shape[0]
            end_of_epoch(theta.detach(), total / xa.shape[0])
    except _Stop:
        return


def _masked_ranges(g: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per-column (min, max) over the masked-in entries (:func:`ranges_of` per column)."""
    lo, hi = np.empty(g.shape[1]), np.empty(g.shape[1])
    for j in range(g.shape[1]):
        if not m[:, j].any():
            raise AnnError(f"no training targets for the output {LEARNT[j]}")
        (lo[j],), (hi[j],) = ranges_of(g[m[:, j], j][:, None])
    return lo, hi


def learnt_targets(forces, weight, min_film_m, failure_film_m: float, kind: str, scale):
    """Targets ``g`` (N, 4) and their mask: ``T(w F)`` where the forces are finite (ok
    rows), ``ln(h_min/h_fail)`` where the film is finite."""
    F = np.asarray(forces, float)
    h = np.asarray(min_film_m, float)
    mf = np.isfinite(F).all(axis=1)
    mh = np.isfinite(h) & (h > 0)
    g = np.zeros((F.shape[0], 4))
    g[mf, :3] = transform_outputs(F[mf] * np.asarray(weight, float)[mf, None], kind, scale)
    g[mh, 3] = film_output(h[mh], failure_film_m)
    mask = np.column_stack([mf, mf, mf, mh])
    return g, mask


def _stage_sum(stages: Sequence[Stage], f: np.ndarray, d: int) -> np.ndarray:
    """The learnt outputs of the first ``len(stages)`` nets at features f (N, d)."""
    n = f.shape[0]
    g = np.zeros((n, len(LEARNT)))
    for k, st in enumerate(stages):
        cols = list(stage_columns(k, d))
        out = st.physical.forward(f[:, cols])
        gate = STAGES[k][2]
        if gate is None:
            g += out
            continue
        sv = gate_multipliers(f[:, list(gate)] / st.gate_scale, st.gate_saturation)[0]
        g += np.einsum("nj,njk->nk", sv, out.reshape(n, len(gate), -1))
    return g


@dataclass(frozen=True)
class DampingRows:
    """The exact linearization at static states (:func:`damping_at_rest`): ``inputs``
    (M, 6 or 7; rates zero), ``forces`` (M, 3) and the damping ``C`` (M, 3, 3),
    ``C_ij = −∂F_i/∂v_j`` over ``v = (ẏ, θ̇, ψ̇)`` (:func:`solver.thrust.linearize`)."""

    inputs: np.ndarray
    forces: np.ndarray
    C: np.ndarray

    def __post_init__(self) -> None:
        x, F, C = (np.asarray(getattr(self, n), float) for n in ("inputs", "forces", "C"))
        m = x.shape[0] if x.ndim == 2 else -1
        if x.ndim != 2 or x.shape[1] not in (6, 7) or F.shape != (m, 3) or C.shape != (m, 3, 3):
            raise ValueError(f"damping inputs {x.shape}, forces {F.shape}, C {C.shape}: "
                             "expected (M, 6|7), (M, 3), (M, 3, 3)")  # fmt: skip
        if m < 1 or not (np.isfinite(x).all() and np.isfinite(F).all() and np.isfinite(C).all()):
            raise ValueError("damping rows must be finite (ok states only) and at least one")
        if np.any(x[:, 3:6] != 0.0):
            raise ValueError("damping rows are states at rest: their rates must be zero")
        for n, v in (("inputs", x), ("forces", F), ("C", C)):
            object.__setattr__(self, n, v)


def _damping_rows(damp: DampingRows, coords, config, scale, gate_scale, g_hi, cols, d):
    """The rate net's rows of ``R_j(x, 0)`` (:func:`train_network`): scaled-unit inputs
    (3M, n) at rest (not yet mapped to [−1, 1]), targets (3M, 4), one-hot gates (3M, 3),
    masks (3M, 4) (forces only) and relative weights (3M,), ``1/max(1, |target|)²``."""
    x = damp.inputs
    if x.shape[1] != d:
        raise ValueError(f"damping inputs have {x.shape[1]} columns, the rows {d}")
    w = coords.weight(x[:, 0])
    u = damp.forces * w[:, None]
    if config.output_transform == "asinh":
        dT = 1.0 / np.sqrt(np.asarray(scale, float) ** 2 + u * u)  # d asinh(u/c)/du
    else:
        dT = np.ones_like(u)
    dg_dv = -(dT * w[:, None])[:, :, None] * damp.C  # (M, 3 outputs, 3 rates)
    m, n_g = x.shape[0], len(gate_scale)
    a = coords.features(x)[:, cols]
    tgt = np.zeros((m, n_g, len(LEARNT)))
    tgt[:, :, :3] = np.swapaxes(dg_dv, 1, 2) * (gate_scale[:, None] / g_hi[:3])[None]
    mask = np.zeros((m, n_g, len(LEARNT)), bool)
    mask[:, :, :3] = True
    gates = np.broadcast_to(np.eye(n_g), (m, n_g, n_g))
    tgt = tgt.reshape(-1, len(LEARNT))
    # relative weights: the slope extrapolated over the whole gate range reaches ~15 near
    # the walls (the residuals in motion are <= 1): an error of a given fraction of it
    # weighs as much as at a slope of 1
    rel = 1.0 / np.maximum(1.0, np.abs(tgt[:, :3]).max(axis=1)) ** 2
    return (np.repeat(a, n_g, axis=0), tgt, gates.reshape(-1, n_g).copy(),
            mask.reshape(-1, len(LEARNT)), rel)  # fmt: skip


def train_network(
    inputs,
    forces,
    min_film_m,
    spec,
    config: TrainConfig = TrainConfig(),
    *,
    damping: DampingRows | None = None,
    on_epoch: Callable[[str, int, float, float], None] | None = None,
) -> TrainResult:
    """Train the line, static and rate nets for the bearing ``spec`` on rows ``inputs``
    (N, 6 or 7: the state and optionally the speed) with ``forces`` (N, 3) (NaN where not
    to be learnt: FAILED rows) and ``min_film_m`` (N,) (NaN where unknown). Rows at rest
    with zero tilt train the line net, the other rows at rest the static net, the rows in
    motion the rate net, each on the residual of the nets before it.

    ``damping`` (:class:`DampingRows`, e.g. :func:`damping_at_rest`): the exact damping
    ``C = −∂F/∂(ẏ, θ̇, ψ̇)`` at static states. The rate part is ``Σ_j (v_j/a_j) R_j(x, v)``,
    so its derivative at rest is ``∂g/∂v_j = g_hi R_j(x, 0)/a_j``: each state adds three
    rows to the rate net, ``R_j(x, 0) = a_j ∂g/∂v_j / g_hi`` (gate ``j`` one-hot, rates
    zero; ``∂g/∂v = T′(wF) w ∂F/∂v``; the film is not supervised), weighted
    ``config.damping_weight / max(1, |R_j|)²`` (a relative error: the extrapolated slopes
    reach ~15 near the walls, the residuals in motion stay within 1).
    ``on_epoch(stage, epoch, train_mse, val_mse)``."""
    x = np.asarray(inputs, float)
    F = np.asarray(forces, float)
    h = np.asarray(min_film_m, float)
    if x.ndim != 2 or x.shape[1] not in (6, 7) or F.shape != (x.shape[0], 3):
        raise ValueError(f"inputs {x.shape} and forces {F.shape}: expected (N, 6|7), (N, 3)")
    if h.shape != (x.shape[0],) or not np.isfinite(x).all():
        raise ValueError(f"min_film_m {h.shape} for {x.shape[0]} rows, or non-finite inputs")
    useful = np.isfinite(F).all(axis=1) | np.isfinite(h)
    x, F, h = x[useful], F[useful], h[useful]
    d = x.shape[1]
    at_rest = ~np.any(x[:, 3:6] != 0.0, axis=1)
    aligned = at_rest & ~np.any(x[:, 1:3] != 0.0, axis=1)
    groups = (aligned, at_rest & ~aligned, ~at_rest)
    counts = [int(m.sum()) for m in groups]
    if min(counts) < 20:
        raise AnnError(
            f"{counts[0]} rows at rest without tilt, {counts[1]} at rest with tilt, "
            f"{counts[2]} in motion: each net needs at least 20 (designs: "
            "factorial-ends:201x1x1x1x1x1 for the line net, factorial-ends:61x9x9x1x1x1 for "
            "the static net, ends:N or lhs:N for the rate net; docs/ann.md)"
        )
    torch = require_torch()
    coords = FilmCoordinates(0.5 * spec.clearance_m, spec.collar_outer_radius_m)
    w = coords.weight(x[:, 0])
    scale = None
    if config.output_transform == "asinh":
        # the median magnitude: half the rows are in the linear part of asinh
        ok = np.isfinite(F).all(axis=1)
        scale = np.median(np.abs(F[ok] * w[ok, None]), axis=0)
        scale = np.where(scale > 0, scale, 1.0)
    g, mask = learnt_targets(F, w, h, spec.failure_film_m, config.output_transform, scale)
    f = coords.features(x)
    hidden = (config.line_hidden, config.static_hidden, config.hidden)
    stages: list[Stage] = []
    fits: list[Fit] = []
    for k, (name, _, rest) in enumerate(STAGES):
        rows = groups[k]
        cols = list(stage_columns(k, d))
        a = f[rows][:, cols]
        resid = g[rows] - _stage_sum(stages, f[rows], d)
        mk = mask[rows]
        lo, hi = ranges_of(a)
        cb = (lambda e, tr, va, _n=name: on_epoch(_n, e, tr, va)) if on_epoch else None
        if rest is None:
            # the ranges of the learnt outputs over all rows: on the line alone the moments
            # are ~0 (symmetry) and their tiny range would let them dominate the MSE
            g_lo, g_hi = _masked_ranges(g, mask)
            fit = fit_mlp(to_unit(a, lo, hi), to_unit(resid, g_lo, g_hi), hidden[k], config,
                          mask=mk, on_epoch=cb)  # fmt: skip
            gate_scale = np.zeros(0)
        else:
            g_hi = np.array([np.abs(resid[mk[:, j], j]).max() if mk[:, j].any() else 1.0
                             for j in range(len(LEARNT))])  # fmt: skip
            g_hi = np.where(g_hi > 0, g_hi, 1.0)
            g_lo = -g_hi
            gf = f[rows][:, list(rest)]
            gate_scale = np.abs(gf).max(axis=0)
            gate_scale = np.where(gate_scale > 0, gate_scale, 1.0)
            cfg = config
            if name == "rate" and config.rate_max_epochs is not None:
                cfg = replace(config, max_epochs=config.rate_max_epochs)
            k_sat = np.full(len(rest), config.rate_gate_saturation if name == "rate" else 0.0)
            zf = gate_multipliers(gf / gate_scale, k_sat)[0]
            xin, tgt, gates, wts = a, resid / g_hi, zf, np.ones(a.shape[0])
            if name == "rate" and damping is not None:
                xd, td, gd, md, rel = _damping_rows(damping, coords, config, scale, gate_scale,
                                               g_hi, cols, d)  # fmt: skip
                lo, hi = np.minimum(lo, xd.min(axis=0)), np.maximum(hi, xd.max(axis=0))
                xin, tgt, gates = (np.concatenate(p) for p in ((a, xd), (tgt, td), (zf, gd)))
                mk = np.concatenate([mk, md])
                wts = np.concatenate([wts, config.damping_weight * rel])
            fit = fit_mlp(to_unit(xin, lo, hi), tgt, hidden[k], cfg, mask=mk, gates=gates,
                          weights=wts, on_epoch=cb)  # fmt: skip
        stages.append(Stage(fit.network, lo, hi, g_lo, g_hi, gate_scale,
                            None if rest is None else k_sat))  # fmt: skip
        fits.append(fit)
    x_lo, x_hi = ranges_of(x[~at_rest])
    return TrainResult(
        stages=tuple(stages),
        fits=tuple(fits),
        coords=coords,
        x_lo=x_lo,
        x_hi=x_hi,
        config=config,
        output_scale=scale,
        torch_version=str(torch.__version__),
        counters={f"{name}_rows": c for (name, _, _), c in zip(STAGES, counts, strict=True)},
    )


def damping_at_rest(spec, inputs, *, speed_rad_s: float | None = None) -> DampingRows:
    """The exact damping at the static states ``inputs`` (M, 6 or 7: ``y, θ, ψ``, rates
    zero, the speed as 7th column or ``speed_rad_s``): :func:`solver.thrust.linearize`
    (the Reynolds sensitivities, about 6 ms a state) at each; states it fails are left
    out."""
    from solver.thrust import linearize

    x = np.asarray(inputs, float)
    if x.ndim != 2 or x.shape[1] not in (6, 7):
        raise ValueError(f"damping states {x.shape}: expected (M, 6|7)")
    if x.shape[1] == 6 and speed_rad_s is None:
        raise ValueError("damping states without a speed column need speed_rad_s")
    keep, F, C = [], [], []
    for i, row in enumerate(x):
        w = float(row[6]) if x.shape[1] == 7 else float(speed_rad_s)
        lin = linearize(spec, float(row[0]), w, float(row[1]), float(row[2]))
        if lin.failed or not (np.isfinite(lin.C).all() and np.isfinite(lin.forces0).all()):
            continue
        keep.append(i)
        F.append(lin.forces0)
        C.append(lin.C)
    if not keep:
        raise AnnError(f"the linearization failed at all {x.shape[0]} damping states")
    xs = x[keep].copy()
    xs[:, 3:6] = 0.0
    return DampingRows(xs, np.array(F), np.array(C))


# ------------------------------------------------------------------------ from a dataset
def training_data(ds, *, speed_input: bool):
    """Inputs (N, d), forces (N, 3) (NaN on FAILED rows), minimum films (N,) and the speed
    range (rad/s) of a dataset's ``ok`` and ``film_failure`` rows: the forces of ``ok``
    rows and the films of both are learnt; other rows (not converged, outside) never."""
    from solver.forces.base import FILM, OK

    keep = (ds.codes == OK) | ((ds.codes == FILM) & np.isfinite(ds.min_film_m))
    rows = ds.rows(keep)
    if not (rows.codes == OK).any():
        raise AnnError("the dataset has no ok rows to train on")
    speeds = np.unique(rows.speed_rad_s)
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
    F = np.where((rows.codes == OK)[:, None], rows.forces, np.nan)
    h = rows.min_film_m.astype(float)
    return rows.inputs(speed=speed_input), F, h, (float(speeds.min()), float(speeds.max()))


def _fit_record(f: Fit) -> dict[str, Any]:
    return {
        "sizes": {k: int(v.size) for k, v in f.rows.items()},
        "epochs": f.epochs,
        "best_epoch": f.best_epoch,
        "stopped": f.stopped,
        "seconds": round(f.seconds, 2),
        "loss_evaluations": f.loss_evaluations,
    }


def train_from_dataset(
    dataset_paths: str | Path | Sequence[str | Path],
    spec,
    out: str | Path,
    config: TrainConfig = TrainConfig(),
    *,
    speed_input: bool = False,
    damping: bool = False,
    command: str = "",
    on_epoch: Callable[[str, int, float, float], None] | None = None,
) -> tuple[TrainResult, dict[str, Any]]:
    """Train on the rows of one or more ``ssv-dataset`` files made for ``spec`` (states at
    rest for the static net, e.g. ``factorial-ends:61x9x9x1x1x1``, and states in motion for
    the rate net, e.g. ``ends:9000,lhs:7000``) and write ``out`` (.npz) and its sidecar
    (docs/ann.md). ``damping``: also supervise the rate net's damping at rest with the
    exact linearization at every ``ok`` row at rest (:func:`damping_at_rest`,
    :func:`train_network`). Returns the result and the sidecar record."""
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
    F = np.concatenate([pt[1] for pt in parts])
    h = np.concatenate([pt[2] for pt in parts])
    speeds = [pt[3] for pt in parts]
    speed_range = (min(s[0] for s in speeds), max(s[1] for s in speeds))
    if not speed_input and speed_range[0] != speed_range[1]:
        raise AnnError(
            f"the datasets hold different speeds {speeds} rad/s: train with the "
            "speed as an input (--speed-input) or on one speed"
        )
    damp, damp_s = None, 0.0
    if damping:
        t0 = time.perf_counter()
        rest = np.isfinite(F).all(axis=1) & ~np.any(x[:, 3:6] != 0.0, axis=1)
        if config.damping_y_max_m is not None:
            rest &= np.abs(x[:, 0]) <= config.damping_y_max_m
        damp = damping_at_rest(spec, x[rest], speed_rad_s=speed_range[0])
        damp_s = time.perf_counter() - t0
    res = train_network(x, F, h, spec, config, damping=damp, on_epoch=on_epoch)
    meta = sets[0].metadata
    files = [
        {
            "path": str(p),
            "sha256": file_sha256(p),
            "data_sha256": ds.content_sha256(),
            "rows": len(ds),
            "training_rows": int(np.isfinite(pt[1]).all(axis=1).sum()),
            "film_rows": int(np.isfinite(pt[2]).sum()),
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
        "film_coordinates": {
            "half_clearance_m": res.coords.half_clearance_m,
            "collar_radius_m": res.coords.collar_radius_m,
        },
        "stages": {
            name: {
                "inputs": [FEATURES[j] for j in stage_columns(k, x.shape[1])],
                "input_min": st.x_lo.tolist(),
                "input_max": st.x_hi.tolist(),
                "output_min": st.g_lo.tolist(),
                "output_max": st.g_hi.tolist(),
                "gates": [FEATURES[j] for j in (STAGES[k][2] or ())],
                "gate_scale": st.gate_scale.tolist(),
                "gate_saturation": st.gate_saturation.tolist(),
            }
            for k, ((name, _, _), st) in enumerate(zip(STAGES, res.stages, strict=True))
        },
        "output_transform": {
            "kind": config.output_transform,
            "scale": None if res.output_scale is None else res.output_scale.tolist(),
        },
        "failure_film_m": float(spec.failure_film_m),
        "speed_input": bool(speed_input),
        "speed_rad_s": list(speed_range),
        "bearing": {**meta["bearing"], "path": _repo_relative(meta["bearing"]["path"])},
        "solver": dict(meta["solver"]),
        "dataset": {
            "rows": sum(d["rows"] for d in files),
            "training_rows": int(np.isfinite(F).all(axis=1).sum()),
            **{f"{name}_rows": res.counters[f"{name}_rows"] for name, _, _ in STAGES},
            "files": files,
            "damping_rows": 0 if damp is None else int(damp.inputs.shape[0]),
        },
        "training": {
            **{k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(config).items()},
            **{name: _fit_record(fit) for (name, _, _), fit in zip(STAGES, res.fits, strict=True)},
            "seconds": round(res.seconds, 2),
            "damping_at_rest": bool(damping),
            "damping_seconds": round(damp_s, 2),
            "torch": res.torch_version,
        },
        "mse": {name: fit.mse for (name, _, _), fit in zip(STAGES, res.fits, strict=True)},
        "mse_units": "scaled outputs (line: [-1, 1] from the ranges; static, rate: the "
        "residual over its largest magnitude), mean over the entries with a target",
        "command": command,
        "dataset_command": [d["command"] for d in files],
    }
    write_ann(out, [st.network for st in res.stages], sidecar)
    return res, sidecar


def _repo_relative(path: str) -> str:
    """A path inside the checkout as relative to its root (portable provenance)."""
    from solver.paths import REPO_ROOT

    p = Path(path).resolve()
    return str(p.relative_to(REPO_ROOT)) if p.is_relative_to(REPO_ROOT) else str(path)


__all__ = [
    "OPTIMIZERS",
    "DampingRows",
    "TORCH_PIN",
    "Fit",
    "TrainConfig",
    "TrainResult",
    "damping_at_rest",
    "fit_mlp",
    "learnt_targets",
    "require_torch",
    "split_rows",
    "train_from_dataset",
    "train_network",
    "training_data",
]
