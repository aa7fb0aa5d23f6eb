"""Evaluation of the whole double-acting bearing for collar states (SPEC §3, §7).

A state is ``q = (y, theta, psi, ydot, thetadot, psidot)`` (m, rad, rad, m/s, rad/s, rad/s)
in the Lalanne frame of :mod:`solver.thrust.film`. Every pad of both sides is solved (the
film differs pad to pad when the collar is tilted) with its tilt in equilibrium, and the
resultants are summed into the net axial force ``F_y`` (direct side pushes +y, reverse
side -y) and the moments ``M_x``, ``M_z`` on the collar.

Outcome (:class:`solver.status.Status`): ``ok``, ``film_failure`` (a film is at or below
the failure threshold, SPEC: FAILED; forces are still given when every pad converged, else
NaN), ``not_converged`` (a pad tilt or cavitation set did not converge: forces are NaN) or
``outside_domain`` (the collar plane reaches a pad's pivot line: no film, forces NaN).
``failed`` is True for every status but ``ok``; ``outcome`` adds the work counters.

All pads of a call (both sides, and in :func:`evaluate_many` a chunk of states) go to one
kernel call (:func:`solver.thrust.pad.solve_pad_sets`; :func:`evaluate` calls its array
core ``_solve_flat`` with all pads stacked): the sides have the same grid counts, so their
pads share the lanes of the lock-step band Cholesky.

Warm start (issue 10): every :class:`BearingResult` carries a :class:`WarmStart` (tilts,
cavitated sets and the first-order tilt predictor at its state); passing it to the next
:func:`evaluate` of a trajectory (``warm=``) starts each pad from the predicted tilt and the
previous cavitated set (the predictor's gradient is reused for a few states,
:data:`TILT_GRADIENT_REUSE`). The answer is the cold start's (the iterations converge to the
same discrete solution, to the Newton tolerance); only the work differs. Exception: a pad
fully cavitated at its start tilt is "unloaded" and keeps that tilt although a loaded
equilibrium may exist elsewhere (:mod:`solver.thrust.pad`); a warm start stays on the branch
it follows (``docs/thrust_bearing.md``).
"""

from __future__ import annotations

import atexit
import threading
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from solver import _jit
from solver._blas import single_threaded
from solver.status import Outcome, Status
from solver.thrust import film, pad, reynolds
from solver.thrust.spec import PadSet, ThrustBearingSpec

STATE_NAMES = ("y", "theta", "psi", "ydot", "thetadot", "psidot")
CHUNK_STATES = 8  # states assembled together in evaluate_many (vectorization vs memory)
#: Along a warm trajectory the tilt predictor's gradient (d tilt / d planes: an adjoint
#: right-hand side and two film-derivative passes, ~0.5 ms of a ~4 ms state on the 2.0 GHz
#: machines) is computed at every this-many-th state and reused by the states between, and
#: computed afresh after any state whose pads needed more than one sweep. A gradient 3
#: states old still predicts the tilts within the Newton tolerance along the benchmark
#: trajectory (1e-4 s steps: one sweep per pad throughout, forces within 5e-12 of the
#: fresh predictor's); reused for 8 states: 29.05 factorizations per state instead of 29.
TILT_GRADIENT_REUSE = 4


def side_grid(spec: ThrustBearingSpec, side: PadSet) -> reynolds.PadGrid:
    g = spec.grid
    return reynolds.pad_grid(
        side.r_inner_m,
        side.r_outer_m,
        side.arc_rad,
        side.pivot_fraction,
        g.n_radial,
        g.n_circumferential,
    )


@dataclass(frozen=True)
class SideFields:
    """Node fields of one side, for plots: arrays (n_pads, n_t+1, n_r+1)."""

    side: str
    r_m: np.ndarray  # (n_r+1,)
    theta_rad: np.ndarray  # (n_t+1,) from the leading edge
    pivot_angles_rad: np.ndarray  # (n_pads,) phi of the pivot lines
    pivot_fraction: float
    arc_rad: float
    pressure_pa: np.ndarray
    film_m: np.ndarray
    cavitated: np.ndarray


@dataclass(frozen=True, eq=False)
class WarmStart:
    """Start of the pad iterations taken from a solved state (direct then reverse pads).

    Read-only arrays: ``tilt_rad`` (n_pads,), ``cavitated`` (n_pads, n_t-1, n_r-1) interior
    cavitated sets, ``planes`` (n_pads, 6) the film planes it was solved at and
    ``tilt_gradient`` (n_pads, 6) d tilt / d planes there (:data:`solver.thrust.pad.PLANES`).
    The start at a new state is ``tilt + tilt_gradient @ (planes_new - planes)``. A cold
    :func:`evaluate` returns a zero gradient (the predictor costs one right-hand side per
    sweep, paid only by calls that were themselves warm-started, i.e. on a trajectory).
    ``gradient_age``: the states since ``tilt_gradient`` was computed (it is reused for up
    to :data:`TILT_GRADIENT_REUSE` states; :data:`TILT_GRADIENT_REUSE` or more: compute it
    at the next state)."""

    tilt_rad: np.ndarray
    cavitated: np.ndarray
    planes: np.ndarray
    tilt_gradient: np.ndarray
    gradient_age: int = 0

    def __post_init__(self) -> None:
        for name in ("tilt_rad", "cavitated", "planes", "tilt_gradient"):
            a = np.array(getattr(self, name), copy=True)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @classmethod
    def _owned(cls, tilt_rad, cavitated, planes, tilt_gradient, gradient_age=0) -> WarmStart:
        """A warm start taking arrays nobody else holds (or read-only ones): made
        read-only, not copied."""
        w = object.__new__(cls)
        object.__setattr__(w, "gradient_age", int(gradient_age))
        for name, a in zip(
            ("tilt_rad", "cavitated", "planes", "tilt_gradient"),
            (tilt_rad, cavitated, planes, tilt_gradient),
            strict=True,
        ):
            a.setflags(write=False)
            object.__setattr__(w, name, a)
        return w

    def predicted_tilts(self, planes: np.ndarray) -> np.ndarray:
        """First-order tilts at new film planes (n_pads, 6)."""
        d = np.where(np.isfinite(self.tilt_gradient), self.tilt_gradient, 0.0)
        return self.tilt_rad + np.einsum("pk,pk->p", d, planes - self.planes)


@dataclass(frozen=True)
class BearingResult:
    """Forces of the bearing at one state. Per-pad arrays are ordered direct then reverse."""

    state: np.ndarray  # (6,)
    speed_rad_s: float
    fy_n: float
    mx_nm: float
    mz_nm: float
    failed: bool
    status: Status
    message: str
    min_film_m: float
    pad_side: tuple[str, ...]
    pad_index: np.ndarray  # index within its side
    tilt_rad: np.ndarray
    load_n: np.ndarray
    pad_min_film_m: np.ndarray
    pivot_film_m: np.ndarray
    pivot_moment_nm: np.ndarray  # residual pressure moment about the pivot (0 at equilibrium)
    pad_converged: np.ndarray
    reynolds_solves: int
    newton_iterations: int  # Newton sweeps summed over pads
    fields: tuple[SideFields, ...] | None = None
    warm: WarmStart | None = None  # start for the next state of a trajectory (evaluate(warm=))

    @property
    def forces(self) -> np.ndarray:
        """``(F_y, M_x, M_z)`` (:mod:`solver.collar` order)."""
        return np.array([self.fy_n, self.mx_nm, self.mz_nm])

    @property
    def outcome(self) -> Outcome:
        return Outcome(
            self.status,
            self.message,
            {"reynolds_solves": self.reynolds_solves, "newton_iterations": self.newton_iterations},
        )

    def peak_pressure_pa(self) -> float:
        if self.fields is None:
            raise ValueError("evaluate(..., fields=True) keeps the pressure fields")
        return float(max(f.pressure_pa.max() for f in self.fields))


def _planes(spec, states):
    """Film planes of every pad of both sides: list per side of 6 arrays (N*n,), and the
    (N, n) shapes."""
    out, shapes = [], []
    for side in spec.sides:
        planes = film.pad_planes(side, spec.clearance_m, states)  # each (N, n)
        out.append(tuple(a.reshape(-1) for a in planes))
        shapes.append(planes[0].shape)
    return out, shapes


def _solve_sides(spec, states, omega):
    """Both sides at the states (N, 6) in one kernel call: [(PadSolution, grid, (N, n))]."""
    planes, shapes = _planes(spec, states)
    grids = [side_grid(spec, side) for side in spec.sides]
    sols = pad.solve_pad_sets(grids, planes, omega, spec.oil.viscosity_along_arc)
    return list(zip(sols, grids, shapes, strict=True))


def _side_loads(side, sol, shape):
    N, n = shape
    return film.collar_loads(
        side, sol.load_n.reshape(N, n), sol.s_xi.reshape(N, n), sol.s_eta.reshape(N, n)
    )


_F8 = np.dtype(float)


def _as_state(state) -> np.ndarray:
    if type(state) is np.ndarray and state.shape == (6,) and state.dtype is _F8:
        return state.copy()  # a trajectory's row (the same values)
    q = np.zeros(6)
    s = np.asarray(state, dtype=float).ravel()
    q[: s.size] = s
    return q


@lru_cache(maxsize=16)
def _layout(spec: ThrustBearingSpec) -> dict:
    """What :func:`evaluate` needs of the spec whatever the state (issue 10: rebuilt per
    call it cost ~1/10 of a warm evaluation): the side grids, pads per side, per-pad side
    sign and pivot trig (direct then reverse, for :func:`_state_planes`), the per-pad side
    names and indices. Read-only arrays."""
    sides = spec.sides
    trig = [film._pivot_trig(sd) for sd in sides]
    out = dict(
        sign=np.concatenate([np.full(sd.n_pads, float(sd.sign)) for sd in sides]),
        cos=np.concatenate([t[0] for t in trig]),
        sin=np.concatenate([t[1] for t in trig]),
        pad_index=np.concatenate([np.arange(sd.n_pads) for sd in sides]),
    )
    for v in out.values():
        v.setflags(write=False)
    out["grids"] = grids = tuple(side_grid(spec, sd) for sd in sides)
    out["counts"] = counts = tuple(sd.n_pads for sd in sides)
    out["pad_side"] = tuple(sd.side for sd in sides for _ in range(sd.n_pads))
    out["half_clearance"] = 0.5 * spec.clearance_m
    out["shape"] = (spec.n_pads, *grids[0].shape)
    out["mu"] = mu = spec.oil.viscosity_along_arc
    out["prepared"] = (pad._geometry(grids, mu), pad._pack(grids, counts))
    out["collar"] = pad.collar_inputs(
        [sd.sign for sd in sides], [t[0] for t in trig], [t[1] for t in trig], counts
    )
    return out


_LAYOUTS: dict[int, tuple] = {}  # id(spec) -> (spec, _layout(spec))


def _layout_of(spec: ThrustBearingSpec) -> dict:
    """:func:`_layout` looked up by the spec's identity (hashing the spec for the
    ``lru_cache`` cost ~20 µs per warm evaluation with the caches cold after the kernel)."""
    hit = _LAYOUTS.get(id(spec))
    if hit is not None and hit[0] is spec:
        return hit[1]
    lay = _layout(spec)
    if len(_LAYOUTS) >= 16:
        _LAYOUTS.clear()
    _LAYOUTS[id(spec)] = (spec, lay)  # holds the spec: its id is not reused meanwhile
    return lay


def _state_planes(spec, lay, q, compiled=False) -> np.ndarray:
    """(n_pads, 6) film planes at one state, direct then reverse: the operations of
    :func:`solver.thrust.film.pad_planes` with the side sign per pad (same values); on the
    compiled path in one loop (:func:`solver.thrust.pad._state_planes_kernel`)."""
    s, c, sn = lay["sign"], lay["cos"], lay["sin"]
    if compiled:
        out = np.empty((s.size, 6))
        pad._state_planes_kernel(q, lay["half_clearance"], s, c, sn, out)
        return out
    y, th, ps, yd, thd, psd = q.tolist()
    out = np.empty((s.size, 6))
    out[:, 0] = 0.5 * spec.clearance_m + s * y + 0.0 * c
    out[:, 1] = s * (ps * c - th * sn)
    out[:, 2] = s * (-ps * sn - th * c)
    out[:, 3] = s * yd + 0.0 * c
    out[:, 4] = s * (psd * c - thd * sn)
    out[:, 5] = s * (-psd * sn - thd * c)
    return out


def evaluate(
    spec: ThrustBearingSpec,
    state,
    speed_rad_s: float,
    *,
    fields: bool = False,
    beta0=None,
    warm: WarmStart | None = None,
) -> BearingResult:
    """Forces, moments and pad results of the bearing at one collar state.

    Parameters
    ----------
    spec : the bearing.
    state : (6,) ``(y, theta, psi, ydot, thetadot, psidot)``, SI; omitted rates are 0.
    speed_rad_s : runner speed, rad/s.
    fields : keep the node pressure/film fields (for plots).
    beta0 : optional (n_pads_total,) start tilts (direct then reverse), e.g. from a
        previous state; default the similarity tilt.
    warm : optional :class:`WarmStart` of a previous state (``result.warm``): start tilts
        predicted to first order and the previous cavitated sets (not with ``beta0``).

    All pads go to :func:`solver.thrust.pad._solve_flat` as one set of arrays (no per-side
    split and re-concatenation; issue 10). No BLAS pinning here: the compiled kernels use
    none, the numpy path pins its LAPACK calls (:func:`solver.thrust.pad._solve_flat`)."""
    q = _as_state(state)
    lay = _layout_of(spec)
    grids, counts = lay["grids"], lay["counts"]
    P, m, q_ = lay["shape"]
    compiled = _jit.use_compiled(P)
    planes = _state_planes(spec, lay, q, compiled)
    if warm is not None:
        if beta0 is not None:
            raise ValueError("give either beta0 or warm, not both")
        if warm.cavitated.shape != (P, m, q_):
            raise ValueError(
                f"warm start for {warm.cavitated.shape} pad grids, this bearing has {(P, m, q_)}"
            )
        betas = warm.predicted_tilts(planes)
        act = warm.cavitated.copy()
        fresh = warm.gradient_age + 1 >= TILT_GRADIENT_REUSE
    else:
        betas = [None] * len(grids)
        if beta0 is not None:
            b = np.asarray(beta0, float).ravel()
            betas = [b[: counts[0]], b[counts[0] :]]
        act = np.zeros((P, m, q_), bool)
    r = pad._solve_flat(  # the tilt predictor costs a right-hand side: only on trajectories
        grids, counts, planes, speed_rad_s, lay["mu"], betas, np.zeros(P),
        act, fields=fields, tilt_gradient=warm is not None and fresh,
        collar=lay["collar"], prepared=lay["prepared"], compiled=compiled,
    )  # fmt: skip
    col = r["collar"]  # compiled: the collar loads, minimum film and flags in one loop
    sides = spec.sides
    slices = r["pack"]["sides"]
    side_fields, mins, pad_min = [], [], r["min_film_m"]
    if col is None:
        tot = np.zeros(3)
        w, s_xi, s_eta, c, sn = r["load_n"], r["s_xi"], r["s_eta"], lay["cos"], lay["sin"]
        for side, sl in zip(sides, slices, strict=True):
            tot += film.loads_from_trig(
                float(side.sign), c[sl], sn[sl], w[sl], s_xi[sl], s_eta[sl]
            )  # fmt: skip
        tot = tot.tolist()
    else:
        fy, mx, mz, hmin, all_conv, piv_ok, _ = col.tolist()
        tot = [fy, mx, mz]
    for side, grid, sl in zip(sides, grids, slices, strict=True):
        if fields:
            h_min, pressure, film_nodes, cav = pad.node_fields(
                grid, planes[sl], r["tilted"][sl], r["pressure"][sl], r["active"][sl]
            )
            mins.append(h_min)
            side_fields.append(
                SideFields(
                    side=side.side,
                    r_m=grid.r,
                    theta_rad=grid.theta,
                    pivot_angles_rad=side.pivot_angles(),
                    pivot_fraction=side.pivot_fraction,
                    arc_rad=side.arc_rad,
                    pressure_pa=pressure,
                    film_m=film_nodes,
                    cavitated=cav,
                )
            )
    if fields:  # the minimum film over the node films
        pad_min = np.concatenate(mins)
    conv, piv, beta = r["converged"], r["pivot_film_m"], r["beta"]
    if col is None or fields:
        hmin = float(pad_min.min())
        status, message, valid = _status(spec, conv, pad_min, piv)
    else:
        status, message, valid = _status_of(spec, piv_ok == 1.0, all_conv == 1.0, hmin, conv)
    if not valid:
        tot = [np.nan] * 3
    solves = r["solves"]
    if warm is None:  # cold: no predictor yet; the next (warm) state computes one
        gradient, age = np.zeros((P, 6)), TILT_GRADIENT_REUSE
    elif fresh:
        gradient, age = r["tilt_gradient"], 0
    else:  # the previous state's gradient, one state older
        gradient, age = warm.tilt_gradient, warm.gradient_age + 1
    if solves > P:  # a pad needed a second sweep: a fresh predictor at the next state
        age = TILT_GRADIENT_REUSE
    warm_out = WarmStart._owned(beta.copy(), r["active"], planes, gradient, age)
    return BearingResult(
        state=q,
        speed_rad_s=float(speed_rad_s),
        fy_n=tot[0],
        mx_nm=tot[1],
        mz_nm=tot[2],
        failed=status is not Status.OK,
        status=status,
        message=message,
        min_film_m=hmin,
        pad_side=lay["pad_side"],
        pad_index=lay["pad_index"].copy(),
        tilt_rad=beta,
        load_n=r["load_n"],
        pad_min_film_m=pad_min,
        pivot_film_m=piv,
        pivot_moment_nm=r["s_eta"],
        pad_converged=conv,
        reynolds_solves=solves,
        newton_iterations=solves,  # one factorization per pad and sweep
        fields=tuple(side_fields) if fields else None,
        warm=warm_out,
    )


def _status(spec, conv, pad_min, piv) -> tuple[Status, str, bool]:
    """(status, message, forces_valid). A thin film takes precedence over a pad that did
    not converge (near contact a pad may have no equilibrium above the film floor), but
    forces are only valid when every pad converged."""
    if not (piv > 0).all():
        return Status.OUTSIDE_DOMAIN, "the collar reaches a pad's pivot line (no film)", False
    return _status_of(spec, True, bool(conv.all()), float(pad_min.min()), conv)


def _status_of(spec, piv_ok: bool, valid: bool, hmin: float, conv) -> tuple[Status, str, bool]:
    """:func:`_status` from its reductions: every pivot film > 0, every pad converged
    (``conv`` only read for the message), the minimum film."""
    if not piv_ok:
        return Status.OUTSIDE_DOMAIN, "the collar reaches a pad's pivot line (no film)", False
    if hmin <= spec.failure_film_m:
        msg = (
            f"minimum film {hmin * 1e6:.2f} µm <= failure threshold "
            f"{spec.failure_film_m * 1e6:.2f} µm"
        )
        if not valid:
            msg += f"; no tilt equilibrium for pads {np.flatnonzero(~conv).tolist()}"
        return Status.FILM_FAILURE, msg, valid
    if not valid:
        bad = np.flatnonzero(~conv)
        return (
            Status.NOT_CONVERGED,
            f"pad tilt equilibrium did not converge for pads {bad.tolist()}",
            False,
        )
    return Status.OK, "", True


@single_threaded
def force_gradient(spec: ThrustBearingSpec, result: BearingResult) -> tuple[np.ndarray, int]:
    """Exact ``d(F_y, M_x, M_z)/d state`` (3, 6) at a solved state, pads re-equilibrated.

    The derivative of the discrete solution with the cavitated sets held (they are
    piecewise constant in the state): per pad, the partials of (W, S_xi, S_eta) with
    respect to the film planes at fixed tilt (one factorization and three adjoint solves,
    :func:`solver.thrust.pad.film_sensitivities`), the tilt relaxed through
    ``d beta/dc = -(dM/dc)/(dM/dbeta)`` (the tilt acts as ``g_eta``), then the linear maps
    state -> planes (:func:`solver.thrust.film.pad_planes`) and pad loads -> collar loads
    (:func:`solver.thrust.film.collar_loads`). Returns ``(J, factorizations)``."""
    if result.warm is None:
        raise ValueError("the result carries no cavitated sets (evaluate() it again)")
    planes, _ = _planes(spec, result.state[None, :])
    nd = spec.direct.n_pads
    parts, solves = pad.film_sensitivities(
        [side_grid(spec, side) for side in spec.sides], planes, result.speed_rad_s,
        spec.oil.viscosity_along_arc, (result.tilt_rad[:nd], result.tilt_rad[nd:]),
        (result.warm.cavitated[:nd], result.warm.cavitated[nd:]),
    )  # fmt: skip
    J = np.zeros((3, 6))
    for side, D in zip(spec.sides, parts, strict=True):
        dm_db = D[:, 2, 2]  # dM_piv/dbeta = dM_piv/dg_eta
        with np.errstate(divide="ignore", invalid="ignore"):
            dbeta = np.where((dm_db < 0)[:, None], -D[:, 2, :] / dm_db[:, None], 0.0)
        relaxed = D + D[:, :, 2:3] * dbeta[:, None, :]  # (n, 3 loads, 6 planes)
        base = np.stack(film.pad_planes(side, spec.clearance_m, np.zeros(6)))  # (6, n)
        unit = np.stack(film.pad_planes(side, spec.clearance_m, np.eye(6)))  # (6 planes, 6, n)
        dplanes = unit - base[:, None, :]  # d plane / d state, affine map
        dloads = np.einsum("nrc,ckn->rkn", relaxed, dplanes)  # (3 loads, 6 states, n)
        J += np.array(film.collar_loads(side, dloads[0], dloads[1], dloads[2]))
    return J, solves


@dataclass(frozen=True)
class BatchResult:
    """Forces at many states. Arrays have shape (N,); forces are NaN where not computable."""

    states: np.ndarray  # (N, 6)
    fy_n: np.ndarray
    mx_nm: np.ndarray
    mz_nm: np.ndarray
    failed: np.ndarray  # bool
    min_film_m: np.ndarray
    converged: np.ndarray  # bool: every pad converged
    reynolds_solves: int

    @property
    def forces(self) -> np.ndarray:
        """(N, 3): ``(F_y, M_x, M_z)``."""
        return np.stack([self.fy_n, self.mx_nm, self.mz_nm], axis=1)


@single_threaded
def _batch_chunk(spec, states, omega):
    N = states.shape[0]
    tot = np.zeros((3, N))
    conv = np.ones(N, bool)
    hmin = np.full(N, np.inf)
    piv_ok = np.ones(N, bool)
    solves = 0
    for side, (sol, _, shape) in zip(spec.sides, _solve_sides(spec, states, omega), strict=True):
        tot += np.array(_side_loads(side, sol, shape))
        conv &= sol.converged.reshape(shape).all(axis=1)
        hmin = np.minimum(hmin, sol.min_film_m.reshape(shape).min(axis=1))
        piv_ok &= (sol.pivot_film_m.reshape(shape) > 0).all(axis=1)
        solves += sol.solves
    bad = ~(conv & piv_ok)
    tot[:, bad] = np.nan
    failed = bad | (hmin <= spec.failure_film_m)
    return tot, failed, hmin, conv & piv_ok, solves


def _worker(args):
    spec, states, omega, mode = args
    if _jit.mode() != mode:  # the caller's kernel path (a pool outlives a set_mode)
        _jit.set_mode(mode)
    return _batch_chunk(spec, states, omega)


_POOLS: dict[int, ProcessPoolExecutor] = {}  # persistent worker pools of evaluate_many
_POOLS_LOCK = threading.Lock()


def _pool(workers: int, renew: bool = False) -> ProcessPoolExecutor:
    """The process pool of ``workers`` workers, started at first use and kept for later
    calls (issue 10: starting one per call cost ~65 ms at load 8, a third of a 200-state
    batch on 2 cores); ``renew`` replaces a broken one."""
    with _POOLS_LOCK:
        ex = _POOLS.get(workers)
        if renew and ex is not None:
            ex.shutdown(wait=False, cancel_futures=True)
            ex = None
        if ex is None:
            ex = _POOLS[workers] = ProcessPoolExecutor(max_workers=workers)
        return ex


@atexit.register
def _shutdown_pools() -> None:
    with _POOLS_LOCK:
        for ex in _POOLS.values():
            ex.shutdown(wait=False, cancel_futures=True)
        _POOLS.clear()


def evaluate_many(
    spec: ThrustBearingSpec,
    states,
    speed_rad_s: float,
    *,
    workers: int = 1,
    chunk: int = CHUNK_STATES,
) -> BatchResult:
    """Forces at many states ``(N, 6)`` (omitted trailing rates are zero).

    States are assembled ``chunk`` at a time as one vectorized batch per side; with
    ``workers > 1`` chunks are spread over processes (each single-threaded BLAS) of a pool
    that is started at the first such call and kept for the next ones."""
    q = np.atleast_2d(np.asarray(states, dtype=float))
    if q.shape[1] < 6:
        q = np.hstack([q, np.zeros((q.shape[0], 6 - q.shape[1]))])
    N = q.shape[0]
    pieces = [q[i : i + chunk] for i in range(0, N, chunk)]
    if workers > 1 and len(pieces) > 1:
        args = [(spec, s, speed_rad_s, _jit.mode()) for s in pieces]
        try:
            outs = list(_pool(workers).map(_worker, args))
        except BrokenProcessPool:  # a worker died (killed, out of memory): once more
            outs = list(_pool(workers, renew=True).map(_worker, args))
    else:
        outs = [_batch_chunk(spec, s, speed_rad_s) for s in pieces]
    tot = np.concatenate([o[0] for o in outs], axis=1) if outs else np.zeros((3, 0))
    cat = lambda k: np.concatenate([o[k] for o in outs]) if outs else np.zeros(0)  # noqa: E731
    return BatchResult(
        states=q,
        fy_n=tot[0],
        mx_nm=tot[1],
        mz_nm=tot[2],
        failed=cat(1).astype(bool),
        min_film_m=cat(2),
        converged=cat(3).astype(bool),
        reynolds_solves=int(sum(o[4] for o in outs)),
    )


@dataclass(frozen=True)
class PadMoments:
    """Pad-dynamics loads at given pad tilts and tilt rates (direct then reverse pads)."""

    pivot_moment_nm: np.ndarray  # (n_pads,) M_piv = integral p eta dA; J_P betaddot = M_piv
    load_n: np.ndarray  # (n_pads,)
    fy_n: float
    mx_nm: float
    mz_nm: float
    min_film_m: float
    failed: bool
    status: Status
    reynolds_solves: int


@single_threaded
def pad_moments(spec: ThrustBearingSpec, state, beta, betadot, speed_rad_s: float) -> PadMoments:
    """Pad-dynamics entry point: films at *given* tilts ``beta`` and rates ``betadot``.

    ``beta``, ``betadot``: (n_pads_total,) rad and rad/s, direct then reverse. Returns the
    pressure moment of each pad about its pivot line (the generalized force on beta) and
    the collar loads; no tilt equilibrium is sought."""
    q = _as_state(state)
    beta = np.asarray(beta, float).ravel()
    betadot = np.asarray(betadot, float).ravel()
    nd = spec.direct.n_pads
    planes, _ = _planes(spec, q[None, :])
    sols = pad.solve_pad_sets(
        [side_grid(spec, side) for side in spec.sides], planes, speed_rad_s,
        spec.oil.viscosity_along_arc, betas=(beta[:nd], beta[nd:]),
        betadots=(betadot[:nd], betadot[nd:]), equilibrate=False,
    )  # fmt: skip
    tot = np.zeros(3)
    mom, load, hmin, conv, piv, solves = [], [], [], [], [], 0
    for side, sol in zip(spec.sides, sols, strict=True):
        tot += np.array(_side_loads(side, sol, (1, side.n_pads)))[:, 0]
        mom.append(sol.s_eta)
        load.append(sol.load_n)
        hmin.append(sol.min_film_m)
        conv.append(sol.converged)
        piv.append(sol.pivot_film_m)
        solves += sol.solves
    conv = np.concatenate(conv)
    hmin = np.concatenate(hmin)
    status, _, valid = _status(spec, conv, hmin, np.concatenate(piv))
    if not valid:
        tot[:] = np.nan
    return PadMoments(
        pivot_moment_nm=np.concatenate(mom),
        load_n=np.concatenate(load),
        fy_n=float(tot[0]),
        mx_nm=float(tot[1]),
        mz_nm=float(tot[2]),
        min_film_m=float(hmin.min()),
        failed=status is not Status.OK,
        status=status,
        reynolds_solves=solves,
    )
