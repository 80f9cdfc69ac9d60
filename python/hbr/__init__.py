"""hbr — human–bus–road coupled vibration and passenger comfort.

Implements Wang, Zhang & Kong, "Study on Passenger Comfort Based on Human–Bus–Road Coupled
Vibration" (Appl. Sci. 2020) and goes beyond it. SI units everywhere (m, s, kg, N, rad).
"""

from __future__ import annotations

from hbr import _allocator, _core
from hbr.errors import FactorizationError, HbrError, ResultFileError, SimulationError

_allocator.tune()  # glibc's heap thresholds for arrays of 0.1-16 MB (hbr._allocator says why)

__version__ = _core.build_info()["hbr"]

__all__ = [
    "Bus",
    "Passenger",
    "Result",
    "Scenario",
    "Seat",
    "simulate",
    "FactorizationError",
    "HbrError",
    "ResultFileError",
    "SimulationError",
    "__version__",
    "build_info",
]


# Submodules load on first use (``hbr.roughness``, ``hbr.comfort`` ...), keeping ``import hbr`` fast.
_SUBMODULES = {
    "campaign",
    "cli",
    "comfort",
    "linalg",
    "pavement",
    "result",
    "roughness",
    "scenario",
    "simulation",
    "vehicle",
}
# Top-level names and the submodule each lives in.
_NAMES = {
    "Scenario": "scenario",
    "simulate": "simulation",
    "Result": "result",
    "Bus": "vehicle",
    "Passenger": "vehicle",
    "Seat": "vehicle",
    "Pavement": "pavement",
}


def __dir__() -> list[str]:
    """The module's names and those loaded on first use (tab completion sees them)."""
    public = {n for n in globals() if not n.startswith("_") and n != "annotations"}
    return sorted(public | {"__version__"} | _SUBMODULES | set(_NAMES))


def __getattr__(name: str) -> object:
    import importlib

    if name in _SUBMODULES:
        return importlib.import_module(f"hbr.{name}")
    if name in _NAMES:
        return getattr(importlib.import_module(f"hbr.{_NAMES[name]}"), name)
    raise AttributeError(f"module 'hbr' has no attribute {name!r}")


def build_info() -> dict[str, object]:
    """Versions of hbr and of its compiled core's crates, thread count, parallel paths, and what was done
    to glibc's heap thresholds at import (``"allocator"``, :mod:`hbr._allocator`)."""
    return {**_core.build_info(), "allocator": _allocator.STATE}
