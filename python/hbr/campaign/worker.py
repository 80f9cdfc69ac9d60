"""What a worker does with a chunk of runs: simulate the runs, turn their comfort metrics into rows,
and (:func:`write_chunk`) store them itself, so that the parent process only counts chunks.

Each run is simulated on its own (:func:`hbr.simulate`). The lockstep many-run path
(:func:`hbr.simulation.simulate_batch`) is not used: a campaign keeps every history of a run (its
metrics need the tyre forces and the passengers' signals), and recording whole histories lane by lane
made a block of 8 slower than 8 single passes since the single pass was vectorised (2026-12-24: 44 against
53 runs/s for one worker, alternated three times).

Every engine (in-process, process pool, Dask) calls :func:`run_chunk`, so a run's rows depend on the
run number and the spec only. A run that raises becomes one row with its ``error``; the chunk goes on.

Roads are built once per worker process: :func:`worker_road` keeps each FE (or reduced) road it builds,
keyed by the scenario fields that define it, for the worker's lifetime.
"""

from __future__ import annotations

import traceback
from dataclasses import dataclass
from pathlib import Path

import pyarrow as pa

from hbr.campaign.spec import Campaign

__all__ = ["run_chunk", "write_chunk", "ChunkDone", "run_rows", "worker_road", "ROAD_FIELDS"]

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
        for passenger, metrics in _bus_metrics(result, campaign.exact).items():
            rows.append(
                {
                    "run": run,
                    "row": len(rows),
                    "vehicle": vehicle,
                    "vehicle_type": kind,
                    "passenger": passenger,
                    **per_vehicle[vehicle],
                    **params,
                    **metrics,
                    "error": None,
                }
            )
    return rows


def run_chunk(campaign: Campaign, runs: list[int], history_dir: str | None = None) -> pa.Table:
    """The rows of ``runs`` as one table; a failed run is one row with ``error`` set. BLAS runs on one
    thread here: a multi-threaded BLAS sums in an order that depends on its thread count, and a run's
    rows must not depend on where it ran (the engines run one chunk per worker process anyway)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        return _table(_rows(campaign, runs, history_dir))


def _rows(campaign: Campaign, runs: list[int], history_dir: str | None) -> list[dict[str, object]]:
    rows: list[dict[str, object]] = []
    for run in runs:
        try:
            rows.extend(run_rows(campaign, run, history_dir))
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
