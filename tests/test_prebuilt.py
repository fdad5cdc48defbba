"""The compiled kernels built ahead of time (core.prebuilt): numba's kernels bit for bit, loaded without numba,
guarded against arguments they were not built for, and numba's kernels wherever they cannot be built."""

from __future__ import annotations

import os
import subprocess
import sys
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
        "not C-contiguous": (np.ones((4, 5, 2 * m))[:, :, ::2], "argument 0 must be a C-contiguous 3-d float64 array, "
                                                                "got a 3-d float64 array (not C-contiguous)"),
        "float32": (areal.astype(np.float32), "got a 3-d float32 array"),
        "2-d": (areal[0], "got a 2-d float64 array"),
        "a list": (areal.tolist(), "got list"),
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


def test_where_the_build_fails_numbas_kernels_run_and_it_is_not_retried(tmp_path, monkeypatch, caplog):
    from degcli.core import compiled

    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    calls = []

    def no_compiler(path):
        calls.append(path)
        raise RuntimeError("no C compiler")

    monkeypatch.setattr(prebuilt, "build", no_compiler)
    monkeypatch.setattr(prebuilt, "_loaded", None)
    assert prebuilt.kernels() is compiled
    building, failing = (r.getMessage() for r in caplog.records)
    assert building == "deg: building the compiled kernels for this machine, once (about a minute)"
    assert failing.startswith("deg: the compiled kernels could not be built ahead of time (RuntimeError: no C "
                              "compiler); numba compiles them in each process instead (recorded in ")
    failed = tmp_path / "degcli" / (prebuilt.module_name() + ".failed")
    assert failed.read_text() == "RuntimeError: no C compiler\n" and len(calls) == 1
    monkeypatch.setattr(prebuilt, "_loaded", None)
    assert prebuilt.kernels() is compiled and len(calls) == 1  # (recorded: not tried again)


def test_a_new_build_replaces_the_old_ones_and_waits_for_none(tmp_path, monkeypatch):
    """A build from other sources (or another installation) is removed when this one is built; the build itself
    is written where it is named, and a build that exists is loaded, not rebuilt."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    directory = tmp_path / "degcli"
    directory.mkdir()
    stale = [directory / "_deg_kernels_0123.cpython-311-x86_64-linux-gnu.so", directory / "_deg_kernels_0123.failed"]
    for f in stale:
        f.write_text("old")
    built = []
    monkeypatch.setattr(prebuilt, "build", lambda path: (built.append(path), path.write_text("new")))
    monkeypatch.setattr(prebuilt, "_load", lambda path: SimpleNamespace(**dict.fromkeys(prebuilt.ENTRY_POINTS, print)))
    path = prebuilt.extension_path()
    assert path.parent == directory and path.name.startswith(prebuilt.module_name())
    assert isinstance(prebuilt._prebuilt(), prebuilt.Guarded) and built == [path]
    assert not any(f.exists() for f in stale) and path.read_text() == "new"
    prebuilt._prebuilt()
    assert built == [path]  # (there already)


def test_the_extension_is_named_by_what_it_is_built_from(monkeypatch):
    name = prebuilt.module_name()
    assert name.startswith("_deg_kernels_") and name == prebuilt.module_name()
    monkeypatch.setattr(prebuilt, "_processor", lambda: "another processor")
    assert prebuilt.module_name() != name
    monkeypatch.undo()
    monkeypatch.setattr(prebuilt, "SOURCES", prebuilt.SOURCES[:-1])
    assert prebuilt.module_name() != name


def test_deg_prebuilt_0_chooses_numbas_kernels(monkeypatch):
    from degcli.core import compiled

    monkeypatch.setenv("DEG_PREBUILT", "0")
    monkeypatch.setattr(prebuilt, "_loaded", None)
    assert prebuilt.kernels() is compiled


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
