"""Placing the vehicles of a pass: the roughness profile under them, where the queue starts on the
rigid or flexible road and how many steps it drives (m, s)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from hbr.scenario import Scenario
from hbr.vehicle import VehicleSystem

#: Extra profile length (m) beyond the last contact's last position (interpolation margin).
_PROFILE_MARGIN = 1.0


def build_profile(scenario: Scenario, system: VehicleSystem, x_start: float = 0.0):
    """The two-track roughness profile covering the whole pass of the vehicle (its rearmost contact
    starting at ``x_start`` m)."""
    from hbr import roughness

    distance = scenario.evaluated_distance()
    x_end = x_start + np.ptp(system.contact_x) + scenario.lead_in + distance
    needed = x_end + _PROFILE_MARGIN
    if scenario.profile_file is not None:
        prof = roughness.load_profile(scenario.profile_file)
        covered = float(prof.x[-1] - prof.x[0])
        if covered < needed:
            raise ValueError(
                f"profile_file {scenario.profile_file!r} covers {covered:.2f} m, shorter than the pass "
                f"({needed:.2f} m: lead-in {scenario.lead_in} m + distance {distance} m + "
                "wheelbase and margin); shorten distance/lead_in or give a longer profile (hbr roughness "
                f"generate --length {int(np.ceil(needed)) + 1})"
            )
        return prof
    track = float(np.ptp(system.contact_y[:2]) + np.ptp(system.contact_y[2:])) / 2
    # A FIT profile must be at least one period of the lowest band frequency long.
    length = max(needed, 1.0 / roughness.BAND[0] + scenario.profile_dx)
    try:
        return roughness.iso8608(
            scenario.road_class,
            length=length,
            dx=scenario.profile_dx,
            seed=scenario.seed,
            tracks=2,
            method=scenario.profile_method,
            track_distance=track,
        )
    except MemoryError as exc:  # say it in the scenario's terms, not the synthesis function's
        raise MemoryError(
            f"the roughness profile of this pass ({length:.4g} m: lead_in {scenario.lead_in:g} m + distance "
            f"{distance:g} m + wheelbase and margin, at profile_dx {scenario.profile_dx:g} m) does not fit "
            f"in memory ({exc}); shorten distance or lead_in, or coarsen profile_dx"
        ) from exc


@dataclass(frozen=True)
class _Placement:
    """Where a queue starts and how long it drives, in road coordinates (m)."""

    #: the two-track roughness profile the pass reads (hbr.roughness.Profile)
    profile: object
    #: each vehicle's reference (CG) position at t = 0 (m)
    x0s: list[float]
    #: lateral position of the vehicles' centre line (m): the road's lane centre, 0 on the rigid road
    y0: float
    #: evaluated distance after the lead-in (m)
    distance: float
    #: time steps of the pass
    n_steps: int


def _queue(sc: Scenario, vehicles) -> tuple[list[VehicleSystem], list[float]]:
    """The systems and offsets (m) of a queue, checked: at least one vehicle, offsets finite, ≥ 0 and 0
    for the first; ``dt`` resolves every vehicle's highest mode."""
    if not vehicles:
        raise ValueError("vehicles must hold at least one (system, offset) pair")
    systems = [v for v, _ in vehicles]
    offsets = [float(o) for _, o in vehicles]
    if offsets[0] != 0.0 or any(not (np.isfinite(o) and o >= 0) for o in offsets):
        raise ValueError(f"offsets must be finite, >= 0 m and 0 for the first vehicle, got {offsets}")
    for system in systems:
        system.check_dt(sc.dt)
    return systems, offsets


def _road(sc: Scenario, systems, road, *, pavement, mesh, progress):
    """The flexible road of the pass (the given one, or built for the scenario), None on the rigid road."""
    from hbr.road_models import fe_road, reduced_road

    if sc.road_model == "rigid":
        return None
    if road is None and sc.road_model == "reduced":
        # Built for the wheel paths of every vehicle of the queue (from the cache when it is there).
        return reduced_road(sc, systems, pavement=pavement, mesh=mesh, progress=progress)
    if road is None:
        return fe_road(sc, pavement=pavement, mesh=mesh, progress=progress)
    return road


def _place(sc: Scenario, systems, offsets, road, profile) -> _Placement:
    """Place the queue: its rear end (on the flexible road by ``entry``, on the rigid road at the
    profile's start), the evaluated distance, the profile (built when not given), each vehicle's start
    and the number of steps; refuse a profile that does not cover the whole pass."""
    from hbr.road_models import END_MARGIN

    lead = systems[0]
    lead_span = float(np.ptp(lead.contact_x))
    # The queue's extent: from the rearmost tyre of any vehicle to the first vehicle's front tyres.
    span = max(o + float(np.ptp(v.contact_x)) for v, o in zip(systems, offsets, strict=True))
    if road is not None:
        what = "wheelbase" if len(systems) == 1 else "queue length"
        if sc.entry == "approach":
            # Front tyres lead_in metres before the road; drive until the rear ones are past its end.
            x_rear = -(sc.lead_in + span)
            available = road.length + END_MARGIN + span
        else:
            x_rear = END_MARGIN
            available = road.length - 2 * END_MARGIN - span - sc.lead_in
        if available <= 0:
            raise ValueError(
                f"lead_in = {sc.lead_in} m leaves no evaluated distance on the {road.length:g} m FE road "
                f"({what} {span:g} m, {END_MARGIN} m margins)"
            )
        distance = sc.evaluated_distance(available)
        if distance > available + 1e-9:
            raise ValueError(
                f"distance = {distance} m does not fit on the {road.length:g} m FE road after the lead-in of "
                f"{sc.lead_in} m ({what} {span:g} m, {END_MARGIN} m margins): at most {available:.2f} m"
            )
        if profile is None:
            # Road coordinates: the profile starts under the rear tyres (or at the road's start).
            x_begin = min(0.0, x_rear)
            lead_rear = x_rear + span - lead_span
            profile = build_profile(sc.with_overrides(distance=distance), lead, lead_rear - x_begin)
            profile = replace(profile, x=profile.x + x_begin)
    else:
        distance = sc.evaluated_distance()
        profile = profile if profile is not None else build_profile(sc, lead, span - lead_span)
        x_rear = float(profile.x[0])
    # Each vehicle's reference (CG) position at t = 0: its front tyres ``offset`` behind the lead's, i.e.
    # its rear tyres ``gap`` ahead of the queue's rear end (exactly 0 for the rearmost vehicle, so a
    # vehicle alone starts exactly where it always has).
    front = x_rear + span
    x0s = [
        x_rear + (span - (o + float(np.ptp(v.contact_x)))) - float(np.min(v.contact_x))
        for v, o in zip(systems, offsets, strict=True)
    ]
    if profile.tracks < max(int(np.max(v.contact_track)) for v in systems) + 1:
        raise ValueError(f"the profile has {profile.tracks} track(s); the vehicle needs 2 (left, right)")
    first = min(x0 + float(np.min(v.contact_x)) for v, x0 in zip(systems, x0s, strict=True))
    if first < float(profile.x[0]) - 1e-9:
        raise ValueError(
            f"the profile starts at x = {profile.x[0]:.2f} m but the rear tyres start at x = {first:.2f} m"
        )
    n_steps = int(round((sc.lead_in + distance) / sc.speed / sc.dt))
    last = front + sc.speed * n_steps * sc.dt
    if last > float(profile.x[-1]):
        raise ValueError(
            f"the profile ends at x = {profile.x[-1]:.2f} m but the front wheels reach x = {last:.2f} m; "
            "give a longer profile or a shorter distance/lead_in"
        )
    y0 = 0.0 if road is None else road.y_centre
    return _Placement(profile=profile, x0s=x0s, y0=y0, distance=distance, n_steps=n_steps)
