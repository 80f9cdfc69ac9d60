"""The road models behind :func:`hbr.simulate`: how a :class:`hbr.pavement.RoadModel` is handed to the
core's flexible road (sparse M, C, K on the free DOFs, its top surface as a grid of vertical DOFs), how
its reduced model is built or read from the cache (:mod:`hbr.road_cache`), and how the vehicles start
on either in static equilibrium (gravity preload).
"""

from __future__ import annotations

import json
import sys
import time
import warnings
from dataclasses import dataclass

import numpy as np

__all__ = ["FeRoad", "fe_road", "ReducedRoad", "reduced_road", "wheel_paths"]

#: Distance (m) kept between the contacts and the ends of the FE road.
END_MARGIN = 0.5


@dataclass
class FeRoad:
    """A built FE road placed on the profile: it spans x in [0, length] (m) of the profile's axis, the
    vehicles drive along +x in ``lane`` with their centre line at ``y_centre`` (m)."""

    model: object
    length: float
    y_centre: float
    record_names: list[str]
    record_dofs: list[int]
    #: The core's road kind (``simulate_pass(road=...)``).
    core_kind = "linear"

    def core_data(self, u0: np.ndarray | None = None) -> dict[str, object]:
        """The ``road_data`` dict of the core's ``simulate_pass(road="linear")``: the built model itself
        and its K, M, C values on its pattern (assembled once and kept by the RoadModel)."""
        m = self.model
        data: dict[str, object] = {"model": m.core_model}
        for key, which in (("K", "stiffness"), ("M", "mass"), ("C", "damping")):
            data[key] = m.assembled_values(which)
        data["record"] = list(self.record_dofs)
        if u0 is not None:
            data["u0"] = np.ascontiguousarray(u0, float)
        return data

    def surface_cells(self) -> np.ndarray:
        """(cells, 4 | 8) free vertical DOFs of each top-surface cell's face nodes (-1 where fixed): the
        bilinear (hex8) or serendipity (hex20) faces the tyres load."""
        return self.model.surface_cells()

    def static_preload(
        self,
        x: np.ndarray,
        y: np.ndarray,
        forces: np.ndarray,
        footprints: dict[str, np.ndarray] | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Static road displacement (m) under compressive wheel forces (N) at (x, y) spread over their
        ``footprints`` (:meth:`hbr.vehicle.VehicleSystem.footprints`; None: points), and the downward
        deflection under each of them (m), averaged over the footprint. The weights are the core's, the
        same the coupled pass uses."""
        m = self.model
        weights = self.footprint_weights(x, y, footprints)
        f = np.zeros(m.n_free)
        for (dofs, w), p in zip(weights, forces, strict=True):
            np.add.at(f, dofs, -float(p) * w)
        u = m.factor().solve(f)
        d = np.array([-float(w @ u[dofs]) for dofs, w in weights])
        return u, d

    def footprint_weights(
        self, x: np.ndarray, y: np.ndarray, footprints: dict[str, np.ndarray] | None = None
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """(free DOFs, weights) of the surface under each footprint centred at (x, y) (m)."""
        m = self.model
        return _surface_weights(m.x_lines, m.y_lines, self.surface_cells(), x, y, footprints)


def _surface_weights(
    xs, ys, cells, x: np.ndarray, y: np.ndarray, footprints: dict[str, np.ndarray] | None
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(surface DOFs, weights) under each footprint centred at (x, y) (m): the core's weights."""
    from hbr import _core

    n = len(x)
    fp = footprints or {
        "length": np.zeros(n),
        "width": np.zeros(n),
        "count": np.ones(n, int),
        "spacing": np.zeros(n),
    }
    return _core.footprint_weights(
        [float(v) for v in xs],
        [float(v) for v in ys],
        cells,
        [float(v) for v in x],
        [float(v) for v in y],
        [float(v) for v in fp["length"]],
        [float(v) for v in fp["width"]],
        [int(v) for v in fp["count"]],
        [float(v) for v in fp["spacing"]],
    )


def _pavement_of(scenario, pavement):
    from hbr.pavement import Pavement

    if pavement is not None:
        return pavement
    return Pavement.wang2020(friction=scenario.friction, lane=scenario.lane)


def fe_road(scenario, pavement=None, mesh=None, progress: bool = False) -> FeRoad:
    """Build the scenario's FE road: ``pavement`` (default: the paper's, Table 2, with the scenario's
    interlayer friction and lane) on the scenario's mesh preset (or ``mesh``, a MeshSpec), with the
    scenario's ``element`` (hex8 | hex20). Records the surface displacement at the scenario's
    ``pavement_points`` (default: the lane's left wheel track at the quarter points of the road)."""
    pav = _pavement_of(scenario, pavement)
    model = pav.build(
        element=scenario.element, mesh=scenario.mesh if mesh is None else mesh, progress=progress
    )
    y_centre = float(np.mean(pav.wheel_tracks))
    names, dofs = [], []
    points = scenario.pavement_points
    if points is None:
        points = tuple((frac * pav.length, pav.wheel_tracks[0]) for frac in (0.25, 0.5, 0.75))
    for x, y in points:
        if not (0 <= x <= pav.length and 0 <= y <= pav.width):
            raise ValueError(
                f"pavement_points: ({x}, {y}) is outside the road [0, {pav.length}] x [0, {pav.width}] m"
            )
        node = model.surface_node(x, y)
        dof = int(model.dof_map[node, 2])
        if dof >= 0:
            names.append(f"uz(x={model.nodes[node, 0]:g}, y={model.nodes[node, 1]:g})")
            dofs.append(dof)
    return FeRoad(
        model=model, length=float(pav.length), y_centre=y_centre, record_names=names, record_dofs=dofs
    )


#: Settings of the reduced basis's build besides ``reduced_tol`` (part of the cache key): the most
#: Krylov blocks, and the a-posteriori estimate's probe (a unit load moving at 30 m/s = 108 km/h, the
#: fastest speed the model is verified at, with the default 1 ms step).
REDUCED_MAX_BLOCKS = 8
REDUCED_PROBE_SPEED = 30.0
REDUCED_PROBE_DT = 1.0e-3


@dataclass
class ReducedRoad:
    """A reduced road (:mod:`hbr.road_cache` arrays) placed like :class:`FeRoad`: x in [0, length] m,
    vehicles centred on ``y_centre`` (m). ``arrays``: "omega2" (rad²/s²), "damping" (1/s), "psi" (surface
    rows × basis: m per unit coordinate), the surface by basis row, "surface_xy" (m) of each row, the
    wheel paths; ``report``: what the build measured; ``description``: what the basis is of (mesh,
    element, friction, lane, tolerance, sizes), as the cache lists it and ``Result.info`` reports it."""

    arrays: dict[str, np.ndarray]
    report: dict
    description: dict
    length: float
    y_centre: float
    record_names: list[str]
    record_rows: list[int]
    cache: str
    core_kind = "reduced"

    @property
    def n_basis(self) -> int:
        return int(len(self.arrays["omega2"]))

    def core_data(self, q0: np.ndarray | None = None) -> dict[str, object]:
        """The ``road_data`` dict of the core's ``simulate_pass(road="reduced")``."""
        keys = (
            "omega2",
            "damping",
            "psi",
            "surface_x",
            "surface_y",
            "surface_cells",
            "surface_dofs",
            "paths",
        )
        data: dict[str, object] = {k: np.ascontiguousarray(self.arrays[k]) for k in keys}
        data["record"] = list(self.record_rows)
        if q0 is not None:
            data["q0"] = np.ascontiguousarray(q0, float)
        return data

    def footprint_weights(self, x, y, footprints=None) -> list[tuple[np.ndarray, np.ndarray]]:
        """(surface rows, weights) under each footprint centred at (x, y) (m): the core's weights."""
        a = self.arrays
        return _surface_weights(a["surface_x"], a["surface_y"], a["surface_cells"], x, y, footprints)

    def static_preload(self, x, y, forces, footprints=None) -> tuple[np.ndarray, np.ndarray]:
        """The reduced static state under compressive wheel forces (N) at (x, y) (m): its coordinates
        q (M = I, K = diag(ω²)) and the downward deflection under each footprint (m). The wheel-path
        loads are in the basis's first Krylov block, so this is the full model's static deflection."""
        psi, omega2 = self.arrays["psi"], self.arrays["omega2"]
        weights = self.footprint_weights(x, y, footprints)
        f = np.zeros(psi.shape[0])
        for (rows, w), p in zip(weights, forces, strict=True):
            np.add.at(f, rows, -float(p) * w)
        if np.any(omega2 <= 0):
            raise ValueError(
                "the reduced road has a zero-frequency mode (a free boundary): no static preload"
            )
        # Only the footprints' rows load the road: the product over them alone, not over every surface
        # row (a BLAS product that large runs in OpenBLAS's threads, which then spin for ~0.1 s of CPU).
        loaded = np.flatnonzero(f)
        q = np.einsum("i,ij->j", f[loaded], psi[loaded]) / omega2
        d = np.array(
            [-float(np.einsum("i,i->", w, np.einsum("ij,j->i", psi[rows], q))) for rows, w in weights]
        )
        return q, d


def wheel_paths(systems, y_centre: float) -> np.ndarray:
    """The distinct wheel paths of vehicles (a VehicleSystem or a list of them) driving along x with
    their centre line at ``y_centre`` (m): rows (y, footprint length, width, count, spacing) in m, as the
    reduced basis is built for."""
    rows = set()
    for system in systems if isinstance(systems, list | tuple) else [systems]:
        fp = system.footprints()
        rows |= {
            (
                round(float(y_centre + y), 12),
                float(fp["length"][i]),
                float(fp["width"][i]),
                int(fp["count"][i]),
                float(fp["spacing"][i]),
            )
            for i, y in enumerate(system.contact_y)
        }
    return np.array(sorted(rows), float).reshape(-1, 5)


def _json_number(v):
    return float(v) if isinstance(v, float | np.floating) else v


def reduced_key_content(pavement, spec, element: str, boundary: str, paths: np.ndarray, tol: float) -> dict:
    """Everything that changes a reduced basis (the cache key is its hash)."""
    from dataclasses import asdict

    pav = asdict(pavement)
    return {
        "pavement": json.loads(json.dumps(pav, default=_json_number)),
        "mesh": json.loads(json.dumps(asdict(spec), default=_json_number)),
        "element": element,
        "boundary": boundary,
        "rayleigh_frequencies": list(pavement.rayleigh_frequencies()),
        "paths": [[float(v) for v in row] for row in paths],
        "tol": float(tol),
        "max_blocks": REDUCED_MAX_BLOCKS,
        "probe_speed": REDUCED_PROBE_SPEED,
        "probe_dt": REDUCED_PROBE_DT,
    }


class _BuildProgress:
    """The reduced basis's build, block by block: an updating line on a terminal, a line per block
    otherwise."""

    def __init__(self, label: str) -> None:
        from hbr.progress import _terminal

        self.label = label
        self.t0 = time.perf_counter()
        self.tty = _terminal()

    def __call__(self, done: int, total: int) -> None:
        from hbr.progress import _line

        _line(
            f"[hbr] building the reduced road ({self.label}): block {done}/{total} (at most), "
            f"{time.perf_counter() - self.t0:.0f} s   ",
            final=not self.tty,
            tty=self.tty,
        )

    def finish(self) -> None:
        if self.tty:
            print(file=sys.stderr)


def build_reduced_arrays(
    pavement, spec, element: str, paths: np.ndarray, tol: float, progress: bool = False
) -> tuple[dict[str, np.ndarray], dict]:
    """Build the FE road and its reduced basis (Rust, hbr's factor): the arrays and the build report."""
    from hbr import _core

    model = pavement.build(element=element, mesh=spec, progress=progress)
    fe = FeRoad(model=model, length=float(pavement.length), y_centre=0.0, record_names=[], record_dofs=[])
    data = fe.core_data()
    data.pop("record")
    cb = _BuildProgress(f"{model.n_free} DOFs") if progress else None
    try:
        out = _core.build_reduced_road(
            data,
            np.ascontiguousarray(paths, float),
            tol=float(tol),
            max_blocks=REDUCED_MAX_BLOCKS,
            probe_speed=REDUCED_PROBE_SPEED,
            probe_dt=REDUCED_PROBE_DT,
            progress=cb,
        )
    finally:
        if cb is not None:
            cb.finish()
    report = dict(out.pop("report"))
    arrays = {k: np.asarray(v) for k, v in out.items()}
    node = model.dof_node[arrays["surface_dofs"]]
    arrays["surface_xy"] = np.ascontiguousarray(model.nodes[node, :2], float)
    report["n_dof"] = int(model.n_free)
    report["stored_bytes"] = int(sum(a.nbytes for a in arrays.values()))
    return arrays, report


def _description(scenario, mesh, report: dict) -> dict[str, object]:
    """What a basis is of: the cache's listing of it and the head of ``Result.info["reduced_road"]``."""
    return {
        "mesh": mesh if isinstance(mesh, str) else "custom",
        "element": scenario.element,
        "friction": scenario.friction,
        "lane": scenario.lane,
        "reduced_tol": scenario.reduced_tol,
        "n_basis": int(report["n_basis"]),
        "n_dof": int(report["n_dof"]),
    }


def reduced_road(scenario, system, pavement=None, mesh=None, progress: bool = False) -> ReducedRoad:
    """The scenario's reduced road: from the cache when a basis for this pavement, mesh, element,
    bonding, wheel paths (the contacts of ``system``, a VehicleSystem or a list of them, on the lane)
    and ``reduced_tol`` is there, else built (and cached). Records at ``pavement_points`` like
    :func:`fe_road`."""
    from hbr import road_cache
    from hbr.pavement import MeshSpec

    pav = _pavement_of(scenario, pavement)
    m = scenario.mesh if mesh is None else mesh
    spec = MeshSpec.preset(m, pav) if isinstance(m, str) else m
    y_centre = float(np.mean(pav.wheel_tracks))
    paths = wheel_paths(system, y_centre)
    content = reduced_key_content(pav, spec, scenario.element, "paper", paths, scenario.reduced_tol)
    key = road_cache.basis_key(content)
    t0 = time.perf_counter()
    with road_cache.lock(key):
        hit = road_cache.load(key)
        if hit is not None:
            arrays, meta = hit
            report, source = dict(meta["report"]), "cache"
            desc = _description(scenario, m, report)
        else:
            arrays, report = build_reduced_arrays(
                pav, spec, scenario.element, paths, scenario.reduced_tol, progress
            )
            desc = _description(scenario, m, report)
            road_cache.save(key, arrays, {"report": report, "description": desc, "content": content})
            source = "built"
    report = {**report, "source": source, "load_s": time.perf_counter() - t0, "key": key}
    if not report["estimate"] <= scenario.reduced_tol:
        warnings.warn(
            f"the reduced road's basis reached its {REDUCED_MAX_BLOCKS} Krylov blocks with an error estimate "
            f"of {report['estimate']:.2%}, above reduced_tol = {scenario.reduced_tol:.2%} (the estimate is "
            "conservative: docs/reduced.md)",
            stacklevel=3,
        )
    names, rows = [], []
    points = scenario.pavement_points
    if points is None:
        points = tuple((frac * pav.length, pav.wheel_tracks[0]) for frac in (0.25, 0.5, 0.75))
    xy = arrays["surface_xy"]
    for x, y in points:
        if not (0 <= x <= pav.length and 0 <= y <= pav.width):
            raise ValueError(
                f"pavement_points: ({x}, {y}) is outside the road [0, {pav.length}] x [0, {pav.width}] m"
            )
        i = int(np.argmin((xy[:, 0] - x) ** 2 + (xy[:, 1] - y) ** 2))
        names.append(f"uz(x={xy[i, 0]:g}, y={xy[i, 1]:g})")
        rows.append(i)
    return ReducedRoad(
        arrays=arrays,
        report=report,
        description=desc,
        length=float(pav.length),
        y_centre=y_centre,
        record_names=names,
        record_rows=rows,
        cache=str(road_cache.cache_dir()),
    )
