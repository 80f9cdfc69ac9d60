"""Many passes at once: rigid-road runs of one vehicle system through the core's lockstep batch, the
others one by one (:func:`simulate_batch`: whole Results; :func:`batch_metrics`: only their comfort
metrics, from the accelerations alone, and there also reduced-road runs in lockstep on copies of one
reduced road)."""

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
    roads: list | None = None,
) -> list[dict[str, dict[str, object]] | Exception]:
    """Entry i what ``simulate(scenarios[i], system=systems[i]).metrics(exact=exact,
    motion_sickness=motion_sickness)`` returns — bit for bit — or the exception it raises (returned).
    What a Monte Carlo campaign keeps of a run, without its whole Result: the rigid-road runs of
    :func:`simulate_batch`'s lockstep groups keep only their accelerations in the core (what the
    passengers' signals are formed from, as ``simulate`` forms them), the others run through
    ``simulate`` one by one, and so does a lockstep run whose accelerations are not all finite (so that
    its error is ``simulate``'s). ``systems`` as in :func:`simulate_batch` (runs step together only when
    they share one system object); ``threads``: the core's threads (the metrics use one).

    ``roads``: per scenario the road :func:`hbr.simulate` would be given (``road=``), or None. Runs on a
    given reduced road (:func:`hbr.road_models.reduced_road`, Rayleigh damping) that share their system,
    road, dt, beta, gamma, coupling, start, speed and number of steps step in lockstep on copies of it
    (``hbr._core.simulate_lockstep``: the tyres' footprint loads and the road's flexibility formed once a
    step for eight runs, the road's sweeps with the runs along the SIMD lanes); their metrics equal
    ``simulate``'s to round-off (the road's dot products are summed in another order: ~1e-13 relative
    in the contact forces), whatever the other runs of the call, and always go this way, alone or not,
    so a run's values do not depend on its company.
    """

    def alone(sc: Scenario, system: VehicleSystem) -> dict[str, dict[str, object]]:
        return simulate(sc, system=system).metrics(exact=exact, motion_sickness=motion_sickness)

    def metrics(done: list[tuple[_Member, dict]]) -> list:
        out: list = [None] * len(done)
        passes, where = [], []
        for k, ((i, system, place, _), res) in enumerate(done):
            sc, a = scenarios[i], res["a"]
            if not check.all_finite(a):  # simulate's Result.validate refuses it: let it say so
                road = roads[i] if roads is not None else None
                out[k] = _attempt(alone, sc, system) if road is None else _attempt(alone_on, sc, system, road)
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

    def alone_on(sc: Scenario, system: VehicleSystem, road) -> dict[str, dict[str, object]]:
        return simulate(sc, system=system, road=road).metrics(exact=exact, motion_sickness=motion_sickness)

    return _lockstep(scenarios, systems, threads, "accelerations", alone, metrics, roads, alone_on)


def _lockstep(
    scenarios: list[Scenario],
    systems: VehicleSystem | list[VehicleSystem] | None,
    threads: int,
    record: str,
    alone: Callable[[Scenario, VehicleSystem], object],
    finish: Callable[[list[tuple[_Member, dict]]], list],
    roads: list | None = None,
    alone_on: Callable[[Scenario, VehicleSystem, object], object] | None = None,
) -> list:
    """Entry i: for the rigid-road runs without loss of contact, stepped together per (system, dt, beta,
    gamma) by the core keeping ``record``, its value of ``finish([(member, core output), ...])`` (one
    value or exception per member of a group, in order); ``alone(sc, system)`` of the others; any
    exception either raises, returned in its place. With ``roads`` and ``alone_on``, the runs on a given
    reduced road that :func:`_reduced_lockstep_ok` admits step together per system, road, Newmark
    constants, coupling and placement (``_core.simulate_lockstep``), the other runs on a given road go
    through ``alone_on(sc, system, road)``."""
    scenarios = list(scenarios)
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    if systems is None or isinstance(systems, VehicleSystem):
        systems = [systems] * len(scenarios)
    if len(systems) != len(scenarios):
        raise ValueError(f"systems has {len(systems)} entries for {len(scenarios)} scenarios")
    roads = list(roads) if roads is not None else [None] * len(scenarios)
    if len(roads) != len(scenarios):
        raise ValueError(f"roads has {len(roads)} entries for {len(scenarios)} scenarios")
    out: list = [None] * len(scenarios)
    groups: dict[tuple, list[_Member]] = {}
    flexible: dict[tuple, list[tuple[_Member, object]]] = {}
    # A system's check against dt (its modes) is the same for every run with that dt: done once.
    queues: dict[tuple, tuple] = {}
    for i, (sc, system, road) in enumerate(zip(scenarios, systems, roads, strict=True)):
        try:
            system = system if system is not None else sc.bus().system()
            if road is not None and alone_on is not None:
                if not _reduced_lockstep_ok(sc, road):
                    out[i] = alone_on(sc, system, road)
                    continue
                if (id(system), sc.dt) not in queues:
                    queues[(id(system), sc.dt)] = _queue(sc, [(system, 0.0)])
                syss, offsets = queues[(id(system), sc.dt)]
                place = _place(sc, syss, offsets, road, None)
                (core,), u0, _ = _initial_state(sc, syss, place, road)
                q0 = b"" if u0 is None else np.ascontiguousarray(u0, float).tobytes()
                where = (core["x0"], core["y0"], core["speed"], place.n_steps)
                # The iteration's settings matter only to the iteration.
                iteration = (sc.eps, sc.max_iter) if sc.coupling == "iterative" else ()
                coupling = (sc.coupling, iteration, sc.contact_loss)
                key = (id(system), id(road), sc.dt, sc.beta, sc.gamma, coupling, where, q0)
                flexible.setdefault(key, []).append(((i, system, place, core), u0))
                continue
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
        profiles, runs = _core_runs(members)
        got = _core.simulate_batch(
            core0, profiles, runs, sc0.dt, sc0.beta, sc0.gamma, threads=threads, record=record
        )
        _settle(members, got, lambda member, exc: exc, finish, out)
    for pairs in flexible.values():
        members = [member for member, _ in pairs]
        (i0, _, _, core0), u0 = pairs[0]
        sc0, road = scenarios[i0], roads[i0]
        profiles, runs = _core_runs(members)
        try:
            got = _core.simulate_lockstep(
                core0,
                profiles,
                runs,
                sc0.dt,
                sc0.beta,
                sc0.gamma,
                road.core_data(u0),
                coupling=sc0.coupling,
                eps=sc0.eps,
                max_iter=sc0.max_iter,
                contact_loss=sc0.contact_loss,
                threads=threads,
            )
        except Exception as exc:  # refused as a whole (the road, memory): each run alone says why
            got = [exc] * len(members)

        def again(member: _Member, _exc: Exception, road=road) -> object:
            # The run alone says what failed, in simulate's words.
            return _attempt(alone_on, scenarios[member[0]], member[1], road)

        _settle(members, got, again, finish, out)
    return out


def _core_runs(members: list[_Member]) -> tuple[list, list]:
    """The core's (profiles, runs) of a lockstep group: each member's roughness profile (x0 m, dx m,
    elevations m) and its start, speed, initial state and steps."""
    profiles, runs = [], []
    for _, _, place, core in members:
        prof = place.profile
        runs.append({k: core[k] for k in ("x0", "y0", "speed", "q0", "v0")})
        runs[-1].update(n_steps=place.n_steps, profile=len(profiles))
        profiles.append((float(prof.x[0]), float(prof.dx), np.ascontiguousarray(prof.z, dtype=float)))
    return profiles, runs


def _settle(
    members: list[_Member],
    got: list,
    on_error: Callable[[_Member, Exception], object],
    finish: Callable[[list[tuple[_Member, dict]]], list],
    out: list,
) -> None:
    """Each member's entry of ``out`` from the core's answer ``got``: ``finish`` of the runs it
    completed (together, in order), ``on_error(member, exception)`` of the others."""
    done = []
    for member, res in zip(members, got, strict=True):
        if isinstance(res, Exception):
            out[member[0]] = on_error(member, res)
        else:
            done.append((member, res))
    for (member, _), value in zip(done, finish(done), strict=True):
        out[member[0]] = value


def _reduced_lockstep_ok(sc: Scenario, road) -> bool:
    """Whether a run of ``sc`` on ``road`` can step in lockstep: a reduced road of the scenario's road
    model with a per-coordinate (Rayleigh) damping, the scenario's own bus only (no queue)."""
    return (
        sc.road_model == "reduced"
        and getattr(road, "core_kind", None) == "reduced"
        and np.ndim(road.arrays["damping"]) == 1
    )


def _attempt(f: Callable, *args, **kwargs) -> object:
    """``f(*args, **kwargs)``, or the exception it raises."""
    try:
        return f(*args, **kwargs)
    except Exception as exc:
        return exc
