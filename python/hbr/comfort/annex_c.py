"""ISO 2631-1:1997 Annex C (C.2.3): likely comfort reactions in public transport, by the vibration total
value a_v (m/s²). The ranges overlap; a value can carry two labels and then gets both.

Bounds are inclusive where a range has two ("0.315 to 0.63"), exclusive at the open ends ("less than
0.315", "greater than 2"): 0.315 is "a little uncomfortable" only; 2.0 is "very uncomfortable" only.
The paper's Table 1 is this table (it writes "slightly" for "a little"); some labels in its Tables 5-7
contradict it (e.g. 0.8015 "extremely uncomfortable", 0.6998 "uncomfortable"); hbr follows Annex C.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ANNEX_C", "REACTION_LABELS", "reactions"]

#: (label, lower bound, upper bound) in m/s²; None: open end.
ANNEX_C: tuple[tuple[str, float | None, float | None], ...] = (
    ("not uncomfortable", None, 0.315),
    ("a little uncomfortable", 0.315, 0.63),
    ("fairly uncomfortable", 0.5, 1.0),
    ("uncomfortable", 0.8, 1.6),
    ("very uncomfortable", 1.25, 2.5),
    ("extremely uncomfortable", 2.0, None),
)
REACTION_LABELS: tuple[str, ...] = tuple(r[0] for r in ANNEX_C)


def _one(v: float) -> list[str]:
    out = []
    for label, lo, hi in ANNEX_C:
        if lo is None:
            ok = v < hi  # type: ignore[operator]
        elif hi is None:
            ok = v > lo
        else:
            ok = lo <= v <= hi
        if ok:
            out.append(label)
    return out


def reactions(a_w: object) -> list[str] | list[list[str]]:
    """The Annex C labels whose ranges contain ``a_w`` (m/s², >= 0): a list for a scalar, a list of lists
    for an array."""
    if type(a_w) is float:  # the usual call (one total value): no array round trip
        if not (math.isfinite(a_w) and a_w >= 0):
            raise ValueError(f"a_w must be finite and >= 0 m/s² (an r.m.s. value); got {a_w!r}")
        return _one(a_w)
    try:
        x = np.asarray(a_w, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"a_w must be a vibration total value in m/s² (a number), got {a_w!r}") from None
    if not np.all(np.isfinite(x)) or np.any(x < 0):
        raise ValueError(f"a_w must be finite and >= 0 m/s² (an r.m.s. value); got {a_w!r}")
    if x.ndim == 0:
        return _one(float(x))
    return [_one(float(v)) for v in x.reshape(-1)]
