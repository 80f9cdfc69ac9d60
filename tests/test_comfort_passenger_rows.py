"""passenger_metrics / metric_rows: one flat row of finite scalars per passenger, from the report."""

from __future__ import annotations

import numpy as np
import pytest

import hbr.comfort as c

FS = 500.0


def _signals(seed, axes=("z", "roll", "pitch"), seconds=12.0):
    rng = np.random.default_rng(seed)
    n = int(seconds * FS)
    return {ax: 0.3 * rng.standard_normal(n) for ax in axes}


def test_row_matches_the_report_it_is_built_from():
    human, seat = _signals(1), _signals(2, axes=("x", "y", "z", "roll", "pitch", "yaw"))
    row = c.passenger_metrics(human, seat, FS, exposure_s=3600.0)
    iso = c.evaluate({"p": seat}, FS, methods="iso2631", exposure_s=3600.0)["p"]
    paper = c.evaluate({"p": human}, FS, methods="paper", exposure_s=3600.0)["p"].results["paper"]
    r = iso.results["iso2631"]
    assert row["a_w_iso2631_m_s2"] == r.a_v and row["a_w_paper_m_s2"] == paper.a_v
    for ax, unit in (("x", "m_s2"), ("y", "m_s2"), ("z", "m_s2"), ("roll", "rad_s2"), ("yaw", "rad_s2")):
        assert row[f"a_w_iso2631_{ax}_{unit}"] == r.axes[ax].a_w
        assert row[f"mtvv_iso2631_{ax}_{unit}"] == r.axes[ax].mtvv
    assert row["vdv_iso2631_pitch_rad_s1_75"] == r.axes["pitch"].vdv
    assert row["health_a8_m_s2"] == iso.health.a8 and row["health_axis_a_w"] == iso.health.axis_a_w
    assert row["exposure_s"] == 3600.0 and row["duration_s"] == pytest.approx(12.0)
    # The paper's method uses z, roll, pitch only, whatever else is given.
    assert not any(k.startswith(("a_w_paper_x", "a_w_paper_yaw")) for k in row)


def test_without_human_signals_the_paper_method_takes_the_seat():
    seat = _signals(3)
    row = c.passenger_metrics(None, seat, FS)
    assert row["a_w_paper_z_m_s2"] == pytest.approx(np.sqrt(np.mean(seat["z"] ** 2)), rel=1e-12)


def test_rows_of_several_passengers_equal_rows_one_at_a_time():
    seats = {"a": _signals(4), "b": _signals(5)}
    seats["b"]["roll"] = seats["a"]["roll"]  # shared signals are weighted once: the same values
    rows = c.metric_rows(None, seats, FS)
    for name, seat in seats.items():
        assert rows[name] == c.passenger_metrics(None, seat, FS)
        exact = c.passenger_metrics(None, seat, FS, exact=True)
        assert list(exact) == list(rows[name]) and exact["exact_weighting"]
        for key, value in rows[name].items():
            if type(value) is float:
                assert value == pytest.approx(exact[key], rel=1e-12, abs=1e-300), key
            elif key != "exact_weighting":
                assert value == exact[key], key


def test_bad_input():
    seat = _signals(6)
    with pytest.raises(ValueError, match="human must name the same passengers"):
        c.metric_rows({"x": seat}, {"y": seat}, FS)
    with pytest.raises(ValueError, match="threads must be an integer >= 1"):
        c.passenger_metrics(None, seat, FS, threads=0)
    with pytest.raises(ValueError, match="motion_sickness must be True, False or None"):
        c.passenger_metrics(None, seat, FS, motion_sickness="yes")
    with pytest.raises(ValueError, match=r"signals\['passenger'\] has unknown axis 'heave'"):
        c.passenger_metrics(None, {"heave": seat["z"]}, FS)


def test_rows_of_records_of_different_lengths_keep_their_own_duration_and_sickness_choice():
    rows = c.metric_rows(None, {"short": _signals(7, seconds=20.0), "long": _signals(8, seconds=61.0)}, FS)
    assert rows["short"]["duration_s"] == pytest.approx(20.0) and rows["long"]["duration_s"] == pytest.approx(
        61.0
    )
    assert not rows["short"]["motion_sickness_evaluated"] and "20 s" in rows["short"]["motion_sickness_note"]
    assert rows["long"]["motion_sickness_evaluated"] and rows["long"]["motion_sickness_reliable"]
    assert rows["long"]["msdv_z_m_s1_5"] > 0.0 and list(rows["short"]) == list(rows["long"])
    assert rows["short"]["exposure_s"] == rows["long"]["exposure_s"] == pytest.approx(61.0)


def test_rows_of_many_records_equal_rows_record_by_record():
    from hbr.comfort.jobs import STACK_SAMPLES

    # 40 records of three passengers, 20 s at 500 Hz: 120 z rows of 10^4 samples, more than one stack,
    # each row longer than numpy's 8192-sample buffers (sums whose order could depend on the stack).
    assert 120 * 10_000 > STACK_SAMPLES

    def passengers(seed):
        return {k: _signals(seed + j, seconds=20.0) for j, k in enumerate("abc")}

    records = [(passengers(3 * r), passengers(1000 + 3 * r)) for r in range(40)]
    records[5] = (None, records[5][1])
    many = c.metric_rows_many(records, FS)
    assert many == [c.metric_rows(human, seat, FS) for human, seat in records]
    assert c.metric_rows_many(records[:3], FS, exact=True) == [
        c.metric_rows(human, seat, FS, exact=True) for human, seat in records[:3]
    ]
    with pytest.raises(ValueError, match=r"human must name the same passengers .*\(set 1\)"):
        c.metric_rows_many([records[0], ({"x": records[1][1]["a"]}, records[1][1])], FS)


def test_a_record_with_two_faults_is_refused_for_the_seat_first():
    # The seats (ISO 2631-1) are checked before the bodies (the paper's method), as two evaluations
    # one after the other would: the seat's missing axis, its Annex D option and the weightings' sample
    # rate are reported before a bad body signal.
    human = _signals(5)
    human["z"] = human["z"].copy()
    human["z"][3] = np.nan
    seat = _signals(6, axes=("z", "pitch"))
    lacks = "method 'iso2631' needs axes z, roll, pitch; passenger 'p' lacks roll"
    with pytest.raises(ValueError, match=lacks):
        c.metric_rows({"p": human}, {"p": seat}, FS)
    with pytest.raises(ValueError, match="motion_sickness must be True, False or None"):
        c.metric_rows({"p": human}, {"p": _signals(6)}, FS, motion_sickness="yes")
    slow = {ax: x[::4] for ax, x in _signals(7, seconds=48.0).items()}  # 125 Hz
    with pytest.raises(ValueError, match="too low for weighting"):
        c.metric_rows({"p": {**slow, "z": np.full_like(slow["z"], np.nan)}}, {"p": slow}, FS / 4)
    # Each fault alone is the one reported.
    with pytest.raises(ValueError, match=r"signals\['p'\]\['z'\]"):
        c.metric_rows({"p": human}, {"p": _signals(6)}, FS)
