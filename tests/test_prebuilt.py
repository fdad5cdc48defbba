"""The compiled kernels built ahead of time (core.prebuilt): numba's kernels bit for bit, loaded without numba,
guarded against arguments they were not built for, and numba's kernels wherever they cannot be built."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import threading
import time
import zlib
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from degcli.core import engines, prebuilt
from degcli.core.cycles import rate_shapes

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "configs" / "vhb4910_viscoelastic.toml"
sys.path.insert(0, str(Path(__file__).parent))
from test_engines import _outputs, _random_batch  # noqa: E402

from degcli.core import compiled  # noqa: E402 (imported here, where numba caches by default: see _fake_builds)

LOAD = prebuilt._load  # (the stand-in builds replace it)


@pytest.fixture(autouse=True)
def _default_settings(monkeypatch):
    """As a machine is by default: none of the settings that choose numba's kernels (tests set them)."""
    for key in list(os.environ):
        if key == "DEG_PREBUILT" or (key.startswith("NUMBA_") and key not in prebuilt.NEUTRAL_NUMBA_SETTINGS):
            monkeypatch.delenv(key)


@pytest.fixture
def extension():
    """The extension as the compiled engine loads it (built by the first test that needs it); skipped where this
    machine cannot build it."""
    loaded = prebuilt.kernels()
    if not isinstance(loaded, prebuilt.Guarded):
        pytest.skip("no extension built here: " + _why())
    return loaded


def _why() -> str:
    failed = prebuilt._beside(prebuilt.extension_path(), ".failed")
    return failed.read_text() if failed.exists() else "an unwritable cache, or a frozen application"


def _runs_with(kernels, monkeypatch, mode, shape, n, seed):
    monkeypatch.setattr(prebuilt, "_loaded", kernels)
    membrane, spec = _random_batch(mode, n, seed=seed)
    if mode == "uniaxial":
        spec = replace(spec, lambda_min=np.full(n, 2.5), lambda_m=np.linspace(3.5, 4.5, n))
    with engines.using("compiled"):
        return _outputs(rate_shapes()[shape].run(membrane, spec, steps=40))


@pytest.mark.parametrize("mode, shapes", [("equibiaxial", sorted(rate_shapes())), ("pure_shear", ["seed", "constant_voltage"]),
                                          ("uniaxial", ["seed"])])
def test_the_prebuilt_kernels_are_numbas_bit_for_bit(extension, monkeypatch, mode, shapes):
    """Every output of cycles in time, by the extension and by numba's kernels: the same LLVM code from the same
    kernels, so the same numbers to the last bit (leakage, force control, corners and events among them)."""
    for shape in shapes:
        seed = zlib.crc32(f"{shape} {mode} prebuilt".encode())
        n = 3 if mode == "uniaxial" else 5
        a = _runs_with(extension, monkeypatch, mode, shape, n, seed)
        b = _runs_with(compiled, monkeypatch, mode, shape, n, seed)
        assert a.keys() == b.keys()
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=f"{shape} {mode}: {key}")


def test_the_entry_points_are_built_with_the_types_numba_compiles_them_for(monkeypatch):
    """ENTRY_POINTS is what core.stepping calls: each entry point's signature is among those numba compiled for it
    in runs of every leg kind (open circuits with leakage and events, from the ramp's series and the steps', the edge with corners, the steady state)."""
    from numba import types

    from degcli.core import rate

    for mode, shape in [("equibiaxial", "seed"), ("pure_shear", "seed"), ("equibiaxial", "constant_field")]:
        _runs_with(compiled, monkeypatch, mode, shape, 3, 5)
    monkeypatch.setattr(rate, "RAMP_SERIES_NODES", (4,))  # (a ramp's series that does not converge: a step's instead)
    _runs_with(compiled, monkeypatch, "equibiaxial", "seed", 3, 5)
    for entry, (result, *args) in prebuilt.ENTRY_POINTS.items():
        wanted = tuple(prebuilt._numba_type(a, types) for a in args)
        assert wanted in [tuple(s) for s in getattr(compiled, entry).signatures], entry
        assert getattr(compiled, entry).nopython_signatures[0].return_type == prebuilt._numba_type(result, types)


def test_a_prebuilt_kernel_refuses_arguments_it_was_not_built_for(extension):
    """The extension would misread a non-contiguous array and crash on a float32 one: the guard says which
    argument is wrong instead, and a right call runs."""
    m = 3
    areal, one = np.ones((4, 5, m)), np.ones(m)
    Dst, D_ends = np.empty((4, 5, m)), np.empty((5, m))
    extension.leak(areal, one, one, one, one, one * 0.01, Dst, D_ends)
    assert np.all(np.isfinite(D_ends))
    wrong = {
        "not C-contiguous": (np.ones((4, 5, 2 * m))[:, :, ::2], "argument 0 must be a C-contiguous 3-d float64 "
                                                                "array, got a 3-d float64 array (not C-contiguous)"),
        "float32": (areal.astype(np.float32), "got a 3-d float32 array"),
        "2-d": (areal[0], "got a 2-d float64 array"),
        "a list": (areal.tolist(), "got list"),
        "a subclass": (areal.view(np.memmap), "got a 3-d float64 memmap"),
    }
    for what, (bad, message) in wrong.items():
        with pytest.raises(TypeError, match=message.replace("(", r"\(").replace(")", r"\)")):
            extension.leak(bad, one, one, one, one, one * 0.01, Dst, D_ends)
    extension.leak(_read_only(areal), one, one, one, one, one * 0.01, Dst, D_ends)  # (read, never written: as numba)
    with pytest.raises(TypeError, match=r"argument 7 must be a C-contiguous, writable 2-d float64 array, got a 2-d "
                                        r"float64 array \(read-only\)"):
        extension.leak(areal, one, one, one, one, one * 0.01, Dst, _read_only(D_ends))
    with pytest.raises(TypeError, match=r"leak\(\) missing 1 required positional argument: 'a7'"):
        extension.leak(areal, one, one, one, one, one * 0.01, Dst)
    e = np.zeros((1, m))
    with pytest.raises(TypeError, match="flow: argument 5 must be a bool, got int"):
        extension.flow(np.zeros((2, 5, m)), e + 1, e + 1, e, one, 1, np.empty((0, 5, 1, m)), np.empty((3, 1, m)),
                       np.ones((1, m)), np.empty((0, 5, m)), np.empty((0, 5, m)))


def _fake_builds(monkeypatch, tmp_path, status=0, why=""):
    """A cache in tmp_path whose builds are stand-ins: each writes a file (status 0) or fails with ``status``. (The
    folder is patched, not NUMBA_CACHE_DIR: numba fixes its kernels' cache where they are first imported.)"""
    monkeypatch.setattr(prebuilt, "_directory", lambda: tmp_path / "degcli")
    monkeypatch.setattr(prebuilt, "_loaded", None)
    monkeypatch.setattr(prebuilt, "_load", lambda path: SimpleNamespace(**dict.fromkeys(prebuilt.ENTRY_POINTS, print)))
    calls = []

    def build(path):
        calls.append(path)
        if status:
            return status, why
        path.write_text("built")
        prebuilt._beside(path, ".ok").write_text(str(path.stat().st_size))
        return 0, ""

    monkeypatch.setattr(prebuilt, "_build_apart", build)
    return calls


def _read_only(a):
    a = a.copy()
    a.flags.writeable = False
    return a


def test_where_the_toolchain_fails_numbas_kernels_run_until_it_changes(tmp_path, monkeypatch, caplog):
    calls = _fake_builds(monkeypatch, tmp_path, prebuilt.BUILD_FAILED, "RuntimeError: no C compiler")
    assert prebuilt.kernels() is compiled
    building, failing = (r.getMessage() for r in caplog.records)
    failed = prebuilt._beside(prebuilt.extension_path(), ".failed")
    assert building == "deg: building the compiled kernels for this machine, once (about a minute)"
    assert failing == ("deg: the compiled kernels could not be built ahead of time (RuntimeError: no C compiler); "
                       f"numba compiles them in each process instead (recorded in {failed}: delete it to try again)")
    assert failed.read_text() == f"{prebuilt._toolchain()}\nRuntimeError: no C compiler\n" and len(calls) == 1
    monkeypatch.setattr(prebuilt, "_loaded", None)
    assert prebuilt.kernels() is compiled and len(calls) == 1  # (recorded: not tried again)
    monkeypatch.setattr(prebuilt, "_loaded", None)
    monkeypatch.setenv("CC", "another-compiler")  # another toolchain: tried again
    assert prebuilt.kernels() is compiled and len(calls) == 2


def test_a_build_stopped_by_ctrl_c_stops_the_caller_and_records_nothing(tmp_path, monkeypatch):
    """Ctrl-C reaches the build's process too: the thread that waited for it stops at once (not on numba's minute
    of compiling instead: a sweep's worker threads see no KeyboardInterrupt of their own)."""
    calls = _fake_builds(monkeypatch, tmp_path, prebuilt.INTERRUPTED, "")
    with pytest.raises(KeyboardInterrupt):
        prebuilt.kernels()
    assert prebuilt._loaded is None and not prebuilt._beside(prebuilt.extension_path(), ".failed").exists()
    with pytest.raises(KeyboardInterrupt):
        prebuilt.kernels()
    assert len(calls) == 2


@pytest.mark.parametrize("status", [1, -9])
def test_a_build_that_failed_otherwise_is_tried_again(tmp_path, monkeypatch, caplog, status):
    """Killed, out of memory, a full disk, the sources edited meanwhile: not the build's own failure, so nothing is
    recorded."""
    calls = _fake_builds(monkeypatch, tmp_path, status, "MemoryError: ")
    assert prebuilt.kernels() is compiled
    assert caplog.records[-1].getMessage().endswith("(MemoryError: ); numba compiles them in each process instead")
    assert not prebuilt._beside(prebuilt.extension_path(), ".failed").exists()
    monkeypatch.setattr(prebuilt, "_loaded", None)
    prebuilt.kernels()
    assert len(calls) == 2


def test_a_build_clears_this_installations_old_builds_and_no_others(tmp_path, monkeypatch):
    """Builds of this installation from other sources go, and their locks no process holds; another installation's
    (another Python, another checkout, another numba sharing the folder) stay, as does a build folder in use; one a
    killed build left an hour ago goes. A build that is there is loaded, not built again."""
    fcntl = pytest.importorskip("fcntl")
    calls = _fake_builds(monkeypatch, tmp_path)
    directory = tmp_path / "degcli"
    directory.mkdir()
    mine, theirs = f"_deg_kernels_{prebuilt.installation()}_", "_deg_kernels_0123456789ab_"
    suffix = prebuilt.extension_path().name[len(prebuilt.module_name()):]
    old = [directory / f"{mine}000000000000{end}" for end in (suffix, ".ok", ".failed", ".lock")]
    held = directory / f"{mine}111111111111.lock"
    kept = [held] + [directory / f"{theirs}000000000000{end}" for end in (suffix, ".ok", ".failed", ".lock")]
    for f in old + kept:
        f.write_text("old")
    abandoned, running = directory / ".build-killed", directory / ".build-running"
    abandoned.mkdir(), running.mkdir()
    os.utime(abandoned, (0, time.time() - 2 * prebuilt.ABANDONED_S))
    path = prebuilt.extension_path()
    assert path.parent == directory and path.name.startswith(prebuilt.module_name())
    with open(held) as holding:  # (another process building those sources)
        fcntl.flock(holding, fcntl.LOCK_EX)
        assert isinstance(prebuilt.kernels(), prebuilt.Guarded) and calls == [path]
    assert not any(f.exists() for f in old) and all(f.exists() for f in kept)
    assert not abandoned.exists() and running.exists()
    monkeypatch.setattr(prebuilt, "_loaded", None)
    prebuilt.kernels()
    assert calls == [path]  # (there already)


def test_a_damaged_build_is_built_again_and_one_that_does_not_load_is_recorded(tmp_path, monkeypatch, caplog):
    """A file shorter than it was written is built again; a whole one that does not load (a cache the system will not
    run code from, say) is recorded as a failed build: numba's kernels, with no build and no load tried again, each
    process, until the toolchain changes."""
    calls = _fake_builds(monkeypatch, tmp_path)
    path = prebuilt.extension_path()
    path.parent.mkdir(parents=True)
    path.write_text("cut short")
    prebuilt._beside(path, ".ok").write_text("1127144")  # (the size it was written with)
    assert isinstance(prebuilt.kernels(), prebuilt.Guarded) and calls == [path]  # incomplete: built again
    loads = []
    monkeypatch.setattr(prebuilt, "_load", lambda p: (loads.append(p), LOAD(p))[1])
    for _ in range(2):
        monkeypatch.setattr(prebuilt, "_loaded", None)
        assert prebuilt.kernels() is compiled
    assert len(loads) == 1 and calls == [path]
    assert "do not load" in caplog.records[-1].getMessage() and not prebuilt._complete(path)
    assert prebuilt._beside(path, ".failed").read_text().startswith(prebuilt._toolchain() + "\nit does not load: ")


def test_a_frozen_application_runs_numbas_kernels(monkeypatch):
    monkeypatch.setattr(prebuilt, "_loaded", None)
    monkeypatch.setattr(sys, "frozen", True, raising=False)
    assert prebuilt.kernels() is compiled


def test_the_extension_is_named_by_what_it_is_built_from(monkeypatch):
    name = prebuilt.module_name()
    assert re.fullmatch(r"_deg_kernels_[0-9a-f]{12}_[0-9a-f]{12}", name) and name == prebuilt.module_name()
    monkeypatch.setattr(prebuilt, "_processor", lambda: "another processor")
    assert prebuilt.module_name().rsplit("_", 1)[0] != name.rsplit("_", 1)[0]
    monkeypatch.undo()
    monkeypatch.setattr(prebuilt, "SOURCES", prebuilt.SOURCES[:-1])
    assert prebuilt.module_name().rsplit("_", 1)[0] == name.rsplit("_", 1)[0] and prebuilt.module_name() != name


@pytest.mark.parametrize("setting", ["DEG_PREBUILT=0", "DEG_PREBUILT=off", "NUMBA_BOUNDSCHECK=1", "NUMBA_OPT=0",
                                     "NUMBA_DISABLE_JIT=1"])
def test_numbas_kernels_run_when_chosen_or_numba_is_told_how_to_compile(monkeypatch, setting):
    monkeypatch.setattr(prebuilt, "_loaded", None)
    assert prebuilt.wanted()
    monkeypatch.setenv(*setting.split("="))
    assert not prebuilt.wanted() and prebuilt.kernels() is compiled


def test_the_prebuilt_kernels_release_the_gil(extension):
    """As numba's kernels (nogil): while a thread runs a kernel, the others run on. Counted only between the
    kernel's call and its return: holding the GIL, the loop would not turn in between (a switch interval of 0.1 ms
    lets it take the GIL back the moment it is let go)."""
    m = 4000
    one = np.ones(m)
    args = (np.ones((200, 5, m)), one * 3e-14, one * 4e7, one * 4e-11, one * 1e-3, one * 1e-3, np.empty((200, 5, m)),
            np.empty((201, m)))
    started, done, count = threading.Event(), threading.Event(), 0

    def work():
        started.set()
        extension.leak(*args)
        done.set()

    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-4)
    try:
        worker = threading.Thread(target=work)
        worker.start()
        started.wait()
        t0 = time.perf_counter()
        while not done.is_set():
            count += 1
        seconds = time.perf_counter() - t0
        worker.join()
    finally:
        sys.setswitchinterval(interval)
    assert seconds > 0.002 and count > 1000, (seconds, count)


@pytest.mark.parametrize("env, imported", [({}, "False"), ({"DEG_PREBUILT": "0"}, "True")])
def test_a_process_runs_compiled_without_importing_numba(extension, env, imported):
    """The extension needs numpy alone: a cycle in time by the compiled engine imports no numba (numba's kernels,
    chosen by DEG_PREBUILT=0, do)."""
    code = ("import sys; import degcli as deg; from degcli.core import prebuilt, engines; "
            f"r = deg.run_cycle(deg.load({str(EXAMPLE)!r})); assert engines.engine() == 'compiled'; "
            "print('numba' in sys.modules, type(prebuilt._loaded).__name__, round(r.harvested_J, 9))")
    base = {k: v for k, v in os.environ.items() if k not in ("DEG_ENGINE", "DEG_PREBUILT")}
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env={**base, **env})
    numba_imported, kind, harvested = proc.stdout.split()
    assert numba_imported == imported and kind == ("Guarded" if imported == "False" else "module")
    assert harvested == "0.047304244"
