"""Weighting and measuring the signals of an evaluation: every (passenger, axis, weighting) job once,
by the reference (:func:`run_exact`: each job on its own, overlap-save) or the fast path (:func:`run_fast`:
identical signals once, stacks of one length from one FFT per row; the same numbers to ~1e-13 relative).
Units: m/s² (translation), rad/s² (rotation), Hz, s."""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from hbr.comfort.frequency_weighting import apply_weighting, apply_weightings
from hbr.comfort.metrics import ROW_STACK_MAX, SignalMetrics, _metrics_of_weighted, _metrics_of_weighted_rows

#: One job: (passenger, axis, weighting name or None for the unweighted signal); a passenger is any
#: hashable key (:func:`hbr.comfort.report.evaluate_many` keys them by (set, name)).
Job = tuple[object, str, "str | None"]

#: At most this many samples in one stack of rows (2 MB of float64, its spectra twice that): rows of 10^4
#: samples took 0.55 ms of CPU a row weighted and measured in stacks of 3, 0.47-0.50 ms in stacks of 6-24
#: and no faster at 48 (wall time) (2026-12-24); the cap also bounds the memory of a large batch.
STACK_SAMPLES = 1 << 18


def run_exact(
    jobs: list[Job], prepared: dict[object, dict[str, np.ndarray]], fs: float, tau: float, running: str,
    threads: int,
) -> dict[Job, SignalMetrics | np.ndarray]:  # fmt: skip
    """The reference: every job weighted on its own by overlap-save and measured on its own."""

    def run(key: Job) -> SignalMetrics | np.ndarray:
        name, ax, w = key
        x = prepared[name][ax]
        y = x if w is None else apply_weighting(x, fs, w)
        if w == "Wf":
            return y
        return _metrics_of_weighted(y, fs, w, tau, running)

    if threads == 1:
        return {key: run(key) for key in jobs}
    with ThreadPoolExecutor(max_workers=threads) as pool:
        return dict(zip(jobs, pool.map(run, jobs), strict=True))


def run_fast(
    jobs: list[Job], prepared: dict[object, dict[str, np.ndarray]], fs: float, tau: float, running: str,
    threads: int,
) -> dict[Job, SignalMetrics | np.ndarray]:  # fmt: skip
    """The same results: identical signals (a bus's roll and pitch are every passenger's) weighted once,
    signals of one length that need the same weightings stacked, each stack weighted from one FFT per row
    and measured row-vectorised."""
    unique: list[np.ndarray] = []
    by_fingerprint: dict[tuple[int, float, float, float], list[int]] = {}
    uid: dict[tuple[object, str], int] = {}
    needs: dict[int, set[str | None]] = {}
    by_id: dict[int, tuple[np.ndarray, int]] = {}  # arrays seen: one object given twice is one signal
    for name, ax, w in jobs:
        if (name, ax) not in uid:
            x = prepared[name][ax]
            seen = by_id.get(id(x))
            if seen is not None and seen[0] is x:
                u = seen[1]
            else:
                fp = (x.size, float(x[0]), float(x[x.size // 2]), float(x[-1]))
                same = [u for u in by_fingerprint.get(fp, []) if np.array_equal(unique[u], x)]
                if same:
                    u = same[0]
                else:
                    u = len(unique)
                    by_fingerprint.setdefault(fp, []).append(u)
                    unique.append(x)
                by_id[id(x)] = (x, u)
            uid[(name, ax)] = u
        needs.setdefault(uid[(name, ax)], set()).add(w)
    groups: dict[tuple[int, frozenset[str | None]], list[int]] = {}
    for u, ws in needs.items():
        groups.setdefault((unique[u].size, frozenset(ws)), []).append(u)
    results: dict[tuple[int, str | None], SignalMetrics | np.ndarray] = {}
    for (n, ws), uids in groups.items():
        names = sorted(w for w in ws if w is not None)
        # Long rows one at a time (no stacked copies of hour-long records), short ones stacked, up to
        # STACK_SAMPLES per stack.
        per = max(1, STACK_SAMPLES // n) if n <= ROW_STACK_MAX else 1
        for batch in (uids[k : k + per] for k in range(0, len(uids), per)):
            x = np.stack([unique[u] for u in batch]) if len(batch) > 1 else unique[batch[0]][None, :]
            weighted: dict[str | None, np.ndarray] = {None: x}
            if names:
                weighted.update(apply_weightings(x, fs, names, threads=threads))
            for w in ws:
                if w == "Wf":
                    rows: list[SignalMetrics | np.ndarray] = list(weighted[w])
                else:
                    rows = list(_metrics_of_weighted_rows(weighted[w], fs, w, tau, running))
                results.update(((u, w), r) for u, r in zip(batch, rows, strict=True))
    return {(name, ax, w): results[(uid[(name, ax)], w)] for name, ax, w in jobs}
