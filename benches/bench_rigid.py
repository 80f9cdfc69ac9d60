"""Rigid-road pass benchmarks (issues 4, 14): the Rust core against numpy Newmark loops and solve_ivp.

The pass: 10 s at dt = 1 ms (36 km/h, class B), the IK-301 bus with three passengers (13 DOF). The numpy
peers are written as a competent user writes them (ground input precomputed, the step as one precomputed
product, LU once; the Monte Carlo loop vectorised over runs) and checked against hbr before timing.
hbr and its peer run alternately in each repeat (``paired_times``): value = median peer / median hbr,
with the min-max of the per-repeat ratios.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp
from threadpoolctl import threadpool_limits

from _common import paired_times, ratio_of, speedup, stats, timings
from hbr import _core
from hbr.roughness import iso8608
from hbr.vehicle import Bus

T, DT, V = 10.0, 1e-3, 10.0


def _setup():
    system = Bus.ik301().system()
    prof = iso8608("B", length=V * T + 20.0, dx=0.05, seed=1)
    x0 = -float(np.min(system.contact_x))
    return system, prof, x0


def _hbr(system, prof, x0, dt=DT):
    (out,), _info = _core.simulate_pass(
        [system.core_dict(x0=x0, speed=V)],
        0.0,
        prof.dx,
        np.ascontiguousarray(prof.z),
        dt,
        0.25,
        0.5,
        int(round(T / dt)),
    )
    return out


def _ground(system, prof, x0, t):
    x = x0 + V * t + system.contact_x
    s = x / prof.dx
    i = np.clip(np.floor(s).astype(int), 0, prof.z.shape[1] - 2)
    f = s - i
    z0, z1 = prof.z[system.contact_track, i], prof.z[system.contact_track, i + 1]
    return z0 + f * (z1 - z0), (z1 - z0) / prof.dx * V


def _contact_matrix(system):
    """E (n × nc): contact j's road input acts on its wheel DOF."""
    E = np.zeros((system.n, len(system.contact_dof)))
    E[system.contact_dof, np.arange(len(system.contact_dof))] = 1.0
    return E


def _step_matrices(system, dt=DT, b=0.25, g=0.5):
    """What a competent numpy user precomputes once: the Newmark constants and the step matrix
    PS = K̂⁻¹ [a0 M + a1 C, a2 M + a4 C, a3 M + a5 C, E] (one LU of K̂, many right-hand sides), so that
    q₁ = PS · [q; q̇; q̈; f] is one product per step."""
    K, C = system.with_tyres()
    M = system.M
    a = [1 / (b * dt**2), g / (b * dt), 1 / (b * dt), 1 / (2 * b) - 1, g / b - 1, dt / 2 * (g / b - 2)]
    a += [dt * (1 - g), g * dt]
    E = _contact_matrix(system)
    rhs = np.hstack([a[0] * M + a[1] * C, a[2] * M + a[4] * C, a[3] * M + a[5] * C, E])
    return np.linalg.solve(K + a[0] * M + a[1] * C, rhs), a, K, C


def _ground_input(system, z, x0, dx=0.05):
    """Road input f = k∘r + c∘ṙ (N) at every step for every contact, vectorised over time and over the
    leading axes of ``z`` (runs): shape z.shape[:-2] + (steps + 1, nc)."""
    nsteps = int(round(T / DT))
    x = x0 + V * (np.arange(nsteps + 1)[:, None] * DT) + system.contact_x  # (steps+1, nc)
    s = x / dx
    i = np.clip(np.floor(s).astype(int), 0, z.shape[-1] - 2)
    frac = s - i
    track = system.contact_track
    z0, z1 = z[..., track, i], z[..., track, i + 1]  # contact j uses column j of i
    r = z0 + frac * (z1 - z0)
    rdot = (z1 - z0) / dx * V
    return system.contact_k * r + system.contact_c * rdot


def _numpy_newmark(system, prof, x0):
    """A competent numpy Newmark-β (average acceleration) loop on the same matrices: the ground input
    precomputed for all steps, one precomputed step product per step, in-place updates."""
    PS, a, K, C = _step_matrices(system)
    n, nsteps = system.n, int(round(T / DT))
    F = _ground_input(system, prof.z, x0, prof.dx)
    q = np.zeros((nsteps + 1, n))
    v = np.zeros((nsteps + 1, n))
    acc = np.zeros((nsteps + 1, n))
    acc[0] = np.linalg.solve(system.M, _contact_matrix(system) @ F[0])
    x = np.empty(3 * n + F.shape[1])
    a0, a2, a3, a6, a7 = a[0], a[2], a[3], a[6], a[7]
    for k in range(nsteps):
        x[:n], x[n : 2 * n], x[2 * n : 3 * n], x[3 * n :] = q[k], v[k], acc[k], F[k + 1]
        q1 = PS @ x
        q[k + 1] = q1
        acc[k + 1] = a0 * (q1 - q[k]) - a2 * v[k] - a3 * acc[k]
        v[k + 1] = v[k] + (a6 * acc[k] + a7 * acc[k + 1])
    return q


def _numpy_newmark_runs(system, z, x0):
    """The Monte Carlo user's numpy loop: many runs (roughness realisations ``z``, shape (runs, tracks,
    samples)) at once, one (n × (3n + nc)) @ ((3n + nc) × runs) product per step, the ground input of
    all runs precomputed. Returns the accelerations (steps + 1, n, runs): what comfort needs."""
    PS, a, K, C = _step_matrices(system)
    n, nc, nsteps, runs = system.n, len(system.contact_dof), int(round(T / DT)), z.shape[0]
    F = np.ascontiguousarray(np.moveaxis(_ground_input(system, z, x0), 0, -1))  # (steps+1, nc, runs)
    E = _contact_matrix(system)
    acc = np.empty((nsteps + 1, n, runs))
    X = np.zeros((3 * n + nc, runs))  # [q; q̇; q̈; f]
    q, v, am = X[:n], X[n : 2 * n], X[2 * n : 3 * n]
    am[:] = np.linalg.solve(system.M, E @ F[0])
    acc[0] = am
    q1 = np.empty((n, runs))
    tmp = np.empty((n, runs))
    a0, a2, a3, a6, a7 = a[0], a[2], a[3], a[6], a[7]
    for k in range(nsteps):
        X[3 * n :] = F[k + 1]
        np.matmul(PS, X, out=q1)
        a1 = acc[k + 1]
        np.subtract(q1, q, out=a1)
        a1 *= a0
        np.multiply(v, a2, out=tmp)
        a1 -= tmp
        np.multiply(am, a3, out=tmp)
        a1 -= tmp
        np.multiply(am, a6, out=tmp)
        v += tmp
        np.multiply(a1, a7, out=tmp)
        v += tmp
        q[:] = q1
        am[:] = a1
    return acc


def rigid_pass_vs_numpy(quick: bool) -> dict:
    system, prof, x0 = _setup()
    q_np = _numpy_newmark(system, prof, x0)
    q_hbr = _hbr(system, prof, x0)["q"]
    rel = float(np.abs(q_np - q_hbr).max() / np.abs(q_hbr).max())
    if not rel < 1e-9:
        raise RuntimeError(f"the numpy loop disagrees with hbr (relative difference {rel:.2e})")
    reps = 5 if quick else 11
    th, tp = paired_times(lambda: _hbr(system, prof, x0), lambda: _numpy_newmark(system, prof, x0), reps)
    return {
        **speedup(th, tp),
        "meaning": "competent numpy Newmark loop (ground input precomputed, one precomputed step product "
        "per step, LU once) / hbr core time, same matrices, 10 s pass, dt 1 ms (target >= 100)",
        "target_hbr_s": 5e-3,
        "max_rel_difference": rel,
    }


def _mc_runs(runs: int):
    """``runs`` class-B realisations (seeds 0..runs-1) on the bench's pass, as (z stack, core inputs)."""
    system, prof, x0 = _setup()
    z = np.stack([iso8608("B", length=V * T + 20.0, dx=0.05, seed=s).z for s in range(runs)])
    return system, z, x0


def _hbr_runs(system, z, x0, chunk: int):
    """hbr's many-run path on the same runs, ``chunk`` runs a call, keeping the accelerations (what
    comfort needs, as the numpy loop keeps); returns the last chunk's outputs."""
    core = system.core_dict(x0=x0, speed=V)
    nsteps, n = int(round(T / DT)), system.n
    out = None
    for c0 in range(0, z.shape[0], chunk):
        profiles = [(0.0, 0.05, np.ascontiguousarray(zr)) for zr in z[c0 : c0 + chunk]]
        runs = [
            {
                "x0": x0,
                "y0": 0.0,
                "speed": V,
                "q0": np.zeros(n),
                "v0": np.zeros(n),
                "n_steps": nsteps,
                "profile": k,
            }
            for k in range(len(profiles))
        ]
        out = _core.simulate_batch(core, profiles, runs, DT, 0.25, 0.5, record="accelerations")
    return out


def _numpy_runs(system, z, x0, chunk: int):
    out = None
    for c0 in range(0, z.shape[0], chunk):
        out = _numpy_newmark_runs(system, z[c0 : c0 + chunk], x0)
    return out


def mc_rigid_vs_numpy_batched(quick: bool) -> dict:
    runs = 128 if quick else 1000
    chunk_hbr, chunk_np = 64, 250
    system, z, x0 = _mc_runs(runs)
    # Same answer: the last chunk's accelerations of both, against each other.
    got = _hbr_runs(system, z[-chunk_hbr:], x0, chunk_hbr)
    want = _numpy_newmark_runs(system, z[-chunk_hbr:], x0)
    a_hbr = np.stack([g["a"] for g in got], axis=-1)
    rel = float(np.abs(a_hbr - want).max() / np.abs(want).max())
    if not rel < 1e-9:
        raise RuntimeError(f"the vectorised numpy loop disagrees with hbr (relative difference {rel:.2e})")

    def numpy_one_thread():
        with threadpool_limits(limits=1, user_api="blas"):
            return _numpy_runs(system, z, x0, chunk_np)

    th, tp = paired_times(
        lambda: _hbr_runs(system, z, x0, chunk_hbr),
        numpy_one_thread,
        repeats=3 if quick else 5,
        warmup=0,
    )
    res = speedup(th, tp)
    return {
        **res,
        "meaning": f"{runs} runs (class B, a new seed each, 10 s at dt 1 ms, 13 DOF), dynamics only: numpy "
        f"loop vectorised over {chunk_np} runs a call (one (n x (3n+nc)) @ ((3n+nc) x runs) product per "
        f"step, BLAS on 1 thread) / hbr's many-run path ({chunk_hbr} runs a call, accelerations kept, "
        "1 thread) "
        "(target >= 3)",
        "runs": runs,
        "hbr_ns_per_run_step": res["hbr_s"] / (runs * T / DT) * 1e9,
        "numpy_ns_per_run_step": res["peer_s"] / (runs * T / DT) * 1e9,
        "max_rel_difference": rel,
    }


def e2e_rigid_runs_per_s(quick: bool) -> dict:
    import hbr
    from hbr.simulation import batch_metrics, simulate_batch

    runs = 8 if quick else 32
    base = hbr.Scenario()
    system = base.bus().system()
    scenarios = [base.with_overrides(seed=s) for s in range(runs)]

    def single():
        for sc in scenarios:
            hbr.simulate(sc, system=system).metrics()

    def batched():
        for c0 in range(0, runs, 16):
            for res in simulate_batch(scenarios[c0 : c0 + 16], systems=system):
                res.metrics()

    def metrics_only():
        for c0 in range(0, runs, 8):
            batch_metrics(scenarios[c0 : c0 + 8], systems=system)

    tb, ts = paired_times(batched, single, repeats=3 if quick else 5)
    tm, _ = paired_times(metrics_only, single, repeats=3 if quick else 5)
    b, s1, m = stats([runs / t for t in tb]), stats([runs / t for t in ts]), stats([runs / t for t in tm])
    return {
        "value": s1["median"],
        "unit": "runs/s",
        "meaning": f"paper case on the rigid road ({runs} runs, 12 000 steps each): hbr.simulate + "
        "Result.metrics() (every comfort metric, three passengers), one process, one thread",
        "min": s1["min"],
        "max": s1["max"],
        "batched_runs_per_s": b["median"],
        "batched_min_max": [b["min"], b["max"]],
        "batched_meaning": "the same runs through hbr.simulation.simulate_batch (16 a call) + metrics()",
        "batch_metrics_runs_per_s": m["median"],
        "batch_metrics_min_max": [m["min"], m["max"]],
        "batch_metrics_meaning": "the same runs' metrics through hbr.simulation.batch_metrics (8 a call: "
        "lockstep, accelerations only; what campaign workers use), bit for bit metrics()'s",
    }


def rigid_pass_vs_solve_ivp(quick: bool) -> dict:
    system, prof, x0 = _setup()
    K, C = system.with_tyres()
    Minv = np.linalg.inv(system.M)
    n = system.n
    dof, kt, ct = system.contact_dof, system.contact_k, system.contact_c

    def rhs(t, y):
        r, rd = _ground(system, prof, x0, t)
        f = np.zeros(n)
        f[dof] = kt * r + ct * rd
        return np.concatenate([y[n:], Minv @ (f - C @ y[n:] - K @ y[:n])])

    # Accuracy of hbr at dt = 1 ms against hbr at dt/8 (Newmark converges at second order).
    ref = _hbr(system, prof, x0, DT / 8)["q"][::8]
    hbr_q = _hbr(system, prof, x0)["q"]
    scale = np.abs(ref).max(axis=0)
    err_hbr = float((np.abs(hbr_q - ref).max(axis=0) / scale).max())
    t_eval = np.arange(hbr_q.shape[0]) * DT
    # The loosest RK45 tolerance whose error (same measure) is no larger than hbr's.
    chosen = None
    for rtol in (1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8):
        sol = solve_ivp(
            rhs, (0, T), np.zeros(2 * n), method="RK45", t_eval=t_eval, rtol=rtol, atol=rtol * 1e-3
        )
        err = float((np.abs(sol.y[:n].T - ref).max(axis=0) / scale).max())
        if err <= err_hbr:
            chosen = (rtol, err)
            break
    if chosen is None:
        return {"value": None, "error": "RK45 did not reach hbr's accuracy down to rtol 1e-8"}
    rtol, err = chosen
    s_ivp = timings(
        lambda: solve_ivp(
            rhs, (0, T), np.zeros(2 * n), method="RK45", t_eval=t_eval, rtol=rtol, atol=rtol * 1e-3
        ),
        repeats=3,
        warmup=0,
    )
    s_hbr = timings(lambda: _hbr(system, prof, x0), repeats=21)
    return {
        **ratio_of(s_ivp, s_hbr),
        "unit": "x",
        "meaning": "solve_ivp RK45 time at matching accuracy / hbr core time, 10 s pass (target >= 30)",
        "hbr_s": s_hbr["median"],
        "hbr_s_min_max": [s_hbr["min"], s_hbr["max"]],
        "solve_ivp_s": s_ivp["median"],
        "solve_ivp_s_min_max": [s_ivp["min"], s_ivp["max"]],
        "hbr_rel_error": err_hbr,
        "rk45_rtol": rtol,
        "rk45_rel_error": err,
    }


BENCHES = {
    "rigid_pass_vs_numpy": rigid_pass_vs_numpy,
    "rigid_pass_vs_solve_ivp": rigid_pass_vs_solve_ivp,
    "mc_rigid_vs_numpy_batched": mc_rigid_vs_numpy_batched,
    "e2e_rigid_runs_per_s": e2e_rigid_runs_per_s,
}
