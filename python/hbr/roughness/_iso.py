"""ISO 8608 road classes: the displacement PSD Gd(n) = Gd(n0)·(n/n0)^-w and its class table.

Units: spatial frequency n in cycles/m, Gd in m³ (= m²/(cycles/m)), one-sided.
"""

from __future__ import annotations

import math

import numpy as np

from hbr import _validate as check

N0 = 0.1
"""Reference spatial frequency n0 of ISO 8608, cycles/m."""

WAVINESS = 2.0
"""ISO 8608 waviness (exponent) w of the displacement PSD."""

BAND = (0.011, 2.83)
"""Default spatial-frequency band (n_min, n_max) of the synthesis and the fits, cycles/m."""

CLASSES = "ABCDEFGH"

GD_N0 = {c: 16e-6 * 4.0**i for i, c in enumerate(CLASSES)}
"""Geometric-mean Gd(n0) of each ISO 8608 class, m³ (A 16e-6 … H 262144e-6); the class limits are
half and double these values (A has no lower limit, H no upper limit)."""


def class_range(road_class: str) -> tuple[float, float]:
    """Gd(n0) range (lower, upper) in m³ of a class: [mean/2, 2·mean), open-ended for A and H."""
    c = check_class(road_class)
    g = GD_N0[c]
    return (0.0 if c == "A" else g / 2.0, math.inf if c == "H" else g * 2.0)


def class_of(gd_n0: float) -> str:
    """The ISO 8608 class whose [half, double) range of the geometric mean contains ``gd_n0`` (m³)."""
    gd_n0 = check.positive("gd_n0", gd_n0, "m^3")
    k = math.floor(math.log(gd_n0 / GD_N0["A"], 4.0) + 0.5)
    return CLASSES[min(max(k, 0), len(CLASSES) - 1)]


def check_class(road_class: object) -> str:
    """An ISO 8608 class letter A..H (either case), upper case."""
    if isinstance(road_class, str) and road_class.upper() in GD_N0:
        return road_class.upper()
    return check.choice("road_class", road_class, tuple(CLASSES))


def gd(n: np.ndarray | float, gd_n0: float, waviness: float = WAVINESS, n0: float = N0) -> np.ndarray:
    """Displacement PSD Gd(n) in m³ at spatial frequency ``n`` (cycles/m), one-sided."""
    return gd_n0 * (np.asarray(n, dtype=float) / n0) ** (-waviness)


def gd_integral(lo: np.ndarray, hi: np.ndarray, gd_n0: float, waviness: float, n0: float = N0) -> np.ndarray:
    """∫ Gd(n) dn from ``lo`` to ``hi`` (cycles/m), m² — the variance carried by that interval."""
    lo = np.asarray(lo, dtype=float)
    hi = np.asarray(hi, dtype=float)
    if waviness == 1.0:
        return gd_n0 * n0 * np.log(hi / lo)
    e = 1.0 - waviness
    return gd_n0 * n0**waviness * (hi**e - lo**e) / e


def check_band(band: object) -> tuple[float, float]:
    """A spatial-frequency band (n_min, n_max) in cycles/m with 0 < n_min < n_max."""
    if isinstance(band, str) or not hasattr(band, "__len__") or len(band) != 2:  # type: ignore[arg-type]
        raise ValueError(f"band must be a pair (n_min, n_max) in cycles/m, got {band!r}")
    n_min = check.positive("band n_min", band[0], "cycles/m")  # type: ignore[index]
    n_max = check.positive("band n_max", band[1], "cycles/m")  # type: ignore[index]
    if not n_min < n_max:
        raise ValueError(f"band must have n_min < n_max (cycles/m), got {band!r}")
    return n_min, n_max
