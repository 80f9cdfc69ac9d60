"""Helpers shared by the benchmark modules: repeated timing, the machine's read bandwidth, and
measurements run in a child process."""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time
from collections.abc import Callable

import numpy as np


def median_time(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> float:
    """Median wall time of ``fn()`` in seconds over ``repeats`` runs after ``warmup`` runs."""
    return timings(fn, repeats, warmup)["median"]


def read_bandwidth_gbps(size_bytes: int = 512 * 2**20, repeats: int = 5) -> float:
    """Single-core read bandwidth in GB/s: median time of summing a large array (memory-bound)."""
    a = np.ones(size_bytes // 8)
    t = median_time(lambda: a.sum(), repeats=repeats)
    return size_bytes / t / 1e9


def missing(*peers: str) -> dict[str, object]:
    """The result of a benchmark whose peer is not installed: reported, never silently skipped."""
    return {
        "value": None,
        "missing": list(peers),
        "meaning": f"peer not installed: pip install '.[bench]' ({', '.join(peers)})",
    }


def stats(values: list[float]) -> dict[str, float]:
    """Median, min and max of repeated measurements."""
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def paired_times(
    hbr: Callable[[], object], peer: Callable[[], object], repeats: int, warmup: int = 1
) -> tuple[list[float], list[float]]:
    """Wall times (s) of ``hbr()`` and ``peer()`` run alternately ``repeats`` times after ``warmup``
    rounds: both meet the same load of a shared machine, and each repeat gives one ratio."""
    for _ in range(warmup):
        hbr()
        peer()
    th, tp = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        hbr()
        t1 = time.perf_counter()
        peer()
        t2 = time.perf_counter()
        th.append(t1 - t0)
        tp.append(t2 - t1)
    return th, tp


def speedup(hbr_times: list[float], peer_times: list[float]) -> dict[str, object]:
    """A speed-up entry's numbers: value = median peer time / median hbr time, the min-max of the
    per-repeat ratios, and both sides' median and min-max (s)."""
    ratios = [p / h for h, p in zip(hbr_times, peer_times, strict=True)]
    h, p = stats(hbr_times), stats(peer_times)
    return {
        "value": p["median"] / h["median"],
        "unit": "x",
        "min": min(ratios),
        "max": max(ratios),
        "repeats": len(ratios),
        "hbr_s": h["median"],
        "hbr_s_min_max": [h["min"], h["max"]],
        "peer_s": p["median"],
        "peer_s_min_max": [p["min"], p["max"]],
    }


def repeat_times(
    fn: Callable[[], object],
    repeats: int = 5,
    warmup: int = 1,
    clock: Callable[[], float] = time.perf_counter,
) -> list[float]:
    """Times (s) of ``fn()`` on ``clock`` over ``repeats`` runs after ``warmup`` runs: wall time by default,
    the process's CPU time with ``time.process_time`` (which waiting for a busy machine's cores does not
    inflate)."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return times


def timings(fn: Callable[[], object], repeats: int = 5, warmup: int = 1) -> dict[str, float]:
    """Median, min and max wall time (s) of ``fn()`` over ``repeats`` runs after ``warmup`` runs."""
    return stats(repeat_times(fn, repeats, warmup))


def ratio_of(peer: dict[str, float], hbr: dict[str, float]) -> dict[str, float]:
    """value = median peer / median hbr; min-max: the extreme ratios of the two spreads."""
    return {
        "value": peer["median"] / hbr["median"],
        "min": peer["min"] / hbr["max"],
        "max": peer["max"] / hbr["min"],
    }


def child_json(code: str, *args: str, env: dict[str, str] | None = None, timeout: float = 3600) -> dict:
    """Run ``python -c code args...`` in a child process (its own peak memory, its own thread settings
    through ``env``) and return the JSON object of its last stdout line, or ``{"error": ...}`` with the
    last line of its stderr when it fails."""
    proc = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, timeout=timeout
    )
    if proc.returncode != 0:
        tail = proc.stderr.strip().splitlines()[-1] if proc.stderr.strip() else f"exit {proc.returncode}"
        return {"error": tail}
    return json.loads(proc.stdout.strip().splitlines()[-1])
