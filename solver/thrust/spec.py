"""Thrust-bearing model data: frozen dataclasses and the validated TOML loader.

The file format is documented key by key in ``docs/thrust_bearing_format.md``; the
shipped model is ``assets/w501d/thrust_bearing.toml``. Keys carry their unit as a suffix
(``outer_radius_m``, ``pad_arc_deg``, ``mean_temperature_c``); everything is SI here
(angles in rad) after loading. A spec is immutable: a variant is ``dataclasses.replace``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from solver.model.tomlread import ModelError, Table, read_toml
from solver.thrust import viscosity as visc

THRUST_FILE = "thrust_bearing.toml"  #: file looked up when a model *directory* is given
SIDES = ("direct", "reverse")
STEEL_DENSITY = 7850.0  # kg/m^3, default pad material


@dataclass(frozen=True)
class PadSet:
    """The identical pads of one side of the bearing (annular sectors on line pivots).

    Pad ``k`` is centred at ``first_pad_angle_rad + 2 pi k / n_pads`` (angle phi from +x
    toward +z). Its pivot is the radial line at ``pivot_fraction`` of the arc from the
    leading edge (runner motion goes from leading to trailing edge).
    """

    side: str  #: "direct" (toward -y of the collar, loaded in operation) or "reverse"
    n_pads: int
    r_inner_m: float
    r_outer_m: float
    arc_rad: float  #: angular extent of one pad
    pivot_fraction: float  #: pivot line position, fraction of the arc from the leading edge
    thickness_m: float  #: pad thickness (for the inertia)
    density_kg_m3: float  #: pad material density (for the inertia)
    first_pad_angle_rad: float = math.pi / 2
    inertia_kg_m2: float | None = None  #: explicit J_P override; None: computed from geometry
    reference_inertia_kg_m2: float | None = None  #: the reference study's value, reporting only

    @property
    def sign(self) -> int:
        """+1 on the direct side (film h = cl/2 + y + ...), -1 on the reverse side."""
        return 1 if self.side == "direct" else -1

    @property
    def pivot_radius_m(self) -> float:
        """Radius of the point on the pivot line where the pivot film is reported."""
        return 0.5 * (self.r_inner_m + self.r_outer_m)

    @property
    def pad_area_m2(self) -> float:
        return 0.5 * self.arc_rad * (self.r_outer_m**2 - self.r_inner_m**2)

    def pad_centre_angles(self) -> np.ndarray:
        """phi of each pad's centre, rad, shape (n_pads,)."""
        k = np.arange(self.n_pads)
        return self.first_pad_angle_rad + 2.0 * math.pi * k / self.n_pads

    def pivot_angles(self) -> np.ndarray:
        """phi of each pad's pivot line, rad, shape (n_pads,).

        The runner moves toward decreasing phi (module :mod:`solver.thrust.film`), so the
        leading edge is at centre + arc/2 and the pivot at leading edge - fraction * arc."""
        lead = self.pad_centre_angles() + 0.5 * self.arc_rad
        return lead - self.pivot_fraction * self.arc_rad

    def computed_inertia_kg_m2(self) -> float:
        """Pad moment of inertia about its pivot line, kg m^2.

        The pad is a solid annular sector of the given thickness; the tilting axis is the
        radial pivot line on the pad's back face (where a line pivot touches it), so
        ``J = rho * integral (eta^2 + z^2) dV`` with eta the in-plane distance from the
        line and z in [0, thickness] the distance from the back face."""
        t = self.thickness_m
        n = 400
        r = np.linspace(self.r_inner_m, self.r_outer_m, n + 1)
        th = np.linspace(0.0, self.arc_rad, n + 1) - self.pivot_fraction * self.arc_rad
        rr, tt = np.meshgrid(r, th, indexing="ij")
        eta2 = (rr * np.sin(tt)) ** 2
        f = (eta2 * t + t**3 / 3.0) * rr  # integrated over z, times the polar Jacobian
        val = np.trapezoid(np.trapezoid(f, th, axis=1), r)
        return float(self.density_kg_m3 * val)

    @property
    def pad_inertia_kg_m2(self) -> float:
        """J_P used by pad dynamics: the override if given, else the computed value."""
        if self.inertia_kg_m2 is not None:
            return self.inertia_kg_m2
        return self.computed_inertia_kg_m2()


@dataclass(frozen=True)
class Oil:
    """Lubricant and its temperature model (SPEC §3 viscosity modes)."""

    name: str
    temperature_mode: str  #: "isothermal" (mode 1) or "linear" (mode 2)
    mean_temperature_c: float
    inlet_temperature_c: float
    exit_temperature_c: float
    nu_t1_cst: float  #: kinematic viscosity at t1 (Walther fit point 1)
    t1_c: float
    nu_t2_cst: float  #: kinematic viscosity at t2 (Walther fit point 2)
    t2_c: float
    density_ref_kg_m3: float
    density_ref_temperature_c: float
    density_alpha_per_k: float
    viscosity_override_pa_s: float | None = None  #: mode 1 only: use this mu instead

    def viscosity_pa_s(self, t_c):
        """Dynamic viscosity (Pa s) at temperature(s) ``t_c`` (°C) from Walther's law."""
        a, b = visc.walther_coefficients(self.t1_c, self.nu_t1_cst, self.t2_c, self.nu_t2_cst)
        nu = visc.kinematic_viscosity_cst(t_c, a, b) * 1e-6
        rho = visc.density_kg_m3(
            t_c, self.density_ref_kg_m3, self.density_ref_temperature_c, self.density_alpha_per_k
        )
        return rho * nu

    @property
    def mean_viscosity_pa_s(self) -> float:
        """Mode 1 viscosity: the override, or the law at the mean temperature."""
        if self.viscosity_override_pa_s is not None:
            return self.viscosity_override_pa_s
        return float(self.viscosity_pa_s(self.mean_temperature_c))

    def viscosity_along_arc(self, theta_frac):
        """mu (Pa s) at fractions of the arc (0 leading .. 1 trailing) in the current mode."""
        theta_frac = np.asarray(theta_frac, dtype=float)
        if self.temperature_mode == "isothermal":
            return np.full(theta_frac.shape, self.mean_viscosity_pa_s)
        t = visc.linear_temperature_c(theta_frac, self.inlet_temperature_c, self.exit_temperature_c)
        return self.viscosity_pa_s(t)


@dataclass(frozen=True)
class Grid:
    """Finite-volume grid per pad: intervals in r and in theta (nodes = intervals + 1)."""

    n_radial: int = 20
    n_circumferential: int = 30


@dataclass(frozen=True)
class ThrustBearingSpec:
    """The double-acting thrust bearing (SPEC §3). Lengths m, angles rad, SI throughout."""

    direct: PadSet
    reverse: PadSet
    clearance_m: float  #: total axial clearance, both sides (collar centred: cl/2 each)
    failure_film_m: float  #: a state with any film <= this is FAILED
    collar_outer_radius_m: float
    oil: Oil
    grid: Grid = Grid()
    source: str = ""

    @property
    def sides(self) -> tuple[PadSet, PadSet]:
        return (self.direct, self.reverse)

    @property
    def n_pads(self) -> int:
        return self.direct.n_pads + self.reverse.n_pads

    def with_grid(self, n_radial: int, n_circumferential: int) -> ThrustBearingSpec:
        return replace(self, grid=Grid(n_radial, n_circumferential))

    def with_viscosity(self, mu_pa_s: float) -> ThrustBearingSpec:
        """Isothermal variant with a fixed viscosity."""
        oil = replace(self.oil, temperature_mode="isothermal", viscosity_override_pa_s=mu_pa_s)
        return replace(self, oil=oil)


# ------------------------------------------------------------------------------- loader


def load_thrust_bearing(path: str | Path) -> ThrustBearingSpec:
    """Read and validate a thrust-bearing TOML file (or ``thrust_bearing.toml`` in a directory).

    Raises :class:`~solver.model.tomlread.ModelError` naming file, entry and problem; unknown
    keys are errors."""
    path = Path(path)
    if path.is_dir():
        path = path / THRUST_FILE
    root = read_toml(path)
    b = root.table("bearing")
    clearance = b.float("total_clearance_m", positive=True, unit="m")
    failure = b.float("failure_film_m", 5e-6, positive=True, unit="m")
    collar_r = b.float("collar_outer_radius_m", positive=True, unit="m")
    b.finish()
    if failure >= clearance / 2:
        raise ModelError(path, "bearing.failure_film_m", "must be below half the clearance")

    g = root.table("grid", required=False)
    grid = Grid()
    if g is not None:
        grid = Grid(
            g.int("radial_intervals", 20, min=4, max=400),
            g.int("circumferential_intervals", 30, min=4, max=400),
        )
        g.finish()

    oil = _read_oil(root.table("oil"))
    sides = [_read_side(root.table(name), name, collar_r) for name in SIDES]
    root.finish()
    return ThrustBearingSpec(
        direct=sides[0],
        reverse=sides[1],
        clearance_m=clearance,
        failure_film_m=failure,
        collar_outer_radius_m=collar_r,
        oil=oil,
        grid=grid,
        source=str(path),
    )


def _read_oil(t: Table) -> Oil:
    name = t.str("name", "oil")
    mode = t.str("temperature_mode", "isothermal", choices=("isothermal", "linear"))
    t_mean = t.float("mean_temperature_c", min=-30.0, max=200.0, unit="°C")
    t_in = t.float("inlet_temperature_c", t_mean, min=-30.0, max=200.0, unit="°C")
    t_out = t.float("exit_temperature_c", 2.0 * t_mean - t_in, min=-30.0, max=200.0, unit="°C")
    visc_t = t.floats("viscosity_temperatures_c", length=2, increasing=True, unit="°C")
    visc_nu = t.floats("kinematic_viscosities_cst", length=2, positive=True, unit="cSt")
    if not visc_nu[0] > visc_nu[1] > 2.0:
        raise t.error(
            "kinematic_viscosities_cst",
            f"must decrease with temperature and stay above 2 cSt (Walther), got {visc_nu}",
        )
    rho = t.float("density_kg_m3", positive=True, unit="kg/m^3")
    rho_t = t.float("density_temperature_c", t_mean, unit="°C")
    alpha = t.float("density_expansion_per_k", 6.4e-4, nonneg=True, max=0.01, unit="1/K")
    override = None
    if t.has("viscosity_pa_s"):
        override = t.float("viscosity_pa_s", positive=True, unit="Pa s")
        if mode != "isothermal":
            raise t.error("viscosity_pa_s", "a fixed viscosity needs temperature_mode = isothermal")
    t.finish()
    if mode == "linear" and t_out < t_in:
        raise t.error("exit_temperature_c", f"below the inlet temperature {t_in} °C")
    return Oil(
        name=name,
        temperature_mode=mode,
        mean_temperature_c=t_mean,
        inlet_temperature_c=t_in,
        exit_temperature_c=t_out,
        nu_t1_cst=float(visc_nu[0]),
        t1_c=float(visc_t[0]),
        nu_t2_cst=float(visc_nu[1]),
        t2_c=float(visc_t[1]),
        density_ref_kg_m3=rho,
        density_ref_temperature_c=rho_t,
        density_alpha_per_k=alpha,
        viscosity_override_pa_s=override,
    )


def _read_side(t: Table, side: str, collar_r: float) -> PadSet:
    n = t.int("pads", min=1, max=100)
    ri = t.float("inner_radius_m", positive=True, unit="m")
    ro = t.float("outer_radius_m", positive=True, unit="m")
    if ri >= ro:
        raise t.error("inner_radius_m", f"must be below outer_radius_m ({ro}), got {ri}")
    if ro > collar_r * (1 + 1e-12):
        raise t.error("outer_radius_m", f"pads overhang the collar (radius {collar_r} m)")
    arc_deg = t.float("pad_arc_deg", positive=True, unit="deg")
    if arc_deg * n >= 360.0:
        raise t.error("pad_arc_deg", f"{n} pads of {arc_deg} deg do not fit on the collar")
    pivot = t.float("pivot_fraction", 0.6, unit="fraction of arc from the leading edge")
    if not 0.5 < pivot < 1.0:
        raise t.error(
            "pivot_fraction",
            f"must lie in (0.5, 1): a flat isoviscous pad pivoted at or before mid-arc "
            f"has no tilt equilibrium, got {pivot}",
        )
    thick = t.float("pad_thickness_m", positive=True, unit="m")
    dens = t.float("pad_density_kg_m3", STEEL_DENSITY, positive=True, unit="kg/m^3")
    first = math.radians(t.float("first_pad_angle_deg", 90.0, unit="deg"))
    inertia = None
    if t.has("pad_inertia_kg_m2"):
        inertia = t.float("pad_inertia_kg_m2", positive=True, unit="kg m^2")
    ref_inertia = None
    if t.has("reference_pad_inertia_kg_m2"):
        ref_inertia = t.float("reference_pad_inertia_kg_m2", positive=True, unit="kg m^2")
    t.finish()
    return PadSet(
        side=side,
        n_pads=n,
        r_inner_m=ri,
        r_outer_m=ro,
        arc_rad=math.radians(arc_deg),
        pivot_fraction=pivot,
        thickness_m=thick,
        density_kg_m3=dens,
        first_pad_angle_rad=first,
        inertia_kg_m2=inertia,
        reference_inertia_kg_m2=ref_inertia,
    )
