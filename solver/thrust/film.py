r"""Film geometry of the double-acting tilting-pad thrust bearing (SPEC §3).

Frame and signs (Lalanne & Ferraris): y is the shaft axis, x horizontal, z vertical; the
collar rotations are theta about x (theta = dw/dy) and psi about z (psi = -du/dy). A point
of the collar face at radius r and angle phi (from +x toward +z) moves axially by

    y + r (psi cos(phi) - theta sin(phi)) = y + psi x - theta z.

Runner motion: the shaft spins at Omega > 0 about +y (right-hand rule), so a collar point
at phi moves with velocity Omega r toward *decreasing* phi (omega x r = -Omega r e_phi).
Each pad has polar coordinates (r, vartheta) with vartheta = 0 on the leading edge,
increasing with the runner motion, vartheta = arc on the trailing edge; hence
``phi = phi_lead - vartheta``.

Pad frame: the pivot is the radial line at vartheta_p = pivot_fraction * arc, at angle
phi_p. In-plane Cartesian coordinates of a pad point:

    xi  = r cos(vartheta_p - vartheta)   (along the pivot line)
    eta = r sin(vartheta_p - vartheta)   (perpendicular, positive toward the leading edge)

so that x = xi cos(phi_p) - eta sin(phi_p), z = xi sin(phi_p) + eta cos(phi_p).

Films. The direct pads (s = +1) sit on the -y face of the collar, the reverse pads (s = -1)
on the +y face; each pad face is a plane tilted by beta about its pivot line, beta > 0
opening the leading edge (a converging wedge along the motion):

    h = cl/2 + s (y + psi x - theta z) + beta eta
      = h0 + g_xi xi + (g_eta + beta) eta                                   (exact plane)
    h0    = cl/2 + s y
    g_xi  = s ( psi cos(phi_p) - theta sin(phi_p))
    g_eta = s (-psi sin(phi_p) - theta cos(phi_p))
    dh/dt = s ydot + gdot_xi xi + (gdot_eta + betadot) eta      (same formulas in the rates)

The SPEC writes ``beta s`` with s the circumferential distance from the pivot line; eta is
that distance measured perpendicular to the line, which keeps the pad an exact plane.

Loads. The film pressure p pushes the collar toward +y on the direct side and -y on the
reverse side: the axial force of a pad on the collar is f = s W, W = integral p dA >= 0,
acting at (x, z); ``M_x = -z f`` and ``M_z = x f`` (SPEC §3). A positive theta thins the
direct film at the top (z > 0) and the reverse film at the bottom; both give M_x < 0:
restoring. The pressure moment about the pivot line ``M_piv = integral p eta dA`` is the
generalized force on beta (virtual work of p on dh = eta dbeta): ``J_P betaddot = M_piv``;
pad equilibrium is M_piv = 0.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from solver.thrust.spec import PadSet


@lru_cache(maxsize=64)
def _pivot_trig(side: PadSet) -> tuple[np.ndarray, np.ndarray]:
    """``(cos phi, sin phi)`` of the pivot angles (read-only, cached per pad set: two
    evaluations per bearing state ask for them)."""
    phi = side.pivot_angles()
    c, sn = np.cos(phi), np.sin(phi)
    c.setflags(write=False)
    sn.setflags(write=False)
    return c, sn


def pad_planes(side: PadSet, clearance_m: float, state) -> tuple[np.ndarray, ...]:
    """Plane coefficients of every pad's film for collar state(s), before the pad tilt.

    Parameters
    ----------
    side : the pad set.
    clearance_m : total axial clearance (both sides).
    state : (..., 6) array ``(y, theta, psi, ydot, thetadot, psidot)``, SI.

    Returns
    -------
    ``(h0, g_xi, g_eta, h0dot, g_xidot, g_etadot)``, each of shape (..., n_pads):
    ``h = h0 + g_xi xi + (g_eta + beta) eta`` and its time derivative (m, m/s, 1, 1/s).
    """
    q = np.asarray(state, dtype=float)
    s = float(side.sign)
    c, sn = _pivot_trig(side)
    y, th, ps, yd, thd, psd = (q[..., k : k + 1] for k in range(6))
    h0 = 0.5 * clearance_m + s * y + 0.0 * c
    g_xi = s * (ps * c - th * sn)
    g_eta = s * (-ps * sn - th * c)
    h0d = s * yd + 0.0 * c
    g_xid = s * (psd * c - thd * sn)
    g_etad = s * (-psd * sn - thd * c)
    return h0, g_xi, g_eta, h0d, g_xid, g_etad


def collar_loads(side: PadSet, w: np.ndarray, s_xi: np.ndarray, s_eta: np.ndarray):
    """(F_y, M_x, M_z) on the collar from pad resultants, summed over the pads (last axis).

    ``w`` = integral p dA, ``s_xi`` = integral p xi dA, ``s_eta`` = integral p eta dA per
    pad (N, N m, N m), shape (..., n_pads).
    """
    c, sn = _pivot_trig(side)
    return loads_from_trig(float(side.sign), c, sn, w, s_xi, s_eta)


def loads_from_trig(s: float, c, sn, w, s_xi, s_eta):
    """:func:`collar_loads` with the side sign ``s`` and the pivot ``(cos, sin)`` given
    (a caller holding the trig of several sides' pads in one array passes its slices)."""
    add = np.add.reduce  # np.sum's reduction without its Python wrapper
    px = s_xi * c - s_eta * sn  # integral p x dA
    pz = s_xi * sn + s_eta * c  # integral p z dA
    fy = s * add(w, axis=-1)
    mx = -s * add(pz, axis=-1)
    mz = s * add(px, axis=-1)
    return fy, mx, mz
