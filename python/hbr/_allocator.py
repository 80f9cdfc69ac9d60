"""glibc's heap thresholds, raised for this process when hbr is imported (Linux with glibc only).

A comfort evaluation or a pass allocates and frees arrays of a few hundred kB to a few MB many times
(FFT spectra and outputs, histories, signal stacks). With glibc's defaults an array of 128 kB or more is
mapped fresh from the kernel and faulted in page by page, and freed memory at the top of the heap is
returned to the kernel as soon as more than twice the largest freed mapping is free: a call that
repeats finds none of its memory again. On the 2-vCPU virtual machines of the benchmarks a page fault
costs about 2 µs, and those faults were most of the time of the FFTs of a 10 s record (a (3, 20 480)
forward and inverse transform: 1.1–1.3 ms against 0.47–0.51 ms with the thresholds below, same
process kind, 2026-12-24; docs/performance.md). Arrays up to :data:`MMAP_THRESHOLD` then come from the
heap and up to :data:`TRIM_THRESHOLD` of freed heap is kept for the next call — the values glibc's own
adaptive thresholds move towards after a large array has been freed (at most 32 MB and twice that),
fixed from the start. Like numpy's huge-page advice, it is on by default:

- ``HBR_MALLOC_TUNING=0`` in the environment leaves glibc's defaults alone;
- a threshold the environment already fixes (``MALLOC_MMAP_THRESHOLD_``, ``MALLOC_TRIM_THRESHOLD_``,
  e.g. Dask's workers, which return memory eagerly) is respected: nothing is changed;
- elsewhere (another C library, another OS) nothing is done.

:data:`STATE` says what happened (also in :func:`hbr.build_info`, key ``"allocator"``).
"""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Mapping

# glibc's mallopt parameters (malloc.h).
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
#: glibc's default of both thresholds (bytes).
GLIBC_DEFAULT_THRESHOLD = 128 * 1024
#: Arrays below this many bytes come from the heap.
MMAP_THRESHOLD = 16 << 20
#: Freed heap kept for reuse, bytes.
TRIM_THRESHOLD = 64 << 20
#: The environment variables through which glibc fixes the thresholds itself.
ENV_THRESHOLDS = ("MALLOC_TRIM_THRESHOLD_", "MALLOC_MMAP_THRESHOLD_")

#: What :func:`tune` did at import: "tuned", "off (HBR_MALLOC_TUNING=0)", "left to the environment
#: (MALLOC_..._)", "not glibc" or "refused by glibc".
STATE = "not applied"


def glibc():
    """The C library when it is glibc (its mallopt and malloc_trim), else None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        if not os.confstr("CS_GNU_LIBC_VERSION"):
            return None
        return ctypes.CDLL("libc.so.6")
    except (ValueError, OSError):  # no such confstr name, or no glibc to load
        return None


def tune(libc=None, environ: Mapping[str, str] | None = None) -> str:
    """Raise glibc's thresholds as the module docstring says; returns (and keeps in :data:`STATE`) what
    was done. ``libc``, ``environ``: the library and environment to use (tests)."""
    global STATE
    env = os.environ if environ is None else environ
    if env.get("HBR_MALLOC_TUNING", "").strip() == "0":
        STATE = "off (HBR_MALLOC_TUNING=0)"
    elif fixed := [k for k in ENV_THRESHOLDS if k in env]:
        STATE = f"left to the environment ({', '.join(fixed)})"
    elif (lib := libc if libc is not None else glibc()) is None:
        STATE = "not glibc"
    elif lib.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1 == lib.mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD):
        STATE = "tuned"
    else:
        STATE = "refused by glibc"
    return STATE
