"""``ann``: a feed-forward network surrogate of the collar forces (SPEC §7.3, issue 10).

Three fully connected nets (tanh hidden layers, linear output layer, inputs and outputs
scaled to [−1, 1] from their training ranges) learn, per state ``x = (y, θ, ψ, ẏ, θ̇, ψ̇)``
(optionally the speed ``Ω`` as a further input of each), the four outputs

    g = (T(w F_y), T(w M_x), T(w M_z), ln(h_min / h_fail))

in the film coordinates ``f = (ζ, τ_θ, τ_ψ, v)`` (:class:`FilmCoordinates`: ``ζ`` the log
ratio of the two nominal films, ``τ`` the tilts over the films, ``v`` the rates; ``w(y)``
the weight for which the aligned similarity law ``W h² = const`` of both sides is a
quadratic in y) as a sum whose parts vanish where they must (:data:`STAGES`):

    g = L(ζ) + Σ_{j ∈ τ} (f_j / a_j) S_j(ζ, τ) + Σ_{j ∈ v} (f_j / a_j) R_j(ζ, τ, v),

``L`` the **line net** (trained on the rows at rest without tilt), ``S`` the **static net**
(the other rows at rest) and ``R`` the **rate net** (the rows in motion), each on the
residual of the nets before it; ``S`` and ``R`` have four outputs per gate feature
``f_j`` (``a_j`` its largest training magnitude). A smooth function vanishing at ``v = 0``
is ``Σ_j v_j ∫₀¹ ∂_j f(x, t v) dt`` (Hadamard's lemma), so the gated form loses nothing,
and at rest the forces, the stiffness and the film are those of ``L`` and ``S`` exactly
(at rest without tilt those of ``L``): the statics (the S-curve, the axial stiffness) live
on that measure-zero slice of the 6-D domain, where one net trained on the whole domain
spent its error budget on the squeeze forces (|F_y| up to 2e8 N at the walls against
~2e4 N at rest) and missed the static force by 10–25 % (docs/ann.md).

Each net: ``s = 2 (f − f_lo)/(f_hi − f_lo) − 1``, ``a_k = tanh(W_k a_{k−1} + b_k)``,
``o = W_L a_{L−1} + b_L``; the line net's ``g = g_lo + (o + 1)(g_hi − g_lo)/2``, a gated
net's ``g_hi ⊙ o_j`` per gate (:class:`Stage`). ``T`` is the force transform
(:data:`OUTPUT_TRANSFORMS`): ``asinh`` (``asinh(wF/c)``, ``c`` the median ``|wF|`` of the
training rows: linear below ``c``, logarithmic above, so that the loss weighs relative
errors across the decades of squeeze force) or ``linear``. The fourth output is the
**minimum film** over the pads, learnt from the ``min_film_m`` of the ``ok`` and
``film_failure`` rows (whose forces are never learnt): a state with a learnt film
``h_min ≤ h_fail`` (the bearing's failure film) is returned as ``film_failure`` with NaN
forces, like the Reynolds solver's FAILED states — never a force the net was not trained
for. (The barrel's collar-edge film ``cl/2 − |y| − R φ`` only bounds the pads' film from
above: the pad tilts thin the trailing edges below it.)

Inference is plain numpy from exported weights (torch is needed only to train them:
:mod:`solver.forces.ann_train`, ``ssv train``). The scalings are folded into the first and
last layers. One state goes through the three nets fused into one block-diagonal net (one
matrix–vector product per layer, :attr:`AnnForceModel.fused`); batches through each net,
in float32 from :data:`FLOAT32_ROWS` rows without Jacobian. The Jacobian is analytic: for
one state, forward mode through the fused net (the value and its six tangents as the rows
of one (7, n) array, one product per layer, the film coordinates' derivatives in the seed,
:meth:`AnnForceModel._one_jacobian`; batches of fewer than :data:`SMALL_JACOBIAN_ROWS`
states the same, all their rows in one product per layer); for larger batches, the reverse
accumulation ``∂o/∂f = W_L D_{L−1} … D₁ W₁`` (``D_k = diag(1 − a_k²)``) of each net; then
the gates' product rule and ``w``'s chain rule.

Compiled path (:func:`use_compiled`, the default once numba's cache is warm, the same
mechanism as the interpolator's and the similarity model's): one state, batches of fewer
than :data:`FLOAT32_ROWS` states and every call with the Jacobian run
:func:`solver.forces._ann_kernel.evaluate_states` — the whole model (domain test, film
coordinates, the fused net block by block in float64, forward mode for the Jacobian,
gates, transform, learnt film) in one loop over the states, the numpy paths' numbers to
~1e-14 (a test) at 3.3x (one state) and 4x (with the Jacobian) less cost; the float32
batches keep their BLAS products with the compiled bias-and-``tanh`` pass
(:func:`solver.forces._ann_kernel.bias_tanh32`, a rational ``tanh``). The numpy paths
above are the fallback while the kernels compile (``SSV_JIT=auto``) or with
``use_compiled(False)``.

Files (``docs/ann.md``): ``NAME.npz`` holds ``line_W0, line_b0, …, static_W0, …,
rate_W0, …`` (float64, ``W_k`` of shape (out, in), torch's layout); the sidecar
``NAME.json`` holds the ranges, the gates, the architectures, the trained speed(s), the
bearing file's sha256, the datasets' provenance, the training record and the sha256 of the
npz. :func:`load` refuses weights made for another bearing file, for other solver settings
(grid, viscosity), or of format version 1 (one net).

The domain of the model is the intersection of the training ranges of the rows in motion
(per-input min/max), the bearing's barrel (:class:`solver.forces.BarrelDomain`) and the
trained speed (or the trained speed range when the speed is an input); other states are
``outside_domain`` with NaN forces, never extrapolated.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from solver import _jit
from solver._blas import single_thread_blas
from solver.collar import FORCE_UNITS, FORCES, STATE, as_states
from solver.forces import _ann_kernel as kernel
from solver.forces.base import (
    BOUND_RTOL,
    FILM,
    OK,
    OUTSIDE,
    SPEED_RTOL,
    BarrelDomain,
    ForceBatch,
    kernel_outputs,
)

FORMAT = "ssv-ann"
VERSION = 2  #: 2: line, static and rate nets, the learnt film (1: one net)
INPUT_UNITS = ("m", "rad", "rad", "m/s", "rad/s", "rad/s", "rad/s")  # the 7th: the speed
#: Top-level keys of every sidecar (docs/ann.md explains each).
SIDECAR_KEYS = (
    "format", "version", "model", "inputs", "input_units", "outputs", "output_units",
    "learnt", "input_min", "input_max", "film_coordinates", "stages", "output_transform",
    "failure_film_m", "speed_input", "speed_rad_s", "bearing", "solver", "dataset",
    "training", "mse", "mse_units", "command", "dataset_command", "architecture", "weights",
)  # fmt: skip
#: Batches at least this large pin BLAS to one thread (multi-threaded OpenBLAS on the
#: (N, 60) x (60, 60) products was 2.7x slower on the shared 2-core machines, benchmarks/ann.py),
#: and so do batches of more than one state with the Jacobian (the forward mode's
#: (7 N, 108) x (108, 108) products); the others never start BLAS threads and skip the
#: pinning's ctypes calls.
PIN_BLAS_ROWS = 64
#: Batches at least this large (without Jacobian; not the finite-difference stencils of a
#: few states) run the nets in float32 (the gates, the film coordinates and the output
#: transform stay float64): 2x faster on 10 000 states.
FLOAT32_ROWS = 1024
#: The float32 batches run in chunks of this many rows (a chunk's activations, 2048 x 60
#: floats, stay in the L2 cache: 10 000 states 22 % faster than in one piece).
FLOAT32_CHUNK = 2048
#: Batches with the Jacobian of fewer rows than this go through the fused net in forward
#: mode like one state (:meth:`AnnForceModel._small_jacobian`: the per-net reverse sweeps'
#: fixed cost dominates there); larger ones through each net's reverse sweep.
SMALL_JACOBIAN_ROWS = 64
#: Relative slack of the training-range check (a state on the boundary of the training
#: ranges, read back through a decimal JSON, is inside).
RANGE_RTOL = 1e-9
#: The pre-activation of the constant unit of the single-state Jacobian's layers:
#: ``tanh(40.0) == 1.0`` exactly in float64 (:meth:`AnnForceModel._tangent_layers`).
ONE_Z = 40.0


# ------------------------------------------------------------------ compiled or numpy path
_SWITCH = _jit.KernelSwitch(
    "ann", lambda: bool(kernel.evaluate_states.overloads), kernel.warm
)  # the path choice (solver._jit)


def use_compiled(flag: bool | None = True) -> None:
    """Choose how :meth:`AnnForceModel.evaluate` computes (the same answers to rounding;
    the float32 batches' ``tanh`` to 2e-8; docs/ann.md, "Cost"):

    - ``True``: the compiled kernels (:mod:`solver.forces._ann_kernel`: one state, small
      batches and every Jacobian through :func:`~solver.forces._ann_kernel.evaluate_states`,
      the float32 batches' ``tanh`` through
      :func:`~solver.forces._ann_kernel.bias_tanh32`), compiled or loaded from numba's
      on-disk cache at the next call if they are not ready yet (blocking);
    - ``False``: numpy only;
    - ``None`` (the default): as :mod:`solver._jit`'s mode, the mechanism of
      :func:`solver.forces.interpolator.use_compiled` (in ``auto``: numpy for calls of at
      most ``_jit.NUMPY_MAX_PADS`` states until the kernels are ready)."""
    _SWITCH.set(flag)


# the switch's calls (solver._jit.KernelSwitch): kernel loaded here; compile or load now;
# the path of a call
compiled_ready = _SWITCH.ready
precompile = _SWITCH.precompile
_compiled_now = _SWITCH.now


#: ``g = T(F)``: the quantity the net learns per output, and ``dF/dg`` for the Jacobian.
OUTPUT_TRANSFORMS = ("linear", "asinh")
#: The learnt outputs: the three transformed forces and ``ln(h_min / h_fail)``.
LEARNT = ("fy", "mx", "mz", "ln_min_film")


def transform_outputs(F, kind: str, scale) -> np.ndarray:
    """``g = T(F)``: ``F`` (linear) or ``asinh(F / scale)`` (asinh), per column (N, 3)."""
    if kind == "linear":
        return np.asarray(F, float)
    if kind == "asinh":
        return np.arcsinh(np.asarray(F, float) / np.asarray(scale, float))
    raise ValueError(f"unknown output transform {kind!r}; expected one of {OUTPUT_TRANSFORMS}")


def inverse_outputs(
    g, kind: str, scale, *, derivative: bool = True
) -> tuple[np.ndarray, np.ndarray | None]:
    """``F = T⁻¹(g)`` and ``dF/dg`` (None for linear, where it is 1, or unless
    ``derivative``)."""
    if kind == "linear":
        return g, None
    if kind == "asinh":
        c = np.asarray(scale, float)
        return c * np.sinh(g), (c * np.cosh(g) if derivative else None)
    raise ValueError(f"unknown output transform {kind!r}; expected one of {OUTPUT_TRANSFORMS}")


class AnnError(ValueError):
    """Weights that cannot be used: another bearing, another format, a missing file."""


def input_names(n_inputs: int) -> tuple[str, ...]:
    """``STATE`` (6 inputs) or ``STATE + ("speed",)`` (7)."""
    if n_inputs not in (6, 7):
        raise AnnError(f"an ann has 6 or 7 inputs, not {n_inputs}")
    return STATE + (("speed",) if n_inputs == 7 else ())


def film_output(h_m, failure_film_m: float) -> np.ndarray:
    """The learnt film output ``ln(h / h_fail)``: 0 at the failure film, negative below."""
    return np.log(np.asarray(h_m, float) / failure_film_m)


# ------------------------------------------------------------------------------ scaling
def to_unit(x, lo, hi) -> np.ndarray:
    """``2 (x − lo)/(hi − lo) − 1``: the range [lo, hi] onto [−1, 1] per column (N, d)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return 2.0 * (np.asarray(x, float) - lo) / (hi - lo) - 1.0


def from_unit(s, lo, hi) -> np.ndarray:
    """Inverse of :func:`to_unit`: ``lo + (s + 1)(hi − lo)/2``."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return lo + 0.5 * (np.asarray(s, float) + 1.0) * (hi - lo)


def ranges_of(x) -> tuple[np.ndarray, np.ndarray]:
    """Per-column (min, max) of data (N, d); a constant column gets a unit half-width so
    that the scaling stays finite (its scaled value is then x − min − 1)."""
    x = np.asarray(x, float)
    lo, hi = x.min(axis=0), x.max(axis=0)
    hi = np.where(hi > lo, hi, lo + 2.0)
    return lo, hi


# ------------------------------------------------------------------------------ network
@dataclass(frozen=True, eq=False)
class Network:
    """A tanh multilayer perceptron: ``weights[k]`` (out_k, in_k), ``biases[k]`` (out_k,);
    tanh after every layer but the last (linear)."""

    weights: tuple[np.ndarray, ...]
    biases: tuple[np.ndarray, ...]

    def __post_init__(self) -> None:
        ws = tuple(np.ascontiguousarray(w, float) for w in self.weights)
        bs = tuple(np.ascontiguousarray(b, float).ravel() for b in self.biases)
        if len(ws) != len(bs) or not ws:
            raise AnnError(f"{len(ws)} weight matrices and {len(bs)} bias vectors")
        for k, (w, b) in enumerate(zip(ws, bs, strict=True)):
            if w.ndim != 2 or w.shape[0] != b.shape[0]:
                raise AnnError(f"layer {k}: weights {w.shape} and biases {b.shape} disagree")
            if k and w.shape[1] != ws[k - 1].shape[0]:
                raise AnnError(f"layer {k}: {w.shape[1]} inputs after {ws[k - 1].shape[0]} units")
        object.__setattr__(self, "weights", ws)
        object.__setattr__(self, "biases", bs)
        # transposed copies for row-major batches (x @ Wᵀ without a strided operand)
        object.__setattr__(self, "_wt", tuple(np.ascontiguousarray(w.T) for w in ws))

    @property
    def n_inputs(self) -> int:
        return self.weights[0].shape[1]

    @property
    def n_outputs(self) -> int:
        return self.weights[-1].shape[0]

    @property
    def hidden(self) -> tuple[int, ...]:
        """Units of the hidden layers, e.g. (60, 60)."""
        return tuple(w.shape[0] for w in self.weights[:-1])

    @property
    def n_parameters(self) -> int:
        return sum(w.size + b.size for w, b in zip(self.weights, self.biases, strict=True))

    def forward(self, x) -> np.ndarray:
        """Outputs (N, m) of inputs (N, d) (or (m,) of (d,))."""
        x = np.asarray(x, float)
        if x.ndim == 1:  # one state: matrix-vector products, no batch bookkeeping
            a = x
            for w, b in zip(self.weights[:-1], self.biases[:-1], strict=True):
                a = np.tanh(w @ a + b)
            return self.weights[-1] @ a + self.biases[-1]
        a = x
        for wt, b in zip(self._wt[:-1], self.biases[:-1], strict=True):
            a = a @ wt
            a += b
            np.tanh(a, out=a)
        out = a @ self._wt[-1]
        out += self.biases[-1]
        return out

    def forward_jacobian(self, x) -> tuple[np.ndarray, np.ndarray]:
        """Outputs (N, m) and their Jacobian ``∂out/∂x`` (N, m, d) of inputs (N, d)."""
        x = np.atleast_2d(np.asarray(x, float))
        acts = []
        a = x
        for wt, b in zip(self._wt[:-1], self.biases[:-1], strict=True):
            a = a @ wt
            a += b
            np.tanh(a, out=a)
            acts.append(a)
        out = a @ self._wt[-1]
        out += self.biases[-1]
        # reverse sweep: G = ∂out/∂a_k (N, m, H_k), starting from the linear layer
        G = np.broadcast_to(self.weights[-1], (x.shape[0],) + self.weights[-1].shape)
        for k in range(len(acts) - 1, -1, -1):
            G = G * (1.0 - acts[k] * acts[k])[:, None, :]
            G = G @ self.weights[k]
        return out, np.ascontiguousarray(G)

    def scaled(self, x_lo, x_hi, f_lo, f_hi) -> Network:
        """The same map in physical units: ``from_unit(net(to_unit(x)))`` with the input
        scaling folded into the first layer and the output scaling into the last."""
        x_lo, x_hi = np.asarray(x_lo, float), np.asarray(x_hi, float)
        f_lo, f_hi = np.asarray(f_lo, float), np.asarray(f_hi, float)
        x_half, x_mid = 0.5 * (x_hi - x_lo), 0.5 * (x_hi + x_lo)
        f_half, f_mid = 0.5 * (f_hi - f_lo), 0.5 * (f_hi + f_lo)
        ws, bs = list(self.weights), list(self.biases)
        w0 = ws[0] / x_half[None, :]
        bs[0] = bs[0] - w0 @ x_mid
        ws[0] = w0
        bs[-1] = f_half * bs[-1] + f_mid
        ws[-1] = f_half[:, None] * ws[-1]
        return Network(tuple(ws), tuple(bs))


# -------------------------------------------------------------------------------- files
def sidecar_path(path: str | Path) -> Path:
    """The JSON sidecar of a weights file (``ann.npz`` -> ``ann.json``)."""
    return Path(path).with_suffix(".json")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _arch(net: Network) -> dict[str, Any]:
    return {
        "inputs": net.n_inputs,
        "hidden": list(net.hidden),
        "outputs": net.n_outputs,
        "activation": "tanh",
        "output_activation": "linear",
        "parameters": net.n_parameters,
    }


def write_ann(path: str | Path, networks: Sequence[Network], sidecar: Mapping[str, Any]) -> Path:
    """Write the weights ``path`` (.npz: the nets of :data:`STAGES`, in order, as
    ``{stage}_W{k}``, ``{stage}_b{k}``) and its sidecar (.json); returns the sidecar path.

    ``sidecar`` is completed with ``format``, ``version``, the architectures and the
    ``weights`` file name and sha256."""
    path = Path(path)
    if path.suffix != ".npz":
        raise AnnError(f"{path}: weights are written as .npz")
    if len(networks) != len(STAGES):
        raise AnnError(f"{len(networks)} nets, expected {len(STAGES)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for (name, _, _), net in zip(STAGES, networks, strict=True):
        for k, (w, b) in enumerate(zip(net.weights, net.biases, strict=True)):
            arrays[f"{name}_W{k}"], arrays[f"{name}_b{k}"] = w, b
    with open(path, "wb") as fh:  # a file handle: numpy writes no timestamps, bytes repeat
        np.savez(fh, **arrays)
    arch = {name: _arch(net) for (name, _, _), net in zip(STAGES, networks, strict=True)}
    arch["parameters"] = sum(net.n_parameters for net in networks)
    record = {
        "format": FORMAT,
        "version": VERSION,
        **dict(sidecar),
        "architecture": arch,
        "weights": {"file": path.name, "sha256": _sha256(path)},
    }
    side = sidecar_path(path)
    side.write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
    return side


def _net_from(z, prefix: str) -> Network:
    n = len([k for k in z.files if k.startswith(prefix + "W")])
    if n == 0:
        raise KeyError(f"no {prefix}W0")
    return Network(
        tuple(z[f"{prefix}W{k}"] for k in range(n)), tuple(z[f"{prefix}b{k}"] for k in range(n))
    )


def read_ann(path: str | Path) -> tuple[tuple[Network, ...], dict]:
    """The nets of :data:`STAGES` (scaled units) and the sidecar of a weights file;
    :class:`AnnError` when either file is missing, malformed, of another format version,
    or they do not belong together."""
    path = Path(path)
    side = sidecar_path(path)
    for p in (path, side):
        if not p.is_file():
            raise AnnError(f"{p}: file not found (train a net with `ssv train`, docs/ann.md)")
    try:
        meta = json.loads(side.read_text())
    except json.JSONDecodeError as exc:
        raise AnnError(f"{side}: not JSON ({exc})") from None
    if meta.get("format") != FORMAT:
        raise AnnError(f"{side}: not an {FORMAT} sidecar")
    if int(meta.get("version", 0)) != VERSION:
        raise AnnError(
            f"{side}: {FORMAT} version {meta.get('version')}, this reader reads version "
            f"{VERSION} (line, static and rate nets, the learnt film): retrain with ssv "
            "train (docs/ann.md)"
        )
    stored = meta.get("weights", {}).get("sha256")
    if stored != _sha256(path):
        raise AnnError(
            f"{path}: its sha256 differs from the one in {side.name}: the weights "
            "and the sidecar come from different trainings"
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            nets = tuple(_net_from(z, f"{name}_") for name, _, _ in STAGES)
    except (OSError, ValueError, KeyError) as exc:
        raise AnnError(f"{path}: not an ann weights file ({exc})") from None
    return nets, meta


# ----------------------------------------------------------------------- film coordinates
@dataclass(frozen=True)
class FilmCoordinates:
    """The bijective change of variables the nets see (``H`` the half clearance, ``R`` the
    collar radius): ``ζ = ln((H + y)/(H − y))`` (the log ratio of the two nominal films,
    ±∞ at the walls), ``τ = (θ, ψ) · s(y)`` with ``s = R H/(H² − y²)`` (the collar-edge
    tilt over the harmonic mean of the films, smooth in y), rates and speed unchanged; and
    the output weight ``w(y) = ((H² − y²)/H²)²`` (the nets learn ``w · F``, for which the
    similarity law ``W h² = const`` of each side, ``F_y = c_d/(H + y)² − c_r/(H − y)²``,
    is a quadratic in y: the film stiffening at the clearance ends is taken out)."""

    half_clearance_m: float
    collar_radius_m: float

    def features(self, x: np.ndarray) -> np.ndarray:
        """Features (N, d) of inputs (N, d) (``y, θ, ψ`` replaced by ``ζ, τ_θ, τ_ψ``)."""
        H, R = self.half_clearance_m, self.collar_radius_m
        y = x[:, 0]
        d = H * H - y * y
        f = x.copy()
        f[:, 0] = np.log((H + y) / (H - y))
        s = R * H / d
        f[:, 1] = x[:, 1] * s
        f[:, 2] = x[:, 2] * s
        return f

    def features_jacobian(self, x: np.ndarray) -> np.ndarray:
        """``∂f/∂(y, θ, ψ)`` (N, 3, 3) (the rates and the speed map to themselves)."""
        H, R = self.half_clearance_m, self.collar_radius_m
        y = x[:, 0]
        d = H * H - y * y
        s = R * H / d
        ds = 2.0 * R * H * y / (d * d)
        J = np.zeros((x.shape[0], 3, 3))
        J[:, 0, 0] = 2.0 * H / d
        J[:, 1, 0] = x[:, 1] * ds
        J[:, 2, 0] = x[:, 2] * ds
        J[:, 1, 1] = s
        J[:, 2, 2] = s
        return J

    def weight(self, y) -> np.ndarray:
        """``w(y) = ((H² − y²)/H²)²`` (N,)."""
        u = np.asarray(y, float) / self.half_clearance_m
        return (1.0 - u * u) ** 2

    def weight_log_derivative(self, y) -> np.ndarray:
        """``w′/w = −4y/(H² − y²)`` (N,)."""
        y = np.asarray(y, float)
        H = self.half_clearance_m
        return -4.0 * y / (H * H - y * y)


# ------------------------------------------------------------------------------- stages
#: The stages of the decomposition: name, the feature columns the net reads (of the six
#: ``ζ, τ_θ, τ_ψ, ẏ, θ̇, ψ̇``; the speed is appended when it is an input) and its gate
#: columns (None for the base stage): a gated stage's net has 4 outputs per gate column
#: and contributes ``Σ_j (f_j / a_j) · O_j(f)``, zero where its gate features are zero.
STAGES = (
    ("line", (0,), None),
    ("static", (0, 1, 2), (1, 2)),
    ("rate", (0, 1, 2, 3, 4, 5), (3, 4, 5)),
)


def stage_columns(stage: int, n_inputs: int) -> tuple[int, ...]:
    """Feature columns of stage ``stage`` for ``n_inputs`` (6, or 7 with the speed)."""
    return STAGES[stage][1] + ((6,) if n_inputs == 7 else ())


def gate_multipliers(u, k) -> tuple[np.ndarray, np.ndarray]:
    """The gate multipliers ``z = s_k(u)`` and their slopes ``dz/du`` of scaled gate
    features ``u`` (..., G) (``u = f/a`` in [−1, 1]) with saturations ``k`` (G,):
    ``s_k(u) = asinh(k u)/k`` for ``k > 0`` (slope 1 at rest, like ``u``; it grows like
    ``ln`` for ``|u| ≫ 1/k``, as a squeeze force does through the ``asinh`` output
    transform, so the gated net's ``R_j = g/z_j`` stays smooth from rest to the largest
    rates), ``s_0(u) = u``."""
    u = np.asarray(u, float)
    k = np.asarray(k, float)
    on = k > 0
    ks = np.where(on, k, 1.0)
    z = np.where(on, np.arcsinh(ks * u) / ks, u)
    dz = np.where(on, 1.0 / np.sqrt(1.0 + (ks * u) ** 2), 1.0)
    return z, dz


@dataclass(frozen=True, eq=False)
class Stage:
    """One net of the decomposition in scaled units with its scalings: ``x_lo, x_hi`` the
    training ranges of its (feature) inputs; ``g_lo, g_hi`` (4) the ranges of its learnt
    outputs, ``g = g_lo + (o + 1)(g_hi − g_lo)/2`` (the base stage), or for a gated stage
    ``g_lo = −g_hi``, the largest magnitudes of its residuals, and ``gate_scale`` (one per
    gate column) the largest magnitudes of the gate features:
    ``g = g_hi ⊙ Σ_j z_j o_j`` with ``o_j`` the net's j-th group of four outputs (all in
    [−1, 1]) and the gate multipliers ``z_j = s_k(f_j / gate_scale_j)``
    (:func:`gate_multipliers`; ``gate_saturation`` k per gate, 0: ``z_j = f_j/a_j``)."""

    network: Network
    x_lo: np.ndarray
    x_hi: np.ndarray
    g_lo: np.ndarray
    g_hi: np.ndarray
    gate_scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    gate_saturation: np.ndarray | None = None

    def __post_init__(self) -> None:
        for k in ("x_lo", "x_hi", "g_lo", "g_hi", "gate_scale"):
            object.__setattr__(self, k, np.atleast_1d(np.asarray(getattr(self, k), float)))
        k_sat = self.gate_saturation
        k_sat = np.zeros(self.gate_scale.size) if k_sat is None else np.asarray(k_sat, float)
        if k_sat.shape != self.gate_scale.shape or not (np.isfinite(k_sat) & (k_sat >= 0)).all():
            raise AnnError(f"gate_saturation must be {self.gate_scale.size} numbers >= 0 (one "
                           f"per gate), got {self.gate_saturation}")  # fmt: skip
        object.__setattr__(self, "gate_saturation", k_sat)
        d = self.network.n_inputs
        n_out = len(LEARNT) * max(1, self.gate_scale.size)
        if self.x_lo.shape != (d,) or self.x_hi.shape != (d,):
            raise AnnError(f"input ranges of shape {self.x_lo.shape} for a net of {d} inputs")
        if self.network.n_outputs != n_out or self.g_lo.shape != (len(LEARNT),):
            raise AnnError(
                f"a net of {self.gate_scale.size} gates learns {n_out} outputs "
                f"({len(LEARNT)} per gate: {LEARNT}), not {self.network.n_outputs}"
            )
        if self.gate_scale.size and not (self.gate_scale > 0).all():
            raise AnnError(f"gate scales must be > 0, got {self.gate_scale}")
        reps = max(1, self.gate_scale.size)
        object.__setattr__(
            self,
            "physical",
            self.network.scaled(self.x_lo, self.x_hi, np.tile(self.g_lo, reps),
                                np.tile(self.g_hi, reps)),
        )  # fmt: skip
        phys = self.physical
        object.__setattr__(self, "_layers32", tuple(
            (np.ascontiguousarray(w.T, np.float32), b.astype(np.float32))
            for w, b in zip(phys.weights, phys.biases, strict=True)
        ))  # fmt: skip

    def forward32(self, a: np.ndarray, fast: bool = False) -> np.ndarray:
        """The physical net on a float32 batch (N, d) → (N, m) float32: the batched path
        without Jacobian (float32 tanh and products are 2–5x faster than float64; the
        relative difference, ~1e-6, is far below the net's error). ``fast``: the bias and
        ``tanh`` by the compiled :func:`solver.forces._ann_kernel.bias_tanh32` (a rational
        ``tanh`` within 2.1e-8, ~7x faster than numpy's float32 ``tanh``)."""
        layers = self._layers32
        for wt, b in layers[:-1]:
            a = a @ wt
            if fast:
                kernel.bias_tanh32(a, b)
                continue
            a += b
            np.tanh(a, out=a)
        wt, b = layers[-1]
        out = a @ wt
        out += b
        return out


# -------------------------------------------------------------------------------- model
@dataclass(frozen=True, eq=False)
class AnnForceModel:
    """The nets of the decomposition behind the :class:`solver.forces.ForceModel` protocol.

    ``stages`` (:data:`STAGES` order: line, static, rate), ``coords`` the film coordinates,
    ``x_lo, x_hi`` (6 or 7) the training box of the raw inputs (SI; the speed in rad/s,
    last), ``failure_film_m`` the film at or below which a state fails (the bearing's),
    ``domain`` the barrel at the trained speed(s), ``sidecar`` the provenance."""

    stages: tuple[Stage, ...]
    coords: FilmCoordinates
    x_lo: np.ndarray
    x_hi: np.ndarray
    domain: BarrelDomain
    failure_film_m: float
    output_transform: str = "asinh"
    output_scale: np.ndarray | None = None
    sidecar: Mapping[str, Any] = field(default_factory=dict)
    name: str = "ann"
    analytic_jacobian: bool = True

    def __post_init__(self) -> None:
        for k in ("x_lo", "x_hi"):
            object.__setattr__(self, k, np.asarray(getattr(self, k), float))
        d = self.x_lo.shape[0]
        input_names(d)
        if len(self.stages) != len(STAGES):
            raise AnnError(f"{len(self.stages)} nets, expected {len(STAGES)}: "
                           f"{', '.join(s[0] for s in STAGES)}")  # fmt: skip
        for k, st in enumerate(self.stages):
            if st.network.n_inputs != len(stage_columns(k, d)):
                raise AnnError(f"the {STAGES[k][0]} net has {st.network.n_inputs} inputs, "
                               f"expected {len(stage_columns(k, d))}")  # fmt: skip
        if self.output_transform not in OUTPUT_TRANSFORMS:
            raise AnnError(f"unknown output transform {self.output_transform!r}")
        if self.output_transform != "linear":
            object.__setattr__(self, "output_scale", np.asarray(self.output_scale, float))
        if not self.failure_film_m > 0:
            raise AnnError(f"failure_film_m must be > 0 m, got {self.failure_film_m}")
        object.__setattr__(self, "sidecar", MappingProxyType(dict(self.sidecar)))
        cols = []
        for k, st in enumerate(self.stages):
            c = list(stage_columns(k, d))
            gate = STAGES[k][2]
            if (gate is None) != (st.gate_scale.size == 0) or (
                gate is not None and len(gate) != st.gate_scale.size
            ):
                raise AnnError(f"the {STAGES[k][0]} net has {st.gate_scale.size} gates, "
                               f"expected {0 if gate is None else len(gate)}")  # fmt: skip
            cols.append((c, None if gate is None else [c.index(j) for j in gate]))
        object.__setattr__(self, "_cols", tuple(cols))
        # the gates of all stages in output order: g = z · O with z = (1, f_gates / scales)
        # and O the nets' outputs stacked as (1 + gates, 4) blocks
        gidx = [c[j] for c, gate in cols if gate is not None for j in gate]
        ginv = np.concatenate([1.0 / st.gate_scale for st in self.stages])
        object.__setattr__(self, "_gidx", np.array(gidx, int))
        object.__setattr__(self, "_ginv", ginv)
        gsat = np.concatenate([st.gate_saturation for st in self.stages])
        object.__setattr__(self, "_gsat", gsat if (gsat > 0).any() else None)
        object.__setattr__(self, "_sat_cols", np.flatnonzero(gsat > 0))
        object.__setattr__(self, "_sat_k", gsat[gsat > 0])
        object.__setattr__(self, "_fused", self._fuse(d))
        object.__setattr__(self, "_tangent", self._tangent_layers(d))
        span = self.x_hi - self.x_lo
        object.__setattr__(self, "_lo", self.x_lo - RANGE_RTOL * span)
        object.__setattr__(self, "_hi", self.x_hi + RANGE_RTOL * span)
        object.__setattr__(self, "_lo_list", self._lo.tolist())
        object.__setattr__(self, "_hi_list", self._hi.tolist())
        object.__setattr__(self, "_kargs", self._kernel_arguments())

    def _fuse(self, d: int) -> Network | None:
        """The three nets as one block-diagonal net of the features (d) → their outputs
        stacked (4 + 8 + 12), in physical units: one state is then one matrix–vector
        product per layer (the gates are applied after it). None when the nets differ in
        depth (then each net is evaluated on its own)."""
        depths = {len(st.network.weights) for st in self.stages}
        if len(depths) != 1:
            return None
        nets = [st.physical for st in self.stages]
        L = depths.pop()
        ws, bs = [], []
        for layer in range(L):
            rows = [net.weights[layer].shape[0] for net in nets]
            ins = [net.weights[layer].shape[1] for net in nets]
            W = np.zeros((sum(rows), d if layer == 0 else sum(ins)))
            for i, (net, (cols, _)) in enumerate(zip(nets, self._cols, strict=True)):
                r = slice(sum(rows[:i]), sum(rows[: i + 1]))
                if layer == 0:
                    W[r, cols] = net.weights[0]
                else:
                    W[r, sum(ins[:i]) : sum(ins[: i + 1])] = net.weights[layer]
            ws.append(W)
            bs.append(np.concatenate([net.biases[layer] for net in nets]))
        return Network(tuple(ws), tuple(bs))

    def _tangent_layers(self, d: int) -> dict[str, Any] | None:
        """The fused net laid out for the single-state forward-mode Jacobian
        (:meth:`_one_jacobian`): the first layer's transposed weights with its bias as a
        last row (the seed carries a 1 there), the later layers' transposed weights and
        biases, the seed template and the gate columns with a leading null gate (the base
        block, whose multiplier 1 does not depend on the state)."""
        net = self._fused
        if net is None:
            return None
        gates = np.concatenate([[0], self._gidx])
        seed = np.zeros((1 + len(STATE), d + 1))
        seed[0, d] = 1.0  # the value row meets the bias row of the first layer
        for i in range(3, len(STATE)):  # the rates are their own features
            seed[1 + i, i] = 1.0
        # Each layer's bias rides in its product: the input carries a constant 1 (the seed's
        # last column, tangent 0) and each hidden layer a constant unit, tanh(ONE_Z) = 1.0
        # exactly in float64, whose outgoing weights are the next layer's biases (its
        # tangent stays 0): no bias additions between the products.
        layers = []
        for k, (w, b) in enumerate(zip(net.weights, net.biases, strict=True)):
            hidden = k < len(net.weights) - 1
            wt = np.zeros((w.shape[1] + 1, w.shape[0] + hidden))
            wt[:-1, : w.shape[0]] = w.T
            wt[-1, : w.shape[0]] = b
            if hidden:
                wt[-1, -1] = ONE_Z
            layers.append(wt)
        return {
            "w0": layers[0],
            "layers": tuple(layers[1:]),
            "seed": seed,
            "scale": self.output_scale.tolist() if self.output_transform == "asinh" else None,
            # the null gate (column 0, multiplier 0) and the gates: a slice when they are
            # consecutive (they are: 1..5), cheaper than a fancy index
            "gates": slice(0, gates[-1] + 1) if (gates == np.arange(gates.size)).all() else gates,
            "ginv": np.concatenate([[0.0], self._ginv]),
            "blocks": 1 + self._gidx.size,
            # (4 B·4, B): times z, the (4 B, 4) matrix that sums the blocks weighted by z
            "kron": np.einsum("bc,kl->bklc", np.eye(1 + self._gidx.size),
                              np.eye(len(LEARNT))).reshape(-1, 1 + self._gidx.size),
        }  # fmt: skip

    @property
    def fused(self) -> Network | None:
        """The block-diagonal single net of the decomposition (features → g), or None."""
        return self._fused

    @property
    def speed_input(self) -> bool:
        """True when the speed is an input (trained over a speed range)."""
        return self.x_lo.shape[0] == 7

    @property
    def network(self) -> Network:
        """The rate net (the largest)."""
        return self.stages[-1].network

    def _inputs(self, q: np.ndarray, speed_rad_s: float) -> np.ndarray:
        if not self.speed_input:
            return q
        return np.column_stack([q, np.full(q.shape[0], float(speed_rad_s))])

    def check(self, states, speed_rad_s: float) -> tuple[np.ndarray, tuple[str, ...]]:
        """Codes (OK or OUTSIDE) and messages per row: the barrel and the trained speed(s)
        (:meth:`BarrelDomain.check`), then the training ranges (film failures are found by
        :meth:`evaluate`, from the learnt film)."""
        q = as_states(states)
        if self._inside(q, speed_rad_s):
            # the common case, without the per-row messages (the single-state budget)
            return np.zeros(q.shape[0], np.int8), ("",) * q.shape[0]
        codes, msgs = self.domain.check(q, speed_rad_s)
        x = self._inputs(q, speed_rad_s)
        bad = (x < self._lo) | (x > self._hi)
        rows = np.flatnonzero(bad.any(axis=1) & (codes == OK))
        if rows.size:
            codes, msgs, names = codes.copy(), list(msgs), input_names(x.shape[1])
            for i in rows:
                j = int(np.flatnonzero(bad[i])[0])
                codes[i] = OUTSIDE
                msgs[i] = (
                    f"outside the training ranges: {names[j]} = {x[i, j]:.6g} "
                    f"{INPUT_UNITS[j]} not in [{self.x_lo[j]:.6g}, {self.x_hi[j]:.6g}]"
                )
            msgs = tuple(msgs)
        return codes, msgs

    def _inside(self, q: np.ndarray, speed_rad_s: float) -> bool:
        """True when every row is inside the domain: the inequalities of
        :meth:`BarrelDomain.check` and of the training ranges, evaluated without messages
        (one state in plain floats, ~2 µs; a test holds this equal to the full check).
        Anything outside goes to the full check for its codes and messages."""
        d = self.domain
        if d.speed_min_rad_s is not None and speed_rad_s < d.speed_min_rad_s * (1 - 1e-9):
            return False
        if d.speed_max_rad_s is not None and speed_rad_s > d.speed_max_rad_s * (1 + 1e-9):
            return False
        if q.shape[0] == 1:
            y, th, ps, yd, thd, psd = q[0].tolist()
            x = (y, th, ps, yd, thd, psd, speed_rad_s)[: len(self._lo_list)]
            edge = d.half_clearance_m - abs(y) - d.collar_radius_m * math.hypot(th, ps)
            return (
                abs(y) <= d.y_max_m
                and edge > d.h_min_m
                and abs(yd) <= d.ydot_max_m_s
                and max(abs(thd), abs(psd)) <= d.tilt_rate_max_rad_s
                and all(
                    lo <= v <= hi for v, lo, hi in zip(x, self._lo_list, self._hi_list, strict=True)
                )
            )
        x = self._inputs(q, speed_rad_s)
        return bool(
            (np.abs(q[:, 0]) <= d.y_max_m).all()
            and (d.edge_film_m(q) > d.h_min_m).all()
            and (np.abs(q[:, 3]) <= d.ydot_max_m_s).all()
            and (np.abs(q[:, 4:6]) <= d.tilt_rate_max_rad_s).all()
            and ((x >= self._lo) & (x <= self._hi)).all()
        )

    def evaluate(self, states, speed_rad_s: float, *, jacobian: bool = False) -> ForceBatch:
        """Forces (N, 3) at states (N, 6) (or (6,)) and the learnt minimum film
        ``min_film_m`` (N,); NaN and ``outside_domain`` where a state leaves the barrel,
        the training ranges or the trained speed(s); NaN forces and ``film_failure`` where
        the learnt film is at or below the failure film; with ``jacobian`` the analytic
        ``∂F/∂state`` (N, 3, 6)."""
        q = as_states(states)
        n = q.shape[0]
        compiled = self._kargs is not None and _compiled_now(n)
        if compiled and (jacobian or n < FLOAT32_ROWS) and self._speed_inside(speed_rad_s):
            return self._evaluate_compiled(q, speed_rad_s, jacobian)
        if n == 1 and self._fused is not None and self._inside(q, speed_rad_s):
            # one state inside the domain: the single-state budget (no per-row bookkeeping)
            x1 = self._inputs(q, speed_rad_s)[0]
            if jacobian:
                F, h, J1 = self._one_jacobian(x1)
                J1 = J1[None]
            else:
                (F, h), J1 = self._one(x1), None
            if h > self.failure_film_m:
                return ForceBatch(F[None, :], np.zeros(1, np.int8), ("",), {"evaluations": 1},
                                  J1, np.array([h]))  # fmt: skip
        codes, msgs = self.check(q, speed_rad_s)
        x = self._inputs(q, speed_rad_s)
        if codes.any():  # the nets see only states inside (film coordinates are finite)
            x = x.copy()
            x[codes != OK] = 0.0
        if n >= PIN_BLAS_ROWS or (jacobian and n > 1 and self._fused is not None):
            # (the forward-mode products of a few states, (7 N, 108) x (108, 108), do start
            # BLAS threads: 5-7x the CPU time on the shared 2-core machines)
            with single_thread_blas():
                F, h, J = self._run(x, jacobian, compiled)
        else:
            F, h, J = self._run(x, jacobian, compiled)
        fail = h <= self.failure_film_m
        if fail.any():
            fail &= codes == OK
            if fail.any():
                codes, msgs = codes.copy(), list(msgs)
                for i in np.flatnonzero(fail):
                    codes[i] = FILM
                    msgs[i] = self._film_message(h[i])
                msgs = tuple(msgs)
        if codes.any():
            bad = codes != OK
            F[bad] = np.nan
            h[codes == OUTSIDE] = np.nan
            if J is not None:
                J[bad] = np.nan
        return ForceBatch(F, codes, msgs, {"evaluations": n}, J, h)

    def _speed_inside(self, speed_rad_s: float) -> bool:
        """The domain's speed test (:meth:`BarrelDomain.check`); False for NaN."""
        lo, hi = self.domain.speed_min_rad_s, self.domain.speed_max_rad_s
        return (lo is None or speed_rad_s >= lo * (1 - SPEED_RTOL)) and (
            hi is None or speed_rad_s <= hi * (1 + SPEED_RTOL)
        )

    def _kernel_arguments(self) -> tuple | None:
        """The compiled kernel's constant arguments (:func:`_ann_kernel.evaluate_states`):
        the fused net's layers transposed and flat with their diagonal blocks; None when
        the nets are not fused (different depths: numpy only)."""
        net = self._fused
        if net is None:
            return None
        c, dom = self.coords, self.domain
        slack = 1.0 + BOUND_RTOL
        asinh = self.output_transform == "asinh"
        scale = self.output_scale.tolist() if asinh else [1.0, 1.0, 1.0]
        params = np.array([c.half_clearance_m, c.collar_radius_m, dom.half_clearance_m,
                           dom.collar_radius_m, dom.y_max_m * slack, dom.h_min_m,
                           dom.ydot_max_m_s * slack, dom.tilt_rate_max_rad_s * slack,
                           self.failure_film_m, 1.0 if asinh else 0.0, *scale])  # fmt: skip
        flat, info, blocks, off = [], [], [], 0
        nets = [st.physical for st in self.stages]
        for k, (w, b) in enumerate(zip(net.weights, net.biases, strict=True)):
            flat += [w.T.ravel(), b]
            info.append([off, off + w.size, w.shape[1], w.shape[0]])
            off += w.size + b.size
            if k == 0:  # the input layer reads the features of all nets: one dense block
                blk = [[0, w.shape[1], 0, w.shape[0]]] + [[0, 0, 0, 0]] * (len(nets) - 1)
            else:  # block diagonal: net i's units
                ins = np.cumsum([0] + [m.weights[k].shape[1] for m in nets])
                outs = np.cumsum([0] + [m.weights[k].shape[0] for m in nets])
                blk = [[ins[i], ins[i + 1], outs[i], outs[i + 1]] for i in range(len(nets))]
            blocks.append(blk)
        return (params, self._lo.copy(), self._hi.copy(), np.concatenate(flat),
                np.array(info, np.int64), np.array(blocks, np.int64),
                self._gidx.astype(np.int64), self._ginv.copy(),
                np.concatenate([st.gate_saturation for st in self.stages]))  # fmt: skip

    def _evaluate_compiled(self, q: np.ndarray, speed_rad_s: float, jacobian: bool) -> ForceBatch:
        """:meth:`evaluate` by the compiled kernel (one loop over the states, the speed
        inside the domain); the messages of flagged rows (rare) in Python."""
        q, F, J, h = kernel_outputs(q, jacobian)
        n = q.shape[0]
        codes = np.empty(n, np.int8)
        if kernel.evaluate_states(q, float(speed_rad_s), *self._kargs, jacobian, F, J, h, codes):
            msgs = self._messages(q, speed_rad_s, codes, h)
        else:
            msgs = ("",) * n
        return ForceBatch(F, codes, msgs, {"evaluations": n}, J if jacobian else None, h)

    def _messages(self, q, speed_rad_s, codes, h) -> tuple[str, ...]:
        """The messages of the kernel's flagged rows: :meth:`check`'s for those outside,
        the learnt film's for film failures."""
        msgs = [""] * q.shape[0]
        out = np.flatnonzero(codes == OUTSIDE)
        if out.size:
            _, text = self.check(q[out], speed_rad_s)
            for i, m in zip(out, text, strict=True):  # "" only on a bound, to rounding
                msgs[i] = m or "outside the domain: on a bound of the barrel (to rounding)"
        for i in np.flatnonzero(codes == FILM):
            msgs[i] = self._film_message(h[i])
        return tuple(msgs)

    def _film_message(self, h: float) -> str:
        """The message of a learnt film failure (both evaluation paths)."""
        return (f"learnt minimum film {h * 1e6:.2f} µm <= "
                f"{self.failure_film_m * 1e6:.2f} µm (film failure)")  # fmt: skip

    def learnt(self, x: np.ndarray) -> np.ndarray:
        """The learnt outputs ``g`` (N, 4) of inputs x (N, d): the line net, plus the
        static and the rate nets each contracted with its scaled gate features."""
        return self._learnt(self.coords.features(np.atleast_2d(np.asarray(x, float))))

    def _combine(self, f: np.ndarray, outs) -> np.ndarray:
        """``g`` (N, 4) from the nets' outputs (one (N, 4·G) array per stage):
        ``g = O₀ + Σ_j (f_j / a_j) O_j`` over the gates of all stages."""
        n = f.shape[0]
        z = np.empty((n, 1 + self._gidx.size))
        z[:, 0] = 1.0
        z[:, 1:] = self._gates(f[:, self._gidx])[0]
        O = np.concatenate(outs, axis=1).reshape(n, z.shape[1], len(LEARNT))
        return np.einsum("nb,nbk->nk", z, O)

    def _gates(self, fg: np.ndarray, slope: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """The gate multipliers ``z`` (..., G) of the gate features ``fg`` (..., G) and, with
        ``slope``, ``∂z/∂f`` (None: the linear gates' ``1/a``); :func:`gate_multipliers`
        on the saturating columns only (the hot path of one state: no masks)."""
        z = fg * self._ginv
        if self._gsat is None:
            return z, None
        i, k = self._sat_cols, self._sat_k
        ku = z[..., i] * k
        z[..., i] = np.arcsinh(ku) / k
        if not slope:
            return z, None
        dz = np.array(np.broadcast_to(self._ginv, z.shape))
        dz[..., i] /= np.sqrt(1.0 + ku * ku)
        return z, dz

    def _combine_jacobian(self, f: np.ndarray, outs, jacs) -> tuple[np.ndarray, np.ndarray]:
        """``g`` (N, 4) and ``∂g/∂f`` (N, 4, d) from the nets' outputs and their Jacobians
        in the features (N, 4·G, d): ``Σ_b z_b ∂O_b/∂f + Σ_j O_j ∂z_j/∂f``."""
        n, d = f.shape
        z = np.empty((n, 1 + self._gidx.size))
        z[:, 0] = 1.0
        z[:, 1:], dz = self._gates(f[:, self._gidx], slope=True)
        dz = np.broadcast_to(self._ginv, (n, self._gidx.size)) if dz is None else dz
        O = np.concatenate(outs, axis=1).reshape(n, z.shape[1], len(LEARNT))
        JO = np.concatenate(jacs, axis=1).reshape(n, z.shape[1], len(LEARNT), d)
        g = np.einsum("nb,nbk->nk", z, O)
        J = np.einsum("nb,nbkd->nkd", z, JO)
        for j, col in enumerate(self._gidx):
            J[:, :, col] += O[:, 1 + j, :] * dz[:, j, None]
        return g, J

    def _learnt(self, f: np.ndarray, fast: bool = False) -> np.ndarray:
        n = f.shape[0]
        if n >= FLOAT32_ROWS:  # float32, in chunks whose activations stay in the L2 cache
            f32 = f.astype(np.float32)
            g = np.empty((n, len(LEARNT)))
            for i in range(0, n, FLOAT32_CHUNK):
                c = slice(i, i + FLOAT32_CHUNK)
                outs = [
                    st.forward32(f32[c, cols], fast)
                    for st, (cols, _) in zip(self.stages, self._cols, strict=True)
                ]
                g[c] = self._combine(f[c], [o.astype(float) for o in outs])
            return g
        outs = [
            st.physical.forward(f[:, cols])
            for st, (cols, _) in zip(self.stages, self._cols, strict=True)
        ]
        return self._combine(f, outs)

    def _learnt_jacobian(self, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``g`` (N, 4) and ``∂g/∂f`` (N, 4, d) (features)."""
        n, d = f.shape
        outs, jacs = [], []
        for st, (cols, _) in zip(self.stages, self._cols, strict=True):
            o, Jo = st.physical.forward_jacobian(f[:, cols])
            Jd = np.zeros((n, Jo.shape[1], d))
            Jd[:, :, cols] = Jo
            outs.append(o)
            jacs.append(Jd)
        return self._combine_jacobian(f, outs, jacs)

    def _run(self, x: np.ndarray, jacobian: bool, fast: bool = False):
        if x.shape[0] == 1 and self._fused is not None:
            return self._run_one(x, jacobian)
        if jacobian and x.shape[0] < SMALL_JACOBIAN_ROWS and self._fused is not None:
            return self._small_jacobian(x)
        f = self.coords.features(x)
        J = None
        if jacobian:
            g, Jf = self._learnt_jacobian(f)
            # chain rule through the film coordinates: ∂g/∂x = ∂g/∂f ∂f/∂x
            Jx = Jf[:, :3, :6].copy()
            Jx[:, :, :3] = np.einsum(
                "nij,njk->nik", Jf[:, :3, :3], self.coords.features_jacobian(x)
            )
        else:
            g = self._learnt(f, fast)
        w = self.coords.weight(x[:, 0])
        G, dG = inverse_outputs(g[:, :3], self.output_transform, self.output_scale,
                                derivative=jacobian)  # fmt: skip
        F = G / w[:, None]
        if jacobian:
            # F = G(g)/w(y): ∂F/∂x = G′ ∂g/∂x / w − F (w′/w) e_y
            J = Jx if dG is None else Jx * dG[:, :, None]
            J /= w[:, None, None]
            J[:, :, 0] -= F * self.coords.weight_log_derivative(x[:, 0])[:, None]
        h = self.failure_film_m * np.exp(g[:, 3])
        return F, h, J

    def _one(self, x: np.ndarray) -> tuple[np.ndarray, float]:
        """Forces (3,) and the learnt film of one state (d,) through the fused net, in as
        few numpy calls as the budget allows (the same numbers as :meth:`_run`; a test)."""
        c = self.coords
        H, R = c.half_clearance_m, c.collar_radius_m
        y = float(x[0])
        dd = H * H - y * y
        sc = R * H / dd
        f = x.copy()
        f[0] = math.log((H + y) / (H - y))
        f[1] *= sc
        f[2] *= sc
        O = self._fused.forward(f).reshape(-1, len(LEARNT))
        g = O[0] + self._gates(f[self._gidx])[0] @ O[1:]
        w = (dd / (H * H)) ** 2
        if self.output_transform == "asinh":
            F = np.sinh(g[:3]) * self.output_scale
        else:
            F = g[:3].copy()
        F /= w
        return F, self.failure_film_m * math.exp(g[3])

    def _one_jacobian(self, x: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        """Forces (3,), the learnt film and ``∂F/∂state`` (3, 6) of one state (d,) through
        the fused net in forward mode, in as few numpy calls as the budget allows.

        The state's value and its six tangents travel together as the rows of one (7, n)
        array ``A`` (row 0 the value, row 1 + i its derivative in ``q_i``), seeded with the
        features and their exact derivatives ``∂f/∂q`` (the film coordinates' chain rule
        is in the seed). Through a tanh layer ``a = tanh(z)`` the value row becomes ``a``
        and the tangent rows are scaled by ``1 − a²``; a linear layer is one product
        ``A Wᵀ`` (the bias added to the value row): for the 6 inputs and the 24 outputs of
        the fused net, forward mode is one (7, n) × (n, m) product per layer, with no
        per-output reverse sweep. The gates follow the product rule: with the multipliers
        ``z = (1, f_gates / a)`` and the blocks ``O_b`` of four outputs,
        ``g = Σ_b z_b O_b`` and ``∂g/∂q_i = Σ_b z_b ∂O_b/∂q_i + Σ_b (∂z_b/∂q_i) O_b``;
        then ``F = T⁻¹(g)/w(y)`` with ``∂F = T⁻¹′ ∂g / w − F (w′/w) e_y``. The same numbers
        as :meth:`_run` to rounding (a test)."""
        c, t = self.coords, self._tangent
        H, R = c.half_clearance_m, c.collar_radius_m
        y, th, ps = x[:3].tolist()
        dd = H * H - y * y
        sc = R * H / dd
        ds = 2.0 * R * H * y / (dd * dd)
        S = t["seed"].copy()  # (7, d + 1): [f, 1] and ∂f/∂q (the speed row of q is absent)
        S[0, :-1] = x
        S[0, 0] = math.log((H + y) / (H - y))
        S[0, 1] = th * sc
        S[0, 2] = ps * sc
        S[1, 0] = 2.0 * H / dd  # ∂ζ/∂y
        S[1, 1] = th * ds  # ∂τ/∂y
        S[1, 2] = ps * ds
        S[2, 1] = sc  # ∂τ_θ/∂θ
        S[3, 2] = sc  # ∂τ_ψ/∂ψ
        A = S @ t["w0"]
        for wt in t["layers"]:
            a = A[0]
            np.tanh(a, out=a)
            A[1:] *= 1.0 - a * a
            A = A @ wt
        Z = S[:, t["gates"]] * t["ginv"]  # z (row 0) and ∂z/∂q (rows 1..6)
        Z[0, 0] = 1.0
        if self._gsat is not None:  # saturating gates: z = s(u), ∂z = s′(u) ∂u
            z, dz = gate_multipliers(Z[0, 1:], self._gsat)
            Z[0, 1:] = z
            Z[1:, 1:] *= dz
        P = A @ (t["kron"] @ Z[0]).reshape(A.shape[1], len(LEARNT))  # g, Σ_b z_b ∂O_b/∂q
        P[1:] += Z[1:] @ A[0].reshape(t["blocks"], len(LEARNT))  # the gates' product rule
        g = P[0].tolist()
        w = (dd / (H * H)) ** 2
        if self.output_transform == "asinh":
            cs = t["scale"]
            F = [math.sinh(g[k]) * cs[k] / w for k in range(3)]
            dG = [math.cosh(g[k]) * cs[k] / w for k in range(3)]
        else:
            F = g[:3]
            F = [F[k] / w for k in range(3)]
            dG = [1.0 / w] * 3
        J = P[1:, :3].T * np.array([[dG[0]], [dG[1]], [dG[2]]])  # (3, 6), a new array
        ky = 4.0 * y / dd  # −w′/w
        J[:, 0] += [F[0] * ky, F[1] * ky, F[2] * ky]
        return np.array(F), self.failure_film_m * math.exp(g[3]), J

    def _small_jacobian(self, x: np.ndarray):
        """Forces (N, 3), the learnt films (N,) and ``∂F/∂state`` (N, 3, 6) of a few states
        (N, d) (rows inside the domain): :meth:`_one_jacobian` for N states at once, the
        (N·7, n) value-and-tangent rows of all states through each layer in one product."""
        c, t = self.coords, self._tangent
        H, R = c.half_clearance_m, c.collar_radius_m
        n, rows = x.shape[0], t["seed"].shape[0]
        y, th, ps = x[:, 0], x[:, 1], x[:, 2]
        dd = H * H - y * y
        sc = R * H / dd
        ds = 2.0 * R * H * y / (dd * dd)
        S = np.repeat(t["seed"][None], n, axis=0)  # (N, 7, d + 1)
        S[:, 0, :-1] = x
        S[:, 0, 0] = np.log((H + y) / (H - y))
        S[:, 0, 1] = th * sc
        S[:, 0, 2] = ps * sc
        S[:, 1, 0] = 2.0 * H / dd
        S[:, 1, 1] = th * ds
        S[:, 1, 2] = ps * ds
        S[:, 2, 1] = sc
        S[:, 3, 2] = sc
        A = S.reshape(n * rows, -1) @ t["w0"]
        for wt in t["layers"]:
            A3 = A.reshape(n, rows, -1)
            a = A3[:, 0]
            np.tanh(a, out=a)
            A3[:, 1:] *= (1.0 - a * a)[:, None, :]
            A = A @ wt
        M = A.reshape(n, rows, t["blocks"], len(LEARNT))
        Z = S[:, :, t["gates"]] * t["ginv"]  # (N, 7, blocks): z and ∂z/∂q
        Z[:, 0, 0] = 1.0
        if self._gsat is not None:  # saturating gates: z = s(u), ∂z = s′(u) ∂u
            z, dz = gate_multipliers(Z[:, 0, 1:], self._gsat)
            Z[:, 0, 1:] = z
            Z[:, 1:, 1:] *= dz[:, None, :]
        P = np.einsum("nb,nrbk->nrk", Z[:, 0], M)  # g and Σ_b z_b ∂O_b/∂q
        P[:, 1:] += Z[:, 1:] @ M[:, 0]  # the gates' product rule
        g = P[:, 0]
        w = (dd / (H * H)) ** 2
        G, dG = inverse_outputs(g[:, :3], self.output_transform, self.output_scale)
        F = G / w[:, None]
        dG = np.ones_like(F) if dG is None else dG
        J = P[:, 1:, :3].transpose(0, 2, 1) * (dG / w[:, None])[:, :, None]
        J[:, :, 0] += F * (4.0 * y / dd)[:, None]
        return F, self.failure_film_m * np.exp(g[:, 3]), J

    def _run_one(self, x: np.ndarray, jacobian: bool):
        """One state through the fused net, the film coordinates in plain floats (the
        single-state budget); the same numbers as the batched path (a test)."""
        c = self.coords
        H, R = c.half_clearance_m, c.collar_radius_m
        y, th, ps = float(x[0, 0]), float(x[0, 1]), float(x[0, 2])
        dd = H * H - y * y
        sc = R * H / dd
        f = x[0].copy()
        f[0] = math.log((H + y) / (H - y))
        f[1] = th * sc
        f[2] = ps * sc
        w = (dd / (H * H)) ** 2
        J = None
        if jacobian:
            o, Jo = self._fused.forward_jacobian(f[None, :])
            g, Jf = self._combine_jacobian(f[None, :], [o], [Jo])
            Jf = Jf[:, :3, :6]
            Jx = Jf.copy()
            ds = 2.0 * R * H * y / (dd * dd)
            Jx[:, :, 0] = Jf[:, :, 0] * (2.0 * H / dd) + (Jf[:, :, 1] * th + Jf[:, :, 2] * ps) * ds
            Jx[:, :, 1] = Jf[:, :, 1] * sc
            Jx[:, :, 2] = Jf[:, :, 2] * sc
        else:
            o = self._fused.forward(f)
            z = self._gates(f[self._gidx])[0]
            O = o.reshape(-1, len(LEARNT))
            g = (O[0] + z @ O[1:])[None, :]
        G, dG = inverse_outputs(g[:, :3], self.output_transform, self.output_scale,
                                derivative=jacobian)  # fmt: skip
        F = G / w
        if jacobian:
            J = Jx if dG is None else Jx * dG[:, :, None]
            J /= w
            J[:, :, 0] += F * (4.0 * y / dd)
        h = self.failure_film_m * np.exp(g[:, 3])
        return F, h, J


def default_path(spec) -> Path:
    """``surrogates/ann.npz`` beside the bearing file (the shipped net of that model)."""
    from solver.paths import default_model_path

    base = Path(spec.source).parent if spec.source else default_model_path()
    return base / "surrogates" / "ann.npz"


def check_bearing(spec, meta: Mapping[str, Any], where: str | Path) -> None:
    """Refuse a sidecar made for another bearing file or other solver settings."""
    from solver.doe.dataset import file_sha256, solver_settings

    stored = meta.get("bearing", {})
    if not spec.source:
        raise AnnError(
            f"{where}: the bearing spec has no source file (spec.source is empty), "
            "so the net's bearing cannot be verified; load it with "
            "load_thrust_bearing"
        )
    current = file_sha256(spec.source)
    if stored.get("sha256") != current:
        raise AnnError(
            f"{where} was trained for the bearing file {stored.get('path')} (sha256 "
            f"{stored.get('sha256')}), not for {spec.source} (sha256 {current}); train a "
            "net for this bearing (ssv dataset, then ssv train; docs/ann.md)"
        )
    trained = meta.get("solver")
    now = solver_settings(spec)
    if trained is not None and trained != now:
        diff = sorted(k for k in set(trained) | set(now) if trained.get(k) != now.get(k))
        raise AnnError(
            f"{where} was trained with other solver settings than this bearing "
            f"spec's ({', '.join(f'{k}: {trained.get(k)} vs {now.get(k)}' for k in diff)})"
        )


def from_sidecar(networks: Sequence[Network], meta: Mapping[str, Any], spec) -> AnnForceModel:
    """The model of the nets and their sidecar for the bearing ``spec`` (no checks)."""
    lo, hi = meta["speed_rad_s"]
    domain = BarrelDomain.of(spec, speed_min_rad_s=float(lo), speed_max_rad_s=float(hi))
    tr = meta.get("output_transform", {"kind": "linear"})
    stages = tuple(
        Stage(
            net,
            s["input_min"],
            s["input_max"],
            s["output_min"],
            s["output_max"],
            s["gate_scale"],
            s.get("gate_saturation"),
        )  # fmt: skip
        for net, s in zip(networks, (meta["stages"][name] for name, _, _ in STAGES), strict=True)
    )
    fc = meta["film_coordinates"]
    coords = FilmCoordinates(float(fc["half_clearance_m"]), float(fc["collar_radius_m"]))
    return AnnForceModel(
        stages, coords, meta["input_min"], meta["input_max"], domain,
        float(meta["failure_film_m"]), tr["kind"], tr.get("scale"), meta,
    )  # fmt: skip


def load(spec, *, path: str | Path | None = None) -> AnnForceModel:
    """The trained nets for the bearing ``spec`` (default: ``surrogates/ann.npz`` beside
    the bearing file). Raises :class:`AnnError` for missing files or weights made for
    another bearing file (both sha256 named) or other solver settings."""
    path = Path(path) if path is not None else default_path(spec)
    networks, meta = read_ann(path)
    check_bearing(spec, meta, path)
    names = input_names(len(meta.get("input_min", ())))
    if tuple(meta.get("inputs", ())) != names or tuple(meta.get("outputs", ())) != FORCES:
        raise AnnError(
            f"{sidecar_path(path)}: inputs {meta.get('inputs')} / outputs "
            f"{meta.get('outputs')}, expected {names} / {FORCES}"
        )
    return from_sidecar(networks, meta, spec)


def sidecar_units(n_inputs: int) -> dict[str, Sequence[str]]:
    """The names and units block of a sidecar."""
    return {
        "inputs": list(input_names(n_inputs)),
        "input_units": list(INPUT_UNITS[:n_inputs]),
        "outputs": list(FORCES),
        "output_units": list(FORCE_UNITS),
        "learnt": list(LEARNT),
    }
