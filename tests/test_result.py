"""Result: comfort wiring (which signal each method reads), the flat metrics and the summary built from
them, saving and loading (round trip, atomic writes, tampered and truncated files refused), no NaN in a
summary."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import hbr
from hbr.scenario import Scenario
from hbr.simulation import simulate


@pytest.fixture(scope="module")
def paper_result():
    return simulate(Scenario())


def test_comfort_methods_use_their_signals(paper_result):
    res = paper_result
    reps = res.comfort()
    assert set(reps) == {"paper", "iso2631"}
    s = res.eval_start
    az_human = res.humans["front"]["z"][s:]
    paper = reps["paper"].to_dict()["passengers"]["front"]["methods"]["paper"]
    # The paper's method: un-weighted r.m.s. of the human body's vertical acceleration.
    assert paper["a_w"]["z"] == pytest.approx(np.sqrt(np.mean(az_human**2)), rel=1e-9)
    iso = reps["iso2631"].to_dict()["passengers"]["front"]["methods"]["iso2631"]
    assert iso["a_w"]["z"] == pytest.approx(
        hbr.comfort.weighted_rms(res.seats["front"]["z"][s:], res.fs, "Wk")
    )


def test_metrics_are_one_flat_finite_row_per_passenger(paper_result):
    res = paper_result
    rows = res.metrics()
    assert list(rows) == ["front", "middle", "rear"]
    keys = list(rows["front"])
    s = res.eval_start
    for name, row in rows.items():
        assert list(row) == keys  # the same keys, in the same order, for every passenger
        for key, value in row.items():
            assert type(value) in (float, int, bool, str), (key, value)
            if type(value) is float:
                assert np.isfinite(value), key
        assert (row["seat_x_m"], row["seat_y_m"]) == (
            res.seat_positions[name]["x"],
            res.seat_positions[name]["y"],
        )
        # Independent paths: the paper's un-weighted r.m.s. of the body's centre of mass, ISO's Wk (seat).
        assert row["a_w_paper_z_m_s2"] == pytest.approx(
            np.sqrt(np.mean(res.humans[name]["z"][s:] ** 2)), rel=1e-12
        )
        assert row["a_w_iso2631_z_m_s2"] == pytest.approx(
            hbr.comfort.weighted_rms(res.seats[name]["z"][s:], res.fs, "Wk"), rel=1e-12
        )
        assert row["reactions_paper"] == "; ".join(hbr.comfort.reactions(row["a_w_paper_m_s2"]))
        assert row["annoyance_iso2631"] == pytest.approx(hbr.comfort.annoyance_rate(row["a_w_iso2631_m_s2"]))
    # Another pass (other road, other speed) has the same key set.
    other = simulate(Scenario(road_class="C", speed_kmh=54.0, distance=30.0)).metrics()
    assert all(list(row) == keys for row in other.values())


def test_summary_is_built_from_metrics(paper_result):
    rows = paper_result.metrics()
    summary = paper_result.summary()
    for p in summary["passengers"]:
        row = rows[p["name"]]
        assert p["metrics"] == row
        assert p["a_w"] == {"paper": row["a_w_paper_m_s2"], "iso2631": row["a_w_iso2631_m_s2"]}
        assert p["vdv"] == row["vdv_iso2631_m_s1_75"]
        assert p["reactions"]["iso2631"] == hbr.comfort.reactions(row["a_w_iso2631_m_s2"])
    json.dumps(summary)  # plain data


def _assert_rows_agree(fast, exact):
    """The issue's tolerance: a_w, VDV, MTVV (every float) within 0.2 %, annoyance within 0.1 percentage
    point, reactions, zones and flags identical. Measured: ~1e-15 relative (the same filter)."""
    assert list(fast) == list(exact)
    for key, value in fast.items():
        if key == "exact_weighting":
            assert not value and exact[key]
        elif key.startswith("annoyance_"):
            assert abs(value - exact[key]) < 1e-3, key
        elif type(value) is float:
            assert value == pytest.approx(exact[key], rel=2e-3, abs=1e-300), key
            assert value == pytest.approx(exact[key], rel=1e-10, abs=1e-300), key  # what it does
        else:
            assert value == exact[key], key


@pytest.mark.parametrize("road_class", ["A", "B", "C", "D"])
def test_fast_metrics_equal_the_exact_reference(road_class):
    res = simulate(Scenario(road_class=road_class))
    fast, exact = res.metrics(), res.metrics(exact=True)
    for name in fast:
        _assert_rows_agree(fast[name], exact[name])
    # ... with the motion sickness lines too (Wf, a 65 s kernel on a 10 s record)
    fast, exact = res.metrics(motion_sickness=True), res.metrics(exact=True, motion_sickness=True)
    for name in fast:
        _assert_rows_agree(fast[name], exact[name])


def test_motion_sickness_is_skipped_on_short_records_and_says_why(paper_result):
    res = paper_result
    row = res.metrics()["front"]
    assert not row["motion_sickness_evaluated"] and row["msdv_z_m_s1_5"] == 0.0
    assert "shorter than the 60 s" in row["motion_sickness_note"]
    assert "skipped" in paper_result.summary()["passengers"][0]["motion_sickness"]["note"]
    asked = res.metrics(motion_sickness=True)["front"]
    assert asked["motion_sickness_evaluated"] and not asked["motion_sickness_reliable"]
    assert "unreliable" in asked["motion_sickness_note"]
    z = res.seats["front"]["z"][res.eval_start :]
    assert asked["msdv_z_measured_m_s1_5"] == pytest.approx(hbr.comfort.msdv(z, res.fs), rel=1e-12)
    assert list(asked) == list(row)
    never = res.metrics(motion_sickness=False)["front"]
    assert not never["motion_sickness_evaluated"] and "not asked" in never["motion_sickness_note"]


def test_a_pass_without_passengers_runs_and_says_why_it_has_no_comfort():
    res = simulate(Scenario(passengers=()))
    assert res.seats == {} and np.all(np.isfinite(res.contact_force))
    for ask in (res.metrics, res.summary, res.comfort):
        with pytest.raises(
            ValueError, match=r"no passengers .*give at least one PassengerSpec in passengers"
        ):
            ask()


def test_contact_lost_time_counts_lifted_tyres_despite_round_off():
    # Class D at 108 km/h, empty bus: the tyres leave the road. A lifted tyre's force is a difference of
    # static-load-sized terms and reads 1e-12..1e-11 N, not 0; every such sample counts, and no genuine
    # contact force lies between that round-off and 1 N on this pass.
    res = simulate(Scenario(road_class="D", speed_kmh=108.0, contact_loss=True, load="no-load"))
    f = res.contact_force
    lost = res.contact_lost_s()
    assert np.all(lost > np.count_nonzero(f <= 0.0, axis=0) * res.dt)  # exact zeros undercount
    assert lost == pytest.approx(np.count_nonzero(f < 1.0, axis=0) * res.dt, abs=1e-12)
    assert list(res.summary()["contact_lost_s"].values()) == pytest.approx(list(lost), abs=1e-12)


def test_save_and_load_roundtrip(tmp_path, paper_result):
    path = paper_result.save(tmp_path / "r.npz")
    back = hbr.Result.load(path)
    assert np.array_equal(back.q, paper_result.q)
    assert np.array_equal(back.humans["middle"]["z"], paper_result.humans["middle"]["z"])
    assert back.scenario == paper_result.scenario
    assert back.summary()["passengers"][0]["a_w"] == paper_result.summary()["passengers"][0]["a_w"]


@pytest.fixture(scope="module")
def short_saved(tmp_path_factory):
    path = tmp_path_factory.mktemp("saved") / "short.npz"
    return simulate(Scenario(distance=10.0, lead_in=1.0)).save(path)


def _tampered(src: Path, dst: Path, **changes) -> Path:
    with np.load(src) as data:
        arrays = {k: data[k] for k in data.files}
    for k, v in changes.items():
        if v is None:
            arrays.pop(k)
        else:
            arrays[k] = v
    np.savez_compressed(dst, **arrays)
    return dst


def test_tampered_results_are_refused_naming_the_file_and_the_problem(tmp_path, short_saved):
    with np.load(short_saved) as d:
        t, q, meta = d["t"], d["q"], json.loads(str(d["_meta"]))
    nan_t = t.copy()
    nan_t[5] = np.nan
    nan_a = q.copy()
    nan_a[3, 2] = np.inf
    bad_meta = dict(meta, dof_names=meta["dof_names"][:-1])
    cases = [
        ({"t": nan_t}, r"t contains NaN or inf"),
        ({"a": nan_a}, r"a contains 1 NaN or inf value\(s\)"),
        ({"q": q[:-1]}, r"q must be a float64 array of shape \(\d+, 13\), got shape \(\d+, 13\)"),
        ({"v": q.astype(np.float32)}, r"v must be a float64 array .* dtype float32"),
        ({"roughness": None}, r"members \['roughness'\] are missing"),
        ({"_meta": np.array(json.dumps(bad_meta))}, r"q must be a float64 array of shape \(\d+, 12\)"),
        ({"_meta": np.array("{not json")}, r"_meta is not valid JSON"),
        ({"seat/front/z": None}, r"seats\['front'\] must hold \['pitch', 'roll', 'z'\]"),
        ({"t": t[::-1].copy()}, r"t must be uniformly increasing"),
    ]
    for i, (changes, match) in enumerate(cases):
        p = _tampered(short_saved, tmp_path / f"bad{i}.npz", **changes)
        with pytest.raises(
            hbr.ResultFileError, match=rf"^'.*bad{i}.npz' is not a readable hbr result file: {match}"
        ):
            hbr.Result.load(p)
    assert issubclass(hbr.ResultFileError, ValueError) and issubclass(hbr.ResultFileError, hbr.HbrError)


def test_truncated_result_raises_result_file_error(tmp_path, short_saved):
    raw = short_saved.read_bytes()
    for cut in (10, len(raw) // 2, len(raw) - 30):
        p = tmp_path / f"cut{cut}.npz"
        p.write_bytes(raw[:cut])
        with pytest.raises(hbr.ResultFileError, match="is not a readable hbr result file"):
            hbr.Result.load(p)


def test_save_is_atomic_and_refuses_names_a_file_cannot_hold(tmp_path, short_saved):
    res = hbr.Result.load(short_saved)
    target = res.save(tmp_path / "r")  # .npz appended, the path returned is the file written
    assert target.name == "r.npz" and hbr.Result.load(target).t.size == res.t.size
    res.seats["a/b"] = res.seats.pop("front")
    with pytest.raises(ValueError, match=r"^passenger name must be .* without '/'"):
        res.save(target)
    assert hbr.Result.load(target).seats.keys() == {"front", "middle", "rear"}  # the old file is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.npz"]


def test_a_summary_never_holds_nan(short_saved):
    res = hbr.Result.load(short_saved)
    res.info["profile"]["dx"] = float("nan")  # as if a broken computation had put it there
    with pytest.raises(hbr.SimulationError, match=r"the summary has non-finite values at info.profile.dx"):
        res.summary()


def test_non_finite_paths_name_every_nan_and_inf_at_any_depth():
    from hbr.result import _non_finite_keys

    nested = {
        "a": 1.0,
        "b": {"c": [0.5, float("inf"), (2, np.float32("nan"))], "d": "text", "e": True},
        "f": np.float64(-np.inf),
        "g": [{"h": 3}],
    }
    assert _non_finite_keys(nested) == ["b.c[1]", "b.c[2][1]", "f"]
    assert _non_finite_keys({"a": [1.0, np.float32(2.0)], "b": {"c": (3, "x")}}) == []


def test_result_is_one_class_under_its_three_names():
    from hbr.result import Result
    from hbr.simulation import Result as from_simulation

    assert hbr.Result is Result is from_simulation


def test_repr_is_one_short_line_that_says_what_the_pass_was(paper_result):
    text = repr(paper_result)
    assert len(text) < 200 and "\n" not in text
    for part in ("rigid road", "class B", "36 km/h", "full-load", "'front'", "12001 samples", "1000 Hz"):
        assert part in text, part
    reports = paper_result.comfort()
    text = repr(reports["iso2631"])
    a_v = reports["iso2631"]["rear"].results["iso2631"].a_v
    assert len(text) < 300 and f"rear: iso2631 a_v {a_v:.3g} m/s²" in text
    assert reports["paper"]._repr_markdown_() == reports["paper"].to_markdown()  # Jupyter shows the tables
    assert repr(reports["paper"]["front"]).startswith("PassengerReport('front', ")


def test_dir_lists_the_names_loaded_on_first_use():
    names = dir(hbr)
    for name in ("simulate", "Scenario", "Result", "Bus", "Pavement", "roughness", "comfort", "pavement"):
        assert name in names and getattr(hbr, name) is not None
    assert "annotations" not in names and "_NAMES" not in names
