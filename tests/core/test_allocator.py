"""zoo.allocator: freed memory stays in the process (no page faults on reuse), and can be
turned off."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

import zoo.allocator as allocator

#: allocate, touch and free a 64 MiB block 10 times through libc (as torch's CPU allocator does;
#: numpy asks for huge pages); print the minor page faults it took
_REUSE = """
import ctypes, json, resource
from zoo.allocator import keep_freed_memory
applied = keep_freed_memory()
libc = ctypes.CDLL("libc.so.6")
libc.malloc.restype = ctypes.c_void_p
libc.free.argtypes = [ctypes.c_void_p]
size = 1 << 26
def touch():
    block = libc.malloc(size)
    ctypes.memset(block, 1, size)
    libc.free(block)
touch()
before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
for _ in range(10):
    touch()
print(json.dumps({"applied": applied,
                  "faults": resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before}))
"""

glibc_only = pytest.mark.skipif(
    not sys.platform.startswith("linux") or not allocator.on_glibc(), reason="mallopt is glibc's"
)


def _reuse(setting: str) -> dict:
    env = {**os.environ, "ZOO_KEEP_FREED_MEMORY": setting}
    out = subprocess.run([sys.executable, "-c", _REUSE], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)


@glibc_only
def test_kept_memory_is_reused_without_page_faults():
    default, kept = _reuse("0"), _reuse("1")
    assert not default["applied"] and kept["applied"]
    pages = 10 * (1 << 26) // 4096  # every block's pages, had each been mapped afresh
    assert default["faults"] > pages // 2  # glibc maps and unmaps each 64 MiB block
    assert kept["faults"] < pages // 20


@glibc_only
def test_setting_is_applied_once(monkeypatch):
    monkeypatch.setattr(allocator, "_applied", None)
    monkeypatch.delenv("ZOO_KEEP_FREED_MEMORY", raising=False)
    assert allocator.keep_freed_memory() is True
    monkeypatch.setenv("ZOO_KEEP_FREED_MEMORY", "0")
    assert allocator.keep_freed_memory() is True  # decided at the first call


def test_turned_off_by_the_environment(monkeypatch):
    monkeypatch.setattr(allocator, "_applied", None)
    monkeypatch.setenv("ZOO_KEEP_FREED_MEMORY", "0")
    assert allocator.keep_freed_memory() is False
