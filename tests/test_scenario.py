"""Scenario: every field checked at construction with the shared vocabulary; scenario files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hbr.scenario import PassengerSpec, Scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def test_numpy_scalars_and_seed_sequences_are_valid():
    sc = Scenario(seed=np.int64(2), speed_kmh=np.float32(36.0), lane=np.int8(3), dt=np.float64(1e-3))
    assert sc.lane == 3
    ss = Scenario(seed=np.random.SeedSequence(7, spawn_key=(1, 2)))
    d = ss.to_dict()
    assert d["seed"] == {"entropy": 7, "spawn_key": [1, 2]}
    json.dumps(d)  # JSON-safe
    back = Scenario.from_dict(d).seed
    assert back.entropy == 7 and back.spawn_key == (1, 2)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"speed_kmh": "36"}, r"^speed_kmh must be a positive finite number in km/h, got '36' \(str\)"),
        ({"speed_kmh": True}, r"^speed_kmh must be a positive finite number in km/h, got True"),
        ({"dt": None}, r"^dt must be a positive finite number in s, got None"),
        ({"dt": float("nan")}, r"^dt must be .*got nan"),
        ({"distance": 3 + 0j}, r"^distance must be .*got \(3\+0j\)"),
        ({"lead_in": float("inf")}, r"^lead_in must be a non-negative finite number in m, got inf"),
        ({"seed": 1.0}, r"^seed must be a non-negative integer or a numpy SeedSequence, got 1.0"),
        ({"seed": -3}, r"^seed must be a non-negative integer"),
        ({"friction": 1.5}, r"^friction must be an interlayer friction coefficient in \[0, 1\] or None"),
        ({"friction": "0.5"}, r"^friction must be an interlayer friction coefficient"),
        ({"lane": 3.0}, r"^lane must be an integer in 1..6, got 3.0"),
        ({"contact_loss": 1}, r"^contact_loss must be true or false, got 1"),
        ({"max_iter": 0}, r"^max_iter must be an integer >= 1, got 0"),
        ({"beta": 100.0}, r"^beta must be a Newmark beta in \[0, 0.5\]"),
        ({"gamma": 0.3}, r"^gamma must be a Newmark gamma in \[0.5, 1\]"),
        ({"load": 15.89}, r"^load must be .*sprung mass in kg >= 11570 .*got 15.89"),
        ({"load": "heavy"}, r"^load must be a load-case name"),
        ({"pavement_points": [[1.0, 2.0, 3.0]]}, r"^pavement_points must have shape \(n, 2\)"),
        ({"pavement_points": [[1.0, float("nan")]]}, r"^pavement_points contains 1 non-finite"),
        ({"passengers": [{"name": "front", "x": 1.0}]}, r"^passengers must be a tuple of PassengerSpec"),
        ({"profile_file": ""}, r"^profile_file must be a path"),
        ({"profile_dx": 0.5}, r"^profile_dx = 0.5 m is too coarse .* need profile_dx < 0.1767 m"),
    ],
)
def test_bad_fields_name_the_field_the_value_and_what_is_allowed(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Scenario(**kwargs)


def test_passenger_names_must_fit_a_saved_result():
    with pytest.raises(ValueError, match=r"^passenger name must be .* without '/' .*got 'a/b'"):
        PassengerSpec("a/b", 1.0)
    with pytest.raises(ValueError, match=r"^passenger x must be a finite number in m, got nan"):
        PassengerSpec("a", float("nan"))


def test_load_is_a_case_name_or_kilograms():
    assert Scenario(load=15890).bus().sprung_mass == 15890.0
    assert Scenario(load=np.int64(15890)).bus().sprung_mass == 15890.0


def test_with_overrides_honours_none_and_refuses_unknown_fields():
    sc = Scenario(friction=0.5, distance=30.0)
    assert sc.with_overrides(friction=None).friction is None  # full bond, not "ignored"
    assert sc.with_overrides(distance=None).distance is None
    with pytest.raises(ValueError, match=r"^unknown scenario field\(s\) \['speed'\]"):
        sc.with_overrides(speed=10.0)
    with pytest.raises(ValueError, match="^friction must be"):
        sc.with_overrides(friction=2.0)


def test_toml_load_in_kg(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text("[vehicle]\nload = 15890\n")
    assert Scenario.from_toml(f).load == 15890
    f.write_text("[vehicle]\nload = 15.89\n")
    with pytest.raises(ValueError, match="^load must be .*kg"):
        Scenario.from_toml(f)


def test_repr_names_only_what_differs_from_the_paper_case():
    assert repr(Scenario()) == "Scenario()"
    sc = Scenario(
        road_class="C", speed_kmh=54.0, friction=None, seed=np.random.SeedSequence(3, spawn_key=(1,))
    )
    assert repr(sc) == (
        "Scenario(road_class='C', seed=SeedSequence(3, spawn_key=(1,)), speed_kmh=54.0, friction=None)"
    )
    two = Scenario(passengers=(PassengerSpec("a", 1.0), PassengerSpec("b", -1.0)))
    assert repr(two) == "Scenario(passengers=['a', 'b'])"


def test_example_scenario_file_parses():
    sc = Scenario.from_toml(EXAMPLES / "paper_case.toml")
    assert sc == Scenario()


def test_scenario_from_toml_overrides(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text(
        '[road]\nclass = "C"\nseed = 7\n[vehicle]\nload = "no-load"\nspeed_kmh = 54\ntyre_contact = "point"\n'
        '[[passengers]]\nrow = "rear"\n[[passengers]]\nname = "me"\nx = 1.0\ny = 0.45\n'
    )
    sc = Scenario.from_toml(f)
    assert (sc.road_class, sc.seed, sc.load, sc.speed_kmh) == ("C", 7, "no-load", 54)
    assert sc.bus().contact_pressure == 0.0 and Scenario().bus().contact_pressure > 0
    assert [p.name for p in sc.passengers] == ["rear", "me"]
    f.write_text('[road]\nclas = "C"\n')
    with pytest.raises(ValueError, match="unknown key 'clas' in \\[road\\]"):
        Scenario.from_toml(f)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"speed_kmh": 0.0}, "speed_kmh"),
        ({"speed_kmh": -10.0}, "speed_kmh"),
        ({"road_class": "Z"}, "road_class"),
        ({"road_model": "elastic"}, "road_model"),
        ({"reduced_tol": -1.0}, "reduced_tol"),
        ({"dt": 0.0}, "dt"),
        ({"coupling": "loose"}, "coupling"),
        ({"distance": -1.0}, "distance"),
        ({"tyre_contact": "area"}, "tyre_contact"),
    ],
)
def test_bad_choices_and_numbers_name_the_field(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Scenario(**kwargs)


def test_to_dict_is_dataclasses_asdict_with_the_seed_made_plain():
    # to_dict builds the dict itself (asdict's deep copy of every leaf was a visible part of a campaign
    # run's cost); the oracle is asdict, with the passengers as a list and a SeedSequence as plain data.
    from dataclasses import asdict

    def reference(sc):
        d = asdict(sc)
        d["passengers"] = [asdict(p) for p in sc.passengers]
        if isinstance(sc.seed, np.random.SeedSequence):
            d["seed"] = {"entropy": sc.seed.entropy, "spawn_key": list(sc.seed.spawn_key)}
        return d

    cases = [
        Scenario(),
        Scenario(
            seed=np.random.SeedSequence(7, spawn_key=(1, 2)), speed_kmh=np.float32(40.0), lane=np.int8(2)
        ),
        Scenario(road_model="full", pavement_points=[[1.0, 0.5], [2, 3]], load=12500.0, friction=None),
        Scenario(passengers=[PassengerSpec("a", 1.0)], distance=30.0, profile_file=None),
    ]
    for sc in cases:
        got, want = sc.to_dict(), reference(sc)
        assert got == want
        assert list(got) == list(want)  # field order
        assert all(type(got[k]) is type(want[k]) for k in want)
        assert got["passengers"] is not want["passengers"] and got["passengers"][0] == want["passengers"][0]
    sc = cases[2]
    d = sc.to_dict()
    assert d["pavement_points"] == ((1.0, 0.5), (2.0, 3.0)) and d["pavement_points"] is not sc.pavement_points
    d["passengers"][0]["x"] = 99.0  # the dict is the caller's: the scenario does not change
    assert sc.passengers[0].x != 99.0
