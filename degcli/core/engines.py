"""Which engine steps cycles in time (``core.stepping``): "numpy", the reference, or "compiled" (numba).

Chosen by :func:`using` (innermost block), else the environment's ``DEG_ENGINE``, else compiled where numba
is installed. The choice never depends on the work at hand or on what ran before: the same batch gives
the same numbers, bit for bit, however often and in whatever order it runs (the engines agree to 1e-10,
not to the bit; and Newton's iteration runs until a whole batch has converged, so a design's last bits
can depend on the designs beside it). The compiled engine's kernels are built ahead of time once a machine
(``core.prebuilt``): a process loads them in a few milliseconds, without importing numba (about 0.6 s
otherwise). Reading the choice imports neither numpy nor numba, so the command line checks ``DEG_ENGINE``
before anything else.
"""

from __future__ import annotations

import os
from contextlib import contextmanager
from contextvars import ContextVar
from functools import cache

ENGINES = ("numpy", "compiled")
#: the engine set by using() in this thread (or task): each thread its own, as numpy's errstate
_chosen: ContextVar = ContextVar("deg_engine", default=None)


@cache
def compiled_available() -> bool:
    """Whether the compiled engine can run here (numba importable; looked up once)."""
    from importlib.util import find_spec

    return find_spec("numba") is not None


def engine() -> str:
    """The engine that steps cycles in time now: :func:`using`'s, else ``DEG_ENGINE``'s, else compiled where
    numba is installed. ValueError for an unknown name, or for ``compiled`` without numba."""
    name = _chosen.get() or os.environ.get("DEG_ENGINE", "").strip().lower()
    if not name:
        return "compiled" if compiled_available() else "numpy"
    if name not in ENGINES:
        raise ValueError(f"DEG_ENGINE: unknown engine {name!r}; choose one of: {', '.join(ENGINES)}")
    if name == "compiled" and not compiled_available():
        raise ValueError("DEG_ENGINE: the compiled engine needs numba (pip install 'deg[compiled]')")
    return name


@contextmanager
def using(name: str):
    """Step cycles in time with engine ``name`` inside the block, in this thread: other threads are not
    affected (for worker processes, set ``DEG_ENGINE``)."""
    if name not in ENGINES:
        raise ValueError(f"unknown engine {name!r}; choose one of: {', '.join(ENGINES)}")
    token = _chosen.set(name)
    try:
        engine()
        yield
    finally:
        _chosen.reset(token)
