"""The report's text per study: the paragraph that explains agreement or difference with the
measurement it rests on (one function per study, :data:`SECTIONS`) and Table 9 recomputed
(:func:`table9_lines`). Every number is read from ``tables`` and ``analysis``."""

from __future__ import annotations

import math

from hbr.studies.paper import paper_tables


def _ratio(st: dict, digits: int = 3) -> str:
    return f"{st['mean']:.{digits}f} (90 % of seeds {st['lo']:.{digits}f}–{st['hi']:.{digits}f})"


def _road_class(tables, analysis) -> list[str]:
    tr = analysis["trends"]["road_class"]
    rows = {r["value"]: r for r in tables["road_class"]}
    ratio, iso = tr["a_w_paper"], tr["a_w_iso2631"]
    un = tr["unpaired_ratio_a_w_paper"]
    paper_steps = [
        rows[b]["paper"]["a_w"] / rows[a]["paper"]["a_w"] for a, b in (("A", "B"), ("B", "C"), ("C", "D"))
    ]
    amp = paper_tables()["text_values"]["fig13_14_amplitudes"]
    bd = [amp["D"][k] / amp["B"][k] for k in ("vertical_m_s2", "pitch_rad_s2", "roll_rad_s2")]
    lines = [
        "**Agreement and difference.** a_w rises with the class by both methods. The ratio D/A is "
        f"{_ratio(ratio, 4)} per seed by the paper's method and {iso['mean']:.4f} by ISO 2631-1; the paper "
        f"prints 24.2. hbr's ratio is √(1024/16) = 8: ISO 8608's Gd(n0) is 16·10⁻⁶ m³ for A and "
        "1024·10⁻⁶ m³ for D, the synthesised profile of one seed scales with √Gd, and the model is linear "
        "(r.m.s. of a linear response scales with its input). Each class step multiplies a_w by √4 = 2; "
        f"the paper's steps are {paper_steps[0]:.2f}, {paper_steps[1]:.2f} and {paper_steps[2]:.2f}. "
        f"A ratio of 24.2 would need a Gd ratio of 24.2² = {24.2**2:.0f} (between four and five class steps "
        "of "
        "4, where A→D is three) or a non-linearity the model does not have.",
    ]
    cc = analysis.get("contact_check")
    if cc:
        lines.append(
            "Measurement of the one non-linearity there is (tyres lifting off): in the linear pass a tyre's "
            f"compressive force is ≤ 0 for {100 * cc['D']['lift_fraction_linear']['mean']:.3f} % of the time "
            "on "
            f"class D (max over tyres, ensemble mean; {100 * cc['A']['lift_fraction_linear']['mean']:.3f} % "
            "on A); "
            "with loss of contact allowed the D/A ratio is "
            f"{_ratio(cc['D_over_A_a_w_paper_contact_loss'], 4)}"
            + (
                ". At 36 km/h the bus stays on the road, so lift-off cannot produce 24.2 either."
                if abs(cc["D_over_A_a_w_paper_contact_loss"]["mean"] / 8 - 1) < 0.05
                else ": lift-off moves the ratio, measurably."
            )
        )
    lines.append(
        "Sampling cannot explain it: had each class been run on its own single realisation, D/A over all "
        f"{un['pairs']} pairs of distinct seeds lies in {un['p5']:.2f}–{un['p95']:.2f} (5–95 %), "
        f"{un['min']:.2f}–{un['max']:.2f} at the extremes. The paper's Figs. 13–14 say the same: from B to D "
        "(a factor 4 in a linear model) its peak vertical, pitch and roll accelerations grow "
        f"{bd[0]:.2f}, {bd[1]:.2f} and {bd[2]:.2f} times — unequal factors, which one realisation scaled "
        "by √Gd cannot give: its classes were separate realisations, and even those (above) do not reach "
        f"its ratios. hbr's peaks grow {tr['peak_human_z']['mean']:.3f}, "
        f"{tr['peak_pitch']['mean']:.3f} and {tr['peak_roll']['mean']:.3f} times from A to D."
    )
    level = [rows[c]["hbr"]["a_w_paper"]["mean"] / rows[c]["paper"]["a_w"] for c in "ABCD"]
    lines.append(
        "Level: hbr's a_w (paper's method) is "
        + ", ".join(f"{lv:.2f}×" for lv in level)
        + " the paper's for A, B, C, D. The bus's geometry is assumed (docs/vehicle.md: the paper gives "
        "none), so the level at B is not "
        "a test of either; the ratio is."
    )
    rm = analysis.get("road_model_check")
    if rm:
        lines.append(
            f"Road model: the case study on the {rm['flexible_road']} FE road (mesh `{rm['mesh']}`) over the "
            "same "
            f"seeds and a {rm['distance_m']:g} m window gives flexible/rigid a_w = "
            f"{_ratio(rm['B']['flexible_over_rigid_a_w_paper'], 4)} on class B and "
            f"{rm['D']['flexible_over_rigid_a_w_paper']['mean']:.4f} on D, and D/B = "
            f"{_ratio(rm['flexible_D_over_B_a_w_paper'], 4)} on the FE road (linear: √(1024/64) = 4). The "
            "answer of this study does not change with the road model."
        )
    return [" ".join(lines)]


def _bonding(tables, analysis) -> list[str]:
    tr = analysis["trends"]["bonding"]
    bp = {b["friction"]: b for b in analysis.get("bonding_physics", [])}
    text = paper_tables()["text_values"]["bonding_0.1_vs_0.9_ratio"]
    r = tr["a_w_paper"]
    lo_f, hi_f = tr["numerator"], tr["denominator"]
    direction = "falls" if r["mean"] > 1 else "rises"
    lines = [
        f"**Agreement and difference.** The paper's a_w falls from 0.5214 to 0.2272 m/s² as the interlayer "
        f"friction goes from {lo_f} to {hi_f} (2.30×; its text: peaks {text['vertical']}, {text['pitch']}, "
        f"{text['roll']}× vertical, pitch, roll). "
        f"hbr's a_w {direction} with friction by a per-seed ratio a_w({lo_f})/a_w({hi_f}) of "
        f"{_ratio(r, 5)} (paper's method; ISO 2631-1 {tr['a_w_iso2631']['mean']:.5f}; peaks "
        f"{tr['peak_human_z']['mean']:.4f}, {tr['peak_pitch']['mean']:.4f}, {tr['peak_roll']['mean']:.4f}).",
    ]
    if bp:
        b_lo, b_hi = bp[lo_f], bp[hi_f]
        c_lo, c_hi = (b["road_over_tyre_compliance"]["mean"] for b in (b_lo, b_hi))
        lines.append(
            "Measurement: under the wheels the FE road deflects on average "
            f"{abs(b_lo['road_deflection_mean_mm']['mean']):.3f} mm at friction {lo_f} and "
            f"{abs(b_hi['road_deflection_mean_mm']['mean']):.3f} mm at {hi_f} (the static bowl that travels "
            "with "
            "the bus: a constant offset under each tyre, which does not accelerate anything), and that "
            f"deflection varies along the pass by {1e3 * b_lo['road_deflection_std_mm']['mean']:.2f} µm and "
            f"{1e3 * b_hi['road_deflection_std_mm']['mean']:.2f} µm (std), beside "
            f"{b_lo['roughness_std_mm']['mean']:.2f} mm (std) of class B roughness under the same wheels. "
            "The tyres' input is roughness plus the road's own motion; a linear road whose motion is "
            f"~{1e3 * b_lo['road_deflection_std_mm']['mean'] / b_lo['roughness_std_mm']['mean']:.1f}·10⁻³ of "
            "the roughness cannot change a_w by more than about that fraction"
            + (", which is what hbr finds. " if abs(r["mean"] - 1) < 0.05 else "; hbr's change is larger. ")
            + "The paper's factor 2.3 would need the road's dynamic deflection to be of the order of the "
            "roughness itself — millimetres, against its own static deflections of tenths of a millimetre. "
            "Second measurement, the road as a spring in series with the tyre: the road's static deflection "
            "under a tyre is "
            f"{100 * c_lo:.2f} % (friction {lo_f}) and {100 * c_hi:.2f} % ({hi_f}) of the tyre's own static "
            "compression (mean contact force over Table 3's 10⁶ N/m per tyre), so bonding changes the "
            "wheel's effective vertical stiffness by "
            f"{100 * abs(c_lo - c_hi):.3f} % — a bus on this pavement rides on its tyres, not on the road's "
            "compliance."
        )
    lines.append(
        "The friction → shear-stiffness mapping is an assumption (docs/pavement.md: k_s = 10⁹·μ/(1 − μ) "
        "N/m³); "
        "even the extremes, no bond and full bond, change the static deflection of Table 2's road only about "
        "twofold (0.50 against 0.24 mm under 25 kN in docs/pavement.md), so no mapping makes bonding a "
        "first-order comfort parameter in a linear model. The sign of hbr's trend is reported as it is: "
        + (
            "a softer (less bonded) road gives slightly lower a_w here."
            if r["mean"] < 1
            else "a softer (less bonded) road gives slightly higher a_w here."
        )
    )
    return [" ".join(lines)]


def _mass(tables, analysis) -> list[str]:
    tr = analysis["trends"]["mass"]
    r = tr["a_w_paper"]
    text = paper_tables()["text_values"]["bus_mass_11.57_vs_18.05_ratio"]
    exp_h = math.log(r["mean"]) / math.log(18.05 / 11.57)
    exp_p = math.log(0.6998 / 0.2278) / math.log(18.05 / 11.57)
    lines = [
        f"**Agreement and difference.** Both fall with mass: a_w(11.57 t)/a_w(18.05 t) is {_ratio(r)} per "
        "seed "
        f"in hbr (ISO 2631-1 {tr['a_w_iso2631']['mean']:.3f}), 3.07 in the paper's Table 6 (its text: peaks "
        f"{text['vertical']}, {text['pitch']}, {text['roll']}× vertical, pitch, roll; hbr "
        f"{tr['peak_human_z']['mean']:.3f}, {tr['peak_pitch']['mean']:.3f}, {tr['peak_roll']['mean']:.3f}). "
        f"As a power law a_w ∝ m^−p: hbr p = {exp_h:.2f}, the paper p = {exp_p:.2f}.",
    ]
    mm = analysis.get("mass_modes")
    if mm:
        first, last = mm[0], mm[-1]
        lines.append(
            "Measurement (the bus's modes with passengers, `hbr vehicle --modes`): from 11.57 to 18.05 t the "
            f"body bounce mode goes from {first['bounce']['frequency_hz']:.2f} to "
            f"{last['bounce']['frequency_hz']:.2f} Hz with damping ratio "
            f"{first['bounce']['damping_ratio']:.2f} → "
            f"{last['bounce']['damping_ratio']:.2f} (pitch {first['pitch']['frequency_hz']:.2f} → "
            f"{last['pitch']['frequency_hz']:.2f} Hz, ζ {first['pitch']['damping_ratio']:.2f} → "
            f"{last['pitch']['damping_ratio']:.2f}). Table 3's air-spring damping (45 973 N·s/m per airbag) "
            "makes "
            f"the body heavily damped, so above its resonance ({mm[2]['bounce']['frequency_hz']:.2f} Hz "
            "at full load) the force reaching it is mostly the "
            "dampers' c·(ż_axle − ż_body) ≈ c·ż_axle, independent of the body's mass: its acceleration is "
            "that "
            "force over the mass, a_w ∝ m^−1"
            + (
                " — hbr's exponent. "
                if abs(exp_h - 1) < 0.2
                else f"; hbr's exponent {exp_h:.2f} departs from it. "
            )
            + f"The paper's m^−{exp_p:.1f} has no such mechanism in a "
            "linear 7-DOF bus with fixed springs and dampers. hbr scales the pitch and roll inertias with "
            "the "
            "mass (the payload spread like the bus's own mass: an assumption, docs/vehicle.md)."
        )
    return [" ".join(lines)]


def _speed(tables, analysis) -> list[str]:
    tr = analysis["trends"]["speed"]
    r = tr["a_w_paper"]
    text = paper_tables()["text_values"]["speed_108_vs_18_ratio"]
    steps = tr["steps_a_w_paper"]
    rising = all(s["rises_in_runs"] == s["runs"] for s in steps)
    lines = [
        f"**Agreement and difference.** a_w rises with speed in both: a_w(108)/a_w(18) is {_ratio(r)} per "
        f"seed in hbr (ISO 2631-1 {tr['a_w_iso2631']['mean']:.3f}), 3.07 in the paper (its text: peaks "
        f"{text['vertical']}, {text['pitch']}, {text['roll']}×; hbr {tr['peak_human_z']['mean']:.3f}, "
        f"{tr['peak_pitch']['mean']:.3f}, {tr['peak_roll']['mean']:.3f}). "
        + (
            "Every speed step raises a_w in every seed."
            if rising
            else "Steps that do not rise in every seed: "
            + ", ".join(
                f"{s['from']}→{s['to']} ({s['rises_in_runs']}/{s['runs']})"
                for s in steps
                if s["rises_in_runs"] != s["runs"]
            )  # fmt: skip
            + "."
        ),
        "Physics: ISO 8608's Gd(n) ∝ n⁻² is white in slope, so at speed v the vertical velocity input has a "
        "flat spectrum of level ∝ v — the input's power grows in proportion to speed and a response "
        "inside the band would grow as √v (√6 = 2.45 from 18 to 108 km/h). The band itself moves up with v "
        "(0.011–2.83 cycles/m is 0.06–14 Hz at 18 km/h, 0.3–85 Hz at 108 km/h), past the body's and the "
        "passengers' resonances and into the wheel-hop range, and the wheelbase filter (front and rear "
        "axles on the same track, 6 m apart) moves with it; "
        + (f"hbr's ratio {r['mean']:.2f} against √6 = 2.45 is their net effect, measured."),
    ]
    return [" ".join(lines)]


def _seat(tables, analysis) -> list[str]:
    rows = {r["value"]: r for r in tables["seat"]}
    tr = analysis["trends"]["seat"]
    m = {k: rows[k]["hbr"]["a_w_paper"]["mean"] for k in rows}
    order = sorted(m, key=m.get)
    z = {k: rows[k]["hbr"]["a_w_paper_z"]["mean"] for k in rows}
    rot = math.hypot(0.40 * rows["middle"]["hbr"]["a_w_paper_roll"]["mean"],
                     0.63 * rows["middle"]["hbr"]["a_w_paper_pitch"]["mean"])  # fmt: skip
    lines = [
        f"**Agreement and difference.** hbr orders the rows {' < '.join(order)} (a_w, paper's method: "
        + ", ".join(f"{k} {m[k]:.3f}" for k in ("front", "middle", "rear"))
        + " m/s²); the paper prints middle < front < rear (0.3662, 0.3721, 0.3861), rear/middle 1.05 "
        "against "
        f"hbr's {tr['a_w_paper']['mean']:.3f}. The row changes only the vertical part: the seat moves with "
        "z_b − x·θ, while roll and pitch are the body's everywhere; hbr's vertical parts are "
        + ", ".join(f"{k} {z[k]:.3f}" for k in ("front", "middle", "rear"))
        + f" m/s² beside a rotational part √((0.40·a_roll)² + (0.63·a_pitch)²) = {rot:.3f} common to all "
        "rows. "
        "The paper's own Fig. 25 amplitudes (front 0.9474, middle 0.3393, rear 1.9524 m/s²: rear/middle 5.8) "
        "do not fit its Table 8's 5 % spread.",
    ]
    sens = analysis.get("seat_sensitivity")
    if sens:
        grid = sens["grid"]
        orders = {" < ".join(g["order_paper"]) for g in grid}
        spans = [g["max_over_min_paper"] for g in grid]
        best = {g["order_paper"][0] for g in grid}
        lines.append(
            "Measurement — the geometry the paper does not give: over wheelbases "
            + ", ".join(f"{w:g}" for w in sorted({g["wheelbase_m"] for g in grid}))
            + " m and the centre of gravity at "
            + ", ".join(f"{f:.2f}" for f in sorted({g["cg_fraction"] for g in grid}))
            + " of the wheelbase behind the front axle (rows kept at the preset's fractions of the "
            "wheelbase), "
            f"the row order takes {len(orders)} forms ({'; '.join(sorted(orders))}), the smoothest row is "
            f"{' or '.join(sorted(best))}, and max/min over the rows ranges "
            f"{min(spans):.2f}–{max(spans):.2f}. "
            f"The middle row is the smoothest in {sum(g['order_paper'][0] == 'middle' for g in grid)} "
            f"of {len(grid)} geometries ("
            + ", ".join(
                f"{g['wheelbase_m']:g} m / {g['cg_fraction']:.2f}"
                for g in grid
                if g["order_paper"][0] == "middle"
            )
            + "); the rear row, behind the stiffer rear suspension (two airbags per side in hbr's preset; "
            "the paper says its rear suspension is the stiffer), is the roughest in "
            f"{sum(g['order_paper'][-1] == 'rear' for g in grid)} of {len(grid)} geometries. Which row is "
            "best is decided by data the paper does not give; that the rows differ by far more than 5 % in "
            "their "
            "vertical part is not."
        )
    return [" ".join(lines)]


def table9_lines(analysis) -> list[str]:
    t9 = analysis["table9"]
    lines = [
        "| parameter | paper a_w min–max (ratio) | hbr paper's method (ratio) | hbr ISO 2631-1 (ratio) | "
        "paper annoyance % min–max (ratio) | hbr annoyance %, paper's method (ratio) |",
        "|---|---|---|---|---|---|",
    ]
    for r in t9["rows"]:
        p, hp, hi = r["paper"], r["hbr"]["paper"], r["hbr"]["iso2631"]
        an = f"{hp['annoyance_ratio']:.3g}" if hp["annoyance_ratio"] is not None else "∞"
        lines.append(
            f"| {r['parameter']} | {p['a_w_min']:.4f}–{p['a_w_max']:.4f} ({p['ratio']}) | "
            f"{hp['a_w_min']:.4f}–{hp['a_w_max']:.4f} ({hp['ratio']:.3f}) | "
            f"{hi['a_w_min']:.4f}–{hi['a_w_max']:.4f} ({hi['ratio']:.3f}) | "
            f"{p['annoyance_min_pct']:g}–{p['annoyance_max_pct']:g} ({p['annoyance_ratio']:g}) | "
            f"{hp['annoyance_min_pct']:.3g}–{hp['annoyance_max_pct']:.3g} ({an}) |"
        )
    rk = t9["ranking_by_a_w_ratio"]
    lines += [
        "",
        "Ranking by the a_w ratio (largest effect first): paper "
        + " > ".join(rk["paper_as_printed"])
        + " (bus weight and speed tie at 3.1; its annoyance ratio breaks the tie); hbr, paper's method "
        + " > ".join(rk["hbr_paper"])
        + "; hbr, ISO 2631-1 "
        + " > ".join(rk["hbr_iso2631"])
        + ". "
        + (
            "Road roughness comes first in both, as the paper concludes, by a factor 8 rather than 24.2. "
            if rk["hbr_paper"][0] == "road_class" and rk["paper_as_printed"][0] == "road_class"
            else ""
        )
        + (
            "Interlayer bonding, fourth in the paper, is last in hbr (a small effect, above). "
            if rk["hbr_paper"] and rk["hbr_paper"][-1] == "bonding"
            else ""
        )
        + "Annoyance ratios near the bottom of the scale (A: far below u_min = 0.315 m/s²) are ratios of "
        "small numbers and say little; the paper's 104 611 is one of them.",
    ]
    return lines


#: Each study's paragraph, by study name.
SECTIONS = {
    "road_class": _road_class,
    "bonding": _bonding,
    "mass": _mass,
    "speed": _speed,
    "seat": _seat,
}
