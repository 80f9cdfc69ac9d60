"""What a worker does with a chunk of runs: simulate the runs, turn their comfort metrics into rows,
and (:func:`write_chunk`) store them itself, so that the parent process only counts chunks.

The bus's rigid-road runs of a chunk (no traffic stream, no loss of contact, no kept histories) go
through :func:`hbr.simulation.batch_metrics`, :data:`BATCH` at a time: the core steps them in lockstep
keeping only their accelerations, the passengers' signals are formed from them as ``simulate`` forms
them, and each run's metrics are ``simulate(...).metrics()``'s bit for bit. The bus's reduced-road runs
of a campaign that varies only what :data:`LOCKSTEP_VARY` names (the roughness, the contact solve: the
tyres are at the same places in every run) go the same way on copies of the worker's reduced road, eight
runs a lockstep block of the core (``hbr._core.simulate_lockstep``); their metrics equal ``simulate``'s
to round-off (~1e-11 relative). Which way a run goes depends on the spec alone, so its rows never
depend on which runs shared its chunk. The other runs, and a run the batch reports failed (so that its
error row is the single run's), are simulated one by one (:func:`hbr.simulate`).

Every engine (in-process, process pool, Dask) calls :func:`run_chunk`, so a run's rows depend on the
run number and the spec only. A run that raises becomes one row with its ``error``; the chunk goes on.

Roads are built once per worker process: :func:`worker_road` keeps each FE (or reduced) road it builds,
keyed by the scenario fields that define it, for the worker's lifetime.
"""

from __future__ import annotations

import os
import traceback
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa

from hbr import _allocator
from hbr.campaign.spec import Campaign

__all__ = ["run_chunk", "write_chunk", "ChunkDone", "run_rows", "worker_road", "ROAD_FIELDS", "BATCH"]

#: Runs stepped together: one lockstep block of the core on the rigid road (hbr._core.simulate_batch's 8
#: lanes, keeping their accelerations: ~1.2 MB a run of the paper's pass), one on the reduced road
#: (hbr._core.simulate_lockstep's 8 lanes).
BATCH = 8

#: Scenario fields a campaign may vary while its reduced-road runs still step in lockstep: the ones that
#: change the roughness or the contact solve, never where the tyres are (a lockstep block shares its
#: tyres' places; a run alone in a block costs the block, ~4 single passes on the default mesh).
LOCKSTEP_VARY = frozenset(
    {
        "road_class",
        "seed",
        "profile_method",
        "profile_dx",
        "profile_file",
        "contact_loss",
        "coupling",
        "eps",
        "max_iter",
    }
)

#: Scenario fields that define a built road (two runs with equal values share one).
ROAD_FIELDS = ("road_model", "mesh", "element", "friction", "lane", "pavement_points")

#: This process's built roads, by ROAD_FIELDS values.
_ROADS: dict[tuple, object] = {}

#: Columns every chunk has, with their types (the others are inferred from the values).
FIXED_COLUMNS = {
    "run": pa.int64(),
    "row": pa.int64(),
    "vehicle": pa.int64(),
    "vehicle_type": pa.string(),
    "passenger": pa.string(),
    "error": pa.string(),
}


def _full_road(scenario, systems):
    from hbr.road_models import fe_road

    return fe_road(scenario)


def _reduced_road(scenario, systems):
    from hbr.road_models import reduced_road

    return reduced_road(scenario, list(systems))


def _reduced_key(scenario, systems) -> tuple:
    # A reduced basis is built for the wheel paths (and footprints, which depend on the load) of the
    # pass's vehicles and for its tolerance (hbr.road_models.reduced_road).
    from hbr.road_models import wheel_paths

    return (repr(scenario.reduced_tol), wheel_paths(list(systems), 0.0).tobytes())


#: How a worker builds each flexible road model: road_model -> (build(scenario, systems), key(scenario,
#: systems): what else, beyond ROAD_FIELDS, identifies a built road), with ``systems`` the VehicleSystems
#: of the pass. The reduced road comes from its disk cache once per worker, then from memory.
ROAD_BUILDERS: dict[str, tuple] = {
    "full": (_full_road, lambda scenario, systems: ()),
    "reduced": (_reduced_road, _reduced_key),
}


def worker_road(scenario, systems=()) -> object | None:
    """The built road of ``scenario`` for this worker (None on the rigid road and for road models not in
    :data:`ROAD_BUILDERS`): built on first use, then reused by every run of this process with the same
    road fields."""
    if scenario.road_model not in ROAD_BUILDERS:
        return None
    build, extra = ROAD_BUILDERS[scenario.road_model]
    key = (*(repr(getattr(scenario, f)) for f in ROAD_FIELDS), *extra(scenario, systems))
    if key not in _ROADS:
        _ROADS[key] = build(scenario, systems)
    return _ROADS[key]


#: This process's bus systems, by the scenario fields that define one.
_SYSTEMS: dict[tuple, object] = {}


def bus_system(scenario):
    """The scenario's bus (:meth:`hbr.scenario.Scenario.bus`) as a VehicleSystem, assembled once per
    worker for each (load, passengers, tyre contact)."""
    key = (repr(scenario.load), repr(scenario.passengers), scenario.tyre_contact)
    if key not in _SYSTEMS:
        _SYSTEMS[key] = scenario.bus().system()
    return _SYSTEMS[key]


def _bus_metrics(result, exact: bool) -> dict[str, dict[str, object]]:
    """{passenger: flat metrics} of one bus's pass (:meth:`hbr.result.Result.metrics`)."""
    return result.metrics(exact=exact)


def run_rows(campaign: Campaign, run: int, history_dir: str | None = None) -> list[dict[str, object]]:
    """The rows of run ``run`` (raises what the run raises). With ``campaign.keep_histories`` each pass
    is saved to ``history_dir/run-NNNNNNN-vehicle-V.npz``."""
    from hbr.simulation import simulate

    plan = campaign.plan(run)
    params = dict(plan.params)
    if campaign.traffic is None:
        system = bus_system(plan.scenario)
        passes = [
            (0, "bus", simulate(plan.scenario, system=system, road=worker_road(plan.scenario, [system])))
        ]
        per_vehicle: list[dict[str, object]] = [{}]
    else:
        from hbr.traffic import simulate_stream, stream_systems

        stream = campaign.traffic.sample(plan.scenario, plan.traffic_seed)
        params.update(stream.columns())
        systems = stream_systems(plan.scenario, stream)
        road = worker_road(plan.scenario, systems)
        passes = simulate_stream(plan.scenario, stream, road=road, systems=systems)
        per_vehicle = [
            {"vehicle_offset_m": v.offset, "vehicle_headway_s": v.headway, "vehicle_load": v.load}
            for v in stream.vehicles
        ]
    return _pass_rows(campaign, run, params, passes, per_vehicle, history_dir)


def _pass_rows(campaign, run, params, passes, per_vehicle, history_dir) -> list[dict[str, object]]:
    """The rows of one run from its passes [(vehicle index, vehicle type, Result)]."""
    rows: list[dict[str, object]] = []
    for vehicle, kind, result in passes:
        if campaign.keep_histories and history_dir is not None:
            result.save(Path(history_dir) / f"run-{run:07d}-vehicle-{vehicle}.npz")
        if not result.seats:
            continue
        rows.extend(
            _metric_rows(
                run,
                len(rows),
                vehicle,
                kind,
                per_vehicle[vehicle],
                params,
                _bus_metrics(result, campaign.exact),
            )
        )
    return rows


def _metric_rows(run, first_row, vehicle, kind, per_vehicle, params, metrics) -> list[dict[str, object]]:
    """One row per passenger of one vehicle's pass, numbered from ``first_row``."""
    return [
        {
            "run": run,
            "row": first_row + k,
            "vehicle": vehicle,
            "vehicle_type": kind,
            "passenger": passenger,
            **per_vehicle,
            **params,
            **values,
            "error": None,
        }
        for k, (passenger, values) in enumerate(metrics.items())
    ]


def _batched_rows(campaign: Campaign, runs: list[int]) -> dict[int, list[dict[str, object]]]:
    """{run: rows} of the bus's rigid-road runs of ``runs`` that succeed, through
    :func:`hbr.simulation.batch_metrics` (:data:`BATCH` runs a call); the other runs are left out (run
    alone, they report their own errors)."""
    from hbr.simulation import batch_metrics

    if campaign.traffic is not None or campaign.keep_histories:
        return {}
    plans, roads = [], []
    lockstep = set(campaign.vary) <= LOCKSTEP_VARY  # the spec's tyres are where every run's are
    for run in runs:
        try:
            plan = campaign.plan(run)
            sc = plan.scenario
            if not sc.passengers:
                continue
            if sc.road_model == "rigid" and not sc.contact_loss:
                road = None
            elif sc.road_model == "reduced" and lockstep:
                road = worker_road(sc, [bus_system(sc)])
            else:
                continue
        except Exception:  # the single run reports it
            continue
        plans.append(plan)
        roads.append(road)
    out: dict[int, list[dict[str, object]]] = {}
    for b in range(0, len(plans), BATCH):
        part = plans[b : b + BATCH]
        systems = [bus_system(p.scenario) for p in part]
        scenarios = [p.scenario for p in part]
        got = batch_metrics(scenarios, systems=systems, exact=campaign.exact, roads=roads[b : b + BATCH])
        for plan, metrics in zip(part, got, strict=True):
            if not isinstance(metrics, Exception):
                out[plan.run] = _metric_rows(plan.run, 0, 0, "bus", {}, dict(plan.params), metrics)
    return out


def run_chunk(campaign: Campaign, runs: list[int], history_dir: str | None = None) -> pa.Table:
    """The rows of ``runs`` as one table; a failed run is one row with ``error`` set. BLAS runs on one
    thread here: a multi-threaded BLAS sums in an order that depends on its thread count, and a run's
    rows must not depend on where it ran (the engines run one chunk per worker process anyway)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"), heap_for_runs():
        return _table(_rows(campaign, runs, history_dir))


#: What a chunk runs with: arrays up to 16 MB from the heap, up to 256 MB of freed heap kept.
_RUN_MMAP_THRESHOLD, _RUN_TRIM_THRESHOLD = 16 << 20, 256 << 20


@contextmanager
def heap_for_runs(libc=None) -> Iterator[None]:
    """glibc's heap thresholds raised for the chunk when the environment fixed them
    (``MALLOC_TRIM_THRESHOLD_`` / ``MALLOC_MMAP_THRESHOLD_``), then put back and the kept memory
    released. Dask's workers start with ``MALLOC_TRIM_THRESHOLD_=65536``, and a fixed threshold turns
    off glibc's adaptive one: every array above 128 kB is then mapped fresh and faulted in, and a run
    allocates dozens of them (FFT buffers, histories): a chunk of 75 paper runs measured 0.69 s in a
    process without it, 1.07 s with it (2026-12-24). Elsewhere it does nothing: without such a variable
    ``import hbr`` raised the thresholds for the whole process (:mod:`hbr._allocator`), and other C
    libraries have no such thresholds. ``libc``: the library to call (tests)."""
    fixed = [os.environ.get(k) for k in _allocator.ENV_THRESHOLDS]
    lib = None
    if any(v is not None for v in fixed):
        lib = libc if libc is not None else _allocator.glibc()
    try:
        trim, mmap = (int(v) if v is not None else _allocator.GLIBC_DEFAULT_THRESHOLD for v in fixed)
    except ValueError:  # glibc ignores a malformed value too
        lib = None
    if lib is None:
        yield
        return
    lib.mallopt(_allocator.M_MMAP_THRESHOLD, _RUN_MMAP_THRESHOLD)
    lib.mallopt(_allocator.M_TRIM_THRESHOLD, _RUN_TRIM_THRESHOLD)
    try:
        yield
    finally:
        lib.mallopt(_allocator.M_MMAP_THRESHOLD, mmap)
        lib.mallopt(_allocator.M_TRIM_THRESHOLD, trim)
        lib.malloc_trim(0)


def _rows(campaign: Campaign, runs: list[int], history_dir: str | None) -> list[dict[str, object]]:
    batched = _batched_rows(campaign, runs)
    rows: list[dict[str, object]] = []
    for run in runs:
        try:
            rows.extend(batched.pop(run) if run in batched else run_rows(campaign, run, history_dir))
        except Exception as exc:  # a failed run is recorded and the campaign goes on
            last = traceback.extract_tb(exc.__traceback__)[-1:] or [None]
            where = f" (at {last[0].filename}:{last[0].lineno})" if last[0] is not None else ""
            rows.append({"run": run, "row": 0, "error": f"{type(exc).__name__}: {exc}{where}"})
    return rows


@dataclass(frozen=True)
class ChunkDone:
    """What a worker tells the parent of a chunk: its runs, and its table when the worker did not store
    it (:func:`write_chunk`: every run failed, and the campaign stops if none has succeeded yet; or the
    worker is on another machine): the parent writes it."""

    runs: list[int]
    table: pa.Table | None = None


def write_chunk(campaign: Campaign, runs: list[int], store_path: str, history_dir: str | None) -> ChunkDone:
    """:func:`run_chunk`, its table written into the store at ``store_path`` by this process
    (atomically, :func:`hbr.campaign.store.write_chunk_file`) unless every run failed."""
    from hbr.campaign.store import write_chunk_file

    table = run_chunk(campaign, runs, history_dir)
    if table.column("error").null_count == 0:
        return ChunkDone(list(runs), table)
    write_chunk_file(Path(store_path) / "chunks", table)
    return ChunkDone(list(runs))


def _table(rows: list[dict[str, object]]) -> pa.Table:
    names: dict[str, None] = dict.fromkeys(k for k in FIXED_COLUMNS if k != "error")
    for r in rows:
        names.update(dict.fromkeys(r))
    names.pop("error", None)
    names["error"] = None
    columns = {}
    for name in names:
        values = [r.get(name) for r in rows]
        columns[name] = pa.array(values, type=FIXED_COLUMNS.get(name))
    return pa.table(columns)
