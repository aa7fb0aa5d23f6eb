"""``ssv spectrum`` on generated time histories, and the signal plots."""

import json

import numpy as np
import pytest

from solver.cli.main import main
from solver.plots.signals import (
    plot_frf,
    plot_labelled_spectrum,
    plot_spectrogram,
    plot_spectrum,
    plot_waterfall,
)
from solver.signals import (
    TimeHistory,
    amplitude_spectrum,
    h1_frf,
    label_spectrum,
    natural_frequencies,
    spectrogram,
    waterfall,
    write_time_history,
)

FS = 2000.0


@pytest.fixture
def history(tmp_path):
    t = np.arange(24_000) / FS  # 12 s; the steady window 2-12 s has 0.1 Hz bins
    x = np.cos(2 * np.pi * 16 * t) + 0.5 * np.cos(2 * np.pi * 60 * t)
    y = 1e-5 * (x + 0.1 * x**3)
    rec = TimeHistory.from_channels(
        t,
        {"y_collar": y, "f_axial": 14e3 * np.cos(2 * np.pi * 16 * t)},
        {"y_collar": "m", "f_axial": "N"},
        {"excitation_hz": {"w": 16.0, "W": 60.0}},
    )
    return write_time_history(tmp_path / "run.npz", rec)


def run_json(capsys, argv):
    assert main(argv) == 0
    return json.loads(capsys.readouterr().out)


def test_spectrum_json_labels_the_cubic_lines(history, capsys):
    out = run_json(
        capsys,
        ["spectrum", str(history), "--channel", "y_collar", "--excitation-hz", "16,60",
         "--t-start", "2", "--t-end", "12", "--json"],
    )  # fmt: skip
    assert out["resolution_hz"] == pytest.approx(0.1) and out["n_samples"] == 20_000
    assert out["excitation_hz"] == {"f1": 16.0, "f2": 60.0}
    (ch,) = out["channels"]
    assert ch["name"] == "y_collar" and ch["unit"] == "m"
    got = [(round(p["freq_hz"], 3), p["label"], p["order"]) for p in ch["peaks"]]
    assert got == [
        (16.0, "f1", 1), (28.0, "f2 - 2f1", 3), (48.0, "3f1", 3), (60.0, "f2", 1),
        (92.0, "2f1 + f2", 3), (104.0, "2f2 - f1", 3), (136.0, "f1 + 2f2", 3), (180.0, "3f2", 3),
    ]  # fmt: skip
    amp = {p["label"]: p["amplitude"] for p in ch["peaks"]}
    assert amp["f2 - 2f1"] == pytest.approx(1e-5 * 0.75 * 0.1 * 0.5, rel=1e-4)  # 3/4 a3 A1^2 A2
    assert amp["3f2"] == pytest.approx(1e-5 * 0.1 * 0.5**3 / 4, rel=1e-3)


def test_excitations_default_to_the_file_metadata_and_all_channels(history, capsys):
    out = run_json(capsys, ["spectrum", str(history), "--json"])
    assert out["excitation_hz"] == {"w": 16.0, "W": 60.0}
    assert [c["name"] for c in out["channels"]] == ["y_collar", "f_axial"]
    f_axial = out["channels"][1]["peaks"]
    assert [(p["label"], p["kind"]) for p in f_axial] == [("w", "fundamental")]
    assert f_axial[0]["amplitude"] == pytest.approx(14e3, rel=1e-4)


def test_named_excitations_text_table_and_plot(history, tmp_path, capsys):
    argv = ["spectrum", str(history), "--channel", "y_collar", "--excitation-hz",
            "axial=16,unbalance=60", "--window", "hann", "--plot", str(tmp_path / "p")]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "unbalance - 2axial" in text and "intermodulation" in text and "hann window" in text
    png = tmp_path / "p" / "spectrum_y_collar.png"
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_without_excitations_peaks_are_unlabelled(tmp_path, capsys):
    t = np.arange(4000) / FS
    rec = TimeHistory.from_channels(t, {"u": np.cos(2 * np.pi * 25 * t)}, {"u": "m"})
    path = write_time_history(tmp_path / "u.csv", rec)
    out = run_json(capsys, ["spectrum", str(path), "--json"])
    (p,) = out["channels"][0]["peaks"]
    assert set(p) == {"freq_hz", "amplitude", "snr_db"} and p["freq_hz"] == pytest.approx(25.0)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--channel", "nope"], "channel 'nope': not in file; channels: y_collar, f_axial"),
        (["--t-end", "30"], "time window: t_end = 30 s is after the record end 12 s"),
    ],
)
def test_errors_exit_2_with_the_file_named(history, capsys, extra, message):
    assert main(["spectrum", str(history), *extra]) == 2
    err = capsys.readouterr().err
    assert str(history) in err and message in err


def test_bad_excitation_option_and_missing_file(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["spectrum", "x.npz", "--excitation-hz", "16,abc"])
    assert e.value.code == 2 and "not a frequency" in capsys.readouterr().err
    assert main(["spectrum", str(tmp_path / "missing.npz")]) == 2
    assert "file not found" in capsys.readouterr().err


def test_all_plots_write_pngs(tmp_path):
    t = np.arange(40_000) / FS
    x = np.cos(2 * np.pi * 16 * t) + 0.5 * np.cos(2 * np.pi * 60 * t)
    y = x + 0.1 * x**3
    ls = label_spectrum(amplitude_spectrum(y, FS), [16.0, 60.0], names=["w", "W"])
    fig = plot_labelled_spectrum(ls, tmp_path / "ls.png")
    assert len(fig.axes[0].texts) == len(ls.labels) == 8
    assert {t.get_text() for t in fig.axes[0].texts} == {lb.label for lb in ls.labels}
    plot_spectrum(ls.spectrum, tmp_path / "s.png")
    rng = np.random.default_rng(0)
    f = rng.normal(size=t.size)
    r = np.convolve(f, np.exp(-np.arange(200) / 20.0) * np.sin(np.arange(200) / 3.0))[: t.size]
    frf = h1_frf(f, r, FS, nperseg=2048)
    plot_frf(frf, tmp_path / "frf.png", modes=natural_frequencies(frf.freq_hz, frf.h))
    sg = spectrogram(y, FS, nperseg=2048, parameter=t * 1e3, parameter_name="static_load_n")
    plot_spectrogram(sg, tmp_path / "sg.png", axis="parameter")
    plot_waterfall(waterfall(sg, 8), tmp_path / "wf.png", fmax_hz=200)
    for name in ("ls", "s", "frf", "sg", "wf"):
        assert (tmp_path / f"{name}.png").stat().st_size > 10_000
