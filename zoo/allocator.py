"""Keep the memory a zoo process frees, instead of handing it back to the system each time.

glibc's ``malloc`` serves every allocation above its mmap threshold (32 MiB at most) with a
fresh ``mmap`` and unmaps it on ``free``; the next tensor of that size then touches new pages,
and each page costs a fault that zeroes it. A training step or a grid decode allocates and
frees tensors of the same sizes thousands of times, so a zoo run on a CPU spent a tenth of its
time in the kernel (the main job: 50 million page faults, 167 s of system time). Raising the
mmap and trim thresholds keeps freed blocks in the process for the next allocation: the same
results (the allocator does not touch the arithmetic), 64^3 grid decodes in 0.57 of the time
(``benchmarks/allocator.py``), the main checkpoint's evaluation 6% faster, a training step the
same within noise, and a resident size that stays near its peak instead of falling between
steps.

``zoo``'s command line calls :func:`keep_freed_memory` once at start; a program that imports zoo
as a library keeps its own allocator unless it calls it. ``ZOO_KEEP_FREED_MEMORY=0`` turns it
off. Other C libraries (musl) and other systems are left as they are.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import sys

#: ``mallopt`` parameters (glibc's malloc.h)
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
#: blocks below this size come from the heap and stay there once freed (a set threshold also
#: stops glibc from moving it as it sees blocks freed)
MMAP_THRESHOLD = 1024 * 1024 * 1024
#: free memory at the heap's top kept before glibc returns it to the system
TRIM_THRESHOLD = 1024 * 1024 * 1024

_applied: bool | None = None


def on_glibc() -> bool:
    """Whether this process runs on glibc (the only C library whose ``mallopt`` this sets)."""
    name = "CS_GNU_LIBC_VERSION"  # glibc's own: musl and other systems lack it or answer None
    return name in getattr(os, "confstr_names", {}) and os.confstr(name) is not None


def keep_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds for this process (once); whether they were set:
    ``False`` off glibc (macOS, musl), or with ``ZOO_KEEP_FREED_MEMORY=0``."""
    global _applied
    if _applied is not None:
        return _applied
    _applied = False
    if not sys.platform.startswith("linux") or os.environ.get("ZOO_KEEP_FREED_MEMORY") == "0":
        return False
    if not on_glibc():
        return False
    try:
        mallopt = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6").mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    mallopt.restype = ctypes.c_int
    _applied = bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(
        mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD)
    )
    return _applied
