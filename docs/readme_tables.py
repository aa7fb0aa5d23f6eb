"""Regenerate the computed result tables of README.md from the solver's result objects.

Numbers in the README are never typed by hand: each computed table sits between two marker
comments and this script rewrites what is between them::

    <!-- table:NAME -->
    (generated markdown)
    <!-- /table:NAME -->

Tables (all on the shipped model, ``assets/w501d/``):

- ``calibration`` (about 0.5 s): :func:`solver.calibration.calibration_table`, the matched
  modes and the gravity rotations (what ``ssv calibration`` prints);
- ``load-sweep`` (about 6 s): :func:`solver.coupled.load_sweep` at ``LOAD_SWEEP_KN``, the
  coupled equilibrium, the axial mode and the MAC-tracked modes (``ssv load-sweep``).

The benchmark timings of the README's "Performance" section are not generated: they are
wall times of the ``benchmarks/*.py`` scripts on one machine, typed from their output.

Usage (from the repository root; the package must be installed, ``pip install -e .``)::

    python docs/readme_tables.py                # rewrite every table in README.md
    python docs/readme_tables.py calibration    # only the named table(s)
    python docs/readme_tables.py --check        # exit 1 and print a diff if README.md differs

Run it after any change to the model files or the solver that moves a number, and commit the
README with the change; ``tests/test_readme_tables.py`` runs ``--check``.
"""

from __future__ import annotations

import argparse
import difflib
import re
import sys
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

README = Path(__file__).resolve().parents[1] / "README.md"
#: static axial loads of the README's coupled table, kN (both ends of SPEC §4's range, the
#: reference's tilt-stiffness minimum near −15 kN and zero load)
LOAD_SWEEP_KN = (-200.0, -150.0, -100.0, -50.0, -15.0, 0.0, 25.0, 50.0)
LOAD_SWEEP_N_MODES = 12  # lowest modes tracked, as `ssv load-sweep` does by default


def _row(cells: Sequence[object]) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _table(header: Sequence[object], rows: Sequence[Sequence[object]]) -> list[str]:
    return [_row(header), _row(["---"] * len(header)).replace(" ", ""), *map(_row, rows)]


def calibration_markdown(model_dir: Path | None = None) -> str:
    """Model versus the reference study (SPEC §1): matched modes and gravity rotations."""
    from solver.calibration import calibration_table
    from solver.paths import default_model_path

    res = calibration_table(default_model_path() if model_dir is None else model_dir)
    header = ["ref", "shape", "ref Hz", "model Hz", "error (tol)", "ref h", "model h",
              "model direction / region", "model #"]  # fmt: skip
    rows = [
        [
            r.ref.number,
            r.ref.shape,
            f"{r.ref.frequency_hz:.2f}",
            f"{r.frequency_hz:.2f}",
            f"{r.error * 100:+.1f} % (±{r.ref.tolerance:.0%})",
            f"{r.ref.h:.2f}",
            f"{r.h:.3f}",
            f"{r.direction} / {r.region}",
            r.model_number,
        ]
        for r in sorted(res.rows, key=lambda r: r.ref.number)
    ]
    lines = _table(header, rows)
    for rot in res.rotations:
        target = "" if rot.tolerance is None else f"; target ±{rot.tolerance * 100:.0f} %"
        lines += [
            "",
            f"Gravity rotation at node {rot.node}: model {rot.model_rad:.3e} rad, reference "
            f"{rot.reference_rad:.3e} rad ({rot.error * 100:+.1f} %{target}).",
        ]
    return "\n".join(lines)


def _f_h(f: float, h: float) -> str:
    return f"{f:.2f} / {h:.3f}" if np.isfinite(f) else "–"


def load_sweep_markdown(model_dir: Path | None = None, loads_kn=LOAD_SWEEP_KN) -> str:
    """Coupled equilibrium, axial mode and MAC-tracked modes versus static load (SPEC §4)."""
    from solver.coupled import load_machine, load_sweep
    from solver.model.rotor import RPM
    from solver.paths import default_model_path

    machine = load_machine(default_model_path() if model_dir is None else model_dir)
    sw = load_sweep(machine, np.asarray(loads_kn, float) * 1e3, n_modes=LOAD_SWEEP_N_MODES)
    n_tracks = sw.frequency_hz.shape[1]  # a track opens/closes where a mode enters/leaves
    rows = [
        ["y [µm]", *(f"{v * 1e6:.1f}" for v in sw.y_m)],
        ["θ collar [µrad]", *(f"{v * 1e6:.1f}" for v in sw.theta_rad)],
        ["M_x [N m]", *(f"{v:.0f}" for v in sw.mx_nm)],
        ["axial mode [Hz]", *(f"{v:.2f}" for v in sw.axial_frequency_hz)],
        ["axial mode h", *(f"{v:.3f}" for v in sw.axial_h)],
    ]
    for j in range(n_tracks):
        rows.append([f"track {j + 1} f [Hz] / h", *map(_f_h, sw.frequency_hz[:, j], sw.h[:, j])])
    header = ["load [kN]", *(f"{v / 1e3:g}" for v in sw.load_n)]
    absent = "; –: track absent at that load" if not np.isfinite(sw.frequency_hz).all() else ""
    caption = (
        f"At {machine.rotor.speed_rad_s / RPM:.0f} rpm on the shipped model (`ssv load-sweep` "
        f"prints the same; the lowest {LOAD_SWEEP_N_MODES} modes in MAC tracks{absent}):"
    )
    return "\n".join([caption, "", *_table(header, rows)])


#: name -> generator of the markdown between ``<!-- table:name -->`` and its closing marker
TABLES: dict[str, Callable[[], str]] = {
    "calibration": calibration_markdown,
    "load-sweep": load_sweep_markdown,
}


def _markers(name: str) -> tuple[str, str]:
    return f"<!-- table:{name} -->", f"<!-- /table:{name} -->"


def marker_names(text: str) -> list[str]:
    """Names of the opening table markers (each alone on its line) in a document, in order."""
    return re.findall(r"^<!-- table:([\w-]+) -->$", text, flags=re.M)


def replace_block(text: str, name: str, body: str) -> str:
    """``text`` with the lines between the markers of ``name`` replaced by ``body``.

    A marker is a line of its own. The generated block is surrounded by blank lines so that
    a table never runs into a marker. Raises ValueError unless each marker occurs exactly
    once, the opening one first."""
    start, end = (re.compile(f"^{re.escape(m)}$", re.M) for m in _markers(name))
    s, e = list(start.finditer(text)), list(end.finditer(text))
    if len(s) != 1 or len(e) != 1 or e[0].start() < s[0].end():
        raise ValueError(
            f"expected one line '{start.pattern[1:-1]}' followed by one line "
            f"'{end.pattern[1:-1]}', found {len(s)} and {len(e)}"
        )
    return text[: s[0].end()] + "\n\n" + body.strip("\n") + "\n\n" + text[e[0].start() :]


def render(text: str, names: Sequence[str]) -> str:
    """The document with the named tables regenerated."""
    for name in names:
        text = replace_block(text, name, TABLES[name]())
    return text


def check(names: Sequence[str], path: Path | None = None) -> str:
    """Unified diff between the document (default README.md) and its regenerated tables
    ('' when they agree)."""
    path = README if path is None else path
    old = path.read_text()
    new = render(old, names)
    diff = difflib.unified_diff(
        old.splitlines(keepends=True),
        new.splitlines(keepends=True),
        fromfile=f"{path.name} (committed)",
        tofile=f"{path.name} (regenerated)",
    )
    return "".join(diff)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "tables", nargs="*", metavar="TABLE", help=f"default: all of {', '.join(TABLES)}"
    )
    parser.add_argument(
        "--check", action="store_true", help="change nothing; exit 1 with a diff if stale"
    )
    args = parser.parse_args(argv)
    names = args.tables or list(TABLES)
    if unknown := [n for n in names if n not in TABLES]:
        parser.error(f"unknown table(s) {', '.join(unknown)}; known: {', '.join(TABLES)}")
    if args.check:
        diff = check(names)
        if diff:
            sys.stdout.write(diff)
            print(f"\n{README.name} is out of date: run `python docs/readme_tables.py`")
            return 1
        print(f"{README.name}: tables up to date ({', '.join(names)})")
        return 0
    text = README.read_text()
    new = render(text, names)
    if new != text:
        README.write_text(new)
    print(f"{README.name}: {'rewrote' if new != text else 'unchanged'} {', '.join(names)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
