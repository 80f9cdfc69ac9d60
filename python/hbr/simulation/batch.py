"""Many passes at once: rigid-road runs of one vehicle system through the core's lockstep batch, the
others one by one (:func:`simulate_batch`)."""

from __future__ import annotations

import numpy as np

from hbr import _core
from hbr.result import Result
from hbr.scenario import Scenario
from hbr.simulation.initial_state import _initial_state
from hbr.simulation.outputs import _result
from hbr.simulation.placement import _place, _Placement, _queue
from hbr.simulation.run import simulate
from hbr.vehicle import VehicleSystem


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
    scenarios = list(scenarios)
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ValueError(f"threads must be an integer >= 1, got {threads!r}")
    if systems is None or isinstance(systems, VehicleSystem):
        systems = [systems] * len(scenarios)
    if len(systems) != len(scenarios):
        raise ValueError(f"systems has {len(systems)} entries for {len(scenarios)} scenarios")
    out: list[Result | Exception | None] = [None] * len(scenarios)
    groups: dict[tuple, list[tuple[int, VehicleSystem, _Placement, dict]]] = {}
    # A system's check against dt (its modes) is the same for every run with that dt: done once.
    queues: dict[tuple, tuple] = {}
    for i, (sc, system) in enumerate(zip(scenarios, systems, strict=True)):
        try:
            system = system if system is not None else sc.bus().system()
            if sc.road_model != "rigid" or sc.contact_loss:
                out[i] = simulate(sc, system=system)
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
        got = _core.simulate_batch(core0, profiles, runs, sc0.dt, sc0.beta, sc0.gamma, threads=threads)
        for (i, system, place, _), res in zip(members, got, strict=True):
            if isinstance(res, Exception):
                out[i] = res
                continue
            # The rigid road's own loop takes no contact iterations and does not deflect.
            info = {"iterations": np.zeros(place.n_steps + 1, np.uint64)}
            try:
                out[i] = _result(
                    scenarios[i], system, res, info, place, None, np.zeros(len(system.contact_dof))
                )
            except Exception as exc:
                out[i] = exc
    return out
