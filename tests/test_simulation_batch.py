"""simulate_batch: many passes at once, entry by entry what simulate returns, bit for bit, or the error it
raises; batch_metrics: what simulate(...).metrics() returns; the core's lockstep batch returns a failing
run as the error simulate_pass raises."""

from __future__ import annotations

import numpy as np
import pytest

import hbr
from hbr.scenario import Scenario
from hbr.simulation import batch_metrics, simulate, simulate_batch


def _same_pass(got, want):
    for key in ("q", "v", "a", "contact_force", "roughness", "contact_x", "road_deflection", "t"):
        assert np.array_equal(getattr(got, key), getattr(want, key)), key
    assert got.info == want.info and got.eval_start == want.eval_start
    for who in want.seats:
        for k in want.seats[who]:
            assert np.array_equal(got.seats[who][k], want.seats[who][k])
            assert np.array_equal(got.humans[who]["z"], want.humans[who]["z"])


def test_simulate_batch_equals_simulate_run_by_run():
    base = Scenario(distance=12.0, lead_in=1.0)
    system = base.bus().system()
    # Different seeds, speeds (so lengths) and classes in lockstep; one run that simulate refuses (dt
    # too coarse for the wheel hop), one with loss of contact (the general loop, run by itself) and one
    # with another system object (its own batch).
    scenarios = [
        base.with_overrides(seed=s, speed_kmh=30 + 4 * s, road_class="BCD"[s % 3]) for s in range(10)
    ]
    scenarios += [base.with_overrides(dt=0.05), base.with_overrides(contact_loss=True, road_class="E")]
    systems = [system] * len(scenarios)
    systems[3] = base.bus().system()
    want = []
    for sc, sy in zip(scenarios, systems, strict=True):
        try:
            want.append(simulate(sc, system=sy))
        except ValueError as exc:
            want.append(exc)
    assert isinstance(want[10], ValueError)
    assert want[11].info["iterations"]["max"] > 0  # the contact solve ran
    for threads in (1, 2):
        got = simulate_batch(scenarios, systems=systems, threads=threads)
        for g, w in zip(got, want, strict=True):
            if isinstance(w, Exception):
                assert type(g) is type(w) and str(g) == str(w)
            else:
                _same_pass(g, w)
        assert got[0].metrics() == want[0].metrics()


def test_batch_metrics_equal_simulate_metrics_run_by_run():
    base = Scenario(distance=12.0, lead_in=1.0)
    system = base.bus().system()
    # Lockstep runs of different lengths and classes; one that simulate refuses (dt), one with loss of
    # contact (run alone), one without passengers and one too short to rate (errors of metrics()).
    scenarios = [base.with_overrides(seed=s, speed_kmh=20 + 5 * s, road_class="BCD"[s % 3]) for s in range(5)]
    scenarios += [
        base.with_overrides(dt=0.05),
        base.with_overrides(contact_loss=True, road_class="E"),
        base.with_overrides(passengers=[]),
        base.with_overrides(distance=0.5),
    ]
    systems = [system] * len(scenarios)
    systems[7] = scenarios[7].bus().system()
    want = []
    for sc, sy in zip(scenarios, systems, strict=True):
        try:
            want.append(simulate(sc, system=sy).metrics(motion_sickness=True))
        except ValueError as exc:
            want.append(exc)
    assert [isinstance(w, Exception) for w in want] == [False] * 5 + [True, False, True, True]
    for threads in (1, 2):
        got = batch_metrics(scenarios, systems=systems, motion_sickness=True, threads=threads)
        for g, w in zip(got, want, strict=True):
            if isinstance(w, Exception):
                assert type(g) is type(w) and str(g) == str(w)
            else:
                assert g == w  # every value of every passenger, exactly
    exact = batch_metrics(scenarios[:2], systems=system, exact=True)
    assert exact == [simulate(sc, system=system).metrics(exact=True) for sc in scenarios[:2]]


def test_batch_metrics_of_a_one_passenger_bus_equal_its_single_passes():
    # One passenger: a pass alone has one-row stacks of seat and body signals, the batch stacks of many,
    # and every record is longer than numpy's 8192-sample buffers (a sum whose order depended on the
    # stack once made the VDVs differ in their last bits).
    base = Scenario(passengers=(hbr.scenario.PassengerSpec.paper_three()[0],))
    system = base.bus().system()
    scenarios = [base.with_overrides(seed=s, road_class="BC"[s % 2]) for s in range(3)]
    got = batch_metrics(scenarios, systems=system)
    assert got == [simulate(sc, system=system).metrics() for sc in scenarios]
    assert all(r[next(iter(r))]["duration_s"] * 1000 > 8192 for r in got)


def test_core_batch_returns_a_failing_run_as_the_error_simulate_pass_raises():
    from hbr import _core

    system = Scenario().bus().system()
    prof = hbr.roughness.iso8608("C", length=120.0, dx=0.05, seed=2)
    x0 = -float(np.min(system.contact_x))
    core = system.core_dict(x0=x0, speed=10.0)
    tracks = np.ascontiguousarray(prof.z)
    profiles = [(0.0, prof.dx, tracks)]
    # 5 s at 10 m/s stays on the 120 m profile; 12 s do not.
    runs = [
        {
            "x0": x0,
            "y0": 0.0,
            "speed": 10.0,
            "q0": np.zeros(system.n),
            "v0": np.zeros(system.n),
            "n_steps": n,
            "profile": 0,
        }
        for n in (5000, 12000)
    ]
    ok, failed = _core.simulate_batch(core, profiles, runs, 1e-3, 0.25, 0.5)
    (want,), _ = _core.simulate_pass([core], 0.0, prof.dx, tracks, 1e-3, 0.25, 0.5, 5000)
    assert all(np.array_equal(ok[k], want[k]) for k in want)
    with pytest.raises(hbr.SimulationError) as raised:
        _core.simulate_pass([core], 0.0, prof.dx, tracks, 1e-3, 0.25, 0.5, 12000)
    assert isinstance(failed, hbr.SimulationError) and str(failed) == str(raised.value)
    assert "outside the roughness profile" in str(failed)
    with pytest.raises(ValueError, match=r"runs\[0\].profile = 1: there are 1 profiles"):
        _core.simulate_batch(core, profiles, [{**runs[0], "profile": 1}], 1e-3, 0.25, 0.5)


def test_simulate_batch_refuses_bad_arguments():
    base = Scenario(distance=12.0, lead_in=1.0)
    system = base.bus().system()
    with pytest.raises(ValueError, match="threads must be an integer >= 1"):
        simulate_batch([base], threads=0)
    with pytest.raises(ValueError, match="systems has 2 entries for 1 scenarios"):
        simulate_batch([base], systems=[system, system])
    with pytest.raises(ValueError, match="threads must be an integer >= 1"):
        batch_metrics([base], threads=1.5)
