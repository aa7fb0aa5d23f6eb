"""Reynolds solver of one pad against exact solutions: wide slider, finite slider (Fourier
series), squeeze film of an annular sector (series), grid-convergence order, LCP."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad, solve_bvp

from solver.thrust import pad
from solver.thrust import reynolds as rey

MU = 0.013


def mu_const(frac):
    return np.full(np.shape(frac), MU)


def film_of_theta(grid, hfun):
    """Face films of a film that varies along the motion only, (1, ...) arrays."""
    th_rf = grid.theta[1:-1][:, None] + 0 * grid.xi_rf
    thh = 0.5 * (grid.theta[1:] + grid.theta[:-1])
    th_tf = thh[:, None] + 0 * grid.xi_tf
    return hfun(th_rf)[None], hfun(th_tf)[None]


def solve_fixed_film(grid, hfun, omega, hdot=0.0):
    h_rf, h_tf = film_of_theta(grid, hfun)
    a_r, a_t = rey.conductances(grid, h_rf, h_tf, MU, MU)
    b = rey.couette_rhs(grid, omega, h_tf) - hdot * grid.weight
    return rey.solve_lcp(a_r, a_t, b)


# ---------------------------------------------------------------- infinitely wide slider
def slider_exact(h1, h2, L, U):
    """Infinitely wide plane slider (Hamrock, Fundamentals of Fluid Film Lubrication,
    eq. 8.x): load per unit width and centre of pressure from the leading edge."""
    K = h1 / h2 - 1.0
    w = 6 * MU * U * L**2 / (h2**2 * K**2) * (math.log(1 + K) - 2 * K / (2 + K))
    m = (h1 - h2) / L

    def h(x):
        return h1 - m * x

    def integral(n, x):
        return (h(x) ** (1 - n) - h1 ** (1 - n)) / ((n - 1) * m)

    hm = integral(2, L) / integral(3, L)

    def p(x):
        return 6 * MU * U * (integral(2, x) - hm * integral(3, x))

    w_quad = quad(p, 0, L, epsabs=0, epsrel=1e-12)[0]
    xcp = quad(lambda x: p(x) * x, 0, L, epsabs=0, epsrel=1e-12)[0] / w_quad
    return w, w_quad, xcp


@pytest.mark.parametrize("h_ratio", [1.5, 2.2, 3.0])
def test_wide_sector_limit_is_the_infinitely_wide_slider(h_ratio):
    """A sector much wider (radially) than long: the mid-radius pressure is the 1-D
    slider's; load per unit width and centre of pressure match the exact solution."""
    L, B, r_i = 0.05, 0.6, 10.0
    r_m = r_i + B / 2
    arc = L / r_m
    omega = 20.0 / r_m  # U = 20 m/s at mid radius
    h2 = 30e-6
    h1 = h_ratio * h2
    grid = rey.pad_grid(r_i, r_i + B, arc, 0.6, 48, 80)
    sol = solve_fixed_film(grid, lambda th: h1 - (h1 - h2) * th / arc, omega)
    assert sol.converged and not sol.active.any()  # a converging film never cavitates
    i_mid = grid.n_r // 2 - 1  # interior index of r_m
    assert grid.r[i_mid + 1] == pytest.approx(r_m)
    p_line = np.concatenate([[0.0], sol.p[0, :, i_mid], [0.0]])
    x = grid.theta * r_m
    w_num = np.trapezoid(p_line, x)
    xcp_num = np.trapezoid(p_line * x, x) / w_num
    w_exact, w_quad, xcp = slider_exact(h1, h2, L, omega * r_m)
    assert w_quad == pytest.approx(w_exact, rel=1e-9)  # closed form vs quadrature
    assert w_num == pytest.approx(w_exact, rel=2e-3)
    assert xcp_num / L == pytest.approx(xcp / L, abs=2e-3)


# ---------------------------------------------------------------- finite plane slider
def finite_slider_series(h1, h2, L, B, U, n_terms=41):
    """Load of a finite plane slider L x B by the Fourier-series method (Pinkus &
    Sternlicht 1961, ch. 3): p = sum_n f_n(x) sin(n pi z / B), n odd; each f_n from the
    two-point BVP (h^3 f')' - (n pi/B)^2 h^3 f = 6 mu U h' 4/(n pi), solved to 1e-10."""
    # dimensionless: x = L X, h = h2 H, p = 6 mu U L / h2^2 P  ->  (H^3 P')' = H'
    dH = -(h1 - h2) / h2
    total = 0.0
    for n in range(1, 2 * n_terms, 2):
        k = n * math.pi * L / B
        src = dH * 4 / (n * math.pi)

        def rhs(x, yv, k=k, src=src):
            H = h1 / h2 + dH * x
            f, q = yv  # q = H^3 f'
            return np.vstack([q / H**3, k**2 * H**3 * f + src])

        xs = np.linspace(0, 1, 200)
        sol = solve_bvp(rhs, lambda ya, yb: np.array([ya[0], yb[0]]), xs,
                        np.zeros((2, xs.size)), tol=1e-9, max_nodes=100000)  # fmt: skip
        assert sol.success
        xf = np.linspace(0, 1, 20001)
        total += np.trapezoid(sol.sol(xf)[0], xf) * 2 * B / (n * math.pi)
    total *= 6 * MU * U * L / h2**2 * L
    return total


def test_finite_square_slider_matches_the_fourier_series_solution():
    """A square plane slider (h1/h2 = 2) as a sector of very large radius: total load
    within 1 % of the independent semi-analytic series solution; and well below the
    infinitely-wide value (side leakage)."""
    L = B = 0.05
    r_i = 60.0
    r_m = r_i + B / 2
    arc = L / r_m
    U = 20.0
    h2 = 30e-6
    h1 = 2 * h2
    grid = rey.pad_grid(r_i, r_i + B, arc, 0.6, 40, 40)
    sol = solve_fixed_film(grid, lambda th: h1 - (h1 - h2) * th / arc, U / r_m)
    w_num = float((sol.p[0] * grid.weight).sum())
    w_ref = finite_slider_series(h1, h2, L, B, U)
    assert w_num == pytest.approx(w_ref, rel=1e-2)
    w_wide = slider_exact(h1, h2, L, U)[0] * B
    assert 0.3 < w_ref / w_wide < 0.6


# ---------------------------------------------------------------- squeeze film
def sector_squeeze_series(r_i, r_o, arc, h, hdot, n_terms=400):
    """Load of a parallel annular sector squeezed at ``hdot`` (p = 0 on all edges):
    nabla^2 p = 12 mu hdot / h^3, p = sum_n f_n(r) sin(nu theta), nu = n pi/arc (n odd),
    f_n = A r^2 + B (r/r_o)^nu + C (r_i/r)^nu (exact Euler-equation solution)."""
    S = 12 * MU * hdot / h**3
    total = 0.0
    for n in range(1, 2 * n_terms, 2):
        nu = n * math.pi / arc
        A = S * 4 / (n * math.pi) / (4 - nu**2)
        q = (r_i / r_o) ** nu
        M = np.array([[1.0, q], [q, 1.0]])
        Bc, Cc = np.linalg.solve(M, -A * np.array([r_o**2, r_i**2]))
        radial = (
            A * (r_o**4 - r_i**4) / 4
            + Bc * (r_o**2 - r_i**2 * q) / (nu + 2)
            + Cc * (r_o**2 * q - r_i**2) / (2 - nu)
        )
        total += radial * 2 / nu
    return total


@pytest.mark.parametrize("grid_n,tol", [((20, 30), 1e-2), ((40, 60), 3e-3)])
def test_squeeze_film_damping_of_a_parallel_sector(grid_n, tol):
    r_i, r_o, arc, h, hdot = 0.085, 0.2, math.radians(28), 80e-6, -1e-3
    grid = rey.pad_grid(r_i, r_o, arc, 0.6, *grid_n)
    z = np.zeros(1)
    planes = (np.array([h]), z, z, np.array([hdot]), z, z)
    sol = pad.solve_pads(grid, planes, 0.0, mu_const, beta=z, equilibrate=False)
    c_num = sol.load_n[0] / -hdot
    c_ref = sector_squeeze_series(r_i, r_o, arc, h, hdot) / -hdot
    assert c_ref > 0
    assert c_num == pytest.approx(c_ref, rel=tol)
    # pressure linear in the squeeze rate: damping independent of hdot (no cavitation)
    planes2 = (np.array([h]), z, z, np.array([3 * hdot]), z, z)
    sol2 = pad.solve_pads(grid, planes2, 0.0, mu_const, beta=z, equilibrate=False)
    assert sol2.load_n[0] == pytest.approx(3 * sol.load_n[0], rel=1e-12)


# ---------------------------------------------------------------- convergence order
def test_grid_convergence_is_second_order():
    """Observed order of the pad load (fixed tilted film, and tilt-equilibrated) from
    three grids refined by 2: log2 of the ratio of successive differences."""
    loads_fixed, loads_eq = [], []
    h = np.array([60e-6])
    z = np.zeros(1)
    planes = (h, np.array([1e-4]), z, z, z, z)
    for n in [(20, 30), (40, 60), (80, 120)]:
        g = rey.pad_grid(0.085, 0.2, math.radians(28), 0.6, *n)
        s = pad.solve_pads(g, planes, 377.0, mu_const, beta=np.array([8e-4]), equilibrate=False)
        loads_fixed.append(s.load_n[0])
        s = pad.solve_pads(g, planes, 377.0, mu_const)
        assert s.converged[0]
        loads_eq.append(s.load_n[0])
    for loads, tol in ((loads_fixed, 0.1), (loads_eq, 0.25)):
        d = np.diff(loads)
        order = math.log2(d[0] / d[1])
        assert order == pytest.approx(2.0, abs=tol)
    # the default 20x30 grid is within 1 % of the Richardson-extrapolated load
    w_inf = loads_eq[2] + (loads_eq[2] - loads_eq[1]) / 3
    assert abs(loads_eq[0] / w_inf - 1) < 1e-2


# ---------------------------------------------------------------- matrix and LCP
def test_fv_matrix_is_symmetric_positive_definite_and_banded():
    g = rey.pad_grid(0.085, 0.2, math.radians(28), 0.6, 6, 7)
    h_rf = (50e-6 + 1e-4 * g.eta_rf)[None]
    h_tf = (50e-6 + 1e-4 * g.eta_tf)[None]
    a_r, a_t = rey.conductances(g, h_rf, h_tf, MU, MU)
    n = g.n_unknowns
    A = np.column_stack(
        [rey.apply_operator(a_r, a_t, np.eye(n)[k].reshape((1,) + g.shape)).ravel()
         for k in range(n)]
    )  # fmt: skip
    assert np.allclose(A, A.T, rtol=0, atol=1e-12 * abs(A).max())
    assert np.linalg.eigvalsh(A).min() > 0
    ab = rey.banded_upper(a_r, a_t)[0].T
    kd = g.kd
    for j in range(n):
        for i in range(max(0, j - kd), j + 1):
            assert ab[kd + i - j, j] == pytest.approx(A[i, j], abs=1e-14 * abs(A).max())


def test_lcp_is_exact_complementarity_and_differs_from_clipping():
    """A diverging-converging film with separation squeeze cavitates; the active-set
    solution satisfies p >= 0, A p - b >= 0, p (A p - b) = 0; clipping a linear
    solution once violates the complementarity and gives another load."""
    g = rey.pad_grid(0.085, 0.2, math.radians(28), 0.6, 20, 30)
    arc = g.arc_rad

    def hfun(th):  # minimum mid-arc: diverging after the throat
        return 40e-6 + 60e-6 * ((th / arc - 0.5) * 2) ** 2

    h_rf, h_tf = film_of_theta(g, hfun)
    a_r, a_t = rey.conductances(g, h_rf, h_tf, MU, MU)
    b = rey.couette_rhs(g, 377.0, h_tf) - 0.002 * g.weight  # separating squeeze
    sol = rey.solve_lcp(a_r, a_t, b)
    assert sol.converged and sol.active.any()
    assert sol.iterations < 20
    w = rey.apply_operator(a_r, a_t, sol.p) - b
    scale = np.abs(b).max()
    assert sol.p.min() >= 0
    assert w.min() > -1e-9 * scale
    assert np.abs(sol.p * w).max() < 1e-9 * scale * sol.p.max()
    lin = rey.BandedCholesky(rey.banded_upper(a_r, a_t)).solve(b)
    assert lin.min() < 0
    clipped = np.maximum(lin, 0)
    w_exact = (sol.p * g.weight).sum()
    w_clip = (clipped * g.weight).sum()
    assert abs(w_clip / w_exact - 1) > 1e-3


def test_aligned_planar_pad_has_no_cavitation():
    g = rey.pad_grid(0.085, 0.2, math.radians(28), 0.6, 20, 30)
    z = np.zeros(1)
    s = pad.solve_pads(g, (np.array([80e-6]), z, z, z, z, z), 377.0, mu_const, fields=True)
    assert s.converged[0] and not s.cavitated.any()
    assert s.pressure.min() >= 0 and abs(s.s_eta[0]) < 1e-8 * s.load_n[0] * 0.2
