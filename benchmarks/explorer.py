"""Explorer frame rates, latencies and idle CPU with a connected headless Chromium.

    python benchmarks/explorer.py [--seconds 5] [--repeats 3] [--sweep-points 26]

Prints a table of medians over ``--repeats`` measurements:

- page load *while the background sweeps run* (Campbell, then the 26-point load sweep):
  from ``page.goto`` to the server registering the client, and to every skinned shaft part
  built in the browser (a fresh browser profile each time: a cold first visit);
- idle CPU: CPU time of the explorer process (all its threads) over ``--idle-seconds``
  once the background work is done, with no browser connected, with a connected tab whose
  animation is paused, and for reference with one tab playing;
- animation: frames pushed by the server per second (bone poses of the skinned shaft + disk
  poses, each frame inside ``client.atomic()``), the time one frame takes to build and
  queue, the animation frames *received* by the browser per second (bone-pose messages per
  bone, counted in the page as the websocket worker hands them over), the frames *drawn*
  (browser render frames at which the applied shaft pose changed) and the browser's own
  render rate (software WebGL here: the client, not the server, limits what is seen), and
  the CPU time of the Chromium processes per drawn frame, and of the GPU process alone (the
  cost of the page's scene, nearly independent of what else loads the machine);
- load slider, -1 kN by an arrow key on the slider and by a value typed in its number box:
  from the driver's command (playwright: locate, focus, press; several round trips to the
  browser, 0.2-0.3 s on a loaded machine) and from the input event's time stamp in the page
  (what a user's key press sees, a wait in the page's queue included) to the server
  holding the value, to the page showing the busy state ("computing …"), to the
  server having applied the surrogate's preview of the new coupled point
  (``explorer.compute.fast_force_model``: debounce + equilibrium + modes + pad fields), to
  the page showing the new point's status line (the new modes are on the page), and to the
  Reynolds point replacing the preview. The page's times are those of the DOM change
  (mutation observers, wall clock) and of the page frame that holds it being committed;
- page load also to the first interactive (Plotly) plot drawn;
- simulation: "1 s simulated -> first playback frame", from the click on Simulate to the
  browser holding the run's playback, with the run's own wall time and the playback set-up
  (``_simulation``; load average printed with it).

The browser's numbers (page load -> shaft, frames drawn, render frames) are those of
Chromium's software GPU process (SwiftShader), which needs about a core of its own: on a
machine whose other processes keep the load above its cores they drop several-fold with
no change in the explorer (measured: commit 683aca0 and the v2 explorer gave the same
20 s / ~1 frame/s at load 5 on 2 cores). The load average over each measurement is printed
with it; compare runs at similar load, or run the older commit in the same session.

The end-to-end test (``tests/test_explorer_e2e.py``) checks correctness only; these
numbers are measured here.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from explorer import compute, headless  # noqa: E402
from explorer.app import ExplorerApp  # noqa: E402
from explorer.session import DEBOUNCE_S  # noqa: E402
from solver.cli.common import format_table  # noqa: E402
from solver.paths import default_model_path  # noqa: E402

VIEWPORT = {"width": 960, "height": 600}
TIMEOUT_S = 120.0  # any one wait; generous so that a loaded machine gives numbers, not errors

# True once a Plotly figure is drawn in the page (the plot panels come after the scene)
JS_PLOTLY_DRAWN = "() => document.querySelectorAll('.js-plotly-plot .main-svg').length > 0"
# Runs before the page's scripts: counts, per (mesh, bone), the bone-position messages the
# websocket worker hands to the page (viser decodes the websocket in a Web Worker).
JS_COUNT_RECEIVED = """(() => {
  const rx = (window.__ssvRx = {});
  const W = window.Worker;
  window.Worker = class extends W {
    constructor(...args) {
      super(...args);
      this.addEventListener("message", (e) => {
        const d = e.data;
        if (!d || d.type !== "message_batch") return;
        for (const m of d.messages)
          if (m.type === "SetBonePositionMessage") {
            const k = m.name + "#" + m.bone_index;
            rx[k] = (rx[k] || 0) + 1;
          }
      });
    }
  };
})();"""
JS_RECEIVED = "() => Object.assign({}, window.__ssvRx)"
# Wall-clock ms at which the page's DOM first holds each text (``window.__ssvSeen``), and at
# which the page frame that holds it has been committed (``window.__ssvDrawn``: a task after the
# next animation frame; with software WebGL a frame that also draws the scene waits for it).
# Mutation observers: watching does not load the page's main thread the way polling
# ``innerText`` (a layout of the whole page each time) would.
JS_WATCH_TEXTS = """(texts) => {
  const seen = (window.__ssvSeen = {}), drawn = (window.__ssvDrawn = {});
  window.__ssvSeenAll = Promise.all(Object.entries(texts).map(([key, txt]) => new Promise((res) => {
    const obs = new MutationObserver(() => {
      if (!document.body.textContent.includes(txt)) return;
      obs.disconnect(); seen[key] = Date.now();
      requestAnimationFrame(() => setTimeout(() => { drawn[key] = Date.now(); res(); }, 0));
    });
    obs.observe(document.body, {subtree: true, childList: true, characterData: true});
  })));
  // when the browser took the user's input (the event's time stamp: a key press or a typed
  // value, waiting in the page's queue included): times from it leave out the driver's
  // commands to the browser (locating and focusing the element, several round trips)
  window.__ssvInputAt = null;
  const at = (e) => { window.__ssvInputAt ??= performance.timeOrigin + e.timeStamp; };
  window.addEventListener('keydown', at, {capture: true, once: true});
  window.addEventListener('input', at, {capture: true, once: true});
}"""
# Wall-clock ms at which the browser's scene tree first holds new direct pads (their poses or
# colours replaced: the new point's pads), and at which the page frame after it is committed
PADS = "/thrust/direct/pads"
JS_WATCH_PADS = """(name) => {
  const tree = window.__viserSceneTree, w = (window.__ssvPads = {});
  const sig = () => { const p = tree.getState()[name]?.message.props ?? {};
    return [p.batched_positions, p.batched_wxyzs, p.batched_colors]; };
  const first = sig();
  window.__ssvPadsAll = new Promise((res) => {
    const unsub = tree.subscribe(() => {
      if (sig().every((x, i) => x === first[i])) return;
      unsub(); w.seen = Date.now();
      requestAnimationFrame(() => setTimeout(() => { w.drawn = Date.now(); res(); }, 0));
    });
  });
}"""
# True once every named skinned mesh is in the scene tree and built (its bones claimed)
JS_SHAFT_BUILT = """(names) => {
  const tree = window.__viserSceneTree?.getState() ?? {};
  const skin = window.__viserMutable?.skinnedMeshState ?? {};
  return names.every(n => n in tree && Object.entries(skin).some(
    ([k, e]) => k.endsWith(n) && e.initialized));
}"""
# Browser render frames over `ms`, and how many of them showed a changed shaft pose
JS_RENDER_WINDOW = """(ms) => new Promise(res => {
  const skin = window.__viserMutable.skinnedMeshState;
  const sig = () => JSON.stringify(Object.values(skin).map(e => e.poses.map(p => p.position)));
  let n = 0, changed = 0, last = sig();
  const t0 = performance.now();
  const f = () => {
    n++;
    const s = sig();
    if (s !== last) changed++;
    last = s;
    if (performance.now() - t0 < ms) requestAnimationFrame(f); else res([n, changed]);
  };
  requestAnimationFrame(f);
})"""


def _wait(pred, what: str, timeout: float = TIMEOUT_S) -> None:
    headless.wait_until(pred, what, timeout, poll_s=0.005)


def _median(xs: list[float]) -> float:
    return statistics.median(xs) if xs else math.nan


def _page_load(pw, app: ExplorerApp, repeats: int) -> list[list[str]]:
    shaft = [f"/rotor/{p.name}" for p in app.geom.shaft]
    t_connect: list[float] = []
    app.server.on_client_connect(lambda _c: t_connect.append(time.perf_counter()))
    to_client, to_scene, to_plot, busy, loads = [], [], [], 0, []
    for _ in range(repeats):
        ctx, page = headless.launch(pw, VIEWPORT, software_compositing=True)
        try:
            n0 = len(t_connect)
            busy += not app.background.idle()
            t0 = time.perf_counter()
            page.goto(app.url, wait_until="commit", timeout=TIMEOUT_S * 1e3)
            page.wait_for_function(JS_SHAFT_BUILT, arg=shaft, polling=10, timeout=TIMEOUT_S * 1e3)
            to_scene.append(time.perf_counter() - t0)
            loads.append(os.getloadavg()[0])
            page.wait_for_function(JS_PLOTLY_DRAWN, polling=50, timeout=TIMEOUT_S * 1e3)
            to_plot.append(time.perf_counter() - t0)
            _wait(lambda n0=n0: len(t_connect) > n0, "the server to register the client")
            to_client.append(t_connect[n0] - t0)
        finally:
            ctx.close()
        _wait(lambda: not app.server.get_clients(), "the client to leave")
    note = f"cold profile; sweeps running in {busy}/{repeats}"
    return [
        ["page load -> client on server", f"{_median(to_client):.2f}", "s", note],
        [
            "page load -> shaft in browser",
            f"{_median(to_scene):.2f}",
            "s",
            f"skinned meshes built; load avg {_median(loads):.1f}",
        ],
        ["page load -> first plot drawn", f"{_median(to_plot):.2f}", "s", "plotly.js + figure"],
    ]


def _cpu_seconds(seconds: float) -> float:
    """CPU time of this process (every thread) per wall second, over ``seconds``."""
    c0, t0 = time.process_time(), time.perf_counter()
    time.sleep(seconds)
    return (time.process_time() - c0) / (time.perf_counter() - t0)


def _browser_cpu_s() -> tuple[float, float]:
    """CPU seconds so far of this process's Chromium descendants: (all of them: browser,
    renderer and the software-GL GPU process; the GPU process alone). What a drawn frame
    costs, whatever else loads the machine."""
    import psutil

    total = gpu = 0.0
    for p in psutil.Process().children(recursive=True):
        try:
            if "chrom" in p.name():
                t = p.cpu_times()
                total += t.user + t.system
                if "--type=gpu-process" in p.cmdline():
                    gpu += t.user + t.system
        except psutil.Error:
            pass
    return total, gpu


def _animation(app: ExplorerApp, s, page, seconds: float, repeats: int) -> list[list[str]]:
    server_fps, push_ms, received_fps, drawn_fps, render_fps = [], [], [], [], []
    loads, cpu_per_frame, gpu_per_frame = [], [], []
    for _ in range(repeats):
        rx0 = page.evaluate(JS_RECEIVED)
        f0, t0, b0 = s.frames, time.perf_counter(), _browser_cpu_s()
        n_raf, n_changed = page.evaluate(JS_RENDER_WINDOW, int(seconds * 1000))
        dt = time.perf_counter() - t0
        b1 = _browser_cpu_s()
        cpu_per_frame.append((b1[0] - b0[0]) / max(n_changed, 1))
        gpu_per_frame.append((b1[1] - b0[1]) / max(n_changed, 1))
        rx1 = page.evaluate(JS_RECEIVED)
        server_fps.append((s.frames - f0) / dt)
        push_ms.append(1e3 * statistics.median(s.frame_push_s))
        received_fps.append(max(n - rx0.get(k, 0) for k, n in rx1.items()) / dt)
        drawn_fps.append(n_changed / seconds)
        render_fps.append(n_raf / seconds)
        loads.append(os.getloadavg()[0])
    n_msgs = 2 * sum(p.bones.size for p in app.geom.shaft) + 2
    return [
        [
            "server frames pushed",
            f"{_median(server_fps):.1f}",
            "frames/s",
            f"target {app.animator.frame_rate_hz:g}",
        ],
        ["frame build + queue", f"{_median(push_ms):.2f}", "ms", f"{n_msgs} messages/frame"],
        [
            "frames received by browser",
            f"{_median(received_fps):.1f}",
            "frames/s",
            "bone poses per bone",
        ],
        [
            "frames drawn by browser",
            f"{_median(drawn_fps):.1f}",
            "frames/s",
            "render frames with a new pose",
        ],
        [
            "browser CPU per drawn frame",
            f"{1e3 * _median(cpu_per_frame):.0f}",
            "ms",
            "Chromium processes (software GL), all threads; little changed by the load",
        ],
        [
            "  of it the GPU process",
            f"{1e3 * _median(gpu_per_frame):.0f}",
            "ms",
            "SwiftShader drawing the WebGL scene (renderer main thread waits on it)",
        ],
        [
            "browser render frames",
            f"{_median(render_fps):.1f}",
            "frames/s",
            f"software WebGL, {VIEWPORT['width']}x{VIEWPORT['height']}; "
            f"load avg {_median(loads):.1f} on {os.cpu_count()} cores",
        ],
    ]


# The number box beside a slider (viser's slider component): typing in it moves no camera
JS_MARK_NUMBER_BOX = """(el) => {
  let p = el;
  while (p && !p.querySelector('input:not([type=hidden])')) p = p.parentElement;
  p.querySelector('input:not([type=hidden])').setAttribute('data-ssv-number-box', '1'); }"""


def _load_step(s, page, change) -> dict[str, float]:
    """One load change of -1 kN by ``change(new_value)`` in the page; its times (s) from the
    input: server value, busy state and new modes in the page (DOM) and in a drawn page frame,
    preview and Reynolds point applied, with the server CPU to the preview."""
    assert s.wait_idle(TIMEOUT_S)
    time.sleep(0.5)  # the last point's scene and plot updates drawn
    v0, a0, p0, r0 = s.load_kn, s.applied, s.previews, s._t_request
    shown = f"Showing {v0 - 1:.0f} kN, {s.speed_rpm:.0f} rpm"  # the status line of the new point
    page.evaluate(JS_WATCH_TEXTS, {"busy": "computing", "shown": shown})
    page.evaluate(JS_WATCH_PADS, PADS)
    wall0 = time.time()
    t0, c0 = time.perf_counter(), time.process_time()
    change(v0 - 1)
    out = {}
    _wait(lambda: s._t_request != r0, "the slider value on the server")
    out["server"] = s._t_request - t0  # when the server's session took the value
    # the surrogate's preview (explorer.compute.fast_force_model), then the Reynolds point
    _wait(lambda: s.previews > p0 or s.applied > a0, "the preview")
    if s.previews > p0:
        out["preview"] = s._t_request + s.last_preview_latency_s - t0
        out["cpu_preview"] = time.process_time() - c0
        out["preview_s"] = s.shown.elapsed_s
    page.evaluate("() => window.__ssvSeenAll")
    seen, drawn = page.evaluate("() => [window.__ssvSeen, window.__ssvDrawn]")
    out["busy"], out["busy_drawn"] = seen["busy"] / 1e3 - wall0, drawn["busy"] / 1e3 - wall0
    out["shown"], out["shown_drawn"] = seen["shown"] / 1e3 - wall0, drawn["shown"] / 1e3 - wall0
    page.evaluate("() => window.__ssvPadsAll")
    pads = page.evaluate("() => window.__ssvPads")
    at = page.evaluate("() => window.__ssvInputAt")
    if at is not None:  # from the page's own input event
        rel = lambda t_ms: (t_ms - at) / 1e3  # noqa: E731
        out.update(page_busy=rel(seen["busy"]), page_shown=rel(seen["shown"]),
                   page_shown_drawn=rel(drawn["shown"]), page_pads=rel(pads["seen"]),
                   page_pads_drawn=rel(pads["drawn"]))  # fmt: skip
    _wait(lambda: s.applied > a0, "the recomputed point")
    out["applied"] = time.perf_counter() - t0
    out["compute_s"] = s.shown.elapsed_s
    return out


def _slider(app: ExplorerApp, s, page, repeats: int) -> list[list[str]]:
    s.set_play(False)
    time.sleep(0.5)
    slider = page.get_by_role("slider", name="Axial load (kN)", exact=True)
    slider.evaluate(JS_MARK_NUMBER_BOX)
    box = page.locator("[data-ssv-number-box]")

    def key(_v: float) -> None:
        slider.focus()
        slider.press("ArrowLeft")

    keys = [_load_step(s, page, key) for _ in range(repeats)]
    boxes = [_load_step(s, page, lambda v: box.fill(f"{v:g}")) for _ in range(repeats)]
    med = lambda rs, k: _median([r[k] for r in rs if k in r])  # noqa: E731
    ms = lambda rs, k: f"{1e3 * med(rs, k):.0f}"  # noqa: E731
    sec = lambda rs, k: f"{med(rs, k):.2f}"  # noqa: E731
    fast = compute.fast_force_model(app.am, s.force_model) or "none"
    return [
        ["key press -> server value", ms(keys, "server"), "ms",
         "from the driver's command (locate, focus, press)"],
        ["key press -> busy shown", ms(keys, "busy"), "ms", "'computing …' in the page (DOM)"],
        ["  ... in a drawn page frame", ms(keys, "busy_drawn"), "ms", "that frame committed"],
        ["  ... from the page's keydown", ms(keys, "page_busy"), "ms",
         "the key event's time stamp: without the driver's commands"],
        ["key press -> preview applied", sec(keys, "preview"), "s",
         f"{fast} equilibrium + modes + pads, debounce {DEBOUNCE_S} s"],
        ["  server CPU in that time", sec(keys, "cpu_preview"), "s", "process CPU, all threads"],
        ["key press -> new modes shown", sec(keys, "shown"), "s", "status line in the page (DOM)"],
        ["  ... in a drawn page frame", sec(keys, "shown_drawn"), "s", "that frame committed"],
        ["  ... from the page's keydown", sec(keys, "page_shown"), "s", "status line (DOM)"],
        ["  ... in a drawn page frame", sec(keys, "page_shown_drawn"), "s", "from the keydown"],
        ["keydown -> new pads in the page", sec(keys, "page_pads"), "s",
         "the preview's pads in the browser's scene tree"],
        ["  ... in a drawn page frame", sec(keys, "page_pads_drawn"), "s", "from the keydown"],
        ["key press -> Reynolds applied", sec(keys, "applied"), "s", "refined in the background"],
        ["number box -> busy shown", ms(boxes, "busy"), "ms", "a value typed (DOM)"],
        ["  ... from the page's input event", ms(boxes, "page_busy"), "ms", "(DOM)"],
        ["number box -> new modes shown", sec(boxes, "shown"), "s", "status line (DOM)"],
        ["preview point compute", sec(keys + boxes, "preview_s"), "s", f"{fast}, one point"],
        ["Reynolds point compute", sec(keys + boxes, "compute_s"), "s",
         "equilibrium + K,C + 14 modes"],
    ]  # fmt: skip


SIM_FORCE_MODEL = "similarity"  # the run of the "1 s simulated" row (the panel's default)
# The text of the playback's time label as the browser holds it (explorer.playback)
JS_TIME_LABEL = (
    "() => window.__viserSceneTree?.getState()['/simulation/time']?.message.props.text ?? ''"
)


def _simulation(app: ExplorerApp, s, page, repeats: int) -> list[list[str]]:
    """1 s simulated -> first playback frame: from the click on "Simulate" in the page to
    the browser holding the new run's playback (its time label), with the parts: the run
    itself (solver.transient.simulate on the simulation queue), the playback set-up
    (static condensation of the shaft, Reynolds pads at the equilibrium, trail nodes) and
    the first frame pushed (explorer.run_panels.SimulationTab timestamps)."""
    import os

    sim = s.sim
    sim.set("force_model", SIM_FORCE_MODEL)
    sim.set("duration_s", 1.0)
    total, wall, cpu, setup, first, loads, queued, shown = [], [], [], [], [], [], [], []
    for _ in range(max(1, min(repeats, 2))):
        cur = sim.simulator.current
        number = 1 if cur is None else cur.number + 1
        tag = f"run {number}"
        c0 = time.process_time()
        page.get_by_role("button", name="Simulate", exact=True).click()
        _wait(lambda c=cur: (sim.simulator.current or c) is not c, "the run to start")
        run = sim.simulator.current
        assert run.number == number
        page.wait_for_function(
            f"() => ({JS_TIME_LABEL})().includes({tag!r})", polling=20,
            timeout=30 * TIMEOUT_S * 1e3,
        )  # fmt: skip
        total.append(time.perf_counter() - sim.t_click)  # from the click reaching the server
        cpu.append(time.process_time() - c0)
        loads.append(os.getloadavg()[0])
        assert run.result is not None and run.result.ok, run.outcome_text()
        _wait(lambda: math.isfinite(sim.t_first_frame), "the first playback frame")
        wall.append(run.wall_s)
        queued.append(run.t_started - sim.t_click)
        setup.append(sim.t_ready - sim.t_done)
        first.append(sim.t_first_frame - sim.t_ready)
        shown.append(sim.t_click + total[-1] - sim.t_first_frame)
    sim.release_scene()
    ms = lambda xs: f"{1e3 * _median(xs):.0f}"  # noqa: E731
    return [
        ["1 s simulated -> first playback frame", f"{_median(total):.1f}", "s",
         f"Simulate on server -> playback in browser; {SIM_FORCE_MODEL}, cb:40; "
         f"load avg {_median(loads):.1f}"],
        ["  click -> run starts", ms(queued), "ms", "simulation queue"],
        ["  the run (1 s simulated)", f"{_median(wall):.1f}", "s",
         f"wall, with set-up; process CPU {_median(cpu):.1f} s (all threads)"],
        ["  run end -> playback ready", ms(setup), "ms", "condensation + Reynolds pads"],
        ["  playback ready -> first frame", ms(first), "ms", "bones, pads, trails pushed"],
        ["  first frame -> in the browser", ms(shown), "ms", "time label received"],
    ]  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=5.0, help="length of each frame-rate window")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--idle-seconds", type=float, default=10.0, help="idle CPU window")
    ap.add_argument("--sweep-points", type=int, default=26, help="loads of the background sweep")
    args = ap.parse_args()
    if not headless.available():
        print(f"needs {headless.CHROMIUM} and the playwright package", file=sys.stderr)
        return 1
    from playwright.sync_api import sync_playwright

    app = ExplorerApp(
        default_model_path(), port=0, sweep_points=args.sweep_points, export_dir="/tmp/ssv-bench"
    )
    rows = []
    try:
        with sync_playwright() as pw:
            rows += _page_load(pw, app, args.repeats)  # while the sweeps run
            assert app.wait_background(30 * TIMEOUT_S), "background sweeps"
            window = f"process CPU over {args.idle_seconds:g} s"
            cpu = 100 * _cpu_seconds(args.idle_seconds)
            rows.append(["idle CPU, no client", f"{cpu:.1f}", "% of a core", window])
            ctx, page = headless.launch(pw, VIEWPORT, software_compositing=True)
            ctx.set_default_timeout(TIMEOUT_S * 1e3)
            try:
                ctx.add_init_script(JS_COUNT_RECEIVED)
                page.goto(app.url)
                s = app.wait_session(timeout=TIMEOUT_S)
                shaft = [f"/rotor/{p.name}" for p in app.geom.shaft]
                page.wait_for_function(JS_SHAFT_BUILT, arg=shaft, polling=50)
                assert s.wait_idle(TIMEOUT_S) and s.wait_plots(TIMEOUT_S)
                time.sleep(2.0)  # let the first renders (shader compilation) pass
                rows += _animation(app, s, page, args.seconds, args.repeats)
                cpu = 100 * _cpu_seconds(args.idle_seconds)
                rows.append(["CPU, one tab playing", f"{cpu:.1f}", "% of a core", "for reference"])
                rows += _slider(app, s, page, args.repeats)
                assert s.wait_idle(TIMEOUT_S) and s.wait_plots(TIMEOUT_S)
                time.sleep(1.0)
                cpu = 100 * _cpu_seconds(args.idle_seconds)
                rows.append(["idle CPU, paused tab", f"{cpu:.1f}", "% of a core", window])
                rows += _simulation(app, s, page, args.repeats)
            finally:
                ctx.close()
    finally:
        app.stop()
    print(format_table(["quantity (median)", "value", "unit", "note"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
