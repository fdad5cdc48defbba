"""Which engine steps cycles in time (``core.stepping``): "numpy", the reference, or "compiled" (numba).

Chosen by :func:`using` (innermost block), else the environment's ``DEG_ENGINE``. Unchosen, a run in time
takes the compiled engine where numba is installed and the work repays the compiler's start-up (about
0.9 s a process: importing numba, and the scipy.linalg it checks for BLAS, then loading the cached
kernels; a numpy batch of about COMPILE_FROM_DESIGNS designs costs as much): a batch that large, a second
run in this process, or any run once the kernels are loaded (:func:`engine_for`). So a single design
run once (``deg cycle run``) stays on numpy, and sweeps, optimisations and a session's repeated runs
compile. Reading the choice imports neither numpy nor numba, so the command line checks ``DEG_ENGINE``
before anything else.
"""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from functools import cache

ENGINES = ("numpy", "compiled")
#: a batch in time of this many designs loads the compiler (when no engine is chosen): about the size of a
#: numpy batch that costs as much as the compiler's start-up
COMPILE_FROM_DESIGNS = 32
_chosen: list = []  # the engine set by using(), innermost last
_runs: list = [0]  # runs in time in this process that were not given an engine


@cache
def compiled_available() -> bool:
    """Whether the compiled engine can run here (numba importable; looked up once)."""
    from importlib.util import find_spec

    return find_spec("numba") is not None


def engine() -> str:
    """The engine that steps cycles in time now: :func:`using`'s, else ``DEG_ENGINE``'s, else compiled where
    numba is installed. ValueError for an unknown name, or for ``compiled`` without numba."""
    name = _chosen[-1] if _chosen else os.environ.get("DEG_ENGINE", "").strip().lower()
    if not name:
        return "compiled" if compiled_available() else "numpy"
    if name not in ENGINES:
        raise ValueError(f"DEG_ENGINE: unknown engine {name!r}; choose one of: {', '.join(ENGINES)}")
    if name == "compiled" and not compiled_available():
        raise ValueError("DEG_ENGINE: the compiled engine needs numba (pip install 'deg[compiled]')")
    return name


@contextmanager
def using(name: str):
    """Step cycles in time with engine ``name`` inside the block (tests, benchmarks)."""
    if name not in ENGINES:
        raise ValueError(f"unknown engine {name!r}; choose one of: {', '.join(ENGINES)}")
    _chosen.append(name)
    try:
        engine()
        yield
    finally:
        _chosen.pop()


def engine_for(designs: int) -> str:
    """The engine of a run in time of a batch of ``designs`` designs: the chosen one (:func:`using`,
    ``DEG_ENGINE``); unchosen, compiled where numba is installed and the work repays its start-up (the
    kernels already loaded, a second run in this process, or a batch of COMPILE_FROM_DESIGNS or more),
    else numpy. Counts the run."""
    chosen = bool(_chosen) or bool(os.environ.get("DEG_ENGINE", "").strip())
    runs, _runs[0] = _runs[0], _runs[0] + 1
    if chosen or not compiled_available():
        return engine()
    loaded = __package__ + ".compiled" in sys.modules
    return "compiled" if loaded or runs or designs >= COMPILE_FROM_DESIGNS else "numpy"
