"""How a process that runs many designs gets its memory.

A batch of designs works in arrays of a few MB (a chunk of a sweep: 16384 designs times the samples of a
leg), allocated and freed thousands of times. glibc's allocator hands a block that large back to the
system when it is freed (``munmap``, or trimming the heap's top), and the next array of that size is
faulted in again page by page: on the benchmarks' machine (a virtual one, where a page fault is dear)
that was a quarter of a sweep's time. :func:`reuse_freed_memory` keeps such blocks in the process for
its next arrays instead. The ``deg`` command asks for it; a program using the library may too.
"""

from __future__ import annotations

import os
import sys

#: blocks up to this size come from the heap (glibc's largest default, reached only after a free), and
#: freed memory at the heap's top is kept up to TRIM_BYTES (a sweep's chunks in flight are far less)
MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
TRIM_BYTES = 1024 * 1024 * 1024

_M_TRIM_THRESHOLD, _M_MMAP_THRESHOLD = -1, -3  # mallopt's parameters (malloc.h)
_USER_SETTINGS = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_", "MALLOC_TOP_PAD_")


def reuse_freed_memory() -> bool:
    """Keep the large blocks numpy frees in this process for its next arrays (glibc's ``mallopt``: blocks up
    to MMAP_THRESHOLD_BYTES from the heap, freed memory kept up to TRIM_BYTES), so that they are not given
    back to the system and faulted in again: about a quarter faster batches of designs where page faults
    are dear. The process keeps the memory it has freed (its peak, at most TRIM_BYTES more than it holds).
    Returns whether it took effect: not outside glibc, and not where the user set the allocator already
    (``GLIBC_TUNABLES`` with a malloc tunable, or a ``MALLOC_*_`` variable: theirs wins)."""
    if not sys.platform.startswith("linux"):
        return False
    if "glibc.malloc" in os.environ.get("GLIBC_TUNABLES", "") or any(v in os.environ for v in _USER_SETTINGS):
        return False
    try:
        import ctypes

        mallopt = ctypes.CDLL(None).mallopt
    except (ImportError, OSError, AttributeError):  # no ctypes in this Python; not glibc (musl has no mallopt)
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    # (both: a fixed mmap threshold alone turns glibc's dynamic one off and leaves trimming at 128 kB)
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_BYTES))
