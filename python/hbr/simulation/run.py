"""One pass of a queue of vehicles: check the request, build or take the road, place the vehicles, call
the core once and name each vehicle's outputs (:func:`simulate`, :func:`simulate_queue`)."""

from __future__ import annotations

import numpy as np

from hbr import _core
from hbr.progress import PassProgress as _PassProgress
from hbr.progress import ProgressArg, shows_progress
from hbr.result import Result
from hbr.scenario import Scenario
from hbr.simulation.initial_state import _contact_bounds, _initial_state
from hbr.simulation.outputs import _result
from hbr.simulation.placement import _place, _Placement, _queue, _road
from hbr.vehicle import VehicleSystem


def simulate(
    scenario: Scenario | None = None,
    *,
    system: VehicleSystem | None = None,
    profile=None,
    pavement=None,
    mesh=None,
    progress: ProgressArg = False,
    road=None,
    road_snapshots: int | None = None,
    road_snapshot_field: str = "full",
) -> Result:
    """Run one scenario (default: the paper's case study) and return its :class:`Result`.

    ``system``, ``profile`` and ``pavement`` replace the scenario's bus (a given ``system`` brings its own
    tyre footprints, :attr:`hbr.vehicle.VehicleSystem.contact_pressure`; ``tyre_contact`` applies to
    the scenario's bus), road profile and FE pavement
    (custom vehicles, measured profiles already in memory — on the FE road in road coordinates —, other
    pavements); ``mesh`` a :class:`hbr.pavement.MeshSpec` for the scenario's preset. On the rigid road
    the vehicle starts with its rearmost tyre at the profile's start. On the FE road ("full"), with
    ``entry="preloaded"`` it starts on the road, 0.5 m from its beginning, in static equilibrium with the
    road deflected under its weight, and drives until its front tyres are 0.5 m from the road's end (or
    ``distance`` m after the lead-in); with ``entry="approach"`` it starts settled on the rigid approach,
    its front tyres ``lead_in`` m before the road, crosses the road and leaves it. ``progress``: True shows
    the FE road's build and the pass's steps on stderr (a bar on a terminal, plain lines otherwise); a
    callable ``progress(done, total)`` is called with the pass's steps instead (:mod:`hbr.progress`).
    Ctrl-C stops a running pass (KeyboardInterrupt).
    ``road``: an FE road already built for this scenario (:func:`hbr.road_models.fe_road`; campaign
    workers build it once and reuse it for every run), or a reduced road (:func:`hbr.road_models.
    reduced_road`, ``road_model = "reduced"``: otherwise built or read from its cache per call).
    ``road_snapshots``: on the FE road, keep its displacement every k-th step (k >= 1) as
    ``result.road_history`` (:class:`hbr.pavement.RoadHistory`: a ParaView series with
    ``.write_vtu(dir)``, the surface deflection with ``.surface()``); ``road_snapshot_field`` "full"
    (every DOF, default) or "surface" (the top surface's vertical displacement only). The memory it needs
    is checked before the pass.
    """
    sc = scenario or Scenario()
    system = system if system is not None else sc.bus().system()
    (result,) = simulate_queue(
        sc,
        [(system, 0.0)],
        profile=profile,
        pavement=pavement,
        mesh=mesh,
        progress=progress,
        road=road,
        road_snapshots=road_snapshots,
        road_snapshot_field=road_snapshot_field,
    )
    return result


def simulate_queue(
    scenario: Scenario,
    vehicles: list[tuple[VehicleSystem, float]],
    *,
    profile=None,
    pavement=None,
    mesh=None,
    progress: ProgressArg = False,
    road=None,
    road_snapshots: int | None = None,
    road_snapshot_field: str = "full",
) -> list[Result]:
    """Several vehicles in one pass, in a queue in the scenario's lane at the scenario's speed: one
    :class:`Result` per vehicle. ``vehicles``: (system, offset) with offset the distance (m, ≥ 0) of the
    vehicle's front tyres behind the first vehicle's front tyres. The queue is placed as :func:`simulate`
    places one vehicle (its rearmost tyre where a single vehicle's would be), all vehicles run the same
    steps and share the evaluation window (``lead_in``, ``distance``); on the rigid road they are
    independent, on the FE road they load it together (preloaded by all of them). All vehicles run in the
    profile's two wheel tracks (tracks 0 and 1 of each system). ``road_snapshots``,
    ``road_snapshot_field``: as :func:`simulate` (the history is the same object in every Result).
    """
    sc = scenario
    systems, offsets = _queue(sc, vehicles)
    snapshots = _snapshot_request(sc, road_snapshots, road_snapshot_field)
    road = _road(sc, systems, road, pavement=pavement, mesh=mesh, progress=shows_progress(progress))
    place = _place(sc, systems, offsets, road, profile)
    cores, u0, d0 = _initial_state(sc, systems, place, road)
    outs, core_info = _run_pass(sc, cores, place, road, u0, progress, snapshots)
    history = _road_history(sc, road, core_info, place, snapshots)
    bounds = _contact_bounds(systems)
    results = [
        _result(sc, system, out, core_info, place, road, d0[bounds[k] : bounds[k + 1]])
        for k, (system, out) in enumerate(zip(systems, outs, strict=True))
    ]
    for res in results:
        res.road_history = history
    return results


def _snapshot_request(sc: Scenario, every, field: str) -> tuple[int, str] | None:
    """(every, field) of ``road_snapshots`` / ``road_snapshot_field``, checked before any work; None
    when no snapshots are asked for."""
    from hbr.pavement.history import ROAD_SNAPSHOT_FIELDS

    if every is None:
        return None
    if isinstance(every, bool) or not isinstance(every, int | np.integer):
        raise ValueError(f"road_snapshots must be an integer k >= 1 (every k-th step), got {every!r}")
    if every < 1:
        raise ValueError(f"road_snapshots must be >= 1 (every k-th step), got {every}")
    if sc.road_model != "full":
        raise ValueError(
            f"road_snapshots keeps the FE road's displacement field: it needs road_model = 'full', "
            f"got {sc.road_model!r}"
        )
    if field not in ROAD_SNAPSHOT_FIELDS:
        raise ValueError(f"road_snapshot_field must be one of {ROAD_SNAPSHOT_FIELDS}, got {field!r}")
    return int(every), field


def _road_history(sc: Scenario, road, core_info, place: _Placement, snapshots):
    """The FE road's snapshots of the pass as a :class:`hbr.pavement.RoadHistory` (None if not kept)."""
    if snapshots is None:
        return None
    from hbr.pavement.history import RoadHistory, snapshot_dofs

    every = int(core_info["snapshot_every"])
    steps = np.arange(0, place.n_steps + 1, every)
    return RoadHistory(
        model=road.model,
        every=every,
        steps=steps,
        t=steps * sc.dt,
        u=core_info["road_snapshots"],
        dofs=snapshot_dofs(road.model, snapshots[1]),
    )


def _run_pass(sc: Scenario, cores, place: _Placement, road, u0, progress: ProgressArg, snapshots=None):
    """One call of the core's pass: (per-vehicle outputs, the pass's info). ``snapshots``: (every,
    field) of the FE road's displacement to keep."""
    profile = place.profile
    kwargs: dict[str, object] = {
        "coupling": sc.coupling,
        "eps": sc.eps,
        "max_iter": sc.max_iter,
        "contact_loss": sc.contact_loss,
    }
    if road is not None:
        kwargs.update(road=road.core_kind, road_data=road.core_data(u0))
    if snapshots is not None:
        from hbr.pavement.history import snapshot_dofs

        every, field = snapshots
        kwargs["road_data"]["snapshot_every"] = every
        kept = snapshot_dofs(road.model, field)
        if kept is not None:
            kwargs["road_data"]["snapshot_dofs"] = [int(d) for d in kept]
    if progress:
        kwargs["progress"] = _PassProgress(f"{sc.road_model} road, {sc.coupling} coupling", progress)
    try:
        out = _core.simulate_pass(
            cores,
            float(profile.x[0]),
            float(profile.dx),
            np.ascontiguousarray(profile.z, dtype=float),
            sc.dt,
            sc.beta,
            sc.gamma,
            place.n_steps,
            **kwargs,
        )
        if progress:
            kwargs["progress"].completed(place.n_steps)
        return out
    finally:
        if progress:
            kwargs["progress"].finish()
