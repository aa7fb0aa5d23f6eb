"""Rotor model: frozen data loaded and validated from a TOML file.

The file format is documented key by key in ``docs/model_format.md``. Everything here is
SI (m, kg, s, N, rad); the file itself uses unit-suffixed keys (``length_m``,
``speed_rpm``) and rpm is converted on load.

A model is immutable: a changed model is a new object (``dataclasses.replace``); analyses
never write results onto it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from solver.model.tomlread import ModelError, Table, read_toml

RPM = 2.0 * math.pi / 60.0  #: rad/s per rpm
ROTOR_FILE = "rotor.toml"  #: file looked up when a model *directory* is given
MAX_ELEMENT_LENGTH_M = 1.0  #: SPEC §2: no element longer than 1.0 m (checked, warned in report)


@dataclass(frozen=True)
class Material:
    name: str
    E_pa: float  #: Young's modulus, Pa
    G_pa: float  #: shear modulus, Pa
    rho_kg_m3: float  #: density, kg/m^3

    @property
    def nu(self) -> float:
        """Poisson's ratio implied by E and G."""
        return self.E_pa / (2.0 * self.G_pa) - 1.0


@dataclass(frozen=True)
class Element:
    """A shaft element between node ``index`` and ``index + 1``.

    Mass properties use the *mass* diameters, bending and shear stiffness the *stiffness*
    diameters (outer fibres near section steps carry no bending energy; SPEC §2).
    """

    length_m: float
    od_m: float  #: outer diameter for mass and inertia
    id_m: float  #: inner diameter for mass and inertia
    od_stiff_m: float  #: outer diameter for stiffness
    id_stiff_m: float  #: inner diameter for stiffness
    material: Material
    label: str = ""


@dataclass(frozen=True)
class Disk:
    """Rigid disk at a node: mass, diametral (transverse) and polar moments of inertia."""

    node: int
    mass_kg: float
    Id_kg_m2: float
    Ip_kg_m2: float
    name: str = ""


@dataclass(frozen=True)
class BearingTable:
    """Linearized journal-bearing coefficients versus speed.

    ``k[i]`` and ``c[i]`` are 2x2 over (u, w) at ``speed_rad_s[i]``:
    ``[[k_xx, k_xz], [k_zx, k_zz]]``. The bearing force on the shaft is
    ``f = -k @ [u, w] - c @ [u_dot, w_dot]``. Between table speeds the coefficients are
    interpolated linearly; outside the table range an error is raised (no extrapolation).
    """

    speed_rad_s: np.ndarray  # (n,)
    k: np.ndarray  # (n, 2, 2) N/m
    c: np.ndarray  # (n, 2, 2) N s/m

    def at(self, speed_rad_s: float, *, name: str = "bearing") -> tuple[np.ndarray, np.ndarray]:
        """(K, C), each 2x2, at a speed (rad/s)."""
        s = self.speed_rad_s
        if s.size == 1:
            return self.k[0].copy(), self.c[0].copy()
        tol = 1e-9 * max(1.0, abs(s[-1]))
        if speed_rad_s < s[0] - tol or speed_rad_s > s[-1] + tol:
            raise ValueError(
                f"{name}: speed {speed_rad_s / RPM:.1f} rpm is outside its coefficient table "
                f"({s[0] / RPM:.1f} .. {s[-1] / RPM:.1f} rpm); extend the table in the model file"
            )
        x = min(max(speed_rad_s, s[0]), s[-1])
        i = int(np.clip(np.searchsorted(s, x) - 1, 0, s.size - 2))
        t = (x - s[i]) / (s[i + 1] - s[i])
        return (1 - t) * self.k[i] + t * self.k[i + 1], (1 - t) * self.c[i] + t * self.c[i + 1]

    @property
    def speed_range_rad_s(self) -> tuple[float, float]:
        return float(self.speed_rad_s[0]), float(self.speed_rad_s[-1])


@dataclass(frozen=True)
class JournalBearing:
    name: str
    node: int
    table: BearingTable

    def coefficients(self, speed_rad_s: float) -> tuple[np.ndarray, np.ndarray]:
        return self.table.at(speed_rad_s, name=f"journal bearing {self.name}")


@dataclass(frozen=True)
class Unbalance:
    """Residual unbalance ``me_kg_m`` (mass x eccentricity) at a node.

    The force rotates with the shaft (spin about +y, from +z toward +x; Lalanne & Ferraris
    eq. 2.60): ``F_u = me Ω² sin(Ωt + phase)``, ``F_w = me Ω² cos(Ωt + phase)``.
    """

    node: int
    me_kg_m: float
    phase_rad: float = 0.0
    name: str = ""


@dataclass(frozen=True)
class RotorModel:
    """A complete rotor: shaft elements, disks, journal bearings, unbalances, stations."""

    name: str
    source: Path
    elements: tuple[Element, ...]
    disks: tuple[Disk, ...]
    bearings: tuple[JournalBearing, ...]
    unbalances: tuple[Unbalance, ...]
    stations: dict[str, int] = field(default_factory=dict)
    speed_rad_s: float = 0.0
    rayleigh_alpha_1_s: float = 0.0  #: C_d = alpha M + beta K
    rayleigh_beta_s: float = 0.0
    gravity_m_s2: float = 9.81  #: acts toward -z
    collar_node: int | None = None
    thrust_bearing_path: Path | None = None
    description: str = ""

    @property
    def n_nodes(self) -> int:
        return len(self.elements) + 1

    @property
    def n_dof(self) -> int:
        """Lateral DOFs (4 per node) plus the rigid-body axial DOF appended last."""
        return 4 * self.n_nodes + 1

    @property
    def node_y_m(self) -> np.ndarray:
        """Axial coordinate of each node, m (node 0 at y = 0)."""
        return np.concatenate([[0.0], np.cumsum([e.length_m for e in self.elements])])

    @property
    def length_m(self) -> float:
        return float(sum(e.length_m for e in self.elements))

    def bearing(self, name: str) -> JournalBearing:
        for b in self.bearings:
            if b.name == name:
                return b
        raise KeyError(
            f"no journal bearing named {name!r} (have {[b.name for b in self.bearings]})"
        )

    def node_of(self, ref: str | int) -> int:
        """A node index from an integer, a digit string, a station or a bearing name (the
        loader lists every bearing among the stations): :func:`resolve_node`."""
        return resolve_node(ref, self.n_nodes, self.stations)


def resolve_node(ref: str | int, n_nodes: int, stations: Mapping[str, int]) -> int:
    """The node index ``ref`` names: an integer or digit string in ``0 .. n_nodes - 1``, or a
    key of ``stations``; ``ValueError`` naming the reference otherwise."""
    if isinstance(ref, (int, np.integer)) or (isinstance(ref, str) and ref.strip().isdigit()):
        n = int(ref)
        if not 0 <= n < n_nodes:
            raise ValueError(f"node {n} out of range 0..{n_nodes - 1}")
        return n
    if ref in stations:
        return stations[ref]
    raise ValueError(f"unknown node or station {ref!r} (stations: {', '.join(sorted(stations))})")


# ---------------------------------------------------------------------------------------
# Loading
# ---------------------------------------------------------------------------------------


def resolve_rotor_file(path: str | Path) -> Path:
    """The rotor TOML for a model directory or file path."""
    path = Path(path)
    if path.is_dir():
        path = path / ROTOR_FILE
    return path


def load_rotor(path: str | Path) -> RotorModel:
    """Load and validate a rotor model (a directory holding ``rotor.toml``, or the file)."""
    path = resolve_rotor_file(path)
    root = read_toml(path)

    meta = root.table("model")
    name = meta.str("name")
    description = meta.str("description", "")
    meta.finish()

    materials = _read_materials(root)
    default_material = next(iter(materials.values()))
    shaft = root.table("shaft")
    elements = tuple(
        _read_element(t, materials, default_material)
        for t in shaft.tables("elements", min_length=1)
    )
    shaft.finish()
    n_nodes = len(elements) + 1

    def node(t: Table, key: str = "node") -> int:
        return t.int(key, min=0, max=n_nodes - 1)

    disks = []
    for t in root.tables("disks", required=False):
        d = Disk(
            node=node(t),
            mass_kg=t.float("mass_kg", nonneg=True, max=LIMITS["mass_kg"][1], unit="kg"),
            Id_kg_m2=t.float(
                "Id_kg_m2", nonneg=True, max=LIMITS["inertia_kg_m2"][1], unit="kg m^2"
            ),
            Ip_kg_m2=t.float(
                "Ip_kg_m2", nonneg=True, max=LIMITS["inertia_kg_m2"][1], unit="kg m^2"
            ),
            name=t.str("name", ""),
        )
        t.finish()
        disks.append(d)

    bearings = []
    for t in root.tables("journal_bearings", required=False):
        bearings.append(_read_bearing(t, node))
    names = [b.name for b in bearings]
    dup = {n for n in names if names.count(n) > 1}
    if dup:
        raise ModelError(path, "journal_bearings", f"duplicate bearing names {sorted(dup)}")
    nodes = [b.node for b in bearings]
    if len(set(nodes)) != len(nodes):
        raise ModelError(path, "journal_bearings", f"two bearings on one node: {nodes}")

    unbalances = []
    for t in root.tables("unbalances", required=False):
        u = Unbalance(
            node=node(t),
            me_kg_m=t.float("me_kg_m", nonneg=True, unit="kg m"),
            phase_rad=math.radians(t.float("phase_deg", 0.0, unit="deg")),
            name=t.str("name", ""),
        )
        t.finish()
        unbalances.append(u)

    stations: dict[str, int] = {}
    st = root.table("stations", required=False)
    if st is not None:
        for key in list(st.data):
            stations[key] = node(st, key)
        st.finish()
    for b in bearings:
        if b.name in stations and stations[b.name] != b.node:
            raise ModelError(
                path,
                f"stations.{b.name}",
                f"station node {stations[b.name]} differs from bearing node {b.node}",
            )
        stations.setdefault(b.name, b.node)

    op = root.table("operating")
    speed = op.float("speed_rpm", positive=True, max=LIMITS["speed_rpm"][1], unit="rpm") * RPM
    gravity = op.float("gravity_m_s2", 9.81, nonneg=True, unit="m/s^2")
    op.finish()

    damp = root.table("damping", required=False)
    alpha = beta = 0.0
    if damp is not None:
        alpha = damp.float("alpha_1_s", 0.0, nonneg=True, unit="1/s")
        beta = damp.float("beta_s", 0.0, nonneg=True, unit="s")
        damp.finish()

    collar_node = None
    thrust_path = None
    tc = root.table("thrust_collar", required=False)
    if tc is not None:
        collar_node = node(tc)
        bf = tc.str("bearing_file", "")
        if bf:
            thrust_path = (path.parent / bf).resolve()
            if not thrust_path.is_file():
                raise tc.error("bearing_file", f"file not found: {thrust_path}")
        tc.finish()
        stations.setdefault("thrust", collar_node)

    root.finish()

    for b in bearings:
        lo, hi = b.table.speed_range_rad_s
        if b.table.speed_rad_s.size > 1 and not lo <= speed <= hi:
            raise ModelError(
                path,
                f"journal_bearings ({b.name}).speed_rpm",
                f"operating speed {speed / RPM:.0f} rpm is outside the table "
                f"{lo / RPM:.0f}..{hi / RPM:.0f} rpm",
            )
    if len(bearings) == 0:
        pass  # a free-free rotor is legal (e.g. validation against free-free beams)

    return RotorModel(
        name=name,
        source=path,
        elements=elements,
        disks=tuple(disks),
        bearings=tuple(bearings),
        unbalances=tuple(unbalances),
        stations=stations,
        speed_rad_s=speed,
        rayleigh_alpha_1_s=alpha,
        rayleigh_beta_s=beta,
        gravity_m_s2=gravity,
        collar_node=collar_node,
        thrust_bearing_path=thrust_path,
        description=description,
    )


# Plausibility limits (issue 9): well-formed but absurd values stop at the loader with the
# file, entry and range instead of ending as a solver failure. Wide on purpose: from
# laboratory rigs to the largest turbine-generator trains.
LIMITS = {
    "length_m": (1e-4, 20.0),  # element length: 0.1 mm .. 20 m
    "diameter_m": (1e-3, 10.0),  # outer diameters: 1 mm .. 10 m
    "E_pa": (1e8, 1e13),  # polymers .. diamond
    "G_pa": (1e7, 1e13),
    "rho_kg_m3": (10.0, 25_000.0),  # foams .. osmium
    "mass_kg": (0.0, 1e7),
    "inertia_kg_m2": (0.0, 1e7),
    "stiffness_n_m": (0.0, 1e14),
    "damping_n_s_m": (0.0, 1e12),
    "speed_rpm": (0.0, 1e6),
}


def _read_materials(root: Table) -> dict[str, Material]:
    out: dict[str, Material] = {}
    for t in root.tables("materials", min_length=1):
        name = t.str("name")
        E = t.float("E_pa", positive=True, min=LIMITS["E_pa"][0], max=LIMITS["E_pa"][1], unit="Pa")
        lo, hi = LIMITS["rho_kg_m3"]
        rho = t.float("rho_kg_m3", positive=True, min=lo, max=hi, unit="kg/m^3")
        if t.has("G_pa") and t.has("nu"):
            raise t.error("G_pa", "give either G_pa or nu, not both")
        if t.has("G_pa"):
            G = t.float(
                "G_pa", positive=True, min=LIMITS["G_pa"][0], max=LIMITS["G_pa"][1], unit="Pa"
            )
        else:
            nu = t.float("nu", 0.3, min=-0.99, max=0.5)
            G = E / (2.0 * (1.0 + nu))
        t.finish()
        if name in out:
            raise t.error("name", f"duplicate material {name!r}")
        out[name] = Material(name=name, E_pa=E, G_pa=G, rho_kg_m3=rho)
    return out


def _read_element(t: Table, materials: dict[str, Material], default: Material) -> Element:
    L = t.float(
        "length_m", positive=True, min=LIMITS["length_m"][0], max=LIMITS["length_m"][1], unit="m"
    )
    dlo, dhi = LIMITS["diameter_m"]
    od = t.float("od_m", positive=True, min=dlo, max=dhi, unit="m")
    id_ = t.float("id_m", 0.0, nonneg=True, unit="m")
    od_s = t.float("od_stiff_m", od, positive=True, min=dlo, max=dhi, unit="m")
    id_s = t.float("id_stiff_m", id_, nonneg=True, unit="m")
    mat_name = t.str("material", default.name)
    label = t.str("label", "")
    t.finish()
    if id_ >= od:
        raise t.error("id_m", f"inner diameter {id_} m must be smaller than outer diameter {od} m")
    if id_s >= od_s:
        raise t.error(
            "id_stiff_m",
            f"inner stiffness diameter {id_s} m must be smaller than od_stiff_m {od_s} m",
        )
    if od_s > od * (1 + 1e-12):
        raise t.error(
            "od_stiff_m", f"stiffness diameter {od_s} m must not exceed the mass diameter {od} m"
        )
    if mat_name not in materials:
        raise t.error("material", f"unknown material {mat_name!r} (have {sorted(materials)})")
    return Element(L, od, id_, od_s, id_s, materials[mat_name], label)


_COEFFS = ("xx", "xz", "zx", "zz")


def _read_bearing(t: Table, node) -> JournalBearing:
    name = t.str("name")
    t.path = f"{t.path} ({name})"
    n = node(t)
    speeds = t.floats(
        "speed_rpm", nonneg=True, max=LIMITS["speed_rpm"][1], increasing=True, unit="rpm"
    )
    m = speeds.size
    k = np.zeros((m, 2, 2))
    c = np.zeros((m, 2, 2))
    for idx, comp in enumerate(_COEFFS):
        i, j = divmod(idx, 2)
        direct = comp in ("xx", "zz")
        for arr, key, limit, unit, strict in (
            (k, f"k{comp}_n_m", "stiffness_n_m", "N/m", True),  # direct stiffness > 0
            (c, f"c{comp}_n_s_m", "damping_n_s_m", "N s/m", False),  # direct damping >= 0
        ):  # cross terms default to 0 and may be negative
            arr[:, i, j] = t.floats(
                key,
                None if direct else [0.0] * m,
                length=m,
                scalar_ok=True,
                min=None if direct else -LIMITS[limit][1],
                max=LIMITS[limit][1],
                positive=direct and strict,
                nonneg=direct and not strict,
                unit=unit,
            )
    t.finish()
    return JournalBearing(name=name, node=n, table=BearingTable(speeds * RPM, k, c))


def node_labels(model: RotorModel) -> list[str]:
    """A region label per node: the label of the element on its right (last: on its left)."""
    labels = [e.label or "shaft" for e in model.elements]
    return labels + [labels[-1]]
