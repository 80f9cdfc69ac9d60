"""Campaign benchmarks (issue 12): runs per second and parallel efficiency of hbr.campaign.

The run: the paper's case (class B, 36 km/h, 20 m lead-in + 100 m, dt 1 ms: 12 000 steps, 13 DOF) with a
new roughness per run, every metric of Result.metrics() for its three passengers, rows written to the
Parquet store. Times are wall times of the whole campaign call (planning, engine start, store writes).
Efficiency = T(1 worker, in this process) / (2 · T(2 workers)), measured side by side in each repeat.
"""

from __future__ import annotations

import shutil
import statistics
import tempfile
import time
from pathlib import Path

import hbr
from hbr.campaign import Campaign, run

REPEATS = 3


def _campaign(runs: int, road_model: str = "rigid") -> Campaign:
    return Campaign(hbr.Scenario(road_model=road_model), runs=runs, seed=12)


def _timed(campaign: Campaign, **engine) -> float:
    out = Path(tempfile.mkdtemp(prefix="hbr-bench-campaign-"))
    try:
        t0 = time.perf_counter()
        st = run(campaign, out / "store", progress=False, **engine)
        dt = time.perf_counter() - t0
        if st.failed or st.missing:
            raise RuntimeError(f"benchmark campaign incomplete: {st.text()}")
        return dt
    finally:
        shutil.rmtree(out, ignore_errors=True)


def _stats(values: list[float]) -> dict[str, float]:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def _first_pool_ready_s() -> float:
    """Seconds from a local pool's creation to its process's first answer. The first pool of a process
    starts the forkserver (hbr imported in it, as in a spawned process); later pools fork from it. The
    CLI's one campaign pays this within its time; the repeats below start their pools after it."""
    from concurrent.futures import ProcessPoolExecutor

    from hbr.campaign.engine import pool_context

    t0 = time.perf_counter()
    with ProcessPoolExecutor(1, mp_context=pool_context()) as pool:
        pool.submit(time.perf_counter).result()
    return time.perf_counter() - t0


def campaign_rigid_runs_per_s(quick: bool) -> dict:
    runs = 150 if quick else 600
    ready_s = _first_pool_ready_s()
    _timed(_campaign(8), workers=2)  # warm the file cache and the imports
    rates = [runs / _timed(_campaign(runs), workers=2) for _ in range(1 if quick else REPEATS)]
    s = _stats(rates)
    return {
        "value": s["median"],
        "unit": "runs/s",
        "meaning": f"paper case, rigid road, full metrics, store writes, 2 local workers, {runs} runs "
        "(target >= 150)",
        "min": s["min"],
        "max": s["max"],
        "runs": runs,
        "first_pool_ready_s": ready_s,
        "note": "first_pool_ready_s: the first pool of the process (it starts the forkserver the later "
        "pools fork from, ~1 s once per process); every repeat's own pool start is in its time",
    }


_BARE = """
import sys, hbr
from hbr.campaign import Campaign
from hbr.campaign.worker import run_chunk
runs, first, last = map(int, sys.argv[1:])
run_chunk(Campaign(hbr.Scenario(), runs=runs, seed=12), list(range(first, last)))
"""


def _bare_parallel(runs: int) -> float:
    """Wall time of two fresh processes each computing half the runs' rows (no engine, no store): the
    ideal a 2-worker engine is measured against, on the machine as it is during this run."""
    import subprocess
    import sys

    half = runs // 2
    t0 = time.perf_counter()
    procs = [
        subprocess.Popen([sys.executable, "-c", _BARE, str(runs), str(a), str(b)])
        for a, b in ((0, half), (half, runs))
    ]
    if any(p.wait() for p in procs):
        raise RuntimeError("a bare worker process failed")
    return time.perf_counter() - t0


def _efficiency(quick: bool, **engine) -> dict:
    runs = 150 if quick else 600
    _first_pool_ready_s()  # the forkserver, once per process (as for campaign_rigid_runs_per_s)
    _timed(_campaign(8), workers=1)
    ratios, vs_bare, t1s, t2s, tbs = [], [], [], [], []
    for _ in range(1 if quick else REPEATS):
        t1 = _timed(_campaign(runs), workers=1)
        t2 = _timed(_campaign(runs), workers=2, **engine)
        tb = _bare_parallel(runs)
        ratios.append(t1 / (2 * t2))
        vs_bare.append(tb / t2)
        t1s.append(t1)
        t2s.append(t2)
        tbs.append(tb)
    s = _stats(ratios)
    b = _stats(vs_bare)
    return {
        "value": s["median"],
        "unit": "",
        "min": s["min"],
        "max": s["max"],
        "runs": runs,
        "t1_s": statistics.median(t1s),
        "t2_s": statistics.median(t2s),
        "bare_2_processes_s": statistics.median(tbs),
        "vs_bare_2_processes": b["median"],
        "vs_bare_min": b["min"],
        "vs_bare_max": b["max"],
        "note": "vs_bare_2_processes = T(two bare processes, each half the runs, started cold) / T(engine): "
        "the engine's overhead on the machine as it is (a shared machine gives 2 workers less than 2 cores)",
    }


def campaign_efficiency_local_2(quick: bool) -> dict:
    out = _efficiency(quick)
    out["meaning"] = (
        "T(1 worker, in-process) / (2 T(2 local workers)), pool start included, paper case (target >= 0.8)"
    )
    return out


def campaign_efficiency_dask_2(quick: bool) -> dict:
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        from _common import missing

        return missing("dask[distributed]")
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    client = Client(cluster)
    start = time.perf_counter() - t0
    try:
        _timed(_campaign(8), client=client)  # workers import hbr once
        out = _efficiency(quick, client=client)
    finally:
        client.close()
        cluster.close()
    out["meaning"] = (
        "T(1 worker, in-process) / (2 T(Dask LocalCluster of 2)), cluster started beforehand (as a cluster "
        "is), paper case (target >= 0.8)"
    )
    out["cluster_start_s"] = start
    return out


def campaign_reduced_runs_per_s(quick: bool) -> dict:
    runs = 20 if quick else 100
    camp = Campaign(hbr.Scenario(road_model="reduced", mesh="default"), runs=runs, seed=12)
    _timed(Campaign(camp.base, runs=2, seed=12), workers=2)  # builds (and caches) the reduced road
    s = _stats([runs / _timed(camp, workers=2) for _ in range(1 if quick else REPEATS)])
    return {
        "value": s["median"],
        "unit": "runs/s",
        "meaning": f"paper case, default-mesh reduced road, 2 local workers, {runs} runs (target >= 30)",
        "min": s["min"],
        "max": s["max"],
        "runs": runs,
        "note": "a new roughness per run only: the runs step eight at a time in lockstep on copies of the "
        "reduced road (hbr._core.simulate_lockstep)",
    }


BENCHES = {
    "campaign_rigid_runs_per_s": campaign_rigid_runs_per_s,
    "campaign_efficiency_local_2": campaign_efficiency_local_2,
    "campaign_efficiency_dask_2": campaign_efficiency_dask_2,
    "campaign_reduced_runs_per_s": campaign_reduced_runs_per_s,
}
