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

LOAD = prebuilt._load  # (the stand-in builds replace it)


@pytest.fixture
def extension():
    """The extension as the compiled engine loads it (built by the first test that needs it); skipped where this
    machine cannot build it."""
    loaded = prebuilt.kernels()
    if not isinstance(loaded, prebuilt.Guarded):
        pytest.skip("no extension built here: " + _why())
    return loaded


def _why() -> str:
    failed = prebuilt.extension_path().with_name(prebuilt.module_name() + ".failed")
    return failed.read_text() if failed.exists() else "DEG_PREBUILT=0 or an unwritable cache"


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
    from degcli.core import compiled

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
    in runs of every leg kind (open circuits with leakage and events, the edge with corners, the steady state)."""
    from numba import types

    from degcli.core import compiled

    for mode, shape in [("equibiaxial", "seed"), ("pure_shear", "seed"), ("equibiaxial", "constant_field")]:
        _runs_with(compiled, monkeypatch, mode, shape, 3, 5)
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
        "not C-contiguous": (np.ones((4, 5, 2 * m))[:, :, ::2], "argument 0 must be a C-contiguous, writable 3-d "
                                                                "float64 array, got a 3-d float64 array (not C-contiguous)"),
        "float32": (areal.astype(np.float32), "got a 3-d float32 array"),
        "2-d": (areal[0], "got a 2-d float64 array"),
        "a list": (areal.tolist(), "got list"),
        "read-only": (_read_only(areal), "got a 3-d float64 array (read-only)"),
        "a subclass": (areal.view(np.memmap), "got a 3-d float64 memmap"),
    }
    for what, (bad, message) in wrong.items():
        with pytest.raises(TypeError, match=message.replace("(", r"\(").replace(")", r"\)")):
            extension.leak(bad, one, one, one, one, one * 0.01, Dst, D_ends)
    with pytest.raises(TypeError, match=r"leak\(\) missing 1 required positional argument: 'a7'"):
        extension.leak(areal, one, one, one, one, one * 0.01, Dst)
    e = np.zeros((1, m))
    with pytest.raises(TypeError, match="flow: argument 5 must be a bool, got int"):
        extension.flow(np.zeros((2, 5, m)), e + 1, e + 1, e, one, 1, np.empty((0, 5, 1, m)), np.empty((3, 1, m)),
                       np.ones((1, m)), np.empty((0, 5, m)), np.empty((0, 5, m)))


def _fake_builds(monkeypatch, tmp_path, status=0, why=""):
    """A cache in tmp_path whose builds are stand-ins: each writes a file (status 0) or fails with ``status``."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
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
    from degcli.core import compiled

    calls = _fake_builds(monkeypatch, tmp_path, prebuilt.TOOLCHAIN_FAILED, "RuntimeError: no C compiler")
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


@pytest.mark.parametrize("status", [1, -9])
def test_a_build_that_failed_otherwise_is_tried_again(tmp_path, monkeypatch, caplog, status):
    """Killed, out of memory, a full disk: not the toolchain's failure, so nothing is recorded."""
    from degcli.core import compiled

    calls = _fake_builds(monkeypatch, tmp_path, status, "MemoryError: ")
    assert prebuilt.kernels() is compiled
    assert caplog.records[-1].getMessage().endswith("(MemoryError: ); numba compiles them in each process instead")
    assert not prebuilt._beside(prebuilt.extension_path(), ".failed").exists()
    monkeypatch.setattr(prebuilt, "_loaded", None)
    prebuilt.kernels()
    assert len(calls) == 2


def test_a_build_clears_this_installations_old_builds_and_no_others(tmp_path, monkeypatch):
    """Builds of this installation from other sources go (their locks stay); another installation's (another
    Python, another checkout, another numba sharing the folder) stay, as does a build folder in use; one a killed
    build left an hour ago goes. A build that is there is loaded, not built again."""
    calls = _fake_builds(monkeypatch, tmp_path)
    directory = tmp_path / "degcli"
    directory.mkdir()
    mine, theirs = f"_deg_kernels_{prebuilt.installation()}_", "_deg_kernels_0123456789ab_"
    suffix = prebuilt.extension_path().name[len(prebuilt.module_name()):]
    old = [directory / f"{mine}000000000000{end}" for end in (suffix, ".ok", ".failed")]
    kept = [directory / f"{mine}000000000000.lock"] + [directory / f"{theirs}000000000000{end}" for end in
                                                         (suffix, ".ok", ".failed", ".lock")]
    for f in old + kept:
        f.write_text("old")
    abandoned, running = directory / ".build-killed", directory / ".build-running"
    abandoned.mkdir(), running.mkdir()
    os.utime(abandoned, (0, time.time() - 2 * prebuilt.ABANDONED_S))
    path = prebuilt.extension_path()
    assert path.parent == directory and path.name.startswith(prebuilt.module_name())
    assert isinstance(prebuilt.kernels(), prebuilt.Guarded) and calls == [path]
    assert not any(f.exists() for f in old) and all(f.exists() for f in kept)
    assert not abandoned.exists() and running.exists()
    monkeypatch.setattr(prebuilt, "_loaded", None)
    prebuilt.kernels()
    assert calls == [path]  # (there already)


def test_a_damaged_build_is_built_again_and_one_that_does_not_load_set_aside(tmp_path, monkeypatch, caplog):
    from degcli.core import compiled

    calls = _fake_builds(monkeypatch, tmp_path)
    path = prebuilt.extension_path()
    path.parent.mkdir(parents=True)
    path.write_text("cut short")
    prebuilt._beside(path, ".ok").write_text("1127144")  # (the size it was written with)
    assert isinstance(prebuilt.kernels(), prebuilt.Guarded) and calls == [path]  # incomplete: built again
    monkeypatch.setattr(prebuilt, "_loaded", None)
    monkeypatch.setattr(prebuilt, "_load", LOAD)
    assert prebuilt.kernels() is compiled  # a whole file that is no extension: numba's kernels, and set aside
    assert "do not load" in caplog.records[-1].getMessage() and not prebuilt._complete(path)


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
    from degcli.core import compiled

    monkeypatch.setattr(prebuilt, "_loaded", None)
    assert prebuilt.wanted()
    monkeypatch.setenv(*setting.split("="))
    assert not prebuilt.wanted() and prebuilt.kernels() is compiled


def test_the_prebuilt_kernels_release_the_gil(extension):
    """As numba's kernels (nogil): a thread stepping designs leaves the others running."""
    m = 4000
    one = np.ones(m)
    done, count = threading.Event(), 0
    worker = threading.Thread(target=lambda: (extension.leak(np.ones((200, 5, m)), one * 3e-14, one * 4e7, one * 4e-11,
                                                             one * 1e-3, one * 1e-3, np.empty((200, 5, m)),
                                                             np.empty((201, m))), done.set()))
    worker.start()
    while not done.is_set():
        count += 1
    worker.join()
    assert count > 1000  # (holding the GIL, the loop would not run while the kernel does: a few dozen at most)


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
