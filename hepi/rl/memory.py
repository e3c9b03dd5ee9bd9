"""The process's allocator: glibc malloc told to keep freed memory (the config's ``keep_freed_memory``)."""

from __future__ import annotations

import ctypes

_M_TRIM_THRESHOLD, _M_MMAP_MAX = -1, -4  # glibc mallopt parameters


def keep_freed_memory() -> bool:
    """Make glibc malloc keep freed memory for reuse instead of returning it to the OS (process-wide).

    Large tensors are then carved from pages the process already touched, with no page faults
    (about 5% of HEPi's forward+backward here, docs/RESULTS.md); the resident size stays at its
    peak. Returns False where the C library is not glibc. The trainer and its update processes call
    it when the config's ``keep_freed_memory`` is set (the default), and so does the network
    benchmark.
    """
    try:
        libc = ctypes.CDLL("libc.so.6")
        return bool(libc.mallopt(_M_MMAP_MAX, 0)) and bool(libc.mallopt(_M_TRIM_THRESHOLD, 1 << 30))
    except (OSError, AttributeError):
        return False
