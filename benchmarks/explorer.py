"""Explorer frame rate and slider-to-update latency with a connected headless Chromium.

    python benchmarks/explorer.py [--seconds 6] [--repeats 3]

Prints a table of medians: server frames pushed per second (bone poses of the skinned
shaft + disk poses, each frame inside ``server.atomic()``), the time one frame takes to
build and queue, the browser's own render rate (software WebGL here: it is the client,
not the server, that limits what is seen), messages per frame, and the latency from a
load-slider key press in the browser to the server holding the value and to the scene
and GUI updated with the recomputed coupled point (debounce + computation included).
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from explorer import headless  # noqa: E402
from explorer.app import DEBOUNCE_S, ExplorerApp  # noqa: E402
from solver.cli.common import format_table  # noqa: E402
from solver.paths import default_model_path  # noqa: E402

VIEWPORT = {"width": 960, "height": 600}


def _wait(pred, timeout: float) -> None:
    t_end = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > t_end:
            raise TimeoutError
        time.sleep(0.01)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=float, default=6.0, help="length of each frame-rate window")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    if not headless.available():
        print(f"needs {headless.CHROMIUM} and the playwright package", file=sys.stderr)
        return 1
    from playwright.sync_api import sync_playwright

    app = ExplorerApp(
        default_model_path(), port=0, sweep_points=0, campbell_speeds=0, export_dir="/tmp/ssv-bench"
    )
    rows = []
    try:
        with sync_playwright() as pw:
            ctx, page = headless.launch(pw, VIEWPORT)
            page.goto(app.url)
            _wait(lambda: len(app.server.get_clients()) >= 1, 60)
            _wait(lambda: app.wait_idle(0.1), 60)
            time.sleep(2.0)
            server_fps, push_ms, client_fps = [], [], []
            for _ in range(args.repeats):
                f0, t0 = app.frames, time.perf_counter()
                n_raf = page.evaluate(
                    """(ms) => new Promise(res => { let n = 0;
                    const t0 = performance.now();
                    const f = () => { n++;
                      if (performance.now() - t0 < ms) requestAnimationFrame(f); else res(n); };
                    requestAnimationFrame(f); })""",
                    int(args.seconds * 1000),
                )
                dt = time.perf_counter() - t0
                server_fps.append((app.frames - f0) / dt)
                client_fps.append(n_raf / args.seconds)
                push_ms.append(1e3 * statistics.median(app.frame_push_s))
            n_msgs = 2 * sum(p.bones.size for p in app.geom.shaft) + 2
            rows += [
                [
                    "server frames pushed",
                    f"{statistics.median(server_fps):.1f}",
                    "frames/s",
                    f"target {app.frame_rate_hz:g}",
                ],
                [
                    "frame build + queue",
                    f"{statistics.median(push_ms):.2f}",
                    "ms",
                    f"{n_msgs} pose messages/frame",
                ],
                [
                    "browser animation frames",
                    f"{statistics.median(client_fps):.1f}",
                    "frames/s",
                    "software WebGL, 960x600",
                ],
            ]
            app.play.value = False
            time.sleep(0.5)
            slider = page.get_by_role("slider").first
            to_server, to_scene, compute_s = [], [], []
            for _ in range(args.repeats):
                v0, a0 = app.load_slider.value, app.applied
                slider.focus()
                t0 = time.perf_counter()
                slider.press("ArrowLeft")
                _wait(lambda v0=v0: app.load_slider.value != v0, 10)
                to_server.append(time.perf_counter() - t0)
                _wait(lambda a0=a0: app.applied > a0, 60)
                to_scene.append(time.perf_counter() - t0)
                compute_s.append(app.last_compute_s)
                time.sleep(0.5)
            rows += [
                [
                    "key press -> server value",
                    f"{1e3 * statistics.median(to_server):.0f}",
                    "ms",
                    "websocket round trip",
                ],
                [
                    "key press -> scene updated",
                    f"{statistics.median(to_scene):.2f}",
                    "s",
                    f"debounce {DEBOUNCE_S} s + compute",
                ],
                [
                    "coupled point compute",
                    f"{statistics.median(compute_s):.2f}",
                    "s",
                    "equilibrium + K,C + 12 modes",
                ],
            ]
            ctx.close()
    finally:
        app.stop()
    print(format_table(["quantity (median)", "value", "unit", "note"], rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
