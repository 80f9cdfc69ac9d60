"""Naming a pass's outputs: one vehicle's histories from the core as a :class:`hbr.result.Result` (SI
units), its passengers' seat and body accelerations and the flexible road's entry of ``Result.info``."""

from __future__ import annotations

import numpy as np

from hbr.errors import SimulationError
from hbr.result import Result
from hbr.scenario import Scenario
from hbr.simulation.placement import _Placement
from hbr.vehicle import VehicleSystem


def _passenger_histories(system: VehicleSystem, a: np.ndarray, own_copies: bool = True):
    """Per passenger: seat-surface accelerations (vertical m/s², roll and pitch rad/s²), the human body's
    (its centre of mass and the two upper masses, m/s²) and the seat position in the body frame (m).
    ``own_copies=False``: the passengers share one array of the bus's roll and pitch (for histories no
    user holds: the comfort pool then recognises them as one signal by identity)."""
    seats, humans, positions = {}, {}, {}
    if not system.passengers:
        return seats, humans, positions
    # The columns the passengers need (the seat rows' DOFs, roll, pitch, the bodies' masses) read out of
    # the (steps, DOF) array in one pass, a gather of the transposed view; the seats' accelerations are
    # then sums over the few DOFs of each seat row, not products that read the whole array again (each
    # pass over a batch's fresh histories reads them from memory: 1.1 ms a run before, 2026-12-25).
    terms = {name: np.flatnonzero(system.seat_rows[name]) for name in system.passengers}
    dofs = {1, 2} | {int(j) for t in terms.values() for j in t}
    need = sorted(dofs | {i for (_, _, i1, i2) in system.passengers.values() for i in (i1, i2)})
    rows = dict(zip(need, a.T[need], strict=True))
    used: set[int] = set()

    def col(j: int) -> np.ndarray:
        if j not in used or not own_copies:
            used.add(j)
            return rows[j]
        return rows[j].copy()

    for name, (seat, person, i1, i2) in system.passengers.items():
        row = system.seat_rows[name]
        # row·a over the row's nonzero DOFs, in DOF order
        tmp = np.empty(a.shape[0])
        j0, *rest = terms[name] if terms[name].size else (None,)
        seat_a = np.zeros(a.shape[0]) if j0 is None else row[j0] * rows[j0]
        for j in rest:
            np.multiply(row[j], rows[j], out=tmp)
            seat_a += tmp
        seats[name] = {"z": seat_a, "roll": col(2), "pitch": col(1)}
        z1, z2 = col(i1), col(i2)
        # (m0·seat + m1·z1 + m2·z2) / mass, the same operations in place (no temporaries)
        com = person.m0 * seat_a
        np.multiply(person.m1, z1, out=tmp)
        com += tmp
        np.multiply(person.m2, z2, out=tmp)
        com += tmp
        com /= person.mass
        humans[name] = {"z": com, "z1": z1, "z2": z2}
        positions[name] = {"x": seat.x, "y": seat.y}
    return seats, humans, positions


def _road_info(sc: Scenario, road, core_info, d0) -> tuple[str, dict[str, object]] | None:
    """The flexible road's entry of ``Result.info``, by key ("reduced_road" / "fe_road"); None on the
    rigid road."""
    if road is None:
        return None
    if road.core_kind == "reduced":
        rep = road.report
        return "reduced_road", {
            **road.description,
            "estimate": float(rep["estimate"]),
            "estimates": [float(v) for v in rep["estimates"]],
            "block_sizes": [int(v) for v in rep["block_sizes"]],
            "static_error": float(rep["static_error"]),
            "build_s": float(rep["build_s"]),
            "memory_bytes": int(rep["stored_bytes"]),
            "build_peak_bytes": int(rep["peak_bytes"]),
            "source": rep["source"],
            "cache": road.cache,
            "pass_s": float(core_info["pass_s"]),
            "static_deflection_under_wheels_m": [float(v) for v in d0],
        }
    return "fe_road", {
        "mesh": sc.mesh,
        "element": sc.element,
        "n_dof": int(road.model.n_free),
        "nnz_l": int(core_info["nnz_l"]),
        "factor_s": float(core_info["factor_s"]),
        "n_solves": int(core_info["n_solves"]),
        "friction": sc.friction,
        "lane": sc.lane,
        "static_deflection_under_wheels_m": [float(v) for v in d0],
    }


def _eval_start(sc: Scenario) -> int:
    """The first evaluated sample of a pass: the one after the lead-in."""
    return int(round(sc.lead_in / sc.speed / sc.dt))


def _result(sc: Scenario, system: VehicleSystem, out, core_info, place: _Placement, road, d0) -> Result:
    """Name one vehicle's histories of a pass (``d0``: the static deflection under its contacts, m)."""
    profile = place.profile
    seats, humans, positions = _passenger_histories(system, out["a"])
    info: dict[str, object] = {
        "profile": {"method": profile.method, "seed": profile.seed, "dx": profile.dx},
        "evaluated_distance_m": place.distance,
        "iterations": {
            "mean": float(np.mean(core_info["iterations"][1:])),
            "max": int(np.max(core_info["iterations"])),
        },
    }
    pavement: dict[str, np.ndarray] = {}
    road_info = _road_info(sc, road, core_info, d0)
    if road_info is not None:
        info[road_info[0]] = road_info[1]
        hist = core_info["road_history"]
        pavement = {name: hist[:, i].copy() for i, name in enumerate(road.record_names)}
    res = Result(
        scenario=sc.to_dict(),
        t=np.arange(place.n_steps + 1) * sc.dt,
        dof_names=list(system.dof_names),
        q=out["q"],
        v=out["v"],
        a=out["a"],
        contact_names=list(system.contact_names),
        contact_force=out["contact_force"],
        road_deflection=out["road_deflection"],
        roughness=out["roughness"],
        contact_x=out["contact_x"],
        seats=seats,
        humans=humans,
        seat_positions=positions,
        eval_start=_eval_start(sc),
        info=info,
        pavement=pavement,
    )
    try:  # the core refuses NaN while stepping; this is the last line of defence for what is returned
        res.validate()
    except ValueError as exc:
        raise SimulationError(f"the pass produced an invalid result: {exc}") from None
    return res
