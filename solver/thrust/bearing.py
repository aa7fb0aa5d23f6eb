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

Pads of one side share their grid, so a side (and, in :func:`evaluate_many`, a chunk of
states) is assembled as one vectorized batch; each pad is then one banded Cholesky.
"""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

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


def _solve_side(spec, side, states, omega, beta0, fields):
    planes = film.pad_planes(side, spec.clearance_m, states)  # each (N, n)
    N, n = planes[0].shape
    flat = tuple(a.reshape(-1) for a in planes)
    grid = side_grid(spec, side)
    b0 = None if beta0 is None else np.asarray(beta0, float).reshape(-1)
    sol = pad.solve_pads(grid, flat, omega, spec.oil.viscosity_along_arc, beta=b0, fields=fields)
    return sol, grid, (N, n)


def _side_loads(side, sol, shape):
    N, n = shape
    return film.collar_loads(
        side, sol.load_n.reshape(N, n), sol.s_xi.reshape(N, n), sol.s_eta.reshape(N, n)
    )


@single_threaded
def evaluate(
    spec: ThrustBearingSpec,
    state,
    speed_rad_s: float,
    *,
    fields: bool = False,
    beta0=None,
) -> BearingResult:
    """Forces, moments and pad results of the bearing at one collar state.

    Parameters
    ----------
    spec : the bearing.
    state : (6,) ``(y, theta, psi, ydot, thetadot, psidot)``, SI; omitted rates are 0.
    speed_rad_s : runner speed, rad/s.
    fields : keep the node pressure/film fields (for plots).
    beta0 : optional (n_pads_total,) start tilts (direct then reverse), e.g. from a
        previous state; default the aligned similarity tilt.
    """
    q = np.zeros(6)
    s = np.asarray(state, dtype=float).ravel()
    q[: s.size] = s
    sides = spec.sides
    nd = spec.direct.n_pads
    starts = (None, None) if beta0 is None else (beta0[:nd], beta0[nd:])
    sols, side_fields = [], []
    tot = np.zeros(3)
    for side, b0 in zip(sides, starts, strict=True):
        sol, grid, shape = _solve_side(spec, side, q[None, :], speed_rad_s, b0, fields)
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
    for side in spec.sides:
        sol, _, shape = _solve_side(spec, side, states, omega, None, False)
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
    spec, states, omega = args
    return _batch_chunk(spec, states, omega)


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
    ``workers > 1`` chunks are spread over processes (each single-threaded BLAS)."""
    q = np.atleast_2d(np.asarray(states, dtype=float))
    if q.shape[1] < 6:
        q = np.hstack([q, np.zeros((q.shape[0], 6 - q.shape[1]))])
    N = q.shape[0]
    pieces = [q[i : i + chunk] for i in range(0, N, chunk)]
    if workers > 1 and len(pieces) > 1:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            outs = list(ex.map(_worker, [(spec, s, speed_rad_s) for s in pieces]))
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
    q = np.zeros(6)
    s = np.asarray(state, dtype=float).ravel()
    q[: s.size] = s
    beta = np.asarray(beta, float).ravel()
    betadot = np.asarray(betadot, float).ravel()
    nd = spec.direct.n_pads
    parts = ((spec.direct, slice(0, nd)), (spec.reverse, slice(nd, None)))
    tot = np.zeros(3)
    mom, load, hmin, conv, piv, solves = [], [], [], [], [], 0
    for side, sl in parts:
        planes = film.pad_planes(side, spec.clearance_m, q[None, :])
        flat = tuple(a.reshape(-1) for a in planes)
        sol = pad.solve_pads(
            side_grid(spec, side), flat, speed_rad_s, spec.oil.viscosity_along_arc,
            beta=beta[sl], betadot=betadot[sl], equilibrate=False,
        )  # fmt: skip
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
