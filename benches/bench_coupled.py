"""Coupled FE-road benchmark (issue 6): the cost of one monolithic coupled step against one solve with
the same factor, and the projected time of a 10 s pass on the paper's mesh."""

from __future__ import annotations

import numpy as np

from hbr import _core
from hbr.road_models import fe_road
from hbr.scenario import Scenario

#: nnz(L) of the paper mesh (200 x 45 x 18 hex8) with CHOLMOD + METIS (shared/DESIGN.md); hbr's nested
#: dissection is within a few per cent of it (docs/linalg.md).
PAPER_NNZ_L = 535.1e6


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
    projected = ratio * t_solve * PAPER_NNZ_L / info["nnz_l"] * 10_000
    return {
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
        "projected_paper_mesh_10s_pass_h": projected / 3600,
        "projection": "ratio x solve time scaled by nnz(L) to the paper mesh (535.1 M) x 10 000 steps",
    }


BENCHES = {"coupled_step_vs_solve": coupled_step_vs_solve}
