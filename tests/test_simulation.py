"""simulate() end to end on the rigid road: equilibrium start, symmetry, wheelbase delay, linearity in
roughness, seat kinematics and bad input (the Result's own methods: tests/test_result.py; scenario files:
tests/test_scenario.py; many runs at once: tests/test_simulation_batch.py)."""

from __future__ import annotations

import numpy as np
import pytest

import hbr
from hbr.roughness import Profile
from hbr.scenario import PassengerSpec, Scenario
from hbr.simulation import simulate


@pytest.fixture(scope="module")
def paper_result():
    return simulate(Scenario())


def test_flat_road_gives_zero_dynamic_response():
    sc = Scenario(distance=20.0, lead_in=0.0)
    system = sc.bus().system()
    n = 3000
    flat = Profile(x=np.arange(n) * 0.05, z=np.zeros((2, n)), dx=0.05)
    res = simulate(sc, profile=flat)
    assert np.all(res.q == 0.0) and np.all(res.a == 0.0)
    _, static = system.static_state()
    assert np.allclose(res.contact_force, static[None, :], rtol=1e-12)


def test_identical_tracks_and_a_symmetric_bus_give_no_roll():
    sc = Scenario(passengers=(PassengerSpec("a", 1.0, 0.0), PassengerSpec("b", -1.0, 0.0)), distance=50.0)
    system = sc.bus().system()
    p = hbr.roughness.iso8608("C", length=120.0, dx=0.05, seed=2, track_model="identical")
    res = simulate(sc, system=system, profile=p)
    assert np.abs(res.body["z"]["a"]).max() > 0.1
    assert np.abs(res.body["roll"]["q"]).max() < 1e-12 * np.abs(res.body["pitch"]["q"]).max() + 1e-15
    assert np.abs(res.q[:, 3] - res.q[:, 4]).max() < 1e-12 * np.abs(res.q[:, 3]).max()


def test_rear_wheels_follow_the_front_by_the_wheelbase(paper_result):
    res = paper_result
    geometry = Scenario().bus().geometry
    delay = int(round(geometry.wheelbase / Scenario().speed / res.dt))
    front, rear = res.roughness[:, 0], res.roughness[:, 2]
    assert np.allclose(rear[delay:], front[:-delay], rtol=0, atol=1e-12)
    assert np.allclose(res.contact_x[:, 0] - res.contact_x[:, 2], geometry.wheelbase)


def test_response_is_linear_in_roughness():
    a = simulate(Scenario(road_class="A")).summary()
    d = simulate(Scenario(road_class="D")).summary()
    for pa, pd in zip(a["passengers"], d["passengers"], strict=True):
        for method in ("paper", "iso2631"):
            assert pd["a_w"][method] == pytest.approx(8.0 * pa["a_w"][method], rel=1e-9)
            for axis, value in pa["a_w_axes"][method].items():
                assert pd["a_w_axes"][method][axis] == pytest.approx(8.0 * value, rel=1e-9)


def test_seat_motion_follows_the_body_kinematics(paper_result):
    res = paper_result
    x, y = res.seat_positions["rear"]["x"], res.seat_positions["rear"]["y"]
    a = res.a
    assert np.allclose(res.seats["rear"]["z"], a[:, 0] - x * a[:, 1] + y * a[:, 2], atol=1e-12)


def test_bad_runs_fail_before_work():
    with pytest.raises(ValueError, match=r"highest mode .* Hz"):
        simulate(Scenario(dt=0.02))
    short = hbr.roughness.iso8608("B", length=100.0, dx=0.05, seed=1)
    with pytest.raises(ValueError, match="profile ends at"):
        simulate(Scenario(distance=200.0), profile=short)
    with pytest.raises(ValueError, match="outside the body"):
        simulate(Scenario(passengers=(PassengerSpec("p", 0.0, 2.0),)))
    # Too large for memory: said in the scenario's fields, not the synthesis function's arguments.
    with pytest.raises(MemoryError, match=r"roughness profile of this pass .*shorten distance or lead_in"):
        simulate(Scenario(distance=1e7))


# ---- many runs at once -----------------------------------------------------------------------------
