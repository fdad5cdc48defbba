"""degcli.reuse_freed_memory: where it takes effect, and that a user's own allocator settings win. It changes the
allocator of the process that calls it for good, so each case runs in a process of its own."""

from __future__ import annotations

import ctypes.util
import os
import subprocess
import sys

import pytest

from degcli import memory

GLIBC = sys.platform.startswith("linux") and (ctypes.util.find_library("c") or "") == "libc.so.6"
CLEAN = {k: v for k, v in os.environ.items() if k != "GLIBC_TUNABLES" and k not in memory._USER_SETTINGS}


def _in_a_process(code: str, env: dict) -> str:
    return subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout.strip()


@pytest.mark.skipif(not GLIBC, reason="glibc's mallopt")
def test_it_takes_effect_under_glibc_and_arrays_still_work():
    code = ("import numpy as np, degcli; a = degcli.reuse_freed_memory(); b = degcli.reuse_freed_memory(); "
            "x = np.ones(4_000_000); del x; print(a, b, int(np.ones(4_000_000).sum()))")
    assert _in_a_process(code, CLEAN) == "True True 4000000"


@pytest.mark.parametrize("env", [("GLIBC_TUNABLES", "glibc.malloc.trim_threshold=1000"),
                                 ("MALLOC_TRIM_THRESHOLD_", "1000"), ("MALLOC_MMAP_THRESHOLD_", "1000")])
def test_a_users_own_allocator_settings_win(env):
    assert _in_a_process("import degcli; print(degcli.reuse_freed_memory())", {**CLEAN, env[0]: env[1]}) == "False"


def test_not_where_there_is_no_mallopt_or_no_ctypes(monkeypatch):
    monkeypatch.setattr(memory.sys, "platform", "darwin")
    assert memory.reuse_freed_memory() is False
    monkeypatch.setattr(memory.sys, "platform", "linux")
    for var in ("GLIBC_TUNABLES", *memory._USER_SETTINGS):
        monkeypatch.delenv(var, raising=False)
    monkeypatch.setitem(sys.modules, "ctypes", None)  # (import ctypes fails: a Python built without it)
    assert memory.reuse_freed_memory() is False
