"""degcli.reuse_freed_memory: where it takes effect, and that a user's own allocator settings win."""

from __future__ import annotations

import ctypes.util
import sys

import numpy as np
import pytest

import degcli
from degcli import memory

GLIBC = sys.platform.startswith("linux") and "libc.so.6" == (ctypes.util.find_library("c") or "")


@pytest.mark.skipif(not GLIBC, reason="glibc's mallopt")
def test_it_takes_effect_under_glibc_and_arrays_still_work(monkeypatch):
    for var in ("GLIBC_TUNABLES", *memory._USER_SETTINGS):
        monkeypatch.delenv(var, raising=False)
    assert degcli.reuse_freed_memory() is True
    assert degcli.reuse_freed_memory() is True  # (again: the same settings)
    x = np.arange(2_000_000, dtype=float)  # a block above glibc's first mmap threshold, freed and taken again
    del x
    assert np.sum(np.ones(2_000_000)) == 2_000_000


@pytest.mark.parametrize("env", [("GLIBC_TUNABLES", "glibc.malloc.trim_threshold=1000"),
                                 ("MALLOC_TRIM_THRESHOLD_", "1000"), ("MALLOC_MMAP_THRESHOLD_", "1000")])
def test_a_users_own_allocator_settings_win(monkeypatch, env):
    monkeypatch.setenv(*env)
    assert degcli.reuse_freed_memory() is False


def test_not_on_other_platforms(monkeypatch):
    monkeypatch.setattr(memory.sys, "platform", "darwin")
    assert degcli.reuse_freed_memory() is False
