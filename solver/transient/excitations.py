"""Excitations of a time integration (SPEC §8), combinable, each recorded as a channel.

An excitation is frozen data; :meth:`loads` resolves it on a rotor into :class:`Load`
values — a physical load pattern (n_phys,) times a scalar signal of time (N) — which the
problem projects onto its coordinates and the record samples as channels. Loads with the
same channel name and pattern add (an axial sine and axial noise both drive ``f_axial``).

- :class:`Unbalance`: the model's unbalances at the running speed, in the phasor convention
  of :func:`solver.linear.harmonic.unbalance_force`: ``F_u = me Ω² sin(Ωt + φ)``,
  ``F_w = me Ω² cos(Ωt + φ)`` (spin about +y turns +z toward +x);
- :class:`AxialSine`: ``A sin(2π f (t − t₀))`` on the axial DOF from ``t₀`` (continuous);
- :class:`Noise`: band-limited Gaussian noise (default 5–120 Hz) of a given RMS, axial or
  radial (u and w, independent) at a station, from ``t₀`` with a half-cosine fade-in;
- :class:`LoadRamp`: the static axial load from ``F₀`` to ``F₁`` linearly over [t₀, t₁]
  (the run starts at the equilibrium of ``F₀``); recorded as ``static_load`` (total, N).

Noise is Gaussian white noise shaped in the frequency domain (an FFT mask: flat inside the
band, zero outside, then scaled to the RMS), sampled at :data:`NOISE_FS_HZ` and linearly
interpolated in time; the seed makes it reproducible.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from solver.fe.dofs import DofMap
from solver.model.rotor import RotorModel

NOISE_FS_HZ = 20_000.0  # noise sample rate: linear interpolation error (πfΔt)²/8 < 2e-4 at 120 Hz
NOISE_BAND_HZ = (5.0, 120.0)  # SPEC §8
FADE_S = 0.05  # half-cosine fade-in of noise (a step onset would be broadband)

Signal = Callable[[np.ndarray], np.ndarray]


@dataclass(frozen=True)
class Load:
    """A load pattern ``vector`` (n_phys,) per unit of ``signal(t) (k,) -> (k,)``; the channel
    ``name`` records ``signal(t) + offset`` in ``unit``."""

    name: str
    vector: np.ndarray = field(repr=False)
    signal: Signal = field(repr=False)
    unit: str = "N"
    offset: float = 0.0


def channel_name(text: str) -> str:
    """A station name as a channel-name fragment: lower case, ``[a-z0-9_]``."""
    s = re.sub(r"[^a-z0-9_]+", "_", text.strip().lower()).strip("_")
    return s or "node"


def unbalance_station(model: RotorModel, node: int, fallback: str = "") -> str:
    """The station name of an unbalance node: a ``[stations]`` entry at that node (not a
    bearing), else the unbalance's own name, else ``node<N>``."""
    bearings = {b.name for b in model.bearings}
    for name, n in model.stations.items():
        if n == node and name not in bearings and name != "thrust":
            return channel_name(name)
    return channel_name(fallback) if fallback else f"node{node}"


def _unit(n_phys: int, i: int) -> np.ndarray:
    v = np.zeros(n_phys)
    v[i] = 1.0
    return v


@dataclass(frozen=True)
class Unbalance:
    """The model's unbalances rotating at the speed of the run."""

    def loads(self, model: RotorModel, dofs: DofMap, speed_rad_s: float, duration_s: float):
        out = []
        W = float(speed_rad_s)
        for u in model.unbalances:
            a = u.me_kg_m * W * W
            st = unbalance_station(model, u.node, u.name)
            iu, iw = dofs.lateral(u.node)
            ph = float(u.phase_rad)
            out.append(
                Load(
                    f"fu_unbalance_{st}",
                    _unit(dofs.n_dof, iu),
                    lambda t, a=a, ph=ph: a * np.sin(W * t + ph),
                )
            )
            out.append(Load(f"fw_unbalance_{st}", _unit(dofs.n_dof, iw),
                            lambda t, a=a, ph=ph: a * np.cos(W * t + ph)))  # fmt: skip
        return tuple(out)

    def excitation_hz(self, speed_rad_s: float) -> dict[str, float]:
        return {"unbalance": speed_rad_s / (2 * math.pi)}

    def describe(self) -> str:
        return "unbalance (model)"


@dataclass(frozen=True)
class AxialSine:
    """``amplitude_n sin(2π frequency_hz (t − start_s))`` on the axial DOF for t ≥ start_s."""

    amplitude_n: float
    frequency_hz: float
    start_s: float = 0.5  # SPEC §8

    def __post_init__(self) -> None:
        if not (self.frequency_hz > 0 and math.isfinite(self.amplitude_n)):
            raise ValueError(f"axial sine needs a finite amplitude and a positive frequency, "
                             f"got {self.amplitude_n} N at {self.frequency_hz} Hz")  # fmt: skip

    def loads(self, model: RotorModel, dofs: DofMap, speed_rad_s: float, duration_s: float):
        A, w, t0 = float(self.amplitude_n), 2 * math.pi * self.frequency_hz, float(self.start_s)

        def signal(t):
            t = np.asarray(t, float)
            return np.where(t >= t0, A * np.sin(w * (t - t0)), 0.0)

        return (Load("f_axial", _unit(dofs.n_dof, dofs.axial), signal),)

    def excitation_hz(self, speed_rad_s: float) -> dict[str, float]:
        return {"axial": float(self.frequency_hz)}

    def describe(self) -> str:
        return (f"axial sine {self.amplitude_n / 1e3:g} kN at {self.frequency_hz:g} Hz "
                f"from {self.start_s:g} s")  # fmt: skip


def band_limited_noise(
    n: int, fs_hz: float, band_hz: tuple[float, float], rms: float, rng: np.random.Generator
) -> np.ndarray:
    """``n`` samples of Gaussian noise with a flat spectrum inside ``band_hz`` and none
    outside (FFT mask), scaled to the RMS ``rms``."""
    x = rng.standard_normal(n)
    X = np.fft.rfft(x)
    f = np.fft.rfftfreq(n, 1.0 / fs_hz)
    X[(f < band_hz[0]) | (f > band_hz[1])] = 0.0
    y = np.fft.irfft(X, n)
    s = math.sqrt(float(np.mean(y * y)))
    return y * (rms / s) if s > 0 else y


@dataclass(frozen=True)
class Noise:
    """Band-limited Gaussian noise of RMS ``rms_n`` from ``start_s``: axial (``station``
    None) or radial at a station (independent u and w, each of that RMS)."""

    rms_n: float
    start_s: float = 1.0  # SPEC §8
    station: str | None = None
    band_hz: tuple[float, float] = NOISE_BAND_HZ
    seed: int = 0
    fade_s: float = FADE_S

    def __post_init__(self) -> None:
        lo, hi = self.band_hz
        if not (0 <= lo < hi) or not (self.rms_n >= 0):
            raise ValueError(f"noise: need 0 <= f_lo < f_hi and rms >= 0, got {self.band_hz}, "
                             f"{self.rms_n}")  # fmt: skip

    def _signal(self, duration_s: float, stream: int) -> Signal:
        t0, fade = float(self.start_s), float(self.fade_s)
        n = max(int(math.ceil((duration_s - t0) * NOISE_FS_HZ)) + 2, 4)
        rng = np.random.default_rng([int(self.seed), stream])
        v = band_limited_noise(n, NOISE_FS_HZ, self.band_hz, self.rms_n, rng)
        grid = t0 + np.arange(n) / NOISE_FS_HZ

        def signal(t):
            t = np.asarray(t, float)
            s = np.interp(t, grid, v, left=0.0, right=0.0)
            if fade > 0:
                w = np.clip((t - t0) / fade, 0.0, 1.0)
                s = s * (0.5 - 0.5 * np.cos(np.pi * w))
            return s

        return signal

    def loads(self, model: RotorModel, dofs: DofMap, speed_rad_s: float, duration_s: float):
        if self.station is None:
            return (Load("f_axial", _unit(dofs.n_dof, dofs.axial), self._signal(duration_s, 0)),)
        node = dofs.node(self.station)
        iu, iw = dofs.lateral(node)
        st = channel_name(str(self.station))
        return (
            Load(f"fu_{st}", _unit(dofs.n_dof, iu), self._signal(duration_s, 1)),
            Load(f"fw_{st}", _unit(dofs.n_dof, iw), self._signal(duration_s, 2)),
        )

    def excitation_hz(self, speed_rad_s: float) -> dict[str, float]:
        return {}

    def describe(self) -> str:
        where = "axial" if self.station is None else f"radial at {self.station}"
        return (f"{where} noise {self.rms_n / 1e3:g} kN RMS, {self.band_hz[0]:g}-"
                f"{self.band_hz[1]:g} Hz, from {self.start_s:g} s, seed {self.seed}")  # fmt: skip


@dataclass(frozen=True)
class LoadRamp:
    """Static axial load ``from_n`` → ``to_n`` linearly over [t0_s, t1_s] (N, s)."""

    from_n: float
    to_n: float
    t0_s: float
    t1_s: float

    def __post_init__(self) -> None:
        if not self.t1_s > self.t0_s >= 0:
            raise ValueError(f"load ramp needs 0 <= t0 < t1, got {self.t0_s}, {self.t1_s}")

    def static_load_n(self, t) -> np.ndarray:
        w = np.clip((np.asarray(t, float) - self.t0_s) / (self.t1_s - self.t0_s), 0.0, 1.0)
        return self.from_n + (self.to_n - self.from_n) * w

    def loads(self, model: RotorModel, dofs: DofMap, speed_rad_s: float, duration_s: float):
        f0 = float(self.from_n)
        return (Load("static_load", _unit(dofs.n_dof, dofs.axial),
                     lambda t: self.static_load_n(t) - f0, offset=f0),)  # fmt: skip

    def excitation_hz(self, speed_rad_s: float) -> dict[str, float]:
        return {}

    def describe(self) -> str:
        return (f"static load ramp {self.from_n / 1e3:g} -> {self.to_n / 1e3:g} kN over "
                f"{self.t0_s:g}-{self.t1_s:g} s")  # fmt: skip


Excitation = Unbalance | AxialSine | Noise | LoadRamp


def merge_loads(loads) -> tuple[Load, ...]:
    """Loads with the same channel name add (their patterns must be equal)."""
    out: dict[str, Load] = {}
    for ld in loads:
        if ld.name not in out:
            out[ld.name] = ld
            continue
        prev = out[ld.name]
        if not np.array_equal(prev.vector, ld.vector) or prev.unit != ld.unit:
            raise ValueError(f"two excitations write channel {ld.name!r} with different loads")
        out[ld.name] = Load(ld.name, ld.vector,
                            lambda t, a=prev.signal, b=ld.signal: a(t) + b(t),
                            ld.unit, prev.offset + ld.offset)  # fmt: skip
    return tuple(out.values())
