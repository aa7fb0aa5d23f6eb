"""Benchmark of the signal-analysis toolkit on a 120 s, 2000 Hz, 10-channel record.

    python benchmarks/signals.py [--repeat N]

Prints the median wall time of each stage and its target (issue 6: each <= 1 s).
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

from solver.signals import (
    TimeHistory,
    amplitude_spectrum,
    h1_frf,
    label_spectrum,
    read_time_history,
    spectrogram,
    write_time_history,
)

FS_HZ = 2000.0
DURATION_S = 120.0
N_CHANNELS = 10
W_HZ, OMEGA_HZ = 16.0, 60.0  # axial excitation, unbalance


def make_record(seed: int = 0) -> TimeHistory:
    """Ten channels of a nonlinear two-tone response with noise (sub-harmonic included)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(DURATION_S * FS_HZ)) / FS_HZ
    x = np.cos(2 * np.pi * W_HZ * t) + 0.6 * np.cos(2 * np.pi * OMEGA_HZ * t)
    base = x + 0.15 * x**2 + 0.05 * x**3 + 0.02 * np.cos(np.pi * W_HZ * t)
    data = {
        f"ch{i}": 1e-5 * (1 + 0.1 * i) * base + 1e-8 * rng.normal(size=t.size)
        for i in range(N_CHANNELS)
    }
    return TimeHistory.from_channels(
        t, data, dict.fromkeys(data, "m"), {"excitation_hz": {"w": W_HZ, "W": OMEGA_HZ}}
    )


def spectrum_and_labels(rec: TimeHistory) -> int:
    sp = amplitude_spectrum(
        rec.data, rec.fs_hz, window="flattop", channel_names=rec.channel_names, units=rec.units
    )
    n = 0
    for name in rec.channel_names:
        n += len(label_spectrum(sp.channel(name), [W_HZ, OMEGA_HZ], names=["w", "W"]).labels)
    return n


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    rec = make_record()
    tmp = Path(tempfile.mkdtemp())
    write_time_history(tmp / "bench.npz", rec)
    stages = {
        "spectrum + peaks + labels (10 ch, flat-top)": (lambda: spectrum_and_labels(rec), 1.0),
        "spectrogram (10 ch, 4096 pts, 50 %)": (
            lambda: spectrogram(rec.data, rec.fs_hz, nperseg=4096, window="hann"),
            1.0,
        ),
        "H1 FRF (ch0 / ch1..9, 8192 pts)": (
            lambda: h1_frf(rec.data[0], rec.data[1:], rec.fs_hz, nperseg=8192),
            None,
        ),
        "read time history (.npz)": (lambda: read_time_history(tmp / "bench.npz"), None),
    }
    print(
        f"record: {DURATION_S:g} s at {FS_HZ:g} Hz, {N_CHANNELS} channels "
        f"({rec.data.size:,} samples); median of {args.repeat} runs"
    )
    print(f"{'stage':46s} {'median_s':>9s} {'target_s':>9s}  ok")
    for name, (fn, target) in stages.items():
        fn()  # warm-up
        times = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        med = statistics.median(times)
        ok = "-" if target is None else ("yes" if med <= target else "NO")
        tgt = "-" if target is None else f"{target:.1f}"
        print(f"{name:46s} {med:9.3f} {tgt:>9s}  {ok}")
    print(f"labelled peaks per run: {spectrum_and_labels(rec)}")


if __name__ == "__main__":
    main()
