"""Memory available to this process, and the refusal of work that would not fit (before allocating).

Both are the core's (rust/src/memory.rs): one MemAvailable reader and one message for every refusal,
Python's sizes (roughness synthesis, result files) included. Python only names what it would allocate."""

from __future__ import annotations

from hbr import _core


def available_bytes() -> int | None:
    """MemAvailable of /proc/meminfo in bytes (None where there is no such file)."""
    return _core.available_memory()


def check_fits(what: str, need: float, remedy: str, limit: int | None = None) -> None:
    """Refuse ``what`` (needing ``need`` bytes) with a ``MemoryError`` when more than ``limit`` (default:
    MemAvailable): "``what`` would need … GB but only … GB are available (source); ``remedy``"."""
    _core.check_memory(what, float(need), remedy, limit)
