"""Designs of experiments, the dataset file and the parallel runner (issue 10, solver.doe).

Designs: Latin-hypercube strata, barrel membership, the ends warp, seeding, the mapping's
inverse. Generation: Dask (2-worker local cluster) equals serial bit for bit; an
interrupted run resumes without recomputing finished chunks (evaluations counted) and
gives the uninterrupted file; another run's parts directory and another bearing's dataset
are refused; FAILED states are recorded and kept out of the training subset; the CLI's
JSON has the keys of docs/dataset_format.md. Designs are tiny (a few dozen states).
"""

from __future__ import annotations

import json
import math
import re
import shlex
from dataclasses import replace

import numpy as np
import pytest

from solver.cli.main import main
from solver.doe import (
    DESIGN_KINDS,
    Chunk,
    Dataset,
    DatasetError,
    DesignSpace,
    RunnerError,
    build_design,
    explicit_design,
    full_factorial,
    generate_dataset,
    latin_hypercube,
    parse_design,
    parts_dir_of,
    read_dataset,
    run_chunks,
)
from solver.doe import dataset as dsmod
from solver.forces import STATUS_CODES
from solver.paths import REPO_ROOT, default_model_path
from solver.status import Status
from solver.thrust import load_thrust_bearing

OMEGA = 3600 * 2 * math.pi / 60
DOC = REPO_ROOT / "docs" / "dataset_format.md"
TINY = "lhs:12,ends:6,random:6"  # 24 states
CHUNK = 5  # 5 chunks, the last one short


@pytest.fixture(scope="module")
def spec():
    return load_thrust_bearing(default_model_path())


@pytest.fixture(scope="module")
def space(spec):
    return DesignSpace.of(spec, OMEGA)


@pytest.fixture(scope="module")
def tiny(space):
    return build_design(TINY, space, seed=11)


@pytest.fixture(scope="module")
def serial_ref(spec, space, tiny, tmp_path_factory):
    """The uninterrupted serial dataset of the tiny design."""
    out = tmp_path_factory.mktemp("ref") / "ref.npz"
    g = generate_dataset(spec, tiny, out, space=space, chunk=CHUNK, scheduler="serial",
                         progress=False)  # fmt: skip
    assert g.status is Status.OK and g.computed_states == len(tiny)
    return read_dataset(out, spec)


def assert_same_rows(a, b):
    for name in Dataset.ROW_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert np.array_equal(x, y, equal_nan=True), name  # bit for bit (NaN where failed)
    assert a.design_names == b.design_names


# ------------------------------------------------------------------------------ designs
@pytest.mark.parametrize("n, d", [(1, 6), (37, 6), (200, 7)])
def test_latin_hypercube_has_one_point_per_stratum(n, d):
    u = latin_hypercube(n, d, np.random.default_rng(3))
    assert u.shape == (n, d) and np.all((u >= -1) & (u < 1))
    strata = np.floor((u + 1) / 2 * n).astype(int)
    for j in range(d):
        assert np.array_equal(np.sort(strata[:, j]), np.arange(n))


def test_design_parts_keep_their_strata_and_levels(space):
    pts = build_design("lhs:50,ends:40,factorial:3x2x1x1x1x2", space, seed=5)
    assert len(pts) == 50 + 40 + 12 and pts.part_names == ("lhs:50", "ends:40",
                                                          "factorial:3x2x1x1x1x2")  # fmt: skip
    for k, n in ((0, 50), (1, 40)):  # the LHS property holds in normalized coordinates
        strata = np.floor((pts.unit[pts.part == k] + 1) / 2 * n).astype(int)
        assert all(np.array_equal(np.sort(s), np.arange(n)) for s in strata.T)
    fac = pts.unit[pts.part == 2]
    assert np.array_equal(fac, full_factorial((3, 2, 1, 1, 1, 2)))
    assert sorted(set(fac[:, 0])) == [-1.0, 0.0, 1.0] and set(fac[:, 3]) == {0.0}


def test_every_design_state_lies_in_the_barrel(spec, space):
    pts = build_design("lhs:300,ends:300,factorial:3,factorial-ends:3,random:300", space, 2)
    codes, msgs = space.domain.check(pts.states, OMEGA)
    assert np.all(codes == 0), [m for m in msgs if m][:3]
    q = pts.states
    assert np.abs(q[:, 0]).max() == pytest.approx(160e-6)  # factorial reaches the ends
    assert np.abs(q[:, 1:3]).max() <= 2e-4 * (1 + 1e-12)
    edge = space.domain.edge_film_m(q)
    assert edge.min() >= spec.failure_film_m + 0.5e-6 * (1 - 1e-9)  # the design's margin
    assert np.abs(q[:, 3]).max() <= 0.4 and np.abs(q[:, 4:6]).max() <= 0.15


def test_ends_design_is_denser_near_the_clearance_ends(space):
    n = 2000
    pts = build_design(f"lhs:{n},ends:{n}", space, seed=0)
    y = np.abs(pts.states[:, 0])
    near = [np.mean(y[pts.part == k] > 140e-6) for k in (0, 1)]
    assert near[0] == pytest.approx(1 / 8, abs=1 / n)  # uniform LHS: exactly 1/8
    assert near[1] == pytest.approx(1 - 2 / math.pi * math.asin(140 / 160), abs=1 / n)  # 0.33


def test_walls_design_fills_the_two_bands_next_to_the_walls_uniformly(space):
    n = 2000
    pts = build_design(f"walls:{n}", space, seed=3)
    y = pts.states[:, 0] / 160e-6
    assert np.all((np.abs(y) >= 0.75 - 1e-12) & (np.abs(y) <= 1 + 1e-12))
    # Latin strata of u_y: exactly n/2 per side, and 1/4 of each side in each quarter band
    assert np.sum(y < 0) == n // 2
    for lo in (0.75, 0.8125, 0.875, 0.9375):
        band = (np.abs(y) >= lo) & (np.abs(y) < lo + 0.0625)
        assert np.sum(band) == pytest.approx(n / 4, abs=1)
    codes, _ = space.domain.check(pts.states, OMEGA)
    assert np.all(codes == 0)


def test_seeds_reproduce_and_parts_are_independent_streams(space):
    a = build_design("lhs:30,random:10", space, seed=4)
    b = build_design("lhs:30,random:10", space, seed=4)
    c = build_design("lhs:30,random:10", space, seed=5)
    assert np.array_equal(a.states, b.states)
    assert not np.any(np.all(a.states == c.states, axis=1))
    alone = build_design("lhs:30", space, seed=4)  # appending a part keeps the earlier one
    assert np.array_equal(alone.states, a.states[:30])


def test_mapping_is_the_inverse_of_to_unit_up_to_the_tilt_cut(space):
    rng = np.random.default_rng(1)
    u = rng.uniform(-1, 1, (500, 6))
    u[:100, 0] = rng.choice([-1, 1], 100) * rng.uniform(0.8, 1.0, 100)  # where ρ(y) cuts
    for warp in ("uniform", "ends", "walls"):
        q, w = space.to_states(u, warp)
        assert np.allclose(space.to_unit(q, w, warp), u, rtol=0, atol=1e-12)
        assert np.all(w == OMEGA)
    # on the square's boundary near the ends the collar edge sits exactly at the margin
    q, _ = space.to_states([[1.0, 1.0, 1.0, 0, 0, 0]])
    assert space.domain.edge_film_m(q)[0] == pytest.approx(
        space.domain.h_min_m + space.edge_margin_m, abs=1e-12)  # fmt: skip


def test_speed_range_is_the_seventh_input(spec):
    sp = DesignSpace.of(spec, (0.8 * OMEGA, OMEGA))
    pts = build_design("lhs:20,factorial:2x1x1x1x1x1x3", sp, seed=1)
    assert pts.unit.shape[1] == 7 and sp.domain.speed_max_rad_s == OMEGA
    assert pts.speed_rad_s.min() >= 0.8 * OMEGA and pts.speed_rad_s.max() <= OMEGA
    assert sorted(set(pts.speed_rad_s[20:])) == pytest.approx([0.8 * OMEGA, 0.9 * OMEGA, OMEGA])


@pytest.mark.parametrize("text", ["lhs", "lhs:0", "sobol:10", "factorial:3x0", "lhs:1e3",
                                  "random:2x2"])  # fmt: skip
def test_bad_design_text_is_refused(text):
    with pytest.raises(ValueError, match="design part"):
        parse_design(text)


def test_factorial_needs_one_level_count_per_input(space):
    with pytest.raises(ValueError, match="5 levels for 6 inputs"):
        build_design("factorial:2x2x2x2x2", space, seed=0)


# ------------------------------------------------------------------------------ runner
def _square(p):
    return {"x": np.asarray(p, float) ** 2}


def test_runner_writes_chunks_and_refuses_another_fingerprint(tmp_path):
    chunks = [Chunk(i, 2, [i, i + 0.5]) for i in range(4)]
    r = run_chunks(_square, chunks, tmp_path / "p", {"run": 1}, scheduler="serial",
                   progress=False)  # fmt: skip
    assert r.status is Status.OK and r.computed == (0, 1, 2, 3) and r.complete
    again = run_chunks(_square, chunks, tmp_path / "p", {"run": 1}, scheduler="serial",
                       progress=False)  # fmt: skip
    assert again.computed == () and again.reused == (0, 1, 2, 3)
    with pytest.raises(RunnerError, match=r"run: 1 here, 2 asked"):
        run_chunks(_square, chunks, tmp_path / "p", {"run": 2}, scheduler="serial")
    with pytest.raises(RunnerError, match="has its own workers"):  # not silently ignored
        run_chunks(_square, chunks, tmp_path / "q", {}, scheduler="tcp://x:8786", workers=2)
    with pytest.raises(RunnerError, match="one worker"):
        run_chunks(_square, chunks, tmp_path / "q", {}, scheduler="serial", workers=2)
    one = run_chunks(_square, chunks, tmp_path / "r", {}, scheduler="serial", workers=1,
                     progress=False)  # fmt: skip
    assert one.workers == 1 and one.complete


# -------------------------------------------------------------------------- generation
@pytest.mark.slow  # two local-cluster starts (~2 s each on 2 busy cores)
def test_dask_local_cluster_equals_serial_and_resumes(spec, space, tiny, serial_ref, tmp_path):
    out = tmp_path / "dask.npz"
    first = generate_dataset(spec, tiny, out, space=space, chunk=CHUNK, workers=2,
                             progress=False, max_chunks=2)  # fmt: skip
    assert first.status is Status.INTERRUPTED and not out.exists()
    assert first.run.scheduler == "local" and first.run.workers == 2
    assert len(list(parts_dir_of(out).glob("chunk-*.npz"))) == 2
    g = generate_dataset(spec, tiny, out, space=space, chunk=CHUNK, workers=2, progress=False)
    assert g.status is Status.OK and g.run.reused == (0, 1) and len(g.run.computed) == 3
    assert g.reused_states == 2 * CHUNK and g.computed_states == len(tiny) - 2 * CHUNK
    assert not parts_dir_of(out).exists()
    dask_ds = read_dataset(out, spec)
    assert_same_rows(dask_ds, serial_ref)
    # the rows' hash is the same for both runs although their files differ in metadata
    # (scheduler, workers, time stamps), and it sees a change of one row's bit
    assert dask_ds.metadata["runner"]["scheduler"] != serial_ref.metadata["runner"]["scheduler"]
    assert dask_ds.content_sha256() == serial_ref.content_sha256()
    forces = serial_ref.forces.copy()
    k = int(np.flatnonzero(np.isfinite(forces[:, 0]))[0])
    forces[k, 0] = np.nextafter(forces[k, 0], np.inf)
    assert replace(serial_ref, forces=forces).content_sha256() != serial_ref.content_sha256()
    codes = serial_ref.codes.copy()
    codes[0] = (codes[0] + 1) % len(STATUS_CODES)
    assert replace(serial_ref, codes=codes).content_sha256() != serial_ref.content_sha256()


class CountingModel(dsmod.ReynoldsForceModel):
    evaluated = 0

    def evaluate(self, states, speed_rad_s, **kw):
        CountingModel.evaluated += np.atleast_2d(states).shape[0]
        return super().evaluate(states, speed_rad_s, **kw)


def test_interrupted_generation_resumes_without_recomputing(
    spec, space, tiny, serial_ref, tmp_path, monkeypatch
):
    monkeypatch.setattr(dsmod, "ReynoldsForceModel", CountingModel)
    CountingModel.evaluated = 0
    out = tmp_path / "ds.npz"

    def ctrl_c_after_two(index):  # Ctrl-C arriving while the third chunk is awaited
        if index == 1:
            raise KeyboardInterrupt

    g1 = generate_dataset(spec, tiny, out, space=space, chunk=CHUNK, scheduler="serial",
                          progress=False, on_chunk=ctrl_c_after_two)  # fmt: skip
    assert g1.status is Status.INTERRUPTED and g1.path is None and not out.exists()
    assert "2 of 5 chunks finished and kept" in g1.message and "rerun" in g1.message
    assert CountingModel.evaluated == 2 * CHUNK

    for other in (build_design(TINY, space, seed=12), build_design("lhs:24", space, seed=11)):
        with pytest.raises(RunnerError, match="another run"):  # refused, nothing evaluated
            generate_dataset(spec, other, out, space=space, chunk=CHUNK, scheduler="serial",
                             progress=False)  # fmt: skip
    with pytest.raises(RunnerError, match="chunk_states"):
        generate_dataset(spec, tiny, out, space=space, chunk=4, scheduler="serial")
    assert CountingModel.evaluated == 2 * CHUNK

    g2 = generate_dataset(spec, tiny, out, space=space, chunk=CHUNK, scheduler="serial",
                          progress=False)  # fmt: skip
    assert g2.status is Status.OK and g2.run.reused == (0, 1)
    assert CountingModel.evaluated == len(tiny)  # the finished chunks were not recomputed
    ds = read_dataset(out, spec)
    assert_same_rows(ds, serial_ref)
    assert ds.metadata["runner"]["reused_chunks"] == 2
    with pytest.raises(DatasetError, match="exists"):
        generate_dataset(spec, tiny, out, space=space, chunk=CHUNK, scheduler="serial")


def test_reader_refuses_a_dataset_of_another_bearing(spec, space, tmp_path):
    text = default_model_path().joinpath("thrust_bearing.toml").read_text()
    new, n = re.subn(r"(?m)^(failure_film_m\s*=\s*)\S+", r"\g<1>6e-6", text)
    assert n == 1
    (tmp_path / "thrust_bearing.toml").write_text(new)
    other = load_thrust_bearing(tmp_path)
    pts = explicit_design([[0.0] * 6], OMEGA)
    out = tmp_path / "other.npz"
    generate_dataset(other, pts, out, space=DesignSpace.of(other, OMEGA), scheduler="serial",
                     progress=False)  # fmt: skip
    assert len(read_dataset(out, other)) == 1
    with pytest.raises(DatasetError) as err:
        read_dataset(out, spec)
    msg = str(err.value)
    assert dsmod.file_sha256(spec.source) in msg and dsmod.file_sha256(other.source) in msg


def test_failed_states_are_recorded_and_kept_out_of_training(spec, space, tmp_path):
    R, half, h_min = spec.collar_outer_radius_m, spec.clearance_m / 2, spec.failure_film_m
    phi = (half - 160e-6 - 7e-6) / R  # collar edge 7 µm from the pads: inside the barrel
    states = np.array([
        [0, 0, 0, 0, 0, 0],
        [-50e-6, 5e-5, -3e-5, 0.1, 0.05, -0.05],
        [160e-6, phi, 0, 0, 0, 0],  # pads' trailing edges below h_min: FAILED
        [-160e-6, 0, phi, 0, 0, 0],
        [165e-6, 0, 0, 0, 0, 0],  # beyond |y| = 160 µm: outside the domain, not evaluated
        [0, 0, 0, 0.5, 0, 0],  # too fast
    ])  # fmt: skip
    out = tmp_path / "wall.npz"
    g = generate_dataset(spec, explicit_design(states, OMEGA, "wall"), out, space=space,
                         chunk=4, scheduler="serial", progress=False)  # fmt: skip
    ds = read_dataset(out, spec)
    assert ds.status == (Status.OK, Status.OK, Status.FILM_FAILURE, Status.FILM_FAILURE,
                         Status.OUTSIDE_DOMAIN, Status.OUTSIDE_DOMAIN)  # fmt: skip
    assert np.all(ds.min_film_m[2:4] <= h_min) and np.all(ds.min_film_m[:2] > h_min)
    assert np.all(np.isnan(ds.forces[4:])) and np.all(np.isnan(ds.min_film_m[4:]))
    assert g.summary()["failed"] == {"outside_domain": 2, "film_failure": 2, "not_converged": 0}
    train = ds.training()
    assert np.array_equal(train.states, states[:2]) and np.all(np.isfinite(train.forces))
    assert train.forces[0, 0] > 0 or train.forces[0, 0] < 0  # a real force, not a fill value
    assert ds.metadata["counts"] == {"ok": 2, "outside_domain": 2, "film_failure": 2,
                                     "not_converged": 0}  # fmt: skip


def test_stored_status_vocabulary_is_the_status_enum(serial_ref):
    assert [str(s) for s in STATUS_CODES] == [str(s) for s in Status]
    assert set(serial_ref.counts()) == {"ok", "outside_domain", "film_failure", "not_converged"}


# ------------------------------------------------------------------------------- the CLI
def _doc_json_keys() -> list[str]:
    section = DOC.read_text().split("## `ssv dataset --json`")[1].split("\n## ")[0]
    return re.findall(r"(?m)^\| `([a-z_]+)` \|", section)


def test_cli_dataset_json_has_the_documented_keys(capsys, tmp_path):
    out = tmp_path / "cli.npz"
    argv = ["dataset", "--design", "lhs:3,random:1", "--seed", "1", "--out", str(out),
            "--scheduler", "serial", "--chunk", "2", "--no-progress", "--json"]  # fmt: skip
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert sorted(d) == sorted(_doc_json_keys())
    assert d["status"] == "ok" and d["states"] == 4 and d["chunks"]["total"] == 2
    assert d["ok"] + sum(d["failed"].values()) == 4 and d["seed"] == 1
    assert d["design"] == "lhs:3,random:1" and len(d["bearing"]["sha256"]) == 64
    meta = json.loads(str(np.load(out)["metadata_json"]))
    assert meta["command"] == (f"ssv dataset --design lhs:3,random:1 --seed 1 --out {out} "
                               "--scheduler serial --chunk 2")  # fmt: skip
    assert main(argv) == 2  # OUT exists: refused
    assert "exists" in capsys.readouterr().err


def test_cli_dataset_help_documents_every_design_kind(capsys):
    with pytest.raises(SystemExit):
        main(["dataset", "--help"])
    text = capsys.readouterr().out
    for kind in DESIGN_KINDS:
        assert f"{kind}:" in text
    doc = DOC.read_text()
    assert all(f"`{kind}:" in doc for kind in DESIGN_KINDS)


def test_cli_ctrl_c_keeps_chunks_exits_130_and_the_same_command_resumes(
    capsys, tmp_path, monkeypatch
):
    import solver.doe

    real = solver.doe.generate_dataset

    def ctrl_c_after_first_chunk(*a, **kw):
        def hit(index):
            raise KeyboardInterrupt

        return real(*a, **kw, on_chunk=hit)

    out = tmp_path / "cc.npz"
    argv = ["dataset", "--design", "lhs:4", "--seed", "2", "--out", str(out), "--scheduler",
            "serial", "--chunk", "2", "--no-progress", "--json"]  # fmt: skip
    monkeypatch.setattr(solver.doe, "generate_dataset", ctrl_c_after_first_chunk)
    assert main(argv) == 130
    cap = capsys.readouterr()
    d = json.loads(cap.out)
    assert sorted(d) == sorted(_doc_json_keys()) and d["status"] == "interrupted"
    assert d["out"] is None and d["chunks"] == {"total": 2, "computed": 1, "reused": 0}
    assert "1 of 2 chunks finished and kept" in cap.err and "rerun the same command" in cap.err
    monkeypatch.setattr(solver.doe, "generate_dataset", real)
    assert main(argv) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["chunks"] == {"total": 2, "computed": 1, "reused": 1} and d["reused_states"] == 2


def test_examples_of_the_format_doc_run(tmp_path, monkeypatch, capsys):
    text = DOC.read_text()
    (cmd,) = re.findall(r"```bash\n(.*?)\n```", text, re.S)
    (code,) = re.findall(r"```python\n(.*?)\n```", text, re.S)
    monkeypatch.chdir(tmp_path)
    # in this process: the scheduler does not change the file (the Dask test shows it)
    assert main([*shlex.split(cmd)[1:], "--scheduler", "serial", "--no-progress"]) == 0
    assert "30 states" in capsys.readouterr().out
    exec(compile(code, str(DOC), "exec"), {})
