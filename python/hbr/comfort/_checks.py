"""The comfort modules' own checks (time histories and their duration), on :mod:`hbr._validate`:
every refusal is a ValueError that names the parameter, the value given and what is allowed."""

from __future__ import annotations

import math

import numpy as np

from hbr import _validate as check

#: Largest |acceleration| (m/s²) a signal may hold: far beyond any vehicle (1e6 m/s² is a shell
#: firing), and small enough that the fourth powers of the VDV and the weighting filters' states stay
#: finite (signals of ~1e154 m/s² once overflowed to NaN).
MAX_ABS = 1e30


#: Highest sample rate (Hz) accepted: 1 MHz, far above any vibration record (ISO 2631-1 needs ~1 kHz);
#: 1.7e16 Hz once overflowed the weighting filters' kernel sizes.
MAX_FS = 1e6


def check_fs(fs: object) -> float:
    """A sample rate in Hz, in (0, 1 MHz]."""
    return check.number("fs", fs, "Hz", lo=0.0, lo_open=True, hi=MAX_FS, what="a sample rate in (0, 1e6] Hz")


def check_signal(a: object, name: str = "a", min_samples: int = 2) -> np.ndarray:
    """A 1-D (or (..., n)) finite float array with at least ``min_samples`` samples along the last axis."""
    lo = hi = 0.0
    plain = type(a) is np.ndarray and a.dtype == np.float64  # what finite_array would return as it is
    if plain and a.size:
        # The usual input (a float history): its extremes say whether it is finite and give its peak.
        lo, hi = float(a.min()), float(a.max())
    if plain and math.isfinite(lo) and math.isfinite(hi):
        arr = a
    else:
        arr = check.finite_array(name, a, "m/s²")
        lo, hi = (float(arr.min()), float(arr.max())) if arr.size else (0.0, 0.0)
    if arr.ndim == 0:
        raise ValueError(f"{name} must be a time history (1-D array of samples), got a scalar {arr.item()!r}")
    peak = max(hi, -lo)  # max |a|
    if peak > MAX_ABS:
        raise ValueError(f"{name} holds |values| up to {peak:.3g} m/s²; at most {MAX_ABS:g} m/s² is allowed")
    n = arr.shape[-1]
    if n < min_samples:
        raise ValueError(
            f"{name} has {n} sample(s) along its last axis; at least {min_samples} are needed"
            + (" (an empty signal has no r.m.s.)" if n == 0 else "")
        )
    return arr


def check_duration(n: int, fs: float, minimum_s: float, name: str = "a", why: str = "") -> None:
    """Refuse signals shorter than ``minimum_s`` seconds."""
    duration = n / fs
    if duration < minimum_s:
        raise ValueError(
            f"{name} lasts {duration:.6g} s ({n} samples at {fs:g} Hz); at least {minimum_s:g} s is needed"
            + (f" {why}" if why else "")
        )
