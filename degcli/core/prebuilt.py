"""The compiled engine's kernels built ahead of time: an extension module a process loads in a few milliseconds,
without importing numba.

numba's kernels (``core.compiled``, cached on disk) cost every process about 0.6 s before its first cycle:
importing numba (and the scipy.linalg it imports to look for BLAS), then its typing and lowering registries,
then each cached kernel. That is more than one design in time takes with the numpy engine, so a command that
runs one cycle was slower compiled. Built ahead of time (numba.pycc) from the same kernels, the entry points
``core.stepping`` calls are one extension module that needs numpy alone.

- **Built once**, by the first process that needs the kernels, in a process of its own (the same Python,
  isolated, on this process's module path), with numba's cache empty (numba checks its cache against
  ``compiled.py`` alone, not the constants it imports) and none of the environment's numba settings: from
  the sources on disk as they are. About a minute.
- **Where numba caches** (``NUMBA_CACHE_DIR``, else beside this file's ``__pycache__`` where it can be written,
  else the user's cache directory), named ``_deg_kernels_<installation>_<sources>``: hashes of this package's
  place, numba's, llvmlite's and numpy's installations, the Python and the processor (its instructions are
  this machine's), then of the kernels' sources. Builds of other installations sharing the directory are left
  alone; this one's from older sources are removed. A build is loaded only once complete (its size recorded
  after it was synced and renamed into place).
- **Where it cannot be built or loaded** (no C compiler, no setuptools, a cache the system will not run code
  from) numba's just-in-time kernels run instead, bit for bit the same. Why is recorded beside it with the
  toolchain it was tried with (the compilers distutils uses, Python's headers, setuptools), and it is tried
  again once that changes or the record is deleted. A build that failed for reasons of its own moment (Ctrl-C,
  killed, out of memory, a full disk, the sources edited meanwhile) is not recorded. numba's kernels also run
  with ``DEG_PREBUILT=0`` in the environment, with any numba setting that changes what it compiles
  (``NUMBA_DISABLE_JIT``, ``NUMBA_BOUNDSCHECK``, ``NUMBA_OPT``, ...), and in a frozen or embedded application.
- **Guarded.** An extension's function reads its arguments as the types it was built for, whatever they are
  (a non-contiguous array is misread; a float32 one crashes the process). So each is called through a check of
  every argument against :data:`ENTRY_POINTS` (TypeError naming the argument), as numba's dispatch would.
- **Without the GIL**, as numba's kernels (``nogil``): threads step designs side by side.

Every entry point is built with one signature, the one ``core.stepping`` calls it with: C-contiguous arrays
(a test checks the table against what numba compiles in a run).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import json
import os
import platform
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

#: Each entry point of ``core.compiled`` that ``core.stepping`` calls: its result, then each argument, as
#: "f8" / "i8" / "b1" (a float, an int, a bool) or "f8[k]" (a C-contiguous k-dimensional array of that dtype),
#: with "!" where the kernel writes into it (it must be writable).
ENTRY_POINTS = {
    "flow": ("void", "f8[3]", "f8[2]", "f8[2]", "f8[2]", "f8[1]", "b1",
             "f8[4]!", "f8[3]!", "f8[2]!", "f8[3]!", "f8[3]!"),
    "paired_flow": ("void", "f8[3]", "f8[3]", "f8[2]", "f8[2]", "f8[1]", "f8[4]!", "f8[3]!"),
    "leak": ("void", "f8[3]", "f8[1]", "f8[1]", "f8[1]", "f8[1]", "f8[1]", "f8[3]!", "f8[2]!"),
    # (the problems: paired, tau, G, leaking, sigma_0, field_scale, eps; the series: rate.StepSeries.kernel_arrays)
    "step_roots": ("void", "f8[1]", "f8[1]", "f8[1]", "f8", "f8[2]",
                   "b1", "f8[2]", "f8[2]", "b1[1]", "f8[1]", "f8[1]", "f8[1]",
                   "f8[1]", "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[3]", "f8[3]", "f8[3]", "i8[2]",
                   "f8[1]!", "i8[1]!"),
    "held": ("void", "f8[3]", "f8[3]", "f8[3]", "f8[3]", "f8[3]", "f8[1]", "f8[2]", "f8[1]", "f8[2]", "f8[2]",
             "f8[1]", "f8[1]", "f8[1]", "f8[2]", "f8[2]", "f8[3]!", "f8[2]!", "f8[2]!", "f8[2]!"),
    "march": ("void", "f8[3]", "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[1]", "f8[3]!", "f8[3]!", "f8[3]!",
              "f8[2]!"),
    "stage_integrals": ("void", "f8[3]", "f8[3]", "f8[3]", "f8[3]", "f8[3]", "f8[3]", "f8[1]", "f8[1]", "b1", "f8[1]",
                        "f8[1]", "f8[1]", "f8[3]!"),
    "series_coefficients": ("void", "f8[2]", "f8[3]", "f8[3]!"),
    "open_circuit_end": ("void", "f8[3]", "f8[3]", "f8[3]", "f8[1]", "f8[1]", "f8", "f8[2]", "f8[1]",
                         "b1", "f8[2]", "f8[2]", "b1[1]", "f8[1]", "f8[1]", "f8[1]",
                         "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[3]", "f8[3]", "f8[3]", "i8[2]",
                         "i8[1]!", "f8[1]!", "i8[1]!", "b1[1]!"),
    "steady_state": ("(i8, i8)", "f8[4]", "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8", "i8", "i8",
                     "f8[2]!", "b1[1]!", "f8[1]!", "f8[2]!"),
    "split_steps": ("void", "f8[1]", "f8[1]", "f8[1]", "f8[2]", "f8[1]", "i8[1]", "i8[1]", "i8",
                    "b1", "f8[2]", "f8[2]", "b1[1]", "f8[1]", "f8[1]", "f8[1]",
                    "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[3]", "f8[3]", "f8[3]", "i8[2]",
                    "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[2]!", "f8[2]!", "f8[1]!", "f8"),
}

#: what the extension is built from, beside numba's and numpy's installations (this directory's files)
SOURCES = ("compiled.py", "integrate.py", "prebuilt.py")
_DTYPES = {"f8": np.dtype(np.float64), "i8": np.dtype(np.int64), "b1": np.dtype(np.bool_)}
_SCALARS = {"f8": float, "i8": int, "b1": bool}


#: numba settings that leave what it compiles as it is (any other NUMBA_* variable: numba's own kernels run)
NEUTRAL_NUMBA_SETTINGS = frozenset({"NUMBA_CACHE_DIR", "NUMBA_NUM_THREADS", "NUMBA_THREADING_LAYER",
                                    "NUMBA_THREADING_LAYER_PRIORITY", "NUMBA_COLOR_SCHEME", "NUMBA_WARNINGS",
                                    "NUMBA_DISABLE_PERFORMANCE_WARNINGS", "NUMBA_DISABLE_ERROR_MESSAGE_HIGHLIGHTING"})
#: the build's exit statuses: it failed (recorded), or was interrupted (Ctrl-C); any other failure (killed, out of
#: memory, a full disk) is tried again next time
BUILD_FAILED, INTERRUPTED = 2, 130
#: the free space below which a failed build is put down to the disk, not recorded [bytes]
LOW_DISK_BYTES = 64 * 2**20
#: the longest a build may take [s]
BUILD_TIMEOUT_S = 3600.0
#: a build directory older than this was left by a build that was killed [s]
ABANDONED_S = 3600.0
_loaded = None
_deciding = threading.Lock()


def kernels():
    """The kernels the compiled engine calls (``core.compiled``'s entry points): the extension built ahead of time
    where it is built or can be, else ``core.compiled`` itself (numba's). Decided once a process."""
    global _loaded
    if _loaded is None:
        with _deciding:  # (threads of one process: one decides, once)
            if _loaded is None:
                found = _prebuilt() if wanted() else None
                if found is None:
                    from . import compiled

                    found = compiled
                _loaded = found
    return _loaded


def wanted() -> bool:
    """Whether the kernels built ahead of time are to run: not with ``DEG_PREBUILT=0``, nor with a numba setting
    that changes what numba compiles (those are for numba's kernels)."""
    if os.environ.get("DEG_PREBUILT", "1").strip().lower() in ("0", "false", "no", "off"):
        return False
    return not any(k.startswith("NUMBA_") and k not in NEUTRAL_NUMBA_SETTINGS for k in os.environ)


def extension_path() -> Path:
    """Where this installation's extension of these sources is (or would be) built."""
    return _directory() / f"{module_name()}{importlib.machinery.EXTENSION_SUFFIXES[0]}"


def module_name() -> str:
    """The extension's module name: ``_deg_kernels_<installation>_<sources>`` (:func:`installation`)."""
    here = Path(__file__).parent
    sources = hashlib.sha256(b"".join((here / name).read_bytes() for name in SOURCES)).hexdigest()[:12]
    return f"_deg_kernels_{installation()}_{sources}"


def installation() -> str:
    """A hash of what the extension is built with and for: this package's place, numba's, llvmlite's and numpy's
    installations (a reinstall or an upgrade changes their files), the Python and the processor."""
    h = hashlib.sha256(f"{Path(__file__).resolve().parent} {sys.version} {sys.executable} {platform.machine()} "
                       f"{np.__version__} {_processor()}".encode())
    for package in ("numba", "llvmlite"):
        origin = importlib.util.find_spec(package).origin
        st = os.stat(origin)
        h.update(f"{origin} {st.st_size} {st.st_mtime_ns}".encode())
    st = os.stat(np.__file__)
    h.update(f"{st.st_size} {st.st_mtime_ns}".encode())
    return h.hexdigest()[:12]


def _processor() -> str:
    """This processor's model and instruction sets: the first processor's block of /proc/cpuinfo, else (not
    Linux) LLVM's view of the host, which the build targets."""
    try:
        with open("/proc/cpuinfo") as f:
            block = []
            for line in f:
                if not line.strip():
                    break
                if line.startswith(("model name", "flags", "Features", "CPU implementer", "CPU part")):
                    block.append(line)
        if block:
            return "".join(block)
    except OSError:
        pass
    import llvmlite.binding as llvm  # (about 50 ms: only where the system does not say)

    return f"{llvm.get_host_cpu_name()} {llvm.get_host_cpu_features().flatten()}"


def _directory() -> Path:
    if os.environ.get("NUMBA_CACHE_DIR"):
        return Path(os.environ["NUMBA_CACHE_DIR"]) / "degcli"
    beside = Path(__file__).parent / "__pycache__"
    try:
        beside.mkdir(exist_ok=True)
        if os.access(beside, os.W_OK):
            return beside
    except OSError:
        pass
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "degcli"


def _name(path: Path) -> str:
    """The module name of the build at ``path`` (its file name without the extension's suffix)."""
    return path.name.split(".")[0]


def _beside(path: Path, suffix: str) -> Path:
    """The file of the build at ``path`` with this suffix: ``.ok`` (its size: it is complete), ``.failed``
    (why it could not be built, and with what), ``.lock``."""
    return path.with_name(_name(path) + suffix)


def _prebuilt():
    """The guarded extension, built first if it is not; None where it cannot be (or is not to be)."""
    if getattr(sys, "frozen", False) or not Path(__file__).is_file() or not _is_python(sys.executable):
        return None  # (a frozen or embedded application, sources in a zip: nothing to build with)
    try:
        path = extension_path()
        if _failed_here(path):
            return None
        if not _complete(path):
            path.parent.mkdir(parents=True, exist_ok=True)
            _build_once(path)
            if not _complete(path):
                return None
    except OSError as exc:  # (an unwritable cache, a full disk: numba's kernels, as where the build failed)
        _fall_back(f"could not be built ahead of time ({exc})")
        return None
    try:
        return Guarded(_load(path))
    except (ImportError, OSError) as exc:  # (damaged, or this system will not load it: recorded, as a failed build)
        _record_failure(path, f"it does not load: {exc}")
        _beside(path, ".ok").unlink(missing_ok=True)  # (built again once the toolchain changes)
        _fall_back(f"at {path} do not load ({exc})", path)
        return None


def _fall_back(what: str, recorded: Path | None = None) -> None:
    """Say that numba's kernels run instead, and why (``what`` the extension did), and where it is recorded."""
    _log().warning(f"deg: the compiled kernels {what}; numba compiles them in each process instead"
                   + (f" (recorded in {_beside(recorded, '.failed')}: delete it to try again)" if recorded else ""))


def _is_python(executable: str) -> bool:
    return Path(executable or "").name.lower().startswith(("python", "pypy"))


def _complete(path: Path) -> bool:
    """Whether the build at ``path`` is there whole (the size it was written with)."""
    try:
        return path.stat().st_size == int(_beside(path, ".ok").read_text())
    except (OSError, ValueError):
        return False


def _toolchain() -> str:
    """What a build is tried with, as distutils finds it: the C and C++ compilers (CC and CXX, else those Python
    was built with) as found on the PATH, Python's headers, and setuptools. A failure recorded with another
    toolchain is tried again."""
    import sysconfig

    parts = []
    for name in ("CC", "CXX"):
        command = (os.environ.get(name) or sysconfig.get_config_var(name) or "").split()
        found = shutil.which(command[0]) if command else None
        parts.append(f"{name}={' '.join(command)} at {found} ({os.stat(found).st_mtime_ns if found else None})")
    headers = Path(sysconfig.get_paths()["include"]) / "Python.h"
    return (f"toolchain: {'; '.join(parts)}; Python.h {headers.exists()}; "
            f"setuptools {importlib.util.find_spec('setuptools') is not None}")


def _failed_here(path: Path) -> bool:
    """Whether building at ``path`` failed with this toolchain (recorded by :func:`_record_failure`)."""
    try:
        recorded = _beside(path, ".failed").read_text().splitlines()
    except OSError:
        return False
    return bool(recorded) and recorded[0] == _toolchain()


def _record_failure(path: Path, why: str) -> None:
    try:
        _beside(path, ".failed").write_text(f"{_toolchain()}\n{why}\n")
    except OSError:
        pass


def _build_once(path: Path) -> None:
    """Build unless another process has (or is building: then wait for it). A failure is recorded beside it, unless
    it was not the build's own (killed, interrupted, out of memory, a full disk): that is tried again next time."""
    with open(_beside(path, ".lock"), "a") as lock:
        try:
            import fcntl

            fcntl.flock(lock, fcntl.LOCK_EX)
        except ImportError:  # (no locks: two processes may both build; the one that finds it there keeps it)
            pass
        if _complete(path) or _failed_here(path):
            return
        _clear_stale(path)
        _log().warning("deg: building the compiled kernels for this machine, once (about a minute)")
        status, why = _build_apart(path)
        if status == 0:
            _beside(path, ".failed").unlink(missing_ok=True)
            return
        if status == INTERRUPTED:  # (Ctrl-C reached the build too: stop here, not on numba's minute instead)
            raise KeyboardInterrupt
        recorded = status == BUILD_FAILED
        if recorded:
            _record_failure(path, why)
        _fall_back(f"could not be built ahead of time ({why})", path if recorded else None)


def _clear_stale(path: Path) -> None:
    """Remove this installation's builds from other sources, and build folders a killed build left."""
    own = _name(path)
    prefix = own.rsplit("_", 1)[0] + "_"  # _deg_kernels_<installation>_
    for old in path.parent.iterdir():
        try:
            if old.name.startswith(prefix) and not old.name.startswith(own):
                if not old.name.endswith(".lock") or _unheld(old):
                    old.unlink()
            elif old.name.startswith(".build-") and time.time() - old.stat().st_mtime > ABANDONED_S:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:  # (in use elsewhere, or gone already)
            pass


def _unheld(lock: Path) -> bool:
    """Whether no process holds the lock file (where locks can be asked without waiting)."""
    try:
        import fcntl
    except ImportError:
        return False
    with open(lock, "a") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            return False
        return True


def _build_apart(path: Path) -> tuple[int, str]:
    """Build in a process of its own (:func:`build`): the same Python, isolated (``-I``: no environment's or user's
    paths) on this process's module path, without numba's settings or coverage's, in a folder beside ``path`` (its
    temporary files and numba's cache too, all removed after); then sync it, rename it into place and record its
    size. Returns (the build's exit status, why it failed: its last line)."""
    work = Path(tempfile.mkdtemp(dir=path.parent, prefix=".build-"))
    try:
        env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "COVERAGE_", "COV_CORE_"))}
        env.update(NUMBA_CACHE_DIR=str(work / "numba"), TMPDIR=str(work), TMP=str(work), TEMP=str(work))
        built = work / path.name
        code = ("import json, sys; sys.path[:] = json.loads(sys.argv[3]); "
                "from degcli.core.prebuilt import _main; _main()")
        try:
            proc = subprocess.run([sys.executable, "-I", "-c", code, str(built), _name(path), json.dumps(sys.path)],
                                  env=env, cwd=work, stdin=subprocess.DEVNULL, capture_output=True, text=True,
                                  timeout=BUILD_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            return 1, f"the build took over {BUILD_TIMEOUT_S:.0f} s"
        if proc.returncode != 0:
            lines = [x for x in re.sub(r"\x1b\[[0-9;]*m", "", proc.stderr).splitlines() if x.strip()]
            status = proc.returncode
            if status == BUILD_FAILED and shutil.disk_usage(path.parent).free < LOW_DISK_BYTES:
                status = 1  # (a full disk: not the build's failure)
            return status, lines[-1].strip() if lines else f"the build exited with {proc.returncode}"
        _sync(built)
        os.replace(built, path)
        _sync(path.parent)
        ok = _beside(path, ".ok")
        ok.write_text(str(path.stat().st_size))
        _sync(ok)
        return 0, ""
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _sync(path: Path) -> None:
    """fsync a file or a folder (a crash after the rename leaves the whole file or none)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:  # (folders cannot be synced everywhere)
        pass
    finally:
        os.close(fd)


def _log():
    """The notices of a build (a minute's wait, or numba's kernels instead): logging's, on stderr unless the
    application routes them (warnings, so they show without any logging set up)."""
    import logging

    return logging.getLogger(__name__)


def _main() -> None:  # pragma: no cover (the build's own process)
    """The build's own process (:func:`_build_apart`): argv PATH, the module name expected (the sources must not
    have changed since), the module path. Exits BUILD_FAILED with why in its last line, INTERRUPTED on Ctrl-C, 1
    where the failure is not the build's (out of memory, a full disk, the sources changed)."""
    import signal

    signal.signal(signal.SIGINT, lambda *_: os._exit(INTERRUPTED))  # (numba would turn it into a compile error)
    if module_name() != sys.argv[2]:
        print("the kernels' sources changed while they were being built", file=sys.stderr)
        raise SystemExit(1)
    try:
        build(Path(sys.argv[1]))
    except (MemoryError, OSError) as exc:  # (not the build's own: tried again next time)
        print(f"{type(exc).__name__}: {_first_line(exc)}", file=sys.stderr)
        raise SystemExit(1) from None
    except Exception as exc:  # noqa: BLE001 (the toolchain's, or the build's: recorded)
        print(f"{type(exc).__name__}: {_first_line(exc)}", file=sys.stderr)
        raise SystemExit(BUILD_FAILED) from None


def _first_line(exc: BaseException) -> str:
    lines = [x.strip() for x in str(exc).splitlines() if x.strip()]
    return lines[0] if lines else ""


def build(path: Path) -> None:  # pragma: no cover (the build's own process)
    """Build the extension of :data:`ENTRY_POINTS` at ``path`` (numba.pycc, for this processor): each entry point
    forwards to ``core.compiled``'s kernel, which keeps its own compile options, and releases the GIL (numba's
    kernels are ``nogil``; pycc's wrappers hold it unless told)."""
    import warnings

    from numba import types
    from numba.core.compiler import Option
    from numba.core.errors import NumbaPendingDeprecationWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)  # (pycc: no replacement yet)
        from numba.pycc import CC
        from numba.pycc import compiler as pycc_compiler

    from . import compiled

    class ReleasingGil(pycc_compiler.Flags):
        release_gil = Option(type=bool, default=True, doc="release the GIL inside the native function")

    pycc_compiler.Flags = ReleasingGil  # (the flags pycc compiles its exports with; this process builds only)
    cc = CC(_name(path))
    cc.target_cpu = "host"
    cc.output_dir = str(path.parent)
    cc.output_file = path.name
    for entry, (result, *args) in ENTRY_POINTS.items():
        signature = _numba_type(result, types)(*(_numba_type(a, types) for a in args))
        cc.export(entry, signature)(_forwarder(getattr(compiled, entry), len(args)))
    cc.compile()


def _spec(spec: str) -> tuple[str, int | None, bool]:
    """An argument's spec in :data:`ENTRY_POINTS` read: (its dtype's code, its dimensions or None for a scalar,
    whether the kernel writes into it)."""
    kind, _, ndim = spec.rstrip("!").partition("[")
    return kind, int(ndim[:-1]) if ndim else None, spec.endswith("!")


def _numba_type(spec: str, types):
    scalar = {"f8": types.float64, "i8": types.int64, "b1": types.boolean}
    if spec == "void":
        return types.void
    if spec.startswith("("):
        return types.Tuple([scalar[s.strip()] for s in spec.strip("()").split(",")])
    kind, ndim, _ = _spec(spec)
    return scalar[kind] if ndim is None else types.Array(scalar[kind], ndim, "C")


def _forwarder(kernel, arity: int):
    """A Python function of ``arity`` arguments that calls ``kernel`` with them (what pycc compiles: the kernel
    itself is compiled with its own options, as numba's dispatch compiles it)."""
    names = ", ".join(f"a{i}" for i in range(arity))
    namespace = {"kernel": kernel}
    exec(f"def forward({names}):\n    return kernel({names})\n", namespace)  # noqa: S102 (a fixed template)
    return namespace["forward"]


def _load(path: Path):
    name = _name(path)
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


class Guarded:
    """The extension's entry points, each checking its arguments against :data:`ENTRY_POINTS` before the call."""

    def __init__(self, module):
        self.module = module
        for entry, (_, *args) in ENTRY_POINTS.items():
            setattr(self, entry, _guard(entry, getattr(module, entry), args))


def _guard(entry: str, function, args):
    """``function`` behind a check of each argument against its spec in ``args`` (written out, one test an
    argument: a loop over the specs costs several times as much)."""
    names = [f"a{i}" for i in range(len(args))]
    lines = [f"def {entry}({', '.join(names)}):"]
    for i, a in enumerate(args):
        kind, ndim, written = _spec(a)
        if ndim is not None:
            lines.append(f"    if not (type(a{i}) is ndarray and a{i}.ndim == {ndim} and (a{i}.dtype is {kind} "
                         f"or a{i}.dtype == {kind}) and (f := a{i}.flags).c_contiguous and f.aligned"
                         f"{' and f.writeable' if written else ''}):")
        else:
            lines.append(f"    if type(a{i}) is not {_SCALARS[kind].__name__}:")
        lines.append(f"        refuse({i}, {a!r}, a{i})")
    lines.append(f"    return function({', '.join(names)})")

    def refuse(i, spec, value):
        kind, ndim, written = _spec(spec)
        wanted = (f"a C-contiguous{', writable' if written else ''} {ndim}-d {_DTYPES[kind]} array"
                  if ndim is not None else f"a {_SCALARS[kind].__name__}")
        raise TypeError(f"{entry}: argument {i} must be {wanted}, got {_kind(value)}")

    namespace = {"ndarray": np.ndarray, "function": function, "refuse": refuse, **_DTYPES}
    exec("\n".join(lines), namespace)  # noqa: S102 (a fixed template of the table's specs)
    return namespace[entry]


def _kind(a) -> str:
    if not isinstance(a, np.ndarray):
        return type(a).__name__
    flags = a.flags
    wrong = [what for what, right in (("not C-contiguous", flags.c_contiguous), ("read-only", flags.writeable),
                                      ("not aligned", flags.aligned)) if not right]
    kind = "array" if type(a) is np.ndarray else type(a).__name__
    return f"a {a.ndim}-d {a.dtype} {kind}" + (f" ({', '.join(wrong)})" if wrong else "")
