"""Many passes at once: rigid-road runs of one vehicle system through the core's lockstep batch, the
others one by one (:func:`simulate_batch`: whole Results; :func:`batch_metrics`: only their comfort
metrics, from the accelerations alone)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from hbr import _core
from hbr import _validate as check
from hbr.result import Result, _metrics_of_histories, _metrics_of_many_histories
from hbr.scenario import Scenario
from hbr.simulation.initial_state import _initial_state
from hbr.simulation.outputs import _eval_start, _passenger_histories, _result
from hbr.simulation.placement import _place, _Placement, _queue
from hbr.simulation.run import simulate
from hbr.vehicle import VehicleSystem

#: One lockstep member: (entry index, its system, its placement, its core vehicle dict).
_Member = tuple[int, VehicleSystem, _Placement, dict]


def simulate_batch(
    scenarios: list[Scenario], *, systems: VehicleSystem | list[VehicleSystem] | None = None, threads: int = 1
) -> list[Result | Exception]:
    """Many passes, entry i what ``simulate(scenarios[i], system=systems[i])`` returns — bit for bit —
    or the exception it raises (returned, not raised). Rigid-road runs without loss of contact of one
    vehicle system (the same object), dt, beta and gamma go through the core together
    (``hbr._core.simulate_batch``: lockstep, the runs along the SIMD lanes of each step's product);
    ``threads`` (>= 1) spreads them over threads, which changes no result. A system is checked against a
    ``dt`` (its highest mode) once per call. The other runs (flexible
    roads, loss of contact: each step a contact solve) go through :func:`simulate` one by one.
    ``systems``: one :class:`~hbr.vehicle.VehicleSystem` for every run, one per scenario, or None (each
    scenario's bus).
    """

    def named(i: int, system: VehicleSystem, place: _Placement, res: dict) -> Result:
        # The rigid road's own loop takes no contact iterations and does not deflect.
        info = {"iterations": np.zeros(place.n_steps + 1, np.uint64)}
        return _result(scenarios[i], system, res, info, place, None, np.zeros(len(system.contact_dof)))

    def finish(done: list[tuple[_Member, dict]]) -> list:
        return [_attempt(named, i, system, place, res) for (i, system, place, _), res in done]

    return _lockstep(
        scenarios, systems, threads, "all", lambda sc, system: simulate(sc, system=system), finish
    )


def batch_metrics(
    scenarios: list[Scenario],
    *,
    systems: VehicleSystem | list[VehicleSystem] | None = None,
    exact: bool = False,
    motion_sickness: bool | None = None,
    threads: int = 1,
) -> list[dict[str, dict[str, object]] | Exception]:
    """Entry i what ``simulate(scenarios[i], system=systems[i]).metrics(exact=exact,
    motion_sickness=motion_sickness)`` returns — bit for bit — or the exception it raises (returned).
    What a Monte Carlo campaign keeps of a run, without its whole Result: the rigid-road runs of
    :func:`simulate_batch`'s lockstep groups keep only their accelerations in the core (what the
    passengers' signals are formed from, as ``simulate`` forms them), the others run through
    ``simulate`` one by one, and so does a lockstep run whose accelerations are not all finite (so that
    its error is ``simulate``'s). ``systems`` as in :func:`simulate_batch` (runs step together only when
    they share one system object); ``threads``: the core's threads (the metrics use one).
    """

    def alone(sc: Scenario, system: VehicleSystem) -> dict[str, dict[str, object]]:
        return simulate(sc, system=system).metrics(exact=exact, motion_sickness=motion_sickness)

    def metrics(done: list[tuple[_Member, dict]]) -> list:
        out: list = [None] * len(done)
        passes, where = [], []
        for k, ((i, system, place, _), res) in enumerate(done):
            sc, a = scenarios[i], res["a"]
            if not check.all_finite(a):  # simulate's Result.validate refuses it: let it say so
                out[k] = _attempt(alone, sc, system)
                continue
            # Only the evaluated samples (after the lead-in) are formed: the rows are the same, row by row.
            e = _eval_start(sc)
            try:
                seats, humans, positions = _passenger_histories(system, a[e:], own_copies=False)
            except Exception as exc:
                out[k] = exc
                continue
            # dt as Result.dt forms it from t = arange(n) * sc.dt: t[1] - t[0] is sc.dt itself; the
            # scenario's fields as Result.scenario holds them, for the messages.
            for_messages = {"distance": sc.distance, "speed_kmh": sc.speed_kmh}
            passes.append((seats, humans, positions, place.n_steps + 1 - e, 0, float(sc.dt), for_messages))
            where.append(k)
        options = dict(exact=exact, motion_sickness=motion_sickness)
        try:  # the comfort of the whole group together ...
            values = _metrics_of_many_histories(passes, **options)  # type: ignore[arg-type]
        except Exception:  # ... unless one pass is refused: then each on its own, with its own error
            values = [_attempt(_metrics_of_histories, *p, **options) for p in passes]
        for k, value in zip(where, values, strict=True):
            out[k] = value
        return out

    return _lockstep(scenarios, systems, threads, "accelerations", alone, metrics)


def _lockstep(
    scenarios: list[Scenario],
    systems: VehicleSystem | list[VehicleSystem] | None,
    threads: int,
    record: str,
    alone: Callable[[Scenario, VehicleSystem], object],
    finish: Callable[[list[tuple[_Member, dict]]], list],
) -> list:
    """Entry i: for the rigid-road runs without loss of contact, stepped together per (system, dt, beta,
    gamma) by the core keeping ``record``, its value of ``finish([(member, core output), ...])`` (one
    value or exception per member of a group, in order); ``alone(sc, system)`` of the others; any
    exception either raises, returned in its place."""
    scenarios = list(scenarios)
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    if systems is None or isinstance(systems, VehicleSystem):
        systems = [systems] * len(scenarios)
    if len(systems) != len(scenarios):
        raise ValueError(f"systems has {len(systems)} entries for {len(scenarios)} scenarios")
    out: list = [None] * len(scenarios)
    groups: dict[tuple, list[_Member]] = {}
    # A system's check against dt (its modes) is the same for every run with that dt: done once.
    queues: dict[tuple, tuple] = {}
    for i, (sc, system) in enumerate(zip(scenarios, systems, strict=True)):
        try:
            system = system if system is not None else sc.bus().system()
            if sc.road_model != "rigid" or sc.contact_loss:
                out[i] = alone(sc, system)
                continue
            key = (id(system), sc.dt)
            if key not in queues:
                queues[key] = _queue(sc, [(system, 0.0)])
            syss, offsets = queues[key]
            place = _place(sc, syss, offsets, None, None)
            (core,), _, _ = _initial_state(sc, syss, place, None)
        except Exception as exc:
            out[i] = exc
            continue
        groups.setdefault((id(system), sc.dt, sc.beta, sc.gamma), []).append((i, system, place, core))
    for members in groups.values():
        sc0, core0 = scenarios[members[0][0]], members[0][3]
        profiles, runs = [], []
        for _, _, place, core in members:
            prof = place.profile
            runs.append({k: core[k] for k in ("x0", "y0", "speed", "q0", "v0")})
            runs[-1].update(n_steps=place.n_steps, profile=len(profiles))
            profiles.append((float(prof.x[0]), float(prof.dx), np.ascontiguousarray(prof.z, dtype=float)))
        got = _core.simulate_batch(
            core0, profiles, runs, sc0.dt, sc0.beta, sc0.gamma, threads=threads, record=record
        )
        done = []
        for member, res in zip(members, got, strict=True):
            if isinstance(res, Exception):
                out[member[0]] = res
            else:
                done.append((member, res))
        for (member, _), value in zip(done, finish(done), strict=True):
            out[member[0]] = value
    return out


def _attempt(f: Callable, *args, **kwargs) -> object:
    """``f(*args, **kwargs)``, or the exception it raises."""
    try:
        return f(*args, **kwargs)
    except Exception as exc:
        return exc
