"""One vocabulary for checking user input, shared by every public constructor and function of hbr.

Every refusal is a ``ValueError`` whose message starts with the parameter's name, then the value given
and what is allowed (``speed_kmh must be a positive finite number in km/h, got '36'``). Numbers are
Python or numpy integers/floats (0-d arrays too); ``bool``, strings, ``None``, complex values, NaN and
inf are refused where a number is meant. Arrays are real and finite; complex arrays are refused rather
than silently cast.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence

import numpy as np

__all__ = [
    "all_finite",
    "boolean",
    "choice",
    "finite_array",
    "integer",
    "label",
    "number",
    "non_negative",
    "positive",
    "seed",
    "unit_interval",
]


def _show(value: object) -> str:
    """A short repr of ``value`` for a message (long reprs are cut so a message stays one line)."""
    if isinstance(value, np.ndarray) and value.ndim > 0:
        return f"an array of shape {value.shape} and dtype {value.dtype}"
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _suffix(unit: str) -> str:
    return f" in {unit}" if unit else ""


def number(
    name: str,
    value: object,
    unit: str = "",
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
    what: str | None = None,
) -> float:
    """``value`` as a finite float within [lo, hi] (bounds optional; ``lo_open``/``hi_open`` exclude
    them). ``what`` replaces the generic description of what is allowed."""
    if lo is None and hi is None:
        allowed = what or f"a finite number{_suffix(unit)}"
    else:
        left = "(" if lo_open else "["
        right = ")" if hi_open else "]"
        rng = f"{left}{'-inf' if lo is None else f'{lo:g}'}, {'inf' if hi is None else f'{hi:g}'}{right}"
        allowed = what or f"a finite number{_suffix(unit)} in {rng}"
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be {allowed}, got {_show(value)} ({type(value).__name__})")
    try:
        v = float(value)
    except (OverflowError, ValueError):  # an int too large for a float
        raise ValueError(f"{name} must be {allowed}, got {_show(value)}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be {allowed}, got {_show(value)}")
    if lo is not None and (v < lo or (lo_open and v == lo)):
        raise ValueError(f"{name} must be {allowed}, got {_show(value)}")
    if hi is not None and (v > hi or (hi_open and v == hi)):
        raise ValueError(f"{name} must be {allowed}, got {_show(value)}")
    return v


def positive(name: str, value: object, unit: str = "") -> float:
    """A finite number > 0."""
    return number(name, value, unit, lo=0.0, lo_open=True, what=f"a positive finite number{_suffix(unit)}")


def non_negative(name: str, value: object, unit: str = "") -> float:
    """A finite number >= 0."""
    return number(name, value, unit, lo=0.0, what=f"a non-negative finite number{_suffix(unit)}")


def unit_interval(name: str, value: object, what: str = "") -> float:
    """A finite number in [0, 1]."""
    return number(name, value, lo=0.0, hi=1.0, what=what or "a finite number in [0, 1]")


def integer(name: str, value: object, *, lo: int | None = None, hi: int | None = None) -> int:
    """A Python or numpy integer (not bool, not a float) within [lo, hi]."""
    if lo is not None and hi is not None:
        allowed = f"an integer in {lo}..{hi}"
    elif lo is not None:
        allowed = f"an integer >= {lo}"
    elif hi is not None:
        allowed = f"an integer <= {hi}"
    else:
        allowed = "an integer"
    if isinstance(value, np.ndarray) and value.ndim == 0:
        value = value[()]
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer):
        raise ValueError(f"{name} must be {allowed}, got {_show(value)} ({type(value).__name__})")
    v = int(value)
    if (lo is not None and v < lo) or (hi is not None and v > hi):
        raise ValueError(f"{name} must be {allowed}, got {_show(value)}")
    return v


def boolean(name: str, value: object) -> bool:
    """``True`` or ``False`` (numpy bools too); not 0/1, not strings."""
    if not isinstance(value, bool | np.bool_):
        raise ValueError(f"{name} must be true or false, got {_show(value)} ({type(value).__name__})")
    return bool(value)


def choice(name: str, value: object, allowed: Sequence[str]) -> str:
    """One of the strings ``allowed``."""
    if not isinstance(value, str) or value not in allowed:
        raise ValueError(f"{name} must be one of {', '.join(map(repr, allowed))}; got {_show(value)}")
    return value


def seed(name: str, value: object, *, allow_none: bool = False) -> int | np.random.SeedSequence | None:
    """A random seed: a non-negative (numpy) integer or a ``numpy.random.SeedSequence``."""
    if isinstance(value, np.random.SeedSequence):
        return value
    if value is None and allow_none:
        return None
    if isinstance(value, bool | np.bool_) or not isinstance(value, int | np.integer) or value < 0:
        extra = ", None" if allow_none else ""
        raise ValueError(
            f"{name} must be a non-negative integer{extra} or a numpy SeedSequence, got {_show(value)}"
        )
    return int(value)


def finite_array(
    name: str,
    value: object,
    unit: str = "",
    *,
    ndim: int | None = None,
    shape: tuple[int | None, ...] | None = None,
    min_size: int = 0,
) -> np.ndarray:
    """``value`` as a real, finite float array. ``ndim`` fixes the number of axes; ``shape`` fixes some
    axes (None = any length); ``min_size`` is the least number of elements."""
    what = f"an array of finite real numbers{_suffix(unit)}"
    if isinstance(value, str | bytes):
        raise ValueError(f"{name} must be {what}, got a string {_show(value)}")
    try:
        raw = np.asarray(value) if not isinstance(value, np.ndarray) else value
    except (TypeError, ValueError, OverflowError):  # ragged nesting, huge ints
        raise ValueError(f"{name} must be {what}, got {_show(value)}") from None
    if raw.dtype.kind == "c" or (raw.dtype == object and any(isinstance(v, complex) for v in raw.flat)):
        raise ValueError(f"{name} must be {what}; complex values are not allowed (got dtype {raw.dtype})")
    if raw.dtype.kind in "bUSVMm":
        raise ValueError(f"{name} must be {what}, got dtype {raw.dtype}")
    try:
        arr = np.asarray(raw, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name} must be {what}, got {_show(value)}") from None
    if ndim is not None and arr.ndim != ndim:
        raise ValueError(f"{name} must have {ndim} axis/axes, got shape {arr.shape}")
    if shape is not None:
        ok = arr.ndim == len(shape) and all(
            s is None or s == n for s, n in zip(shape, arr.shape, strict=True)
        )
        if not ok:
            want = "(" + ", ".join("n" if s is None else str(s) for s in shape) + ")"
            raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    if arr.size < min_size:
        raise ValueError(f"{name} must hold at least {min_size} value(s), got {arr.size}")
    if not all_finite(arr):
        bad = np.flatnonzero(~np.isfinite(arr.reshape(-1)))
        raise ValueError(
            f"{name} contains {bad.size} non-finite value(s) (NaN or inf), first at flat index {bad[0]}; "
            "only finite values are allowed"
        )
    return arr


def all_finite(arr: np.ndarray) -> bool:
    """Whether every element of the real float array ``arr`` is finite, from its sum: NaN and ±inf make
    any sum non-finite, so a finite sum proves every element finite in one reduction and no temporary
    array (``np.all(np.isfinite(arr))`` writes a boolean array first; min and max are two passes, half
    as fast measured). Only a sum that overflowed from finite elements is settled by the extremes (an
    infinity is one of them, NaN propagates through both). A hot check: every history of a pass."""
    if arr.size == 0 or math.isfinite(np.add.reduce(arr, axis=None)):
        return True
    return math.isfinite(arr.min()) and math.isfinite(arr.max())


def label(name: str, value: object) -> str:
    """A name that every file hbr writes can hold (npz member names, JSON keys): a non-empty string of
    at most 64 printable characters without '/' or '\\'."""
    if not isinstance(value, str) or not value:
        raise ValueError(f"{name} must be a non-empty string, got {_show(value)}")
    bad = sorted({c for c in value if c in "/\\" or not c.isprintable()})
    if bad or len(value) > 64:
        why = f"it contains {', '.join(map(repr, bad))}" if bad else f"it has {len(value)} characters"
        raise ValueError(
            f"{name} must be at most 64 printable characters without '/' or '\\' (it names saved "
            f"result members and columns); {why}: got {_show(value)}"
        )
    return value
