"""The reduced road (``road_model = "reduced"``, issue 10) against the full FE road it is built from, on
the coarse mesh: contact forces, deflection under the wheels and every passenger's a_w, over roughness
classes and speeds, with loss of contact and with the paper's iteration; and the stiff-pavement limit
(the rigid road). Short windows of steps keep the full FE passes quick."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import hbr
from hbr.pavement import Pavement
from hbr.roughness import Profile
from hbr.scenario import Scenario
from hbr.simulation import simulate


@pytest.fixture(scope="module", autouse=True)
def cache(tmp_path_factory):
    """One basis cache for the module (each basis is built once, then read)."""
    with pytest.MonkeyPatch.context() as mp:
        path = tmp_path_factory.mktemp("hbr-cache")
        mp.setenv("HBR_CACHE_DIR", str(path))
        yield path


def _rel_rms(a, b):
    return float(np.sqrt(np.mean((a - b) ** 2) / np.mean(b**2)))


def _aw(result):
    return {(p["name"], m): p["a_w"][m] for p in result.summary()["passengers"] for m in ("paper", "iso2631")}


def _pair(**kw):
    """The same scenario on the full and on the reduced road."""
    full = simulate(Scenario(road_model="full", mesh="coarse", **kw))
    red = simulate(Scenario(road_model="reduced", mesh="coarse", **kw))
    return full, red


def _window(speed_kmh: float, seconds: float = 1.0) -> dict:
    """A 1 m lead-in and `seconds` of evaluated driving at `speed_kmh`."""
    return {"speed_kmh": speed_kmh, "lead_in": 1.0, "distance": speed_kmh / 3.6 * seconds}


def _check(full, red, force_tol=0.005, deflection_tol=0.01, aw_tol=0.005):
    ef = _rel_rms(red.contact_force, full.contact_force)
    ed = _rel_rms(red.road_deflection, full.road_deflection)
    assert ef <= force_tol, f"contact force error {ef:.2e}"
    assert ed <= deflection_tol, f"deflection error {ed:.2e}"
    assert np.abs(full.road_deflection).max() > 5e-5  # the road does deflect under the bus
    a, b = _aw(red), _aw(full)
    for key in a:
        assert a[key] == pytest.approx(b[key], rel=aw_tol), key


@pytest.mark.parametrize("speed", [18.0, 54.0, 108.0])
@pytest.mark.parametrize("road_class", ["A", "B", "C", "D"])
def test_reduced_road_matches_the_full_road(road_class, speed):
    full, red = _pair(road_class=road_class, seed=2, **_window(speed))
    _check(full, red)
    info = red.info["reduced_road"]
    assert info["n_basis"] > 0 and info["n_basis"] < info["n_dof"] / 10
    assert info["static_error"] < 1e-8  # the static wheel-path response is exact (first Krylov block)
    assert info["build_s"] > 0 and info["memory_bytes"] > 0
    # The recorded pavement points (far from the bus in this window) follow the full road's, to 1 % of
    # the deflection under the wheels.
    scale = np.abs(full.road_deflection).max()
    for name, u in full.pavement.items():
        assert np.sqrt(np.mean((red.pavement[name] - u) ** 2)) < 0.01 * scale, name


def test_contact_loss_on_class_d():
    # The empty bus at 108 km/h on class D lifts its rear tyres off now and then.
    full, red = _pair(road_class="D", load="no-load", contact_loss=True, seed=1, **_window(108.0, 1.5))
    # A lifted tyre carries no force: below 1 µN (in flight the solved force is 0 up to round-off of
    # either sign, so "<= 0" alone would count noise).
    lifted_full = (full.contact_force < 1e-6).sum(axis=0)
    lifted_red = (red.contact_force < 1e-6).sum(axis=0)
    assert lifted_full.sum() > 20, lifted_full
    events = (np.diff((full.contact_force < 1e-6).astype(int), axis=0) != 0).sum(axis=0)
    assert np.all(np.abs(lifted_red - lifted_full) <= events), (lifted_full, lifted_red)
    _check(full, red)


def test_iterative_coupling():
    full, red = _pair(road_class="C", coupling="iterative", seed=4, **_window(54.0))
    _check(full, red)
    assert red.info["iterations"]["max"] >= 2


def test_entry_from_the_rigid_approach():
    long = hbr.roughness.iso8608("C", length=140.0, dx=0.05, seed=3)
    prof = replace(long, x=long.x - 20.0)
    kw = {"road_model": "full", "mesh": "coarse", "entry": "approach", "lead_in": 2.0, "distance": 24.0}
    full = simulate(Scenario(speed_kmh=72.0, **kw), profile=prof)
    red = simulate(Scenario(speed_kmh=72.0, **{**kw, "road_model": "reduced"}), profile=prof)
    assert np.abs(full.road_deflection).max() > 5e-5
    _check(full, red)


def test_a_very_stiff_pavement_reproduces_the_rigid_road():
    profile = hbr.roughness.iso8608("C", length=100.0, dx=0.05, seed=3)
    pav = Pavement.wang2020()
    # E and density both x 1e4: the same wave speeds and frequencies, 1e4 times less deflection.
    stiff = replace(pav, layers=tuple(replace(la, E=la.E * 1e4, rho=la.rho * 1e4) for la in pav.layers))
    short = {"lead_in": 3.0, "distance": 12.0}
    red = simulate(
        Scenario(road_model="reduced", mesh="coarse", reduced_tol=0.01, **short),
        profile=profile,
        pavement=stiff,
    )
    assert np.abs(red.road_deflection).max() < 1e-7
    k = int(round(0.5 / profile.dx))  # the FE run starts with its rear tyres at x = 0.5 m
    shifted = Profile(x=profile.x[k:], z=profile.z[:, k:], dx=profile.dx)
    rigid = simulate(Scenario(**short), profile=shifted)
    a, b = _aw(red), _aw(rigid)
    for key in a:
        assert a[key] == pytest.approx(b[key], rel=2e-3), key


def test_reduced_tol_is_validated_and_reported():
    with pytest.raises(ValueError, match="reduced_tol"):
        Scenario(road_model="reduced", reduced_tol=0.0)
    with pytest.raises(ValueError, match="reduced_tol"):
        Scenario.from_dict({"road": {"model": "reduced", "reduced_tol": "tight"}})
    sc = Scenario.from_dict({"road": {"model": "reduced", "reduced_tol": 0.01}})
    assert sc.reduced_tol == 0.01


def test_reduced_basis_is_m_orthonormal_and_its_ritz_values_bound_the_road_from_above():
    """With VᵀMV = I every Ritz value ω² of the basis is at least the FE road's lowest eigenvalue of
    (K, M) (Courant-Fischer); oracle: scipy's shift-invert Lanczos on the full matrices. A basis that
    lost M-orthogonality shows Ritz values below it (the default mesh gave ω² down to 0 before the
    build's eigen-solver was given scaled matrices, rust/src/reduced/basis.rs)."""
    import scipy.sparse.linalg as sla

    from hbr.road_models import fe_road, reduced_road

    sc = Scenario(road_model="reduced", mesh="coarse")
    red = reduced_road(sc, sc.bus().system())
    assert red.report["orthogonality_error"] < 1e-12
    model = fe_road(sc).model
    lowest = sla.eigsh(model.stiffness(), k=1, M=model.mass(), sigma=0.0, which="LM")[0][0]
    omega2 = np.sort(red.arrays["omega2"])
    assert omega2[0] >= lowest * (1 - 1e-9)
    # The lowest mode is in the wheel loads' Krylov space: its Ritz value is close above it.
    assert omega2[0] == pytest.approx(lowest, rel=0.05)


def test_the_core_reuses_a_converted_basis_only_for_the_same_read_only_arrays():
    """The core converts a basis once per set of read-only arrays (a campaign's passes share them); other
    arrays — a changed copy, or writeable arrays — are converted again: each pass runs on its own basis."""
    from hbr import _core
    from hbr.road_models import reduced_road

    sc = Scenario(road_model="reduced", mesh="coarse", speed_kmh=36.0)
    reduced_road(sc, sc.bus().system())  # built (or found) ...
    red = reduced_road(sc, sc.bus().system())  # ... and read from the cache
    vehicle = sc.bus().system().core_dict(x0=20.0, speed=sc.speed, y0=red.y_centre)
    args = ([vehicle], -1.0, 0.05, np.zeros((2, 4000)), 1e-3, 0.25, 0.5, 300)

    def deflection(data):
        out, _ = _core.simulate_pass(*args, road="reduced", road_data=data)
        return np.array(out[0]["road_deflection"])

    data = red.core_data()
    assert not data["psi"].flags.writeable  # from the cache: shared and read-only
    first, again = deflection(data), deflection(red.core_data())
    assert np.array_equal(first, again)
    softer = dict(data, omega2=data["omega2"] / 2.0)  # a different (writeable) array
    soft = deflection(softer)
    assert np.abs(soft).max() > 1.2 * np.abs(first).max()
    softer["omega2"] = softer["omega2"].copy()
    softer["omega2"].flags.writeable = False
    assert np.array_equal(deflection(softer), soft)
    assert np.array_equal(deflection(data), first)


def test_a_basis_with_a_non_finite_value_is_refused_before_the_pass():
    """The core checks a basis when it converts it (the road then trusts the conversion and does not scan
    the basis again for every pass): a NaN in Ψ is refused, a read-only copy of it too."""
    from hbr import _core
    from hbr.road_models import reduced_road

    sc = Scenario(road_model="reduced", mesh="coarse", speed_kmh=36.0)
    red = reduced_road(sc, sc.bus().system())
    vehicle = sc.bus().system().core_dict(x0=20.0, speed=sc.speed, y0=red.y_centre)
    args = ([vehicle], -1.0, 0.05, np.zeros((2, 4000)), 1e-3, 0.25, 0.5, 10)
    data = red.core_data()
    psi = data["psi"].copy()
    psi.flat[psi.size // 2] = np.nan
    for frozen in (False, True):
        psi.flags.writeable = not frozen
        with pytest.raises(ValueError, match="NaN or inf"):
            _core.simulate_pass(*args, road="reduced", road_data=dict(data, psi=psi))
    out, _ = _core.simulate_pass(*args, road="reduced", road_data=data)
    assert np.isfinite(out[0]["road_deflection"]).all()


def test_batch_metrics_on_the_reduced_road_equal_simulate_to_round_off():
    """Runs on one reduced road step in lockstep on copies of it (``_core.simulate_lockstep``, eight runs a
    block): every passenger metric equals ``simulate(...).metrics()`` to round-off (the road's dot
    products summed in another order), alone or in company, with loss of contact and iterative; a run
    that fails is the error ``simulate`` raises; runs that do not share their places are refused."""
    from hbr import _core
    from hbr.road_models import reduced_road
    from hbr.simulation import batch_metrics

    base = Scenario(road_model="reduced", mesh="coarse", distance=16.0, lead_in=1.0, speed_kmh=54.0)
    system = base.bus().system()
    road = reduced_road(base, system)
    scenarios = [base.with_overrides(seed=s, road_class="BCD"[s % 3]) for s in range(6)]
    scenarios += [
        base.with_overrides(seed=7, road_class="D", load="no-load", contact_loss=True),
        base.with_overrides(seed=8, coupling="iterative"),  # the default eps: stops early
        base.with_overrides(seed=9, dt=0.05),  # too coarse for the wheel hop: simulate refuses it
    ]
    systems = [s.bus().system() if s.load != base.load else system for s in scenarios]
    roads = [reduced_road(s, sy) for s, sy in zip(scenarios, systems, strict=True)]
    got = batch_metrics(scenarios, systems=systems, roads=roads)
    alone = batch_metrics(scenarios[2:3], systems=systems[2:3], roads=roads[2:3])
    compared = 0
    for k, (sc, sy, rd, g) in enumerate(zip(scenarios, systems, roads, got, strict=True)):
        try:
            want = simulate(sc, system=sy, road=rd).metrics()
        except ValueError as exc:
            assert k == 8  # only the run with the coarse dt
            assert type(g) is type(exc) and str(g) == str(exc)
            continue
        compared += 1
        if k == 2:
            assert alone[0] == g  # company changes no bit
        for who, row in want.items():
            for key, value in row.items():
                if isinstance(value, float):
                    assert g[who][key] == pytest.approx(value, rel=1e-9, abs=1e-12), (k, who, key)
                else:
                    assert g[who][key] == value, (k, who, key)
    assert compared == 8
    with pytest.raises(ValueError, match=r"runs\[1\].*same start"):
        vehicle = system.core_dict(x0=5.0, speed=base.speed, y0=road.y_centre)
        run = {"y0": road.y_centre, "speed": base.speed, "q0": vehicle["q0"], "v0": vehicle["v0"]}
        profile = (-1.0, 0.05, np.zeros((2, 4000)))
        runs = [dict(run, x0=5.0, n_steps=10, profile=0), dict(run, x0=6.0, n_steps=10, profile=0)]
        _core.simulate_lockstep(vehicle, [profile], runs, 1e-3, 0.25, 0.5, road.core_data())


def test_batch_metrics_runs_a_refused_lockstep_block_one_by_one(monkeypatch):
    """A block the core refuses as a whole (its road, the memory) is not lost: each of its runs goes
    through ``simulate`` and gets its own value (or error)."""
    from hbr import _core
    from hbr.road_models import reduced_road
    from hbr.simulation import batch_metrics

    base = Scenario(road_model="reduced", mesh="coarse", distance=16.0, lead_in=1.0, speed_kmh=54.0)
    system = base.bus().system()
    road = reduced_road(base, system)
    scenarios = [base.with_overrides(seed=s) for s in range(2)]

    def refuse(*args, **kwargs):
        raise MemoryError("the time histories of a batch of 2 runs would need 1 TB")

    monkeypatch.setattr(_core, "simulate_lockstep", refuse)
    got = batch_metrics(scenarios, systems=system, roads=[road, road])
    for sc, g in zip(scenarios, got, strict=True):
        assert g == simulate(sc, system=system, road=road).metrics()
