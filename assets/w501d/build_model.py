"""Build (and re-calibrate) the representative W501D-class rotor file ``rotor.toml``.

The shipped ``rotor.toml`` is *generated* by this script from the parameter set ``PARAMS``
below, so every representative number has one documented origin. The shipped file was made
with exactly

    python assets/w501d/build_model.py            # write rotor.toml from PARAMS

and ``PARAMS`` are the printed output of the calibration

    python assets/w501d/build_model.py --fit      # least-squares calibration of PARAMS
                                                  # against SPEC §1; prints the new PARAMS
                                                  # (paste them below, then run without --fit)

Issue 9 (modal damping) ran ``--fit`` (all PARAMS, ``--h-weight 1``, 48 iterations) from the
previous PARAMS with four start changes that put the damping where the mode shapes need it:
Rayleigh ``alpha`` 4 1/s, BRG3 ``c_h`` 2e5 N s/m, BRG4 ``k_h/k_v`` 0.40 and ``c_h`` 1.8e6 N s/m.
The shipped PARAMS are a fixed point of ``--fit``: started from them it stops where it
started (the optimum sits on the kinks of the band hinges below).

Calibration (``--fit``, deterministic: trust-region least squares from the PARAMS start, no
random numbers, forward-difference Jacobian of step ``FD_STEP`` in log scale). The fitted
quantities are the continuous entries of ``PARAMS`` (bearing coefficients per direction,
Rayleigh alpha and beta, stiffness diameters, shaft diameters, lumped masses, element lengths
of the thrust shaft, coupling span and exciter overhang), in log scale, inside ``BOUNDS``
(the physical limits below). The residual is the one of the engine,
:func:`solver.calibration.calibration_residuals`, on the table of
:func:`solver.calibration.calibration_table` (each reference mode matched to a model mode by
shape and frequency, so a heavily damped extra mode may sit among them), plus a weak pull
towards the start values:

* log frequency error scaled by the tolerance (5 % modes 1–6, 10 % modes 7–11), and a steep
  hinge beyond 80 % of the tolerance;
* direction: horizontal/vertical kinetic-energy share beyond 0.75 (classifier: 0.6);
* region: the reference's dominant region group ahead of every other by 0.1;
* damping: (h − h_ref)/0.03 times ``--h-weight``, and for modes 1–8 a steep hinge beyond
  0.024 (80 % of the ±0.03 target);
* gravity rotation at the model's collar node (1.06e-4 rad) and, weaker, at the alternative
  node 18 (1.42e-4 rad).

Why the damping needed these levers (issue 9). The bearing share of a mode's h is
h_b = ½ Σ_b e_b c_b ω / k_b (e_b the modal strain-energy share of bearing direction b; it
reproduces the model's bearing damping to ~5 %). The vertical generator modes 3 (26 Hz,
h_ref 0.05) and 8 (78 Hz, h_ref 0.06) load the same two vertical films (BRG3, BRG4) in about
the same proportion, and viscous film damping gives h ∝ ω: at the calibrated stiffnesses
the films give h3/h8 ≈ 0.2 whatever c_v, against the reference 0.83 (≥ 0.22 is needed for
±0.03 on both). Rayleigh ``alpha`` (h = α/2ω) supplies the low-frequency share. Mode 1
(generator, horizontal, h_ref 0.03) moves BRG3 horizontally, modes 6 and 7 (h_ref 0.16,
0.27) move BRG4: the drive-end bearing has a small horizontal damping (soft pedestal in
series with the film) and the non-drive end a large one. With the geometry fixed that
pushes mode 6 above its band (+5.8 %), so the geometry PARAMS moved too (lighter
gas-turbine discs, heavier retaining rings, thinner non-drive-end journal, shorter exciter
overhang).

Partial refits keep the other PARAMS fixed, e.g. the bearing damping with more weight on h
(damping moves the damped frequencies too: check ``ssv calibration`` afterwards):

    python assets/w501d/build_model.py --fit --only c_v_,chr_,rayleigh_ --h-weight 2

``ssv calibration`` prints the model-versus-reference table of the shipped file.

Layout (SPEC §1): 41 elements, 42 nodes, 17.52 m; left to right turbine, combustor,
compressor, thrust collar, coupling span, generator, exciter. BRG1 node 3, thrust collar
node 22, BRG3 node 32 fixed by SPEC; BRG2 (node 17, compressor inlet end) and BRG4 (node 40,
generator non-drive end, exciter overhung one element beyond it) representative; all
elements ≤ 1.0 m (SPEC §2).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
TARGET_MASS_KG = 48_758.0  # SPEC §1
TOTAL_LENGTH_M = 17.52  # SPEC §1
RHO = 7850.0  # kg/m^3, forged rotor steel (26NiCrMoV)
E = 2.07e11  # Pa
NU = 0.29

# Calibrated parameter set (output of --fit; see module docstring). SI units.
PARAMS: dict[str, float] = {
    # journal bearings at 3600 rpm, film + pedestal in series: vertical direct stiffness
    # (N/m) and damping (N s/m), horizontal/vertical ratios (horizontal pedestal softer)
    "k_v_BRG1": 949100000.0,
    "khr_BRG1": 0.1768,
    "c_v_BRG1": 1717000.0,
    "chr_BRG1": 0.1015,
    "k_v_BRG2": 1976000000.0,
    "khr_BRG2": 0.2588,
    "c_v_BRG2": 1653000.0,
    "chr_BRG2": 0.4435,
    "k_v_BRG3": 1242000000.0,
    "khr_BRG3": 0.1708,
    "c_v_BRG3": 504600.0,
    "chr_BRG3": 0.4154,
    "k_v_BRG4": 1921000000.0,
    "khr_BRG4": 0.3928,
    "c_v_BRG4": 2994000.0,
    "chr_BRG4": 0.6097,
    # stiffness outer diameters of the built-up sections (m; bores as the mass sections)
    "ds_turbine": 0.9993,
    "ds_combustor": 0.7997,
    "ds_compressor": 0.8381,
    "ds_generator": 0.7731,
    # solid shaft diameters (m)
    "d_coupling": 0.3301,
    "d_journal_de": 0.4949,
    "d_journal_nde": 0.4139,
    "d_exciter": 0.3072,
    # lumped masses (kg)
    "gt_disc_scale": 0.8463,  # multiplies the turbine and compressor stage masses of disks()
    "m_coupling": 432.9,
    "m_ring": 694.4,
    "m_exciter": 800.8,
    # element lengths (m): thrust shaft (5 elements BRG2..collar), coupling span (10), exciter (2)
    "L_thrust": 0.051,
    "L_coupling": 0.2632,
    "L_exciter": 0.657,
    # Rayleigh structural damping C_d = alpha M + beta K of the lateral DOFs
    "rayleigh_alpha_1_s": 3.332,
    "rayleigh_beta_s": 2.935e-05,
}

# physical limits of the fit
BOUNDS = {
    "k_v": (6.0e8, 2.0e9),  # N/m, large tilting-pad bearing, film + pedestal in series
    "khr": (0.17, 0.67),  # k_h / k_v: static load on the lower pads + softer horizontal pedestal
    "c_v": (1.0e5, 3.0e6),  # N s/m
    "chr": (0.1, 1.0),  # c_h / c_v
    "ds_turbine": (0.80, 1.00),  # <= 1.00 m hub OD (mass section)
    "ds_combustor": (0.65, 0.80),  # <= 0.80 m torque tube OD
    "ds_compressor": (0.80, 1.00),
    "ds_generator": (0.50, 0.80),  # slotted core: well below the body OD
    "d_coupling": (0.33, 0.55),
    "d_journal_de": (0.40, 0.56),
    "d_journal_nde": (0.36, 0.56),
    "d_exciter": (0.30, 0.50),
    "gt_disc_scale": (0.6, 1.5),
    "m_coupling": (300.0, 1500.0),
    "m_ring": (300.0, 1200.0),
    "m_exciter": (800.0, 3000.0),
    "L_thrust": (0.05, 0.20),
    "L_coupling": (0.20, 0.40),
    "L_exciter": (0.60, 1.00),
    # Rayleigh structural damping of the built-up rotor (bolted disc stacks, generator
    # windings and wedges) and the pedestal losses the bearing coefficients do not carry:
    # alpha <= 4 % of critical at 20 Hz (alpha / 2 omega), beta <= 1 % at 100 Hz (beta omega / 2)
    "rayleigh_alpha_1_s": (0.1, 10.0),
    "rayleigh_beta_s": (1.0e-6, 3.0e-5),
}
BEARINGS = {"BRG1": 3, "BRG2": 17, "BRG3": 32, "BRG4": 40}
SPEED_TABLE_RPM = [0.0, 600.0, 1200.0, 1800.0, 2400.0, 3000.0, 3600.0, 4200.0, 4800.0]
K_SPEED_EXP = -0.3  # k(N) = k_3600 (N/3600)^-0.3 (tilting pads: stiffness falls as S rises)
C_SPEED_EXP = -0.5  # c(N) = c_3600 (N/3600)^-0.5
N_FLOOR_RPM = 600.0  # below this the film is not developed: coefficients held at 600 rpm
CROSS = 0.02  # tilting-pad cross terms: k_xz = k_zx = 2 % of sqrt(k_xx k_zz)

# fixed representative geometry (m)
STUB = [0.25, 0.30, 0.30]  # nodes 0-3, BRG1 journal at node 3
L_TURBINE = [0.30] * 7  # nodes 3-10, stages at 7..10
L_COMBUSTOR = [0.55] * 3  # nodes 10-13
L_COMPRESSOR = [0.55] * 4  # nodes 13-17
L_GEN_JOURNAL = 0.65  # generator journal + end-winding section at each end
D_STUB = 0.40
# Shaft under the thrust collar (both sides): carries the full ~265 kN m (tau = 16T/(pi d^3)
# = 86 MPa) and leaves the pads (inner radius >= 140 mm, collar OD 400 mm) clear of it.
D_COLLAR_SHAFT = 0.25
TURBINE_OD, TURBINE_BORE = 1.00, 0.75
COMBUSTOR_OD, COMBUSTOR_BORE = 0.80, 0.45
COMPRESSOR_OD, COMPRESSOR_BORE = 1.00, 0.80


def _lengths(p: dict[str, float]) -> dict[str, list[float]]:
    n_exc = 41 - BEARINGS["BRG4"]
    n_body = BEARINGS["BRG4"] - 32 - 2
    lt, lc, le = (round(p[k], 6) for k in ("L_thrust", "L_coupling", "L_exciter"))
    out = {"thrust": [lt] * 5, "coupling": [lc] * 10, "exciter": [le] * n_exc}
    fixed = (
        sum(STUB)
        + sum(L_TURBINE)
        + sum(L_COMBUSTOR)
        + sum(L_COMPRESSOR)
        + sum(out["thrust"])
        + sum(out["coupling"])
        + sum(out["exciter"])
        + 2 * L_GEN_JOURNAL
    )
    Lb = round((TOTAL_LENGTH_M - fixed) / n_body, 6)
    out["body"] = [Lb] * (n_body - 1) + [round(TOTAL_LENGTH_M - fixed - (n_body - 1) * Lb, 6)]
    return out


def sections(p: dict[str, float]) -> list[dict]:
    """Element rows: (label, length, od, id, od_stiff, id_stiff, comment)."""
    rows = []
    lay = _lengths(p)

    def add(label, lengths, od, id_=0.0, ods=None, ids=None, note=""):
        for i, L in enumerate(lengths):
            rows.append(
                dict(
                    label=label,
                    L=L,
                    od=od,
                    id=id_,
                    ods=od if ods is None else min(ods, od),
                    ids=id_ if ids is None else ids,
                    note=note if i == 0 else "",
                )
            )

    add("turbine-end shaft", STUB, D_STUB, note="exhaust-end stub and BRG1 journal (node 3)")
    add(
        "turbine",
        L_TURBINE,
        TURBINE_OD,
        TURBINE_BORE,
        ods=p["ds_turbine"],
        note="bolted disc stack: hub annulus mass; stiffness OD of the clamped hub faces (fit)",
    )
    add(
        "combustor",
        L_COMBUSTOR,
        COMBUSTOR_OD,
        COMBUSTOR_BORE,
        ods=p["ds_combustor"],
        note="hollow torque tube under the combustor basket; "
        "stiffness OD (fit) for the bolted joints",
    )
    add(
        "compressor",
        L_COMPRESSOR,
        COMPRESSOR_OD,
        COMPRESSOR_BORE,
        ods=p["ds_compressor"],
        note="18-stage disc drum (hub annulus), stage discs lumped at nodes 13..16",
    )
    add(
        "thrust shaft",
        lay["thrust"] + lay["coupling"][:1],
        D_COLLAR_SHAFT,
        note="BRG2 journal (node 17) to the collar (node 22) and one element beyond: "
        f"{D_COLLAR_SHAFT} m so the pads (r >= 140 mm) clear the shaft; node 18 same diameter",
    )
    add(
        "coupling",
        lay["coupling"][1:],
        p["d_coupling"],
        note="load shaft and rigid coupling to the generator",
    )
    dm = p.get("dm_generator", 0.0)
    add(
        "generator",
        [L_GEN_JOURNAL],
        p["d_journal_de"],
        note="generator drive-end journal (BRG3 at node 32)",
    )
    add(
        "generator",
        lay["body"],
        dm,
        ods=min(p["ds_generator"], dm) if dm else p["ds_generator"],
        note="2-pole body: mass diameter from the total mass, stiffness of the slotted core (fit)",
    )
    add(
        "generator",
        [L_GEN_JOURNAL],
        p["d_journal_nde"],
        note=f"generator non-drive-end journal (BRG4 at node {BEARINGS['BRG4']})",
    )
    add("exciter", lay["exciter"], p["d_exciter"], note="overhung exciter shaft")
    return rows


def disks(p: dict[str, float]) -> list[dict]:
    """Representative lumped discs: mass, radius of gyration (Ip = m r_g², Id = Ip/2)."""
    out = []

    def disc(node, m, rg, name, why):
        Ip = m * rg * rg
        out.append(dict(node=node, m=m, Ip=Ip, Id=0.5 * Ip, name=name, why=why))

    s = p["gt_disc_scale"]
    # turbine: 4 stages, first stage at node 10 (SPEC), last (longest blades) at node 7
    for node, m, name in [
        (10, 600.0, "turbine stage 1"),
        (9, 700.0, "turbine stage 2"),
        (8, 800.0, "turbine stage 3"),
        (7, 900.0, "turbine stage 4"),
    ]:
        disc(
            node,
            m * s,
            0.70,
            name,
            "disc rim + blades outside the 1.0 m hub annulus; mass grows with blade length",
        )
    # compressor: 18 stages lumped 5-5-4-4 (inlet stages at node 16 have the longest blades)
    for node, m, name in [
        (13, 450.0, "compressor stages 15-18"),
        (14, 500.0, "compressor stages 11-14"),
        (15, 600.0, "compressor stages 6-10"),
        (16, 700.0, "compressor stages 1-5"),
    ]:
        disc(
            node,
            m * s,
            0.60,
            name,
            "disc rims + blades outside the drum annulus, lumped per 4-5 stages",
        )
    m_col = RHO * math.pi / 4 * (0.40**2 - D_COLLAR_SHAFT**2) * 0.08
    rg_col = math.sqrt((0.20**2 + (D_COLLAR_SHAFT / 2) ** 2) / 2)
    disc(
        22,
        m_col,
        rg_col,
        "thrust collar",
        "400 mm OD, 80 mm thick steel runner on the 0.25 m shaft (SPEC §3)",
    )
    disc(26, p["m_coupling"], 0.35, "coupling flanges + bolts", "rigid flanged load coupling (fit)")
    nb = BEARINGS["BRG4"]
    disc(
        33,
        p["m_ring"],
        0.45,
        "generator retaining ring + fan (drive end)",
        "end-winding retaining ring and fan hub (fit)",
    )
    disc(
        nb - 1,
        p["m_ring"],
        0.45,
        "generator retaining ring + fan (non-drive end)",
        "end-winding retaining ring and fan hub (fit)",
    )
    disc(
        41,
        p["m_exciter"],
        0.40,
        "exciter rotor",
        "brushless exciter armature + rectifier wheel (fit)",
    )
    return out


def generator_mass_diameter(p: dict[str, float]) -> float:
    """Generator body mass diameter that makes the rotor total exactly TARGET_MASS_KG."""
    q = dict(p, dm_generator=0.0)
    rows = sections(q)
    fixed = sum(
        RHO * math.pi / 4 * (r["od"] ** 2 - r["id"] ** 2) * r["L"] for r in rows if r["od"] > 0
    )
    fixed += sum(d["m"] for d in disks(p))
    body_len = sum(r["L"] for r in rows if r["od"] == 0.0)
    need = TARGET_MASS_KG - fixed
    return math.sqrt(max(need, 1.0) / (RHO * math.pi / 4 * body_len))


def bearing_coefficients(p: dict[str, float], name: str) -> tuple[float, float, float, float]:
    """(k_h, k_v, c_h, c_v) of one bearing at 3600 rpm."""
    kv, cv = p[f"k_v_{name}"], p[f"c_v_{name}"]
    return kv * p[f"khr_{name}"], kv, cv * p[f"chr_{name}"], cv


def bearing_table(k_h, k_v, c_h, c_v) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {k: [] for k in ("kxx", "kxz", "kzx", "kzz", "cxx", "czz")}
    for n in SPEED_TABLE_RPM:
        s = max(n, N_FLOOR_RPM) / 3600.0
        kx, kz = k_h * s**K_SPEED_EXP, k_v * s**K_SPEED_EXP
        out["kxx"].append(kx)
        out["kzz"].append(kz)
        out["kxz"].append(CROSS * math.sqrt(kx * kz))
        out["kzx"].append(CROSS * math.sqrt(kx * kz))
        out["cxx"].append(c_h * s**C_SPEED_EXP)
        out["czz"].append(c_v * s**C_SPEED_EXP)
    return out


def _fl(x: float) -> str:
    return f"{x:.8g}" if abs(x) < 1e4 else f"{x:.5e}"


BEARING_NOTES = {
    "BRG1": "turbine exhaust-end journal on the exhaust-casing strut support",
    "BRG2": "compressor inlet-end journal, next to the thrust bearing",
    "BRG3": "generator drive-end journal on the end-shield pedestal",
    "BRG4": "generator non-drive-end journal; carries the overhung exciter",
}


def make_toml(p: dict[str, float]) -> str:
    p = dict(p)
    p["dm_generator"] = generator_mass_diameter(p)
    rows = sections(p)
    L: list[str] = []
    w = L.append
    w("# Representative W501D-class gas turbine + generator rotor (SPEC §1).")
    w("# GENERATED by assets/w501d/build_model.py from its PARAMS (calibrated with --fit);")
    w("# edit PARAMS there and re-run. Format reference: docs/model_format.md. SI units.")
    w("# Calibration at 3600 rpm without the thrust bearing: `ssv calibration`.")
    w("")
    w("[model]")
    w('name = "W501D-class gas turbine (representative)"')
    w(
        'description = "41 Timoshenko elements, 42 nodes, 17.52 m, 48 758 kg; turbine, combustor, '
        'compressor, thrust collar, coupling, generator, exciter (left to right)"'
    )
    w("")
    w("[operating]")
    w("speed_rpm = 3600.0      # constant speed, 60 Hz grid")
    w("gravity_m_s2 = 9.81     # toward -z")
    w("")
    w("[damping]")
    a, b = p["rayleigh_alpha_1_s"], p["rayleigh_beta_s"]

    def zeta(f_hz):  # Rayleigh damping ratio alpha/(2 omega) + beta omega/2
        return a / (4 * math.pi * f_hz) + b * math.pi * f_hz

    w("# Rayleigh structural damping C_d = alpha M + beta K on the lateral DOFs (representative,")
    w(
        f"# calibrated with the bearings, --fit): {zeta(20):.1%} of critical at 20 Hz, "
        f"{zeta(50):.1%} at 50 Hz, {zeta(100):.1%} at 100 Hz."
    )
    w(f"alpha_1_s = {a:.4g}")
    w(f"beta_s = {b:.4g}")
    w("")
    w("[[materials]]")
    w('name = "rotor steel"     # forged 26NiCrMoV class')
    w(f"E_pa = {E:.4g}")
    w(f"nu = {NU}")
    w(f"rho_kg_m3 = {RHO:.0f}")
    w("")
    w("[thrust_collar]")
    w("node = 22                 # SPEC §1 (alternative studied location: node 18)")
    w('bearing_file = "thrust_bearing.toml"')
    w("")
    w("[stations]")
    w("turbine_stage_1 = 10")
    w("turbine_unbalance = 6")
    w("generator_unbalance = 37")
    w("coupling = 26")
    w("exciter = 41")
    w("")
    w("[shaft]")
    w("# Shaft elements, left (node 0, turbine end) to right (node 41, exciter end).")
    w("# od/id: mass diameters; od_stiff/id_stiff: stiffness diameters (<= mass).")
    w(
        f"# Generator body mass diameter {p['dm_generator']:.4f} m is solved so the rotor weighs "
        f"{TARGET_MASS_KG:.0f} kg."
    )
    w("elements = [")
    node = 0
    for r in rows:
        if r["note"]:
            w(f"  # --- {r['label']}: {r['note']}")
        items = [f"length_m = {_fl(r['L'])}", f"od_m = {_fl(r['od'])}"]
        if r["id"]:
            items.append(f"id_m = {_fl(r['id'])}")
        if r["ods"] != r["od"]:
            items.append(f"od_stiff_m = {_fl(r['ods'])}")
        if r["ids"] != r["id"]:
            items.append(f"id_stiff_m = {_fl(r['ids'])}")
        items.append(f'label = "{r["label"]}"')
        w(f"  {{ {', '.join(items)} }},  # nodes {node}-{node + 1}")
        node += 1
    w("]")
    w("")
    w("# Rigid discs: mass and inertia representative (Ip = m r_g^2, Id = Ip/2).")
    for d in disks(p):
        w("[[disks]]")
        w(f'name = "{d["name"]}"   # {d["why"]}')
        w(f"node = {d['node']}")
        w(f"mass_kg = {_fl(d['m'])}")
        w(f"Id_kg_m2 = {_fl(d['Id'])}")
        w(f"Ip_kg_m2 = {_fl(d['Ip'])}")
    w("")
    w("# Residual unbalance (SPEC §1), phase 0; force rotates with the shaft.")
    for node, me, name in ((6, 0.3, "turbine"), (37, 0.2, "generator")):
        w("[[unbalances]]")
        w(f'name = "{name}"')
        w(f"node = {node}")
        w(f"me_kg_m = {me}")
        w("phase_deg = 0.0")
    w("")
    w("# Tilting-pad journal bearings, linearized; force on shaft f = -K [u,w] - C [u',w'].")
    w("# Effective coefficients of oil film + pedestal in series, calibrated at 3600 rpm (--fit).")
    w("# Vertical > horizontal: static load on the lower pads and a vertically stiffer pedestal")
    w(
        "# (the horizontal pedestal compliance dominates k_xx). Speed law k ~ (N/3600)^"
        f"{K_SPEED_EXP}, c ~ (N/3600)^{C_SPEED_EXP},"
    )
    w(
        f"# held below {N_FLOOR_RPM:.0f} rpm; cross k_xz = k_zx = {CROSS:.0%} of sqrt(k_xx k_zz) "
        "(tilting pads: nearly no cross coupling)."
    )
    for name, nd in BEARINGS.items():
        kh, kv, ch, cv = bearing_coefficients(p, name)
        t = bearing_table(kh, kv, ch, cv)
        w("")
        w("[[journal_bearings]]")
        w(f'name = "{name}"   # {BEARING_NOTES[name]}')
        w(f"node = {nd}")
        w(f"# at 3600 rpm: k_h {kh:.3g}, k_v {kv:.3g} N/m; c_h {ch:.3g}, c_v {cv:.3g} N s/m")
        w("speed_rpm = [" + ", ".join(f"{s:.0f}" for s in SPEED_TABLE_RPM) + "]")
        for key, unit in (
            ("kxx", "n_m"),
            ("kxz", "n_m"),
            ("kzx", "n_m"),
            ("kzz", "n_m"),
            ("cxx", "n_s_m"),
            ("czz", "n_s_m"),
        ):
            w(f"{key}_{unit} = [" + ", ".join(f"{v:.4e}" for v in t[key]) + "]")
    w("")
    return "\n".join(L)


def write(p: dict[str, float], path: Path = HERE / "rotor.toml") -> Path:
    path.write_text(make_toml(p))
    return path


# ---------------------------------------------------------------------------- calibration
# Forward-difference step of the fit's Jacobian, in log(parameter): 1 %. The model file
# keeps 5 significant digits of the bearing tables, so a smaller step would be lost in the
# rounding; a 1 % step resolves each derivative to about 0.5 %.
FD_STEP = 1e-2
PULL = 0.03  # weak pull of log(parameter) towards the start values (regularises flat directions)


def _bound(key: str) -> tuple[float, float]:
    return BOUNDS[key] if key in BOUNDS else BOUNDS[key.split("_BRG")[0]]


def calibration(p: dict[str, float]):
    """SPEC §1 calibration table of a parameter set (thrust bearing absent)."""
    import tempfile

    sys.path.insert(0, str(HERE.parent.parent))
    from solver.calibration import calibration_table

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "rotor.toml"
        f.write_text(make_toml(p).replace('bearing_file = "thrust_bearing.toml"', ""))
        return calibration_table(f)


def fit(
    p0: dict[str, float],
    max_nfev: int = 100,
    verbose: int = 1,
    only: tuple[str, ...] = (),
    h_weight: float = 1.0,
) -> dict[str, float]:
    """Least-squares calibration of PARAMS against SPEC §1 (frequencies, shapes, h, static tilt).

    Residual: :func:`solver.calibration.calibration_residuals` of the shape-matched table of
    :func:`solver.calibration.calibration_table`, plus ``PULL`` times the log change of every
    parameter. Unknowns ``x = log(p / p0)`` inside ``BOUNDS``; trust-region reflective least
    squares with a forward-difference Jacobian of step ``FD_STEP`` and Jacobian scaling.
    ``only``: fit just the PARAMS whose names start with one of these prefixes (the others
    stay fixed), e.g. the bearing damping with a larger ``h_weight``."""
    import numpy as np
    from scipy.optimize import least_squares

    sys.path.insert(0, str(HERE.parent.parent))
    from solver.calibration import calibration_residuals

    keys = [k for k in p0 if not only or k.startswith(only)]
    fixed = {k: v for k, v in p0.items() if k not in keys}
    log0 = np.log([p0[k] for k in keys])
    lo = np.log([_bound(k)[0] for k in keys]) - log0
    hi = np.log([_bound(k)[1] for k in keys]) - log0
    x0 = np.clip(np.zeros(len(keys)), lo + 1e-9, hi - 1e-9)

    def params(x):
        return dict(fixed, **dict(zip(keys, np.exp(log0 + x), strict=True)))

    def resid(x):
        r = calibration_residuals(calibration(params(x)), h_weight=h_weight)
        return np.concatenate([r, PULL * x])

    def jac(x):
        r0 = resid(x)
        J = np.empty((r0.size, x.size))
        for j in range(x.size):
            h = FD_STEP if x[j] + FD_STEP <= hi[j] else -FD_STEP
            e = np.zeros_like(x)
            e[j] = h
            J[:, j] = (resid(x + e) - r0) / h
        return J

    sol = least_squares(
        resid, x0, jac=jac, bounds=(lo, hi), x_scale="jac", max_nfev=max_nfev, verbose=verbose
    )
    out = dict(p0)
    out.update({k: float(f"{v:.4g}") for k, v in zip(keys, np.exp(log0 + sol.x), strict=True)})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument(
        "--fit",
        action="store_true",
        help="re-calibrate PARAMS and print them (paste into PARAMS, then run without --fit)",
    )
    ap.add_argument(
        "--only", default="", help="comma-separated PARAMS prefixes to fit (default: all)"
    )
    ap.add_argument("--h-weight", type=float, default=1.0, help="weight of the damping residuals")
    ap.add_argument("--max-nfev", type=int, default=100, help="least-squares iterations")
    args = ap.parse_args()
    if args.fit:
        only = tuple(s for s in args.only.split(",") if s)
        p = fit(PARAMS, max_nfev=args.max_nfev, only=only, h_weight=args.h_weight)
        print(json.dumps(p, indent=1))
        for row in calibration(p).rows:
            print(
                f"mode {row.ref.number:2d}: {row.frequency_hz:7.2f} Hz ({row.error:+.1%}), "
                f"h {row.h:.3f} (ref {row.ref.h:.2f}), {'ok' if row.ok else 'MISS'}",
                file=sys.stderr,
            )
    else:
        print(f"wrote {write(PARAMS)}")


if __name__ == "__main__":
    main()
