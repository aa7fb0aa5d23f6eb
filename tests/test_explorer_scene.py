"""Scene builder of the explorer: meshes follow the model; mode shapes move the right
bones and vertices by the cubic Hermite interpolation of the element shape functions."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from explorer import export, geometry
from explorer.compute import AppModel, OperatingPoint, follow_mode
from solver.fe.assembly import linear_system
from solver.linear.modal import modal_analysis
from solver.model.rotor import load_rotor
from solver.paths import ASSETS, default_model_path
from solver.thrust import load_thrust_bearing


@pytest.fixture(scope="module")
def w501d():
    m = load_rotor(default_model_path())
    spec = load_thrust_bearing(m.thrust_bearing_path)
    return m, spec, geometry.build_geometry(m, spec)


@pytest.fixture(scope="module")
def two_disk():
    m = load_rotor(ASSETS / "examples" / "two_disk")
    return m, geometry.build_geometry(m)


def test_mesh_counts_follow_the_model(w501d, two_disk):
    m, spec, g = w501d
    assert [p.label for p in g.shaft] == [lab for lab, _, _ in geometry.label_runs(m)]
    assert len(g.disks) == len(m.disks)  # the collar is the disk at the collar node
    assert sum(d.is_collar for d in g.disks) == 1 and g.collar.node == m.collar_node
    assert g.collar.radius_m == spec.collar_outer_radius_m
    assert [h.name for h in g.housings] == ["BRG1", "BRG2", "BRG3", "BRG4"]
    assert [(s.side, s.n_pads) for s in g.pads] == [("direct", 11), ("reverse", 18)]
    texts = {lab.text for lab in g.labels}
    assert {"BRG1", "BRG2", "BRG3", "BRG4", "thrust bearing"} <= texts
    assert sum(t.startswith("unbalance") for t in texts) == len(m.unbalances) == 2
    m2, g2 = two_disk
    assert len(g2.shaft) == 1 and len(g2.disks) == 2 and g2.pads == [] and g2.collar is None
    assert len(g2.housings) == 2


def test_bounds_follow_the_model(w501d, two_disk):
    for m, g in ((w501d[0], w501d[2]), two_disk):
        V = np.concatenate([p.vertices for p in g.shaft])
        assert V[:, 1].min() == pytest.approx(0.0, abs=1e-12)
        assert V[:, 1].max() == pytest.approx(m.length_m, rel=1e-12)
        r = np.hypot(V[:, 0], V[:, 2])
        assert r.max() == pytest.approx(max(e.od_m for e in m.elements) / 2, rel=1e-9)
        # every element's outer surface is drawn at its own mass diameter
        ys = m.node_y_m
        for e, el in enumerate(m.elements):
            mid = (V[:, 1] > ys[e] + 1e-9) & (V[:, 1] < ys[e + 1] - 1e-9)
            if mid.any():
                assert r[mid].max() == pytest.approx(el.od_m / 2, rel=1e-9)
        b = g.bounds()
        R = max(d.radius_m for d in g.disks)
        assert b[1, 0] == pytest.approx(R, rel=1e-6) and b[0, 2] == pytest.approx(-R, rel=1e-6)
    m, spec, g = w501d
    y_c = m.node_y_m[m.collar_node]
    for s in g.pads:
        pos, q = s.transforms(np.zeros(s.n_pads))
        pts = np.concatenate(
            [
                geometry.quat_rotate(np.repeat(q[k : k + 1], len(s.vertices), 0), s.vertices)
                + pos[k]
                for k in range(s.n_pads)
            ]
        )
        rr = np.hypot(pts[:, 0], pts[:, 2])
        assert (
            rr.max() <= s.r_outer_m * (1 + 1e-9)
            and rr.min() >= s.r_inner_m * np.cos(s.arc_rad) - 1e-9
        )
        gap = (pts[:, 1] - y_c) * s.body_sign  # pads lie outside the collar faces
        assert gap.min() == pytest.approx(
            0.5 * g.collar.thickness_m + 0.5 * spec.clearance_m, rel=1e-9
        )


def _hermite(m, y, q):
    """Independent cubic Hermite interpolation of w (plane w, θ) and u (plane u, −ψ) at y."""
    ys = m.node_y_m
    e = min(np.searchsorted(ys, y, side="right") - 1, len(m.elements) - 1)
    L = ys[e + 1] - ys[e]
    x = (y - ys[e]) / L
    N = np.array(
        [1 - 3 * x**2 + 2 * x**3, L * (x - 2 * x**2 + x**3), 3 * x**2 - 2 * x**3, L * (x**3 - x**2)]
    )
    a, b = 4 * e, 4 * e + 4
    w = N @ np.array([q[a + 1], q[a + 2], q[b + 1], q[b + 2]])
    u = N @ np.array([q[a], -q[a + 3], q[b], -q[b + 3]])
    return u, w


def test_bones_reproduce_a_cubic_exactly(w501d):
    """Nodal DOFs sampled from cubics u(y), w(y) (θ = w', ψ = −u'): the Hermite
    interpolation is exact for cubics, so every bone must sit on the cubic."""
    m, _, g = w501d
    ys = m.node_y_m
    L = m.length_m
    w_f = lambda y: 1e-3 * (0.3 + 2 * (y / L) - 5 * (y / L) ** 2 + 3 * (y / L) ** 3)
    dw = lambda y: 1e-3 * (2 - 10 * (y / L) + 9 * (y / L) ** 2) / L
    u_f = lambda y: 1e-3 * (-0.2 + (y / L) ** 3)
    du = lambda y: 1e-3 * 3 * (y / L) ** 2 / L
    q = np.zeros(m.n_dof)
    q[0::4][: m.n_nodes] = u_f(ys)
    q[1::4][: m.n_nodes] = w_f(ys)
    q[2::4][: m.n_nodes] = dw(ys)
    q[3::4][: m.n_nodes] = -du(ys)
    ops = g.operators
    y = g.stations.y_m
    np.testing.assert_allclose(ops["w"] @ q, w_f(y), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ops["u"] @ q, u_f(y), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ops["dw_dy"] @ q, dw(y), rtol=0, atol=1e-15)
    np.testing.assert_allclose(ops["du_dy"] @ q, du(y), rtol=0, atol=1e-15)
    # interior stations in every element longer than the bone spacing: not straight segments
    spacing = geometry.BONE_SPACING_FRACTION * m.length_m
    for e, el in enumerate(m.elements):
        n_in = int(np.sum((g.stations.element == e) & (g.stations.xi > 0) & (g.stations.xi < 1)))
        assert n_in == max(0, math.ceil(el.length_m / spacing - 1e-9) - 1)


def test_mode_shape_moves_vertices_by_the_hermite_interpolation(w501d):
    m, _, g = w501d
    modes = modal_analysis(linear_system(m), n_modes=6)
    k = 4
    q = modes.shapes[k]
    scale = 0.5
    phase = 0.7
    qr = (q * np.exp(1j * phase)).real
    ops, st = g.operators, g.stations
    pos, wxyz = geometry.bone_poses(
        st.y_m, ops["u"] @ qr, ops["w"] @ qr, ops["du_dy"] @ qr, ops["dw_dy"] @ qr, qr[-1], scale
    )
    # bones at the nodes move by exactly the nodal (u, w); interior bones by Hermite
    nb = st.node_bone
    np.testing.assert_allclose(pos[nb, 0], scale * qr[0 : 4 * m.n_nodes : 4], atol=1e-12)
    np.testing.assert_allclose(pos[nb, 2], scale * qr[1 : 4 * m.n_nodes : 4], atol=1e-12)
    for b in range(len(st)):
        u, w = _hermite(m, st.y_m[b], qr)
        assert pos[b, 0] == pytest.approx(scale * u, abs=1e-12)
        assert pos[b, 2] == pytest.approx(scale * w, abs=1e-12)
    # the cross-section turns with the slope: θ about x, ψ about z
    t = geometry.quat_rotate(wxyz[nb], np.tile([0.0, 1.0, 0.0], (m.n_nodes, 1)))
    th, ps = scale * qr[2 : 4 * m.n_nodes : 4], scale * qr[3 : 4 * m.n_nodes : 4]
    np.testing.assert_allclose(t[:, 2] / t[:, 1], th, atol=1e-12)
    np.testing.assert_allclose(-t[:, 0] / t[:, 1], ps, atol=1e-12)
    # skinned vertices: each ring's centre on the Hermite curve, the ring rigidly turned
    for part in g.shaft:
        V = geometry.skin(part, pos, wxyz, st)
        gb = part.bones[part.vertex_bone]
        rest = part.vertices - np.stack([0 * gb, st.y_m[gb], 0 * gb], 1)
        moved = V - pos[gb]
        np.testing.assert_allclose(
            np.linalg.norm(moved, axis=1), np.linalg.norm(rest, axis=1), atol=1e-12
        )
        for b in np.unique(gb)[::5]:
            u, w = _hermite(m, st.y_m[b], qr)
            ring = gb == b
            c = (
                V[ring].mean(axis=0)
                if np.allclose(rest[ring].mean(axis=0), 0, atol=1e-12)
                else pos[b]
            )
            assert c[0] == pytest.approx(scale * u, abs=1e-9) and c[2] == pytest.approx(
                scale * w, abs=1e-9
            )
    # the collar (a disk at the collar node) follows its node's bone: translation and tilt
    assert g.disk_bones[[d.is_collar for d in g.disks].index(True)] == nb[m.collar_node]


def test_axial_translation_moves_every_bone(w501d):
    m, _, g = w501d
    st = g.stations
    z = np.zeros(len(st))
    pos, q = geometry.bone_poses(st.y_m, z, z, z, z, axial=2e-3, scale=10.0)
    np.testing.assert_allclose(pos[:, 1] - st.y_m, 0.02, atol=1e-12)
    np.testing.assert_allclose(q, np.tile([1.0, 0, 0, 0], (len(st), 1)), atol=1e-15)


def test_pad_placement_and_tilt_sign(w501d):
    """Pivot lines at the spec's pivot angles; β > 0 opens the leading edge (SPEC §3:
    h = cl/2 ± ... + β η), i.e. the face moves away from the collar where η > 0."""
    m, spec, g = w501d
    y_c = m.node_y_m[m.collar_node]
    for s, side in zip(g.pads, spec.sides, strict=True):
        np.testing.assert_allclose(s.pivot_angles_rad, side.pivot_angles())
        lines = s.pivot_lines()
        ang = np.arctan2(lines[:, 1, 2], lines[:, 1, 0])
        np.testing.assert_allclose(np.cos(ang - side.pivot_angles()), 1.0, atol=1e-12)
        beta = 1e-3
        pos, q = s.transforms(np.full(s.n_pads, beta))
        eta = 0.05
        r = 0.5 * (s.r_inner_m + s.r_outer_m)
        a = math.atan2(eta, r)
        face_pt = np.array(
            [[math.hypot(r, eta) * math.cos(a), 0.0, math.hypot(r, eta) * math.sin(a)]]
        )
        for k in range(s.n_pads):
            p = geometry.quat_rotate(q[k], face_pt)[0] + pos[k]
            film_change = (p[1] - s.face_y_m) * s.body_sign  # > 0: away from the collar
            assert film_change == pytest.approx(beta * eta, rel=1e-6)
            # and the point lies at angle phi_p + a around the axis
            assert math.atan2(p[2], p[0]) == pytest.approx(
                math.remainder(side.pivot_angles()[k] + a, 2 * math.pi), abs=1e-5
            )
        assert (s.face_y_m - y_c) * s.body_sign > 0


def test_follow_mode_and_exports(w501d):
    m, _, _ = w501d
    modes = modal_analysis(linear_system(m), n_modes=8)
    for k in (0, 3, 7):
        assert follow_mode(modes.shapes[k] * (0.3 - 2j), modes)[0] == k
    p = OperatingPoint(load_n=-1e3, speed_rad_s=m.speed_rad_s, modes=modes, coupled=False)
    d = json.loads(export.modes_json(p))
    assert len(d["modes"]) == 8 and d["modes"][2]["frequency_hz"] == pytest.approx(
        modes.frequency_hz[2]
    )
    assert len(d["modes"][0]["shape"]["u"]["re"]) == m.n_nodes
    rows = export.modes_csv(p).decode().strip().splitlines()
    assert rows[0].startswith("number,frequency_hz,h,direction") and len(rows) == 9
    e = json.loads(export.equilibrium_json(p))
    assert e["y_m"] is None and e["coupled"] is False
    assert AppModel(m, None, m.source).coupled is False


# --------------------------------------------------------------- thrust bearing view


def test_exploded_rings_face_the_camera_in_free_space(w501d):
    """Each ring turns its working face toward +x and sits in front of the collar rim, the
    direct ring toward -y and the reverse ring toward +y, apart from each other."""
    m, _, g = w501d
    y_c = m.node_y_m[m.collar_node]
    frames = geometry.exploded_frames(g.pads, y_c, g.collar.radius_m)
    spans = {}
    for s in g.pads:
        wxyz, t = frames[s.side]
        n = geometry.quat_rotate(wxyz, s.face_normal)[0]
        np.testing.assert_allclose(n, [1.0, 0.0, 0.0], atol=1e-12)
        pos, q = s.transforms(np.zeros(s.n_pads))
        V = np.concatenate(
            [geometry.quat_rotate(np.repeat(q[k : k + 1], len(s.vertices), 0), s.vertices) + pos[k]
             for k in range(s.n_pads)]
        )  # fmt: skip
        W = geometry.quat_rotate(np.repeat(wxyz[None], len(V), 0), V) + t
        assert W[:, 0].min() > g.collar.radius_m  # in front of the collar rim: free space
        spans[s.side] = (W[:, 1].min(), W[:, 1].max())
    assert spans["direct"][1] < y_c < spans["reverse"][0]


@pytest.mark.parametrize("exploded", [True, False])
def test_the_bearing_camera_never_enters_what_is_drawn(w501d, exploded):
    """The bearing view's dolly limit keeps the camera outside the sphere (about the orbit
    centre) that holds the thrust shaft, the collar and both pad rings; both rings are in
    the picture."""
    from unittest.mock import MagicMock

    from explorer.scene import SessionScene, project

    _, _, g = w501d
    sc = SessionScene(MagicMock(), g)
    sc.set_view("bearing")
    sc.show_pads(None, magnification=1000.0, tilt_exaggeration=20.0, exploded=exploded)
    pose = sc.bearing_pose(fov_rad=1.3, aspect=1.6)
    pts = sc.visible_points()
    rho = np.linalg.norm(pts - pose.look_at, axis=1).max()
    assert pose.min_orbit_distance_m > rho
    assert np.linalg.norm(pose.position - pose.look_at) >= pose.min_orbit_distance_m
    for s in g.pads:
        px, depth = project(sc.pad_centres_world(s.side), pose, 1.3, 1600, 1000)
        assert (depth > 0).all() and (px >= 0).all() and (px[:, 0] <= 1600).all()
        assert (px[:, 1] <= 1000).all()
    hidden = {i for i in range(len(g.shaft))} - set(g.collar_parts())
    assert hidden and all(sc.shaft[i].visible is False for i in hidden)
    assert all(h.visible is False for h in sc.housings)


def test_pressure_colour_scale_rounds_the_peak_up():
    from explorer.scene import PRESSURE_SCALE_MIN_PA, pressure_scale_pa

    class B:
        fields = ()

        def __init__(self, peak):
            self.peak = peak

        def peak_pressure_pa(self):
            return self.peak

    for peak, top in ((2.3e6, 5e6), (4.17e6, 5e6), (5e6, 5e6), (6e6, 1e7), (1.5e6, 2e6)):
        assert pressure_scale_pa(B(peak)) == pytest.approx(top)
    assert pressure_scale_pa(B(2e5)) == PRESSURE_SCALE_MIN_PA
    assert pressure_scale_pa(None) == PRESSURE_SCALE_MIN_PA


def test_pressure_field_lies_on_the_pad_face(w501d):
    _, spec, g = w501d
    s = g.pads[0]
    r = np.linspace(s.r_inner_m, s.r_outer_m, 5)
    th = np.linspace(0.0, s.arc_rad, 7)
    V, F = geometry.pressure_field_local(s, r, th)
    assert V.shape == (35, 3) and F.max() == 34
    np.testing.assert_allclose(np.hypot(V[:, 0], V[:, 2]), np.tile(r, 7), rtol=1e-12)
    np.testing.assert_allclose(V[:, 1], -s.body_sign * geometry.PRESSURE_LIFT_M)
    # the leading edge (theta 0) at the pivot angle f * arc from the pivot line
    a = np.arctan2(V[:5, 2], V[:5, 0])
    np.testing.assert_allclose(a, s.pivot_fraction * s.arc_rad)


# -------------------------------------------------------------- physical amplitudes


def test_amplitude_is_physical_at_the_collar(w501d):
    from explorer.motion import mode_motion, node_translations

    m, _, g = w501d
    modes = modal_analysis(linear_system(m), n_modes=8)
    c = m.collar_node
    for k in range(8):
        q = modes.shapes[k]
        mo = mode_motion(q, g.operators, m.n_nodes, 20e-6, collar_node=c, collar_radius_m=0.2)
        tr = np.abs(node_translations(q, m.n_nodes)).max(axis=1)
        scale = mo.amplitude_m / (tr[c] if mo.reference == "collar" else tr.max())
        assert mo.amplitude_m == pytest.approx(20e-6) and not mo.limited
        assert scale * tr.max() == pytest.approx(mo.peak_m)
        if mo.reference == "collar":
            assert scale * tr[c] == pytest.approx(20e-6)
        else:  # the collar near a node of this mode: the peak carries the amplitude
            assert tr[c] < 0.02 * tr.max() and mo.peak_m == pytest.approx(20e-6)


def test_the_collar_stays_between_its_pads(w501d):
    """An axial mode with collar tilt, asked at more than the film allows: the amplitude is
    limited so the collar rim keeps FILM_FRACTION of the smallest film, and drawn with films
    and displacements magnified alike the collar faces never reach the pad faces."""
    from explorer.motion import FILM_FRACTION, mode_motion, motion_pose, pad_gaps_m

    m, _, g = w501d
    c = m.collar_node
    r, t = g.collar.radius_m, g.collar.thickness_m
    q = np.zeros(m.n_dof, complex)
    q[-1] = 1.0  # axial
    q[4 * c + 2] = 0.4 + 0.2j  # theta per unit axial
    q[4 * c + 3] = -0.1  # psi
    h_min, h_pivot = 40e-6, 55e-6
    mo = mode_motion(q, g.operators, m.n_nodes, 500e-6, collar_node=c, collar_radius_m=r,
                     min_film_m=h_min)  # fmt: skip
    assert mo.limited and mo.amplitude_m < 500e-6
    assert mo.collar_excursion_m == pytest.approx(FILM_FRACTION * h_min)
    M = 2000.0
    gap = pad_gaps_m(np.full(3, h_pivot), 3, 0.0, M)[0]
    y_c = m.node_y_m[c]
    b = g.stations.node_bone[c]
    a = np.linspace(0, 2 * np.pi, 48, endpoint=False)
    rim = np.stack([r * np.cos(a), np.zeros_like(a), r * np.sin(a)], 1)
    reach = 0.0
    for phase in np.linspace(0, 2 * np.pi, 33):
        pos, wxyz = motion_pose(mo, g.stations.y_m, phase, M)
        for side in (-1, 1):
            face = rim + [0.0, side * t / 2, 0.0]
            y = (geometry.quat_rotate(np.repeat(wxyz[b : b + 1], len(face), 0), face) + pos[b])[
                :, 1
            ]
            assert (np.abs(y - y_c) < t / 2 + gap).all()
            reach = max(reach, np.abs(y - y_c).max() - t / 2)
    # the drawn collar really swings through most of its allowed share of the drawn film
    assert reach == pytest.approx(M * FILM_FRACTION * h_min, rel=0.05)
