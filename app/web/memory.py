"""Memory hygiene for a long-running server.

A task holds MuJoCo's native memory (~21 MB for the catch scene) that Python's cyclic
collector does not weigh; tasks that end up in reference cycles (the previous scene after
a scene change) would wait for a full collection, which Python runs rarely, and a long
session's resident memory would climb to gigabytes. The
server therefore freezes the long-lived objects once a scene is shown (`freeze_long_lived`:
modules, models, the scene's handles) and collects cyclic garbage every `GC_PERIOD`
(`PeriodicCollector`); a full collection then visits only the young objects (µs, instead of
~0.2 s with everything, a stall every client felt). And it maps large blocks
(`return_large_blocks_to_the_os`), so that a freed task's buffer leaves the resident memory
instead of staying in glibc's heap.
"""

from __future__ import annotations

import ctypes
import gc
import platform

M_MMAP_THRESHOLD = -3
"""glibc's mallopt parameter number for the size above which malloc maps blocks (malloc.h)."""
MMAP_THRESHOLD = 1 << 20
"""bytes: blocks this large are mapped and handed back to the OS when freed (ours: MuJoCo's
per-task buffers, ~20 MB, go back at once; the per-frame messages, KB, stay on the heap).
glibc's default threshold rises to the largest block freed (up to 32 MB), after which each
discarded task's buffer stays in the heap as free but resident memory."""
GC_PERIOD = 1.0
"""s between the physics loop's collections of cyclic garbage (ours: a discarded task's
native memory comes back within a second; with the long-lived objects frozen it costs µs)."""


def return_large_blocks_to_the_os() -> None:
    """Fix glibc's mmap threshold (no-op where the C library is not glibc)."""
    mallopt = getattr(ctypes.CDLL(None), "mallopt", None)
    if mallopt is not None and platform.libc_ver()[0] == "glibc":
        mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
        mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)


def freeze_long_lived() -> None:
    """Collect, then move every object alive now out of the collector's sight (the
    previous scene's frozen objects are handed back first, so they can be freed)."""
    gc.unfreeze()
    gc.collect()
    gc.freeze()


def release_frozen() -> None:
    """Hand the frozen objects back to the collector (a stopped server's may be freed)."""
    gc.unfreeze()


class PeriodicCollector:
    """Collects cyclic garbage once every `GC_PERIOD` of the clock it is polled with."""

    def __init__(self, now: float, period: float = GC_PERIOD) -> None:
        self.period = period
        self._next = now

    def poll(self, now: float) -> None:
        if now >= self._next:
            self._next = now + self.period
            gc.collect()
