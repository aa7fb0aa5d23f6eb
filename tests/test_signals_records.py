"""Time-history files: round trips and clear errors for bad files."""

import json
import zipfile

import numpy as np
import pytest

from solver.model.tomlread import ModelError
from solver.signals import TimeHistory, read_time_history, write_time_history
from solver.signals.records import FORMAT


def make_record(n=2001, fs=2000.0):
    t = 1.5 + np.arange(n) / fs
    return TimeHistory.from_channels(
        t,
        {"y_collar": 1e-5 * np.sin(2 * np.pi * 16 * t), "theta_collar": 1e-4 * np.cos(t) / 3},
        {"y_collar": "m", "theta_collar": "rad"},
        {"excitation_hz": {"axial": 16.0, "unbalance": 60.0}, "static_load_n": -2e5},
    )


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_round_trip_is_exact(tmp_path, suffix):
    rec = make_record()
    path = write_time_history(tmp_path / f"run{suffix}", rec)
    back = read_time_history(path)
    np.testing.assert_array_equal(back.time_s, rec.time_s)
    np.testing.assert_array_equal(back.data, rec.data)
    assert back.channel_names == rec.channel_names and back.units == rec.units
    assert back.metadata == rec.metadata and back.source == str(path)
    assert back.excitation_hz == {"axial": 16.0, "unbalance": 60.0}
    assert back.fs_hz == pytest.approx(2000.0, rel=1e-12) and back.t0_s == 1.5
    np.testing.assert_array_equal(back.channel("theta_collar"), rec.data[1])


def npz_arrays(rec):
    return {
        "format": np.array(FORMAT),
        "version": np.array(1),
        "time_s": rec.time_s,
        "data": rec.data,
        "channel_names": np.array(rec.channel_names),
        "units": np.array(rec.units),
        "metadata_json": np.array(json.dumps(dict(rec.metadata))),
    }


@pytest.mark.parametrize(
    "change, entry, problem",
    [
        (lambda a: a.pop("data"), "data", "missing array"),
        (lambda a: a.update(format=np.array("other")), "format", "expected"),
        (lambda a: a.update(version=np.array(2)), "version", "unsupported version 2"),
        (lambda a: a["time_s"].__setitem__(17, a["time_s"][17] + 1e-4), "time_s", "not uniformly"),
        (lambda a: a.update(time_s=a["time_s"][::-1].copy()), "time_s", "not strictly increasing"),
        (lambda a: a["data"].__setitem__((0, 5), np.nan), "channel 'y_collar'", "non-finite"),
        (lambda a: a.update(units=np.array(["um", "rad"])), "channel 'y_collar'", "not an SI unit"),
        (lambda a: a.update(channel_names=np.array(["a", "a"])), "channel 'a'", "duplicate"),
        (lambda a: a.update(data=a["data"][:, :10]), "data", "must have shape"),
        (lambda a: a.update(metadata_json=np.array("{bad")), "metadata_json", "not valid JSON"),
        (
            lambda a: a.update(metadata_json=np.array('{"excitation_hz": {"w": -1}}')),
            "metadata.excitation_hz",
            "positive",
        ),
    ],
)
def test_bad_npz_files_name_file_entry_and_problem(tmp_path, change, entry, problem):
    arrays = npz_arrays(make_record())
    arrays = {k: np.array(v, copy=True) for k, v in arrays.items()}
    change(arrays)
    path = tmp_path / "bad.npz"
    np.savez(path, **arrays)
    with pytest.raises(ModelError) as err:
        read_time_history(path)
    assert err.value.file == str(path) and err.value.entry == entry
    assert problem in err.value.problem
    assert str(path) in str(err.value)


def test_nonfinite_error_gives_the_time(tmp_path):
    arrays = npz_arrays(make_record())
    arrays["data"] = arrays["data"].copy()
    arrays["data"][1, 2000] = np.inf
    np.savez(tmp_path / "x.npz", **arrays)
    with pytest.raises(ModelError, match=r"first at index 2000 \(t = 2.5 s\)"):
        read_time_history(tmp_path / "x.npz")


def test_unreadable_files(tmp_path):
    with pytest.raises(ModelError, match="file not found"):
        read_time_history(tmp_path / "none.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ModelError, match="not a readable .npz"):
        read_time_history(tmp_path / "junk.npz")
    (tmp_path / "x.mat").write_text("")
    with pytest.raises(ModelError, match="unknown suffix"):
        read_time_history(tmp_path / "x.mat")
    with zipfile.ZipFile(tmp_path / "pickled.npz", "w") as z:  # object array needs pickle
        z.writestr("format.npy", b"")
    with pytest.raises(ModelError):
        read_time_history(tmp_path / "pickled.npz")


@pytest.mark.parametrize(
    "edit, entry, problem",
    [
        (lambda L: L.__setitem__(0, "# something else"), "header", "first line"),
        (lambda L: L.__setitem__(2, "# units: s,m"), "units", "2 units for 3 columns"),
        (lambda L: L.__setitem__(3, "# t,y_collar,theta_collar"), "header line 4", "time_s"),
        (lambda L: L.__setitem__(10, L[10] + ",7"), "data", "not a numeric table"),
        (lambda L: L.__setitem__(1, "# metadata: [1"), "metadata", "not valid JSON"),
    ],
)
def test_bad_csv_files(tmp_path, edit, entry, problem):
    path = write_time_history(tmp_path / "run.csv", make_record(n=50))
    lines = path.read_text().splitlines()
    edit(lines)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ModelError) as err:
        read_time_history(path)
    assert (err.value.entry, err.value.file) == (entry, str(path))
    assert problem in err.value.problem


def test_in_memory_records_are_validated_too():
    t = np.arange(10) / 10.0
    with pytest.raises(ValueError, match="units given for"):
        TimeHistory.from_channels(t, {"a": t}, {"b": "m"})
    with pytest.raises(ValueError, match="not an SI unit"):
        TimeHistory.from_channels(t, {"a": t}, {"a": "kN"})
    with pytest.raises(ValueError, match="reserved"):
        TimeHistory.from_channels(t, {"time_s": t}, {"time_s": "s"})
    with pytest.raises(ValueError, match="name must match"):
        TimeHistory.from_channels(t, {"a,b": t}, {"a,b": "m"})
    with pytest.raises(ValueError, match="JSON"):
        TimeHistory.from_channels(t, {"a": t}, {"a": "m"}, {"x": float("nan")})
    with pytest.raises(KeyError, match="channels: a"):
        TimeHistory.from_channels(t, {"a": t}, {"a": "m"}).channel("b")
    with pytest.raises(ValueError, match="unknown suffix"):
        write_time_history("x.txt", TimeHistory.from_channels(t, {"a": t}, {"a": "m"}))
