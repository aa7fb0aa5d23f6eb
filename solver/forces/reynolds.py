"""``reynolds``: the Reynolds-equation bearing itself behind the force protocol (the ground
truth; SPEC §3). Single states warm-start the pad tilts from the previous call (a cache
that changes iteration counts, not answers); batches go through
:func:`solver.thrust.evaluate_many`."""

from __future__ import annotations

import numpy as np

from solver.collar import as_states
from solver.forces.base import FILM, NOT_CONVERGED, OK, OUTSIDE, ForceBatch, fd_jacobian, fd_steps
from solver.status import Status
from solver.thrust import ThrustBearingSpec, evaluate, evaluate_many

_CODE_OF = {Status.OK: OK, Status.FILM_FAILURE: FILM, Status.NOT_CONVERGED: NOT_CONVERGED,
            Status.OUTSIDE_DOMAIN: OUTSIDE}  # fmt: skip


WARM_BATCH = 16  # batches up to this size warm-start from the cached tilts, one by one


class ReynoldsForceModel:
    """The direct solver as a :class:`solver.forces.ForceModel` (every speed, every state
    inside the clearance; its statuses are the film's own)."""

    name = "reynolds"

    def __init__(self, spec: ThrustBearingSpec, *, workers: int = 1, beta0=None):
        self.spec = spec
        self.workers = int(workers)
        # warm start of the pad tilts (single states); ``beta0``: the first start
        self._beta: np.ndarray | None = None if beta0 is None else np.asarray(beta0, float)
        self.last_result = None  # BearingResult of the latest single-state evaluation
        self.reynolds_solves = 0  # pad factorizations of every call so far

    def bearing_result(self, state, speed_rad_s: float, *, fields: bool = False):
        """The full :class:`solver.thrust.BearingResult` (pads, fields) at one state, from the
        warm-started tilts (kept from every state whose forces are valid)."""
        r = evaluate(self.spec, state, speed_rad_s, beta0=self._beta, fields=fields)
        self.last_result = r
        self.reynolds_solves += r.reynolds_solves
        if np.isfinite(r.fy_n):
            self._beta = r.tilt_rad
        return r

    def evaluate(self, states, speed_rad_s: float, *, jacobian: bool = False) -> ForceBatch:
        q = as_states(states)
        if q.shape[0] == 1:
            r = self.bearing_result(q[0], speed_rad_s)
            fb = ForceBatch(
                forces=r.forces[None, :],
                codes=np.array([_CODE_OF[r.status]], np.int8),
                messages=(r.message,),
                counters={"evaluations": 1, "reynolds_solves": r.reynolds_solves},
                min_film_m=np.array([r.min_film_m]),
            )
        elif q.shape[0] <= WARM_BATCH and self._beta is not None:
            # small batches (finite-difference stencils) start every state from the cached
            # tilts, as a linearization about one state should
            rs = [evaluate(self.spec, s, speed_rad_s, beta0=self._beta) for s in q]
            self.reynolds_solves += sum(r.reynolds_solves for r in rs)
            fb = ForceBatch(
                forces=np.array([r.forces for r in rs]),
                codes=np.array([_CODE_OF[r.status] for r in rs], np.int8),
                messages=tuple(r.message for r in rs),
                counters={"evaluations": len(rs),
                          "reynolds_solves": sum(r.reynolds_solves for r in rs)},
                min_film_m=np.array([r.min_film_m for r in rs]),
            )  # fmt: skip
        else:
            b = evaluate_many(self.spec, q, speed_rad_s, workers=self.workers)
            self.reynolds_solves += b.reynolds_solves
            codes = np.full(q.shape[0], OK, np.int8)
            codes[b.failed] = FILM
            codes[~b.converged] = NOT_CONVERGED
            msgs = tuple(
                "" if c == OK else (
                    f"minimum film {h * 1e6:.2f} µm <= {self.spec.failure_film_m * 1e6:.1f} µm"
                    if c == FILM else "no pad tilt equilibrium (or the collar reaches a pivot)")
                for c, h in zip(codes, b.min_film_m, strict=True)
            )  # fmt: skip
            fb = ForceBatch(
                b.forces, codes, msgs,
                {"evaluations": q.shape[0], "reynolds_solves": b.reynolds_solves},
                min_film_m=b.min_film_m,
            )  # fmt: skip
        if jacobian:
            steps = fd_steps(self.spec.collar_outer_radius_m)
            J, jc, n = fd_jacobian(self, q, speed_rad_s, steps)
            counters = dict(fb.counters)
            counters["evaluations"] += n
            fb = ForceBatch(fb.forces, fb.codes, fb.messages, counters, J, fb.min_film_m)
        return fb
