"""The workbench process keeps freed memory for its next allocation instead of handing it back to the system.

glibc's malloc serves large blocks (above a threshold that adapts between 128 kB and 32 MB) by mapping fresh pages
and unmaps them on free; the next block of that size is mapped again and every page faults in on its first write.
PyTorch's CPU inference allocates such blocks on every call (CKANIO's basis and activations of 256-window chunks are
3-13 MB), so a fifth or more of its time went to page faults (torch profiler, 2026-12-18: the first write into a
fresh buffer took 4x the time of the sigmoid after it). PyTorch's CPU tuning guide recommends a caching allocator
(jemalloc, tcmalloc) for this; the same effect with glibc is two mallopt settings, made here at process start:

    M_MMAP_THRESHOLD 256 MB   blocks below it come from the heap, which is reused
    M_TRIM_THRESHOLD 512 MB   free memory at the heap's top up to this is kept, not returned

Only the ``workbench`` command does this (``main()`` run as a process): the ckanio library never changes its
caller's allocator, and tests calling ``main([...])`` in-process leave pytest's alone. ``CKANIO_MALLOC=system``
keeps glibc's defaults; on another C library it does nothing. benchmarks/infer_hour.py measures both.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
SETTINGS = {M_MMAP_THRESHOLD: 256 << 20, M_TRIM_THRESHOLD: 512 << 20}
ENV = "CKANIO_MALLOC"


def keep_freed_memory() -> bool:
    """Apply SETTINGS through glibc's mallopt; True when they took effect."""
    if os.environ.get(ENV, "").lower() == "system":
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    return all(mallopt(k, v) == 1 for k, v in SETTINGS.items())
