"""The allocator setting of a nighttrack process: glibc keeps freed memory, so frames reuse warm pages.

Imports nothing heavy (no torch): the CLI calls :func:`keep_freed_memory` before any command runs.
"""

from __future__ import annotations

from typing import Any

#: glibc's mallopt parameters (malloc.h) and the values :func:`keep_freed_memory` sets: freed blocks
#: stay in the process up to 2 GiB above the heap's top, blocks below 32 MiB (glibc's own ceiling for
#: its adaptive threshold) come from the heap rather than a fresh mmap, and the heap grows 64 MiB at a time.
_M_TRIM_THRESHOLD, _M_TOP_PAD, _M_MMAP_THRESHOLD = -1, -2, -3
_KEEP = {_M_TRIM_THRESHOLD: 2**31 - 1, _M_TOP_PAD: 64 << 20, _M_MMAP_THRESHOLD: 32 << 20}
_ALLOCATOR: dict[str, Any] = {}


def keep_freed_memory() -> bool:
    """Make glibc's allocator keep freed memory in the process, so each frame's tensors reuse warm pages.

    Why: per frame the chain allocates and frees tensors of 0.1-1 MB (crops, curve maps, activations).
    With glibc's defaults many of them get a fresh ``mmap`` or a heap top that was just given back, so
    their pages are faulted in again: hundreds to thousands of minor page faults per chain step on the CPU
    (``nighttrack bench --part allocator`` measures what that costs against an untouched process). With
    this setting the process holds on to its peak heap instead (a few hundred MB for the chain), which is
    what an inference or training worker wants. Every command calls it once (``nighttrack.cli``), and so do
    the runner's worker processes (not a library caller's own process); ``NIGHTTRACK_KEEP_FREED_MEMORY=0``
    leaves the allocator alone. Numerics are unchanged.

    Returns:
        Whether the allocator was changed (``False`` where the C library is not glibc, e.g. macOS, or
        when the environment variable says 0).
    """
    import os

    if os.environ.get("NIGHTTRACK_KEEP_FREED_MEMORY", "1") == "0":
        return False
    if _ALLOCATOR.get("kept"):
        return True
    libc = _glibc()
    if libc is None:
        return False
    _ALLOCATOR["kept"] = all(libc.mallopt(param, value) == 1 for param, value in _KEEP.items())
    return _ALLOCATOR["kept"]


def _glibc() -> Any:
    """glibc through ctypes, or None on another C library."""
    import ctypes
    import platform

    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return None
    try:
        libc = ctypes.CDLL("libc.so.6")
        libc.mallopt.argtypes = [ctypes.c_int, ctypes.c_int]
    except (OSError, AttributeError):
        return None
    return libc
