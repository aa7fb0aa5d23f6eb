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
kernel call (:func:`solver.thrust.pad.solve_pad_sets`): the sides have the same grid counts,
so their pads share the lanes of the lock-step band Cholesky.

Warm start (issue 10): every :class:`BearingResult` carries a :class:`WarmStart` (tilts,
cavitated sets and the first-order tilt predictor at its state); passing it to the next
:func:`evaluate` of a trajectory (``warm=``) starts each pad from the predicted tilt and the
previous cavitated set. The answer is the cold start's (the iterations converge to the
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

import numpy as np

from solver import _jit
from solver._blas import single_threaded
from solver.status import Outcome, Status
from solver.thrust import film, pad, reynolds
from solver.thrust.spec import PadSet, ThrustBearingSpec

STATE_NAMES = ("y", "theta", "psi", "ydot", "thetadot", "psidot")
CHUNK_STATES = 8  # states assembled together in evaluate_many (vectorization vs memory)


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
    sweep, paid only by calls that were themselves warm-started, i.e. on a trajectory)."""

    tilt_rad: np.ndarray
    cavitated: np.ndarray
    planes: np.ndarray
    tilt_gradient: np.ndarray

    def __post_init__(self) -> None:
        for name in ("tilt_rad", "cavitated", "planes", "tilt_gradient"):
            a = np.array(getattr(self, name), copy=True)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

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


def _solve_sides(
    spec, states, omega, *, betas=None, actives=None, fields=False, gradient=False, planes=None
):
    """Both sides at the states (N, 6) in one kernel call: [(PadSolution, grid, (N, n))]."""
    planes, shapes = _planes(spec, states) if planes is None else planes
    grids = [side_grid(spec, side) for side in spec.sides]
    sols = pad.solve_pad_sets(
        grids, planes, omega, spec.oil.viscosity_along_arc, betas=betas, actives=actives,
        fields=fields, tilt_gradient=gradient,
    )  # fmt: skip
    return list(zip(sols, grids, shapes, strict=True))


def _side_loads(side, sol, shape):
    N, n = shape
    return film.collar_loads(
        side, sol.load_n.reshape(N, n), sol.s_xi.reshape(N, n), sol.s_eta.reshape(N, n)
    )


def _stacked(planes) -> np.ndarray:
    """(n_pads, 6) plane coefficients, direct then reverse, from the per-side tuples."""
    return np.concatenate([np.stack(p, axis=1) for p in planes])


def _as_state(state) -> np.ndarray:
    q = np.zeros(6)
    s = np.asarray(state, dtype=float).ravel()
    q[: s.size] = s
    return q


def _starts(spec, planes, beta0, warm):
    """Per-side start tilts and cavitated sets from ``beta0`` or a :class:`WarmStart`."""
    nd = spec.direct.n_pads
    if warm is None:
        if beta0 is None:
            return None, None
        beta0 = np.asarray(beta0, float).ravel()
        return (beta0[:nd], beta0[nd:]), None
    if beta0 is not None:
        raise ValueError("give either beta0 or warm, not both")
    m, q_ = side_grid(spec, spec.direct).shape
    if warm.cavitated.shape != (spec.n_pads, m, q_):
        raise ValueError(
            f"warm start for {warm.cavitated.shape} pad grids, this bearing has "
            f"{(spec.n_pads, m, q_)}"
        )
    beta = warm.predicted_tilts(_stacked(planes))
    return (beta[:nd], beta[nd:]), (warm.cavitated[:nd], warm.cavitated[nd:])


@single_threaded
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
    """
    q = _as_state(state)
    sides = spec.sides
    planes = _planes(spec, q[None, :])
    betas, actives = _starts(spec, planes[0], beta0, warm)
    solved = _solve_sides(  # the tilt predictor costs a right-hand side: only on trajectories
        spec, q[None, :], speed_rad_s, betas=betas, actives=actives, fields=fields,
        gradient=warm is not None, planes=planes,
    )  # fmt: skip
    sols, side_fields = [], []
    tot = np.zeros(3)
    for side, (sol, grid, shape) in zip(sides, solved, strict=True):
        fy, mx, mz = _side_loads(side, sol, shape)
        tot += [fy[0], mx[0], mz[0]]
        sols.append(sol)
        if fields:
            side_fields.append(
                SideFields(
                    side=side.side,
                    r_m=grid.r,
                    theta_rad=grid.theta,
                    pivot_angles_rad=side.pivot_angles(),
                    pivot_fraction=side.pivot_fraction,
                    arc_rad=side.arc_rad,
                    pressure_pa=sol.pressure,
                    film_m=sol.film,
                    cavitated=sol.cavitated,
                )
            )
    cat = lambda name: np.concatenate([getattr(s_, name) for s_ in sols])  # noqa: E731
    conv = cat("converged")
    pad_min = cat("min_film_m")
    piv = cat("pivot_film_m")
    status, message, valid = _status(spec, conv, pad_min, piv)
    if not valid:
        tot[:] = np.nan
    warm_out = WarmStart(
        tilt_rad=cat("beta"),
        cavitated=cat("active"),
        planes=_stacked(planes[0]),
        tilt_gradient=cat("tilt_gradient") if warm is not None else np.zeros((spec.n_pads, 6)),
    )
    return BearingResult(
        state=q,
        speed_rad_s=float(speed_rad_s),
        fy_n=float(tot[0]),
        mx_nm=float(tot[1]),
        mz_nm=float(tot[2]),
        failed=status is not Status.OK,
        status=status,
        message=message,
        min_film_m=float(pad_min.min()),
        pad_side=tuple(sd.side for sd in sides for _ in range(sd.n_pads)),
        pad_index=np.concatenate([np.arange(sd.n_pads) for sd in sides]),
        tilt_rad=cat("beta"),
        load_n=cat("load_n"),
        pad_min_film_m=pad_min,
        pivot_film_m=piv,
        pivot_moment_nm=cat("s_eta"),
        pad_converged=conv,
        reynolds_solves=int(sum(s_.solves for s_ in sols)),
        newton_iterations=int(sum(int(s_.iterations.sum()) for s_ in sols)),
        fields=tuple(side_fields) if fields else None,
        warm=warm_out,
    )


def _status(spec, conv, pad_min, piv) -> tuple[Status, str, bool]:
    """(status, message, forces_valid). A thin film takes precedence over a pad that did
    not converge (near contact a pad may have no equilibrium above the film floor), but
    forces are only valid when every pad converged."""
    if not np.all(piv > 0):
        return Status.OUTSIDE_DOMAIN, "the collar reaches a pad's pivot line (no film)", False
    valid = bool(np.all(conv))
    hmin = float(pad_min.min())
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
