"""The Rust Newmark core against independent oracles: convergence order, energy, the analytic frequency
response, and an independent integrator (scipy's solve_ivp)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import solve

import hbr
from _dynamics_helpers import ground_input, run_core
from hbr.vehicle import Bus


@pytest.fixture(scope="module")
def system():
    return Bus.ik301().system()


def sine_tracks(length, dx, wavelength, amp, phase_right=0.0):
    x = np.arange(int(round(length / dx)) + 1) * dx
    return np.vstack(
        [amp * np.sin(2 * np.pi * x / wavelength), amp * np.sin(2 * np.pi * x / wavelength + phase_right)]
    )


def test_second_order_convergence_in_dt(system):
    # Smooth forcing: a constant-slope road (r = s·x, no kinks) entered from rest, plus an initial
    # displacement and velocity, excite every mode. The error then falls as dt^2: Richardson ratios of 4.
    v, dx, slope = 10.0, 5.0, 0.01
    x = np.arange(41) * dx
    tracks = np.vstack([slope * x, slope * x])
    rng = np.random.default_rng(3)
    q0 = rng.normal(0, 1e-3, system.n)
    v0 = rng.normal(0, 1e-2, system.n)
    T = 2.0
    sols = {}
    for dt in (2e-3, 1e-3, 5e-4, 2.5e-4):
        out = run_core(system, tracks, dx, v, dt, int(round(T / dt)), q0=q0, v0=v0)
        sols[dt] = out["q"][:: int(round(2e-3 / dt))]
    levels = sorted(sols, reverse=True)
    errs = [np.abs(sols[a] - sols[b]).max() for a, b in zip(levels, levels[1:], strict=False)]
    order = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(np.abs(order - 2.0) < 0.1), order


def test_undamped_free_vibration_conserves_energy():
    bus = Bus.ik301(airbag_c=0.0, tyre_c=0.0)
    bus = bus.with_passengers(
        *[(p.__class__(p.name, p.m0, p.m1, p.k1, 0.0, p.m2, p.k2, 0.0), s) for p, s in bus.passengers]
    )
    system = bus.system()
    assert not system.C.any()
    K, _ = system.with_tyres()
    rng = np.random.default_rng(0)
    q0 = rng.normal(0, 1e-2, system.n)
    v0 = rng.normal(0, 1e-1, system.n)
    tracks = np.zeros((2, 3))
    out = run_core(system, tracks, 50.0, 10.0, 1e-3, 5000, q0=q0, v0=v0)
    q, v = out["q"], out["v"]
    energy = 0.5 * np.einsum("ti,ij,tj->t", v, system.M, v) + 0.5 * np.einsum("ti,ij,tj->t", q, K, q)
    assert np.abs(energy / energy[0] - 1).max() < 1e-10


@pytest.mark.parametrize("f_hz", [1.2, 4.9, 9.0])
def test_steady_state_matches_analytic_frequency_response(system, f_hz):
    v = 10.0
    wavelength = v / f_hz
    dx = wavelength / 400  # interpolation error of the sine ~ (pi/400)^2/8, below 1e-5
    amp = 2e-3
    T = 12.0
    tracks = sine_tracks(v * T + 20.0, dx, wavelength, amp, phase_right=0.7)
    dt = 2.5e-4
    x0 = -float(np.min(system.contact_x))
    out = run_core(system, tracks, dx, v, dt, int(round(T / dt)), x0=x0)
    # Analytic: Q(w) = (K - w^2 M + j w C)^-1 E (k + j w c) R_j, R_j = amp e^{j(phase of contact j)}
    w = 2 * np.pi * f_hz
    K, C = system.with_tyres()
    phase = 2 * np.pi * (x0 + system.contact_x) / wavelength + np.where(system.contact_track == 1, 0.7, 0.0)
    R = amp * np.exp(1j * phase)  # r_j(t) = Im(R_j e^{jwt})
    F = np.zeros(system.n, complex)
    np.add.at(F, system.contact_dof, (system.contact_k + 1j * w * system.contact_c) * R)
    Q = solve(K - w**2 * system.M + 1j * w * C, F)
    t = np.arange(out["q"].shape[0]) * dt
    keep = t > T - 4.0  # transients (slowest decay ~ zeta*w of the roll mode) long gone
    basis = np.column_stack([np.sin(w * t[keep]), np.cos(w * t[keep])])
    coef, *_ = np.linalg.lstsq(basis, out["q"][keep], rcond=None)
    simulated = coef[0] + 1j * coef[1]  # q = Im(Q e^{jwt}) = Re(Q) sin + Im(Q) cos
    # Newmark's relative period error (w dt)^2/12 is 1.7e-5 at 9 Hz (measured errors 2e-5 .. 5e-5)
    err = np.abs(simulated - Q).max() / np.abs(Q).max()
    assert err < 2e-4, err


def test_core_agrees_with_solve_ivp(system):
    v, dx, dt, T = 10.0, 0.05, 2.5e-4, 3.0
    prof = hbr.roughness.iso8608("C", length=100.0, dx=dx, seed=4)
    x0 = -float(np.min(system.contact_x))
    out = run_core(system, prof.z, dx, v, dt, int(round(T / dt)), x0=x0)
    K, C = system.with_tyres()
    Minv = np.linalg.inv(system.M)
    r_rdot = ground_input(system, prof.z, dx, v, x0)
    n = system.n

    def rhs(t, y):
        r, rd = r_rdot(t)
        f = np.zeros(n)
        np.add.at(f, system.contact_dof, system.contact_k * r + system.contact_c * rd)
        q, qd = y[:n], y[n:]
        return np.concatenate([qd, Minv @ (f - C @ qd - K @ q)])

    t_eval = np.arange(out["q"].shape[0]) * dt
    # The input has slope kinks every dx/v = 5 ms: a step limit keeps RK45 honest across them.
    sol = solve_ivp(rhs, (0, T), np.zeros(2 * n), t_eval=t_eval, rtol=1e-10, atol=1e-13, max_step=1e-3)
    assert sol.success
    ref = sol.y[:n].T
    for i, name in enumerate(system.dof_names):
        scale = np.abs(ref[:, i]).max()
        err = np.abs(out["q"][:, i] - ref[:, i]).max() / scale
        # Newmark's period error at the highest mode (26.6 Hz): (w dt)^2/12 = 1.5e-4; measured <= 1.1e-5
        assert err < 1e-4, (name, err)


def _inverse(a):
    """Gauss–Jordan inverse with partial pivoting, in ``a``'s dtype (numpy's linalg has no longdouble)."""
    n = a.shape[0]
    a, inv = a.copy(), np.eye(n, dtype=a.dtype)
    for i in range(n):
        p = i + int(np.argmax(np.abs(a[i:, i])))
        a[[i, p]], inv[[i, p]] = a[[p, i]], inv[[p, i]]
        d = a[i, i]
        a[i] /= d
        inv[i] /= d
        for r in range(n):
            if r != i:
                inv[r] -= a[r, i] * inv[i]
                a[r] -= a[r, i] * a[i]
    return inv


@pytest.mark.skipif(np.finfo(np.longdouble).eps > 1e-18, reason="needs an extended-precision longdouble")
def test_rigid_pass_round_off_against_extended_precision(system):
    # The same Newmark recurrence (the general loop's three-vector form) in x87 extended precision (64-bit
    # mantissa, ~2000 x float64's) on the same matrices and road input: what is left is the float64
    # round-off of the core's pass (the rigid loop's equilibrium-form product included), over 4000 steps.
    # Measured 5.5e-12 of the displacement scale (9.5e-12 with the general loop's 3n + nc column
    # product the rigid loop used before); float64 inputs rounded differently (the road input here is
    # numpy's) account for ~1e-12; a wrong formula or step would be many orders more.
    v, dx, dt, steps = 10.0, 0.05, 1e-3, 4000
    prof = hbr.roughness.iso8608("B", length=100.0, dx=dx, seed=1)
    x0 = -float(np.min(system.contact_x))
    q_core = run_core(system, prof.z, dx, v, dt, steps, x0=x0)["q"]
    ld = np.longdouble
    r_rdot = ground_input(system, prof.z, dx, v, x0)
    K, C = (m.astype(ld) for m in system.with_tyres())
    M = system.M.astype(ld)
    E = np.zeros((system.n, len(system.contact_dof)), dtype=ld)
    E[system.contact_dof, np.arange(len(system.contact_dof))] = 1
    k_t, c_t = system.contact_k.astype(ld), system.contact_c.astype(ld)
    f = [k_t * r.astype(ld) + c_t * rd.astype(ld) for r, rd in (r_rdot(k * dt) for k in range(steps + 1))]
    dt_, b, g = ld(dt), ld(0.25), ld(0.5)
    a0, a1, a2 = 1 / (b * dt_**2), g / (b * dt_), 1 / (b * dt_)
    a3, a4, a5 = 1 / (2 * b) - 1, g / b - 1, dt_ / 2 * (g / b - 2)
    a6, a7 = dt_ * (1 - g), g * dt_
    k_hat_inv = _inverse(K + a0 * M + a1 * C)
    q = np.zeros(system.n, dtype=ld)
    vel = np.zeros(system.n, dtype=ld)
    acc = _inverse(M) @ (E @ f[0])
    ref = [q]
    for k in range(steps):
        rhs = E @ f[k + 1] + M @ (a0 * q + a2 * vel + a3 * acc) + C @ (a1 * q + a4 * vel + a5 * acc)
        q1 = k_hat_inv @ rhs
        acc1 = a0 * (q1 - q) - a2 * vel - a3 * acc
        vel = vel + a6 * acc + a7 * acc1
        q, acc = q1, acc1
        ref.append(q)
    ref = np.array(ref)
    err = float(np.max(np.abs(q_core - ref)) / np.max(np.abs(ref)))
    assert err < 3e-11, err


def test_core_rejects_nan_profile_and_bad_newmark(system):
    tracks = np.zeros((2, 100))
    tracks[0, 50] = np.nan
    with pytest.raises(ValueError, match="not finite"):
        run_core(system, tracks, 1.0, 10.0, 1e-3, 10)
    with pytest.raises(ValueError, match="beta"):
        run_core(system, np.zeros((2, 100)), 1.0, 10.0, 1e-3, 10, beta=0.1)


def test_leaving_the_profile_is_a_simulation_error(system):
    with pytest.raises(hbr.SimulationError, match=r"step \d+ \(t = .* outside the roughness profile"):
        run_core(system, np.zeros((2, 20)), 1.0, 10.0, 1e-3, 5000)


@pytest.mark.parametrize("changes", [{"speed_kmh": 1e-6}, {"dt": 1e-9}])
def test_a_pass_too_long_to_record_is_refused_not_aborted(changes):
    # 10^10 .. 10^11 samples of histories: the core refuses before allocating (MemoryError with the
    # sizes and what to change) instead of aborting the interpreter.
    with pytest.raises(MemoryError, match="time histories of this pass.*use a larger dt"):
        hbr.simulate(hbr.Scenario(**changes))
