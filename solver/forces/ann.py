"""``ann``: a feed-forward network surrogate of the collar forces (SPEC §7.3, issue 10).

A fully connected net, ``d`` inputs (the state ``(y, θ, ψ, ẏ, θ̇, ψ̇)``, optionally the
speed as a 7th) to the three forces ``(F_y, M_x, M_z)``, tanh hidden layers and a linear
output layer, inputs and outputs scaled to [−1, 1] from the training ranges:

    s = 2 (x − x_lo)/(x_hi − x_lo) − 1,
    a₀ = s,  a_k = tanh(W_k a_{k−1} + b_k)  (k = 1 … L−1),  o = W_L a_{L−1} + b_L,
    g = g_lo + (o + 1)(g_hi − g_lo)/2,   F = T⁻¹(g).

``T`` is the output transform (:data:`OUTPUT_TRANSFORMS`): ``linear`` (``g = F``, the
reference's recipe) or ``asinh`` (``g = asinh(F/c)`` per output with a scale ``c``): the
film forces span five decades over the barrel (squeeze films of 5–20 µm at 0.4 m/s give
~1e8 N against ~1e4 N near the centre), and a range-scaled linear output spends the whole
loss on the few extreme states; ``asinh`` is linear below ``c`` and logarithmic above, so
the loss weighs relative errors (docs/ann.md, the study).

Inference is plain numpy from exported weights (torch is needed only to train them:
:mod:`solver.forces.ann_train`, ``ssv train``). The scalings are folded into the first and
last layers, so one state costs three small matrix-vector products and two ``tanh``. The
Jacobian is analytic, by reverse accumulation through the layers (three outputs, so three
backward sweeps of ``(N, 3, H)``):

    ∂F/∂x = diag(f_half) W_L D_{L−1} W_{L−1} … D₁ W₁ diag(1/x_half),  D_k = diag(1 − a_k²).

Files (``docs/ann.md``): ``NAME.npz`` holds ``W0, b0, W1, b1, …`` (float64, ``W_k`` of
shape (out, in), torch's layout); the sidecar ``NAME.json`` holds the ranges, the
architecture, the trained speed(s), the bearing file's sha256, the dataset's provenance,
the training record and the ``weights_sha256`` of the npz. :func:`load` refuses weights
made for another bearing file, or for other solver settings (grid, viscosity).

The domain of the model is the intersection of the training ranges (per-input min/max),
the bearing's barrel (:class:`solver.forces.BarrelDomain`) and the trained speed (or the
trained speed range when the speed is an input); other states are ``outside_domain`` with
NaN forces, never extrapolated.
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

from solver._blas import single_thread_blas
from solver.collar import FORCE_UNITS, FORCES, STATE, as_states
from solver.forces.base import OK, OUTSIDE, BarrelDomain, ForceBatch

FORMAT = "ssv-ann"
VERSION = 1
INPUT_UNITS = ("m", "rad", "rad", "m/s", "rad/s", "rad/s", "rad/s")  # the 7th: the speed
#: Top-level keys of every sidecar (docs/ann.md explains each).
SIDECAR_KEYS = (
    "format", "version", "model", "inputs", "input_units", "outputs", "output_units",
    "input_min", "input_max", "output_min", "output_max", "output_transform", "speed_input",
    "speed_rad_s", "bearing", "solver", "dataset", "training", "mse", "mse_units", "command",
    "dataset_command", "architecture", "weights",
)  # fmt: skip
#: Batches at least this large pin BLAS to one thread (multi-threaded OpenBLAS on the
#: (N, 60) x (60, 60) products was 2.7x slower on the shared 2-core machines, benchmarks/ann.py);
#: smaller ones never start BLAS threads and skip the pinning's ctypes calls.
PIN_BLAS_ROWS = 64
#: Relative slack of the training-range check (a state on the boundary of the training
#: ranges, read back through a decimal JSON, is inside).
RANGE_RTOL = 1e-9


#: ``g = T(F)``: the quantity the net learns per output, and ``dF/dg`` for the Jacobian.
OUTPUT_TRANSFORMS = ("linear", "asinh")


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


def write_ann(path: str | Path, network: Network, sidecar: Mapping[str, Any]) -> Path:
    """Write the weights ``path`` (.npz) and its sidecar (.json); returns the sidecar path.

    ``sidecar`` is completed with ``format``, ``version``, the architecture and the
    ``weights`` file name and sha256."""
    path = Path(path)
    if path.suffix != ".npz":
        raise AnnError(f"{path}: weights are written as .npz")
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {}
    for k, (w, b) in enumerate(zip(network.weights, network.biases, strict=True)):
        arrays[f"W{k}"], arrays[f"b{k}"] = w, b
    with open(path, "wb") as fh:  # a file handle: numpy writes no timestamps, bytes repeat
        np.savez(fh, **arrays)
    record = {
        "format": FORMAT,
        "version": VERSION,
        **dict(sidecar),
        "architecture": {
            "inputs": network.n_inputs,
            "hidden": list(network.hidden),
            "outputs": network.n_outputs,
            "activation": "tanh",
            "output_activation": "linear",
            "parameters": network.n_parameters,
        },
        "weights": {"file": path.name, "sha256": _sha256(path)},
    }
    side = sidecar_path(path)
    side.write_text(json.dumps(record, indent=1, allow_nan=False) + "\n")
    return side


def read_ann(path: str | Path) -> tuple[Network, dict]:
    """The network (scaled units) and the sidecar of a weights file; :class:`AnnError`
    when either is missing, malformed or they do not belong together."""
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
    if int(meta.get("version", 0)) > VERSION:
        raise AnnError(f"{side}: {FORMAT} version {meta['version']} is newer than {VERSION}")
    stored = meta.get("weights", {}).get("sha256")
    if stored != _sha256(path):
        raise AnnError(
            f"{path}: its sha256 differs from the one in {side.name}: the weights "
            "and the sidecar come from different trainings"
        )
    try:
        with np.load(path, allow_pickle=False) as z:
            n = len([k for k in z.files if k.startswith("W")])
            net = Network(tuple(z[f"W{k}"] for k in range(n)), tuple(z[f"b{k}"] for k in range(n)))
    except (OSError, ValueError, KeyError) as exc:
        raise AnnError(f"{path}: not an ann weights file ({exc})") from None
    return net, meta


# -------------------------------------------------------------------------------- model
@dataclass(frozen=True, eq=False)
class AnnForceModel:
    """The network behind the :class:`solver.forces.ForceModel` protocol.

    ``network`` maps scaled inputs to scaled outputs; ``x_lo, x_hi`` (d,) are the training
    ranges of the inputs (SI; d = 6, or 7 with the speed, rad/s, last), ``f_lo, f_hi`` (3,)
    those of the learnt outputs ``g = T(F)`` (``output_transform`` with ``output_scale``
    (3,)); ``domain`` the barrel at the trained speed(s); ``sidecar`` the provenance."""

    network: Network
    x_lo: np.ndarray
    x_hi: np.ndarray
    f_lo: np.ndarray
    f_hi: np.ndarray
    domain: BarrelDomain
    output_transform: str = "linear"
    output_scale: np.ndarray | None = None
    sidecar: Mapping[str, Any] = field(default_factory=dict)
    name: str = "ann"
    analytic_jacobian: bool = True

    def __post_init__(self) -> None:
        for k in ("x_lo", "x_hi", "f_lo", "f_hi"):
            object.__setattr__(self, k, np.asarray(getattr(self, k), float))
        d = self.network.n_inputs
        input_names(d)
        if self.x_lo.shape != (d,) or self.x_hi.shape != (d,):
            raise AnnError(f"input ranges of shape {self.x_lo.shape} for {d} inputs")
        if self.network.n_outputs != 3 or self.f_lo.shape != (3,) or self.f_hi.shape != (3,):
            raise AnnError(f"an ann force model has the 3 outputs {FORCES}")
        if self.output_transform not in OUTPUT_TRANSFORMS:
            raise AnnError(f"unknown output transform {self.output_transform!r}")
        if self.output_transform != "linear":
            object.__setattr__(self, "output_scale", np.asarray(self.output_scale, float))
        object.__setattr__(self, "sidecar", MappingProxyType(dict(self.sidecar)))
        object.__setattr__(
            self, "_physical", self.network.scaled(self.x_lo, self.x_hi, self.f_lo, self.f_hi)
        )
        span = self.x_hi - self.x_lo
        object.__setattr__(self, "_lo", self.x_lo - RANGE_RTOL * span)
        object.__setattr__(self, "_hi", self.x_hi + RANGE_RTOL * span)
        object.__setattr__(self, "_lo_list", self._lo.tolist())
        object.__setattr__(self, "_hi_list", self._hi.tolist())

    @property
    def speed_input(self) -> bool:
        """True when the speed is the 7th input (trained over a speed range)."""
        return self.network.n_inputs == 7

    @property
    def physical(self) -> Network:
        """The network in SI units (inputs x, outputs F), scalings folded in."""
        return self._physical

    def _inputs(self, q: np.ndarray, speed_rad_s: float) -> np.ndarray:
        if not self.speed_input:
            return q
        return np.column_stack([q, np.full(q.shape[0], float(speed_rad_s))])

    def check(self, states, speed_rad_s: float) -> tuple[np.ndarray, tuple[str, ...]]:
        """Codes (OK or OUTSIDE) and messages per row: the barrel and the trained speed(s)
        (:meth:`BarrelDomain.check`), then the training ranges."""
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
        """Forces (N, 3) at states (N, 6) (or (6,)); NaN and ``outside_domain`` where a
        state leaves the barrel, the training ranges or the trained speed(s); with
        ``jacobian`` the analytic ``∂F/∂state`` (N, 3, 6)."""
        q = as_states(states)
        n = q.shape[0]
        codes, msgs = self.check(q, speed_rad_s)
        x = self._inputs(q, speed_rad_s)
        J = None
        if n >= PIN_BLAS_ROWS:
            with single_thread_blas():
                F, J = self._run(x, jacobian)
        else:
            F, J = self._run(x, jacobian)
        if codes.any():
            bad = codes != OK
            F[bad] = np.nan
            if J is not None:
                J[bad] = np.nan
        return ForceBatch(F, codes, msgs, {"evaluations": n}, J)

    def _run(self, x: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
        net = self._physical
        J = None
        if jacobian:
            g, J = net.forward_jacobian(x)
            J = J[:, :, :6]
        elif x.shape[0] == 1:
            g = net.forward(x[0])[None, :]
        else:
            g = net.forward(x)
        F, dF = inverse_outputs(g, self.output_transform, self.output_scale, derivative=jacobian)
        if J is not None and dF is not None:
            J *= dF[:, :, None]
        return F, J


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


def from_sidecar(network: Network, meta: Mapping[str, Any], spec) -> AnnForceModel:
    """The model of a network and its sidecar for the bearing ``spec`` (no checks)."""
    lo, hi = meta["speed_rad_s"]
    domain = BarrelDomain.of(spec, speed_min_rad_s=float(lo), speed_max_rad_s=float(hi))
    tr = meta.get("output_transform", {"kind": "linear"})
    return AnnForceModel(
        network,
        meta["input_min"],
        meta["input_max"],
        meta["output_min"],
        meta["output_max"],
        domain,
        tr["kind"],
        tr.get("scale"),
        meta,
    )


def load(spec, *, path: str | Path | None = None) -> AnnForceModel:
    """The trained net for the bearing ``spec`` (default: ``surrogates/ann.npz`` beside the
    bearing file). Raises :class:`AnnError` for missing files or weights made for another
    bearing file (both sha256 named) or other solver settings."""
    path = Path(path) if path is not None else default_path(spec)
    network, meta = read_ann(path)
    check_bearing(spec, meta, path)
    names = input_names(network.n_inputs)
    if tuple(meta.get("inputs", ())) != names or tuple(meta.get("outputs", ())) != FORCES:
        raise AnnError(
            f"{sidecar_path(path)}: inputs {meta.get('inputs')} / outputs "
            f"{meta.get('outputs')}, expected {names} / {FORCES}"
        )
    return from_sidecar(network, meta, spec)


def sidecar_units(n_inputs: int) -> dict[str, Sequence[str]]:
    """The names and units block of a sidecar."""
    return {
        "inputs": list(input_names(n_inputs)),
        "input_units": list(INPUT_UNITS[:n_inputs]),
        "outputs": list(FORCES),
        "output_units": list(FORCE_UNITS),
    }
