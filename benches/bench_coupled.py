"""Coupled FE-road benchmark (issue 6): the cost of one monolithic coupled step against one solve with
the same factor, and the projected time of a 10 s pass on the paper's mesh."""

from __future__ import annotations

import numpy as np

from _common import child_json
from hbr import _core
from hbr.road_models import fe_road
from hbr.scenario import Scenario

_PAPER_NNZ_CHILD = r"""
import json, time
from hbr import linalg
from hbr.road_models import fe_road
from hbr.scenario import Scenario
t0 = time.perf_counter()
m = fe_road(Scenario(road_model="full", mesh="paper")).model
K = m.stiffness()
sym = linalg.analyse(K, ordering="nd", node_xyz=m.nodes, dof_node=m.dof_node, memory_limit=1 << 50)
print(json.dumps({"n_dof": int(m.n_free), "nnz_l": int(sym.nnz_l), "factor_gb": sym.memory_bytes / 1e9,
                  "analyse_s": time.perf_counter() - t0}))
"""


def paper_mesh_symbolic() -> dict:
    """nnz(L) of the scenario's own matrix on the paper mesh (200 x 45 x 18 hex8, friction 0.5: split
    interfaces) from hbr's symbolic analysis with the pass's ordering (K̂ = K + a0 M + a1 C has K's
    pattern), in a child process: the model's 3 GB do not stay in the benchmark's process."""
    out = child_json(_PAPER_NNZ_CHILD)
    if "error" in out:
        raise RuntimeError(f"paper-mesh symbolic analysis failed: {out['error']}")
    return out


def coupled_step_vs_solve(quick: bool) -> dict:
    mesh = "coarse" if quick else "default"
    dt = 1e-3
    sc = Scenario(road_model="full", mesh=mesh)
    road = fe_road(sc)
    system = sc.bus().system()
    vehicle = system.core_dict(x0=20.0, speed=10.0, y0=road.y_centre)
    # Steady state: the difference of two pass lengths, so start-up (the first K̂⁻¹ columns under all
    # wheels) cancels; the columns computed as the wheels reach new surface nodes stay in the cost.
    n1, n2 = (500, 1500) if quick else (100, 300)
    infos = {}
    for n_steps in (n1, n2):
        _, infos[n_steps] = _core.simulate_pass(
            [vehicle],
            -1.0,
            0.05,
            np.zeros((2, 3000)),
            dt,
            0.25,
            0.5,
            n_steps,
            road="linear",
            road_data=road.core_data(),
        )
    a, b = infos[n1], infos[n2]
    t_step = (b["pass_s"] - a["pass_s"]) / (n2 - n1)
    # One solve with the pass's factor: the core times the steps whose free response is solved alone
    # (on the others it shares one pass over the factor with newly needed K̂⁻¹ columns).
    t_solve = b["single_solve_s"] / b["single_solves"]
    info = b
    solves_per_step = (b["n_solves"] - a["n_solves"]) / (n2 - n1)
    ratio = t_step / t_solve
    out = {
        "value": ratio,
        "unit": "x",
        "meaning": "one coupled monolithic step (bus, FE road) / one solve, same factor (target <= 1.3)",
        "mesh": mesh,
        "n_dof": int(road.model.n_free),
        "nnz_l": int(info["nnz_l"]),
        "steps": [n1, n2],
        "solves_per_step": solves_per_step,
        "columns_per_step": solves_per_step - 1.0,
        "step_s": t_step,
        "solve_s": t_solve,
    }
    if not quick:
        # The solve is memory-bound: its time scales with nnz(L), so a paper-mesh step is projected as this
        # ratio times this solve scaled by the paper mesh's own nnz(L) (same friction, same ordering).
        paper = paper_mesh_symbolic()
        out["paper_mesh"] = paper
        step_paper_s = ratio * t_solve * paper["nnz_l"] / info["nnz_l"]
        out["projected_paper_mesh_10s_pass_h"] = step_paper_s * 10_000 / 3600
        out["projection"] = (
            "ratio x solve time scaled by nnz(L) to the paper mesh (friction 0.5, hbr's symbolic analysis) "
            "x 10 000 steps"
        )
    return out


_PASS_CHILD = r"""
import json, os, resource, sys, time
import hbr
mesh = sys.argv[1]
load0 = os.getloadavg()
t0, c0 = time.perf_counter(), time.process_time()
res = hbr.simulate(hbr.Scenario(road_model="full", mesh=mesh))
wall, cpu = time.perf_counter() - t0, time.process_time() - c0
fe = res.info["fe_road"]
print(json.dumps({
    "wall_s": wall,
    "cpu_s": cpu,
    "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
    "steps": int(res.t.size),
    "n_dof": fe["n_dof"],
    "nnz_l": fe["nnz_l"],
    "factor_s": fe["factor_s"],
    "n_solves": fe["n_solves"],
    "threads": hbr.build_info()["rayon_threads"],
    "load_average_before": load0,
    "load_average_after": os.getloadavg(),
}))
"""


def fe_coupled_pass(quick: bool) -> dict:
    """The paper's case study on the full FE road, as a user runs it (``hbr.simulate``: model build,
    factorisation, the whole coupled pass, Result), in a child process so its peak memory is its own."""
    mesh = "coarse" if quick else "default"
    r = child_json(_PASS_CHILD, mesh, timeout=4 * 3600)
    if "error" in r:
        return {"value": None, "unit": "s", "error": r["error"]}
    return {
        "value": r["wall_s"],
        "unit": "s",
        "meaning": f"hbr.simulate of the paper's case study (36 km/h, class B, friction 0.5) on the full FE "
        f"road, {mesh} mesh: wall time of the whole call, one run; peak RSS of the process (reported)",
        "mesh": mesh,
        "step_s": r["wall_s"] / r["steps"],
        **r,
    }


BENCHES = {"coupled_step_vs_solve": coupled_step_vs_solve, "fe_coupled_pass": fe_coupled_pass}
