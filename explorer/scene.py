"""One tab's 3D scene: the machine built from :mod:`explorer.geometry` in ``client.scene``.

Each browser tab gets its own nodes, so what one tab shows (mode, load, view) never moves
another's. Per animation frame only bone poses and the disks' batched poses are sent (see
``shared/VISER_NOTES.md``); pads, pivot lines and pressure fields change only when the point
or a view setting changes. Scene tree:

- ``/rotor/shaft_NN`` skinned tubes, ``/rotor/disks`` (batched), ``/rotor/collar``;
- ``/housings/<name>``, ``/labels/<name>``, ``/floor``;
- ``/thrust/<side>`` one frame per pad ring (identity, or the exploded layout of
  :func:`explorer.geometry.exploded_frames`) holding ``pads`` (batched, coloured by mean
  pad pressure), ``pivots``, ``pressure/NN`` (one field per pad, vertex colours), ``label``.

Two views: *machine* (everything) and *bearing* (only the thrust region of the shaft, the
collar and the pads; the camera in front of the pad faces, its orbit centre at the rings and
its dolly limited so that it never enters what is drawn).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from explorer.geometry import (
    HOUSING_COLOUR,
    HOUSING_OPACITY,
    MachineGeometry,
    exploded_frames,
    pressure_field_local,
    quat_rotate,
    unit_cylinder_y,
)
from explorer.motion import pad_gaps_m

PRESSURE_SCALE_MIN_PA = 1e6  # colour map top at least this (the film of a light load is dim)
PRESSURE_SCALE_STEPS = (1.0, 2.0, 5.0)  # colour map top: the point's peak rounded up to these
COLOUR_MAP = "inferno"
COLOUR_RANGE = (0.1, 0.95)  # part of the colour map used (its ends are near black / white)
DEFAULT_PAD_TILT_EXAGGERATION = 20.0  # pad tilts (~3 mrad) magnified to be visible
DEFAULT_FOV_RAD = 75.0 * math.pi / 180.0  # viser's default vertical field of view
BEARING_FIT_MARGIN = 1.35  # bearing view: distance = this × the distance that fits the rings
ORBIT_CLEARANCE = 1.1  # bearing view: dolly limit = this × the radius of what is drawn
MACHINE_MIN_ORBIT_M = 0.05
VISIBLE_WIDTH_FRACTION = 0.65  # share of the page width the GUI panel leaves to the scene
PANEL_SHIFT = 0.22  # bearing view: orbit centre this share of the width right of the middle
PICK_LABEL_LIFT_M = 0.01
# viser's built-in environment map (an HDRI image) keeps software WebGL (SwiftShader, a
# browser without GPU) at ~1 render frame/s even for a page with one mesh, against ~40 without
# it (docs/explorer.md, "Page load and frame rate"): the scene is lit by viser's two default
# directional lights (without shadow maps: nothing here casts a shadow) and this hemisphere
# light in place of the environment's ambient part.
HEMISPHERE_LIGHT = {"sky_color": (255, 255, 255), "ground_color": (120, 120, 130),
                    "intensity": 1.6}  # fmt: skip
BEARING_DIRECTION = {  # camera direction from the orbit centre (toward the camera)
    True: np.array([1.0, 0.0, 0.3]),  # exploded: nearly square onto the ring faces
    False: np.array([1.0, 0.0, 0.45]),  # pads on the collar: from the side, both rings' faces
}


def pressure_scale_pa(bearing) -> float:
    """Top of the pressure colour map for a bearing result: its peak pressure rounded up to
    1, 2 or 5 × 10^k Pa, at least ``PRESSURE_SCALE_MIN_PA`` (the colour bar says which)."""
    if bearing is None or bearing.fields is None:
        return PRESSURE_SCALE_MIN_PA
    peak = max(bearing.peak_pressure_pa(), PRESSURE_SCALE_MIN_PA)
    e = 10.0 ** math.floor(math.log10(peak))
    return next(k * e for k in (*PRESSURE_SCALE_STEPS, 10.0) if k * e >= peak * (1 - 1e-12))


def pressure_colours(p_pa: np.ndarray, scale_pa: float = PRESSURE_SCALE_MIN_PA) -> np.ndarray:
    """RGB uint8 (..., 3) of pressures (Pa): the colour bar's map, clipped at ``scale_pa``."""
    from matplotlib import colormaps

    lo, hi = COLOUR_RANGE
    t = np.clip(np.asarray(p_pa, float) / scale_pa, 0.0, 1.0)
    return (255 * colormaps[COLOUR_MAP](lo + (hi - lo) * t)[..., :3]).astype(np.uint8)


@dataclass(frozen=True)
class CameraPose:
    """Where a view puts the camera: position, orbit centre (look-at), up, dolly limit."""

    position: np.ndarray
    look_at: np.ndarray
    up: np.ndarray
    min_orbit_distance_m: float


def machine_camera(geom: MachineGeometry) -> CameraPose:
    """The whole machine, obliquely, the orbit centre on the axis right of the middle (the
    GUI panel covers the right of the page)."""
    L = geom.length_m
    look = np.array([0.0, 0.58 * L, 0.0])
    d = np.array([1.0, -0.32, 0.42])
    return CameraPose(
        look + 0.78 * L * d / np.linalg.norm(d), look, np.array([0.0, 0.0, 1.0]),
        MACHINE_MIN_ORBIT_M,
    )  # fmt: skip


def fit_distance(width_m: float, height_m: float, fov_rad: float, aspect: float) -> float:
    """Camera distance at which a ``width × height`` patch fills the view."""
    t = math.tan(0.5 * fov_rad)
    return max(0.5 * height_m / t, 0.5 * width_m / (t * max(aspect, 1e-3)))


def bearing_camera(
    look_at: np.ndarray,
    points: np.ndarray,
    extent_m: tuple[float, float],
    exploded: bool,
    fov_rad: float = DEFAULT_FOV_RAD,
    aspect: float = 1.6,
) -> CameraPose:
    """Bearing view: ``points`` (N, 3) everything drawn in that view, ``extent_m`` the
    (width along y, height along z) to fit. The dolly limit keeps the camera outside the
    sphere around the orbit centre that holds every drawn point, so no orbit or zoom puts
    it inside the shaft, the collar or a pad."""
    rho = float(np.linalg.norm(points - look_at, axis=1).max())
    d = BEARING_DIRECTION[exploded]
    fit = fit_distance(*extent_m, fov_rad, VISIBLE_WIDTH_FRACTION * aspect)
    dist = max(BEARING_FIT_MARGIN * fit, 1.25 * rho)
    return CameraPose(
        look_at + dist * d / np.linalg.norm(d), look_at, np.array([0.0, 0.0, 1.0]),
        ORBIT_CLEARANCE * rho,
    )  # fmt: skip


def project(
    points: np.ndarray, camera: CameraPose, fov_rad: float, width: int, height: int
) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (N, 2) (x right, y down) of world points in a pinhole view of
    vertical field of view ``fov_rad``, and their depth (N,) along the view direction."""
    f = camera.look_at - camera.position
    f = f / np.linalg.norm(f)
    r = np.cross(f, camera.up)
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    d = np.asarray(points, float) - camera.position
    z = d @ f
    k = 0.5 * height / math.tan(0.5 * fov_rad)
    px = np.stack([0.5 * width + k * (d @ r) / z, 0.5 * height - k * (d @ u) / z], 1)
    return px, z


def apply_camera(camera, pose: CameraPose) -> None:
    """Set a viser camera (``client.camera`` or ``server.initial_camera``) to a pose."""
    if hasattr(camera, "min_orbit_distance"):
        camera.min_orbit_distance = pose.min_orbit_distance_m
    camera.up_direction = pose.up
    camera.position = pose.position
    camera.look_at = pose.look_at


def configure_lighting(api) -> None:
    """Light a scene (``client.scene`` or ``server.scene``) without viser's environment map,
    which software WebGL renders at ~1 frame/s (see :data:`HEMISPHERE_LIGHT`)."""
    api.configure_environment_map(None)
    api.configure_default_lights(True, cast_shadow=False)
    api.add_light_hemisphere("/lights/hemisphere", **HEMISPHERE_LIGHT)


class SessionScene:
    """The nodes of one tab's scene and their updates (``api``: a ``client.scene``)."""

    def __init__(self, api, geom: MachineGeometry, atomic: Callable[[], object] | None = None):
        self.api = api
        self.geom = geom
        self.atomic = atomic if atomic is not None else contextlib.nullcontext
        self.view = "machine"
        self.exploded = False
        self._bearing_id: int | None = None  # the bearing result whose fields are drawn
        self._scale_id: int | None = None  # the one the colour scale was set for
        self.pressure_scale_pa = PRESSURE_SCALE_MIN_PA
        self._pick_cb: Callable[[str, int], None] | None = None
        api.set_up_direction("+z")
        configure_lighting(api)
        self._build()

    # ------------------------------------------------------------------------ building

    def _build(self) -> None:
        sc, g = self.api, self.geom
        st = g.stations
        rest_pos = np.stack([np.zeros(len(st)), st.y_m, np.zeros(len(st))], 1)
        rest_q = np.tile([1.0, 0.0, 0.0, 0.0], (len(st), 1))
        self.shaft = []
        for part in g.shaft:
            self.shaft.append(
                sc.add_mesh_skinned(
                    f"/rotor/{part.name}",
                    part.vertices,
                    part.faces,
                    bone_wxyzs=rest_q[part.bones],
                    bone_positions=rest_pos[part.bones],
                    skin_weights=part.skin_weights,
                    color=part.colour,
                    side="double",
                    cast_shadow=False,
                    receive_shadow=False,
                )  # fmt: skip
            )
        cyl = unit_cylinder_y()
        bones = g.disk_bones
        self._disk_groups: list[tuple[object, np.ndarray, bool]] = []
        for name, sel in (
            ("disks", [i for i, d in enumerate(g.disks) if not d.is_collar]),
            ("collar", [i for i, d in enumerate(g.disks) if d.is_collar]),
        ):
            if not sel:
                continue
            ds = [g.disks[i] for i in sel]
            h = sc.add_batched_meshes_simple(
                f"/rotor/{name}", cyl.vertices, cyl.faces,
                batched_wxyzs=rest_q[bones[sel]], batched_positions=rest_pos[bones[sel]],
                batched_scales=np.array([[d.radius_m, d.thickness_m, d.radius_m] for d in ds]),
                batched_colors=np.array([d.colour for d in ds], np.uint8),
                lod="off", cast_shadow=False, receive_shadow=False,
            )  # fmt: skip
            self._disk_groups.append((h, bones[sel], name == "collar"))
        self.housings = [
            sc.add_mesh_simple(
                f"/housings/{h.name}",
                h.mesh.vertices,
                h.mesh.faces,
                color=HOUSING_COLOUR,
                opacity=HOUSING_OPACITY,
                side="double",
                cast_shadow=False,
                receive_shadow=False,
            )  # fmt: skip
            for h in g.housings
        ]
        self.labels = []
        self.add_labels()
        r = g.max_radius_m
        self.floor = sc.add_grid(
            "/floor", width=2 * r * 4, height=g.length_m * 1.2, plane="xy",
            position=(0.0, g.length_m / 2, -1.5 * r),
            cell_size=0.5 if g.length_m > 5 else 0.05,
            section_size=2.0 if g.length_m > 5 else 0.25,
        )  # fmt: skip
        self.rings: dict[str, object] = {}
        self.pads: dict[str, object] = {}
        self.pivots: dict[str, object] = {}
        self.ring_labels: dict[str, object] = {}
        self.fields: dict[str, list] = {}
        self._pad_pose: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        c = g.collar
        self._exploded = (
            exploded_frames(g.pads, self.collar_y_m, c.radius_m) if c is not None else {}
        )
        for s in g.pads:
            base = f"/thrust/{s.side}"
            self.rings[s.side] = sc.add_frame(base, show_axes=False)
            pos, q = s.transforms(np.zeros(s.n_pads))
            self._pad_pose[s.side] = (pos, q)
            h = sc.add_batched_meshes_simple(
                f"{base}/pads", s.vertices, s.faces, batched_wxyzs=q, batched_positions=pos,
                batched_colors=pressure_colours(np.zeros(s.n_pads)), lod="off", side="double",
                cast_shadow=False, receive_shadow=False,
            )  # fmt: skip
            h.on_click(lambda e, side=s.side: self._on_pad_click(side, e.instance_index))
            self.pads[s.side] = h
            self.pivots[s.side] = sc.add_line_segments(
                f"{base}/pivots", s.pivot_lines(), colors=(20, 20, 20), thickness=0.006
            )
            self.ring_labels[s.side] = sc.add_label(
                f"{base}/label", f"{s.side} pads ({s.n_pads})",
                position=(0.0, s.face_y_m, -1.15 * s.r_outer_m), anchor="top-center",
                visible=False,
            )  # fmt: skip
            self.fields[s.side] = []
        self.pick_label = None

    def add_labels(self) -> None:
        """(Re)create the machine's labels. viser 1.1.1's label renderer leaves labels blank
        that registered before the page's font was ready, until another label registers:
        the session calls this again a few seconds after the tab connects."""
        for h in self.labels:
            h.remove()
        self.labels = [
            self.api.add_label(
                f"/labels/{lab.name}",
                lab.text,
                position=lab.position,
                anchor="bottom-center",
                visible=self.view == "machine",
            )  # fmt: skip
            for lab in self.geom.labels
        ]

    @property
    def collar_y_m(self) -> float:
        c = self.geom.collar
        return float(self.geom.stations.y_m[self.geom.stations.node_bone[c.node]])

    # ----------------------------------------------------------------------- animation

    def push_pose(self, pos: np.ndarray, wxyz: np.ndarray) -> None:
        """Bone poses of every shaft part and the disks' poses (caller batches the frame)."""
        for part, h in zip(self.geom.shaft, self.shaft, strict=True):
            for j, gb in enumerate(part.bones):
                bone = h.bones[j]
                bone.position = pos[gb]
                bone.wxyz = wxyz[gb]
        for h, bones, _ in self._disk_groups:
            h.batched_positions = pos[bones]
            h.batched_wxyzs = wxyz[bones]

    # ---------------------------------------------------------------------------- pads

    def show_pads(
        self,
        bearing,
        *,
        magnification: float,
        tilt_exaggeration: float,
        exploded: bool,
        fields: bool = True,
    ) -> None:
        """Pads at the equilibrium's tilts (magnified) and films (magnified like the
        displacements; in the exploded view on their rings' faces), coloured by mean pad
        pressure, with the solver's pressure fields on their working faces (``fields``:
        built only when asked for — one mesh per pad — and dropped when the point changes)."""
        g = self.geom
        self.exploded = exploded
        slices = g.pad_slices()
        if bearing is not None and id(bearing) != self._scale_id:
            self._scale_id = id(bearing)
            self.pressure_scale_pa = pressure_scale_pa(bearing)
        if self._bearing_id is not None and (bearing is None or id(bearing) != self._bearing_id):
            self._clear_fields()  # the fields of another point
        new_fields = fields and bearing is not None and id(bearing) != self._bearing_id
        for s in g.pads:
            sl = slices[s.side]
            tilt = np.zeros(s.n_pads) if bearing is None else bearing.tilt_rad[sl]
            if exploded:
                offset = np.zeros(s.n_pads)
            else:
                films = None if bearing is None else bearing.pivot_film_m[sl]
                offset = s.offset_for_gap(pad_gaps_m(films, s.n_pads, s.rest_gap_m, magnification))
            pos, q = s.transforms(tilt, tilt_exaggeration, offset)
            self._pad_pose[s.side] = (pos, q)
            wxyz, t = self._exploded[s.side] if exploded else ((1.0, 0, 0, 0), (0.0, 0, 0))
            with self.atomic():
                ring = self.rings[s.side]
                ring.wxyz = np.asarray(wxyz, float)
                ring.position = np.asarray(t, float)
                h = self.pads[s.side]
                h.batched_positions = pos
                h.batched_wxyzs = q
                if bearing is not None:
                    area = 0.5 * s.arc_rad * (s.r_outer_m**2 - s.r_inner_m**2)
                    h.batched_colors = pressure_colours(
                        bearing.load_n[sl] / area, self.pressure_scale_pa
                    )
                self.pivots[s.side].points = s.pivot_lines(offset)
                self.ring_labels[s.side].visible = exploded and self.view == "bearing"
                if new_fields:
                    self._replace_fields(s, bearing)
                for k, node in enumerate(self.fields[s.side]):
                    node.position = pos[k]
                    node.wxyz = q[k]
        if new_fields:
            self._bearing_id = id(bearing)

    def _clear_fields(self) -> None:
        for side, nodes in self.fields.items():
            for n in nodes:
                n.remove()
            self.fields[side] = []
        self._bearing_id = None

    def _replace_fields(self, s, bearing) -> None:
        import trimesh

        for n in self.fields[s.side]:
            n.remove()
        self.fields[s.side] = []
        f = None
        if bearing.fields is not None:
            f = next((f for f in bearing.fields if f.side == s.side), None)
        if f is None:
            return
        V, F = pressure_field_local(s, f.r_m, f.theta_rad)
        pos, q = self._pad_pose[s.side]
        for k in range(s.n_pads):
            rgb = pressure_colours(f.pressure_pa[k].reshape(-1), self.pressure_scale_pa)
            col = np.concatenate([rgb, np.full((len(V), 1), 255)], 1).astype(np.uint8)
            mesh = trimesh.Trimesh(V, F, vertex_colors=col, process=False)
            self.fields[s.side].append(
                self.api.add_mesh_trimesh(
                    f"/thrust/{s.side}/pressure/{k:02d}",
                    mesh,
                    position=pos[k],
                    wxyz=q[k],
                    cast_shadow=False,
                    receive_shadow=False,
                )  # fmt: skip
            )

    def pad_centre(self, side: str, k: int) -> np.ndarray:
        """Centre of pad k's working face in its ring's frame."""
        s = next(s for s in self.geom.pads if s.side == side)
        pos, q = self._pad_pose[side]
        r = 0.5 * (s.r_inner_m + s.r_outer_m)
        a = (s.pivot_fraction - 0.5) * s.arc_rad
        local = np.array([[r * math.cos(a), -s.body_sign * PICK_LABEL_LIFT_M, r * math.sin(a)]])
        return quat_rotate(q[k], local)[0] + pos[k]

    def mark_pad(self, side: str | None, k: int = 0, text: str = "") -> None:
        """A label on the picked pad (None: remove it)."""
        if self.pick_label is not None:
            self.pick_label.remove()
            self.pick_label = None
        if side is None:
            return
        self.pick_label = self.api.add_label(
            f"/thrust/{side}/picked", text, position=self.pad_centre(side, k),
            anchor="bottom-center",
        )  # fmt: skip

    def pad_centres_world(self, side: str) -> np.ndarray:
        """(n, 3) world centres of a side's pad faces as drawn now (exploded or not)."""
        s = next(s for s in self.geom.pads if s.side == side)
        c = np.array([self.pad_centre(side, k) for k in range(s.n_pads)])
        if self.exploded:
            wxyz, t = self._exploded[side]
            c = quat_rotate(np.repeat(wxyz[None], len(c), 0), c) + t
        return c

    def on_pad_click(self, cb: Callable[[str, int], None]) -> None:
        self._pick_cb = cb

    def _on_pad_click(self, side: str, index: int | None) -> None:
        if self._pick_cb is not None and index is not None:
            self._pick_cb(side, int(index))

    # ---------------------------------------------------------------------------- views

    def set_view(self, view: str) -> None:
        """``machine``: everything; ``bearing``: the thrust region, collar and pads only."""
        self.view = view
        whole = view == "machine"
        keep = set(self.geom.collar_parts())
        for i, h in enumerate(self.shaft):
            h.visible = whole or i in keep
        for h, _, is_collar in self._disk_groups:
            h.visible = whole or is_collar
        for h in self.housings + self.labels:
            h.visible = whole
        self.floor.visible = whole
        for lab in self.ring_labels.values():
            lab.visible = (not whole) and self.exploded

    def visible_points(self) -> np.ndarray:
        """(N, 3) world points bounding what the bearing view draws (rest pose)."""
        g = self.geom
        pts = [g.shaft[i].vertices for i in g.collar_parts()]
        c = g.collar
        y = self.collar_y_m
        r, t = c.radius_m, c.thickness_m
        pts.append(np.array([[sx * r, y + sy * t / 2, sz * r] for sx in (-1, 1)
                             for sy in (-1, 1) for sz in (-1, 1)]))  # fmt: skip
        for s in g.pads:
            pos, q = self._pad_pose[s.side]
            V = np.concatenate(
                [quat_rotate(np.repeat(q[k : k + 1], len(s.vertices), 0), s.vertices) + pos[k]
                 for k in range(s.n_pads)]
            )  # fmt: skip
            if self.exploded:
                wxyz, t0 = self._exploded[s.side]
                V = quat_rotate(np.repeat(wxyz[None], len(V), 0), V) + t0
            pts.append(V)
        return np.concatenate(pts)

    def bearing_pose(self, fov_rad: float = DEFAULT_FOV_RAD, aspect: float = 1.6) -> CameraPose:
        """The bearing view's camera for the current pads (exploded or on the collar)."""
        g = self.geom
        pts = self.visible_points()
        if self.exploded:
            ring_pts = pts[-sum(s.n_pads * len(s.vertices) for s in g.pads) :]
            lo, hi = ring_pts.min(0), ring_pts.max(0)
            extent = (hi[1] - lo[1], hi[2] - lo[2])
            # the orbit centre a little right of the rings: the GUI panel covers the right
            look = np.array([hi[0], 0.5 * (lo[1] + hi[1]) + PANEL_SHIFT * extent[0], 0.0])
        else:
            r = max(s.r_outer_m for s in g.pads)
            extent = (float(np.ptp(pts[:, 1])), 2.0 * r)
            mid = 0.5 * (pts[:, 1].min() + pts[:, 1].max())
            look = np.array([0.0, mid + PANEL_SHIFT * extent[0], 0.0])
        return bearing_camera(look, pts, extent, self.exploded, fov_rad, aspect)
