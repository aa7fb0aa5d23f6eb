"""Interactive figures of the explorer, built from solver result objects (no viser here).

Every builder reads a result of the solver and returns a :class:`FigureSpec`: the data of
the figure (traces, an optional heat map, marker lines, peak annotations) in the units the
page shows, and nothing computed here but unit scaling and display decimation. One spec has
three renderings, all from the same numbers:

- :func:`to_plotly` — a ``plotly.graph_objects.Figure`` for ``gui.add_plotly`` (hover values,
  box zoom, double-click to reset, legend outside the data, mode-bar PNG at 3× scale);
- :func:`to_csv` — the figure's data (full resolution, never decimated), UTF-8 CSV bytes;
- :func:`to_png` — a matplotlib (Agg) re-render at print resolution (300 dpi default).

API (``rec`` a :class:`solver.signals.TimeHistory`, e.g. ``ssv simulate``'s record)::

    time_traces(rec, ["y_collar", "theta_collar"], t_range_s=None)   # one row per unit
    orbit(rec, "u_brg1", "w_brg1")                                  # x–y, equal aspect
    record_spectrum(rec, "y_collar", excitation_hz=None, t_start_s=None)  # labelled
    spectrum_figure(labelled_or_spectrum)     # solver.signals.LabelledSpectrum / Spectrum
    record_spectrogram(rec, "y_collar", nperseg=None)  -> spectrogram_figure(sg)
    overlay(spec_a, spec_b, names=("ANN", "interpolator"))  # two runs, same channel
    overlay_records(rec_a, rec_b, "y_collar", names, kind="time" | "spectrum" | "orbit")
    campbell_figure(campbell_result, speed_rad_s, orders=(1, 2))
    unbalance_figure(unbalance_result, stations, speed_rad_s)   # |response| at bearings
    frf_figure(frf_result, f_now_hz=None)                       # axial FRF at the load
    sensitivity_figure / stability_figure / s_curve_figure / axial_frequency_figure(sweep …)
    placeholder(title, text)

In the GUI: ``gui.add_plotly(to_plotly(spec), config=PLOTLY_CONFIG, aspect=1.25)``, or
:class:`explorer.linear_panels.PlotPanel` (the figure plus "Large view", "PNG 300 dpi" and
"CSV" buttons that download through :class:`explorer.export.Exporter`).

Units on screen: m → µm, rad → µrad, N → kN, Pa → MPa (:data:`DISPLAY_UNITS`); the CSV
header names them. Twelve modes get twelve distinguishable colours *and* marker symbols
(:data:`MODE_COLOURS`, :data:`MODE_SYMBOLS`: Kelly's colours of maximum contrast).
"""

from __future__ import annotations

import csv
import io
import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

# Kelly (1965) colours of maximum contrast, without white/black and the two palest: 12
# colours that stay apart on white; with a marker symbol each, every mode reads apart.
MODE_COLOURS = (
    "#0067A5", "#BE0032", "#008856", "#F38400", "#875692", "#882D17",
    "#E68FAC", "#848482", "#8DB600", "#2B3D26", "#F6A600", "#604E97",
)  # fmt: skip
# plotly symbol name -> matplotlib marker, in the order the modes take them
MODE_SYMBOLS = (
    ("circle", "o"), ("square", "s"), ("diamond", "D"), ("triangle-up", "^"),
    ("x", "x"), ("cross", "P"), ("triangle-down", "v"), ("star", "*"),
    ("pentagon", "p"), ("hexagon", "h"), ("triangle-left", "<"), ("triangle-right", ">"),
)  # fmt: skip
_MPL_MARKER = dict(MODE_SYMBOLS)
_MPL_DASH = {"solid": "-", "dash": "--", "dot": ":", "dashdot": "-."}
#: SI unit -> (unit on screen, factor)
DISPLAY_UNITS = {
    "m": ("µm", 1e6), "rad": ("µrad", 1e6), "N": ("kN", 1e-3), "Pa": ("MPa", 1e-6),
    "m/s": ("mm/s", 1e3), "N*m": ("N·m", 1.0), "m/s^2": ("m/s²", 1.0),
}  # fmt: skip
RPM = 60.0 / (2.0 * math.pi)
MAX_DISPLAY_POINTS = 4000  # points per trace sent to the browser (min/max decimation)
MAX_HEATMAP_CELLS = (300, 600)  # (rows, columns) of a heat map sent to the browser
MAX_ANNOTATIONS = 24  # peak labels drawn on a spectrum (all are in hover and CSV)
PRINT_DPI = 300
PNG_SIZE_IN = (8.0, 4.6)  # one row; more rows add ROW_HEIGHT_IN each
ROW_HEIGHT_IN = 2.6
_MPL_LOCK = threading.Lock()  # Agg text/font caches are not re-entrant across threads


# ------------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Trace:
    """One series. ``mode``: ``lines``, ``markers`` or ``lines+markers``; ``dash``: solid,
    dash, dot, dashdot; ``symbol``: a plotly symbol of :data:`MODE_SYMBOLS`; ``row``: the
    stacked axis it is drawn on; ``text``: per-point hover text (e.g. a peak's label)."""

    name: str
    x: np.ndarray
    y: np.ndarray
    mode: str = "lines"
    colour: str | None = None
    dash: str = "solid"
    symbol: str | None = None
    width: float = 1.6
    row: int = 0
    group: str | None = None
    show_legend: bool = True
    text: tuple[str, ...] | None = None


@dataclass(frozen=True)
class Heatmap:
    """``z`` (len(y), len(x)) over ``x`` and ``y`` (cell centres)."""

    x: np.ndarray
    y: np.ndarray
    z: np.ndarray
    z_label: str
    zmin: float | None = None
    zmax: float | None = None
    colour_map: str = "Viridis"


@dataclass(frozen=True)
class VLine:
    """A vertical marker over every row (current speed, load, excitation frequency)."""

    x: float
    label: str
    colour: str = "#d62728"
    dash: str = "solid"


@dataclass(frozen=True)
class Annotation:
    """A text at a data point (a spectrum peak's label), drawn rotated above it."""

    x: float
    y: float
    text: str
    colour: str = "#222222"
    row: int = 0


@dataclass(frozen=True)
class Axis:
    label: str
    log: bool = False
    range: tuple[float, float] | None = None  # initial view (the data may extend beyond)


@dataclass(frozen=True)
class FigureSpec:
    """A figure's data: ``rows`` stacked y axes sharing ``x``; ``name`` is the file stem."""

    name: str
    title: str
    x: Axis
    rows: tuple[Axis, ...]
    traces: tuple[Trace, ...] = ()
    heatmap: Heatmap | None = None
    vlines: tuple[VLine, ...] = ()
    annotations: tuple[Annotation, ...] = ()
    equal_aspect: bool = False
    note: str = ""  # one line under the title (window, resolution, excitations …)
    message: str = ""  # a placeholder's text (no data)
    meta: dict = field(default_factory=dict)  # numbers a caller or test reads back

    @property
    def y(self) -> Axis:
        return self.rows[0]

    def trace(self, name: str) -> Trace:
        for t in self.traces:
            if t.name == name:
                return t
        raise KeyError(f"no trace {name!r}; traces: {', '.join(t.name for t in self.traces)}")


def placeholder(title: str, text: str, name: str = "placeholder") -> FigureSpec:
    """An empty figure that says why (computing, failed, nothing to show)."""
    return FigureSpec(name, title, Axis(""), (Axis(""),), message=text)


def display_unit(unit: str) -> tuple[str, float]:
    """(unit on screen, factor from SI) of an SI unit (unchanged when not in the table)."""
    return DISPLAY_UNITS.get(unit, (unit, 1.0))


def mode_style(j: int) -> dict:
    """Colour and marker symbol of mode/track ``j`` (cycles after 12)."""
    return {"colour": MODE_COLOURS[j % 12], "symbol": MODE_SYMBOLS[j % 12][0]}


# ------------------------------------------------------------------------ signal figures


def _channel(rec, name: str) -> tuple[np.ndarray, str, str]:
    """Samples of a record's channel scaled to the screen unit, the unit, the axis label."""
    i = rec.index(name)  # KeyError naming the channels
    unit, f = display_unit(rec.units[i])
    return rec.data[i] * f, unit, f"{name} [{unit}]"


def time_traces(
    rec,
    channels: Sequence[str] | None = None,
    *,
    t_range_s: tuple[float, float] | None = None,
    name: str = "time",
) -> FigureSpec:
    """Time traces of a record's channels; channels of one unit share a row (a stacked axis
    per unit), the legend names each."""
    chans = list(channels) if channels else list(rec.channel_names)
    units: list[str] = []
    traces = []
    for k, ch in enumerate(chans):
        y, unit, _ = _channel(rec, ch)
        if unit not in units:
            units.append(unit)
        traces.append(
            Trace(ch, rec.time_s, y, colour=MODE_COLOURS[k % 12], row=units.index(unit), width=1.2)
        )
    rows = tuple(Axis(f"[{u}]") for u in units)
    src = rec.metadata.get("model", "") if rec.metadata else ""
    return FigureSpec(
        name,
        "Time traces" + (f" — {src}" if src else ""),
        Axis("time [s]", range=t_range_s),
        rows,
        tuple(traces),
        note=_record_note(rec),
    )


def _record_note(rec) -> str:
    parts = [
        f"{rec.time_s.size} samples at {rec.fs_hz:.6g} Hz, {rec.time_s[-1] - rec.time_s[0]:.4g} s"
    ]
    if rec.source:
        parts.append(str(rec.source).rsplit("/", 1)[-1])
    return "; ".join(parts)


def orbit(
    rec, x_channel: str, y_channel: str, *, t_start_s: float | None = None, name: str = "orbit"
) -> FigureSpec:
    """The orbit ``y_channel`` against ``x_channel`` (e.g. ``u_brg1``, ``w_brg1``), equal
    axes; from ``t_start_s`` on (skip a start transient)."""
    x, ux, lx = _channel(rec, x_channel)
    y, uy, ly = _channel(rec, y_channel)
    sel = slice(None) if t_start_s is None else rec.time_s >= t_start_s
    st = x_channel.split("_", 1)[-1] if "_" in x_channel else x_channel
    tr = Trace(st, x[sel], y[sel], colour=MODE_COLOURS[0], width=1.0, text=None)
    start = Trace(
        "start", x[sel][:1], y[sel][:1], mode="markers", colour=MODE_COLOURS[2], symbol="circle"
    )
    end = Trace("end", x[sel][-1:], y[sel][-1:], mode="markers", colour=MODE_COLOURS[1], symbol="x")
    return FigureSpec(
        name,
        f"Orbit at {st}",
        Axis(lx),
        (Axis(ly),),
        (tr, start, end),
        equal_aspect=ux == uy,
        note=_record_note(rec),
    )


def record_spectrum(
    rec,
    channel: str,
    *,
    excitation_hz: dict[str, float] | None = None,
    t_start_s: float | None = None,
    t_end_s: float | None = None,
    window: str = "flattop",
    fmax_hz: float | None = None,
    name: str = "spectrum",
):
    """Amplitude spectrum of one channel with its peaks labelled as combinations of the
    excitations (:func:`solver.signals.amplitude_spectrum`, :func:`label_spectrum`; the
    defaults of ``ssv spectrum``). Excitations: ``excitation_hz`` or the record's metadata;
    with none the peaks are marked unlabelled. Returns (FigureSpec, LabelledSpectrum | Peaks)."""
    from solver.signals import amplitude_spectrum, label_spectrum, spectrum_peaks

    i = rec.index(channel)
    sp = amplitude_spectrum(
        rec.data[i : i + 1],
        rec.fs_hz,
        window=window,
        t_start_s=t_start_s,
        t_end_s=t_end_s,
        t0_s=rec.t0_s,
        channel_names=(channel,),
        units=(rec.units[i],),
    ).channel(channel)
    exc = rec.excitation_hz if excitation_hz is None else dict(excitation_hz)
    fmax = math.inf if fmax_hz is None else fmax_hz
    if exc:
        res = label_spectrum(sp, list(exc.values()), names=list(exc), fmax_hz=fmax)
    else:
        res = spectrum_peaks(sp, fmax_hz=fmax)
    return spectrum_figure(res if exc else sp, name=name, fmax_hz=fmax_hz), res


def spectrum_figure(
    result,
    *,
    name: str = "spectrum",
    fmax_hz: float | None = None,
    colour: str | None = None,
    trace_name: str | None = None,
) -> FigureSpec:
    """Amplitude spectrum (log axis) of a :class:`LabelledSpectrum` (peaks marked and
    labelled ``f1``, ``2f1 - f2``, …, kind in the hover), of :class:`Peaks` bound to a
    spectrum by :func:`record_spectrum`, or of a bare one-channel :class:`Spectrum`."""
    from solver.signals import LabelledSpectrum, Spectrum

    labels = peaks = None
    if isinstance(result, LabelledSpectrum):
        sp, labels = result.spectrum, result.labels
    elif isinstance(result, Spectrum):
        sp = result
    else:  # solver.signals.Peaks (unlabelled) carry their spectrum's numbers only
        raise TypeError("spectrum_figure takes a LabelledSpectrum or a Spectrum")
    if sp.amplitude.ndim != 1:
        raise ValueError("one channel: spectrum.channel(name)")
    ch = sp.channel_names[0] if sp.channel_names else "signal"
    unit, f = display_unit(sp.units[0] if sp.units else "")
    amp = sp.amplitude * f
    floor = max(float(amp[amp > 0].min(initial=1.0)) * 0.1, 1e-300) if np.any(amp > 0) else 1e-300
    col = colour or MODE_COLOURS[0]
    traces = [Trace(trace_name or ch, sp.freq_hz, np.maximum(amp, floor), colour=col, width=1.0)]
    ann = []
    fmax = fmax_hz
    from solver.plots.signals import KIND_COLOURS

    if labels:
        px = np.array([lb.freq_hz for lb in labels])
        py = np.array([lb.amplitude for lb in labels]) * f
        txt = tuple(f"{lb.label} ({lb.kind})" for lb in labels)
        traces.append(
            Trace(
                "peaks", px, py, mode="markers", colour="#222222", symbol="triangle-down", text=txt
            )
        )
        top = sorted(range(len(labels)), key=lambda k: -labels[k].amplitude)[:MAX_ANNOTATIONS]
        ann = [
            Annotation(px[k], py[k], labels[k].label, _hex(KIND_COLOURS[labels[k].kind]))
            for k in sorted(top)
        ]
        if fmax is None:
            fmax = min(float(sp.freq_hz[-1]), 1.15 * float(px.max()))
        peaks = labels
    else:
        from solver.signals import spectrum_peaks

        pk = spectrum_peaks(sp)
        if len(pk):
            traces.append(
                Trace(
                    "peaks",
                    pk.freq_hz,
                    pk.amplitude * f,
                    mode="markers",
                    colour="#222222",
                    symbol="triangle-down",
                    text=tuple(f"SNR {s:.0f} dB" for s in pk.snr_db),
                )
            )
        peaks = pk
    exc = ""
    if labels:
        exc = "excitations " + ", ".join(
            f"{n} = {v:g} Hz"
            for n, v in zip(result.excitation_names, result.excitation_hz, strict=True)
        )
    note = (
        f"{sp.window} window, {sp.t_start_s:g}–{sp.t_end_s:g} s, resolution "
        f"{sp.resolution_hz:.3g} Hz" + (f"; {exc}" if exc else "")
    )
    meta = {
        "resolution_hz": sp.resolution_hz,
        "unit_factor": f,
        "n_peaks": len(peaks) if peaks is not None else 0,
    }
    return FigureSpec(
        name,
        f"Amplitude spectrum — {ch}",
        Axis("frequency [Hz]", range=(0.0, fmax) if fmax else None),
        (Axis(f"amplitude [{unit}]", log=True),),
        tuple(traces),
        annotations=tuple(ann),
        note=note,
        meta=meta,
    )


def _hex(colour: str) -> str:
    from matplotlib.colors import to_hex

    return to_hex(colour)


def record_spectrogram(
    rec,
    channel: str,
    *,
    nperseg: int | None = None,
    overlap: float = 0.5,
    fmax_hz: float | None = None,
    name: str = "spectrogram",
) -> FigureSpec:
    """Spectrogram of one channel (:func:`solver.signals.spectrogram`, Hann window);
    ``nperseg`` defaults to a power of two giving about 32 segments."""
    from solver.signals import spectrogram

    i = rec.index(channel)
    n = rec.time_s.size
    if nperseg is None:
        nperseg = int(2 ** max(4, math.floor(math.log2(max(n / 16, 16)))))
        nperseg = min(nperseg, n)
    sg = spectrogram(rec.data[i], rec.fs_hz, nperseg=nperseg, overlap=overlap, t0_s=rec.t0_s)
    return spectrogram_figure(sg, channel, rec.units[i], name=name, fmax_hz=fmax_hz)


def spectrogram_figure(
    sg,
    channel: str = "signal",
    unit: str = "",
    *,
    name: str = "spectrogram",
    fmax_hz: float | None = None,
    dynamic_range_db: float = 80.0,
) -> FigureSpec:
    """Heat map of a :class:`solver.signals.Spectrogram` in dB re its largest amplitude
    (frequency across, time up; the hover reads the amplitude in the screen unit too)."""
    amp = np.asarray(sg.amplitude)
    if amp.ndim != 2:
        raise ValueError("one channel: a spectrogram of shape (n_seg, n_freq)")
    top = max(float(amp.max()), 1e-300)
    db = 20.0 * np.log10(np.maximum(amp, 1e-300) / top)
    u, f = display_unit(unit)
    hm = Heatmap(
        sg.freq_hz, sg.time_s, db, f"dB re {top * f:.4g} {u}".strip(), -dynamic_range_db, 0.0
    )
    return FigureSpec(
        name,
        f"Spectrogram — {channel}",
        Axis("frequency [Hz]", range=(0.0, fmax_hz) if fmax_hz else None),
        (Axis("time [s]"),),
        heatmap=hm,
        note=f"{sg.window} window, {sg.nperseg} samples, resolution {sg.resolution_hz:.3g} Hz",
        meta={"max_amplitude": top * f, "unit": u, "resolution_hz": sg.resolution_hz},
    )


def overlay(
    a: FigureSpec, b: FigureSpec, names: tuple[str, str] = ("A", "B"), name: str | None = None
) -> FigureSpec:
    """Two runs' figures of the same kind on one axis: ``a`` solid in blue, ``b`` dashed in
    red; trace names prefixed with the run names (peaks and labels kept per run)."""
    if a.heatmap is not None or b.heatmap is not None:
        raise ValueError(
            "overlay: heat maps (spectrograms) cannot be overlaid; show them side by side"
        )
    if len(a.rows) != len(b.rows) or a.x.label != b.x.label:
        raise ValueError(f"overlay: different axes ({a.x.label!r} vs {b.x.label!r})")
    out = []
    for run, spec, col, dash in (
        (names[0], a, MODE_COLOURS[0], "solid"),
        (names[1], b, MODE_COLOURS[1], "dash"),
    ):
        for t in spec.traces:
            line = t.mode == "lines"
            out.append(
                replace(
                    t,
                    name=f"{run}: {t.name}",
                    colour=col if line else t.colour,
                    dash=dash if line else t.dash,
                    group=run,
                    symbol=t.symbol if line or run == names[0] else "triangle-up",
                )
            )
    ann = tuple(a.annotations) + tuple(
        replace(x, text=f"{x.text} ({names[1]})") for x in b.annotations
    )
    rng = a.x.range if a.x.range and b.x.range is None else None
    if a.x.range and b.x.range:
        rng = (min(a.x.range[0], b.x.range[0]), max(a.x.range[1], b.x.range[1]))
    return FigureSpec(
        name or f"{a.name}-overlay",
        f"{a.title} — {names[0]} vs {names[1]}",
        replace(a.x, range=rng),
        a.rows,
        tuple(out),
        vlines=a.vlines,
        annotations=ann,
        equal_aspect=a.equal_aspect,
        note=f"{names[0]}: {a.note} | {names[1]}: {b.note}",
    )


def overlay_records(
    rec_a, rec_b, channel: str, names: tuple[str, str] = ("A", "B"), *, kind: str = "time", **kw
) -> FigureSpec:
    """Two records' ``channel`` overlaid: ``time`` traces, ``spectrum`` (labelled), or
    ``orbit`` (``channel`` is then ``"u_brg1,w_brg1"``)."""
    if kind == "time":
        return overlay(
            time_traces(rec_a, [channel], **kw), time_traces(rec_b, [channel], **kw), names
        )
    if kind == "spectrum":
        return overlay(
            record_spectrum(rec_a, channel, **kw)[0],
            record_spectrum(rec_b, channel, **kw)[0],
            names,
        )
    if kind == "orbit":
        xc, yc = channel.split(",")
        return overlay(orbit(rec_a, xc, yc, **kw), orbit(rec_b, xc, yc, **kw), names)
    raise ValueError(f"overlay kind {kind!r}: expected time, spectrum or orbit")


# ------------------------------------------------------------------------ linear figures


def campbell_figure(
    c,
    speed_rad_s: float | None = None,
    orders: Sequence[float] = (1.0, 2.0),
    critical: Sequence[dict] = (),
    name: str = "campbell",
) -> FigureSpec:
    """Campbell diagram of a :class:`solver.linear.campbell.CampbellResult`: each track in
    its colour and symbol (solid forward, dashed backward whirl), the ``orders`` × speed
    lines (1X, 2X), the critical speeds (``critical``: rows of
    :func:`explorer.compute.critical_speeds`, or the result's own 1X crossings) and the
    current speed."""
    rpm = c.speed_rpm
    traces = []
    for j in range(c.frequency_hz.shape[1]):
        f = c.frequency_hz[:, j]
        st = mode_style(j)
        fw = c.whirl[:, j] > 0
        fwd = np.where(fw, f, np.nan)
        bwd = np.where(~fw & np.isfinite(f), f, np.nan)
        # join a backward piece to its forward neighbours so the track reads continuous
        for k in range(1, f.size):
            if np.isfinite(bwd[k]) and np.isfinite(fwd[k - 1]):
                bwd[k - 1] = f[k - 1]
        whirl = tuple(
            (
                c.whirl_class[k][j]
                if c.whirl_class and c.whirl_class[k][j]
                else ("forward" if fw[k] else "backward")
            )
            for k in range(f.size)
        )
        g = f"mode {j + 1}"
        traces.append(
            Trace(
                g,
                rpm,
                fwd,
                "lines+markers",
                st["colour"],
                "solid",
                st["symbol"],
                group=g,
                text=whirl,
            )
        )
        if np.any(np.isfinite(bwd)):
            traces.append(
                Trace(
                    f"{g} (backward)",
                    rpm,
                    bwd,
                    "lines+markers",
                    st["colour"],
                    "dash",
                    st["symbol"],
                    group=g,
                    show_legend=False,
                    text=whirl,
                )
            )
    for o in orders:
        traces.append(
            Trace(
                f"{o:g}X",
                rpm,
                o * rpm / 60.0,
                colour="#000000",
                dash="solid" if o == 1 else "dot",
                width=1.2,
            )
        )
    if not critical:
        critical = [
            {"order": 1.0, "track": j + 1, "speed_rad_s": s, "frequency_hz": s / (2 * math.pi)}
            for j, ss in enumerate(c.critical_speeds_rad_s)
            for s in ss
        ]
    if critical:
        traces.append(
            Trace(
                "critical speeds",
                np.array([r["speed_rad_s"] * RPM for r in critical]),
                np.array([r["frequency_hz"] for r in critical]),
                "markers",
                "#000000",
                symbol="x",
                text=tuple(
                    f"mode {r['track']} × {r['order']:g}X"
                    + (f", margin {r['margin_pct']:.1f} %" if "margin_pct" in r else "")
                    for r in critical
                ),
            )
        )
    fmax = (
        max(1.0, float(np.nanmax(c.frequency_hz)) * 1.05)
        if np.any(np.isfinite(c.frequency_hz))
        else 1.0
    )
    vl = () if speed_rad_s is None else (VLine(speed_rad_s * RPM, f"{speed_rad_s * RPM:.0f} rpm"),)
    return FigureSpec(
        name,
        "Campbell diagram (thrust-free rotor; dashed: backward whirl)",
        Axis("speed [rpm]"),
        (Axis("damped frequency [Hz]", range=(0.0, fmax)),),
        tuple(traces),
        vlines=vl,
        note="× : critical speeds (mode crossing an order line)",
    )


def unbalance_figure(
    res,
    stations: Sequence[tuple[str, int]],
    speed_rad_s: float | None = None,
    name: str = "unbalance",
) -> FigureSpec:
    """Amplitude of the unbalance response (:class:`solver.linear.harmonic.UnbalanceResult`)
    at ``stations`` = (name, node) versus speed: u solid, w dashed, one colour per station,
    and the phase on a second row."""
    rpm = res.speed_rpm
    traces = []
    for k, (st, node) in enumerate(stations):
        col, sym = MODE_COLOURS[k % 12], MODE_SYMBOLS[k % 12][0]
        for c, (comp, dash) in enumerate((("u", "solid"), ("w", "dash"))):
            dof = 4 * node + c
            traces.append(
                Trace(
                    f"{st} {comp}", rpm, res.amplitude(dof) * 1e6, "lines", col, dash, sym, group=st
                )
            )
            traces.append(
                Trace(
                    f"{st} {comp} phase",
                    rpm,
                    np.degrees(np.unwrap(res.phase_rad(dof))),
                    "lines",
                    col,
                    dash,
                    sym,
                    row=1,
                    group=st,
                    show_legend=False,
                )
            )
    vl = () if speed_rad_s is None else (VLine(speed_rad_s * RPM, f"{speed_rad_s * RPM:.0f} rpm"),)
    return FigureSpec(
        name,
        "Unbalance response at the bearings (the model's unbalances)",
        Axis("speed [rpm]"),
        (Axis("amplitude [µm]", log=True), Axis("phase [deg]")),
        tuple(traces),
        vlines=vl,
        note="steady-state 1X response, direct solve (solver.linear.harmonic)",
    )


def frf_figure(
    frf,
    f_now_hz: float | None = None,
    *,
    labels: Sequence[str] = (),
    title: str = "Axial FRF at the current load",
    name: str = "axial_frf",
    unit: str = "m/N",
) -> FigureSpec:
    """|H| and phase of an FRF (``frf.freq_hz``, ``frf.h`` (n_out, n_f) or (n_f,)), the
    axial mode's frequency marked."""
    h = np.atleast_2d(np.asarray(frf.h))
    traces = []
    for k, row in enumerate(h):
        lab = labels[k] if k < len(labels) else f"H{k + 1}"
        col = MODE_COLOURS[k % 12]
        traces.append(Trace(lab, frf.freq_hz, np.abs(row), colour=col, group=lab))
        traces.append(
            Trace(
                f"{lab} phase",
                frf.freq_hz,
                np.degrees(np.unwrap(np.angle(row))),
                colour=col,
                row=1,
                group=lab,
                show_legend=False,
            )
        )
    vl = (
        ()
        if f_now_hz is None
        else (VLine(f_now_hz, f"axial mode {f_now_hz:.2f} Hz", "#555555", "dot"),)
    )
    return FigureSpec(
        name,
        title,
        Axis("frequency [Hz]"),
        (Axis(f"|H| [{unit}]", log=True), Axis("phase [deg]")),
        tuple(traces),
        vlines=vl,
    )


def _failed_trace(sw) -> list[Trace]:
    failed = np.asarray(getattr(sw, "failed_load_n", ()), float)
    if failed.size == 0:
        return []
    msgs = tuple(getattr(sw, "failed_messages", ()) or ("failed",) * failed.size)
    return [
        Trace(
            f"failed loads ({failed.size})",
            failed / 1e3,
            np.zeros(failed.size),
            "markers",
            "#d62728",
            symbol="x",
            text=msgs,
        )
    ]


def _load_vline(load_n: float | None) -> tuple[VLine, ...]:
    return () if load_n is None else (VLine(load_n / 1e3, f"{load_n / 1e3:.0f} kN"),)


def sensitivity_figure(sw, load_n: float | None = None, name: str = "sensitivity") -> FigureSpec:
    """Coupled damped frequencies vs static load, tracked by MAC (``compute.SweepView``),
    the axial mode dashed black."""
    F = sw.load_n / 1e3
    traces = [
        Trace(f"mode {j + 1}", F, sw.frequency_hz[:, j], "lines+markers", **mode_style(j))
        for j in range(sw.frequency_hz.shape[1])
    ]
    traces.append(
        Trace("axial mode", F, sw.axial_frequency_hz, "lines", "#000000", "dash", width=2.0)
    )
    return FigureSpec(
        name,
        "Sensitivity map (coupled modes vs static load)",
        Axis("static axial load [kN]"),
        (Axis("damped frequency [Hz]"),),
        tuple(traces + _failed_trace(sw)),
        vlines=_load_vline(load_n),
    )


def stability_figure(sw, load_n: float | None = None, name: str = "stability") -> FigureSpec:
    """Non-dimensional damping h = −Re λ/|λ| of the tracked modes vs static load."""
    F = sw.load_n / 1e3
    traces = [
        Trace(f"mode {j + 1}", F, sw.h[:, j], "lines+markers", **mode_style(j))
        for j in range(sw.h.shape[1])
    ]
    traces.append(Trace("axial mode", F, sw.axial_h, "lines", "#000000", "dash", width=2.0))
    return FigureSpec(
        name,
        "Stability map (h < 0: unstable)",
        Axis("static axial load [kN]"),
        (Axis("non-dimensional damping h"),),
        tuple(traces + _failed_trace(sw)),
        vlines=_load_vline(load_n),
    )


def s_curve_figure(
    sw, load_n: float | None = None, y_m: float | None = None, name: str = "s_curve"
) -> FigureSpec:
    """Equilibrium axial position of the collar vs static load; the current point marked."""
    traces = [
        Trace(
            "equilibrium y",
            sw.load_n / 1e3,
            sw.y_m * 1e6,
            "lines+markers",
            MODE_COLOURS[0],
            symbol="circle",
        )
    ]
    if load_n is not None and y_m is not None and math.isfinite(y_m):
        traces.append(
            Trace(
                "current point",
                np.array([load_n / 1e3]),
                np.array([y_m * 1e6]),
                "markers",
                "#d62728",
                symbol="circle",
            )
        )
    return FigureSpec(
        name,
        "S-curve (collar equilibrium vs static load)",
        Axis("static axial load [kN]"),
        (Axis("equilibrium y [µm]"),),
        tuple(traces + _failed_trace(sw)),
        vlines=_load_vline(load_n),
    )


def axial_frequency_figure(
    sw, load_n: float | None = None, f_hz: float | None = None, name: str = "axial_frequency"
) -> FigureSpec:
    """Damped frequency of the axial mode (largest axial participation) vs static load."""
    traces = [
        Trace(
            "axial mode",
            sw.load_n / 1e3,
            sw.axial_frequency_hz,
            "lines+markers",
            MODE_COLOURS[0],
            symbol="circle",
        )
    ]
    if load_n is not None and f_hz is not None and math.isfinite(f_hz):
        traces.append(
            Trace(
                "current point",
                np.array([load_n / 1e3]),
                np.array([f_hz]),
                "markers",
                "#d62728",
                symbol="circle",
            )
        )
    return FigureSpec(
        name,
        "Axial mode frequency vs static load",
        Axis("static axial load [kN]"),
        (Axis("damped frequency [Hz]"),),
        tuple(traces + _failed_trace(sw)),
        vlines=_load_vline(load_n),
    )


# ----------------------------------------------------------------------------- renderers


def _decimate(
    x: np.ndarray, y: np.ndarray, n_max: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Indices keeping each bucket's min and max (peaks survive), at most ~``n_max``."""
    n = x.size
    if n <= n_max:
        return x, y, np.arange(n)
    b = max(1, n // (n_max // 2))
    m = (n // b) * b
    yy = np.where(np.isfinite(y[:m]), y[:m], np.nan).reshape(-1, b)
    base = np.arange(0, m, b)
    with np.errstate(invalid="ignore"):
        lo = base + np.nan_to_num(np.nanargmin(np.where(np.isnan(yy), np.inf, yy), axis=1))
        hi = base + np.nan_to_num(np.nanargmax(np.where(np.isnan(yy), -np.inf, yy), axis=1))
    idx = np.unique(np.concatenate([lo, hi, np.arange(m, n)]))
    return x[idx], y[idx], idx


def _pool(z: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, int, int]:
    """Max-pool ``z`` to at most ``shape`` cells; (pooled, row step, column step)."""
    r = max(1, math.ceil(z.shape[0] / shape[0]))
    c = max(1, math.ceil(z.shape[1] / shape[1]))
    if r == c == 1:
        return z, 1, 1
    nr, nc = z.shape[0] // r * r, z.shape[1] // c * c
    zz = z[:nr, :nc].reshape(nr // r, r, nc // c, c).max(axis=(1, 3))
    return zz, r, c


def _finite(a) -> list:
    """JSON-friendly list (NaN -> None: gaps in lines)."""
    a = np.asarray(a, float)
    return [None if not math.isfinite(v) else float(v) for v in a]


def to_plotly(spec: FigureSpec, *, large: bool = False):
    """The spec as a ``plotly.graph_objects.Figure``: hover values, zoom, legend outside
    the plotting area (below it in the panel, to the right in the large view)."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    n = len(spec.rows)
    fig = (
        make_subplots(rows=n, cols=1, shared_xaxes=True, vertical_spacing=0.08)
        if n > 1
        else go.Figure()
    )
    for t in spec.traces:
        x, y, idx = _decimate(np.asarray(t.x, float), np.asarray(t.y, float), MAX_DISPLAY_POINTS)
        text = None if t.text is None else [t.text[i] for i in idx]
        hover = (
            f"<b>{t.name}</b><br>{spec.x.label}: %{{x:.5g}}<br>{spec.rows[t.row].label}: %{{y:.5g}}"
        )
        if text is not None:
            hover += "<br>%{text}"
        sc = go.Scatter(
            x=_finite(x),
            y=_finite(y),
            mode=t.mode,
            name=t.name,
            text=text,
            hovertemplate=hover + "<extra></extra>",
            legendgroup=t.group,
            showlegend=t.show_legend,
            line={"color": t.colour, "dash": t.dash, "width": t.width},
            marker={
                "color": t.colour,
                "symbol": t.symbol or "circle",
                "size": 9 if t.mode == "markers" else 5,
            },
            connectgaps=False,
        )
        if n > 1:
            fig.add_trace(sc, row=t.row + 1, col=1)
        else:
            fig.add_trace(sc)
    if spec.heatmap is not None:
        h = spec.heatmap
        z, r, c = _pool(np.asarray(h.z, float), MAX_HEATMAP_CELLS)
        xs = np.asarray(h.x)[: z.shape[1] * c].reshape(-1, c).mean(axis=1)
        ys = np.asarray(h.y)[: z.shape[0] * r].reshape(-1, r).mean(axis=1)
        fig.add_trace(
            go.Heatmap(
                x=xs,
                y=ys,
                z=z,
                zmin=h.zmin,
                zmax=h.zmax,
                colorscale=h.colour_map,
                colorbar={"title": {"text": h.z_label, "side": "right"}},
                hovertemplate=f"{spec.x.label}: %{{x:.5g}}<br>{spec.y.label}: %{{y:.5g}}"
                "<br>%{z:.1f} dB<extra></extra>",
            )
        )
    for v in spec.vlines:
        fig.add_vline(x=v.x, line={"color": v.colour, "dash": v.dash, "width": 1.2})
        fig.add_annotation(
            x=v.x,
            y=1.0,
            yref="paper",
            text=v.label,
            showarrow=False,
            xanchor="left",
            yanchor="bottom",
            font={"size": 10, "color": v.colour},
        )
    for a in spec.annotations:
        ay = math.log10(a.y) if spec.rows[a.row].log and a.y > 0 else a.y
        fig.add_annotation(
            x=a.x,
            y=ay,
            text=a.text,
            textangle=-90,
            showarrow=False,
            yshift=8,
            yanchor="bottom",
            font={"size": 10, "color": a.colour},
        )
    if spec.message:
        fig.add_annotation(
            x=0.5,
            y=0.5,
            xref="paper",
            yref="paper",
            text=spec.message.replace("\n", "<br>"),
            showarrow=False,
            font={"size": 13},
        )
    title = spec.title if not spec.note else f"{spec.title}<br><sup>{spec.note}</sup>"
    legend = (
        {"orientation": "v", "x": 1.02, "xanchor": "left", "y": 1.0, "yanchor": "top"}
        if large
        else {
            "orientation": "h",
            "x": 0.0,
            "xanchor": "left",
            "y": -0.22,
            "yanchor": "top",
            "font": {"size": 10},
        }
    )
    fig.update_layout(
        title={"text": title, "font": {"size": 15 if large else 12}, "x": 0.0, "xanchor": "left"},
        template="plotly_white",
        legend=legend,
        hovermode="closest",
        margin={"l": 60, "r": 20, "t": 70 if large else 58, "b": 40},
        dragmode="zoom",
        showlegend=bool(spec.traces),
    )
    for i, ax in enumerate(spec.rows):
        kw = {"title_text": ax.label, "type": "log" if ax.log else "linear", "showgrid": True}
        if ax.log:
            kw["exponentformat"] = "power"  # 10⁻⁹, not plotly's SI prefixes (1n, 100f)
        if ax.range is not None and not ax.log:
            kw["range"] = list(ax.range)
        if spec.message:
            kw.update(visible=False)
        fig.update_yaxes(**kw, row=i + 1 if n > 1 else None, col=1 if n > 1 else None)
    xkw = {"showgrid": True}
    if spec.x.range is not None:
        xkw["range"] = list(spec.x.range)
    if spec.message:
        xkw["visible"] = False
    fig.update_xaxes(**xkw)
    fig.update_xaxes(title_text=spec.x.label, row=n if n > 1 else None, col=1 if n > 1 else None)
    if spec.equal_aspect:
        fig.update_yaxes(scaleanchor="x", scaleratio=1.0)
    return fig


PLOTLY_CONFIG = {  # the panel's mode bar: PNG of the view at 3x its size, no plotly logo
    "displaylogo": False,
    "toImageButtonOptions": {"format": "png", "scale": 3},
    "modeBarButtonsToRemove": ["lasso2d", "select2d"],
}


def to_csv(spec: FigureSpec) -> bytes:
    """The figure's data as CSV (full resolution): comment lines (title, note, markers),
    then one x column and one column per trace when all traces share their x, else long
    rows ``trace, x, y[, text]``; a heat map as a matrix (x across, y down)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    buf.write(f"# {spec.title}\n")
    if spec.note:
        buf.write(f"# {spec.note}\n")
    for v in spec.vlines:
        buf.write(f"# marker: {v.label} at {spec.x.label} = {v.x:.9g}\n")
    if spec.message:
        buf.write(f"# {spec.message}\n")
    tr = [t for t in spec.traces]
    ylab = lambda t: f"{t.name} {spec.rows[t.row].label}".strip()  # noqa: E731
    if tr:
        x0 = np.asarray(tr[0].x, float)
        shared = all(
            np.asarray(t.x).shape == x0.shape and np.allclose(t.x, x0, equal_nan=True) for t in tr
        )
        if shared and all(t.text is None for t in tr):
            w.writerow([spec.x.label] + [ylab(t) for t in tr])
            cols = [x0] + [np.asarray(t.y, float) for t in tr]
            for row in zip(*cols, strict=True):
                w.writerow([_num(v) for v in row])
        else:
            w.writerow(["trace", spec.x.label, "y", "y axis", "text"])
            for t in tr:
                for k, (xv, yv) in enumerate(
                    zip(np.asarray(t.x, float), np.asarray(t.y, float), strict=True)
                ):
                    w.writerow(
                        [
                            t.name,
                            _num(xv),
                            _num(yv),
                            spec.rows[t.row].label,
                            "" if t.text is None else t.text[k],
                        ]
                    )
    if spec.heatmap is not None:
        h = spec.heatmap
        buf.write(f"# heat map: {h.z_label}; rows {spec.y.label}, columns {spec.x.label}\n")
        w.writerow([f"{spec.y.label} \\ {spec.x.label}"] + [_num(v) for v in h.x])
        for yv, row in zip(h.y, h.z, strict=True):
            w.writerow([_num(yv)] + [_num(v) for v in row])
    return buf.getvalue().encode("utf-8")


def _num(v: float) -> str:
    return "" if not math.isfinite(float(v)) else f"{float(v):.9g}"


def to_matplotlib(spec: FigureSpec, *, dpi: int = PRINT_DPI):
    """The spec drawn on a matplotlib ``Figure`` (Agg canvas, no pyplot state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    n = len(spec.rows)
    fig = Figure(
        figsize=(PNG_SIZE_IN[0], PNG_SIZE_IN[1] + ROW_HEIGHT_IN * (n - 1)),
        dpi=dpi,
        layout="constrained",
    )
    FigureCanvasAgg(fig)
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)[:, 0]
    if spec.message:
        ax = axes[0]
        ax.text(0.5, 0.5, spec.message, ha="center", va="center", transform=ax.transAxes, wrap=True)
        ax.set_axis_off()
        ax.set_title(spec.title)
        return fig
    for t in spec.traces:
        ax = axes[t.row]
        ls = _MPL_DASH.get(t.dash, "-") if "lines" in t.mode else "none"
        mk = _MPL_MARKER.get(t.symbol or "circle", "o") if "markers" in t.mode else None
        ax.plot(
            t.x,
            t.y,
            linestyle=ls,
            marker=mk,
            ms=4 if t.mode != "markers" else 6,
            color=t.colour,
            lw=t.width * 0.8,
            label=t.name if t.show_legend else None,
        )
    if spec.heatmap is not None:
        h = spec.heatmap
        mesh = axes[0].pcolormesh(
            h.x, h.y, h.z, shading="nearest", vmin=h.zmin, vmax=h.zmax, cmap="viridis"
        )
        fig.colorbar(mesh, ax=axes[0], label=h.z_label)
    for ax, a in zip(axes, spec.rows, strict=True):
        ax.set_ylabel(a.label)
        if a.log:
            ax.set_yscale("log")
        elif a.range is not None:
            ax.set_ylim(*a.range)
        ax.grid(True, alpha=0.3, which="both")
    for v in spec.vlines:
        for ax in axes:
            ax.axvline(v.x, color=v.colour, ls=_MPL_DASH.get(v.dash, "-"), lw=1)
        axes[0].annotate(
            v.label,
            (v.x, 1.0),
            xycoords=("data", "axes fraction"),
            xytext=(2, 2),
            textcoords="offset points",
            fontsize=7,
            color=v.colour,
        )
    for a in spec.annotations:
        axes[a.row].annotate(
            a.text,
            (a.x, a.y),
            xytext=(0, 6),
            textcoords="offset points",
            rotation=90,
            ha="center",
            va="bottom",
            fontsize=6,
            color=a.colour,
        )
    if spec.annotations and spec.rows[0].log:
        lo, hi = axes[0].get_ylim()
        axes[0].set_ylim(lo, hi * 30.0)
    if spec.x.range is not None:
        axes[-1].set_xlim(*spec.x.range)
    axes[-1].set_xlabel(spec.x.label)
    if spec.equal_aspect:
        axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].set_title(spec.title + (f"\n{spec.note}" if spec.note else ""), fontsize=9)
    handles = [h for ax in axes for h in ax.get_legend_handles_labels()[0]]
    if handles:
        labels = [lab for ax in axes for lab in ax.get_legend_handles_labels()[1]]
        fig.legend(handles, labels, loc="outside right upper", fontsize=7, frameon=False)
    return fig


def to_png(spec: FigureSpec, *, dpi: int = PRINT_DPI) -> bytes:
    """PNG bytes of the spec at ``dpi`` (print: 300 dpi, 2400 px wide)."""
    with _MPL_LOCK:
        fig = to_matplotlib(spec, dpi=dpi)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=dpi)
        return buf.getvalue()
