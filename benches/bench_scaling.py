"""How the FE road's costs grow with the mesh (issue 14): factorisation, one solve, one coupled step
(the IK-301 bus on the scenario's road, friction 0.5, tyre footprints) and peak memory, at several
mesh sizes from the coarse preset towards the paper mesh, with 1 and 2 threads; exponents fitted
against the number of DOFs (log-log least squares).

Each (mesh, threads) point runs in a child process (``RAYON_NUM_THREADS``; clean peak memory). The
coupled step is the steady-state difference of two pass lengths (medians of three passes each), as in
``coupled_step_vs_solve``; factor and solve times are the core's own timings of those passes.
``python benches/plot_scaling.py RESULT.json OUT.svg`` draws the figure of docs/performance.md.
"""

from __future__ import annotations

import os

import numpy as np

from _common import child_json

HERE = os.path.dirname(os.path.abspath(__file__))

#: (label, dx, dy, soil sub-divisions) on the paper's 100 m x 22.5 m x 6 m road; one element per layer
#: above the soil, except the "paper" preset (0.5 x 0.5, 12 soil elements, two elements in each layer
#: of 0.2 m or more: 562 384 free DOFs with friction 0.5, an 8.4 GB factor). "default" and "paper" are
#: the presets themselves.
MESHES = [
    ("coarse", 5.0, 2.5, 4),
    ("40x15x9", 2.5, 1.5, 5),
    ("50x20x10", 2.0, 1.125, 6),
    ("80x25x11", 1.25, 0.9, 7),
    ("default", 1.0, 0.75, 8),
    ("paper", 0.5, 0.5, 12),
]

_CHILD = r"""
import json, resource, sys, time
sys.path.insert(0, sys.argv[1])
import numpy as np
import bench_fe_peers as b
from hbr import build_info
from hbr.pavement import MeshSpec
dx, dy = float(sys.argv[2]), float(sys.argv[3])
soil, n1, n2, repeats = (int(v) for v in sys.argv[4:8])
if sys.argv[8] == "paper":
    case = b.setup("paper", friction=0.5, soft_tyres=False)
else:
    spec = MeshSpec(dx=dx, dy=dy, nz=(1, 1, 1, 1, soil))
    case = b.setup("coarse", friction=0.5, spec=spec, soft_tyres=False)
# Medians of repeated passes of each length: the machine may be shared.
short = [b.hbr_pass(case, n1)[0] for _ in range(repeats)]
long = [b.hbr_pass(case, n2)[0] for _ in range(repeats)]
med = lambda xs: float(np.median(xs))
info = long[-1]
out = {
    "n_dof": int(case["road"].model.n_free),
    "nnz_l": int(info["nnz_l"]),
    "threads": build_info()["rayon_threads"],
    "build_s": case["build_s"],
    "factor_s": med([i["factor_s"] for i in short + long]),
    "solve_s": med([i["single_solve_s"] / max(i["single_solves"], 1) for i in short + long]),
    "step_s": (med([i["pass_s"] for i in long]) - med([i["pass_s"] for i in short])) / (n2 - n1),
    "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
}
print(json.dumps(out))
"""


def _point(label: str, dx: float, dy: float, soil: int, threads: int, n1: int, n2: int, repeats: int) -> dict:
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    args = (HERE, str(dx), str(dy), str(soil), str(n1), str(n2), str(repeats), label)
    return child_json(_CHILD, *args, env=env, timeout=3 * 3600)


def fit_exponent(n: list[float], t: list[float]) -> float:
    """p of t ≈ c·n^p (least squares on logs)."""
    return float(np.polyfit(np.log(n), np.log(t), 1)[0])


def fe_scaling(quick: bool) -> dict:
    meshes = MESHES[:4] if quick else MESHES
    rows = []
    for label, dx, dy, soil in meshes:
        # Enough steps that the difference of the pass times is well above the noise; on the paper mesh
        # (a step ~1 s, a factorisation ~1 min) one pass of each length.
        n1, n2 = (100, 400) if dx >= 2.0 else (30, 90)
        repeats = 3
        if label == "paper":
            n1, n2, repeats = 10, 30, 1
        for threads in (1, 2):
            r = _point(label, dx, dy, soil, threads, n1, n2, repeats)
            rows.append(
                {"mesh": label, "dx": dx, "dy": dy, "soil_layers": soil, "threads_asked": threads, **r}
            )
    fits = {}
    for threads in (1, 2):
        ok = [r for r in rows if r["threads_asked"] == threads and "error" not in r]
        if len(ok) >= 3:
            n = [r["n_dof"] for r in ok]
            fits[str(threads)] = {
                k: fit_exponent(n, [r[k] for r in ok])
                for k in ("nnz_l", "factor_s", "solve_s", "step_s", "peak_rss_gb")
            }
    two = fits.get("2", {})
    return {
        "value": two.get("step_s"),
        "unit": "exponent",
        "meaning": "fitted p of coupled step time ~ n_dof^p (2 threads), FE road with friction 0.5, hex8; "
        "details: factor, solve, step, nnz(L), peak memory per mesh and thread count, and their exponents",
        "rows": rows,
        "exponents_vs_n_dof": fits,
        **({"not_run": "the default and paper meshes (full mode only)"} if quick else {}),
    }


BENCHES = {"fe_scaling": fe_scaling}
