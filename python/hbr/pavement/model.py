"""The built FE road (:class:`RoadModel`): matrices, loads, static solutions, recovery of strains and
stresses, the pavement-design checks and VTU export."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from hbr import _core
from hbr import _validate as check
from hbr.constants import GRAVITY
from hbr.errors import SimulationError
from hbr.pavement.data import Pavement
from hbr.pavement.mesh import MeshSpec
from hbr.progress import stage as _stage

_FACES = ("xmin", "xmax", "ymin", "ymax", "bottom", "top")
_AXES = {"x": 0, "y": 1, "z": 2}


def build_road(
    pavement: Pavement,
    element: str = "hex8",
    mesh: str | MeshSpec = "coarse",
    *,
    boundary: str = "paper",
    constraints: dict[str, str] | None = None,
    rayleigh_frequencies: tuple[float, float] | None = None,
    progress: bool = False,
) -> RoadModel:
    """The FE model of ``pavement``; the options are those of :meth:`Pavement.build`."""
    self = pavement
    check.choice("element", element, ("hex8", "hex20"))
    spec = MeshSpec.preset(mesh, self) if isinstance(mesh, str) else mesh
    if not isinstance(spec, MeshSpec):
        raise ValueError(f"mesh must be a preset name {tuple(MeshSpec.PRESETS)} or a MeshSpec, got {mesh!r}")
    nx, ny, nz = spec.counts(self)
    xs, ys, zs, cell_layer, planes = spec.grid(self)
    check.choice("boundary", boundary, ("paper", "lysmer"))
    cons = np.zeros((6, 3), dtype=bool)
    cons[0, 0] = cons[1, 0] = cons[2, 1] = cons[3, 1] = True
    absorbing = [False] * 6
    if boundary == "paper":
        cons[4, :] = True
    else:
        absorbing = [True, True, True, True, True, False]
    for face, comps in (constraints or {}).items():
        if face not in _FACES or any(c not in _AXES for c in comps):
            raise ValueError(f"constraints: {face!r}: {comps!r}; faces {_FACES}, components from 'xyz'")
        cons[_FACES.index(face), :] = [c in comps for c in "xyz"]
    f1, f2 = rayleigh_frequencies or self.rayleigh_frequencies()
    if not (0 < f1 < f2):
        raise ValueError(f"rayleigh_frequencies=({f1}, {f2}): need 0 < f1 < f2 (Hz)")
    mats = np.array(
        [[la.E, la.nu, la.rho, *_core.fe_rayleigh_coefficients(la.zeta, f1, f2)] for la in self.layers[::-1]]
    )
    interfaces = [(k, ks) for k, ks in planes if math.isfinite(ks)]
    with _stage(progress, f"meshing + pattern ({nx} x {ny} x {nz} {element})"):
        core = _core.FeModel(element, xs, ys, zs, cell_layer, mats, interfaces, cons, absorbing)
    return RoadModel(self, spec, element, boundary, core, xs, ys, zs, (f1, f2), progress)


@dataclass(frozen=True)
class WheelLoad:
    """A wheel load: force (N, downwards) at (x, y) on the surface, spread as a uniform pressure over a
    rectangular contact patch length x width (m) or, if ``radius`` is given, a circle."""

    x: float
    y: float
    force: float
    length: float = 0.2
    width: float = 0.2
    radius: float | None = None

    def __post_init__(self) -> None:
        check.number("x", self.x, "m")
        check.number("y", self.y, "m")
        check.number("force", self.force, "N")
        if self.radius is not None:
            check.positive("radius", self.radius, "m")
        else:
            check.positive("length", self.length, "m")
            check.positive("width", self.width, "m")

    @property
    def pressure(self) -> float:
        area = math.pi * self.radius**2 if self.radius is not None else self.length * self.width
        return self.force / area


@dataclass
class StaticSolution:
    """Displacements ``u`` (m) on the free DOFs of ``model`` and how they were obtained."""

    model: RoadModel
    u: np.ndarray
    load: np.ndarray
    info: dict = field(default_factory=dict)

    def deflection(self, x: float | np.ndarray, y: float | np.ndarray) -> np.ndarray:
        """Surface vertical displacement (m, positive up) at (x, y)."""
        x, y = np.broadcast_arrays(np.atleast_1d(x), np.atleast_1d(y))
        pts = np.column_stack([x, y, np.zeros_like(x, float)])
        return self.model.evaluate(self.u, pts)["u"][:, 2]

    def at(self, points: np.ndarray, layer: int | str | None = None) -> dict[str, np.ndarray]:
        """Displacement, strain and stress at points (n, 3); see :meth:`RoadModel.evaluate`."""
        return self.model.evaluate(self.u, points, layer)


class RoadModel:
    """The assembled FE road (created by :meth:`Pavement.build`). Matrices are on the free DOFs, full
    symmetric, scipy.sparse CSC; ``dof_node[i]`` is the node of free DOF i, ``dof_map[n, c]`` the free DOF
    of component c of node n (-1 if constrained)."""

    def __init__(self, pavement, spec, element, boundary, core, xs, ys, zs, rayleigh, progress):
        self.pavement: Pavement = pavement
        self.mesh_spec: MeshSpec = spec
        self.element: str = element
        self.boundary: str = boundary
        self._core = core
        self.x_lines, self.y_lines, self.z_lines = xs, ys, zs
        self.rayleigh_frequencies = rayleigh
        self.progress = progress
        self.nodes: np.ndarray = core.nodes()
        self.elements: np.ndarray = core.elements()
        #: layer of each element, top-down index into pavement.layers
        self.element_layer: np.ndarray = len(pavement.layers) - 1 - core.element_layer()
        self.dof_map: np.ndarray = core.dof_map()
        self.dof_node: np.ndarray = core.dof_node()
        self.partner: np.ndarray = core.partner()
        self.n_free: int = core.n_free
        indptr, indices = core.pattern()
        itype = np.int32 if len(indices) < 2**31 - 1 else np.int64
        self._indptr, self._indices = indptr.astype(itype), indices.astype(itype)
        self._data: dict[str, np.ndarray] = {}
        self._factors: dict[str, object] = {}
        self._effective_key: tuple | None = None

    def __repr__(self) -> str:
        nx, ny, nz = len(self.x_lines) - 1, len(self.y_lines) - 1, len(self.z_lines) - 1
        return (
            f"RoadModel({nx} x {ny} x {nz} {self.element}, {len(self.nodes)} nodes, {self.n_free} free DOFs)"
        )

    # -- matrices ------------------------------------------------------------------------------------
    @property
    def core_model(self) -> object:
        """The core's built model (``hbr._core.FeModel``), as the coupled pass takes it."""
        return self._core

    def assembled_values(self, which: str) -> np.ndarray:
        """Values of "stiffness", "mass" or "damping" on the model's pattern (assembled once, kept)."""
        if which not in self._data:
            with _stage(self.progress, f"assembling {which} ({self.n_free} DOFs)"):
                self._data[which] = self._core.assemble(which)
        return self._data[which]

    def _csc(self, data: np.ndarray) -> sp.csc_matrix:
        return sp.csc_matrix((data, self._indices, self._indptr), shape=(self.n_free, self.n_free))

    def stiffness(self) -> sp.csc_matrix:
        """K (N/m) on the free DOFs."""
        return self._csc(self.assembled_values("stiffness"))

    def mass(self) -> sp.csc_matrix:
        """Consistent mass M (kg)."""
        return self._csc(self.assembled_values("mass"))

    def damping(self) -> sp.csc_matrix:
        """C (N s/m): Rayleigh a0·M + a1·K per layer (+ interface springs with the mean a1 of the two
        layers, + Lysmer dashpots with boundary='lysmer')."""
        return self._csc(self.assembled_values("damping"))

    # -- nodes ---------------------------------------------------------------------------------------
    def surface_nodes(self) -> np.ndarray:
        """Indices of the surface nodes (z = 0), sorted by x then y."""
        idx = np.flatnonzero(self.nodes[:, 2] == self.z_lines[-1])
        return idx[np.lexsort((self.nodes[idx, 1], self.nodes[idx, 0]))]

    def surface_node(self, x: float, y: float) -> int:
        """The surface node nearest to (x, y)."""
        s = self.surface_nodes()
        d = (self.nodes[s, 0] - x) ** 2 + (self.nodes[s, 1] - y) ** 2
        return int(s[np.argmin(d)])

    # -- loads and solves ----------------------------------------------------------------------------
    def load_vector(self, loads: Sequence[WheelLoad] | WheelLoad) -> np.ndarray:
        """Consistent nodal forces (N) of wheel loads (uniform pressure over each contact patch)."""
        loads = [loads] if isinstance(loads, WheelLoad) else list(loads)
        rects, circles = [], []
        for w in loads:
            if not (0 <= w.x <= self.pavement.length and 0 <= w.y <= self.pavement.width):
                raise ValueError(f"wheel load at ({w.x}, {w.y}) lies outside the road")
            if w.radius is None:
                rects.append([w.x, w.y, w.length / 2, w.width / 2, w.pressure])
            else:
                circles.append([w.x, w.y, w.radius, w.pressure])
        return self._core.pressure_load(np.reshape(rects, (-1, 5)), np.reshape(circles, (-1, 4)))

    def surface_cells(self) -> np.ndarray:
        """(nx·ny, 4 | 8) int: per top-surface cell (row-major, y then x) the free u_z DOFs of its face
        nodes (-1 where fixed) — the bilinear (hex8) or serendipity (hex20) faces that wheel loads and the
        coupled pass's tyre footprints act on."""
        return self._core.surface_cells()

    def _surface_points(self, x: object, y: object) -> np.ndarray:
        """(n, 2) surface points (m) from broadcastable x, y, each finite and on the road."""
        xs = check.finite_array("x", x, "m")
        ys = check.finite_array("y", y, "m")
        try:
            xs, ys = np.broadcast_arrays(xs, ys)
        except ValueError:
            raise ValueError(
                f"x and y must broadcast together, got shapes {xs.shape} and {ys.shape}"
            ) from None
        length, width = self.pavement.length, self.pavement.width
        for name, v, hi in (("x", xs, length), ("y", ys, width)):
            if v.size and (v.min() < 0 or v.max() > hi):
                raise ValueError(
                    f"{name} must lie on the road, in [0, {hi:g}] m; got values in [{v.min():g}, {v.max():g}]"
                )
        return np.column_stack([xs.reshape(-1), ys.reshape(-1)])

    def surface_interpolation(
        self, x: float | np.ndarray, y: float | np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(dofs, weights): the free u_z DOFs of the surface face under (x, y) (-1 where fixed) and the
        shape-function weights there. Surface deflection = weights @ u[dofs]; a vertical point force F
        has consistent nodal forces F * weights on those DOFs (the wheel–road coupling). Scalars give
        (4 | 8,) arrays; arrays x, y (broadcast together, shape s) give (*s, 4 | 8)."""
        pts = self._surface_points(x, y)
        d, w = self._core.surface_weights(pts)
        shape = np.broadcast_shapes(np.shape(x), np.shape(y))
        return d.reshape(*shape, -1), w.reshape(*shape, -1)

    def point_load(self, x: float, y: float, fz: float) -> np.ndarray:
        """Consistent nodal forces (N) of a vertical point force fz (N, positive up) at (x, y) on the
        surface."""
        check.number("x", x, "m")
        check.number("y", y, "m")
        fz = check.number("fz", fz, "N")
        dofs, w = self.surface_interpolation(x, y)
        f = np.zeros(self.n_free)
        keep = dofs >= 0
        np.add.at(f, dofs[keep], fz * w[keep])
        return f

    def gravity_load(self, g: float = GRAVITY) -> np.ndarray:
        """Consistent self-weight forces (N) for gravity g (m/s², acting downwards)."""
        return self._core.gravity_load(g)

    def factor(self, ordering: str = "nd", parallel: bool = True):
        """The :class:`hbr.linalg.CholeskyFactor` of K (geometric nested dissection of the nodes by
        default, or ``"amd"``), cached: ``.solve(b)``, ``.nnz_l``, ``.memory_bytes``, ``.residual``,
        ``.timings``."""
        from hbr import linalg

        if self.boundary == "lysmer":
            raise ValueError("boundary='lysmer' leaves the bottom free: K is singular, no static solution")
        check.choice("ordering", ordering, ("nd", "amd"))
        key = f"K:{ordering}:{parallel}"
        if key not in self._factors:
            K = self.stiffness()
            with _stage(self.progress, f"factorising K ({self.n_free} DOFs, ordering {ordering})"):
                self._factors[key] = linalg.cholesky(
                    K, ordering=ordering, node_xyz=self.nodes, dof_node=self.dof_node, parallel=parallel
                )
        return self._factors[key]

    def solve(self, f: np.ndarray) -> np.ndarray:
        """K u = f with the cached factor of K (``f`` in N on the free DOFs, finite)."""
        f = check.finite_array("f", f, "N", shape=(self.n_free,))
        u = self.factor().solve(f)
        if not np.all(np.isfinite(u)):  # a factor that passed its residual check should not do this
            raise SimulationError(
                f"the static solve returned non-finite displacements for finite f ({self.n_free} DOFs)"
            )
        return u

    def static_deflection(
        self, loads: Sequence[WheelLoad] | WheelLoad, gravity: bool = False
    ) -> StaticSolution:
        """Static response to wheel loads (and self-weight if ``gravity``)."""
        f = self.load_vector(loads)
        if gravity:
            f = f + self.gravity_load()
        fac = self.factor()
        with _stage(self.progress, "solving"):
            u = fac.solve(f)
        return StaticSolution(self, u, f, {"residual": fac.residual, "nnz_l": fac.nnz_l})

    # -- recovery ------------------------------------------------------------------------------------
    def _layer_index(self, layer: int | str | None) -> int:
        if layer is None:
            return -1
        names = [la.name for la in self.pavement.layers]
        li = names.index(layer) if isinstance(layer, str) and layer in names else layer
        if isinstance(li, bool) or not isinstance(li, (int, np.integer)) or not 0 <= li < len(names):
            raise ValueError(f"layer={layer!r}: expected an index 0..{len(names) - 1} or a name in {names}")
        return len(names) - 1 - int(li)  # core counts bottom-up

    def evaluate(
        self, u: np.ndarray, points: np.ndarray, layer: int | str | None = None
    ) -> dict[str, np.ndarray]:
        """Displacement (m), strain and stress (Pa) at points (n, 3) from free-DOF displacements ``u``.
        ``layer`` (index top-down or name) picks the side of an interface a point lies on."""
        u = check.finite_array("u", u, "m", shape=(self.n_free,))
        pts = check.finite_array("points", points, "m")
        if pts.ndim == 1:  # one point
            pts = pts[None, :]
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise ValueError(f"points must have shape (n, 3) (x, y, z in m), got shape {pts.shape}")
        li = self._layer_index(layer)
        uu, eps, sig, el = self._core.evaluate(u, pts, [li] * len(pts))
        return {"u": uu, "strain": eps, "stress": sig, "element": el}

    def design_strains(self, sol: StaticSolution, x: float, y: float) -> dict[str, float]:
        """Pavement-design strains under (x, y): the largest horizontal principal strain at the bottom
        of every layer above the soil (tension positive) and the vertical strain at the top of the soil
        (compression positive)."""
        out = {}
        layers = self.pavement.layers
        z = 0.0
        for li, la in enumerate(layers[:-1]):
            z -= la.thickness
            e = self.evaluate(sol.u, [[x, y, z]], li)["strain"][0]
            exx, eyy, gxy = e[0], e[1], e[5]
            out[f"tensile_bottom_{la.name or li}"] = 0.5 * (exx + eyy) + math.hypot(
                0.5 * (exx - eyy), 0.5 * gxy
            )
        e = self.evaluate(sol.u, [[x, y, z]], len(layers) - 1)["strain"][0]
        out["compressive_top_subgrade"] = -e[2]
        return out

    def interface_slip(self, u: np.ndarray) -> np.ndarray:
        """(n_pairs, 5): x, y, z of each duplicated interface node and its tangential slip (du_x, du_y)
        = upper − lower (m)."""
        up = np.flatnonzero(self.partner >= 0)
        lo = self.partner[up]
        u = np.asarray(u, float)

        def comp(nodes, c):
            d = self.dof_map[nodes, c]
            return np.where(d >= 0, u[np.maximum(d, 0)], 0.0)

        slip = np.column_stack([comp(up, 0) - comp(lo, 0), comp(up, 1) - comp(lo, 1)])
        return np.column_stack([self.nodes[up], slip])

    def drucker_prager(
        self,
        sol: StaticSolution | None = None,
        *,
        cohesion: float | None = None,
        friction_angle: float | None = None,
    ) -> dict[str, object]:
        """Drucker–Prager utilisation of the soil under gravity + the traffic of ``sol``.

        Cone matched to Mohr–Coulomb in triaxial compression: sqrt(J2) = k − α I1 (tension-positive
        I1), α = 2 sinφ / (√3 (3 − sinφ)), k = 6 c cosφ / (√3 (3 − sinφ)). Utilisation
        sqrt(J2) / (k − α I1) at the centre of each soil element; > 1 warns (the linear soil is then
        outside its elastic range).
        """
        c = self.pavement.soil_cohesion if cohesion is None else cohesion
        phi = math.radians(self.pavement.soil_friction_angle if friction_angle is None else friction_angle)
        alpha = 2 * math.sin(phi) / (math.sqrt(3) * (3 - math.sin(phi)))
        k = 6 * c * math.cos(phi) / (math.sqrt(3) * (3 - math.sin(phi)))
        soil = len(self.pavement.layers) - 1
        el = np.flatnonzero(self.element_layer == soil)
        centres = self.nodes[self.elements[el, :8]].mean(axis=1)
        if "gravity" not in self._data:
            self._data["gravity"] = self.solve(self.gravity_load())
        u = self._data["gravity"]
        if sol is not None:
            u = u + sol.u
        s = self.evaluate(u, centres, soil)["stress"]
        i1 = s[:, :3].sum(axis=1)
        dev = s[:, :3] - i1[:, None] / 3
        j2 = 0.5 * (dev**2).sum(axis=1) + (s[:, 3:] ** 2).sum(axis=1)
        cap = k - alpha * i1
        util = np.where(cap > 0, np.sqrt(j2) / np.where(cap > 0, cap, 1.0), np.inf)
        worst = int(np.argmax(util))
        res = {
            "max": float(util[worst]),
            "at": centres[worst],
            "utilisation": util,
            "centres": centres,
            "alpha": alpha,
            "k": k,
        }
        if res["max"] > 1.0:
            warnings.warn(
                f"Drucker-Prager utilisation of the soil reaches {res['max']:.2f} > 1 at {centres[worst]} "
                f"(c = {c:.3g} Pa, phi = {math.degrees(phi):.1f} deg): the linear-elastic soil yields there",
                stacklevel=2,
            )
        return res

    # -- export --------------------------------------------------------------------------------------
    def nodal_displacements(self, u: np.ndarray) -> np.ndarray:
        """(N, 3) nodal displacements from free-DOF values (constrained components 0)."""
        u = np.asarray(u, float)
        return np.where(self.dof_map >= 0, u[np.maximum(self.dof_map, 0)], 0.0)

    def write_vtu(self, path: str | Path, u: np.ndarray | None = None, **point_data: np.ndarray) -> Path:
        """Write the mesh (and displacements ``u`` on the free DOFs) as a VTU file for ParaView."""
        try:
            import meshio
        except ImportError as exc:  # optional dependency
            raise ImportError("write_vtu needs meshio: pip install 'hbr[vtu]'") from exc
        cell = "hexahedron" if self.element == "hex8" else "hexahedron20"
        data = {k: np.asarray(v) for k, v in point_data.items()}
        if u is not None:
            data["displacement"] = self.nodal_displacements(u)
        m = meshio.Mesh(
            self.nodes,
            [(cell, self.elements)],
            point_data=data,
            cell_data={"layer": [self.element_layer.astype(np.int32)]},
        )
        path = Path(path)
        m.write(path)
        return path
