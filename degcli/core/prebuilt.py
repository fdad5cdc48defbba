"""The compiled engine's kernels built ahead of time: an extension module a process loads in a millisecond,
without importing numba.

numba's kernels (``core.compiled``, cached on disk) cost every process about 0.6 s before its first cycle:
importing numba (and the scipy.linalg it imports to look for BLAS), then its typing and lowering registries,
then each cached kernel. That is more than one design in time takes with the numpy engine, so a command that
runs one cycle was slower compiled. Built ahead of time (numba.pycc) from the same kernels, the entry points
``core.stepping`` calls are one extension module that needs numpy alone.

- **Built once per machine**, by the first process that needs the kernels, in place of numba's compilation
  (which it includes: about a minute from nothing, 10 s more than that compilation alone; seconds where numba's
  cache is warm). Later processes load it.
- **Where numba caches** (``NUMBA_CACHE_DIR``, else beside this file's ``__pycache__`` where it can be written,
  else the user's cache directory), named by a hash of what it is built from: the kernels' sources, numba's and
  numpy's installations, the Python and the processor (its instructions are this machine's). A stale build is
  never loaded; a new one removes the old.
- **Where it cannot be built** (no C compiler, no setuptools, an unsupported platform) numba's just-in-time
  kernels run instead, bit for bit the same; why is written beside it, so it is not retried every process.
  ``DEG_PREBUILT=0`` in the environment chooses numba's kernels outright.
- **Guarded.** An extension's function reads its arguments as the types it was built for, whatever they are
  (a non-contiguous array is misread; a float32 one crashes the process). So each is called through a check of
  every argument against :data:`ENTRY_POINTS` (TypeError naming the argument), as numba's dispatch would.

Every entry point is built with one signature, the one ``core.stepping`` calls it with: C-contiguous arrays
(a test checks the table against what numba compiles in a run).
"""

from __future__ import annotations

import hashlib
import importlib.machinery
import importlib.util
import os
import platform
import sys
import tempfile
from pathlib import Path

import numpy as np

#: Each entry point of ``core.compiled`` that ``core.stepping`` calls: its result, then each argument, as
#: "f8" / "i8" / "b1" (a float, an int, a bool) or "f8[k]" (a C-contiguous k-dimensional array of that dtype).
ENTRY_POINTS = {
    "flow": ("void", "f8[3]", "f8[2]", "f8[2]", "f8[2]", "f8[1]", "b1", "f8[4]", "f8[3]", "f8[2]", "f8[3]", "f8[3]"),
    "paired_flow": ("void", "f8[3]", "f8[3]", "f8[2]", "f8[2]", "f8[1]", "f8[4]", "f8[3]"),
    "leak": ("void", "f8[3]", "f8[1]", "f8[1]", "f8[1]", "f8[1]", "f8[1]", "f8[3]", "f8[2]"),
    # (the problems: paired, tau, G, leaking, sigma_0, field_scale, eps; the series: rate.StepSeries.kernel_arrays)
    "step_roots": ("void", "f8[1]", "f8[1]", "f8[1]", "f8", "f8[2]",
                   "b1", "f8[2]", "f8[2]", "b1[1]", "f8[1]", "f8[1]", "f8[1]",
                   "f8[1]", "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[3]", "f8[3]", "f8[3]", "i8[2]",
                   "f8[1]", "i8[1]"),
    "steady_state": ("(i8, i8)", "f8[4]", "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8", "i8", "i8", "f8[2]", "b1[1]",
                     "f8[1]", "f8[2]"),
    "split_steps": ("void", "f8[1]", "f8[2]", "f8[1]", "i8[1]", "i8[1]", "i8",
                    "b1", "f8[2]", "f8[2]", "b1[1]", "f8[1]", "f8[1]", "f8[1]",
                    "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[3]", "f8[3]", "f8[3]", "i8[2]",
                    "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[2]", "f8[1]", "f8"),
}

#: what the extension is built from, beside numba's and numpy's installations (this directory's files)
SOURCES = ("compiled.py", "integrate.py", "prebuilt.py")
_DTYPES = {"f8": np.dtype(np.float64), "i8": np.dtype(np.int64), "b1": np.dtype(np.bool_)}
_SCALARS = {"f8": float, "i8": int, "b1": bool}
_loaded = None


def kernels():
    """The kernels the compiled engine calls (``core.compiled``'s entry points): the extension built ahead of time
    where it is built or can be, else ``core.compiled`` itself (numba's). Decided once a process."""
    global _loaded
    if _loaded is None:
        _loaded = _prebuilt() if os.environ.get("DEG_PREBUILT", "1").strip() != "0" else None
        if _loaded is None:
            from . import compiled

            _loaded = compiled
    return _loaded


def extension_path() -> Path:
    """Where this installation's extension is (or would be) built."""
    return _directory() / f"{module_name()}{importlib.machinery.EXTENSION_SUFFIXES[0]}"


def module_name() -> str:
    """The extension's module name: ``_deg_kernels_`` and the hash of what it is built from."""
    h = hashlib.sha256()
    here = Path(__file__).parent
    for name in SOURCES:
        h.update((here / name).read_bytes())
    numba = importlib.util.find_spec("numba")
    for origin in (numba.origin, np.__file__):  # (a reinstall or upgrade changes their files)
        st = os.stat(origin)
        h.update(f"{origin} {st.st_size} {st.st_mtime_ns}".encode())
    h.update(f"{sys.version} {np.__version__} {platform.machine()} {_processor()}".encode())
    return f"_deg_kernels_{h.hexdigest()[:20]}"


def _processor() -> str:
    """This processor's model and instruction sets, as the system reports them."""
    try:
        with open("/proc/cpuinfo") as f:
            lines = [line for line in f if line.startswith(("model name", "flags", "Features"))][:2]
        if lines:
            return "".join(lines)
    except OSError:
        pass
    return platform.processor()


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


def _prebuilt():
    """The guarded extension, built first if it is not; None where it cannot be."""
    path = extension_path()
    failed = path.with_name(path.name.split(".")[0] + ".failed")
    if not path.exists() and not failed.exists():
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            _build_once(path, failed)
        except OSError:  # (an unwritable cache: numba's kernels, as where the build failed)
            return None
    if not path.exists():
        return None
    return Guarded(_load(path))


def _build_once(path: Path, failed: Path) -> None:
    """Build unless another process has (or is building, then wait for it); a failure is recorded in ``failed``."""
    with open(path.with_name(path.name.split(".")[0] + ".lock"), "w") as lock:
        try:
            import fcntl

            fcntl.flock(lock, fcntl.LOCK_EX)
        except ImportError:  # (no locks: two processes may both build; the second's rename wins, the same file)
            pass
        if path.exists() or failed.exists():
            return
        log = _log()
        log.warning("deg: building the compiled kernels for this machine, once (about a minute)")
        try:
            build(path)
        except Exception as exc:  # noqa: BLE001 (any failure of the toolchain: numba's kernels instead)
            failed.write_text(f"{type(exc).__name__}: {exc}\n")
            log.warning(f"deg: the compiled kernels could not be built ahead of time ({type(exc).__name__}: {exc}); "
                        f"numba compiles them in each process instead (recorded in {failed})")
            return
        for old in path.parent.glob("_deg_kernels_*"):  # (builds from other sources, other installations)
            if not old.name.startswith(path.name.split(".")[0]):
                old.unlink(missing_ok=True)


def _log():
    """The notices of a build (a minute's wait, or numba's kernels instead): logging's, on stderr unless the
    application routes them (a warning, so they show without any logging set up)."""
    import logging

    return logging.getLogger(__name__)


def build(path: Path) -> None:
    """Build the extension of :data:`ENTRY_POINTS` at ``path`` (numba.pycc, for this processor), atomically: each
    entry point forwards to ``core.compiled``'s kernel, which keeps its own compile options."""
    import warnings

    from numba import types
    from numba.core.errors import NumbaPendingDeprecationWarning

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", NumbaPendingDeprecationWarning)  # (pycc: no replacement yet)
        from numba.pycc import CC

    from . import compiled

    name = path.name.split(".")[0]
    cc = CC(name)
    cc.target_cpu = "host"
    with tempfile.TemporaryDirectory(dir=path.parent, prefix=".build-") as tmp:
        cc.output_dir = tmp
        cc.output_file = path.name
        for entry, (result, *args) in ENTRY_POINTS.items():
            signature = _numba_type(result, types)(*(_numba_type(a, types) for a in args))
            cc.export(entry, signature)(_forwarder(getattr(compiled, entry), len(args)))
        cc.compile()
        os.replace(Path(tmp) / path.name, path)


def _numba_type(spec: str, types):
    scalar = {"f8": types.float64, "i8": types.int64, "b1": types.boolean}
    if spec == "void":
        return types.void
    if spec.startswith("("):
        return types.Tuple([scalar[s.strip()] for s in spec.strip("()").split(",")])
    if "[" in spec:
        dtype, ndim = spec[:-1].split("[")
        return types.Array(scalar[dtype], int(ndim), "C")
    return scalar[spec]


def _forwarder(kernel, arity: int):
    """A Python function of ``arity`` arguments that calls ``kernel`` with them (what pycc compiles: the kernel
    itself is compiled with its own options, as numba's dispatch compiles it)."""
    names = ", ".join(f"a{i}" for i in range(arity))
    namespace = {"kernel": kernel}
    exec(f"def forward({names}):\n    return kernel({names})\n", namespace)  # noqa: S102 (a fixed template)
    return namespace["forward"]


def _load(path: Path):
    name = path.name.split(".")[0]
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
        kind, _, ndim = a.partition("[")
        if ndim:
            lines.append(f"    if not (type(a{i}) is ndarray and a{i}.ndim == {ndim[:-1]} and (a{i}.dtype is {kind} "
                         f"or a{i}.dtype == {kind}) and a{i}.flags.c_contiguous):")
        else:
            lines.append(f"    if type(a{i}) is not {_SCALARS[kind].__name__}:")
        lines.append(f"        refuse({i}, {a!r}, a{i})")
    lines.append(f"    return function({', '.join(names)})")

    def refuse(i, spec, value):
        kind, _, ndim = spec.partition("[")
        wanted = f"a C-contiguous {ndim[:-1]}-d {_DTYPES[kind]} array" if ndim else f"a {_SCALARS[kind].__name__}"
        raise TypeError(f"{entry}: argument {i} must be {wanted}, got {_kind(value)}")

    namespace = {"ndarray": np.ndarray, "function": function, "refuse": refuse, **_DTYPES}
    exec("\n".join(lines), namespace)  # noqa: S102 (a fixed template of the table's specs)
    return namespace[entry]


def _kind(a) -> str:
    if isinstance(a, np.ndarray):
        return f"a {a.ndim}-d {a.dtype} array{'' if a.flags.c_contiguous else ' (not C-contiguous)'}"
    return type(a).__name__
