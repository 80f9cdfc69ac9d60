"""Reduced road benchmark (issue 10): its pass against the full FE road's and the rigid road's, the
contact-force error against the full road, and the build on the paper mesh (full mode only).

Every timing is the median of repeats with its min-max; the peers (full FE road, rigid road) run in the
same process, on the same vehicle and steps, side by side."""

from __future__ import annotations

import os
import statistics
import tempfile
import time

import numpy as np

from _common import repeat_times, stats
from hbr import _core
from hbr.road_models import fe_road, reduced_road
from hbr.scenario import Scenario
from hbr.simulation import simulate


def _cache_env():
    """Benchmarks build into their own cache folder (unless HBR_CACHE_DIR is set): timings of a build are
    never a cache hit from an earlier run."""
    if "HBR_CACHE_DIR" not in os.environ:
        os.environ["HBR_CACHE_DIR"] = tempfile.mkdtemp(prefix="hbr-bench-cache-")


def _vehicle(sc: Scenario, road):
    system = sc.bus().system()
    return system.core_dict(x0=20.0, speed=sc.speed, y0=road.y_centre)


def _pass_s(vehicle, n_steps: int, **road) -> float:
    tracks = np.zeros((2, 4000))
    _, info = _core.simulate_pass([vehicle], -1.0, 0.05, tracks, 1e-3, 0.25, 0.5, n_steps, **road)
    return float(info["pass_s"]) if "pass_s" in info else float("nan")


def _timed(fn, repeats: int, clock=time.perf_counter) -> tuple[float, float, float]:
    """Median, min and max of `repeats` runs of fn() on `clock` (:func:`_common.repeat_times`)."""
    s = stats(repeat_times(fn, repeats, warmup=0, clock=clock))
    return s["median"], s["min"], s["max"]


def _step_cpu_s(run, repeats: int = 5) -> tuple[float, float, float]:
    """CPU time per step (s) of run(n_steps), steady state: the difference of two pass lengths."""
    per = []
    for _ in range(repeats):
        t = []
        for n in (2000, 6000):
            t0 = time.process_time()
            run(n)
            t.append(time.process_time() - t0)
        per.append((t[1] - t[0]) / 4000)
    return statistics.median(per), min(per), max(per)


def reduced_vs_full_pass(quick: bool) -> dict:
    _cache_env()
    mesh = "coarse" if quick else "default"
    sc = Scenario(road_model="reduced", mesh=mesh, speed_kmh=36.0)
    full = fe_road(sc)
    red = reduced_road(sc, sc.bus().system())
    vehicle = _vehicle(sc, full)
    # Steady state per step: the difference of two pass lengths (start-up and the factorisation of the
    # full road cancel).
    nf = (300, 900) if quick else (100, 300)
    t_full = [_pass_s(vehicle, n, road="linear", road_data=full.core_data()) for n in nf]
    step_full = (t_full[1] - t_full[0]) / (nf[1] - nf[0])
    nr = (2000, 6000)
    steps_red = []
    for _ in range(3):
        t = [_pass_s(vehicle, n, road="reduced", road_data=red.core_data()) for n in nr]
        steps_red.append((t[1] - t[0]) / (nr[1] - nr[0]))
    step_red = statistics.median(steps_red)
    return {
        "value": step_full / step_red,
        "unit": "x",
        "meaning": "full FE road step / reduced road step, same bus and scenario, steady state "
        "(target >= 1000 on the default mesh)",
        "mesh": mesh,
        "n_dof": int(red.report["n_dof"]),
        "n_basis": red.n_basis,
        "full_step_s": step_full,
        "reduced_step_s": step_red,
        "reduced_step_s_min_max": [min(steps_red), max(steps_red)],
        "build_s": float(red.report["build_s"]),
    }


def reduced_pass_over_rigid(quick: bool) -> dict:
    _cache_env()
    sc = Scenario(road_model="reduced", mesh="coarse" if quick else "default", speed_kmh=36.0)
    red = reduced_road(sc, sc.bus().system())  # built once here: the timed passes find it cached
    n = 5000
    vehicle = _vehicle(sc, red)
    tracks = np.zeros((2, 4000))
    args = ([vehicle], -1.0, 0.05, tracks, 1e-3, 0.25, 0.5, n)

    def reduced():
        again = reduced_road(sc, sc.bus().system())  # from the cache, as a campaign's pass would
        _core.simulate_pass(*args, road="reduced", road_data=again.core_data())

    t_red, lo_r, hi_r = _timed(reduced, 5)
    t_rigid, lo_g, hi_g = _timed(lambda: _core.simulate_pass(*args), 5)
    c_red = _timed(reduced, 5, time.process_time)
    c_rigid = _timed(lambda: _core.simulate_pass(*args), 5, time.process_time)
    # Per step (CPU, steady state): the reduced road; the rigid road in the loop a flexible road runs
    # (contact_loss=True takes it off the rigid road's own tight loop), the floor of any flexible road;
    # the rigid road's tight loop.
    data = red.core_data()
    step = {
        "reduced": _step_cpu_s(lambda m: _core.simulate_pass(*args[:-1], m, road="reduced", road_data=data)),
        "coupled_loop_rigid": _step_cpu_s(lambda m: _core.simulate_pass(*args[:-1], m, contact_loss=True)),
        "rigid": _step_cpu_s(lambda m: _core.simulate_pass(*args[:-1], m)),
    }
    return {
        "value": t_red / t_rigid,
        "unit": "x",
        "meaning": f"reduced road pass (basis from the cache) / rigid road pass, {n} steps, same bus "
        "(target <= 5)",
        "reduced_s": t_red,
        "reduced_s_min_max": [lo_r, hi_r],
        "rigid_s": t_rigid,
        "rigid_s_min_max": [lo_g, hi_g],
        "cpu_ratio": c_red[0] / c_rigid[0],
        "reduced_cpu_s_median_min_max": list(c_red),
        "rigid_cpu_s_median_min_max": list(c_rigid),
        "step_cpu_s_median_min_max": step,
        "n_basis": red.n_basis,
    }


def reduced_contact_force_error(quick: bool) -> dict:
    _cache_env()
    mesh = "coarse" if quick else "default"
    # Full mode: a short window (the full FE pass on the default mesh costs ~0.1-0.2 s per step).
    kw = {"mesh": mesh, "road_class": "C", "speed_kmh": 108.0, "lead_in": 1.0}
    kw["distance"] = 40.0 if quick else 10.0
    full = simulate(Scenario(road_model="full", **kw))
    red = simulate(Scenario(road_model="reduced", **kw))

    def rel_rms(a, b):
        return float(np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)))

    err = rel_rms(red.contact_force, full.contact_force)
    derr = rel_rms(red.road_deflection, full.road_deflection)
    return {
        "value": float(err),
        "unit": "-",
        "meaning": "contact force relative r.m.s. error, reduced vs full FE road, class C, 108 km/h "
        "(target <= 0.005)",
        "mesh": mesh,
        "steps": len(full.t),
        "deflection_error": float(derr),
        "n_basis": red.info["reduced_road"]["n_basis"],
        "estimate": red.info["reduced_road"]["estimate"],
    }


def reduced_build_paper_mesh_s(quick: bool) -> dict:
    if quick:
        return {"value": None, "unit": "s", "meaning": "full mode only (the paper mesh needs ~9 GB, minutes)"}
    _cache_env()
    import resource

    sc = Scenario(road_model="reduced", mesh="paper")
    t0 = time.perf_counter()
    red = reduced_road(sc, sc.bus().system(), progress=True)
    total = time.perf_counter() - t0
    return {
        "value": total,
        "unit": "s",
        "meaning": "reduced road build on the paper mesh, assembly and factorisation included "
        "(target <= 180)",
        "core_build_s": float(red.report["build_s"]),
        "factor_s": float(red.report["factor_s"]),
        "n_dof": int(red.report["n_dof"]),
        "n_basis": red.n_basis,
        "peak_rss_gb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6,
    }


BENCHES = {
    "reduced_vs_full_pass": reduced_vs_full_pass,
    "reduced_pass_over_rigid": reduced_pass_over_rigid,
    "reduced_contact_force_error": reduced_contact_force_error,
    "reduced_build_paper_mesh_s": reduced_build_paper_mesh_s,
}
