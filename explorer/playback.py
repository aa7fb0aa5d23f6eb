"""3D playback of a simulation record in a tab's scene (the same shaft, collar and pads).

What a frame at time t shows, all read from the run (:class:`solver.transient.SimulationResult`):

- **Shaft.** A run of :func:`solver.transient.simulate` keeps the operator's coordinates
  at the record's samples (``SimulationResult.coordinates``: physical DOFs for the full
  operator, interface DOFs and modal amplitudes for Craig–Bampton); the shaft is their
  expansion ``operator.expand(q)`` — the deflected shape the integrator computed, inertia
  included, whose rows at the stations are the record's channels. A result without
  coordinates (a record read back from a file, a result built elsewhere) falls back to
  the *static condensation* of the recorded DOFs (collar (y, θ, ψ), (u, w) at the journals
  and unbalance stations) through the run's operator: of all deflections with the recorded
  values, the one of least strain energy (min ½ qᵀ K̄ q subject to R q = r, K̄ the
  symmetric part of the reduced stiffness with the journals at speed). It is exact for any
  static deflection under loads applied only at recorded DOFs (the Lagrange condition
  K̄ q = Rᵀλ says just that) and reproduces every recorded value exactly; between stations
  it omits the inertia-driven part of the shape. :attr:`PlaybackData.exact` says which.
  Drawn: the deviation from the static equilibrium (the first sample), magnified like the
  mode shapes (same bones, :func:`explorer.geometry.bone_poses`).
- **Collar.** Axial displacement and tilts are the recorded ``y_collar``, ``theta_collar``,
  ``psi_collar`` minus their equilibrium, × the magnification, with the pads placed at their
  equilibrium films × the same magnification (:func:`explorer.motion.pad_gaps_m`): the
  drawn collar moves between its pads exactly as far, relative to the film, as it does.
- **Pads.** At the record sample nearest t, the Reynolds bearing
  (:func:`solver.thrust.bearing.evaluate`) at the recorded collar state (y, θ, ψ and their
  rates by central differences), warm-started along the trajectory: each pad's tilt
  (×the pad tilt exaggeration) and its *mean film pressure* (pad load / pad area, the
  colour map and scale of the mode view, its top from the equilibrium's peak pressure).
  Whatever force model ran, the pads are the Reynolds solution at the run's collar state.
- **Orbit trails** at BRG1–BRG4 (recorded u, w) and the collar (u, w of the shaft
  above: expanded, or condensed without coordinates): the last :data:`TRAIL_REVOLUTIONS`
  revolutions as line segments, each with a cross at its static centre. An orbit lies in
  the (u, w) plane, seen edge-on from the machine view's camera; each trail is therefore
  drawn turned into the picture plane (u to the right, along +y; w up), like an orbit plot:
  a square box of half-width :attr:`PlaybackData.orbit_radius_m` with a grid of
  :data:`ORBIT_DIVS` divisions from its centre to each edge, one division a round physical
  length per orbit (1, 2 or 5 × 10ᵏ m, the smallest that keeps the orbit's peak inside the
  box; the label says it: "BRG3 orbit, 1 div = 10 µm"). The boxes stand in one row above
  the machine, each over its station when the neighbours leave room, else pushed apart
  along the axis (:func:`spread_1d`; BRG2 and the collar are 0.26 m apart on the
  compressor train) with a leader line down to the station; :meth:`PlaybackData.orbit_camera`
  looks at the row square-on (the playback's first view).

:class:`PlaybackData` is numpy only (tests read frames without a browser);
:class:`PlaybackScene` adds the trail and label nodes to a ``client.scene`` and pushes a
frame through :class:`explorer.scene.SessionScene` (no twin of the shaft or pads);
:func:`recorded_playback_html` records a playback with viser's scene serializer into one
HTML file that opens without Python.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from explorer.geometry import HOUSING_OUTER_FACTOR, MachineGeometry, bone_poses

TRAIL_REVOLUTIONS = 3.0  # an orbit trail shows this many revolutions up to the frame
TRAIL_SEGMENTS = 120  # fixed segment count of a trail (fewer samples: zero-length ones)
ORBIT_MAX_DRAWN_M = 1.2  # half-width of an orbit's box at most (the row fits the machine)
ORBIT_GAP = 0.25  # free space between neighbouring boxes, share of a box's width
ORBIT_DIVS = 2  # grid divisions from an orbit's centre to its box's edge
ORBIT_LIFT_M = 0.15  # the row of boxes this far above the machine's largest radius
TRAIL_THICKNESS_M = 0.03  # line width of a trail (viser: world units)
GRID_THICKNESS_M = 0.008
GRID_COLOUR = (150, 150, 150)
LEADER_COLOUR = (120, 120, 120)
PAD_CACHE = 4096  # Reynolds pad states kept per run
PAD_WARM_SAMPLES = 40  # a pad solve warm-starts from a cached sample this near
TRAIL_COLOURS = ((230, 90, 40), (40, 140, 220), (60, 170, 80), (170, 80, 200), (220, 40, 40))
CROSS_COLOUR = (90, 90, 90)
RECORDED_FRAMES = 150  # frames of a recorded playback (HTML export)
RECORDED_FPS = 25.0


def recorded_dofs(machine) -> tuple[list[str], list[int]]:
    """(record channels, physical DOFs) of what ``simulate`` records: the collar's
    (y, θ, ψ), then u, w of every output station
    (:func:`solver.transient.simulate.output_stations`)."""
    from solver.fe.dofs import DofMap
    from solver.transient.simulate import output_stations

    dofs = DofMap.of(machine.rotor)
    names = ["y_collar", "theta_collar", "psi_collar"]
    idx = list(machine.thrust_dofs)
    for st, node in output_stations(machine):
        iu, iw = dofs.lateral(node)
        names += [f"u_{st}", f"w_{st}"]
        idx += [iu, iw]
    return names, idx


def expansion_matrix(op, dofs_idx) -> np.ndarray:
    """E (n_phys, k): the static condensation of the recorded physical DOFs ``dofs_idx``
    through the operator ``op`` (module docstring): ``x = E r`` minimizes ``½ qᵀ K̄ q``
    subject to ``R q = r``, ``R = op.rows(dofs_idx)``, ``K̄ = (K + Kᵀ)/2``. With the null
    space N of R and its pseudo-inverse R⁺: ``q = (I − N (NᵀK̄N)⁻¹ NᵀK̄) R⁺ r``."""
    R = op.rows(dofs_idx)
    K = 0.5 * (op.K + op.K.T)
    _, s, Vt = np.linalg.svd(R)
    rank = int(np.sum(s > s[0] * 1e-12))
    if rank < R.shape[0]:
        raise ValueError("the recorded DOFs are not independent coordinates of the operator")
    N = Vt[rank:].T
    Rp = np.linalg.pinv(R)
    if N.shape[1]:
        A = N.T @ K @ N
        Q = Rp - N @ np.linalg.solve(A, N.T @ K @ Rp)
    else:
        Q = Rp
    return np.asarray(op.expand(Q.T)).T


@dataclass(frozen=True)
class PadFrame:
    """The pads at one instant, in the form :meth:`explorer.scene.SessionScene.show_pads`
    reads a bearing result: tilts and loads of that instant, placement at the equilibrium's
    pivot films (the pads do not move axially; the collar does), and the colour scale's
    peak pressure (``fields`` empty: no pressure meshes per frame)."""

    tilt_rad: np.ndarray
    load_n: np.ndarray
    pivot_film_m: np.ndarray  # equilibrium (placement)
    pad_min_film_m: np.ndarray  # this instant
    min_film_m: float
    ok: bool
    peak_pa: float
    fields: tuple = ()

    def peak_pressure_pa(self) -> float:
        return self.peak_pa


class PadStates:
    """Reynolds pad solutions at the record's collar states, computed on demand, cached."""

    def __init__(self, spec, speed_rad_s: float, t_s: np.ndarray, collar: np.ndarray) -> None:
        """``collar`` (N, 3) absolute (y, θ, ψ) of the record at times ``t_s``."""
        self.spec = spec
        self.speed = float(speed_rad_s)
        rates = np.zeros_like(collar)
        if len(t_s) > 2:  # central differences; simulate() starts at rest: zero rates at t0
            rates = np.gradient(collar, t_s, axis=0, edge_order=2)
            rates[0] = 0.0
        self.states = np.hstack([collar, rates])
        self._cache: OrderedDict[int, object] = OrderedDict()
        self._lock = threading.Lock()
        self.solves = 0
        eq = self.solve(0, fields=True)
        self.equilibrium = eq
        self.peak_pa = eq.peak_pressure_pa() if not eq.failed else math.nan

    def solve(self, i: int, fields: bool = False):
        from solver.thrust.bearing import evaluate

        with self._lock:
            hit = self._cache.get(i)
            if hit is not None and not fields:
                self._cache.move_to_end(i)
                return hit
            near = [j for j in self._cache if abs(j - i) <= PAD_WARM_SAMPLES]
            warm = self._cache[min(near, key=lambda j: abs(j - i))].warm if near else None
        res = evaluate(self.spec, self.states[i], self.speed, fields=fields, warm=warm)
        with self._lock:
            self.solves += 1
            self._cache[i] = res
            while len(self._cache) > PAD_CACHE:
                self._cache.popitem(last=False)
        return res

    def frame(self, i: int) -> PadFrame:
        r = self.solve(i)
        eq = self.equilibrium
        return PadFrame(
            tilt_rad=r.tilt_rad, load_n=r.load_n, pivot_film_m=eq.pivot_film_m,
            pad_min_film_m=r.pad_min_film_m, min_film_m=r.min_film_m, ok=not r.failed,
            peak_pa=self.peak_pa if math.isfinite(self.peak_pa) else 1e6,
        )  # fmt: skip


@dataclass(frozen=True)
class Frame:
    """One playback frame: bone poses of the shaft (and disks, collar), the collar's
    physical deviation, the trails (station name -> (TRAIL_SEGMENTS + 2, 2, 3) segments,
    the last two the centre cross) and the nearest sample's index."""

    t_s: float
    index: int
    positions: np.ndarray
    wxyzs: np.ndarray
    collar_m_rad: np.ndarray  # (Δy, Δθ, Δψ) physical, from the equilibrium
    trails: dict[str, np.ndarray]


def nice_division(peak_m: float, divs: int = ORBIT_DIVS) -> float:
    """The smallest 1, 2 or 5 × 10ᵏ m with ``divs`` of it at least ``peak_m`` (an orbit's
    grid division; 1 µm for an orbit of zero size)."""
    if not peak_m > 0.0 or not math.isfinite(peak_m):
        return 1e-6
    x = peak_m / divs
    e = 10.0 ** math.floor(math.log10(x))
    return next(k * e for k in (1.0, 2.0, 5.0, 10.0) if k * e >= x * (1 - 1e-12))


def spread_1d(x: np.ndarray, pitch: float, lo: float = -math.inf, hi: float = math.inf):
    """Positions nearest to ``x`` (least squares) at least ``pitch`` apart, in ``x``'s order
    kept, inside ``[lo, hi]`` when they fit: neighbours closer than ``pitch`` form a group
    centred on their mean, groups that then overlap merge, until none do."""
    x = np.asarray(x, float)
    order = np.argsort(x, kind="stable")
    groups = [[float(v)] for v in x[order]]  # desired positions of each group's members

    def start(g):
        c = float(np.mean(g)) - 0.5 * (len(g) - 1) * pitch
        return float(np.clip(c, lo, max(lo, hi - (len(g) - 1) * pitch)))

    merged = True
    while merged:
        merged = False
        for i in range(len(groups) - 1):
            if start(groups[i + 1]) < start(groups[i]) + len(groups[i]) * pitch - 1e-12:
                groups[i : i + 2] = [groups[i] + groups[i + 1]]
                merged = True
                break
    out = np.empty(len(x))
    pos = [start(g) + j * pitch for g in groups for j in range(len(g))]
    out[order] = pos
    return out


def _radius_at(rotor, node: int) -> float:
    ods = [e.od_m for e in rotor.elements[max(node - 1, 0) : node + 1]]
    return 0.5 * max(ods)


class PlaybackData:
    """Everything a frame needs from one run (numpy; see the module docstring)."""

    def __init__(self, result, machine, geom: MachineGeometry, *, pads: bool = True) -> None:
        rec = result.record
        if rec is None or rec.time_s.size < 2:
            raise ValueError("the run has no record to play (it stopped before two samples)")
        self.result = result
        self.record = rec
        self.geom = geom
        self.t = np.asarray(rec.time_s, float)
        self.duration_s = float(self.t[-1] - self.t[0])
        names, idx = recorded_dofs(machine)
        self.channels = names
        R = np.stack([rec.channel(n) for n in names], 1)
        self.absolute = R
        self.dev = R - R[0]  # deviation from the static equilibrium (first sample)
        op = result.problem.operator
        q = getattr(result, "coordinates", None)
        self.exact = q is not None and len(q) == self.t.size
        if self.exact:  # the integrator's own shape: x = H (q − q(0)), H the basis
            q = np.asarray(q, float)
            self.shape = q - q[0]
            E = np.eye(op.n_physical) if op.basis is None else np.asarray(op.basis, float)
        else:  # a record alone: static condensation of the recorded DOFs
            self.shape = self.dev
            E = expansion_matrix(op, idx)
        self.E = E  # physical deviation = E @ shape sample
        ops = geom.operators
        self.B = {k: ops[k] @ E for k in ("u", "w", "du_dy", "dw_dy")}
        self.axial_row = E[machine.axial_dof]
        rotor = machine.rotor
        c = rotor.collar_node
        self.collar_node = c
        # orbit trails: journals from their recorded columns, the collar from the shaft
        self.orbits: list[tuple[str, int, np.ndarray]] = []  # (name, node, (k, 2) map)
        col = {n: j for j, n in enumerate(names)}
        from solver.transient.excitations import channel_name

        for b in rotor.bearings:
            st = channel_name(b.name)
            M = np.zeros((len(names), 2))
            M[col[f"u_{st}"], 0] = M[col[f"w_{st}"], 1] = 1.0
            self.orbits.append((b.name, b.node, M))
        uw = [self.dev @ M for _, _, M in self.orbits]
        if c is not None:
            M = np.stack([E[4 * c], E[4 * c + 1]], 1)  # (shape coordinates, 2)
            self.orbits.append(("collar", c, M))
            uw.append(self.shape @ M)
        uw = np.stack(uw, 0) if uw else np.zeros((0, self.t.size, 2))  # (n_orb, N, 2)
        self.orbit_uw = uw
        peaks = np.sqrt((uw**2).sum(-1)).max(1) if uw.size else np.zeros(len(self.orbits))
        self.orbit_peaks_m = peaks  # per orbit, its largest distance from the static centre
        self.orbit_peak_m = float(peaks.max()) if peaks.size else 0.0
        # the row of boxes (module docstring): one size, pushed apart where stations crowd
        n = max(len(self.orbits), 1)
        L = geom.length_m
        half = min(ORBIT_MAX_DRAWN_M, L / (2.0 * n * (1.0 + ORBIT_GAP)))
        self.orbit_radius_m = half
        self.orbit_divs_m = np.array([nice_division(p) for p in peaks])
        self.orbit_scales = (half / ORBIT_DIVS) / self.orbit_divs_m  # drawn m per physical m
        ys, tops = [], []
        for name, node, _ in self.orbits:
            ys.append(float(geom.stations.y_m[geom.stations.node_bone[node]]))
            if name == "collar" and geom.collar is not None:
                tops.append(geom.collar.radius_m)
            else:
                tops.append(HOUSING_OUTER_FACTOR * _radius_at(rotor, node))
        self.orbit_stations = np.array([[0.0, y, t] for y, t in zip(ys, tops, strict=True)])
        y0 = float(geom.stations.y_m[0])
        yc = spread_1d(np.array(ys), 2.0 * half * (1.0 + ORBIT_GAP), y0 + half, y0 + L - half)
        zc = geom.max_radius_m + ORBIT_LIFT_M + half
        self.orbit_centres = np.array([[0.0, y, zc] for y in yc]).reshape(-1, 3)
        speed = float(result.problem.speed_rad_s)
        self.speed_rad_s = speed
        rev = 2 * math.pi / speed if speed > 0 else 0.05
        self.trail_s = TRAIL_REVOLUTIONS * rev
        self.pads = None
        if pads and machine.thrust is not None:
            self.pads = PadStates(machine.thrust, speed, self.t, R[:, :3])

    # --------------------------------------------------------------------- sampling

    def _weights(self, t_s: float) -> tuple[int, float]:
        t = float(np.clip(t_s, self.t[0], self.t[-1]))
        j = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 2))
        return j, (t - self.t[j]) / (self.t[j + 1] - self.t[j])

    def _at(self, t_s: float) -> tuple[np.ndarray, int]:
        """Recorded deviation (k,) at time t by linear interpolation, and the nearest
        sample."""
        j, a = self._weights(t_s)
        d = (1 - a) * self.dev[j] + a * self.dev[j + 1]
        return d, j + int(a >= 0.5)

    def _shape_at(self, t_s: float) -> np.ndarray:
        """Shape coordinates at time t (linear interpolation; :attr:`E` maps them to the
        physical deviation): coordinate deviations, or the recorded ones without."""
        j, a = self._weights(t_s)
        return (1 - a) * self.shape[j] + a * self.shape[j + 1]

    def shaft(self, t_s: float, magnification: float) -> tuple[np.ndarray, np.ndarray]:
        d = self._shape_at(t_s)
        B = self.B
        return bone_poses(
            self.geom.stations.y_m, B["u"] @ d, B["w"] @ d, B["du_dy"] @ d, B["dw_dy"] @ d,
            float(self.axial_row @ d), magnification,
        )  # fmt: skip

    def physical(self, t_s: float) -> np.ndarray:
        """Physical deviation of every DOF (n_phys,) at time t: the expanded coordinates,
        or the condensed shaft without them (module docstring)."""
        return self.E @ self._shape_at(t_s)

    def trails(self, t_s: float) -> dict[str, np.ndarray]:
        """Trail segments of every orbit station up to t (see :class:`Frame`)."""
        t = float(np.clip(t_s, self.t[0], self.t[-1]))
        ts = np.linspace(t - self.trail_s, t, TRAIL_SEGMENTS + 1)
        ts = np.maximum(ts, self.t[0])
        out = {}
        arm = 0.12 * self.orbit_radius_m
        for k, (name, _, _) in enumerate(self.orbits):
            s = self.orbit_scales[k]
            u = np.interp(ts, self.t, self.orbit_uw[k, :, 0])
            w = np.interp(ts, self.t, self.orbit_uw[k, :, 1])
            c = self.orbit_centres[k]
            P = np.stack([np.full_like(u, c[0]), c[1] + s * u, c[2] + s * w], 1)
            seg = np.stack([P[:-1], P[1:]], 1)
            cross = np.array([[c - [0, arm, 0], c + [0, arm, 0]],
                              [c - [0, 0, arm], c + [0, 0, arm]]])  # fmt: skip
            out[name] = np.concatenate([seg, cross]).astype(np.float32)
        return out

    def orbit_label(self, k: int) -> str:
        """The orbit's name and its grid division, e.g. "BRG3 orbit, 1 div = 10 µm"."""
        return f"{self.orbits[k][0]} orbit, 1 div = {self.orbit_divs_m[k] * 1e6:g} µm"

    def orbit_grid(self, k: int) -> np.ndarray:
        """(2·(2·ORBIT_DIVS + 1) + 1, 2, 3) static segments of orbit k: its grid lines (the
        box's edges among them) and the leader from the box down to its station."""
        c, R, D = self.orbit_centres[k], self.orbit_radius_m, ORBIT_DIVS
        segs = []
        for i in range(-D, D + 1):
            a = R * i / D
            segs.append([c + [0.0, a, -R], c + [0.0, a, R]])  # a line of constant u
            segs.append([c + [0.0, -R, a], c + [0.0, R, a]])  # a line of constant w
        segs.append([self.orbit_stations[k], c - [0.0, 0.0, R]])
        return np.array(segs, np.float32)

    def orbit_camera(self, fov_rad: float | None = None, aspect: float = 1.6):
        """A camera square onto the row of orbit boxes (the picture plane x = 0), framing
        the row and the machine under it (:class:`explorer.scene.CameraPose`)."""
        from explorer.scene import (
            DEFAULT_FOV_RAD,
            VISIBLE_WIDTH_FRACTION,
            CameraPose,
            fit_distance,
        )

        fov = DEFAULT_FOV_RAD if fov_rad is None else fov_rad
        R, c = self.orbit_radius_m, self.orbit_centres
        lo = np.array([c[:, 1].min() - R, -self.geom.max_radius_m])
        hi = np.array([c[:, 1].max() + R, c[:, 2].max() + 1.5 * R])
        ext = hi - lo
        # the look-at right of the row's middle: the GUI panel covers the page's right side
        mid = 0.5 * (lo + hi) + [0.5 * (1.0 / VISIBLE_WIDTH_FRACTION - 1.0) * ext[0], 0.0]
        dist = 1.1 * fit_distance(ext[0], ext[1], fov, VISIBLE_WIDTH_FRACTION * aspect)
        look = np.array([0.0, mid[0], mid[1]])
        return CameraPose(look + [dist, 0.0, 0.0], look, np.array([0.0, 0.0, 1.0]), 0.05)

    def frame(self, t_s: float, magnification: float) -> Frame:
        d, i = self._at(t_s)
        pos, q = self.shaft(t_s, magnification)
        return Frame(float(t_s), i, pos, q, d[:3].copy(), self.trails(t_s))

    def pad_frame(self, index: int) -> PadFrame | None:
        return None if self.pads is None else self.pads.frame(index)


class PlaybackScene:
    """The playback's own nodes in a tab's scene (orbit trails, their labels, the time
    label) and the push of one frame through the tab's :class:`SessionScene`."""

    def __init__(self, api, data: PlaybackData, caption: str) -> None:
        self.api = api
        self.data = data
        self.caption = caption
        self.trails = {}
        self.labels = []
        self.grids = []
        tr = data.trails(data.t[0])
        for k, (name, _, _) in enumerate(data.orbits):
            col = np.zeros((TRAIL_SEGMENTS + 2, 2, 3), np.uint8)
            col[:] = TRAIL_COLOURS[k % len(TRAIL_COLOURS)]
            col[-2:] = CROSS_COLOUR
            grid = data.orbit_grid(k)
            gcol = np.zeros((len(grid), 2, 3), np.uint8)
            gcol[:] = GRID_COLOUR
            gcol[-1] = LEADER_COLOUR
            self.grids.append(api.add_line_segments(
                f"/simulation/orbit_grids/{name}", grid, colors=gcol, thickness=GRID_THICKNESS_M
            ))  # fmt: skip
            self.trails[name] = api.add_line_segments(
                f"/simulation/orbits/{name}", tr[name], colors=col, thickness=TRAIL_THICKNESS_M
            )
        self.time_label = None
        self.add_labels()

    def add_labels(self, visible: bool = True) -> None:
        """(Re)create the orbit labels and the time label. viser 1.1.1 may leave labels
        blank that registered while the page was busy, until another label registers:
        the tab calls this again a moment after the playback is built (as
        :meth:`explorer.scene.SessionScene.add_labels`)."""
        api, data, R = self.api, self.data, self.data.orbit_radius_m
        text = self.text(data.t[0]) if self.time_label is None else self.time_label.text
        for h in self.labels + ([self.time_label] if self.time_label is not None else []):
            h.remove()
        self.labels = []
        for k, (name, _, _) in enumerate(data.orbits):
            c = data.orbit_centres[k]
            self.labels.append(api.add_label(
                f"/simulation/orbit_labels/{name}", data.orbit_label(k),
                position=(c[0], c[1], c[2] + 1.05 * R), anchor="bottom-center",
                visible=visible,
            ))  # fmt: skip
        top = float(data.orbit_centres[:, 2].max()) + 1.5 * R
        mid = 0.5 * (data.geom.stations.y_m[0] + data.geom.stations.y_m[-1])
        self.time_label = api.add_label(
            "/simulation/time", text, position=(0.0, mid, top), anchor="bottom-center",
            visible=visible,
        )  # fmt: skip

    def text(self, t_s: float) -> str:
        return f"{self.caption} — t = {t_s:.4f} s of {self.data.duration_s:.3f} s"

    def set_visible(self, on: bool) -> None:
        for h in list(self.trails.values()) + self.grids + self.labels + [self.time_label]:
            h.visible = on

    def remove(self) -> None:
        for h in list(self.trails.values()) + self.grids + self.labels + [self.time_label]:
            h.remove()

    def push(self, frame: Frame, scene, pad_frame: PadFrame | None = None,
             pad_options: dict | None = None) -> None:  # fmt: skip
        """One frame: bones and disks, pads (tilt, colour), trails, time (caller batches)."""
        scene.push_pose(frame.positions, frame.wxyzs)
        if pad_frame is not None and scene.geom.pads:
            scene.show_pads(pad_frame, fields=False, **(pad_options or {}))
        for name, seg in frame.trails.items():
            self.trails[name].points = seg
        self.time_label.text = self.text(frame.t_s)


def recorded_playback_html(
    data: PlaybackData,
    caption: str,
    magnification: float,
    *,
    tilt_exaggeration: float = 20.0,
    n_frames: int = RECORDED_FRAMES,
    fps: float = RECORDED_FPS,
    camera=None,
) -> bytes:
    """A recorded playback of the whole record (``n_frames`` frames shown at ``fps``) as one
    self-contained HTML page: the scene is built on a private viser server (never served),
    recorded with ``server.get_scene_serializer()`` (frames separated by ``insert_sleep``)
    and written by ``StateSerializer.as_html()`` — viser's own offline player."""
    import viser

    from explorer.scene import SessionScene, apply_camera

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        if camera is not None:
            apply_camera(server.initial_camera, camera)
        scene = SessionScene(server.scene, data.geom, atomic=server.atomic)
        ps = PlaybackScene(server.scene, data, caption)
        ser = server.get_scene_serializer()
        opts = dict(magnification=magnification, tilt_exaggeration=tilt_exaggeration,
                    exploded=False)  # fmt: skip
        for t in np.linspace(data.t[0], data.t[-1], n_frames):
            fr = data.frame(t, magnification)
            with server.atomic():
                ps.push(fr, scene, data.pad_frame(fr.index), opts)
            ser.insert_sleep(1.0 / fps)
        return ser.as_html().encode()
    finally:
        server.stop()
