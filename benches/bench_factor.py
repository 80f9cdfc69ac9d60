"""Sparse Cholesky of the road's stiffness matrix: hbr (faer + geometric nested dissection) vs CHOLMOD.

Peer: CHOLMOD (SuiteSparse 5.12, supernodal, METIS ordering) through scikit-sparse 0.4.16, on OpenBLAS
(benches/install_peers.sh). Matrices: ``hbr.pavement`` (Pavement.wang2020(), hex8) when that module is
importable, else the synthetic SPD 27-point 3-DOF grid matrix of the same node grid (bottom plane
fixed), as the result details say. --quick: a smaller mesh; the full run uses the 100 x 30 x 12 mesh
and reports the paper mesh (200 x 45 x 18) too.
"""

from __future__ import annotations

import os
import time

import numpy as np
import scipy.sparse as sp

from _common import child_json, missing, repeat_times, stats

_CACHE: dict[str, dict] = {}

# Element counts (x, y, z) of the meshes; the synthetic stand-in has (nx+1, ny+1, nz) free node planes.
QUICK_MESH = (59, 19, 10)
DEFAULT_MESH = (100, 30, 12)
PAPER_MESH = (200, 45, 18)


def _synthetic(mesh: tuple[int, int, int]) -> dict:
    from hbr import _core

    nx, ny, nz = mesh[0] + 1, mesh[1] + 1, mesh[2]  # the bottom node plane is fixed
    indptr, indices, data, xyz = _core.grid_test_problem(nx, ny, nz, 1, 0.0)
    n = 3 * nx * ny * nz
    A = sp.csc_matrix((data, indices, indptr), shape=(n, n))
    return {
        "A": A,
        "node_xyz": xyz,
        "dof_node": np.arange(n) // 3,
        "matrix": f"synthetic SPD 27-point 3-DOF grid matrix, {nx} x {ny} x {nz} free node planes "
        f"(stand-in for the {mesh[0]} x {mesh[1]} x {mesh[2]} hex8 mesh: hbr.pavement not importable)",
    }


def _pavement(mesh: tuple[int, int, int], preset: str | None) -> dict:
    import hbr.pavement as pv

    # Full bond: no duplicated interface planes, so the DOF counts are those of shared/DESIGN.md
    # (490 392 on the paper mesh). Four one-element layers over the soil's nz - 4 cells.
    pav = pv.Pavement.wang2020(friction=None)
    if preset is not None:
        spec = preset
    else:
        spec = pv.MeshSpec(dx=pav.length / mesh[0], dy=pav.width / mesh[1], nz=(1, 1, 1, 1, mesh[2] - 4))
    road = pav.build(element="hex8", mesh=spec)
    return {
        "A": road.stiffness(),
        "node_xyz": road.nodes,
        "dof_node": road.dof_node,
        "matrix": f"hbr.pavement K, Pavement.wang2020(friction=None), hex8, mesh {spec!r}: {road!r}",
    }


def _case(mesh: tuple[int, int, int]) -> dict:
    key = "x".join(map(str, mesh))
    if key in _CACHE:
        return _CACHE[key]
    preset = {DEFAULT_MESH: "default", PAPER_MESH: "paper"}.get(mesh)
    note = None
    try:
        case = _pavement(mesh, preset)
    except ImportError:
        case = _synthetic(mesh)
    except Exception as exc:  # pavement present but this mesh failed: say so, measure the stand-in
        note = f"hbr.pavement failed ({type(exc).__name__}: {exc}); synthetic stand-in used"
        case = _synthetic(mesh)
    case["mesh"] = key
    case["n"] = case["A"].shape[0]
    if note:
        case["note"] = note
    _CACHE[key] = case
    return case


def _cholmod():
    try:
        from sksparse import cholmod
    except ImportError:
        return None
    return cholmod


def _details(case: dict) -> dict:
    d = {"mesh": case["mesh"], "n": case["n"], "nnz_A": int(case["A"].nnz), "matrix": case["matrix"]}
    if "note" in case:
        d["note"] = case["note"]
    return d


def _fill(case: dict, cholmod) -> dict:
    from hbr import linalg

    A = case["A"]
    t0 = time.perf_counter()
    s_nd = linalg.analyse(A, ordering="nd", node_xyz=case["node_xyz"], dof_node=case["dof_node"])
    t_nd = time.perf_counter() - t0
    s_amd = linalg.analyse(A, ordering="amd")
    out = {
        "nnz_l_hbr_nd": s_nd.nnz_l,
        "stored_values_hbr_nd": s_nd.len_val,
        "nnz_l_hbr_amd": s_amd.nnz_l,
        "flops_hbr_nd": s_nd.flops,
        "memory_bytes_hbr_nd": s_nd.memory_bytes,
        "analyse_s_hbr_nd": round(t_nd, 3),
    }
    if cholmod is not None:
        t0 = time.perf_counter()
        F = cholmod.analyze(A, mode="supernodal", ordering_method="metis")
        out["analyse_s_cholmod_metis"] = round(time.perf_counter() - t0, 3)
        # Exact nnz(L) of CHOLMOD's METIS permutation, counted by the same code as hbr's.
        s_metis = linalg.analyse(A, ordering=np.asarray(F.P(), dtype=np.int64))
        out["nnz_l_cholmod_metis"] = s_metis.nnz_l
        out["nnz_l_ratio_nd_over_metis"] = round(s_nd.nnz_l / s_metis.nnz_l, 4)
    out["nnz_l_ratio_nd_over_amd"] = round(s_nd.nnz_l / s_amd.nnz_l, 4)
    return out


def factor_fill_vs_cholmod(quick: bool) -> dict:
    cholmod = _cholmod()
    if cholmod is None:
        return missing("scikit-sparse==0.4.16 (benches/install_peers.sh)")
    case = _case(QUICK_MESH if quick else DEFAULT_MESH)
    f = _fill(case, cholmod)
    res = {
        "value": f["nnz_l_ratio_nd_over_metis"],
        "unit": "ratio",
        "meaning": "hbr nnz(L) (geometric nested dissection) / CHOLMOD-with-METIS nnz(L), same matrix; "
        "target <= 1.1",
        **_details(case),
        **f,
    }
    if not quick:
        paper = _case(PAPER_MESH)
        res["paper_mesh"] = {**_details(paper), **_fill(paper, cholmod)}
        paper.pop("A", None)  # free memory; the factor-time bench re-creates it in a child process
        _CACHE.pop("x".join(map(str, PAPER_MESH)), None)
    return res


def factor_time_vs_cholmod(quick: bool) -> dict:
    from hbr import linalg

    cholmod = _cholmod()
    if cholmod is None:
        return missing("scikit-sparse==0.4.16 (benches/install_peers.sh)")
    case = _case(QUICK_MESH if quick else DEFAULT_MESH)
    A = case["A"]
    repeats = 3 if quick else 5
    # CHOLMOD as its users call it: Python wall time of the numeric factorisation (analysis once).
    factor = cholmod.analyze(A, mode="supernodal", ordering_method="metis")
    t_chol = repeat_times(lambda: factor.cholesky_inplace(A), repeats)
    nnz_l_cholmod_stored = int(factor.L().nnz)
    factor = None  # free CHOLMOD's factor before the next
    sym = linalg.analyse(
        A, ordering="nd", node_xyz=case["node_xyz"], dof_node=case["dof_node"], parallel=True
    )
    # CHOLMOD on hbr's ordering (A permuted, natural order): the kernels compared on the same fill.
    perm = np.asarray(sym.perm, dtype=np.int64)
    A_perm = sp.csc_matrix(A[perm][:, perm])
    factor = cholmod.analyze(A_perm, mode="supernodal", ordering_method="natural")
    t_chol_same = repeat_times(lambda: factor.cholesky_inplace(A_perm), repeats)
    nnz_l_cholmod_same = int(factor.L().nnz)
    factor = A_perm = None
    # hbr through its public API: linalg.cholesky on an analysed pattern, all it costs the user (the
    # symmetry check, conversions, the numeric factorisation and its residual self-check).
    last = {}

    def hbr_all_in():
        last["f"] = linalg.cholesky(A, symbolic=sym)

    t_hbr = repeat_times(hbr_all_in, repeats)
    f = last.pop("f")
    # hbr's refactorisation in the factor's own memory, all-in: what CHOLMOD's cholesky_inplace does.
    t_ref = repeat_times(lambda: f.refactor(A), repeats)
    numeric = f.timings["factor_s"]
    sym_seq = linalg.analyse(A, ordering=sym.perm, parallel=False)
    f_seq = linalg.cholesky(A, symbolic=sym_seq)
    th, tc, ts, tr = (stats(t) for t in (t_hbr, t_chol, t_chol_same, t_ref))
    res = {
        "value": round(tc["median"] / th["median"], 3),
        "unit": "speed-up",
        "min": round(min(t_chol) / max(t_hbr), 3),
        "max": round(max(t_chol) / min(t_hbr), 3),
        "meaning": "CHOLMOD (METIS, supernodal, OpenBLAS) numeric factorisation, Python wall time / hbr "
        "linalg.cholesky(A, symbolic=...) wall time (symmetry check, conversions, supernodal LLT on faer "
        "with parallel=True and geometric ND, residual self-check), medians of repeats; min-max: the "
        "extreme ratios (target >= 1.5)",
        **_details(case),
        "hbr_all_in_s": round(th["median"], 3),
        "hbr_all_in_s_min_max": [round(th["min"], 3), round(th["max"], 3)],
        "hbr_numeric_s_last": round(numeric, 3),
        "hbr_all_in_over_numeric": round(th["median"] / numeric, 3),
        "hbr_refactor_all_in_s": round(tr["median"], 3),
        "hbr_refactor_all_in_s_min_max": [round(tr["min"], 3), round(tr["max"], 3)],
        "refactor_speedup": round(tc["median"] / tr["median"], 3),
        "refactor_meaning": "CHOLMOD's cholesky_inplace / hbr CholeskyFactor.refactor(A) (both in the "
        "factor's own memory, all-in)",
        "cholmod_s": round(tc["median"], 3),
        "cholmod_s_min_max": [round(tc["min"], 3), round(tc["max"], 3)],
        "cholmod_on_hbr_ordering_s": round(ts["median"], 3),
        "cholmod_on_hbr_ordering_s_min_max": [round(ts["min"], 3), round(ts["max"], 3)],
        "kernel_speedup_same_ordering": round(ts["median"] / th["median"], 3),
        "fill_effect_cholmod_metis_over_hbr_ordering": round(tc["median"] / ts["median"], 3),
        "hbr_sequential_numeric_s": round(f_seq.timings["factor_s"], 3),
        "hbr_residual": f.residual,
        "hbr_numeric_path": f.numeric_path,
        "hbr_sequential_numeric_path": f_seq.numeric_path,
        "nnz_l_hbr": sym.nnz_l,
        "stored_values_hbr": sym.len_val,
        "nnz_l_cholmod_stored": nnz_l_cholmod_stored,
        "nnz_l_cholmod_on_hbr_ordering_stored": nnz_l_cholmod_same,
        "repeats": repeats,
        "threads": os.cpu_count(),
        "blas_of_cholmod": os.path.realpath("/lib/x86_64-linux-gnu/libblas.so.3"),
    }
    if not quick:
        res["paper_mesh"] = _paper_run()
    return res


_PAPER_SCRIPT = r"""
import json, resource, sys, time
sys.path.insert(0, sys.argv[1])
import bench_factor as b
from hbr import linalg
case = b._case(b.PAPER_MESH)
A = case["A"]
out = dict(b._details(case))
s = linalg.analyse(A, node_xyz=case["node_xyz"], dof_node=case["dof_node"])
out.update(nnz_l=s.nnz_l, memory_bytes_estimate=s.memory_bytes)
t0 = time.perf_counter()
f = linalg.cholesky(A, symbolic=s)
out.update(factor_s=f.timings["factor_s"], factor_total_s=f.timings["factor_total_s"], residual=f.residual)
out["numeric_path"] = f.numeric_path
import numpy as np
bvec = np.ones(A.shape[0])
t0 = time.perf_counter(); f.solve(bvec); out["solve_s"] = time.perf_counter() - t0
out["peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps(out))
"""


def _paper_run() -> dict:
    """hbr on the paper mesh in a child process (clean peak memory); refused when it would not fit."""
    here = os.path.dirname(os.path.abspath(__file__))
    return child_json(_PAPER_SCRIPT, here, timeout=4 * 3600)


def _bandwidth_gbps(threads: int, size_bytes: int = 512 * 2**20, repeats: int = 5) -> list[float]:
    """Read bandwidth (GB/s) with ``threads`` threads, each summing its share of a large array (numpy
    releases the GIL in the reduction), one value per repeat."""
    from concurrent.futures import ThreadPoolExecutor

    a = np.ones(size_bytes // 8)
    parts = np.array_split(a, threads)
    with ThreadPoolExecutor(threads) as pool:
        times = repeat_times(lambda: list(pool.map(np.sum, parts)), repeats)
    return [size_bytes / t / 1e9 for t in times]


def solve_vs_bandwidth_floor(quick: bool) -> dict:
    from hbr import linalg

    case = _case(QUICK_MESH if quick else DEFAULT_MESH)
    A = case["A"]
    b = np.random.default_rng(0).standard_normal(A.shape[0])
    threads = os.cpu_count() or 1
    out = {}
    for parallel in (True, False):
        f = linalg.cholesky(A, node_xyz=case["node_xyz"], dof_node=case["dof_node"], parallel=parallel)
        # The floor reads L twice (forward and back) at the bandwidth of the solve's own thread count,
        # measured side by side with it; medians of both.
        n_threads = threads if parallel else 1
        bw = _bandwidth_gbps(n_threads)
        t = repeat_times(lambda f=f: f.solve(b), repeats=9 if quick else 7)
        bw += _bandwidth_gbps(n_threads)
        nnz_l, len_val = f.nnz_l, f.symbolic.len_val
        del f
        floor = [2 * 8 * nnz_l / (x * 1e9) for x in bw]
        out[parallel] = {"t": stats(t), "bw": stats(bw), "floor": stats(floor)}
    par, seq = out[True], out[False]
    ratio = par["t"]["median"] / par["floor"]["median"]
    return {
        "value": round(ratio, 3),
        "unit": "ratio",
        "min": round(par["t"]["min"] / par["floor"]["max"], 3),
        "max": round(par["t"]["max"] / par["floor"]["min"], 3),
        "meaning": f"one solve (parallel=True, {threads} threads) / (2 * 8 * nnz(L) bytes / read bandwidth "
        f"of {threads} threads, measured side by side), medians of repeats; min-max: the extreme ratios "
        "(target <= 1.3)",
        **_details(case),
        "solve_s": round(par["t"]["median"], 5),
        "solve_s_min_max": [round(par["t"]["min"], 5), round(par["t"]["max"], 5)],
        "floor_s": round(par["floor"]["median"], 5),
        "read_bandwidth_GBps": round(par["bw"]["median"], 2),
        "read_bandwidth_GBps_min_max": [round(par["bw"]["min"], 2), round(par["bw"]["max"], 2)],
        "threads": threads,
        "solve_s_sequential": round(seq["t"]["median"], 5),
        "read_bandwidth_GBps_1_thread": round(seq["bw"]["median"], 2),
        "ratio_sequential": round(seq["t"]["median"] / seq["floor"]["median"], 3),
        "nnz_l": nnz_l,
        "stored_values": len_val,
        "ratio_using_stored_values": round(
            par["t"]["median"] / (2 * 8 * len_val / (par["bw"]["median"] * 1e9)), 3
        ),
    }


BENCHES = {
    "factor_fill_vs_cholmod": factor_fill_vs_cholmod,
    "factor_time_vs_cholmod": factor_time_vs_cholmod,
    "solve_vs_bandwidth_floor": solve_vs_bandwidth_floor,
}
