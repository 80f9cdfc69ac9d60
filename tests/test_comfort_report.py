"""Annex C reactions, factor sets, the two named methods, health / motion sickness lines and evaluate()."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import hbr.comfort as c

FS = 1000.0
PAPER_TABLES = Path("/work/shared/reference/paper_tables.json")


def test_reactions_follow_annex_c_with_overlaps():
    assert c.reactions(0.1) == ["not uncomfortable"]
    assert c.reactions(0.315) == ["a little uncomfortable"]
    assert c.reactions(0.55) == ["a little uncomfortable", "fairly uncomfortable"]
    assert c.reactions(0.9862) == ["fairly uncomfortable", "uncomfortable"]
    assert c.reactions(1.3) == ["uncomfortable", "very uncomfortable"]
    assert c.reactions(2.0) == ["very uncomfortable"]
    assert c.reactions(2.2) == ["very uncomfortable", "extremely uncomfortable"]
    assert c.reactions(3.4663) == ["extremely uncomfortable"]
    assert c.reactions([0.1, 0.7]) == [["not uncomfortable"], ["fairly uncomfortable"]]
    # Every value gets at least one label, never more than two.
    for v in np.linspace(0, 4, 4001):
        assert 1 <= len(c.reactions(v)) <= 2


def test_paper_labels_that_contradict_annex_c_differ():
    # Paper Table 6 (11.57 t) and Table 7 (72, 90, 108 km/h): labels outside Annex C's ranges.
    paper = {0.6998: "uncomfortable", 0.6142: "uncomfortable", 0.8015: "extremely uncomfortable",
             0.9782: "extremely uncomfortable"}  # fmt: skip
    assert c.reactions(0.6998) == ["fairly uncomfortable"]
    assert c.reactions(0.8015) == ["fairly uncomfortable", "uncomfortable"]
    for a_w, label in paper.items():
        assert label not in c.reactions(a_w)


def test_paper_tables_labels_against_annex_c():
    if not PAPER_TABLES.exists():
        pytest.skip("paper_tables.json not available outside the project workspace")
    t = json.loads(PAPER_TABLES.read_text())
    rows = [r for k in ("table4_road_class", "table5_interlayer_friction", "table6_bus_mass", "table7_speed",
                        "table8_seat_row") for r in t[k]]  # fmt: skip
    contradicting = {
        r["a_w"] for r in rows if r["reaction"].replace("slightly", "a little") not in c.reactions(r["a_w"])
    }
    assert contradicting == {0.6998, 0.6142, 0.8015, 0.9782}


def test_factor_sets_are_separate():
    comfort, health, paper = (c.FACTOR_SETS[k] for k in ("comfort_seated", "health_seated", "paper"))
    assert 1.4 not in comfort.values() and 1.4 not in paper.values()
    assert health == {"x": 1.4, "y": 1.4, "z": 1.0}
    assert (comfort["roll"], comfort["pitch"]) == (0.63, 0.40)
    assert (paper["roll"], paper["pitch"]) == (0.40, 0.63)
    assert c.total_value({"z": 0.3, "roll": 0.5, "pitch": 0.2}, "paper") == pytest.approx(
        np.sqrt(0.3**2 + (0.4 * 0.5) ** 2 + (0.63 * 0.2) ** 2)
    )
    with pytest.raises(ValueError, match=r"'roll' .* 'health_seated' set .*translations only"):
        c.total_value({"roll": 1.0}, "health_seated")
    assert c.total_value({"x": 0.1, "y": 0.1, "z": 0.3}, "health_seated") == pytest.approx(
        np.sqrt(2 * 0.14**2 + 0.3**2)
    )
    with pytest.raises(ValueError, match="factors must be one of"):
        c.total_value({"z": 1.0}, "comfort")


def _ramped_sine(amp, f, t):
    ramp = np.where(t < 5.0, 0.5 - 0.5 * np.cos(np.pi * t / 5.0), 1.0)  # smooth start: no filter transient
    return amp * ramp * np.sin(2 * np.pi * f * t)


@pytest.fixture(scope="module")
def signals():
    t = np.arange(int(60 * FS)) / FS
    return {
        "front": {
            "z": _ramped_sine(0.6, 4.0, t),
            "roll": _ramped_sine(0.5, 1.5, t),
            "pitch": _ramped_sine(0.8, 0.8, t),
            "x": _ramped_sine(0.2, 2.0, t),
        },
        "rear": {"z": _ramped_sine(1.2, 6.3, t), "roll": _ramped_sine(0.2, 1.0, t), "pitch": 0 * t},
    }


def test_evaluate_both_methods(signals):
    rep = c.evaluate(signals, FS, exposure_s=8 * 3600.0)
    rms = {p: {ax: float(np.sqrt(np.mean(x**2))) for ax, x in s.items()} for p, s in signals.items()}
    freq = {"z": 4.0, "roll": 1.5, "pitch": 0.8, "x": 2.0}
    front = rep["front"]
    paper, iso = front.results["paper"], front.results["iso2631"]
    assert paper.method == "paper" and iso.method == "iso2631"
    # Paper: un-weighted r.m.s., k = 1, 0.40, 0.63; x is not part of the method.
    r = rms["front"]
    assert paper.a_v == pytest.approx(
        np.sqrt(r["z"] ** 2 + (0.4 * r["roll"]) ** 2 + (0.63 * r["pitch"]) ** 2)
    )
    assert paper.ignored_axes == ["x"] and set(paper.axes) == {"z", "roll", "pitch"}
    # ISO: Wk, We, We, Wd; k = 1, 0.63, 0.40, 1.
    wname = {"z": "Wk", "roll": "We", "pitch": "We", "x": "Wd"}
    for ax, m in iso.axes.items():
        assert m.weighting == wname[ax]
        # 5e-3: the 5 s switch-on spreads each line over ~±0.2 Hz, where W varies (0.3 % at 0.8 Hz, We).
        assert m.a_w == pytest.approx(c.weighting(wname[ax], freq[ax]) * r[ax], rel=5e-3)
    expected = np.sqrt(sum((iso.factors[ax] * m.a_w) ** 2 for ax, m in iso.axes.items()))
    assert iso.a_v == pytest.approx(expected) and iso.factors == {
        "x": 1.0,
        "z": 1.0,
        "roll": 0.63,
        "pitch": 0.40,
    }
    for res in (paper, iso):
        assert res.reactions == c.reactions(res.a_v)
        assert res.annoyance_rate == pytest.approx(c.annoyance_rate(res.a_v))
        assert not res.crest_flag
    # Health: governing axis max(1.4·a_wx, a_wz); 8 h exposure: A(8) is that value.
    h = front.health
    ka = {"x": 1.4 * iso.axes["x"].a_w, "z": iso.axes["z"].a_w}
    assert h.axis_a_w == max(ka, key=ka.get) and h.a8 == pytest.approx(max(ka.values()))
    kv = max(1.4 * iso.axes["x"].vdv, iso.axes["z"].vdv)
    assert h.vdv_exposure == pytest.approx(kv * (8 * 3600 / 60.0) ** 0.25)
    # Motion sickness: MSDV from Wf over the exposure; 60 s signal is long enough to be reliable.
    ms = front.motion_sickness
    assert ms.msdv_measured == pytest.approx(c.msdv(signals["front"]["z"], FS), rel=1e-12)
    assert ms.msdv_exposure == pytest.approx(ms.msdv_measured * np.sqrt(8 * 3600 / 60.0))
    assert ms.vomiting_percent == pytest.approx(ms.msdv_exposure / 3)


def test_report_serialisation(signals):
    rep = c.evaluate(signals, FS, methods=("iso2631", "paper"))
    d = rep.to_dict()
    text = json.dumps(d)  # plain floats, lists, strings only
    back = json.loads(text)
    assert back["passengers"]["rear"]["methods"]["paper"]["method"] == "paper"
    assert back["passengers"]["front"]["methods"]["iso2631"]["axes"]["z"]["weighting"] == "Wk"
    assert back["exposure_s"] == pytest.approx(60.0)

    def plain(o):
        if isinstance(o, dict):
            return all(isinstance(k, str) and plain(v) for k, v in o.items())
        if isinstance(o, list):
            return all(plain(v) for v in o)
        return o is None or type(o) in (float, int, str, bool)

    assert plain(d)
    md = rep.to_markdown()
    assert "| front | paper |" in md and "| rear | iso2631 |" in md and "Annex B" in md
    assert md.count("\n| front | iso2631 | ") == 1 + 4  # summary row + 4 axis rows


def test_crest_factor_flag_in_report():
    rng = np.random.default_rng(11)
    n = int(20 * FS)
    z = 0.05 * rng.standard_normal(n)
    z[[4000, 12000]] += 10.0
    rep = c.evaluate({"p": {"z": z, "roll": 0 * z + 1e-3, "pitch": 0 * z + 1e-3}}, FS, methods="paper")
    res = rep["p"].results["paper"]
    assert res.crest_flag and res.max_crest_factor > 9
    assert "use VDV/MTVV" in rep.to_markdown()


def test_health_zones():
    assert c.health_assessment({"z": 0.5}, {"z": 9.0}, 8 * 3600, 8 * 3600).a8_zone == "within caution zone"
    assert c.health_assessment({"z": 0.3}, {"z": 5.0}, 3600, 8 * 3600).a8_zone == "below caution zone"
    h = c.health_assessment({"x": 0.7, "z": 0.9}, {"x": 14.0, "z": 12.0}, 8 * 3600, 8 * 3600)
    assert h.axis_a_w == "x" and h.a8 == pytest.approx(0.98) and h.a8_zone == "above caution zone"
    assert h.axis_vdv == "x" and h.vdv_exposure == pytest.approx(19.6) and h.vdv_zone == "above caution zone"
    assert c.a8(1.0, 2 * 3600) == pytest.approx(0.5)


def test_evaluate_bad_input(signals):
    z = signals["front"]
    with pytest.raises(ValueError, match="method must be one of 'paper', 'iso2631'"):
        c.evaluate({"p": z}, FS, methods=("paper", "bs6841"))
    with pytest.raises(ValueError, match="unknown axis 'heave'; allowed: x, y, z, roll, pitch, yaw"):
        c.evaluate({"p": {"heave": z["z"]}}, FS)
    with pytest.raises(ValueError, match="needs axes z, roll, pitch; passenger 'p' lacks roll, pitch"):
        c.evaluate({"p": {"z": z["z"]}}, FS)
    with pytest.raises(ValueError, match="same number of samples"):
        c.evaluate({"p": {"z": z["z"], "roll": z["roll"][:-1], "pitch": z["pitch"]}}, FS)
    with pytest.raises(ValueError, match="at least 1 s is needed"):
        c.evaluate({"p": {k: v[:500] for k, v in z.items()}}, FS)
    with pytest.raises(ValueError, match=r"must map axis names"):
        c.evaluate({"z": z["z"]}, FS)
    with pytest.raises(ValueError, match="non-empty mapping"):
        c.evaluate({}, FS)
    bad = dict(z, z=np.where(np.arange(z["z"].size) == 10, np.nan, z["z"]))
    with pytest.raises(ValueError, match=r"signals\['p'\]\['z'\] contains 1 non-finite"):
        c.evaluate({"p": bad}, FS)
    with pytest.raises(ValueError, match=r"fs must be a sample rate in \(0, 1e6\] Hz"):
        c.evaluate({"p": z}, 0)
    with pytest.raises(ValueError, match="too low for weighting"):
        c.evaluate({"p": z}, 100.0)
    with pytest.raises(ValueError, match="exposure_s must be"):
        c.evaluate({"p": z}, FS, exposure_s=-1.0)
    with pytest.raises(ValueError, match="delta must be"):
        c.evaluate({"p": z}, FS, delta=-0.3)
    with pytest.raises(ValueError, match=">= 0 m/s²"):
        c.reactions(-0.2)


def _assert_same_report(fast, exact, path="report"):
    """Recursively: floats within 1e-10 relative (the issue asks 0.2 % for a_w, VDV, MTVV and 0.1
    percentage point for the annoyance rate), everything else identical."""
    if isinstance(fast, dict):
        assert list(fast) == list(exact), path
        for k in fast:
            _assert_same_report(fast[k], exact[k], f"{path}.{k}")
    elif isinstance(fast, list):
        assert len(fast) == len(exact), path
        for i, (a, b) in enumerate(zip(fast, exact, strict=True)):
            _assert_same_report(a, b, f"{path}[{i}]")
    elif type(fast) is float:
        assert fast == pytest.approx(exact, rel=1e-10, abs=1e-300), path
    else:
        assert fast == exact, path


def _test_signals(fs):
    """The suite's test signals: ramped sines (as in the fixture), a multi-sine switched on over 3 s (the
    transient test), noise with two shocks (crest factor > 9), one-third octave sines 0.5-80 Hz."""
    t = np.arange(int(20 * fs)) / fs
    rng = np.random.default_rng(5)
    freqs_hz, phases = rng.uniform(0.3, 15.0, 12), rng.uniform(0, 2 * np.pi, 12)
    env = np.where(t < 3.0, 0.5 - 0.5 * np.cos(np.pi * t / 3.0), 1.0)
    multi = env * np.sin(2 * np.pi * freqs_hz[:, None] * t + phases[:, None]).sum(axis=0)
    shocks = 0.05 * rng.standard_normal(t.size)
    shocks[[int(4 * fs), int(12 * fs)]] += 10.0
    thirds = [0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 31.5, 63.0, 80.0]
    sines = {f: np.sin(2 * np.pi * f * t) for f in thirds}
    return {
        "ramped": {"z": _ramped_sine(0.6, 4.0, t), "roll": _ramped_sine(0.5, 1.5, t),
                   "x": _ramped_sine(0.2, 2, t), "pitch": _ramped_sine(0.8, 0.8, t), "y": 0.1 * multi,
                   "yaw": _ramped_sine(0.1, 3, t)},
        "multi": {"z": multi, "roll": 0.1 * multi, "pitch": 0.2 * multi},
        "shocks": {"z": shocks, "roll": shocks[::-1].copy(), "pitch": 0.3 * shocks},
        **{f"sine {f} Hz": {"z": sines[f], "roll": sines[f], "pitch": sines[thirds[-1 - i]]}
           for i, f in enumerate(thirds)},
    }  # fmt: skip


@pytest.mark.parametrize("fs", [250.0, 1000.0])
@pytest.mark.parametrize("running", ["linear", "exponential"])
def test_fast_report_equals_the_exact_reference(fs, running):
    sig = _test_signals(fs)
    kw = dict(exposure_s=3600.0, running=running, motion_sickness=True)
    fast = c.evaluate(sig, fs, **kw).to_dict()
    exact = c.evaluate(sig, fs, exact=True, **kw).to_dict()
    _assert_same_report(fast, exact)
    assert fast["passengers"]["shocks"]["methods"]["iso2631"]["crest_flag"]


def test_fast_report_on_the_60_s_fixture_equals_the_exact_one(signals):
    fast = c.evaluate(signals, FS).to_dict()
    _assert_same_report(fast, c.evaluate(signals, FS, exact=True).to_dict())
    # Results never depend on the worker count.
    _assert_same_report(fast, c.evaluate(signals, FS, threads=2).to_dict())
    _assert_same_report(fast, c.evaluate(signals, FS, exact=True, threads=2).to_dict())
    assert fast["passengers"]["front"]["motion_sickness"]["reliable"]  # 60 s: computed by default


def test_motion_sickness_default_follows_the_record_length(signals):
    short = {p: {ax: x[: int(30 * FS)] for ax, x in s.items()} for p, s in signals.items()}
    rep = c.evaluate(short, FS)
    assert rep["front"].motion_sickness is None and "shorter than the 60 s" in rep.motion_sickness_note
    assert "Annex D lines skipped" in rep.to_markdown()
    asked = c.evaluate(short, FS, motion_sickness=True)
    assert not asked["front"].motion_sickness.reliable and "unreliable" in asked.motion_sickness_note
    assert c.evaluate(signals, FS)["front"].motion_sickness.reliable
    assert c.evaluate(signals, FS, motion_sickness=False)["front"].motion_sickness is None


def test_no_thread_is_started_unless_asked(signals, monkeypatch):
    import concurrent.futures

    import scipy.fft

    import hbr.comfort.frequency_weighting as fw
    import hbr.comfort.jobs as jobs

    def refuse(*args, **kwargs):
        raise AssertionError("a thread pool was started")

    workers_seen = []
    real_rfft, real_irfft = scipy.fft.rfft, scipy.fft.irfft

    def rfft(*args, workers=None, **kwargs):
        workers_seen.append(workers)  # None: scipy.fft's default, get_workers()
        return real_rfft(*args, workers=workers, **kwargs)

    def irfft(*args, workers=None, **kwargs):
        workers_seen.append(workers)
        return real_irfft(*args, workers=workers, **kwargs)

    for module in (fw, jobs):
        monkeypatch.setattr(module, "ThreadPoolExecutor", refuse)
    monkeypatch.setattr(concurrent.futures, "ThreadPoolExecutor", refuse)
    monkeypatch.setattr(fw.sfft, "rfft", rfft)
    monkeypatch.setattr(fw.sfft, "irfft", irfft)
    short = {p: {ax: x[: int(20 * FS)] for ax, x in s.items()} for p, s in signals.items()}
    c.evaluate(short, FS, motion_sickness=True)  # the fast path, one FFT per signal
    c.evaluate(signals, FS, exact=True)  # the reference, overlap-save
    assert workers_seen and set(workers_seen) <= {1, None} and scipy.fft.get_workers() == 1


def test_health_values_must_be_finite_and_named():
    with pytest.raises(ValueError, match=r"^a_w must be a non-negative finite number in m/s², got nan"):
        c.a8(float("nan"), 3600.0)
    with pytest.raises(ValueError, match=r"^exposure_s must be a daily exposure in \(0, 86400\] s"):
        c.a8(0.5, "1h")
    with pytest.raises(ValueError, match=r"^a_w\['z'\] must be a non-negative finite number"):
        c.health_assessment({"z": float("nan")}, {"z": 1.0}, 10.0, 3600.0)
    with pytest.raises(ValueError, match=r"^vdv\['z'\] must be a non-negative finite number"):
        c.health_assessment({"z": 0.5}, {"z": float("inf")}, 10.0, 3600.0)
    with pytest.raises(ValueError, match=r"^duration_s must be a positive finite number in s, got 0"):
        c.health_assessment({"z": 0.5}, {"z": 1.0}, 0, 3600.0)
    # a valid assessment: A(8) = k·a_w·√(T/8 h) with k_z = 1
    h = c.health_assessment({"z": 0.5}, {"z": 1.0}, 10.0, 2 * 3600.0)
    assert h.a8 == pytest.approx(0.5 * 0.5)


def test_evaluate_many_equals_evaluate_set_by_set(signals):
    rng = np.random.default_rng(11)
    n = int(12 * FS)
    short = {f"p{k}": {ax: 0.4 * rng.standard_normal(n) for ax in ("z", "roll", "pitch")} for k in range(3)}
    shared = {
        "q": {
            "z": signals["front"]["z"],
            "roll": signals["front"]["roll"],
            "pitch": 0.5 * signals["front"]["pitch"],
        }
    }
    # Sets of different lengths (each its own default exposure and Annex D choice), one sharing arrays
    # with another set (weighted once), twelve 12 s passengers in one stack of rows.
    sets = [
        signals,
        short,
        shared,
        {k: {ax: x[::-1].copy() for ax, x in s.items()} for k, s in short.items()},
    ]
    for kw in ({}, {"exposure_s": 3600.0, "motion_sickness": True}, {"exact": True}, {"methods": "iso2631"}):
        many = c.evaluate_many(sets, FS, **kw)
        assert [r.to_dict() for r in many] == [c.evaluate(s, FS, **kw).to_dict() for s in sets], kw
    assert [r.exposure_s for r in c.evaluate_many(sets, FS)] == [60.0, 12.0, 60.0, 12.0]
    assert c.evaluate_many([], FS) == []
    with pytest.raises(ValueError, match=r"non-empty mapping .*\(set 1\)"):
        c.evaluate_many([signals, {}], FS)
    with pytest.raises(ValueError, match=r"passenger 'p' lacks roll, pitch \(set 1\)"):
        c.evaluate_many([signals, {"p": {"z": signals["front"]["z"]}}], FS)
    bad = {"p": dict(signals["front"], z=np.where(np.arange(signals["front"]["z"].size) == 3, np.inf, 0.0))}
    with pytest.raises(ValueError, match=r"signals\['p'\]\['z'\] contains 1 non-finite.*\(set 2\)"):
        c.evaluate_many([signals, short, bad], FS)
