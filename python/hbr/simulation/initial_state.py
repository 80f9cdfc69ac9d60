"""The initial state of a pass: every vehicle at rest in static equilibrium on the road surface under
its tyres, and the flexible road preloaded under their weight (``entry = "preloaded"``)."""

from __future__ import annotations

import numpy as np

from hbr import _core
from hbr.scenario import Scenario
from hbr.simulation.placement import _Placement


def _contact_bounds(systems) -> np.ndarray:
    """Vehicle k's contacts are entries bounds[k]:bounds[k + 1] of the queue's contact arrays."""
    return np.cumsum([0] + [len(v.contact_dof) for v in systems])


def _initial_state(sc: Scenario, systems, place: _Placement, road):
    """The core's vehicle dicts with each vehicle at rest in static equilibrium on the road surface under
    its tyres (roughness minus the road's static deflection under the vehicles' weight, zero on the rigid
    road), the road's initial displacement ``u0`` (None: at rest, undeflected) and the static deflection
    under each contact ``d0`` (m)."""
    x0s, y0, profile = place.x0s, place.y0, place.profile
    cores = [v.core_dict(x0=x0, speed=sc.speed, y0=y0) for v, x0 in zip(systems, x0s, strict=True)]
    cx = np.concatenate([x0 + v.contact_x for v, x0 in zip(systems, x0s, strict=True)])
    cy = np.concatenate([y0 + v.contact_y for v in systems])
    tracks = np.ascontiguousarray(profile.z, dtype=float)
    contact_tracks = [int(t) for v in systems for t in v.contact_track]
    r0, _ = _core.sample_profile(float(profile.x[0]), float(profile.dx), tracks, contact_tracks, list(cx))
    u0, d0 = None, np.zeros(len(cx))
    if road is not None and sc.entry == "preloaded":
        keys = ("length", "width", "count", "spacing")
        footprints = {key: np.concatenate([c[f"contact_patch_{key}"] for c in cores]) for key in keys}
        forces = np.concatenate([c["contact_static_force"] for c in cores])
        u0, d0 = road.static_preload(cx, cy, forces, footprints)
    bounds = _contact_bounds(systems)
    for k, (v, c) in enumerate(zip(systems, cores, strict=True)):
        c["q0"] = v.static_displacement(r0[bounds[k] : bounds[k + 1]] - d0[bounds[k] : bounds[k + 1]])
    return cores, u0, d0
