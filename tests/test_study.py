"""Parameter studies (issue 11 item 9): study files, the Dask runner, resume, the summary.

References independent of the study code: the frequency-domain solution of the coupled
linearized system (``solver.linear.harmonic.frf``) for the amplitude of the axial-sine line,
the linearity of a linear film in the forcing amplitude, the serial run for the cluster run
(bit for bit), and ``ssv simulate`` itself for a case's record.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from solver.cli.main import main
from solver.doe.runner import RunnerError
from solver.paths import ASSETS
from solver.signals.records import read_time_history
from solver.study import StudyError, read_study, run_study, summary_dict
from solver.study.summary import summary_csv

F_SINE = 55.0  # Hz: 40 Hz above the axial mode (13.5 Hz), far from every lateral one
TINY = f"""
[study]
name = "tiny"
description = "linear film, axial sine amplitude"

[defaults]
load_kn = 0
duration_s = 0.6
force_model = "linear"
reduction = "cb:20"
unbalance = false
axial_sine = {{ kn = 2, hz = {F_SINE}, start_s = 0 }}

[grid]
"axial_sine.kn" = [2, 6, 3000]   # 3000 kN drives the collar into the wall at once

[analysis]
channels = ["y_collar"]
t_start_s = 0.2
"""


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("study") / "tiny.toml"
    path.write_text(TINY)
    return read_study(path)


@pytest.fixture(scope="module")
def serial(tiny, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    run = run_study(tiny, out, scheduler="serial", progress=False)
    return run, summary_dict(run)


def _records(run):
    return [None if o is None or not o.get("record") else read_time_history(run.out / o["record"])
            for o in run.outcomes]  # fmt: skip


def _axial(summary, index):
    row = summary["case_results"][index]
    (peak,) = [p for p in row["analysis"]["channels"]["y_collar"]["peaks"]
               if p["label"] == "axial"]  # fmt: skip
    return peak


# ------------------------------------------------------------------ the study file
def test_grid_cases_are_ssv_simulate_command_lines(tiny):
    assert [c.name for c in tiny.cases] == [f"axial_sine.kn={a}" for a in (2, 6, 3000)]
    assert tiny.parameters == ("axial_sine.kn",)
    assert [c.parameters["axial_sine.kn"] for c in tiny.cases] == [2, 6, 3000]
    args = tiny.cases[1].args()  # parsed by the ssv simulate parser itself
    assert args.axial_sine.amplitude_n == 6e3 and args.axial_sine.frequency_hz == F_SINE
    assert args.axial_sine.start_s == 0.0 and args.unbalance is False
    assert args.reduction == "cb:20" and args.force_model == "linear"
    assert "--axial-sine=6@55@0" in tiny.cases[1].command


def test_the_shipped_example_study_reads():
    study = read_study(ASSETS / "studies" / "axial_sine_amplitude.toml")
    assert study.parameters == ("axial_sine.kn",)
    kn = [c.parameters["axial_sine.kn"] for c in study.cases]
    assert kn == [2, 4, 6, 8, 10, 12, 14]
    args = study.cases[-1].args()
    assert args.axial_sine.amplitude_n == 14e3 and args.axial_sine.frequency_hz == 16.0
    assert args.unbalance and args.load_kn == 0 and args.reduction == "cb:40"


BAD = [
    # (text replacing or added to the tiny study, entry named, problem named)
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\nloadkn = 3', "defaults.loadkn", "unknown field"),
    ('[defaults]\nduration_s = "long"\nload_kn = 0', "defaults.duration_s", "expected a number"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\nunbalance = "yes"', "defaults.unbalance",
     "true or false"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\naxial_sine = "2@x"', "case 0 (case0).axial_sine",
     "not numbers"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\naxial_sine = {kn = 2}',
     "defaults.axial_sine.hz", "missing required part"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\naxial_sine = {kn = 2, hz = 16, phase = 1}',
     "defaults.axial_sine.phase", "unknown part"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\nforce_model = "magic"',
     "defaults.force_model", "must be one of"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\n[grid]\nload_kn = 5', "grid.load_kn",
     "non-empty list"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\n[grid]\n"axial_sine.kn" = [1, 2]',
     "grid.axial_sine.kn", "no axial_sine table"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\nradial_noise = ["BRG9:1"]',
     "case 0 (case0).radial_noise[0].station", "unknown node or station"),
    ('[defaults]\nload_kn = 0', "case 0 (case0).duration_s", "missing required field"),
    ('[defaults]\nduration_s = 0.2', "case 0 (case0).load_kn", "load_ramp"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\nreduction = "cb40"',
     "case 0 (case0).reduction", "cb:N"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\nforce_model = "linear"\n'
     "no_thrust_damping = true", "case 0 (case0).no_thrust_damping", "damping"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\n[analysis]\nchannels = ["y_coller"]',
     "analysis.channels", "no channel 'y_coller'"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\n[analysis]\nt_start_s = 0.5',
     "case 0 (case0).duration_s", "analysis window"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\n[[case]]\nname = "a"\n[[case]]\nname = "a"',
     "case", "unique"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\n[[case]]\nname = "a"\nload_kn = -50\n'
     "[[case]]\nname = \"b\"\nload_kn = [1]", "case[1].load_kn", "expected a number"),
    ('[defaults]\nduration_s = 0.2\nload_kn = 0\n[sweep]\nload_kn = [1]', "sweep",
     "unknown key"),
    ("[defaults\nduration_s = 0.2", "", "not valid TOML"),
]  # fmt: skip


@pytest.mark.parametrize("text, entry, problem", BAD)
def test_a_bad_study_file_names_file_case_and_field(tmp_path, text, entry, problem):
    path = tmp_path / "bad.toml"
    path.write_text(text + "\n")
    with pytest.raises(StudyError) as info:
        read_study(path)
    err = info.value
    assert err.file == str(path) and err.entry == entry, str(err)
    assert problem in err.problem, str(err)
    assert str(path) in str(err)


def test_the_cli_reports_a_bad_study_file_with_exit_status_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text("[defaults]\nduration_s = 0.2\nload_kn = 0\nloadkn = 3\n")
    assert main(["study", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    assert "defaults.loadkn: unknown field" in capsys.readouterr().err


# ------------------------------------------------------------------ physics of the summary
def test_axial_sine_peak_is_linear_in_amplitude_and_equals_the_harmonic_solution(serial):
    from solver.coupled import bearing_linearization, coupled_equilibrium, load_machine
    from solver.coupled.system import coupled_system
    from solver.forces import make_force_model
    from solver.linear.harmonic import frf
    from solver.paths import default_model_path

    run, s = serial
    p2, p6 = _axial(s, 0), _axial(s, 1)
    for p in (p2, p6):  # the line sits at the forcing frequency, labelled as its fundamental
        assert p["kind"] == "fundamental" and p["freq_hz"] == pytest.approx(F_SINE, rel=1e-4)
    assert p6["amplitude"] / p2["amplitude"] == pytest.approx(3.0, rel=0.01)
    assert s["columns"] == [{"channel": "y_collar", "label": "axial", "unit": "m"}]
    # the steady response of the coupled linearized system (full model, frequency domain)
    machine = load_machine(default_model_path())
    W = machine.rotor.speed_rad_s
    fm = make_force_model("linear", machine.thrust, speed_rad_s=W, load_n=0.0)
    eq = coupled_equilibrium(machine, 0.0, force_model=fm)
    sys = coupled_system(machine, bearing_linearization(machine, eq, W, fm), W)
    H = frf(sys, machine.axial_dof, machine.axial_dof, [F_SINE]).H[0, 0]
    assert p2["amplitude"] == pytest.approx(abs(H) * 2e3, rel=0.01)
    assert 1e-7 < p2["amplitude"] < 1e-6  # m: a small motion, well inside the film


def test_a_failed_case_is_recorded_and_the_study_goes_on(serial):
    run, s = serial
    assert run.complete and str(run.status) == "ok"
    assert [r["status"] for r in s["case_results"]] == ["ok", "ok", "outside_domain"]
    assert s["statuses"] == {"ok": 2, "outside_domain": 1}
    bad = s["case_results"][2]
    assert "outside the domain" in bad["message"] and "t = " in bad["message"]
    assert 0 < bad["simulated_s"] < 0.05 and "amplitudes" not in bad
    rec = read_time_history(bad["file"])  # the record up to the stop is kept
    assert rec.metadata["status"] == "outside_domain"
    assert abs(rec.channel("y_collar")).max() > 100e-6  # m: it reached the wall
    assert "outside the domain" in summary_csv(s).splitlines()[3]


def test_a_case_that_cannot_start_is_recorded_with_its_status(tmp_path):
    # 5 MN is beyond the bearing's capacity: no film above the failure threshold carries it
    path = tmp_path / "overload.toml"
    path.write_text('[defaults]\nduration_s = 0.05\nforce_model = "linear"\nreduction = "cb:10"\n'
                    "[grid]\nload_kn = [5000]\n")  # fmt: skip
    run = run_study(read_study(path), tmp_path / "out", scheduler="serial", progress=False)
    assert run.complete
    (row,) = summary_dict(run)["case_results"]
    assert row["status"] == "film_failure" and "minimum film" in row["message"]
    assert row["file"] is None and "amplitudes" not in row


# ------------------------------------------------------------------ Dask, resume
def test_local_cluster_equals_the_serial_run_bit_for_bit(tiny, serial, tmp_path):
    ref, s_ref = serial
    run = run_study(tiny, tmp_path / "dask", workers=2, progress=False)
    assert run.run.scheduler == "local" and run.run.workers == 2 and run.complete
    assert all(o["worker_pid"] != os.getpid() for o in run.outcomes)  # ran in the workers
    for a, b in zip(_records(ref), _records(run), strict=True):
        assert a.channel_names == b.channel_names
        assert np.array_equal(a.time_s, b.time_s) and np.array_equal(a.data, b.data)
    s = summary_dict(run)
    for ra, rb in zip(s_ref["case_results"], s["case_results"], strict=True):
        assert ra["status"] == rb["status"] and ra["message"] == rb["message"]
        assert ra.get("amplitudes") == rb.get("amplitudes")


def test_an_interrupted_study_resumes_without_recomputing_finished_cases(tiny, serial, tmp_path):
    ref, _ = serial
    out = tmp_path / "resume"
    first = run_study(tiny, out, scheduler="serial", progress=False, max_cases=1)
    assert str(first.status) == "interrupted" and first.run.computed == (0,)
    assert first.outcomes[1] is None and first.outcomes[2] is None
    partial = summary_dict(first)
    assert [r["status"] for r in partial["case_results"]] == ["ok", "pending", "pending"]
    kept = out / tiny.cases[0].file_name
    stamp = kept.stat().st_mtime_ns
    again = run_study(tiny, out, scheduler="serial", progress=False)
    assert again.run.reused == (0,) and again.run.computed == (1, 2) and again.complete
    assert kept.stat().st_mtime_ns == stamp  # the finished record was not rewritten
    for a, b in zip(_records(ref), _records(again), strict=True):
        assert np.array_equal(a.data, b.data)
    # a record removed by hand is computed again, alone
    (out / tiny.cases[1].file_name).unlink()
    third = run_study(tiny, out, scheduler="serial", progress=False)
    assert third.run.computed == (1,) and third.run.reused == (0, 2)
    assert np.array_equal(_records(third)[1].data, _records(ref)[1].data)


def test_another_study_in_the_same_output_is_refused(serial, tmp_path):
    run, _ = serial
    other = tmp_path / "other.toml"
    other.write_text(TINY.replace("[2, 6, 3000]", "[2, 7, 3000]"))
    with pytest.raises(RunnerError, match="case 001"):
        run_study(read_study(other), run.out, scheduler="serial", progress=False)


# ------------------------------------------------------------------ CLI
def test_cli_study_json_table_and_plot(tiny, serial, tmp_path, capsys):
    run, s_ref = serial
    argv = ["study", str(tiny.source), "--out", str(run.out), "--scheduler", "serial",
            "--no-progress"]  # fmt: skip
    assert main([*argv, "--json", "--plot", str(tmp_path / "plots")]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["computed"] == [] and s["reused"] == [0, 1, 2]  # nothing to do: all finished
    assert s["parameters"] == ["axial_sine.kn"] and s["statuses"]["outside_domain"] == 1
    assert [r["amplitudes"] for r in s["case_results"][:2]] == [
        r["amplitudes"] for r in s_ref["case_results"][:2]]  # fmt: skip
    assert Path(s["files"]["csv"]).is_file() and Path(s["files"]["peaks"]).is_file()
    (plot,) = s["plots"]
    assert plot.endswith("study_y_collar.png") and Path(plot).stat().st_size > 10_000
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "y_collar[axial] um" in text and "outside_domain" in text
    amp_um = _axial(s_ref, 0)["amplitude"] * 1e6
    assert f"{amp_um:.4g}" in text


def test_a_case_record_equals_ssv_simulate_with_the_same_options(
    tiny, serial, tmp_path, monkeypatch
):
    from solver import _jit

    # the kernels of the study's cases (run.one_kernel_path), not the CLI's auto mode
    monkeypatch.setitem(_jit._state, "mode", "compiled")
    run, _ = serial
    case = tiny.cases[0]
    out = tmp_path / "cli.npz"
    assert main(["simulate", *case.argv, "--out", str(out), "--no-progress"]) == 0
    a, b = read_time_history(out), _records(run)[0]
    assert a.channel_names == b.channel_names and np.array_equal(a.data, b.data)
