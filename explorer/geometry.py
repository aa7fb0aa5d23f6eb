"""Scene geometry of the machine, built from the model files (numpy + trimesh, no viser).

Everything drawn comes from the rotor model (and its thrust-bearing spec): shaft sections
with their mass diameters, rigid disks sized from their mass and polar inertia, journal
bearing housings sized from the journal diameter, the thrust collar and its pads as annular
sectors. Frame: the model's own (Lalanne & Ferraris) — y along the shaft, x horizontal,
z vertical — which is also viser's world frame (+z up).

Bending. The shaft is one skinned tube per labelled region. Its bones sit at every node
and at interior stations of each element (at most ``BONE_SPACING_FRACTION`` of the rotor
length apart); each bone's pose is the element's cubic Hermite interpolation of the nodal
(w, θ) and (u, −ψ) at that station (translation, and the rotation that turns the axis onto
the interpolated tangent). Every ring of vertices is bound to the bone at its station
(weight 1), so each ring lands exactly on the Hermite curve. Blending two *nodal* bones
with Hermite weights would not: linear blend skinning is linear in the bone transforms and
gives ``N1·ξL·θ1`` where the beam has ``N2·θ1`` — an error up to L/8·θ, as large as drawing
straight segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import trimesh

from solver.model.rotor import RotorModel

BONE_SPACING_FRACTION = 1.0 / 48.0  # bone stations at most this share of the rotor length apart
RING_SEGMENTS = 32  # vertices around the shaft circumference
DISK_SEGMENTS = 48
HOUSING_INNER_FACTOR = 1.12  # journal housing bore radius / journal radius
HOUSING_OUTER_FACTOR = 1.9  # journal housing outer radius / journal radius
HOUSING_LENGTH_FACTOR = 0.9  # journal housing length / journal diameter
DISK_MIN_RADIUS_FACTOR = 1.06  # a disk at least this much larger than the shaft under it
COLLAR_THICKNESS_FRACTION = 0.3  # collar thickness / radius when no disk gives its mass
PAD_ARC_SEGMENTS = 10  # facets along a pad's arc
# Exploded bearing view: both pad rings are turned to face a camera on +x and set side by side
# in front of the collar, where nothing else is drawn in that view.
EXPLODE_GAP_FRACTION = 0.25  # gap between the two rings / the larger pad outer radius
EXPLODE_STANDOFF_FRACTION = 0.5  # ring faces this many collar radii in front of the collar rim
PRESSURE_LIFT_M = 1e-3  # pressure fields drawn this far in front of the pad faces
DEFAULT_DENSITY = 7850.0  # kg/m^3, disks when the neighbouring element has no material

REGION_COLOURS = {  # RGB by element label (first word matched); others get STEEL
    "turbine": (196, 124, 72),
    "combustor": (150, 150, 156),
    "compressor": (104, 146, 196),
    "thrust": (176, 180, 190),
    "coupling": (140, 140, 150),
    "generator": (74, 150, 96),
    "exciter": (206, 176, 64),
}
STEEL = (176, 180, 190)
DISK_COLOUR_SHADE = 0.82  # disks drawn a little darker than their region
COLLAR_COLOUR = (220, 80, 60)
HOUSING_COLOUR = (120, 170, 230)
HOUSING_OPACITY = 0.35


def region_colour(label: str) -> tuple[int, int, int]:
    lab = label.lower()
    for key, c in REGION_COLOURS.items():
        if lab.startswith(key) or f" {key}" in lab or lab.endswith(key):
            if key == "turbine" and "end" in lab:  # "turbine-end shaft" is plain shaft
                continue
            return c
    return STEEL


# ------------------------------------------------------------------------ bone stations


@dataclass(frozen=True)
class BoneStations:
    """Stations along the shaft where bones sit. Arrays (n_bones,).

    ``element`` and ``xi`` locate each station for the Hermite interpolation (ξ in [0, 1]
    along the element); ``node_bone[i]`` is the bone at node i.
    """

    element: np.ndarray
    xi: np.ndarray
    y_m: np.ndarray
    node_bone: np.ndarray

    def __len__(self) -> int:
        return self.y_m.size


def bone_stations(model: RotorModel, spacing_m: float | None = None) -> BoneStations:
    """Bones at every node and at evenly spaced interior stations of each element."""
    spacing = model.length_m * BONE_SPACING_FRACTION if spacing_m is None else spacing_m
    ys = model.node_y_m
    el, xi, y, node_bone = [], [], [], []
    for e, elem in enumerate(model.elements):
        n_sub = max(1, math.ceil(elem.length_m / spacing - 1e-9))
        node_bone.append(len(y))
        for k in range(n_sub):
            el.append(e)
            xi.append(k / n_sub)
            y.append(ys[e] + elem.length_m * k / n_sub)
    node_bone.append(len(y))
    el.append(len(model.elements) - 1)
    xi.append(1.0)
    y.append(ys[-1])
    return BoneStations(np.array(el), np.array(xi), np.array(y), np.array(node_bone))


def hermite_operators(model: RotorModel, st: BoneStations) -> dict[str, np.ndarray]:
    """Matrices (n_bones, n_dof) mapping a shape q to values at the bone stations.

    Keys ``u``, ``w`` (translations), ``du_dy``, ``dw_dy`` (slopes). Cubic Hermite shape
    functions of each element (Lalanne & Ferraris §2.3): in the plane (w, θ)
    ``w(ξ) = N1 w1 + N2 θ1 + N3 w2 + N4 θ2`` with ``N1 = 1 − 3ξ² + 2ξ³``,
    ``N2 = L(ξ − 2ξ² + ξ³)``, ``N3 = 3ξ² − 2ξ³``, ``N4 = L(ξ³ − ξ²)``; the plane (u, ψ)
    is the same in (u, −ψ) since ψ = −∂u/∂y.
    """
    n_dof = model.n_dof
    nb = len(st)
    L = np.array([model.elements[e].length_m for e in st.element])
    x = st.xi
    N = np.stack(
        [
            1 - 3 * x**2 + 2 * x**3,
            L * (x - 2 * x**2 + x**3),
            3 * x**2 - 2 * x**3,
            L * (x**3 - x**2),
        ],
        1,
    )
    dN = np.stack(
        [(-6 * x + 6 * x**2) / L, 1 - 4 * x + 3 * x**2, (6 * x - 6 * x**2) / L, 3 * x**2 - 2 * x], 1
    )
    ops = {k: np.zeros((nb, n_dof)) for k in ("u", "w", "du_dy", "dw_dy")}
    rows = np.arange(nb)
    a = 4 * st.element  # first DOF of the element's left node
    b = a + 4
    for key, dofs, signs in (
        ("w", (a + 1, a + 2, b + 1, b + 2), (1, 1, 1, 1)),
        ("u", (a + 0, a + 3, b + 0, b + 3), (1, -1, 1, -1)),
    ):
        for j in range(4):
            ops[key][rows, dofs[j]] += signs[j] * N[:, j]
            ops[f"d{key}_dy"][rows, dofs[j]] += signs[j] * dN[:, j]
    return ops


def swing_quaternions(du_dy: np.ndarray, dw_dy: np.ndarray) -> np.ndarray:
    """wxyz (n, 4) of the rotations taking +y onto the tangents ``(du/dy, 1, dw/dy)``.

    The shortest-arc rotation (no twist about the axis): for small slopes it is a rotation
    θ = dw/dy about x and ψ = −du/dy about z (SPEC §2 sign convention).
    """
    t = np.stack([du_dy, np.ones_like(du_dy), dw_dy], 1)
    t /= np.linalg.norm(t, axis=1, keepdims=True)
    q = np.stack([1.0 + t[:, 1], t[:, 2], np.zeros_like(du_dy), -t[:, 0]], 1)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def bone_poses(
    y_m: np.ndarray,
    u: np.ndarray,
    w: np.ndarray,
    du_dy: np.ndarray,
    dw_dy: np.ndarray,
    axial: float,
    scale: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Bone positions (n, 3) and wxyz (n, 4) for real displacements at the stations,
    magnified by ``scale`` (the axial rigid translation too)."""
    pos = np.stack([scale * u, y_m + scale * axial, scale * w], 1)
    return pos, swing_quaternions(scale * du_dy, scale * dw_dy)


def quat_rotate(wxyz: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors v (n, 3) by unit quaternions wxyz (n, 4) (or one of each)."""
    wxyz = np.atleast_2d(wxyz)
    v = np.atleast_2d(v)
    s, r = wxyz[:, :1], wxyz[:, 1:]
    t = 2.0 * np.cross(r, v)
    return v + s * t + np.cross(r, t)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of wxyz quaternions (broadcast over leading axes)."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, float), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, float), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def axis_angle(axis: tuple[float, float, float], angle: np.ndarray) -> np.ndarray:
    angle = np.asarray(angle, float)
    h = 0.5 * angle
    ax = np.asarray(axis, float)
    return np.concatenate([np.cos(h)[..., None], np.sin(h)[..., None] * ax], -1)


# ------------------------------------------------------------------------ shaft meshes


@dataclass(frozen=True)
class SkinnedPart:
    """One skinned tube: vertices (V, 3) in the rest pose, faces (F, 3), the global bone
    indices it uses (B,), and ``vertex_bone`` (V,) the local bone of each vertex."""

    name: str
    label: str
    colour: tuple[int, int, int]
    vertices: np.ndarray
    faces: np.ndarray
    bones: np.ndarray
    vertex_bone: np.ndarray

    @property
    def skin_weights(self) -> np.ndarray:
        """(V, B) one-hot: each ring follows the bone at its station."""
        W = np.zeros((self.vertices.shape[0], self.bones.size), np.float32)
        W[np.arange(W.shape[0]), self.vertex_bone] = 1.0
        return W


def _ring(y: float, r: float, n: int = RING_SEGMENTS) -> np.ndarray:
    a = 2 * np.pi * np.arange(n) / n
    return np.stack([r * np.cos(a), np.full(n, y), r * np.sin(a)], 1)


class _TubeBuilder:
    def __init__(self) -> None:
        self.v: list[np.ndarray] = []
        self.f: list[np.ndarray] = []
        self.b: list[np.ndarray] = []
        self.n = 0

    def strip(self, rings: list[tuple[float, float, int]]) -> None:
        """Connect consecutive rings (y, r, bone) with quads."""
        m = RING_SEGMENTS
        start = self.n
        for y, r, bone in rings:
            self.v.append(_ring(y, r))
            self.b.append(np.full(m, bone))
            self.n += m
        j = np.arange(m)
        k = (j + 1) % m
        for i in range(len(rings) - 1):
            p, q = start + i * m, start + (i + 1) * m
            self.f.append(np.stack([p + j, q + j, q + k], 1))
            self.f.append(np.stack([p + j, q + k, p + k], 1))

    def cap(self, y: float, r: float, bone: int) -> None:
        """A flat disk closing the tube at station y."""
        m = RING_SEGMENTS
        c = self.n
        self.v.append(np.array([[0.0, y, 0.0]]))
        self.v.append(_ring(y, r))
        self.b.append(np.full(m + 1, bone))
        self.n += m + 1
        j = np.arange(m)
        self.f.append(np.stack([np.full(m, c), c + 1 + j, c + 1 + (j + 1) % m], 1))

    def build(self):
        return np.concatenate(self.v), np.concatenate(self.f), np.concatenate(self.b)


def label_runs(model: RotorModel) -> list[tuple[str, int, int]]:
    """Contiguous element runs of one label: (label, first element, last element + 1)."""
    runs: list[tuple[str, int, int]] = []
    for e, elem in enumerate(model.elements):
        lab = elem.label or "shaft"
        if runs and runs[-1][0] == lab:
            runs[-1] = (lab, runs[-1][1], e + 1)
        else:
            runs.append((lab, e, e + 1))
    return runs


def shaft_parts(model: RotorModel, st: BoneStations) -> list[SkinnedPart]:
    """One skinned tube per label run: outer surfaces at the mass diameters, flat annular
    faces at diameter steps, end caps."""
    parts = []
    for idx, (label, e0, e1) in enumerate(label_runs(model)):
        tb = _TubeBuilder()
        prev_r = 0.0
        for e in range(e0, e1):
            r = 0.5 * model.elements[e].od_m
            sel = np.flatnonzero(st.element == e)
            bones = list(sel)
            if st.node_bone[e + 1] not in bones:
                bones.append(int(st.node_bone[e + 1]))
            b0 = int(st.node_bone[e])
            if e == e0:
                tb.cap(st.y_m[b0], r, b0)
            elif not math.isclose(r, prev_r, rel_tol=1e-9):
                tb.strip([(st.y_m[b0], prev_r, b0), (st.y_m[b0], r, b0)])  # step face
            tb.strip([(st.y_m[b], r, int(b)) for b in bones])
            prev_r = r
        bl = int(st.node_bone[e1])
        tb.cap(st.y_m[bl], prev_r, bl)
        V, F, B = tb.build()
        used, local = np.unique(B, return_inverse=True)
        parts.append(
            SkinnedPart(
                name=f"shaft_{idx:02d}",
                label=label,
                colour=region_colour(label),
                vertices=V,
                faces=F,
                bones=used,
                vertex_bone=local,
            )
        )
    return parts


def skin(
    part: SkinnedPart, positions: np.ndarray, wxyzs: np.ndarray, st: BoneStations
) -> np.ndarray:
    """Vertices of a part under bone poses (global arrays (n_bones, 3), (n_bones, 4)):
    what the browser's linear-blend skinning computes (rest pose: bone at (0, y, 0),
    identity orientation)."""
    g = part.bones[part.vertex_bone]
    rest = np.stack([np.zeros(g.size), st.y_m[g], np.zeros(g.size)], 1)
    return positions[g] + quat_rotate(wxyzs[g], part.vertices - rest)


# ------------------------------------------------------------------------ disks, housings


@dataclass(frozen=True)
class DiskGeometry:
    node: int
    name: str
    radius_m: float
    thickness_m: float
    colour: tuple[int, int, int]
    is_collar: bool = False


def _shaft_radius_at(model: RotorModel, node: int) -> float:
    els = [model.elements[e] for e in (node - 1, node) if 0 <= e < len(model.elements)]
    return max(0.5 * e.od_m for e in els)


def _density_at(model: RotorModel, node: int) -> float:
    e = min(node, len(model.elements) - 1)
    return model.elements[e].material.rho_kg_m3 or DEFAULT_DENSITY


def _max_thickness_at(model: RotorModel, node: int) -> float:
    els = [model.elements[e] for e in (node - 1, node) if 0 <= e < len(model.elements)]
    return 2.0 * min(e.length_m for e in els)


def disk_geometries(model: RotorModel, collar_radius_m: float | None = None) -> list[DiskGeometry]:
    """Rigid disks as solid annuli: radius from ``Ip = m r²/2``, thickness from the mass of
    the annulus over the shaft. The disk at the collar node (or a disk added there when the
    model has a thrust collar) takes the thrust bearing's collar radius."""
    labels = [e.label or "shaft" for e in model.elements]
    out = []
    collar = model.collar_node
    have_collar = False
    for d in model.disks:
        r_s = _shaft_radius_at(model, d.node)
        is_collar = collar is not None and d.node == collar and not have_collar
        if is_collar and collar_radius_m is not None:
            r = collar_radius_m
        elif d.mass_kg > 0 and d.Ip_kg_m2 > 0:
            r = math.sqrt(2.0 * d.Ip_kg_m2 / d.mass_kg)
        else:
            r = 2.0 * r_s
        r = max(r, DISK_MIN_RADIUS_FACTOR * r_s)
        area = math.pi * (r * r - r_s * r_s)
        t = d.mass_kg / (_density_at(model, d.node) * area) if d.mass_kg > 0 else 0.1 * r
        t = float(np.clip(t, 0.02 * r, _max_thickness_at(model, d.node)))
        lab = labels[min(d.node, len(labels) - 1)]
        colour = (
            COLLAR_COLOUR
            if is_collar
            else tuple(int(DISK_COLOUR_SHADE * c) for c in region_colour(lab))
        )
        out.append(DiskGeometry(d.node, d.name or f"disk {d.node}", r, t, colour, is_collar))
        have_collar |= is_collar
    if collar is not None and not have_collar:
        r_s = _shaft_radius_at(model, collar)
        r = collar_radius_m if collar_radius_m is not None else 1.6 * r_s
        out.append(
            DiskGeometry(
                collar, "thrust collar", r, COLLAR_THICKNESS_FRACTION * r, COLLAR_COLOUR, True
            )
        )
    return out


def unit_cylinder_y(segments: int = DISK_SEGMENTS) -> trimesh.Trimesh:
    """Cylinder of radius 1 and height 1 along y, centred at the origin."""
    m = trimesh.creation.cylinder(radius=1.0, height=1.0, sections=segments)
    m.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
    return m


@dataclass(frozen=True)
class HousingGeometry:
    name: str
    node: int
    y_m: float
    mesh: trimesh.Trimesh  # in world coordinates


def housing_geometries(model: RotorModel) -> list[HousingGeometry]:
    """Journal bearing housings: annular cylinders around the journal at each bearing node."""
    out = []
    ys = model.node_y_m
    for b in model.bearings:
        r = _shaft_radius_at(model, b.node)
        length = HOUSING_LENGTH_FACTOR * 2 * r
        m = trimesh.creation.annulus(
            r_min=HOUSING_INNER_FACTOR * r,
            r_max=HOUSING_OUTER_FACTOR * r,
            height=length,
            sections=48,
        )
        m.apply_transform(trimesh.transformations.rotation_matrix(-np.pi / 2, [1, 0, 0]))
        m.apply_translation([0.0, ys[b.node], 0.0])
        out.append(HousingGeometry(b.name, b.node, float(ys[b.node]), m))
    return out


# ------------------------------------------------------------------------ thrust bearing


@dataclass(frozen=True)
class PadSideGeometry:
    """One side's pads: a canonical annular-sector prism and the per-pad placement.

    Canonical frame: the pivot line along +x, the pad's in-plane normal coordinate
    η (positive toward the leading edge) along +z, the working face at y = 0 and the pad
    body toward ``body_sign`` · y (−1 direct side, on the −y face of the collar).
    """

    side: str
    n_pads: int
    vertices: np.ndarray
    faces: np.ndarray
    pivot_angles_rad: np.ndarray  # (n,)
    face_y_m: float  # world y of the working faces
    body_sign: int
    r_inner_m: float
    r_outer_m: float
    thickness_m: float
    arc_rad: float
    pivot_fraction: float
    rest_gap_m: float = 0.0  # film gap at the rest position (cl/2: collar centred)

    def offset_for_gap(self, gap_m: np.ndarray | float) -> np.ndarray:
        """Offsets (away from the collar) that put the pad faces ``gap_m`` from the collar
        face at rest: a film drawn magnified is a pad drawn farther away."""
        return np.asarray(gap_m, float) - self.rest_gap_m

    @property
    def face_normal(self) -> np.ndarray:
        """Unit normal of the working faces, toward the collar (world, rest pose)."""
        return np.array([0.0, -float(self.body_sign), 0.0])

    @property
    def tilt_sign(self) -> int:
        """Rotation about the pivot line per unit tilt β (β > 0 opens the leading edge:
        the face moves away from the collar at η > 0)."""
        return 1 if self.side == "direct" else -1

    def transforms(self, tilt_rad: np.ndarray, exaggeration: float = 1.0, offset_m: float = 0.0):
        """Instance positions (n, 3) and wxyz (n, 4): ``R_y(−φ_p) R_x(s β)``, translated
        to the face plane (moved ``offset_m`` away from the collar for an exploded view)."""
        beta = exaggeration * np.asarray(tilt_rad, float) * self.tilt_sign
        q_tilt = axis_angle((1.0, 0.0, 0.0), beta)
        q_rot = axis_angle((0.0, 1.0, 0.0), -self.pivot_angles_rad)
        wxyz = quat_multiply(q_rot, q_tilt)
        pos = np.zeros((self.n_pads, 3))
        pos[:, 1] = self.face_y_m + self.body_sign * offset_m
        return pos, wxyz

    def pivot_lines(self, offset_m: np.ndarray | float = 0.0) -> np.ndarray:
        """(n, 2, 3) pivot lines on the pads' back faces (slightly proud of them)."""
        off = np.broadcast_to(np.asarray(offset_m, float), (self.n_pads,))
        y = self.face_y_m + self.body_sign * (off + 1.02 * self.thickness_m)
        c, s = np.cos(self.pivot_angles_rad), np.sin(self.pivot_angles_rad)
        r0, r1 = self.r_inner_m, self.r_outer_m
        p0 = np.stack([r0 * c, np.full_like(c, y), r0 * s], 1)
        p1 = np.stack([r1 * c, np.full_like(c, y), r1 * s], 1)
        return np.stack([p0, p1], 1)


def sector_prism(
    r0: float, r1: float, a0: float, a1: float, y0: float, y1: float, n: int = PAD_ARC_SEGMENTS
):
    """Closed annular-sector prism: angles a (from +x toward +z) in [a0, a1], y in [y0, y1]."""
    a = np.linspace(a0, a1, n + 1)
    verts = []
    for y in (y0, y1):
        for r in (r0, r1):
            verts.append(np.stack([r * np.cos(a), np.full_like(a, y), r * np.sin(a)], 1))
    V = np.concatenate(verts)  # blocks: (y0,r0), (y0,r1), (y1,r0), (y1,r1), each n+1
    m = n + 1
    blk = lambda k, i: k * m + i
    F = []
    for i in range(n):
        for ka, kb in ((0, 1), (3, 2), (1, 3), (2, 0)):  # y0 face, y1 face, outer, inner
            F += [
                [blk(ka, i), blk(kb, i), blk(kb, i + 1)],
                [blk(ka, i), blk(kb, i + 1), blk(ka, i + 1)],
            ]
    for i in (0, n):  # radial end faces
        F += [[blk(0, i), blk(1, i), blk(3, i)], [blk(0, i), blk(3, i), blk(2, i)]]
    return V, np.array(F)


def pad_geometries(model: RotorModel, spec, collar: DiskGeometry) -> list[PadSideGeometry]:
    """Pads of both sides around the collar (``spec`` a ThrustBearingSpec)."""
    y_c = float(model.node_y_m[collar.node])
    out = []
    for side in spec.sides:
        sign = -1 if side.side == "direct" else 1  # pads on the collar's -y / +y face
        face = y_c + sign * (0.5 * collar.thickness_m + 0.5 * spec.clearance_m)
        f = side.pivot_fraction
        a0, a1 = (f - 1.0) * side.arc_rad, f * side.arc_rad
        y_body = sign * side.thickness_m
        V, F = sector_prism(
            side.r_inner_m, side.r_outer_m, a0, a1, min(0.0, y_body), max(0.0, y_body)
        )
        # canonical frame has η along +z: sector angle a (from +x toward +z) gives z = r sin a
        out.append(
            PadSideGeometry(
                side=side.side,
                n_pads=side.n_pads,
                vertices=V,
                faces=F,
                pivot_angles_rad=np.asarray(side.pivot_angles(), float),
                face_y_m=face,
                body_sign=sign,
                r_inner_m=side.r_inner_m,
                r_outer_m=side.r_outer_m,
                thickness_m=side.thickness_m,
                arc_rad=side.arc_rad,
                pivot_fraction=f,
                rest_gap_m=0.5 * spec.clearance_m,
            )
        )
    return out


def exploded_frames(
    pads: list[PadSideGeometry], collar_y_m: float, collar_radius_m: float
) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """``T_world_ring`` (wxyz (4,), position (3,)) of each pad ring in the exploded view.

    Each ring turns about the vertical (z) axis so that its working face looks toward +x
    (direct: +y → +x, reverse: −y → +x); the faces lie in the plane ``x = x_free``, in front
    of the collar rim by ``EXPLODE_STANDOFF_FRACTION`` collar radii plus the pad thickness;
    the direct ring sits toward −y and the reverse ring toward +y of the collar (their sides
    of it), ``EXPLODE_GAP_FRACTION`` of the larger outer radius apart. A rigid motion of the
    whole ring: tilts, films and pressure fields keep their meaning."""
    if not pads:
        return {}
    r_max = max(s.r_outer_m for s in pads)
    gap = EXPLODE_GAP_FRACTION * r_max
    x_free = collar_radius_m * (1.0 + EXPLODE_STANDOFF_FRACTION) + max(s.thickness_m for s in pads)
    out = {}
    for s in pads:
        wxyz = axis_angle((0.0, 0.0, 1.0), np.array(0.5 * np.pi * s.body_sign))
        centre = np.array([x_free, collar_y_m + s.body_sign * (0.5 * gap + s.r_outer_m), 0.0])
        position = centre - quat_rotate(wxyz, np.array([0.0, s.face_y_m, 0.0]))[0]
        out[s.side] = (wxyz, position)
    return out


def pressure_field_local(
    side: PadSideGeometry, r_m: np.ndarray, theta_rad: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and two-sided faces (F, 3) of one pad's pressure field in the pad's
    canonical frame (``transforms`` places it): the solver's node grid ``r_m`` (n_r+1,) ×
    ``theta_rad`` (n_t+1,) from the leading edge, ``PRESSURE_LIFT_M`` in front of the face.
    Vertex k of the grid is node ``(k // (n_r+1), k % (n_r+1))`` of the pressure field."""
    a = side.pivot_fraction * side.arc_rad - np.asarray(theta_rad, float)  # from the pivot
    R, A = np.meshgrid(np.asarray(r_m, float), a)  # (n_t+1, n_r+1)
    lift = -side.body_sign * PRESSURE_LIFT_M
    V = np.stack([R * np.cos(A), np.full_like(R, lift), R * np.sin(A)], -1).reshape(-1, 3)
    nt, nr = R.shape
    idx = np.arange(nt * nr).reshape(nt, nr)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], -1).reshape(-1, 4)
    tri = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    return V, np.concatenate([tri, tri[:, ::-1]])


# ------------------------------------------------------------------------ the whole scene


@dataclass(frozen=True)
class Label:
    name: str
    text: str
    position: tuple[float, float, float]


@dataclass(frozen=True)
class MachineGeometry:
    """Everything static the scene needs, derived from the model."""

    stations: BoneStations
    operators: dict[str, np.ndarray]
    shaft: list[SkinnedPart]
    disks: list[DiskGeometry]
    housings: list[HousingGeometry]
    pads: list[PadSideGeometry]
    labels: list[Label]
    length_m: float
    max_radius_m: float

    @property
    def collar(self) -> DiskGeometry | None:
        return next((d for d in self.disks if d.is_collar), None)

    @property
    def disk_bones(self) -> np.ndarray:
        return self.stations.node_bone[[d.node for d in self.disks]]

    def pad_slices(self) -> dict[str, slice]:
        """Rows of each side in the solver's per-pad arrays (direct, then reverse)."""
        out, i0 = {}, 0
        for s in self.pads:
            out[s.side] = slice(i0, i0 + s.n_pads)
            i0 += s.n_pads
        return out

    def collar_parts(self) -> list[int]:
        """Indices of the shaft parts that carry the collar's node (the thrust region)."""
        c = self.collar
        if c is None:
            return []
        b = self.stations.node_bone[c.node]
        return [i for i, p in enumerate(self.shaft) if b in p.bones]

    def bounds(self) -> np.ndarray:
        """(2, 3) axis-aligned bounds of every drawn part in the rest pose."""
        pts = [p.vertices for p in self.shaft] + [h.mesh.vertices for h in self.housings]
        ys = self.stations.y_m[self.stations.node_bone]
        for d in self.disks:
            y = ys[d.node]
            pts.append(
                np.array(
                    [
                        [-d.radius_m, y - d.thickness_m / 2, -d.radius_m],
                        [d.radius_m, y + d.thickness_m / 2, d.radius_m],
                    ]
                )
            )
        for s in self.pads:
            pos, q = s.transforms(np.zeros(s.n_pads))
            for k in range(s.n_pads):
                pts.append(
                    quat_rotate(np.repeat(q[k : k + 1], len(s.vertices), 0), s.vertices) + pos[k]
                )
        P = np.concatenate(pts)
        return np.stack([P.min(0), P.max(0)])


def build_geometry(model: RotorModel, thrust_spec=None) -> MachineGeometry:
    """All scene geometry of a rotor model (and its thrust bearing spec, if any)."""
    st = bone_stations(model)
    shaft = shaft_parts(model, st)
    collar_r = thrust_spec.collar_outer_radius_m if thrust_spec is not None else None
    disks = disk_geometries(model, collar_r)
    housings = housing_geometries(model)
    collar = next((d for d in disks if d.is_collar), None)
    pads = (
        pad_geometries(model, thrust_spec, collar)
        if (thrust_spec is not None and collar is not None)
        else []
    )
    ys = model.node_y_m
    r_max = max(0.5 * e.od_m for e in model.elements)
    r_max = max([r_max] + [d.radius_m for d in disks])
    labels = []
    for h in housings:
        r = HOUSING_OUTER_FACTOR * _shaft_radius_at(model, h.node)
        labels.append(Label(f"brg_{h.name}", h.name, (0.0, h.y_m, r * 1.15)))
    if collar is not None:
        labels.append(
            Label("thrust", "thrust bearing", (0.0, float(ys[collar.node]), collar.radius_m * 1.6))
        )
    for k, u in enumerate(model.unbalances):
        r = _shaft_radius_at(model, u.node)
        text = f"unbalance {u.name + ' ' if u.name else ''}{u.me_kg_m:g} kg·m"
        labels.append(
            Label(f"unbalance_{k}", text, (0.0, float(ys[u.node]), -1.6 * max(r, 0.5 * r_max)))
        )
    return MachineGeometry(
        stations=st,
        operators=hermite_operators(model, st),
        shaft=shaft,
        disks=disks,
        housings=housings,
        pads=pads,
        labels=labels,
        length_m=model.length_m,
        max_radius_m=r_max,
    )
