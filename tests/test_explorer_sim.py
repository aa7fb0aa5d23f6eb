"""Server-side checks of the explorer's simulations (no browser): settings, the background
run and its cancel, the playback frames against the record, the shaft from the run's
coordinates (and the static condensation of a record alone), the pads' Reynolds solution,
the recorded playback export.

One short linear run (0.15 s at −100 kN, unbalance and a 20 kN axial sine) is shared by
the module; the cancel test runs its own. Numbers come from the record, from analytic
statements (static condensation, unbalance force me·Ω²) or from the Reynolds solver, never
from the playback's own earlier output.
"""

from __future__ import annotations

import math
import threading
import time

import numpy as np
import pytest

LOAD_N = -100e3
DURATION_S = 0.15
MAG = 1000.0
DEADLINE_S = 300.0


@pytest.fixture(scope="module")
def env():
    from explorer import compute
    from explorer.geometry import build_geometry
    from explorer.jobs import LatestQueue
    from explorer.simulation import RunSettings, Simulator
    from solver.paths import default_model_path

    am = compute.load_app_model(default_model_path())
    geom = build_geometry(am.rotor, am.thrust)
    stop = threading.Event()
    queue = LatestQueue("test-simulate", stop)
    sim = Simulator(am, queue, "test")
    st = RunSettings(
        load_n=LOAD_N, speed_rad_s=am.rotor.speed_rad_s, force_model="linear",
        duration_s=DURATION_S, axial_sine_n=20e3, axial_sine_hz=25.0, start_s=0.01,
    )  # fmt: skip
    run = sim.start(st)
    assert run.done.wait(DEADLINE_S)
    yield am, geom, sim, run
    stop.set()
    queue.stop()


@pytest.fixture(scope="module")
def data(env):
    from explorer.playback import PlaybackData

    am, geom, _, run = env
    return PlaybackData(run.result, am.machine, geom)


def test_settings_are_checked_by_name(env):
    from explorer.simulation import RunSettings

    am, _, sim, _ = env
    base = RunSettings(load_n=0.0, speed_rad_s=am.rotor.speed_rad_s)
    stations = sim.stations()
    assert stations[:4] == ("BRG1", "BRG2", "BRG3", "BRG4")
    for field, value in (
        ("duration_s", 0.0),
        ("force_model", "magic"),
        ("axial_sine_n", -1.0),
        ("radial_noise_n", float("nan")),
        ("start_s", 5.0),
    ):
        with pytest.raises(ValueError, match=field):
            RunSettings(**{**base.__dict__, field: value}).validate(stations)
    bad = RunSettings(**{**base.__dict__, "radial_noise_n": 1e3, "radial_noise_station": "X"})
    with pytest.raises(ValueError, match="radial_noise_station.*BRG1"):
        bad.validate(stations)
    with pytest.raises(ValueError, match="damping"):  # Reynolds has no damping switch
        from explorer.simulation import force_model_for

        force_model_for(am.thrust, "reynolds", speed_rad_s=1.0, load_n=0.0, damping=False)


def test_scaled_unbalance_is_me_omega_squared_times_the_scale(env):
    from explorer.simulation import ScaledUnbalance
    from solver.fe.dofs import DofMap

    am = env[0]
    rotor = am.rotor
    W = rotor.speed_rad_s
    t = np.linspace(0.0, 0.05, 101)
    loads = ScaledUnbalance(2.5).loads(rotor, DofMap.of(rotor), W, 0.05)
    assert len(loads) == 2 * len(rotor.unbalances)
    for k, u in enumerate(rotor.unbalances):
        fu, fw = loads[2 * k].signal(t), loads[2 * k + 1].signal(t)
        # rotating force of magnitude 2.5 me Ω², phase of the model (F_u = A sin, F_w = A cos)
        np.testing.assert_allclose(np.hypot(fu, fw), 2.5 * u.me_kg_m * W * W, rtol=1e-12)
        np.testing.assert_allclose(fw[0], 2.5 * u.me_kg_m * W * W * math.cos(u.phase_rad))


def test_run_records_the_settings(env):
    from solver.status import Status

    _, _, _, run = env
    rec = run.record
    assert run.result.status is Status.OK and "ok" in run.outcome_text()
    assert rec.time_s[-1] == pytest.approx(DURATION_S) and rec.fs_hz == pytest.approx(2000.0)
    assert rec.metadata["force_model"] == "linear"
    assert rec.metadata["static_load_n"] == LOAD_N
    assert rec.excitation_hz == {"unbalance": pytest.approx(60.0), "axial": 25.0}
    # the recorded axial force is the sine that was asked for
    t = rec.time_s
    f = rec.channel("f_axial")
    want = np.where(t >= 0.01, 20e3 * np.sin(2 * np.pi * 25 * (t - 0.01)), 0.0)
    np.testing.assert_allclose(f, want, atol=1e-6)


def test_playback_frame_shows_the_recorded_collar_and_journals(env, data):
    from explorer.geometry import quat_rotate
    from solver.transient.excitations import channel_name

    am, geom, _, run = env
    rec = run.record
    st = geom.stations
    c = am.rotor.collar_node
    bc = st.node_bone[c]
    for t in (0.0, 0.0412, 0.1003, DURATION_S):  # between samples too (linear interpolation)
        fr = data.frame(t, MAG)
        dy = np.interp(t, rec.time_s, rec.channel("y_collar")) - rec.channel("y_collar")[0]
        assert fr.positions[bc, 1] - st.y_m[bc] == pytest.approx(MAG * dy, rel=1e-9, abs=1e-15)
        dth = np.interp(t, rec.time_s, rec.channel("theta_collar")) - rec.channel("theta_collar")[0]
        dps = np.interp(t, rec.time_s, rec.channel("psi_collar")) - rec.channel("psi_collar")[0]
        # the collar's axis: along (du/dy, 1, dw/dy) = (−ψ, 1, θ), magnified (SPEC §2 signs)
        axis = quat_rotate(fr.wxyzs[bc], np.array([0.0, 1.0, 0.0]))[0]
        want = np.array([-MAG * dps, 1.0, MAG * dth])
        np.testing.assert_allclose(axis, want / np.linalg.norm(want), atol=1e-12)
        for b in am.rotor.bearings:
            ch = channel_name(b.name)
            du = np.interp(t, rec.time_s, rec.channel(f"u_{ch}")) - rec.channel(f"u_{ch}")[0]
            dw = np.interp(t, rec.time_s, rec.channel(f"w_{ch}")) - rec.channel(f"w_{ch}")[0]
            bb = st.node_bone[b.node]
            assert fr.positions[bb, 0] == pytest.approx(MAG * du, rel=1e-9, abs=1e-15)
            assert fr.positions[bb, 2] == pytest.approx(MAG * dw, rel=1e-9, abs=1e-15)
    # the trail of BRG1 ends at the recorded (u, w) of that time, at the run's orbit scale
    t = 0.1003
    seg = data.trails(t)["BRG1"]
    k = [o[0] for o in data.orbits].index("BRG1")
    centre = data.orbit_centres[k]
    du = np.interp(t, rec.time_s, rec.channel("u_brg1")) - rec.channel("u_brg1")[0]
    dw = np.interp(t, rec.time_s, rec.channel("w_brg1")) - rec.channel("w_brg1")[0]
    end = seg[-3, 1]  # the last trail segment (the two after it are the centre cross)
    # drawn in the picture plane: u along +y, w up, at BRG1's own scale
    scale = data.orbit_scales[k]
    np.testing.assert_allclose(end - centre, [0.0, scale * du, scale * dw], atol=1e-6)


def test_orbit_boxes_hold_their_orbits_at_a_round_division_and_never_overlap(env, data):
    """Each orbit fills its box at a 1-2-5 division (its label says which), the boxes of
    BRG2 and the collar (0.26 m apart) are pushed apart, no box overlaps another or the
    machine, and the leader of each box starts at its station."""
    from explorer.playback import ORBIT_DIVS, ORBIT_GAP

    am, geom, _, run = env
    R = data.orbit_radius_m
    assert R > 0.45 * 2  # at least twice the former fixed 0.45 m (issue 12: too small)
    for k, (name, node, _) in enumerate(data.orbits):
        div = data.orbit_divs_m[k]
        mant = div / 10.0 ** math.floor(math.log10(div) + 1e-9)
        assert min(abs(mant - m) for m in (1.0, 2.0, 5.0)) < 1e-9, (name, div)
        # the peak, in divisions: inside the box (≤ ORBIT_DIVS), and more than 0.4 of it
        # (the next smaller round division would not hold it)
        n_div = data.orbit_peaks_m[k] / div
        assert 0.4 * ORBIT_DIVS < n_div <= ORBIT_DIVS, (name, n_div)
        assert data.orbit_scales[k] * div == pytest.approx(R / ORBIT_DIVS)
        assert data.orbit_label(k).startswith(f"{name} orbit, 1 div = ")
        assert data.orbit_label(k).endswith(f"{div * 1e6:g} µm")
        y = geom.stations.y_m[geom.stations.node_bone[node]]
        leader = data.orbit_grid(k)[-1]
        assert leader[0, 1] == pytest.approx(y) and leader[1, 2] == pytest.approx(
            data.orbit_centres[k, 2] - R
        )
        # every trail point inside its box
        seg = data.trails(run.record.time_s[-1])[name][:-2].reshape(-1, 3) - data.orbit_centres[k]
        assert np.abs(seg[:, 1:]).max() <= R * (1 + 1e-9)
    yc = np.sort(data.orbit_centres[:, 1])
    assert np.diff(yc).min() >= 2 * R * (1 + ORBIT_GAP) - 1e-9
    assert data.orbit_centres[:, 2].min() - R > geom.max_radius_m  # above everything drawn
    names = [o[0] for o in data.orbits]
    assert {"BRG2", "collar"} <= set(names)


def test_spread_keeps_free_positions_and_centres_crowded_groups():
    from explorer.playback import nice_division, spread_1d

    x = np.array([0.0, 10.0, 10.2, 20.0])
    y = spread_1d(x, 2.0)
    np.testing.assert_allclose(y, [0.0, 9.1, 11.1, 20.0])  # the pair centred on its mean
    # a chain reaction: the pushed pair pushes its neighbour, the group centred on all three
    y = spread_1d(np.array([10.2, 10.0, 12.0]), 2.0)
    m = (10.2 + 10.0 + 12.0) / 3
    np.testing.assert_allclose(y, [m, m - 2.0, m + 2.0], rtol=1e-12)
    assert spread_1d(np.array([0.0, 0.1]), 2.0, lo=0.0).tolist() == [0.0, 2.0]
    assert nice_division(33e-6, 2) == pytest.approx(20e-6)
    assert nice_division(40e-6, 2) == pytest.approx(20e-6)
    assert nice_division(41e-6, 2) == pytest.approx(50e-6)
    assert nice_division(0.0) == 1e-6


def test_shaft_condensation_is_exact_for_loads_at_the_recorded_dofs(env, data):
    """Static condensation: a deflection under loads applied only at the recorded DOFs is
    the least-energy one with its recorded values, so the expansion of those values gives
    the whole deflection back (Lagrange: K̄ q = Rᵀλ)."""
    from explorer.playback import expansion_matrix, recorded_dofs

    am, _, _, run = env
    op = run.result.problem.operator
    _, idx = recorded_dofs(am.machine)
    R = op.rows(idx)
    K = 0.5 * (op.K + op.K.T)
    rng = np.random.default_rng(3)
    lam = rng.standard_normal((len(idx), 3)) * 1e3
    lam[0] = 0.0  # no axial force (the axial DOF has no stiffness without the film)
    q = np.linalg.lstsq(K, R.T @ lam, rcond=None)[0]
    x = op.expand(q.T).T  # (n_phys, 3)
    E = expansion_matrix(op, idx)
    np.testing.assert_allclose(E @ (R @ q), x, atol=1e-9 * np.abs(x).max())
    # a result without coordinates (a record alone) is drawn with this condensation
    from dataclasses import replace

    from explorer.playback import PlaybackData

    bare = PlaybackData(replace(run.result, coordinates=None), am.machine, data.geom, pads=False)
    assert not bare.exact and bare.E.shape == (op.n_physical, len(idx))
    np.testing.assert_allclose(bare.E, E)


def test_playback_shaft_is_the_expanded_coordinates_of_the_run(env, data):
    """With the run's coordinates the shaft is ``operator.expand(q − q(0))``: at every
    recorded station it equals the record's (u, w) and collar (y, θ, ψ) deviation; at the
    mid-span node 14 between BRG1 and BRG2 (not recorded, 8 nodes from the unbalance) the
    unbalance start-up bends the shaft dynamically, which the least-energy condensation of
    the recorded values misses by far more than the tolerance of the equalities."""
    from dataclasses import replace

    from explorer.playback import PlaybackData, recorded_dofs
    from solver.transient.excitations import channel_name

    am, geom, _, run = env
    res, rec = run.result, run.record
    op = res.problem.operator
    q = res.coordinates
    assert data.exact and q.shape == (rec.time_s.size, op.n_dof)
    names, idx = recorded_dofs(am.machine)
    # the coordinates are the integrator's state: their rows are the record's channels
    recorded = np.stack([rec.channel(n) for n in names], 1)
    peak = np.abs(recorded - recorded[0]).max(axis=0)
    np.testing.assert_allclose(
        (q - q[0]) @ op.rows(idx).T, recorded - recorded[0], rtol=0, atol=1e-9 * peak.max()
    )  # fmt: skip
    old = PlaybackData(replace(res, coordinates=None), am.machine, geom, pads=False)
    mid = 14
    assert all(b.node != mid for b in am.rotor.bearings)
    assert all(u.node != mid for u in am.rotor.unbalances) and am.rotor.collar_node != mid
    ts = rec.time_s
    diff = 0.0
    for k in range(5, ts.size, 7):  # samples, and a time halfway to the next one
        for t in (ts[k], 0.5 * (ts[k - 1] + ts[k])):
            x = data.physical(t)
            a = (t - ts[k - 1]) / (ts[k] - ts[k - 1])
            want = op.expand((1 - a) * (q[k - 1] - q[0]) + a * (q[k] - q[0]))
            scale = np.abs(want).max()
            np.testing.assert_allclose(x, want, rtol=0, atol=1e-12 * scale)
            for b in am.rotor.bearings:
                ch = channel_name(b.name)
                for comp, j in (("u", 0), ("w", 1)):
                    r = rec.channel(f"{comp}_{ch}")
                    du = np.interp(t, ts, r) - r[0]
                    assert x[4 * b.node + j] == pytest.approx(du, abs=1e-9 * scale)
            y = rec.channel("y_collar")
            assert x[am.machine.axial_dof] == pytest.approx(
                np.interp(t, ts, y) - y[0], abs=1e-9 * scale
            )  # fmt: skip
            miss = x[4 * mid : 4 * mid + 2] - old.physical(t)[4 * mid : 4 * mid + 2]
            diff = max(diff, np.abs(miss).max() / scale)
    assert diff > 1e-2  # ≫ the 1e-9 of the equalities: the condensation is not the shape


def test_pads_at_the_coupled_equilibrium_carry_the_static_load(env, data):
    """The pads of a frame are the Reynolds bearing at the collar state: at the coupled
    Reynolds equilibrium (collar at rest) their net thrust balances the static load."""
    from explorer.playback import PadStates
    from solver.coupled import coupled_equilibrium

    am, geom, _, run = env
    W = am.rotor.speed_rad_s
    eq = coupled_equilibrium(am.machine, LOAD_N, speed_rad_s=W)  # Reynolds film
    s = np.array([eq.y_m, eq.theta_rad, eq.psi_rad])
    pads = PadStates(am.thrust, W, np.array([0.0, 5e-4, 1e-3]), np.tile(s, (3, 1)))
    pf = pads.frame(1)
    assert pf.ok
    sl = geom.pad_slices()
    net = pf.load_n[sl["direct"]].sum() - pf.load_n[sl["reverse"]].sum()
    assert net == pytest.approx(-LOAD_N, rel=1e-3)
    # the run's frames: other tilts once the collar moves, pads placed at the first films
    first, later = data.pad_frame(0), data.pad_frame(200)
    assert first.ok and later.ok
    assert np.abs(later.tilt_rad - first.tilt_rad).max() > 1e-7
    np.testing.assert_array_equal(later.pivot_film_m, first.pivot_film_m)


def test_cancel_leaves_an_interrupted_run_with_its_partial_record(env):
    from explorer.simulation import RunSettings
    from solver.status import Status

    am, _, sim, _ = env
    st = RunSettings(load_n=LOAD_N, speed_rad_s=am.rotor.speed_rad_s, force_model="linear",
                     duration_s=10.0)  # fmt: skip
    run = sim.start(st)
    t_end = time.monotonic() + DEADLINE_S
    while run.t_s < 0.05 and time.monotonic() < t_end:
        time.sleep(0.01)
    sim.cancel()
    assert run.done.wait(DEADLINE_S)
    assert run.result.status is Status.INTERRUPTED
    rec = run.record
    assert rec is not None and 0.05 <= rec.time_s[-1] < 10.0
    np.testing.assert_allclose(np.diff(rec.time_s), 1 / 2000.0, rtol=1e-9)
    assert "cancelled" in run.outcome_text() and f"{rec.time_s.size} samples" in run.outcome_text()
    # the previous run is kept for comparison: "Compare with previous" overlays its record
    from explorer.run_panels import run_figures

    prev = sim.previous
    assert prev is not None and prev.settings.duration_s == DURATION_S
    figs = run_figures(run, prev, "y_collar", "BRG1", compare=True)
    mine = figs["time"].trace(f"run {run.number} (Linear): y_collar")
    theirs = figs["time"].trace(f"run {prev.number} (Linear): y_collar")
    np.testing.assert_allclose(theirs.y, 1e6 * prev.record.channel("y_collar"))  # µm
    np.testing.assert_allclose(mine.x, rec.time_s)
    assert {t.name for t in figs["orbit"].traces} >= {f"run {prev.number} (Linear): brg1"}


def test_reynolds_estimate_counts_steps_and_jacobians():
    from explorer.simulation import estimate_wall_s, evaluations_per_second

    # h = 1e-4 s: 10 000 steps per simulated second, one film solve each, plus a
    # 12-solve central-difference Jacobian every 10 steps
    assert evaluations_per_second() == pytest.approx(22_000.0)
    assert estimate_wall_s(0.01, 2.0) == pytest.approx(440.0)


def test_recorded_playback_is_one_html_file(data):
    import base64
    import re

    from explorer.playback import recorded_playback_html

    html = recorded_playback_html(data, "test run", MAG, n_frames=4).decode()
    m = re.search(r'window.__VISER_EMBED_DATA__="([A-Za-z0-9+/=]+)"', html)
    assert m and len(base64.b64decode(m[1])) > 10_000
    assert "<script" in html and "http://127.0.0.1" not in html
