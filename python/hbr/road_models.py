"""The road models behind :func:`hbr.simulate`: how a :class:`hbr.pavement.RoadModel` is handed to the
core's flexible road (sparse M, C, K on the free DOFs, its top surface as a grid of vertical DOFs) and
how the vehicles start on it in static equilibrium (gravity preload).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["FeRoad", "fe_road"]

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

    def core_data(self, u0: np.ndarray | None = None) -> dict[str, object]:
        """The ``road_data`` dict of the core's ``simulate_pass(road="linear")``."""
        m = self.model
        data: dict[str, object] = {"n": int(m.n_free)}
        for key, mat in (("K", m.stiffness()), ("M", m.mass()), ("C", m.damping())):
            mat = mat.tocsc()
            data[key] = (mat.indptr.astype(np.int64), mat.indices.astype(np.int64), mat.data.astype(float))
        data["surface_x"] = np.asarray(m.x_lines, float)
        data["surface_y"] = np.asarray(m.y_lines, float)
        data["surface_cells"] = self.surface_cells()
        data["node_xyz"] = np.ascontiguousarray(m.nodes, float)
        data["dof_node"] = [int(v) for v in m.dof_node]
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
        from hbr import _core

        n = len(x)
        fp = footprints or {
            "length": np.zeros(n),
            "width": np.zeros(n),
            "count": np.ones(n, int),
            "spacing": np.zeros(n),
        }
        m = self.model
        return _core.footprint_weights(
            [float(v) for v in m.x_lines],
            [float(v) for v in m.y_lines],
            self.surface_cells(),
            [float(v) for v in x],
            [float(v) for v in y],
            [float(v) for v in fp["length"]],
            [float(v) for v in fp["width"]],
            [int(v) for v in fp["count"]],
            [float(v) for v in fp["spacing"]],
        )


def fe_road(scenario, pavement=None, mesh=None, progress: bool = False) -> FeRoad:
    """Build the scenario's FE road: ``pavement`` (default: the paper's, Table 2, with the scenario's
    interlayer friction and lane) on the scenario's mesh preset (or ``mesh``, a MeshSpec), with the
    scenario's ``element`` (hex8 | hex20). Records the surface displacement at the scenario's
    ``pavement_points`` (default: the lane's left wheel track at the quarter points of the road)."""
    from hbr.pavement import Pavement

    pav = pavement
    if pav is None:
        pav = Pavement.wang2020(friction=scenario.friction, lane=scenario.lane)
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
