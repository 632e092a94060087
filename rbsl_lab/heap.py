"""Keep freed memory in the process heap during training (glibc's ``mallopt``; same floats).

At the paper's sizes (3 x 256, batch 512, 5,120 negative-action candidates per recovery
update) many of an update's tensors are larger than glibc's mmap threshold (128 KiB at start,
raised only when such a block is freed), and freed heap tops are trimmed back to the kernel.
Every update then maps fresh pages and faults them in: ~108,000 minor page faults per RbSL
cycle at the paper preset, about 600 with the heap kept. Keeping it made a paper-size RbSL
update 1.12-1.20x faster on one thread in paired CPU-time runs on this machine, and 1.09x in
``benchmarks/update_speed.py`` (its ``heap_off`` path); at tiny sizes every tensor already
comes from the heap and nothing measurable changes. The allocator never changes what is
computed: runs stay bit-identical.

``RBSL_LAB_KEEP_HEAP=0`` leaves glibc's defaults (the benchmark's comparison). Elsewhere than
glibc (macOS, musl) :func:`keep_freed_memory` does nothing.
"""

from __future__ import annotations

import ctypes
import os
import sys

#: glibc's ``mallopt`` parameters (malloc.h).
_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
#: Blocks up to this size come from the heap (glibc's largest allowed threshold on 64 bits).
MMAP_THRESHOLD = 32 * 1024 * 1024
#: Free heap top kept before trimming back to the kernel.
TRIM_THRESHOLD = 1024 * 1024 * 1024

#: Whether the thresholds are set (``None``: not tried yet in this process).
_state: bool | None = None


def keep_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds, once per process (a training run's start).

    Returns:
        Whether the thresholds are set (false off glibc, or with ``RBSL_LAB_KEEP_HEAP=0``).
    """
    global _state
    if _state is None:
        _state = _set_thresholds()
    return _state


def _set_thresholds() -> bool:
    if os.environ.get("RBSL_LAB_KEEP_HEAP", "1") == "0" or not sys.platform.startswith("linux"):
        return False
    try:
        mallopt = ctypes.CDLL(None).mallopt  # the C library the interpreter runs on
    except (OSError, AttributeError):  # no mallopt: not glibc
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
