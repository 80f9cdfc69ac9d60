"""The bus and passenger model: mass properties, static equilibrium, modes, apparent mass, validation."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from hbr.vehicle import GRAVITY, LOAD_CASES, Bus, BusGeometry, Passenger, Seat, SeatLayout


@pytest.fixture(scope="module")
def bus():
    return Bus.ik301()


def rigid_motion(system, bus, dz=0.0, pitch=0.0, roll=0.0):
    """DOF vector of a rigid motion of the whole vehicle (every mass moves with the body)."""
    g = bus.geometry
    q = np.zeros(system.n)
    q[:3] = dz, pitch, roll
    for i, (x, y) in zip(
        range(3, 7),
        [
            (g.x_front, g.track_front / 2),
            (g.x_front, -g.track_front / 2),
            (g.x_rear, g.track_rear / 2),
            (g.x_rear, -g.track_rear / 2),
        ],
        strict=True,
    ):
        q[i] = dz - x * pitch + y * roll
    for seat, _p, i1, i2 in system.passengers.values():
        q[i1] = q[i2] = dz - seat.x * pitch + seat.y * roll
    return q


def test_mass_properties_are_exact(bus):
    s = bus.system()
    g = bus.geometry
    assert np.allclose(s.M, s.M.T) and np.allclose(s.K, s.K.T) and np.allclose(s.C, s.C.T)
    up = rigid_motion(s, bus, dz=1.0)
    assert up @ s.M @ up == pytest.approx(bus.total_mass(), rel=1e-12)
    # Pitch about the CG: the body's inertia (passengers included) plus the axles as point masses.
    p = rigid_motion(s, bus, pitch=1.0)
    expected = bus.jy_pitch + bus.front_axle_mass * g.x_front**2 + bus.rear_axle_mass * g.x_rear**2
    assert p @ s.M @ p == pytest.approx(expected, rel=1e-12)
    # Roll: body roll inertia plus each axle's roll inertia plus its mass about the centre (zero: centred).
    r = rigid_motion(s, bus, roll=1.0)
    expected = bus.jx_roll + bus.front_axle_roll_inertia + bus.rear_axle_roll_inertia
    assert r @ s.M @ r == pytest.approx(expected, rel=1e-12)
    # Rigid motions stretch no spring.
    for q in (up, p, r):
        assert np.abs(s.K @ q).max() < 1e-6 * np.abs(s.K).max()


def test_axle_mass_matrix_derivation():
    bus = Bus.ik301(passengers=None)
    s = bus.system()
    m, j, t = bus.front_axle_mass, bus.front_axle_roll_inertia, bus.geometry.track_front
    block = s.M[3:5, 3:5]
    assert block == pytest.approx(
        np.array([[m / 4 + j / t**2, m / 4 - j / t**2], [m / 4 - j / t**2, m / 4 + j / t**2]])
    )
    # Axle centre motion carries m, axle roll carries J.
    centre = np.array([1.0, 1.0])
    tilt = np.array([t / 2, -t / 2])
    assert centre @ block @ centre == pytest.approx(m)
    assert tilt @ block @ tilt == pytest.approx(j)


def test_static_equilibrium_carries_the_weight(bus):
    s = bus.system()
    qs, forces = s.static_state()
    assert forces.sum() == pytest.approx(bus.total_mass() * GRAVITY, rel=1e-12)
    # Moment balance about the CG in pitch: front and rear reactions against the weights' moments.
    g = bus.geometry
    front, rear = forces[:2].sum(), forces[2:].sum()
    axle_moment = GRAVITY * (bus.front_axle_mass * g.x_front + bus.rear_axle_mass * g.x_rear)
    human_moment = GRAVITY * sum(p.mass * seat.x for seat, p, _, _ in s.passengers.values())
    assert front * g.x_front + rear * g.x_rear == pytest.approx(axle_moment + human_moment, rel=1e-9)
    assert np.all(forces > 0)


def test_modes_are_labelled_and_ordered(bus):
    modes = bus.modes()
    freqs = [m.frequency_hz for m in modes]
    assert freqs == sorted(freqs)
    labels = [m.label for m in modes]
    for expected in ("bounce", "pitch", "roll", "front axle hop", "rear axle hop"):
        assert expected in labels
    body = [m.frequency_hz for m in modes if m.label in ("bounce", "pitch", "roll")]
    hop = [m.frequency_hz for m in modes if "hop" in m.label]
    assert max(body) < 2.0 and min(hop) > 5.0
    # Each passenger's branch 2 sits at its fixed-seat frequency (the body barely moves at 26 Hz).
    top = [m for m in modes if "branch 2" in m.label]
    assert len(top) == 3
    f2 = Passenger.paper().branch_frequencies()[1]
    assert all(abs(m.frequency_hz - f2) / f2 < 0.01 for m in top)


def test_apparent_mass():
    p = Passenger.paper()
    assert p.apparent_mass(0.0) == pytest.approx(p.mass)
    assert p.branch_frequencies() == pytest.approx((4.92, 26.59), abs=0.01)
    f = np.linspace(0.5, 40, 800)
    am = np.abs(p.apparent_mass(f))
    # Standards.md §4: a peak near 5 Hz, and the paper's k2 gives a second, larger one near 26 Hz.
    low = f < 10
    assert 4.0 < f[low][np.argmax(am[low])] < 5.0
    assert 25.0 < f[np.argmax(am)] < 27.0
    # At very high frequency only m0 follows the seat.
    assert abs(p.apparent_mass(1e5)) == pytest.approx(p.m0, rel=1e-3)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warnings where ω² exceeds the float range
        assert p.apparent_mass(np.array([1e150, 1e300])) == pytest.approx([p.m0, p.m0])


def test_load_cases_scale_inertia():
    full = Bus.ik301("full-load")
    empty = Bus.ik301("no-load")
    assert empty.sprung_mass == LOAD_CASES["no-load"]
    assert empty.jy_pitch / full.jy_pitch == pytest.approx(empty.sprung_mass / full.sprung_mass)
    assert Bus.ik301(18050).sprung_mass == 18050.0
    assert Bus.ik301(np.float32(18050)).sprung_mass == 18050.0


def test_load_is_kg_only_never_guessed():
    # 18.05 was once read as tonnes; a load is a case name or kg, and a mass below the empty bus is refused.
    with pytest.raises(ValueError, match=r"load must be .*sprung mass in kg >= 11570.*got 18\.05"):
        Bus.ik301(18.05)
    for bad in ("18050", True, None, float("nan"), 1e400, 3 + 0j):
        with pytest.raises(ValueError, match="^load must be"):
            Bus.ik301(bad)


def test_seat_layout():
    layout = SeatLayout.city_bus()
    seats = layout.all_seats()
    assert len(seats) == 44
    geometry = BusGeometry()
    assert all(geometry.contains(s.x, s.y) for s in seats)
    with pytest.raises(ValueError, match="seat row"):
        layout.seat(11, 0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"sprung_mass": -1.0}, "sprung_mass"),
        ({"airbag_k": 0.0}, "airbag_k"),
        ({"tyre_k": float("nan")}, "tyre_k"),
        ({"front_axle_mass": 0.0}, "front_axle_mass"),
        ({"contact_pressure": -1.0}, "contact_pressure"),
    ],
)
def test_bad_bus_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Bus.ik301(**kwargs)


def test_bad_passenger_and_seat():
    with pytest.raises(ValueError, match="Passenger.m1"):
        Passenger(m1=0.0)
    with pytest.raises(ValueError, match="Passenger.k2"):
        Passenger(k2=-5.0)
    with pytest.raises(ValueError, match="outside the body"):
        Bus.ik301(passengers=None).with_passengers((Passenger.paper("p"), Seat("p", 9.0, 0.0)))
    with pytest.raises(ValueError, match="outside the body"):
        Bus.ik301(passengers=None).with_passengers((Passenger.paper("p"), Seat("p", 0.0, 1.5)))
    with pytest.raises(ValueError, match="load must be a load-case name"):
        Bus.ik301("heavy")
    with pytest.raises(ValueError, match="cg_to_front_axle"):
        BusGeometry(cg_to_front_axle=7.0)
    with pytest.raises(ValueError, match="dual_spacing"):
        BusGeometry(dual_spacing=0.2)
    with pytest.raises(ValueError, match="tyre_width"):
        BusGeometry(tyre_width=0.0)


def test_dt_check_names_the_mode(bus):
    s = bus.system()
    s.check_dt(1e-3)
    with pytest.raises(ValueError, match=r"passenger .* branch 2, 26\.\d+ Hz"):
        s.check_dt(0.01)
    with pytest.raises(ValueError, match=r"passenger .* branch 2, 26\.\d+ Hz"):
        s.check_dt(0.01)  # a refusal is not remembered as a pass


def test_dt_check_is_remembered_for_the_same_matrices_only(bus):
    # A passed check is not repeated for a system with the same M, K and tyres (every run of a
    # campaign); a stiffer system is checked again.
    from dataclasses import replace

    from hbr.vehicle import system as system_module

    s = bus.system()
    s.check_dt(2e-3)
    assert any(key[4] == 2e-3 for key in system_module._DT_PASSED)
    stiff = replace(s, K=s.K * 100.0)
    with pytest.raises(ValueError, match="cannot resolve the highest mode"):
        stiff.check_dt(2e-3)
    stiff_tyres = replace(s, contact_k=np.asarray(s.contact_k) * 400.0)
    with pytest.raises(ValueError, match="cannot resolve the highest mode"):
        stiff_tyres.check_dt(2e-3)
    s.check_dt(2e-3)


def test_footprints_carry_the_static_load_at_the_contact_pressure(bus):
    s = bus.system()
    _, forces = s.static_state()
    fp = s.footprints()
    g = bus.geometry
    # Front: one tyre per wheel; rear: a dual pair, centres dual_spacing apart.
    assert list(fp["count"]) == [1, 1, 2, 2]
    assert np.allclose(fp["spacing"], [0, 0, g.dual_spacing, g.dual_spacing])
    assert np.allclose(fp["width"], g.tyre_width)
    # pressure x total footprint area = the static wheel load
    area = fp["length"] * fp["width"] * fp["count"]
    assert np.allclose(bus.contact_pressure * area, forces, rtol=1e-12)
    assert np.all((fp["length"] > 0.1) & (fp["length"] < 0.3))  # a bus tyre's 0.1-0.3 m patch
    core = s.core_dict(x0=0.0, speed=10.0)
    assert np.allclose(core["contact_patch_length"], fp["length"])
    # Zero pressure: point contacts, as in the paper.
    point = Bus.ik301(contact_pressure=0.0).system().footprints()
    assert np.all(point["length"] == 0) and np.all(point["width"] == 0)


def test_any_vehicle_system_has_labelled_modes():
    from hbr.vehicle import VehicleSystem

    ms, mu, ks, kt = 400.0, 40.0, 2.0e4, 2.0e5
    qc = VehicleSystem(
        dof_names=("body", "wheel"),
        M=np.diag([ms, mu]),
        C=np.zeros((2, 2)),
        K=np.array([[ks, -ks], [-ks, ks]]),
        gravity=-GRAVITY * np.array([ms, mu]),
        contact_names=("tyre",),
        contact_dof=np.array([1]),
        contact_k=np.array([kt]),
        contact_c=np.array([0.0]),
        contact_x=np.array([0.0]),
        contact_y=np.array([0.0]),
        contact_track=np.array([0]),
    )
    modes = qc.modes()
    assert [m.label for m in modes] == ["body", "wheel"]
    # the two-mass oscillator's frequencies, from its characteristic polynomial
    w2 = np.roots([ms * mu, -(ms * (ks + kt) + mu * ks), ks * kt])
    assert np.allclose(sorted(m.frequency_hz for m in modes), np.sqrt(np.sort(w2)) / (2 * np.pi), rtol=1e-10)
    qc.check_dt(1e-3)


def test_nan_inputs_are_refused_naming_the_argument():
    system = Bus.ik301().system()
    with pytest.raises(ValueError, match=r"^f contains 1 non-finite"):
        Passenger.paper().apparent_mass([1.0, np.nan])
    with pytest.raises(ValueError, match="complex values are not allowed"):
        Passenger.paper().apparent_mass(np.array([1.0 + 1j]))
    nc = len(system.contact_dof)
    with pytest.raises(ValueError, match=r"^forces contains 1 non-finite"):
        system.footprints(np.r_[np.nan, np.ones(nc - 1) * 1e4])
    with pytest.raises(ValueError, match=rf"^ground must have shape \({nc}\)"):
        system.static_displacement(np.zeros(nc + 1))
    with pytest.raises(ValueError, match=r"^ground contains .* non-finite"):
        system.static_displacement(np.full(nc, np.nan))
    assert np.all(np.isfinite(system.static_displacement(np.full(nc, 0.01))))


def test_passenger_names_that_a_saved_result_cannot_hold_are_refused():
    with pytest.raises(ValueError, match=r"^Passenger.name must be .* without '/'"):
        Passenger("front/left")
    with pytest.raises(ValueError, match=r"^Passenger.m1 must be a positive finite number, got '33.7'"):
        Passenger(m1="33.7")


def test_a_footprint_longer_than_a_tyre_is_refused():
    with pytest.raises(
        ValueError, match=r"^contact_pressure = 1 Pa makes tyre footprints up to .* use contact_pressure >= "
    ):
        Bus.ik301(contact_pressure=1.0).system().footprints()
    fp = Bus.ik301().system().footprints()
    assert 0.1 < fp["length"].max() < 0.4  # 0.7 MPa: the 0.23 m front footprint of docs/vehicle.md


def test_reprs_are_short():
    bus = Bus.ik301("full-load")
    assert repr(bus) == (
        "Bus('IK-301', sprung mass 15890 kg, 3 passenger(s) ['front', 'middle', 'rear'], "
        "contact pressure 700000 Pa)"
    )
    assert repr(bus.system()).startswith("VehicleSystem(13 DOFs, 4 contacts ['front-left', ")
    assert len(repr(bus.system())) < 200
