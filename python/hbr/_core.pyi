"""Type stubs of the compiled core ``hbr._core`` (hand-written; keep in step with rust/src/bindings)."""

from collections.abc import Callable
from typing import Literal, TypedDict

import numpy as np
from numpy.typing import NDArray

class HbrCoreError(Exception): ...
class FactorizationError(HbrCoreError): ...
class SimulationError(HbrCoreError): ...

def build_info() -> dict[str, str | int | bool]:
    """Versions of hbr and its crates, rayon thread count, whether faer's parallel path is on."""

def available_memory() -> int | None:
    """MemAvailable of /proc/meminfo in bytes (None where there is no such file)."""

def check_memory(what: str, need: float, remedy: str, limit: int | None = None) -> None:
    """Raise MemoryError when ``need`` bytes exceed ``limit`` (default MemAvailable)."""

# --- time stepping (rust/src/bindings/dynamics.rs) ----------------------------------------------------

class _VehicleFootprints(TypedDict, total=False):
    contact_patch_length: list[float]  # m, 0: a point contact
    contact_patch_width: list[float]  # m
    contact_patch_count: list[int]  # patches side by side (dual tyres: 2)
    contact_patch_spacing: list[float]  # m between patch centres

class VehicleData(_VehicleFootprints):
    """A vehicle as the core takes it (``hbr.vehicle.VehicleSystem.core_dict``): SI units."""

    M: NDArray[np.float64]  # (n, n) kg, kg·m²
    C: NDArray[np.float64]  # (n, n) without the tyres
    K: NDArray[np.float64]  # (n, n) without the tyres
    contact_dof: list[int]
    contact_track: list[int]  # 0 left, 1 right
    contact_k: NDArray[np.float64]  # N/m
    contact_c: NDArray[np.float64]  # N·s/m
    contact_x: NDArray[np.float64]  # m ahead of the reference point
    contact_y: NDArray[np.float64]  # m, left positive
    contact_static_force: NDArray[np.float64]  # N, compressive
    x0: float  # m, reference point at t = 0
    y0: float  # m
    speed: float  # m/s (negative: driving towards -x)
    q0: NDArray[np.float64]
    v0: NDArray[np.float64]

class _RoadOptions(TypedDict, total=False):
    record: list[int]  # DOFs (or basis rows) whose displacement is kept every step
    u0: NDArray[np.float64]  # initial (static) displacement of the free DOFs
    parallel: bool

class FeRoadData(_RoadOptions):
    """road="linear" for the FE road: the built model and its assembled values on its pattern."""

    model: FeModel
    K: NDArray[np.float64]
    M: NDArray[np.float64]
    C: NDArray[np.float64]

class LinearRoadData(_RoadOptions, total=False):
    """road="linear" for any other linear road: CSC matrices and the surface grid."""

    n: int
    K: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]
    M: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]
    C: tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64]]
    surface_x: NDArray[np.float64]
    surface_y: NDArray[np.float64]
    surface_cells: NDArray[np.int64]
    node_xyz: NDArray[np.float64]
    dof_node: list[int]

class ReducedRoadData(TypedDict, total=False):
    """road="reduced": the arrays of :func:`build_reduced_road` plus "record" rows and "q0"."""

    omega2: NDArray[np.float64]
    damping: NDArray[np.float64]
    psi: NDArray[np.float64]
    surface_x: NDArray[np.float64]
    surface_y: NDArray[np.float64]
    surface_cells: NDArray[np.int64]
    surface_dofs: NDArray[np.int64]
    paths: NDArray[np.float64]
    record: list[int]
    q0: NDArray[np.float64]

def simulate_pass(
    vehicles: list[VehicleData],
    profile_x0: float,
    profile_dx: float,
    profile_tracks: object,
    dt: float,
    beta: float,
    gamma: float,
    n_steps: int,
    road: Literal["rigid", "linear", "reduced"] = "rigid",
    divergence_limit: float = 1.0e3,
    road_data: FeRoadData | LinearRoadData | ReducedRoadData | None = None,
    coupling: Literal["monolithic", "iterative"] = "monolithic",
    eps: float = 0.01,
    max_iter: int = 50,
    contact_loss: bool = False,
    progress: Callable[[int, int], object] | None = None,
) -> tuple[list[dict[str, object]], dict[str, object]]:
    """One whole pass in the core (GIL released). Each vehicle dict: "M", "C", "K" (n, n), "contact_dof",
    "contact_track", "contact_k", "contact_c", "contact_x", "contact_y", "contact_static_force", "x0",
    "y0", "speed", "q0", "v0", optional footprints "contact_patch_length", "contact_patch_width" (m),
    "contact_patch_count", "contact_patch_spacing" (m) — :class:`VehicleData`. road: "rigid", "linear"
    (:class:`FeRoadData`: the built :class:`FeModel` and its K/M/C values; or :class:`LinearRoadData`:
    "n", "K"/"M"/"C" CSC tuples, "surface_x", "surface_y", "surface_cells" ((cells, 4|8) face-node
    DOFs, -1 fixed), optional "node_xyz", "dof_node"; both with optional "record", "u0", "parallel")
    or "reduced" (:class:`ReducedRoadData`).
    ``progress(steps_done, n_steps)`` is called about twice a second while the pass runs (the FE road's
    ordering and factorisation included, at step 0); an exception it raises, or Ctrl-C, cancels the pass
    at its next step and is re-raised. Returns per-vehicle arrays ("q", "v", "a", "contact_force",
    "road_deflection", "roughness", "contact_x": views of one :class:`HistoryBuffer`, which any one of
    them keeps alive) and info ("iterations"; for a linear road "road_history", "n_solves", "solve_s",
    "single_solves", "single_solve_s", "pass_s", "nnz_l", "factor_s", "road_final")."""

class BatchRunData(TypedDict):
    """One run of :func:`simulate_batch`: start (m), lateral offset (m), speed (m/s), initial state, number
    of steps and the index of its profile."""

    x0: float
    y0: float
    speed: float
    q0: object
    v0: object
    n_steps: int
    profile: int

def simulate_batch(
    vehicle: VehicleData,
    profiles: list[tuple[float, float, object]],
    runs: list[BatchRunData],
    dt: float,
    beta: float,
    gamma: float,
    divergence_limit: float = 1.0e3,
    contact_loss: bool = False,
    threads: int = 1,
    record: Literal["all", "accelerations"] = "all",
) -> list[dict[str, object] | Exception]:
    """Many rigid-road passes of one vehicle in one call, in lockstep blocks of 8 (GIL released; Ctrl-C
    cancels). ``vehicle``: the dict of :func:`simulate_pass` (its x0, y0, speed, q0, v0 unused);
    ``profiles``: (x0 m, dx m, (tracks, samples) elevations m); ``runs``: :class:`BatchRunData`. Per run
    its histories (as :func:`simulate_pass` gives a vehicle; record="accelerations": "a" only) or the
    exception its pass raised — each bit for bit its own ``simulate_pass``, whatever ``threads``."""

def simulate_lockstep(
    vehicle: VehicleData,
    profiles: list[tuple[float, float, object]],
    runs: list[BatchRunData],
    dt: float,
    beta: float,
    gamma: float,
    road_data: dict[str, object],
    divergence_limit: float = 1.0e3,
    coupling: Literal["monolithic", "iterative"] = "monolithic",
    eps: float = 1e-6,
    max_iter: int = 50,
    contact_loss: bool = False,
    threads: int = 1,
) -> list[dict[str, object] | Exception]:
    """Many passes of one vehicle, each on its own copy of the reduced road ``road_data`` (the dict of
    :func:`simulate_pass` with road="reduced"; its "q0" every run's initial road state), in lockstep
    blocks of 8 (GIL released; Ctrl-C cancels). Every run shares "x0", "y0", "speed" and "n_steps".
    Per run its histories (as :func:`simulate_pass` gives a vehicle) or the exception its pass raised —
    each its own ``simulate_pass`` on the reduced road to round-off, whatever its block or ``threads``."""

class HistoryBuffer:
    """Owner of one vehicle's histories (the base object of its arrays)."""

def sample_profile(
    profile_x0: float, profile_dx: float, profile_tracks: object, tracks: list[int], x: list[float]
) -> tuple[object, object]:
    """Roughness (m) and slope dr/dx under the points x (m) on the given tracks, as the pass samples them."""

def footprint_weights(
    surface_x: list[float],
    surface_y: list[float],
    surface_cells: object,
    x: list[float],
    y: list[float],
    length: list[float],
    width: list[float],
    count: list[int],
    spacing: list[float],
) -> list[tuple[object, object]]:
    """(free DOFs, weights) of the road surface under each footprint centred at (x, y), as the coupled
    pass uses them."""

# --- sparse (rust/src/bindings/sparse.rs) -------------------------------------------------------------

#: An index array the core reads as it is: scipy's int32 CSC indices or int64.
Index = NDArray[np.int32] | NDArray[np.int64]

def nested_dissection(node_xyz: NDArray[np.float64], dof_node: Index) -> NDArray[np.int64]:
    """Geometric nested-dissection permutation of the DOFs (perm[new] = old)."""

class SparseSymbolic:
    n: int
    nnz_l: int
    len_val: int
    flops: float
    memory_bytes: int
    supernodal: bool
    n_supernodes: int
    ordering: str
    id: int
    n_factorizations: int
    analyse_s: float
    parallel: bool
    perm: NDArray[np.int64]

class CholeskyFactor:
    residual: float
    factor_s: float
    numeric_path: str
    symbolic: SparseSymbolic
    def refactor(self, indptr: Index, indices: Index, data: NDArray[np.float64]) -> None: ...
    def solve_vec(self, b: NDArray[np.float64]) -> NDArray[np.float64]: ...
    def solve_mat(self, b: NDArray[np.float64]) -> NDArray[np.float64]: ...

def analyse(
    indptr: Index,
    indices: Index,
    n: int,
    ordering: str,
    perm: Index | None = None,
    parallel: bool = True,
    memory_limit: int | None = None,
) -> SparseSymbolic:
    """Symbolic analysis; ordering 'amd' | 'natural' | 'nd' | 'custom' (the last two with perm)."""

def factorize(
    symbolic: SparseSymbolic, indptr: Index, indices: Index, data: NDArray[np.float64]
) -> CholeskyFactor:
    """Numeric factorisation with residual self-check (FactorizationError when not SPD)."""

def symmetry_report(
    n: int, indptr: Index, indices: Index, data: NDArray[np.float64]
) -> tuple[float, float, int]:
    """(max|a_ij|, max|a_ij - a_ji|, non-finite count) of a canonical n x n CSC matrix, read in place."""

def grid_test_problem(
    nx: int, ny: int, nz: int, seed: int = 0, shift: float = 0.0
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.float64], NDArray[np.float64]]:
    """Synthetic SPD 27-point 3-DOF grid matrix (indptr, indices, data) and node coordinates (N, 3)."""

# --- FE road model (rust/src/bindings/fe.rs) ---------------------------------------------------------

class FeModel:
    """Structured layered hex8/hex20 road model; see hbr.pavement.RoadModel for the user API."""

    n_free: int
    nnz: int
    def __init__(
        self,
        element: str,
        x_lines: np.ndarray,
        y_lines: np.ndarray,
        z_lines: np.ndarray,
        cell_layer: list[int],
        materials: np.ndarray,
        interfaces: list[tuple[int, float]],
        constraints: np.ndarray,
        absorbing: list[bool],
    ) -> None: ...
    def nodes(self) -> np.ndarray: ...
    def elements(self) -> np.ndarray: ...
    def element_layer(self) -> np.ndarray: ...
    def dof_map(self) -> np.ndarray: ...
    def dof_node(self) -> np.ndarray: ...
    def partner(self) -> np.ndarray: ...
    def pattern(self) -> tuple[np.ndarray, np.ndarray]: ...
    def assemble(self, which: str) -> np.ndarray: ...
    def pressure_load(self, rects: np.ndarray, circles: np.ndarray) -> np.ndarray: ...
    def gravity_load(self, g: float) -> np.ndarray: ...
    def evaluate(
        self, u: np.ndarray, points: np.ndarray, layers: list[int]
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...
    def surface_weights(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]: ...
    def surface_cells(self) -> NDArray[np.int64]:
        """(cells, 4 | 8): free u_z DOFs of each top-surface cell's face nodes (-1 where fixed)."""

def fe_rayleigh_coefficients(zeta: float, f1: float, f2: float) -> tuple[float, float]: ...
def fe_memory_estimate(
    element: str, nx: int, ny: int, nz: int, n_interfaces: int
) -> tuple[int, int, float, float | None]: ...
def fe_wave_speeds(e: float, nu: float, rho: float) -> tuple[float, float]:
    """(Vp, Vs) in m/s of a linear elastic material."""

def vehicle_with_tyres(
    k: NDArray[np.float64],
    c: NDArray[np.float64],
    contact_dof: list[int],
    contact_k: list[float],
    contact_c: list[float],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """K and C (n x n) with the tyres' springs and dampers added on their wheel DOFs."""

# --- reduced road (rust/src/bindings/reduced.rs) ----------------------------------------------------
def reduced_model_version() -> int:
    """Bumped whenever the basis method changes (the cache keys use it)."""

def build_reduced_road(
    road_data: FeRoadData | LinearRoadData,
    paths: NDArray[np.float64],
    tol: float = 0.005,
    max_blocks: int = 8,
    probe_speed: float = 30.0,
    probe_dt: float = 1e-3,
    shift: float = 0.0,
    memory_limit: int | None = None,
    progress: Callable[[int, int], object] | None = None,
) -> dict[str, object]:
    """The reduced basis of a flexible road for tyres on ``paths`` ((n, 5): y, length, width, count,
    spacing in m): arrays "omega2", "damping", "psi", "surface_x", "surface_y", "surface_cells",
    "surface_dofs", "paths" and a "report" dict. ``progress(blocks done, max_blocks)``; Ctrl-C stops
    it between blocks."""
