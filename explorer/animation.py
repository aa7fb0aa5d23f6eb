"""The animation clock: one thread pushes mode-shape frames to the tabs that play.

It sleeps on a condition while no tab plays (paused, or no browser connected), so an idle
explorer costs no CPU; a tab wakes it when it starts playing or needs one new pose.
"""

from __future__ import annotations

import threading
import time
import traceback
from typing import Protocol

FRAME_RATE_HZ = 30.0  # animation frames pushed per second per playing tab (target; a frame
# costs the server 8-16 ms for its 144 pose messages, a playing tab ~1/3 of a core at 30/s,
# while a browser with software WebGL on 2 cores draws 3-7 frames/s of them)
JOIN_TIMEOUT_S = 5.0


class Animated(Protocol):
    def wants_frames(self) -> bool: ...
    def frame(self, dt_s: float) -> None: ...


class Animator:
    """Calls ``frame(dt)`` of every registered tab that ``wants_frames()``, at a fixed rate."""

    def __init__(self, stop: threading.Event, frame_rate_hz: float = FRAME_RATE_HZ) -> None:
        self._stop = stop
        self.frame_rate_hz = frame_rate_hz
        self._cv = threading.Condition()
        self._tabs: list[Animated] = []
        self.ticks = 0  # frames ticked (all tabs); 0 growth while idle
        self._thread = threading.Thread(target=self._loop, name="explorer-animation", daemon=True)
        self._thread.start()

    def add(self, tab: Animated) -> None:
        with self._cv:
            self._tabs.append(tab)
            self._cv.notify_all()

    def remove(self, tab: Animated) -> None:
        with self._cv:
            if tab in self._tabs:
                self._tabs.remove(tab)

    def wake(self) -> None:
        """A tab started playing or needs a frame."""
        with self._cv:
            self._cv.notify_all()

    def _active(self) -> list[Animated]:
        return [t for t in self._tabs if t.wants_frames()]

    def _loop(self) -> None:
        dt = 1.0 / self.frame_rate_hz
        while not self._stop.is_set():
            with self._cv:
                while not self._stop.is_set() and not self._active():
                    self._cv.wait()  # idle: no timeout, no polling
                if self._stop.is_set():
                    return
            t_last = t_next = time.perf_counter()
            while not self._stop.is_set():
                with self._cv:
                    active = self._active()
                if not active:
                    break
                now = time.perf_counter()
                for tab in active:
                    try:
                        tab.frame(now - t_last)
                    except Exception:  # noqa: BLE001 - a frame lost at disconnect or shutdown
                        if self._stop.is_set():
                            return
                        traceback.print_exc()
                self.ticks += 1
                t_last = now
                t_next += dt
                delay = t_next - time.perf_counter()
                if delay > 0:
                    self._stop.wait(delay)
                else:
                    t_next = time.perf_counter()

    def stop(self) -> None:
        with self._cv:
            self._cv.notify_all()
        self._thread.join(JOIN_TIMEOUT_S)
