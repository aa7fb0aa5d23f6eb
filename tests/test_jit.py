"""The compiled-or-numpy kernel choice (:mod:`solver._jit`): modes, the warm-cache stamp, the
background precompile, and that importing the package compiles nothing.

The two paths' answers are checked against the frozen previous solver in
``tests/test_thrust_fast.py`` (parametrized over both); here the mechanism."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from solver import _jit
from solver.paths import default_model_path
from solver.thrust import evaluate, load_thrust_bearing

ROOT = Path(__file__).resolve().parents[1]
OMEGA = 3600 * 2 * math.pi / 60


@pytest.fixture
def fresh_state(monkeypatch):
    """A clean per-process state of the module, restored afterwards."""
    monkeypatch.setattr(_jit, "_state", {"mode": None, "warm_ok": False, "child": None,
                                         "ensured": False})  # fmt: skip
    monkeypatch.delenv(_jit.ENV, raising=False)
    return _jit._state


def test_mode_from_the_environment_and_bad_values_are_named(fresh_state, monkeypatch):
    assert _jit.mode() == "compiled"  # the library default: never a silent numpy run
    monkeypatch.setenv(_jit.ENV, "NumPy")
    assert _jit.mode() == "numpy"
    monkeypatch.setenv(_jit.ENV, "fast")
    with pytest.raises(ValueError, match="SSV_JIT='fast'.*compiled, auto, numpy"):
        _jit.mode()
    with pytest.raises(ValueError, match="jit mode must be one of"):
        _jit.set_mode("llvm")
    _jit.set_mode("numpy")  # an explicit choice wins over the environment
    assert _jit.mode() == "numpy"


def test_auto_mode_runs_small_calls_on_numpy_while_a_compile_runs(fresh_state, monkeypatch):
    """Cold cache with a background compile running: one state (29 pads) goes to numpy, a
    dataset chunk (8 states, 232 pads) waits for the compiled kernels; once the child has
    ended without a warm cache the compiled path is taken (compiled here, as before)."""

    class Child:
        code = None

        def poll(self):
            return self.code

    child = Child()
    fresh_state.update(mode="auto", child=child)
    monkeypatch.setattr(_jit, "loaded", lambda: False)
    monkeypatch.setattr(_jit, "cache_warm", lambda: False)
    ensured = []
    monkeypatch.setattr(_jit, "_ensure_compiled", lambda: ensured.append(1))
    assert _jit.use_compiled(29) is False
    assert _jit.use_compiled(_jit.NUMPY_MAX_PADS) is False
    assert ensured == []
    assert _jit.use_compiled(232) is True and ensured == [1]
    child.code = 1  # the compile failed: no numpy forever, compile in the process
    assert _jit.use_compiled(29) is True
    monkeypatch.setattr(_jit, "cache_warm", lambda: True)
    child.code = None
    assert _jit.use_compiled(29) is True  # warm cache: the compiled kernels at once


def test_numpy_mode_never_touches_the_compiled_kernels(fresh_state, monkeypatch):
    fresh_state["mode"] = "numpy"
    monkeypatch.setattr(_jit, "_ensure_compiled", lambda: pytest.fail("compiled path taken"))
    spec = load_thrust_bearing(default_model_path())
    r = evaluate(spec, [-30e-6, 4e-5, -2e-5, 0.02, 0.0, 0.01], OMEGA)
    assert r.status == "ok" and r.fy_n > 0  # the direct film pushes +y at y < 0
    assert _jit.warm_in_background() is False  # numpy mode: nothing to compile


def test_stamp_matches_only_its_own_sources_and_toolchain(fresh_state, monkeypatch, tmp_path):
    """The stamp written by :func:`warm` reads as warm; a changed kernel source (size or
    mtime, numba's own invalidation keys) or another numba version reads as cold."""
    monkeypatch.setattr(_jit, "cache_dir", lambda: tmp_path)
    assert not _jit.cache_warm()
    times = _jit.warm()  # in this test process the kernels are loaded: no compilation
    assert set(times) >= {"newton (cold)", "film sensitivities"}
    assert _jit.cache_warm()
    stamp = json.loads((tmp_path / _jit.STAMP_NAME).read_text())
    assert stamp == _jit._key()
    fresh_state["warm_ok"] = False
    stamp["sources"]["solver/thrust/pad.py"][1] += 1
    (tmp_path / _jit.STAMP_NAME).write_text(json.dumps(stamp))
    assert not _jit.cache_warm()
    stamp = _jit._key() | {"numba": "0.0.0"}
    (tmp_path / _jit.STAMP_NAME).write_text(json.dumps(stamp))
    assert not _jit.cache_warm()


def test_importing_the_package_compiles_and_starts_nothing():
    code = textwrap.dedent("""
        import json, sys
        import solver, solver._jit, solver.thrust
        from solver import _jit
        print(json.dumps({"child": _jit._state["child"] is not None,
                          "numba_kernels_loaded": _jit.loaded(), "mode": _jit.mode()}))
    """)
    env = {k: v for k, v in os.environ.items() if k != _jit.ENV}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT, env=env)  # fmt: skip
    assert json.loads(out.stdout) == {"child": False, "numba_kernels_loaded": False,
                                      "mode": "compiled"}  # fmt: skip


@pytest.mark.slow
def test_background_precompile_fills_a_cold_cache_while_numpy_answers(tmp_path):
    """A fresh cache: the hook starts the compile subprocess and returns; evaluations run on
    numpy meanwhile (the kernels are not loaded) and give the forces of the compiled
    kernels; after the subprocess the cache is warm (a stale cache file removed) and the
    next evaluation runs compiled with the same forces (1e-9). Slow: one full compilation
    (tens of seconds of CPU)."""
    code = textwrap.dedent("""
        import json, math
        from solver import _jit
        from solver.paths import default_model_path
        from solver.thrust import evaluate, load_thrust_bearing
        spec = load_thrust_bearing(default_model_path())
        om = 3600 * 2 * math.pi / 60
        q = [2e-5, -6e-5, 3e-5, -0.05, 0.02, 0.0]
        # a cache file of an older kernel source (numba would load it after an edit of
        # an inlined dependency): the warm-up starts from an empty cache
        stale = _jit.cache_dir() / "pad._newton_kernel-1.py311.nbi"
        stale.parent.mkdir(parents=True, exist_ok=True)
        stale.write_bytes(b"stale")
        out = {"started": _jit.warm_in_background(), "mode": _jit.mode()}
        out["numpy_fy"] = evaluate(spec, q, om).fy_n
        out["loaded_during"] = _jit.loaded()
        out["warm"] = _jit.wait(1500)
        out["compiled_fy"] = evaluate(spec, q, om).fy_n
        out["loaded_after"] = _jit.loaded()
        out["stale_left"] = stale.exists()
        print(json.dumps(out))
    """)
    env = {k: v for k, v in os.environ.items() if k != _jit.ENV}
    env["NUMBA_CACHE_DIR"] = str(tmp_path / "numba")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, cwd=ROOT, env=env, timeout=1800)  # fmt: skip
    r = json.loads(out.stdout)
    assert r["started"] and r["mode"] == "auto" and r["warm"]
    assert not r["loaded_during"] and r["loaded_after"] and not r["stale_left"]
    assert r["compiled_fy"] == pytest.approx(r["numpy_fy"], rel=1e-9)
    assert list((tmp_path / "numba").rglob(_jit.STAMP_NAME))
    ref = evaluate(load_thrust_bearing(default_model_path()), [2e-5, -6e-5, 3e-5, -0.05, 0.02,
                                                                0.0], OMEGA)  # fmt: skip
    assert np.isclose(r["compiled_fy"], ref.fy_n, rtol=1e-9)


@pytest.mark.parametrize("module, small", [("similarity", 29), ("interpolator", 1), ("ann", 1)])
def test_kernel_switch_follows_the_jit_mode_and_small_calls_never_wait(monkeypatch, module,
                                                                       small):  # fmt: skip
    """:class:`solver._jit.KernelSwitch` of each force model with a compiled kernel:
    ``use_compiled(None)`` follows the mode; in ``auto`` with the kernel not loaded and the
    cache cold, a small call (one state: 29 pads / 1 state) runs on numpy while the
    background precompile runs (started once), a large batch waits for the kernel, a
    precompile that ended without a warm cache compiles here, a warm cache loads it; an
    explicit flag wins and a bad one is named."""
    import importlib

    mod = importlib.import_module(f"solver.forces.{module}")
    sw = mod._SWITCH

    class Child:
        code = None

        def poll(self):
            return self.code

    child = Child()
    started = []
    monkeypatch.setattr(sw, "flag", None)
    monkeypatch.setattr(sw, "ready", lambda: False)
    monkeypatch.setattr(sw, "warming", [])
    monkeypatch.setattr(sw, "errors", [])
    monkeypatch.setattr(_jit, "_state", dict(_jit._state, child=None))
    monkeypatch.setattr(_jit, "cache_warm", lambda: False)

    def start():
        started.append(1)
        _jit._state["child"] = child
        return True

    monkeypatch.setattr(_jit, "warm_in_background", start)
    big = _jit.NUMPY_MAX_PADS + 1
    for mode, one, batch in (("numpy", False, False), ("compiled", True, True),
                             ("auto", False, True)):  # fmt: skip
        monkeypatch.setattr(_jit, "mode", lambda mode=mode: mode)
        assert mod._compiled_now(small) is one and mod._compiled_now(big) is batch, mode
    assert started == [1] and mod._compiled_now(small) is False  # started once, still running
    child.code = 1  # it ended without a warm cache: compile here
    assert mod._compiled_now(small) is True
    monkeypatch.setattr(_jit, "cache_warm", lambda: True)
    _jit._state["child"] = None
    assert mod._compiled_now(small) is True  # warm: load now
    mod.use_compiled(False)
    assert mod._compiled_now(big) is False
    with pytest.raises(ValueError, match="True, False or None"):
        mod.use_compiled("yes")
