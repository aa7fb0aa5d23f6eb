"""Time integrators as data: an explicit Runge–Kutta pair and exponential Adams methods.

Two families, each a value (a tableau) plus one kernel that runs any member:

- :class:`ButcherTableau` + :func:`solve_rk`: adaptive explicit Runge–Kutta with an
  embedded error estimate and a continuous extension (dense output). :data:`DOPRI5` is the
  5(4) pair of Dormand & Prince, "A family of embedded Runge–Kutta formulae", J. Comput.
  Appl. Math. 6 (1980) 19–26, with the 4th-order continuous extension of Shampine, "Some
  practical Runge–Kutta formulas", Math. Comp. 46 (1986) 135–150 (the coefficients of
  ``scipy.integrate.RK45``). Local extrapolation: the 5th-order solution is propagated.
- :class:`ExponentialAdams` + :func:`solve_exponential`: for ``ẋ = A x + B_n N(x) +
  B_s s(t)`` with a stiff linear part A, fixed step h. The linear part is integrated
  exactly (``e^{hA}``); the nonlinear input N and the known input s are replaced on each
  step by their interpolation polynomials and integrated exactly against ``e^{(h−τ)A}``
  (variation of constants), which gives weights that are combinations of the φ-functions
  ``φ_k(z) = Σ_j z^j / (j + k)!``. N is interpolated through the current and past steps
  (explicit, one evaluation per step: the exponential Adams–Bashforth methods of Hochbruck
  & Ostermann, "Exponential multistep methods of Adams-type", BIT 51 (2011) 889–908; k = 2
  is ETD2 of Cox & Matthews, J. Comput. Phys. 176 (2002) 430–455); s is known in advance,
  so its nodes may lie ahead of the step (Adams–Moulton-like, centred). The φ-functions
  come from one matrix exponential of an augmented block matrix (Al-Mohy & Higham, SIAM J.
  Sci. Comput. 33 (2011) 488–511, Thm 2.1; Saad 1992).

Kernels are pure loops over arrays; stopping (a force model's domain, Ctrl-C) is reported in
the result's status, never raised, and the samples up to the stop are kept.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg as sla

from solver.status import Status

# ------------------------------------------------------------------ step-size control
SAFETY = 0.9  # Multiply the optimal step by this (Hairer, Nørsett & Wanner I, II.4).
MIN_FACTOR = 0.2  # Minimum allowed decrease of a step after a rejection.
MAX_FACTOR = 10.0  # Maximum allowed increase of a step.
STAGE_FAILURE_FACTOR = 0.25  # Step decrease when a stage state leaves the force domain.
MIN_STEP_S = 1e-9  # Below this step a stage failure is a stop, not a rejection.


class StopIntegration(Exception):
    """Raised by a right-hand side whose state cannot be evaluated (a force model's domain or
    film failure): ``status``, ``message`` and the offending ``state`` (e.g. the collar's)."""

    def __init__(self, status: Status, message: str, state: np.ndarray | None = None):
        super().__init__(message)
        self.status = Status(status)
        self.message = message
        self.state = state


@dataclass(frozen=True)
class ButcherTableau:
    """An explicit embedded Runge–Kutta pair with a continuous extension.

    ``a`` (s, s) strictly lower triangular, ``b`` (s,) the propagated weights, ``c`` (s,),
    ``e`` (s + 1,) the error weights (b − b̂, last entry on the FSAL stage f(t + h, x_new)),
    ``P`` (s + 1, q) the dense-output polynomial: ``x(t + θh) = x + h Kᵀ P [θ, θ², …, θ^q]``.
    ``order`` of the propagated solution, ``error_order`` of the embedded one.
    """

    name: str
    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    e: np.ndarray
    P: np.ndarray
    order: int
    error_order: int
    reference: str = ""

    @property
    def stages(self) -> int:
        return self.b.size


DOPRI5 = ButcherTableau(
    name="rk45",
    a=np.array([
        [0, 0, 0, 0, 0, 0],
        [1 / 5, 0, 0, 0, 0, 0],
        [3 / 40, 9 / 40, 0, 0, 0, 0],
        [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
        [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
        [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
    ]),
    b=np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84]),
    c=np.array([0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1]),
    e=np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40]),
    # Shampine (1986): the continuous extension with the optimum c_6 (as scipy's RK45)
    P=np.array([
        [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
        [0, 0, 0, 0],
        [0, 131558114200 / 32700410799, -68118460800 / 10900136933,
         87487479700 / 32700410799],
        [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
        [0, 127303824393 / 49829197408, -318862633887 / 49829197408,
         701980252875 / 199316789632],
        [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
        [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423],
    ]),
    order=5,
    error_order=4,
    reference="Dormand & Prince, J. Comput. Appl. Math. 6 (1980); dense output Shampine, "
    "Math. Comp. 46 (1986)",
)  # fmt: skip


@dataclass(frozen=True)
class ExponentialAdams:
    """An exponential Adams method: the nodes (in steps, relative to the step start t_n) of
    the interpolation polynomials of the nonlinear input N (``nonlinear_nodes``) and of the
    known input s (``input_nodes``, any: s is known in advance). Order
    ``len(nonlinear_nodes)`` in N; the linear part is exact.

    Explicit (Adams–Bashforth) when every N node is ≤ 0. With node 1 (Adams–Moulton) the
    method is *linearly implicit*: ``N_{n+1}`` is found from its value at a predicted state
    (extrapolated through ``predictor_nodes``) and one Newton step with ``D = ∂N/∂c`` (the
    force model's Jacobian minus the split's), a 3 x 3 solve — still one force evaluation
    per step, but the film's stiffening away from the split is treated implicitly."""

    name: str
    nonlinear_nodes: tuple[int, ...]
    input_nodes: tuple[int, ...]
    reference: str = ""
    predictor_nodes: tuple[int, ...] = ()

    @property
    def order(self) -> int:
        return len(self.nonlinear_nodes)

    @property
    def implicit(self) -> bool:
        return max(self.nonlinear_nodes) > 0

    @property
    def history(self) -> int:
        """Past values of N kept (N_n, N_{n−1}, …)."""
        past = [-k for k in self.nonlinear_nodes if k <= 0] + [-k for k in self.predictor_nodes]
        return max(past) + 1 if past else 0


ETD1 = ExponentialAdams("etd1", (0,), (0, 1), "exponential Euler (Hochbruck & Ostermann 2010)")
ETD2 = ExponentialAdams("etd2", (0, -1), (0, 1), "ETD2, Cox & Matthews (2002) eq. (6)")
ETD4 = ExponentialAdams(
    "etd4", (0, -1, -2, -3), (-1, 0, 1, 2),
    "exponential Adams–Bashforth, k = 4 (Hochbruck & Ostermann, BIT 51 (2011))",
)  # fmt: skip
ETD2I = ExponentialAdams(
    "etd2i", (1, 0), (0, 1),
    "exponential trapezoidal rule (Adams–Moulton k = 2), linearly implicit",
    predictor_nodes=(0, -1, -2),
)  # fmt: skip
ETD4I = ExponentialAdams(
    "etd4i", (1, 0, -1, -2), (-1, 0, 1, 2),
    "exponential Adams–Moulton, order 4 (Hochbruck & Ostermann, BIT 51 (2011)), linearly "
    "implicit (one Newton step from a cubic extrapolation)",
    predictor_nodes=(0, -1, -2, -3),
)  # fmt: skip

METHODS: dict[str, ButcherTableau | ExponentialAdams] = {
    m.name: m for m in (DOPRI5, ETD1, ETD2, ETD4, ETD2I, ETD4I)
}


@dataclass
class Work:
    """Work counters of one integration (mutable while it runs)."""

    steps: int = 0
    rejected_steps: int = 0
    rhs_evaluations: int = 0
    wall_s: float = 0.0
    cpu_s: float = 0.0  #: process CPU time (robust to other load on a shared machine)

    def as_dict(self) -> dict[str, int | float]:
        return {
            "steps": self.steps,
            "rejected_steps": self.rejected_steps,
            "rhs_evaluations": self.rhs_evaluations,
            "wall_s": self.wall_s,
            "cpu_s": self.cpu_s,
        }


@dataclass(frozen=True)
class Solution:
    """What a kernel returns: samples at the output times reached (``t`` (k,), ``y`` (k, m)
    = ``observe @ x``, ``extra`` (k, r) what the nonlinear input recorded, or None), the
    time and state it ended at, status, message and work."""

    t: np.ndarray
    y: np.ndarray
    extra: np.ndarray | None
    t_final: float
    x_final: np.ndarray
    status: Status
    message: str
    work: Work
    stop_state: np.ndarray | None = field(default=None, repr=False)


def _rms(v: np.ndarray) -> float:
    return float(np.sqrt(np.mean(v * v))) if v.size else 0.0


Cancel = Callable[[], bool] | object
"""A cancellation request: an object with ``is_set()`` (e.g. :class:`threading.Event`) or a
zero-argument callable returning True to stop."""


def cancel_check(cancel: Cancel | None) -> Callable[[], bool] | None:
    """The zero-argument predicate of a cancellation request (None: never cancelled).

    ``cancel`` is an object with ``is_set()`` (:class:`threading.Event`,
    :class:`multiprocessing.Event`) or a callable returning a bool. The kernels call it once
    per step (cheap next to a force evaluation); when it returns True the run ends with
    :attr:`Status.INTERRUPTED` and its samples up to that time, exactly as Ctrl-C does."""
    if cancel is None:
        return None
    is_set = getattr(cancel, "is_set", None)
    if callable(is_set):
        return is_set
    if callable(cancel):
        return cancel
    raise TypeError(f"cancel must have is_set() (e.g. threading.Event) or be a zero-argument "
                    f"callable returning bool, got {type(cancel).__name__}")  # fmt: skip


class Cancelled(Exception):
    """Internal: a cancellation request was seen (handled like KeyboardInterrupt)."""


def solve_rk(
    fun: Callable[[float, np.ndarray], np.ndarray],
    x0: np.ndarray,
    t_eval: np.ndarray,
    *,
    tableau: ButcherTableau = DOPRI5,
    rtol: float = 1e-6,
    atol: float | np.ndarray = 1e-12,
    max_step: float = np.inf,
    first_step: float | None = None,
    fixed_step: float | None = None,
    observe: np.ndarray | None = None,
    progress: Callable[[float], None] | None = None,
    cancel: Cancel | None = None,
) -> Solution:
    """Integrate ``ẋ = fun(t, x)`` from ``t_eval[0]`` to ``t_eval[-1]``; samples at ``t_eval``
    by the continuous extension.

    Error control (Hairer, Nørsett & Wanner I, II.4): ``err = rms(e / (atol + rtol
    max(|x|, |x_new|)))`` per step, accepted when ``err ≤ 1``; the next step is
    ``h · clip(SAFETY err^(−1/(q+1)), MIN_FACTOR, MAX_FACTOR)`` with q the embedded order,
    never above ``max_step``. ``fixed_step``: no error control (convergence tests). A
    :class:`StopIntegration` from ``fun`` rejects the step (×``STAGE_FAILURE_FACTOR``) until
    the step is below ``MIN_STEP_S``, then stops with its status and message.
    ``progress(t)`` every 200 steps; ``cancel`` (:func:`cancel_check`) checked every step:
    set, the run ends as with Ctrl-C (:attr:`Status.INTERRUPTED`, samples kept).
    """
    tb = tableau
    cancelled = cancel_check(cancel)
    t_eval = np.asarray(t_eval, float)
    x = np.array(x0, float)
    n = x.size
    O = np.eye(n) if observe is None else np.asarray(observe, float)
    t, t_end = float(t_eval[0]), float(t_eval[-1])
    work = Work()
    ys = np.empty((t_eval.size, O.shape[0]))
    ys[0] = O @ x
    i_out = 1
    K = np.empty((tb.stages + 1, n))
    A, B, C, E, P = tb.a, tb.b, tb.c, tb.e, tb.P
    powers = np.arange(1, P.shape[1] + 1)
    exponent = -1.0 / (tb.error_order + 1)
    status, message, stop_state = Status.OK, "", None
    clock, cpu = time.perf_counter(), time.process_time()

    def f(tt, xx):
        work.rhs_evaluations += 1
        return fun(tt, xx)

    try:
        K[0] = f(t, x)
        if fixed_step is not None:
            h = float(fixed_step)
        elif first_step is not None:
            h = float(first_step)
        else:  # Hairer's first guess: a step that changes x by ~1 % in the scaled norm
            scale = atol + rtol * np.abs(x)
            d0, d1 = _rms(x / scale), _rms(K[0] / scale)
            h = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h = min(h, max_step, t_end - t)
        while t < t_end:
            if cancelled is not None and cancelled():
                raise Cancelled
            h = min(h, t_end - t)
            if t_end - (t + h) < 1e-12 * max(1.0, abs(t_end)):
                h = t_end - t
            try:
                for s in range(1, tb.stages):
                    K[s] = f(t + C[s] * h, x + h * (K[:s].T @ A[s, :s]))
                x_new = x + h * (K[: tb.stages].T @ B)
                K[-1] = f(t + h, x_new)
            except StopIntegration as stop:
                if fixed_step is None and h * STAGE_FAILURE_FACTOR >= MIN_STEP_S:
                    work.rejected_steps += 1
                    h *= STAGE_FAILURE_FACTOR
                    continue
                status, message, stop_state = stop.status, stop.message, stop.state
                break
            if fixed_step is None:
                scale = atol + rtol * np.maximum(np.abs(x), np.abs(x_new))
                err = _rms(h * (K.T @ E) / scale)
                if err > 1.0:
                    work.rejected_steps += 1
                    h *= max(MIN_FACTOR, SAFETY * err**exponent)
                    continue
                factor = MAX_FACTOR if err == 0 else min(MAX_FACTOR, SAFETY * err**exponent)
            else:
                factor = 1.0
            t_new = t + h
            # dense output on (t, t_new]
            j = i_out
            while j < t_eval.size and t_eval[j] <= t_new + 1e-12 * max(1.0, abs(t_new)):
                j += 1
            if j > i_out:
                theta = (t_eval[i_out:j] - t) / h
                Q = K.T @ P  # (n, q)
                xs = x[None, :] + h * (theta[:, None] ** powers[None, :]) @ Q.T
                ys[i_out:j] = xs @ O.T
                i_out = j
            t, x = t_new, x_new
            K[0] = K[-1]  # FSAL
            work.steps += 1
            h = min(h * factor, max_step) if fixed_step is None else h
            if progress is not None and work.steps % 200 == 0:
                progress(t)
    except KeyboardInterrupt:
        status, message = Status.INTERRUPTED, f"interrupted by the user at t = {t:.6g} s"
    except Cancelled:
        status, message = Status.INTERRUPTED, f"cancelled at t = {t:.6g} s"
    except StopIntegration as stop:  # the initial state itself
        status, message, stop_state = stop.status, stop.message, stop.state
    work.wall_s = time.perf_counter() - clock
    work.cpu_s = time.process_time() - cpu
    if progress is not None:
        progress(t)
    return Solution(t_eval[:i_out], ys[:i_out], None, t, x, status, message, work, stop_state)


# ------------------------------------------------------------------ exponential methods
def phi_blocks(X: np.ndarray, V: np.ndarray, p: int) -> tuple[np.ndarray, list[np.ndarray]]:
    """``e^X`` (N, N) and ``[φ_1(X) V, …, φ_p(X) V]`` (each (N, m)) from one exponential of
    the augmented matrix ``[[X, V, 0, …], [0, 0, I, …], …, [0, …, 0]]`` (Al-Mohy & Higham
    2011, Thm 2.1): its first block row is ``[e^X, φ_1(X)V, …, φ_p(X)V]``."""
    N, m = V.shape
    size = N + p * m
    W = np.zeros((size, size))
    W[:N, :N] = X
    W[:N, N : N + m] = V
    for k in range(1, p):
        W[N + (k - 1) * m : N + k * m, N + k * m : N + (k + 1) * m] = np.eye(m)
    Ex = sla.expm(W)
    return Ex[:N, :N].copy(), [Ex[:N, N + k * m : N + (k + 1) * m].copy() for k in range(p)]


def adams_weights(nodes) -> np.ndarray:
    """``W`` (k, k): the polynomial through values ``v_j`` at ``θ_j = nodes[j]`` (in steps)
    integrates against ``e^{(h−τ)A}`` over one step to ``h Σ_l Σ_j W[l, j] φ_{l+1}(hA) v_j``.

    With ``p(θ) = Σ_l d_l θ^l``, ``d = V⁻¹ v`` (``V[j, l] = θ_j^l``), and
    ``∫₀^h e^{(h−τ)A} (τ/h)^l dτ = h l! φ_{l+1}(hA)``, ``W[l, j] = l! (V⁻¹)[l, j]``."""
    th = np.asarray(nodes, float)
    k = th.size
    V = th[:, None] ** np.arange(k)[None, :]
    return np.array([math.factorial(l) for l in range(k)])[:, None] * np.linalg.inv(V)


@dataclass(frozen=True)
class ExponentialSetup:
    """Precomputed step matrices of an exponential Adams method at step h:
    ``E = e^{hA}``, ``Gn`` (N, r·k) the weights on N at the method's nonlinear nodes (in
    node order), ``Gs`` (N, m·k_s) the weights on the known inputs at its input nodes."""

    h: float
    E: np.ndarray
    Gn: np.ndarray
    Gs: np.ndarray
    method: ExponentialAdams
    wall_s: float

    def node_block(self, node: int) -> np.ndarray:
        """The (N, r) weight of N at one nonlinear node."""
        k = self.method.nonlinear_nodes.index(node)
        r = self.Gn.shape[1] // self.method.order
        return self.Gn[:, k * r : (k + 1) * r]


def exponential_setup(
    A: np.ndarray, Bn: np.ndarray, Bs: np.ndarray, h: float, method: ExponentialAdams
) -> ExponentialSetup:
    """The step matrices for ``ẋ = A x + Bn N + Bs s`` (A (N, N), Bn (N, r), Bs (N, m))."""
    clock = time.perf_counter()
    kn, ks = len(method.nonlinear_nodes), len(method.input_nodes)
    p = max(kn, ks)
    V = np.hstack([Bn, Bs])
    E, phis = phi_blocks(h * A, V, p)
    r = Bn.shape[1]

    def weights(nodes, cols):
        W = adams_weights(nodes)
        blocks = []
        for j in range(len(nodes)):
            G = sum(W[l, j] * phis[l][:, cols] for l in range(len(nodes)))
            blocks.append(h * np.asarray(G).reshape(A.shape[0], -1))
        return np.hstack(blocks) if blocks else np.zeros((A.shape[0], 0))

    Gn = weights(method.nonlinear_nodes, slice(0, r))
    Gs = weights(method.input_nodes, slice(r, None))
    return ExponentialSetup(h, E, Gn, Gs, method, time.perf_counter() - clock)


def extrapolation_weights(nodes, at: float = 1.0) -> np.ndarray:
    """Lagrange weights of the polynomial through ``nodes`` evaluated at ``at``."""
    th = np.asarray(nodes, float)
    w = np.ones(th.size)
    for j in range(th.size):
        for i in range(th.size):
            if i != j:
                w[j] *= (at - th[i]) / (th[j] - th[i])
    return w


CHUNK = 2048  # steps whose known-input drive is computed in one matrix product


def inverse_small(A: np.ndarray) -> np.ndarray:
    """Inverse of the r x r Newton matrix ``I − D P`` (r = 3: the adjugate over the
    determinant in plain floats, ~10x cheaper per call than LAPACK's overhead; else
    :func:`numpy.linalg.inv`). A singular matrix raises :class:`numpy.linalg.LinAlgError`."""
    if A.shape != (3, 3):
        return np.linalg.inv(A)
    (a, b, c), (d, e, f), (g, h, i) = A.tolist()
    co = (e * i - f * h, f * g - d * i, d * h - e * g)
    det = a * co[0] + b * co[1] + c * co[2]
    if det == 0.0 or not math.isfinite(det):
        raise np.linalg.LinAlgError("singular Newton matrix I - D P")
    k = 1.0 / det
    return np.array([
        [co[0] * k, (c * h - b * i) * k, (b * f - c * e) * k],
        [co[1] * k, (a * i - c * g) * k, (c * d - a * f) * k],
        [co[2] * k, (b * g - a * h) * k, (a * e - b * d) * k],
    ])  # fmt: skip


def solve_exponential(
    setup: ExponentialSetup,
    nonlinear: Callable[[np.ndarray, bool], tuple[np.ndarray, np.ndarray | None, np.ndarray]],
    signals: Callable[[np.ndarray], np.ndarray],
    x0: np.ndarray,
    n_steps: int,
    *,
    Cn: np.ndarray,
    stride: int = 1,
    observe: np.ndarray | None = None,
    n_info: int = 0,
    jacobian_every: int = 1,
    progress: Callable[[float], None] | None = None,
    cancel: Cancel | None = None,
) -> Solution:
    """Run ``n_steps`` steps of ``x_{n+1} = E x_n + Σ_j G_j N(t_n + θ_j h) + Σ_j Gs_j s(t_n +
    θ'_j h)``.

    ``nonlinear(c, jacobian) -> (N (r,), D (r, c.size) or None, info (n_info,) or a
    float)`` with ``c = Cn @ x``; D = ∂N/∂c is asked for (``jacobian`` True) by implicit
    methods every ``jacobian_every`` steps (0: never, D = 0) and reused in between. It may raise
    :class:`StopIntegration` (the samples before that state are kept). ``signals(t (k,)) ->
    (m, k)`` the known inputs, evaluated in chunks. Before t = 0 the system is at rest
    (N = 0). Samples every ``stride`` steps, the first at t = 0: ``observe @ x`` and
    ``extra = [N, info]`` of that state (N is the value the step used: evaluated there by
    explicit methods, the Newton-corrected one by implicit methods). ``progress(t)`` every
    500 steps; ``cancel`` (:func:`cancel_check`) checked every step: set, the run ends as
    with Ctrl-C (:attr:`Status.INTERRUPTED`, samples kept).
    """
    cancelled = cancel_check(cancel)
    h, E, Gs = setup.h, setup.E, setup.Gs
    meth = setup.method
    nodes_s = np.asarray(meth.input_nodes)
    kn = meth.order
    r = setup.Gn.shape[1] // kn if kn else 0
    k_hist = meth.history if r else 0
    N_state = np.asarray(x0).size
    O = np.eye(N_state) if observe is None else np.asarray(observe, float)
    n_out = n_steps // stride + 1
    ys = np.empty((n_out, O.shape[0]))
    extra = np.empty((n_out, r + n_info)) if r + n_info else None
    # history weights: the columns of [E | G_0 | G_{-1} | ...] against z = [x; N_n; N_{n-1}; ...]
    G_hist = np.zeros((N_state, r * k_hist))
    for k in range(k_hist):
        if -k in meth.nonlinear_nodes:
            G_hist[:, k * r : (k + 1) * r] = setup.node_block(-k)
    EG = np.hstack([E, G_hist])
    implicit = meth.implicit and r > 0
    if implicit:
        G1 = setup.node_block(1)
        P = Cn @ G1  # (6, r): collar state per unit N_{n+1}
        w_pred = extrapolation_weights(meth.predictor_nodes)
        # the predicted collar state: ĉ + P N_extrapolated, N_extrapolated = Wx @ history
        Wx = np.zeros((r, r * k_hist))
        for k, w in enumerate(w_pred):
            Wx[:, k * r : (k + 1) * r] = w * np.eye(r)
        PW = P @ Wx
        D = np.zeros((r, Cn.shape[0]))
        I_r = np.eye(r)
        Kinv = I_r.copy()  # (I − D P)⁻¹, refreshed with D
        # one product per step gives the explicit part of x_{n+1}, its collar state ĉ and the
        # predictor's increment PW·history: rows [EG; Cn EG; 0 | PW] against z
        nc = Cn.shape[0]
        ER = np.vstack([EG, Cn @ EG, np.hstack([np.zeros((nc, N_state)), PW])])
        i_c, i_d = N_state, N_state + nc
    z = np.zeros(N_state + r * k_hist)
    z[:N_state] = x0
    x = z[:N_state]  # a view: x is always the current state
    hist = z[N_state:]
    work = Work()
    status, message, stop_state = Status.OK, "", None
    i_out = 0
    n = 0
    clock, cpu = time.perf_counter(), time.process_time()
    has_input = Gs.shape[1] > 0
    DT = None  # (chunk, N) drive of the known inputs, one contiguous row per step
    chunk0 = 0
    try:
        if r:
            u, D0, info = nonlinear(Cn @ x, implicit and jacobian_every > 0)
            work.rhs_evaluations += 1
            if D0 is not None:
                D = D0
        else:
            u, info = np.zeros(0), np.zeros(0)
        while True:
            if n % stride == 0:
                ys[i_out] = O @ x
                if extra is not None:
                    extra[i_out, :r] = u
                    extra[i_out, r:] = info if info is not None else np.nan
                i_out += 1
            if n == n_steps:
                break
            if cancelled is not None and cancelled():
                raise Cancelled
            if has_input and (DT is None or n - chunk0 >= DT.shape[0]):
                chunk0 = n
                m_len = min(CHUNK, n_steps - n)
                steps = np.arange(n, n + m_len)
                # s at t_n + θ_j h for every step of the chunk: (k_s, m, m_len), node-major
                S = np.stack([signals((steps + th) * h) for th in nodes_s], axis=0)
                DT = np.ascontiguousarray((Gs @ S.reshape(-1, m_len)).T)
                if implicit:  # the drive of [x; ĉ; PW·history]: (chunk, N + 2·nc)
                    DT = np.ascontiguousarray(
                        np.hstack([DT, DT @ Cn.T, np.zeros((m_len, nc))]))  # fmt: skip
            if r:
                hist[r:] = hist[:-r]
                hist[:r] = u  # N_n
            if implicit:
                w = ER @ z
                if has_input:
                    w += DT[n - chunk0]
                dc = w[i_d:]  # predicted − explicit collar state: P·N_extrapolated
                c_p = w[i_c:i_d] + dc  # ĉ + P N_extrapolated
                want = jacobian_every > 0 and (n + 1) % jacobian_every == 0
                N_p, D_new, info = nonlinear(c_p, want)
                if D_new is not None:
                    D = D_new
                    Kinv = inverse_small(I_r - D @ P)
                # one Newton step for N = N(ĉ + P N), linearized about the prediction:
                # N ≈ N_p + D (ĉ + P N − c_p), ĉ − c_p = −dc  ⇒  N = (I − D P)⁻¹ (N_p − D dc)
                u = Kinv @ (N_p - D @ dc)
                np.add(w[:i_c], G1 @ u, out=x)
            else:
                x_new = EG @ z
                if has_input:
                    x_new += DT[n - chunk0]
                x[:] = x_new
                if r:
                    u, _, info = nonlinear(Cn @ x, False)
            work.rhs_evaluations += 1 if r else 0
            n += 1
            work.steps += 1
            if progress is not None and n % 500 == 0:
                progress(n * h)
    except KeyboardInterrupt:
        status, message = Status.INTERRUPTED, f"interrupted by the user at t = {n * h:.6g} s"
    except Cancelled:
        status, message = Status.INTERRUPTED, f"cancelled at t = {n * h:.6g} s"
    except StopIntegration as stop:
        status, message, stop_state = stop.status, stop.message, stop.state
    work.wall_s = time.perf_counter() - clock
    work.cpu_s = time.process_time() - cpu
    if progress is not None:
        progress(n * h)
    t = np.arange(i_out) * (stride * h)
    ex = extra[:i_out] if extra is not None else None
    return Solution(t, ys[:i_out], ex, n * h, x.copy(), status, message, work, stop_state)
