"""Build (and re-calibrate) the representative W501D-class rotor file ``rotor.toml``.

The shipped ``rotor.toml`` is *generated* by this script from the parameter set ``PARAMS``
below, so every representative number has one documented origin:

    python assets/w501d/build_model.py            # write rotor.toml from PARAMS
    python assets/w501d/build_model.py --fit      # least-squares calibration of PARAMS
                                                  # against SPEC §1, prints the new PARAMS

The fit is deterministic (trust-region least squares from the PARAMS start, no random
numbers). ``ssv calibration`` prints the model-versus-reference table of the shipped file.

Layout (SPEC §1): 41 elements, 42 nodes, 17.52 m; left to right turbine, combustor,
compressor, thrust collar, coupling span, generator, exciter. BRG1 node 3, thrust collar
node 22, BRG3 node 32 fixed by SPEC; BRG2 (node 17) and BRG4 (node 39) representative.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
TARGET_MASS_KG = 48_758.0  # SPEC §1
RHO = 7850.0  # kg/m^3, forged rotor steel (26NiCrMoV)
E = 2.07e11  # Pa
NU = 0.29

# Calibrated parameter set (output of --fit; see module docstring). SI units.
PARAMS: dict[str, float] = {
    # journal bearing direct stiffness / damping at 3600 rpm (N/m, N s/m), film + pedestal
    "k_h_BRG1": 1.8e8, "k_v_BRG1": 4.0e8, "c_h_BRG1": 2.0e5, "c_v_BRG1": 3.0e5,
    "k_h_BRG2": 1.8e8, "k_v_BRG2": 4.0e8, "c_h_BRG2": 2.0e5, "c_v_BRG2": 3.0e5,
    "k_h_BRG3": 1.8e8, "k_v_BRG3": 3.2e8, "c_h_BRG3": 2.0e5, "c_v_BRG3": 3.0e5,
    "k_h_BRG4": 1.8e8, "k_v_BRG4": 3.2e8, "c_h_BRG4": 2.0e5, "c_v_BRG4": 3.0e5,
    # stiffness outer diameters of the built-up sections and shaft diameters (m)
    "ds_turbine": 0.70,
    "ds_compressor": 0.70,
    "ds_generator": 0.72,
    "d_thrust": 0.34,
    "d_coupling": 0.40,
    "d_exciter": 0.35,
}

# physical bounds of the fit (m): shafts that carry the full ~100 MW torque stay >= 0.30 m
BOUNDS = {
    "ds_turbine": (0.50, 0.80), "ds_compressor": (0.50, 0.80), "ds_generator": (0.55, 0.85),
    "d_thrust": (0.30, 0.38), "d_coupling": (0.33, 0.55), "d_exciter": (0.26, 0.40),
}
BEARINGS = {"BRG1": 3, "BRG2": 17, "BRG3": 32, "BRG4": 39}
SPEED_TABLE_RPM = [0.0, 600.0, 1200.0, 1800.0, 2400.0, 3000.0, 3600.0, 4200.0, 4800.0]
K_SPEED_EXP = -0.3  # k(N) = k_3600 (N/3600)^-0.3 (tilting pads: stiffness falls as S rises)
C_SPEED_EXP = -0.5  # c(N) = c_3600 (N/3600)^-0.5
N_FLOOR_RPM = 600.0  # below this the film is not developed: coefficients held at 600 rpm
COUPLING_BORE = 0.0  # load shaft bore ratio (solid)
COUPLING_MASS_KG = 600.0  # coupling flanges
CROSS = 0.02  # tilting-pad cross terms: k_xz = k_zx = 2 % of sqrt(k_xx k_zz)


def sections(p: dict[str, float]) -> list[dict]:
    """Element rows: (label, length, od, id, od_stiff, id_stiff, comment)."""
    rows = []

    def add(label, lengths, od, id_=0.0, ods=None, ids=None, note=""):
        for i, L in enumerate(lengths):
            rows.append(dict(label=label, L=L, od=od, id=id_, ods=od if ods is None else ods,
                             ids=id_ if ids is None else ids, note=note if i == 0 else ""))

    add("turbine-end shaft", [0.30, 0.35, 0.35], 0.34, note="stub and BRG1 journal (node 3)")
    add("turbine", [0.30] * 7, 0.80, ods=min(p["ds_turbine"], 0.80),
        note="bolted disc stack: mass of the full discs, stiffness of the tie-bolt/spigot core")
    add("combustor", [0.55, 0.55, 0.55], 0.75, 0.45, note="hollow torque tube under the combustors")
    add("compressor", [0.55] * 4, 0.80, ods=min(p["ds_compressor"], 0.80),
        note="18-stage disc drum, lumped stage discs at nodes 13..16")
    add("thrust shaft", [0.12] * 5, p["d_thrust"],
        note="BRG2 journal (node 17) and the thrust collar 0.6 m outboard (node 22); node 18 same diameter")
    add("coupling", [0.33] * 10, p["d_coupling"], p["d_coupling"] * COUPLING_BORE,
        note="load shaft and rigid coupling to the generator")
    gen_len = 5.47
    dm = p.get("dm_generator", 0.88)
    add("generator", [0.55], 0.45, note="generator drive-end journal (BRG3 at node 32)")
    add("generator", [(gen_len - 1.1) / 5] * 5, dm, ods=min(p["ds_generator"], dm) if dm else p["ds_generator"],
        note="slotted body: mass diameter incl. copper windings, stiffness of the slotted core")
    add("generator", [0.55], 0.45, note="generator non-drive-end journal (BRG4 at node 39)")
    add("exciter", [0.60, 0.60], p["d_exciter"], note="overhung exciter shaft")
    return rows


def disks() -> list[dict]:
    """Representative lumped discs: mass, radius of gyration (Ip = m r², Id = Ip/2 + small)."""
    out = []

    def disc(node, m, rg, name):
        Ip = m * rg * rg
        out.append(dict(node=node, m=m, Ip=Ip, Id=0.5 * Ip, name=name))

    # turbine: 4 stages, first stage at node 10 (SPEC), last (longest blades) at node 7
    for node, m, name in [(10, 900.0, "turbine stage 1"), (9, 1000.0, "turbine stage 2"),
                          (8, 1150.0, "turbine stage 3"), (7, 1400.0, "turbine stage 4")]:
        disc(node, m, 0.60, name)
    # compressor: 18 stages lumped 4-4-5-5 (inlet stages at node 16 have the longest blades)
    for node, m, name in [(13, 600.0, "compressor stages 15-18"), (14, 700.0, "compressor stages 11-14"),
                          (15, 850.0, "compressor stages 6-10"), (16, 1000.0, "compressor stages 1-5")]:
        disc(node, m, 0.50, name)
    disc(22, 34.5, 0.18, "thrust collar (400 mm OD, 80 mm thick)")
    disc(26, COUPLING_MASS_KG, 0.35, "coupling flanges + bolts")
    disc(33, 800.0, 0.45, "generator retaining ring + fan (drive end)")
    disc(38, 800.0, 0.45, "generator retaining ring + fan (non-drive end)")
    disc(41, 1100.0, 0.40, "exciter rotor")
    return out


def generator_mass_diameter(p: dict[str, float]) -> float:
    """Generator body mass diameter that makes the rotor total exactly TARGET_MASS_KG."""
    q = dict(p, dm_generator=0.0)
    rows = sections(q)
    fixed = sum(RHO * math.pi / 4 * (r["od"] ** 2 - r["id"] ** 2) * r["L"] for r in rows if r["od"] > 0)
    fixed += sum(d["m"] for d in disks())
    body_len = sum(r["L"] for r in rows if r["od"] == 0.0)
    need = TARGET_MASS_KG - fixed
    return math.sqrt(need / (RHO * math.pi / 4 * body_len))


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
    return f"{x:.6g}" if abs(x) < 1e4 else f"{x:.5e}"


def make_toml(p: dict[str, float]) -> str:
    p = dict(p)
    p["dm_generator"] = generator_mass_diameter(p)
    L: list[str] = []
    w = L.append
    w("# Representative W501D-class gas turbine + generator rotor (SPEC §1).")
    w("# GENERATED by assets/w501d/build_model.py from its PARAMS (calibrated with --fit);")
    w("# edit PARAMS there and re-run, or edit this file directly for experiments.")
    w("# Format reference: docs/model_format.md. SI units; keys carry their unit.")
    w("")
    w("[model]")
    w('name = "W501D-class gas turbine (representative)"')
    w('description = "41 Timoshenko elements, 42 nodes, 17.52 m, 48 758 kg; turbine, combustor, '
      'compressor, thrust collar, coupling, generator, exciter (left to right)"')
    w("")
    w("[operating]")
    w("speed_rpm = 3600.0      # constant speed, 60 Hz grid")
    w("gravity_m_s2 = 9.81     # toward -z")
    w("")
    w("[damping]")
    w("# Rayleigh structural damping C_d = alpha M + beta K on the lateral DOFs (representative:")
    w("# ~0.5 % at 100 Hz from beta; alpha 0 so rigid-body motion is undamped structurally).")
    w("alpha_1_s = 0.0")
    w("beta_s = 1.6e-5")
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
    w("elements = [")
    node = 0
    for r in sections(p):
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
    for d in disks():
        w("[[disks]]")
        w(f'name = "{d["name"]}"')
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
    w(f"# Direct terms calibrated at 3600 rpm (--fit); speed law k ~ (N/3600)^{K_SPEED_EXP},")
    w(f"# c ~ (N/3600)^{C_SPEED_EXP}, held below {N_FLOOR_RPM:.0f} rpm; cross k_xz = k_zx = "
      f"{CROSS:.0%} of sqrt(k_xx k_zz).")
    w("# Vertical coefficients exceed horizontal ones (static load on the lower pads, SPEC §1).")
    for name, nd in BEARINGS.items():
        t = bearing_table(p[f"k_h_{name}"], p[f"k_v_{name}"], p[f"c_h_{name}"], p[f"c_v_{name}"])
        w("")
        w("[[journal_bearings]]")
        w(f'name = "{name}"')
        w(f"node = {nd}")
        w("speed_rpm = [" + ", ".join(f"{s:.0f}" for s in SPEED_TABLE_RPM) + "]")
        for key, unit in (("kxx", "n_m"), ("kxz", "n_m"), ("kzx", "n_m"), ("kzz", "n_m"),
                          ("cxx", "n_s_m"), ("czz", "n_s_m")):
            w(f"{key}_{unit} = [" + ", ".join(f"{v:.4e}" for v in t[key]) + "]")
    w("")
    return "\n".join(L)


def write(p: dict[str, float], path: Path = HERE / "rotor.toml") -> Path:
    path.write_text(make_toml(p))
    return path


def fit(p0: dict[str, float]) -> dict[str, float]:
    """Least-squares calibration of PARAMS against SPEC §1 (frequencies, h, static tilt)."""
    import tempfile

    import numpy as np
    from scipy.optimize import least_squares

    sys.path.insert(0, str(HERE.parent.parent))
    from solver.calibration import calibration_residuals

    keys = list(p0)
    x0 = np.log([p0[k] for k in keys])

    def resid(x):
        p = dict(zip(keys, np.exp(x), strict=True))
        with tempfile.TemporaryDirectory() as d:
            f = Path(d) / "rotor.toml"
            f.write_text(make_toml(p).replace('bearing_file = "thrust_bearing.toml"', ""))
            r = calibration_residuals(f)
        reg = 0.05 * (x - x0)  # stay near the representative start
        return np.concatenate([r, reg])

    lo = np.log([BOUNDS.get(k, (p0[k] / 5, p0[k] * 5))[0] for k in keys])
    hi = np.log([BOUNDS.get(k, (p0[k] / 5, p0[k] * 5))[1] for k in keys])
    x0 = np.clip(x0, lo + 1e-9, hi - 1e-9)
    sol = least_squares(resid, x0, bounds=(lo, hi), x_scale=1.0, diff_step=2e-2, max_nfev=300, verbose=1)
    return {k: float(f"{v:.4g}") for k, v in zip(keys, np.exp(sol.x), strict=True)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--fit", action="store_true", help="re-calibrate PARAMS and print them")
    args = ap.parse_args()
    if args.fit:
        p = fit(PARAMS)
        print(json.dumps(p, indent=1))
        write(p)
    else:
        print(f"wrote {write(PARAMS)}")


if __name__ == "__main__":
    main()
