"""``simulate``: nonlinear time integration of the machine on a thrust-force model (SPEC §8).

One entry point, one result: :func:`simulate` builds the operator (full or Craig–Bampton),
finds the coupled static equilibrium with the same force model, assembles the
:class:`~solver.transient.problem.TransientProblem`, integrates it with a method from
:data:`~solver.transient.integrators.METHODS` and returns a :class:`SimulationResult`: the
record (a :class:`solver.signals.TimeHistory` in the ``ssv-time-history`` format), status,
message and work counters. A stop (state outside the force model's domain, film failure,
Ctrl-C) keeps the record up to the stop.
"""

from __future__ import annotations

import inspect
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from solver._blas import single_threaded
from solver.coupled import CoupledEquilibrium, Machine, coupled_equilibrium
from solver.fe.assembly import RotorOperator, gravity_vector, linear_system
from solver.fe.dofs import DofMap
from solver.forces.base import ForceModel, fd_jacobian, fd_steps
from solver.signals.records import TimeHistory
from solver.status import Outcome, Status
from solver.transient.excitations import (
    Excitation,
    LoadRamp,
    channel_name,
    unbalance_station,
)
from solver.transient.integrators import (
    METHODS,
    ButcherTableau,
    Cancel,
    Solution,
    StopIntegration,
    cancel_check,
    exponential_setup,
    solve_exponential,
    solve_rk,
)
from solver.transient.problem import FilmForces, TransientProblem, rhs_function, transient_problem

MAX_STEP_S = 1e-4  # SPEC §8 reference settings
OUTPUT_HZ = 2000.0  # SPEC §8: output at 2000 Hz
RTOL = 1e-6
ATOL_M = 1e-10  # m (or rad): absolute error per step of a physical displacement
ATOL_OMEGA = 2 * math.pi * 100.0  # rad/s: velocity tolerance = ATOL_M · this
DEFAULT_METHOD = "etd4i"  # one force evaluation per step, exact linear part, implicit film
# Steps between film Jacobians in the linearly implicit methods (a lagged Jacobian keeps the
# stability, W-method style; an exact one only sharpens the Newton step):
JACOBIAN_EVERY_ANALYTIC = 2  # models with an analytic Jacobian (one call returns both)
JACOBIAN_EVERY = 10  # finite-difference Jacobians (Reynolds: 12 extra evaluations each)
FORCE_UNITS = {"fy_thrust": "N", "mx_thrust": "N*m", "mz_thrust": "N*m"}


@dataclass(frozen=True)
class SimulationResult:
    """A time integration: ``record`` (None only if it stopped before its second sample),
    ``outcome`` (status, message, counters), the initial ``equilibrium``, the ``problem``,
    the time ``t_final_s`` reached and the deviation state there ``x_final`` (2n,).

    ``coordinates`` (n_samples, n): the operator's coordinates q at the record's samples,
    absolute (the static ``problem.q0`` plus the deviation) — physical DOFs for ``full``,
    reduced (interface DOFs and modal amplitudes) for Craig–Bampton. The record keeps only
    the collar and station channels; :meth:`physical` expands these to every physical DOF
    (``operator.expand``: the exact deflected shape the integrator computed, which the
    record's channels are rows of). Not a record channel: the ``ssv-time-history`` format
    holds named physical channels, not operator coordinates. Size n × n_samples floats
    (full model, 169 DOF at 2000 Hz for 5.5 s: ~15 MB). None without a record."""

    record: TimeHistory | None
    outcome: Outcome
    equilibrium: CoupledEquilibrium | None
    problem: TransientProblem = field(repr=False)
    t_final_s: float = 0.0
    x_final: np.ndarray | None = field(default=None, repr=False)
    coordinates: np.ndarray | None = field(default=None, repr=False)

    def physical(self) -> np.ndarray | None:
        """Every physical DOF at the record's samples (n_samples, n_physical), absolute:
        ``operator.expand(coordinates)`` (None without coordinates)."""
        if self.coordinates is None:
            return None
        return np.asarray(self.problem.operator.expand(self.coordinates))

    @property
    def status(self) -> Status:
        return self.outcome.status

    @property
    def message(self) -> str:
        return self.outcome.message

    @property
    def counters(self):
        return self.outcome.counters

    @property
    def ok(self) -> bool:
        return self.outcome.ok


def force_model_options(name: str, *, damping: bool = True) -> dict:
    """Options for :func:`solver.forces.make_force_model` that switch off the thrust damping
    (``damping=False``); a model without that option is refused."""
    if damping:
        return {}
    import importlib

    from solver.forces import FORCE_MODELS

    has = False
    if name in FORCE_MODELS and name not in ("reynolds", "linear"):
        try:
            module = importlib.import_module(f"solver.forces.{name}")
            has = "damping" in inspect.signature(module.load).parameters
        except ImportError:
            has = False
    if not has:
        raise ValueError(f"force model {name!r} cannot switch off the thrust damping "
                         f"(only a model with a damping option, e.g. 'interpolator')")  # fmt: skip
    return {"damping": False}


def reduced_operator(machine: Machine, reduction: str | RotorOperator, speed_rad_s: float):
    """The operator of a run: ``full``, ``cb`` (40 modes) or ``cb:N``, or an operator."""
    if isinstance(reduction, RotorOperator):
        return reduction
    op = linear_system(machine.rotor, speed_rad_s)
    text = str(reduction).strip().lower()
    if text == "full":
        return op
    if text == "cb" or text.startswith("cb:"):
        from solver.reduction import DEFAULT_MODES, craig_bampton, default_masters

        n = DEFAULT_MODES if text == "cb" else int(text[3:])
        return craig_bampton(op, default_masters(machine), n)
    raise ValueError(f"unknown reduction {reduction!r}; expected full, cb or cb:N (e.g. cb:40)")


def static_loads(machine: Machine, eq: CoupledEquilibrium) -> np.ndarray:
    """Physical static loads (n_phys,): gravity, the journals' static reactions at their
    (u, w) and the static axial load on the axial DOF (module :mod:`.problem`)."""
    rotor = machine.rotor
    f = gravity_vector(rotor)
    for b, (fx, fz) in zip(rotor.bearings, eq.reactions_n, strict=True):
        f[4 * b.node] += fx
        f[4 * b.node + 1] += fz
    f[machine.axial_dof] += eq.load_n
    return f


def film_jacobian(fm: ForceModel, s0: np.ndarray, speed_rad_s: float, radius_m: float):
    """∂F/∂state (3, 6) at s0: the model's own Jacobian, else central differences."""
    fb = fm.evaluate(s0, speed_rad_s, jacobian=True)
    if fb.jacobian is not None and fb.ok[0]:
        return np.asarray(fb.jacobian[0], float), 1
    J, codes, n = fd_jacobian(fm, s0, speed_rad_s, fd_steps(radius_m))
    if codes[0] != 0:
        raise StopIntegration(Status(fm.evaluate(s0, speed_rad_s).status[0]),
                              "the film Jacobian at the initial state could not be computed",
                              s0)  # fmt: skip
    return J[0], n


def output_stations(machine: Machine) -> list[tuple[str, int]]:
    """(channel fragment, node) of every journal bearing and unbalance station."""
    rotor = machine.rotor
    out: list[tuple[str, int]] = []
    for b in rotor.bearings:
        out.append((channel_name(b.name), b.node))
    for u in rotor.unbalances:
        st = unbalance_station(rotor, u.node, u.name)
        if all(n != u.node for _, n in out) and all(s != st for s, _ in out):
            out.append((st, u.node))
    return out


def _collar_radius(fm) -> float:
    """The collar radius for finite-difference steps: the model's bearing or domain."""
    spec = getattr(fm, "spec", None)
    if spec is not None:
        return float(spec.collar_outer_radius_m)
    dom = getattr(fm, "domain", None)
    return float(dom.collar_radius_m) if dom is not None else 0.2


def _split(sol: Solution, nc: int) -> tuple[Solution, np.ndarray]:
    """Separate the leading ``nc`` observed rows (the collar's deviation state)."""
    from dataclasses import replace

    return replace(sol, y=sol.y[:, nc:]), sol.y[:, :nc]


def _atol(op: RotorOperator, atol_m: float) -> np.ndarray:
    """Per-coordinate absolute tolerance: ``atol_m`` of physical displacement per
    coordinate (scaled by the largest entry of its basis column), ×ω_ref for velocities."""
    n = op.n_dof
    scale = np.ones(n) if op.basis is None else np.abs(op.basis).max(axis=0)
    a = atol_m / np.maximum(scale, 1e-300)
    return np.concatenate([a, a * ATOL_OMEGA])


def _state_text(s: np.ndarray | None) -> str:
    if s is None or len(s) < 6:
        return ""
    return (f" (collar y = {s[0] * 1e6:.2f} µm, θ = {s[1]:.3e} rad, ψ = {s[2]:.3e} rad, "
            f"ẏ = {s[3]:.4f} m/s, θ̇ = {s[4]:.4f} rad/s, ψ̇ = {s[5]:.4f} rad/s)")  # fmt: skip


def machine_problem(
    machine: Machine,
    load_n: float,
    *,
    force_model: ForceModel,
    reduction: str | RotorOperator = "cb:40",
    excitations: Sequence[Excitation] = (),
    duration_s: float = 1.0,
    speed_rad_s: float | None = None,
    static_correction: bool = True,
) -> tuple[TransientProblem, CoupledEquilibrium]:
    """The :class:`TransientProblem` of the machine at a static load, and its equilibrium.

    The coupled static equilibrium under gravity and ``load_n`` with ``force_model``
    (:func:`solver.coupled.coupled_equilibrium`) gives the physical static line; a reduced
    operator starts from its pseudo-inverse coordinates
    (:func:`solver.reduction.initial_coordinates`). Static loads: gravity, the journals'
    static reactions, ``load_n`` on the axial DOF (:func:`static_loads`)."""
    rotor = machine.rotor
    speed = rotor.speed_rad_s if speed_rad_s is None else float(speed_rad_s)
    op = reduced_operator(machine, reduction, speed)
    eq = coupled_equilibrium(machine, load_n, speed_rad_s=speed, force_model=force_model)
    if op.reduced:
        from solver.reduction import initial_coordinates

        q0 = initial_coordinates(op, eq.q)
    else:
        q0 = eq.q.copy()
    dofs = op.dofs if op.dofs is not None else DofMap.of(rotor)
    loads = [ld for exc in excitations for ld in exc.loads(rotor, dofs, speed, duration_s)]
    problem = transient_problem(
        op, q0=q0, f_static=static_loads(machine, eq), force_model=force_model,
        collar_dofs=machine.thrust_dofs, loads=loads, speed_rad_s=speed,
        static_correction=static_correction,
    )  # fmt: skip
    return problem, eq


@dataclass(frozen=True)
class Run:
    """What :func:`integrate` returns: the kernel's :class:`Solution` (``y`` the samples of
    ``observe @ x``), the number ``keep`` of leading samples whose film forces are known,
    the collar states there ``collar`` (keep, 6) (absolute: s0 + deviation), the film
    ``forces`` (keep, 3) and
    ``min_film`` (keep,) (None when the model does not know it), the :class:`FilmForces`
    counters, evaluations outside the steps, the fixed step (None: adaptive)."""

    solution: Solution
    keep: int
    collar: np.ndarray | None
    forces: np.ndarray | None
    min_film: np.ndarray | None
    film: FilmForces | None
    extra_evaluations: int
    step_s: float | None


def integrate(
    problem: TransientProblem,
    duration_s: float,
    *,
    method: str = DEFAULT_METHOD,
    max_step_s: float = MAX_STEP_S,
    rtol: float = RTOL,
    atol: float | np.ndarray = ATOL_M,
    output_hz: float = OUTPUT_HZ,
    observe: np.ndarray | None = None,
    x0: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
    cancel: Cancel | None = None,
) -> Run:
    """Integrate a :class:`TransientProblem` from the deviation state ``x0`` (2n,; default
    0: at rest) for ``duration_s``, samples of ``observe @ x`` at ``output_hz``.

    ``rk45``: adaptive (``max_step_s``, ``rtol``, ``atol`` per state or scalar), the film
    forces at the samples from one batch call afterwards. Exponential methods: the fixed
    step ``h = 1/(output_hz · ceil(1/(output_hz · max_step_s)))``, the film Jacobian at s0
    (the model's own, else central differences) for the split, forces recorded per step
    (implicit methods: the film Jacobian every :data:`JACOBIAN_EVERY_ANALYTIC` steps for
    models with an analytic one, else every :data:`JACOBIAN_EVERY` steps). ``cancel``: an
    object with ``is_set()`` (``threading.Event``) or a zero-argument callable returning
    bool, checked every step; when set the run ends with :attr:`Status.INTERRUPTED` and the
    samples up to that time, as Ctrl-C."""
    cancel_check(cancel)  # refuse a wrong type before any work
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    scheme = METHODS[method]
    n2 = problem.A0.shape[0]
    x0 = np.zeros(n2) if x0 is None else np.asarray(x0, float)
    film = FilmForces(problem) if problem.has_film else None
    dt_out = 1.0 / output_hz
    user = np.eye(n2) if observe is None else np.asarray(observe, float)
    nc = problem.Cc.shape[0]
    O = np.vstack([problem.Cc, user])  # the collar state is always observed (forces)
    extra = 0
    forces = min_film = None
    if isinstance(scheme, ButcherTableau):
        n_out = int(math.floor(duration_s * output_hz + 1e-9)) + 1
        t_eval = np.arange(n_out) * dt_out
        sol = solve_rk(
            rhs_function(problem, film), x0, t_eval, tableau=scheme, rtol=rtol, atol=atol,
            max_step=max_step_s, first_step=min(max_step_s, dt_out), observe=O,
            progress=progress, cancel=cancel,
        )  # fmt: skip
        sol, c = _split(sol, nc)
        keep = sol.t.size
        collar = problem.s0[None, :] + c if film is not None else None
        if keep and film is not None:
            fm = problem.force_model
            clock = time.perf_counter()
            fb = fm.evaluate(collar, problem.speed_rad_s)
            batch_s = time.perf_counter() - clock
            film.wall_s += batch_s
            sol.work.wall_s += batch_s
            sol.work.cpu_s += batch_s
            extra = len(fb)
            bad = np.flatnonzero(~fb.ok)
            if bad.size:  # a sample between accepted steps left the domain: stop there
                from dataclasses import replace

                keep = int(bad[0])
                sol = replace(sol, status=fb.status[keep], message=fb.messages[keep],
                              stop_state=collar[keep], t_final=float(sol.t[keep]))  # fmt: skip
            forces = fb.forces[:keep]
            min_film = None if fb.min_film_m is None else fb.min_film_m[:keep]
            collar = collar[:keep]
        return Run(sol, keep, collar, forces, min_film, film, extra, None)
    stride = max(1, math.ceil(dt_out / max_step_s * (1 - 1e-12)))
    h = dt_out / stride
    n_steps = int(math.floor(duration_s / h + 1e-9))
    const = bool(np.any(problem.d))
    Bs = np.hstack([problem.Bs, problem.d[:, None]]) if const else problem.Bs
    jac_every = 0
    if film is not None:
        fm = problem.force_model
        J = problem.J
        radius = _collar_radius(fm)
        if J is None:
            J, extra = film_jacobian(fm, problem.s0, problem.speed_rad_s, radius)
        A = problem.A0 + problem.Bf @ J @ problem.Cc
        s0, F0 = problem.s0, problem.F0
        steps_fd = fd_steps(radius)
        if METHODS[method].implicit:
            analytic = getattr(fm, "analytic_jacobian", False)
            jac_every = JACOBIAN_EVERY_ANALYTIC if analytic else JACOBIAN_EVERY

        def nonlinear(c, jacobian):
            state = s0 + c
            fb = film(state, jacobian=jacobian)
            mf = fb.min_film_m
            D = None
            if jacobian:
                Jm = fb.jacobian[0] if fb.jacobian is not None else film.fd(state, steps_fd)
                D = Jm - J
            return fb.forces[0] - F0 - J @ c, D, (np.nan if mf is None else mf[0])

        n_info = 1
    else:
        A = problem.A0

        def nonlinear(c, jacobian):
            return np.zeros(0), None, np.zeros(0)

        n_info = 0

    def signals(t):
        s = problem.signals(t)
        return np.vstack([s, np.ones((1, t.size))]) if const else s

    setup = exponential_setup(A, problem.Bf, Bs, h, scheme)
    sol = solve_exponential(
        setup, nonlinear, signals, x0, n_steps, Cn=problem.Cc, stride=stride,
        observe=O, n_info=n_info, jacobian_every=jac_every, progress=progress,
        cancel=cancel,
    )  # fmt: skip
    sol, c = _split(sol, nc)
    keep = sol.t.size
    collar = None
    if film is not None and keep:
        collar = problem.s0[None, :] + c
        forces = F0[None, :] + c @ J.T + sol.extra[:, :3]
        mf = sol.extra[:, 3]
        min_film = mf if np.all(np.isfinite(mf)) else None
    return Run(sol, keep, collar, forces, min_film, film, extra, h)


@single_threaded
def simulate(
    machine: Machine,
    load_n: float,
    duration_s: float,
    *,
    force_model: ForceModel,
    reduction: str | RotorOperator = "cb:40",
    excitations: Sequence[Excitation] = (),
    method: str = "auto",
    max_step_s: float = MAX_STEP_S,
    rtol: float = RTOL,
    atol_m: float = ATOL_M,
    output_hz: float = OUTPUT_HZ,
    speed_rad_s: float | None = None,
    static_correction: bool = True,
    progress: Callable[[float], None] | None = None,
    cancel: Cancel | None = None,
    metadata: dict | None = None,
) -> SimulationResult:
    """Integrate the machine at a static axial load ``load_n`` (N) for ``duration_s`` (s).

    ``force_model`` gives the film forces (and the initial equilibrium); ``reduction``
    ``full``, ``cb:N`` or an operator; ``excitations`` (:mod:`.excitations`) combinable;
    ``method`` ``auto`` (:data:`DEFAULT_METHOD`), ``rk45`` (adaptive Dormand–Prince,
    ``max_step_s``, ``rtol``, ``atol_m``), ``etd1``/``etd2``/``etd4`` (exponential Adams,
    fixed step ``≤ max_step_s`` dividing the output interval). Output resampled at
    ``output_hz``. ``progress(t_s)`` is called as simulated time advances; ``metadata``
    extra JSON keys for the record (e.g. ``{"thrust_damping": False}``).

    ``cancel`` stops a run from another thread (the explorer's Cancel button): an object with
    ``is_set()`` such as :class:`threading.Event`, or a zero-argument callable returning
    True to stop. It is checked before every integrator step (the first one included); once
    set the run ends with :attr:`Status.INTERRUPTED`, message
    ``cancelled at t = … s``, and the record up to that time — exactly as Ctrl-C does.
    """
    cancelled = cancel_check(cancel)
    clock = time.perf_counter()
    rotor = machine.rotor
    speed = rotor.speed_rad_s if speed_rad_s is None else float(speed_rad_s)
    name = DEFAULT_METHOD if method == "auto" else method
    if name not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected auto, {', '.join(METHODS)}")
    if not (duration_s > 0 and output_hz > 0 and max_step_s > 0):
        raise ValueError("duration_s, output_hz and max_step_s must be positive")
    for exc in excitations:
        if isinstance(exc, LoadRamp) and exc.from_n != load_n:
            raise ValueError(f"the load ramp starts at {exc.from_n / 1e3:g} kN but the run's "
                             f"static load is {load_n / 1e3:g} kN")  # fmt: skip
    problem, eq = machine_problem(
        machine, load_n, force_model=force_model, reduction=reduction,
        excitations=excitations, duration_s=duration_s, speed_rad_s=speed,
        static_correction=static_correction,
    )  # fmt: skip
    op = problem.operator
    q0 = problem.q0
    dofs = op.dofs if op.dofs is not None else DofMap.of(rotor)
    stations = output_stations(machine)
    st_idx = [i for _, node in stations for i in dofs.lateral(node)]
    R_st = op.rows(st_idx)
    n_st, n = R_st.shape
    # observed: the stations' (u, w), then every coordinate (SimulationResult.coordinates)
    O = np.hstack([np.vstack([R_st, np.eye(n)]), np.zeros((n_st + n, n))])
    offset = R_st @ q0
    setup_s = time.perf_counter() - clock
    run = integrate(
        problem, duration_s, method=name, max_step_s=max_step_s, rtol=rtol,
        atol=_atol(op, atol_m), output_hz=output_hz, observe=O, progress=progress,
        cancel=cancelled,
    )  # fmt: skip
    sol, keep, forces, min_film, film = run.solution, run.keep, run.forces, run.min_film, run.film
    extra_evals = run.extra_evaluations
    step_s = run.step_s
    t = sol.t[:keep]
    y = np.hstack([run.collar[:keep, :3], sol.y[:keep, :n_st] + offset[None, :]])
    coords = q0[None, :] + sol.y[:keep, n_st:]
    status, message = sol.status, sol.message
    if status is not Status.OK and status is not Status.INTERRUPTED:
        message = (f"stopped at t = {sol.t_final:.6g} s: {force_model.name}: {message}"
                   f"{_state_text(sol.stop_state)}")  # fmt: skip
    elif status is Status.OK:
        message = f"simulated {sol.t_final:.6g} s"
    record = None
    if keep >= 2:
        record = _record(
            machine, problem, eq, stations, t, y, forces, min_film, excitations, speed, name,
            step_s, max_step_s, rtol, status, message, metadata,
        )  # fmt: skip
    elif status is Status.OK:
        status, message = Status.NOT_CONVERGED, "fewer than two output samples"
    counters = {
        "steps": sol.work.steps,
        "rejected_steps": sol.work.rejected_steps,
        "force_evaluations": film.evaluations,
        "extra_force_evaluations": extra_evals + eq.evaluations,
        "reynolds_solves": film.reynolds_solves,
        "simulated_s": float(sol.t_final),
        "wall_s": sol.work.wall_s,
        "cpu_s": sol.work.cpu_s,
        "force_wall_s": film.wall_s,
        "other_wall_s": max(sol.work.wall_s - film.wall_s, 0.0),
        "setup_wall_s": setup_s,
        "static_residual": problem.static_residual,
    }
    return SimulationResult(record, Outcome(status, message, counters), eq, problem,
                            float(sol.t_final), sol.x_final,
                            coords if record is not None else None)  # fmt: skip


def _record(
    machine, problem, eq, stations, t, y, forces, min_film, excitations, speed, method,
    step_s, max_step_s, rtol, status, message, extra=None,
) -> TimeHistory:  # fmt: skip
    channels: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    for j, (nm, unit) in enumerate(
        (("y_collar", "m"), ("theta_collar", "rad"), ("psi_collar", "rad"))
    ):
        channels[nm], units[nm] = y[:, j], unit
    for k, (st, _) in enumerate(stations):
        for c, comp in enumerate(("u", "w")):
            channels[f"{comp}_{st}"] = y[:, 3 + 2 * k + c]
            units[f"{comp}_{st}"] = "m"
    for j, nm in enumerate(FORCE_UNITS):
        channels[nm], units[nm] = forces[:, j], FORCE_UNITS[nm]
    if min_film is not None and np.all(np.isfinite(min_film)):
        channels["min_film"], units["min_film"] = min_film, "m"
    for ld in problem.loads:
        channels[ld.name] = np.broadcast_to(ld.signal(t) + ld.offset, t.shape)
        units[ld.name] = ld.unit
    exc_hz: dict[str, float] = {}
    for exc in excitations:
        for k, v in exc.excitation_hz(speed).items():
            key, i = k, 2
            while key in exc_hz and exc_hz[key] != v:
                key, i = f"{k}_{i}", i + 1
            exc_hz[key] = v
    op = problem.operator
    meta = {
        "source": "ssv simulate",
        "description": "nonlinear time integration (solver.transient.simulate)",
        "model": machine.rotor.name,
        "static_load_n": float(eq.load_n),
        "speed_hz": speed / (2 * math.pi),
        "force_model": problem.force_model.name,
        "reduction": op.name,
        "method": method,
        "max_step_s": float(max_step_s),
        "excitations": [exc.describe() for exc in excitations],
        "equilibrium": {"y_m": eq.y_m, "theta_rad": eq.theta_rad, "psi_rad": eq.psi_rad},
        "static_residual": problem.static_residual,
        "status": str(status),
        "message": message,
    }
    if step_s is not None:
        meta["step_s"] = float(step_s)
    else:
        meta["rtol"] = float(rtol)
    if exc_hz:
        meta["excitation_hz"] = exc_hz
    if "min_film" not in channels:
        meta["min_film"] = f"not known by the force model {problem.force_model.name!r}"
    meta.update(extra or {})
    return TimeHistory.from_channels(t, channels, units, meta)


__all__ = [
    "Run",
    "SimulationResult",
    "integrate",
    "machine_problem",
    "force_model_options",
    "reduced_operator",
    "simulate",
]
