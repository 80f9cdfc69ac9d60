"""Comfort evaluation speed: the report of a pass (the paper's default case) against the pass itself,
and one hour of a 6-axis seat signal at 1 kHz."""

from __future__ import annotations

import numpy as np

import hbr
import hbr.comfort as c
from _common import median_time, timings

FS = 1000.0
AXES = ("x", "y", "z", "roll", "pitch", "yaw")


def _signals(duration_s: float) -> dict[str, dict[str, np.ndarray]]:
    rng = np.random.default_rng(np.random.SeedSequence(2020))
    n = int(duration_s * FS)
    return {"seat": {ax: 0.3 * rng.standard_normal(n) for ax in AXES}}


def comfort_pass_3pax(quick: bool) -> dict[str, object]:
    result = hbr.simulate(hbr.Scenario())
    repeats = 20 if quick else 100
    fast = timings(result.summary, repeats)
    rows = timings(result.metrics, repeats)
    exact = timings(lambda: result.summary(exact=True), max(3, repeats // 10))
    sickness = timings(lambda: result.summary(motion_sickness=True), max(3, repeats // 5))
    return {
        "value": fast["median"],
        "unit": "s",
        "meaning": "Result.summary() of the paper's default pass (10 s at 1 kHz, 3 passengers): both methods "
        "(paper, ISO 2631-1), a_w per axis and total, VDV, MTVV (1 s running r.m.s.), crest factor, Annex C "
        "reactions, annoyance, Annex B health; motion sickness skipped (record < 60 s); target <= 0.005 s",
        "summary_s": fast,
        "metrics_s": rows,
        "summary_exact_s": exact,
        "exact_over_fast": exact["median"] / fast["median"],
        "exact_meaning": "summary(exact=True): the reference, each (signal, weighting) by overlap-save alone",
        "summary_with_motion_sickness_s": sickness,
        "samples_per_signal": int(result.t.size - result.eval_start),
    }


def comfort_over_dynamics(quick: bool) -> dict[str, object]:
    repeats = 10 if quick else 40
    sc = hbr.Scenario()
    sim = timings(lambda: hbr.simulate(sc), repeats)
    result = hbr.simulate(sc)
    rep = timings(result.summary, repeats)
    return {
        "value": rep["median"] / sim["median"],
        "unit": "ratio",
        "meaning": "Result.summary() time / hbr.simulate() time, the paper's default pass on the rigid road "
        "(medians of the same run); target <= 1",
        "summary_s": rep,
        "simulate_s": sim,
    }


def comfort_1h_6axis(quick: bool) -> dict[str, object]:
    signals = _signals(3600.0)
    repeats = 1 if quick else 3

    def full() -> None:
        c.evaluate(signals, FS, methods=("paper", "iso2631"), exposure_s=3600.0)

    def iso_only() -> None:
        c.evaluate(signals, FS, methods=("iso2631",), health=False, motion_sickness=False)

    def iso_only_2_threads() -> None:
        c.evaluate(signals, FS, methods=("iso2631",), health=False, motion_sickness=False, threads=2)

    t_iso = median_time(iso_only, repeats=repeats)
    t_full = median_time(full, repeats=repeats)
    t_iso2 = median_time(iso_only_2_threads, repeats=repeats)
    x = signals["seat"]["z"]
    t_weight = median_time(lambda: c.apply_weighting(x, FS, "Wk"), repeats=repeats)
    return {
        "value": t_iso,
        "unit": "s",
        "meaning": "1 h, 6 axes (x, y, z, roll, pitch, yaw) at 1 kHz, single-threaded: ISO 2631-1 weighting "
        "(Wd, Wd, Wk, We, We, We) and all metrics (a_w, MTVV from the 1 s running r.m.s., VDV, "
        "crest factor) and the total value; "
        "target < 1 s",
        "full_report_s": t_full,
        "full_report_meaning": "evaluate() with both methods ('paper' on the raw z, roll, pitch too), "
        "Annex B health lines and Annex D MSDV (a 7th weighting, Wf; record >= 60 s)",
        "threads_2_s": t_iso2,
        "one_axis_weighting_s": t_weight,
        "samples_per_axis": x.size,
    }


BENCHES = {
    "comfort_pass_3pax": comfort_pass_3pax,
    "comfort_over_dynamics": comfort_over_dynamics,
    "comfort_1h_6axis": comfort_1h_6axis,
}
