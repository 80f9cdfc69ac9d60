"""Write a reproduction: ``tables.json`` (the studies, the paper's rows beside hbr's ensembles),
``analysis.json`` (trends, Table 9, the checks), ``figures/*.png`` and ``report.md`` — the tables, Table 9
recomputed, and per study a paragraph that explains agreement or difference with the measurement it
rests on (those paragraphs: :mod:`hbr.studies.findings`). Every number in the text is read from ``tables``
and ``analysis``."""

from __future__ import annotations

from pathlib import Path

from hbr import files
from hbr.comfort import reactions
from hbr.studies.findings import SECTIONS, table9_lines
from hbr.studies.paper import STUDIES

__all__ = ["render_report", "write_reproduction"]

#: The paper's wording for ISO 2631-1 Annex C's "a little uncomfortable".
_SYNONYMS = {"slightly uncomfortable": "a little uncomfortable"}


def write_reproduction(tables: dict, analysis: dict, out: str | Path, command: str) -> list[Path]:
    """Write tables.json, analysis.json, the figures and report.md into ``out``; returns the paths."""
    from hbr.studies import figures

    out = Path(out)
    fig_dir = out / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    written = [files.write_json(out / "tables.json", tables)]
    analysis = {**analysis, "command": command}
    written.append(files.write_json(out / "analysis.json", analysis))
    for name, rows in tables.items():
        written.append(figures.plot_study(name, rows, fig_dir / f"{name}.png"))
    written.append(figures.plot_table9(analysis["table9"], fig_dir / "table9.png"))
    if "seat_sensitivity" in analysis:
        written.append(
            figures.plot_sensitivity(analysis["seat_sensitivity"], fig_dir / "seat_sensitivity.png")
        )
    text = render_report(tables, analysis, command)
    with files.atomic_write(out / "report.md", "w") as fh:
        fh.write(text)
    written.append(out / "report.md")
    return written


def _s(st: dict, digits: int = 3, scale: float = 1.0) -> str:
    """'mean [lo–hi]' of a stats dict."""
    return f"{scale * st['mean']:.{digits}f} [{scale * st['lo']:.{digits}f}–{scale * st['hi']:.{digits}f}]"


def _label_ok(label: str, a_w: float) -> bool:
    return _SYNONYMS.get(label, label) in reactions(a_w)


def _study_table(name: str, rows: list[dict]) -> list[str]:
    study = STUDIES[name]
    head = study.label + (f" ({study.unit})" if study.unit else "")
    lines = [
        f"| {head} | paper a_w | hbr a_w, paper's method | hbr a_w, ISO 2631-1 | paper annoyance % | "
        "hbr annoyance %, paper's method | paper's reaction | Annex C for hbr's a_w (paper's method) |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        p, h = r["paper"], r["hbr"]
        flag = "" if _label_ok(p["reaction"], p["a_w"]) else " (†)"
        lines.append(
            f"| {r['value']} | {p['a_w']:.4f} | {_s(h['a_w_paper'])} | {_s(h['a_w_iso2631'])} | "
            f"{p['annoyance_pct']:g} | {_s(h['annoyance_paper'], 2, 100)} | {p['reaction']}{flag} | "
            f"{'; '.join(h['reactions_paper'])} |"
        )
    return lines


def _header(tables: dict, analysis: dict, command: str) -> list[str]:
    cfg = analysis["config"]
    t = analysis.get("timing_s", {})
    total = sum(v for v in t.values())
    builds = analysis.get("road_build_s", {})
    lines = [
        "# The paper's five studies, reproduced by hbr",
        "",
        "Wang, Zhang & Kong (2020), Tables 4–9, against hbr's ensembles. Made by",
        "",
        f"    {command}",
        "",
        f"{cfg['runs']} roughness seeds per study value (children of `SeedSequence({cfg['seed']})`, the same "
        "seeds for every value: differences between values are the parameter's, not the draw's). Road "
        f"class, mass, speed and seat ran on the **{cfg['road_model']}** road (100 m evaluated after a 20 m "
        "lead-in, the paper's road length); interlayer bonding on the "
        f"**{cfg['road_model'] if cfg['road_model'] != 'rigid' else cfg['fe_road_model']}** FE road "
        f"(mesh `{cfg['mesh']}`, {cfg['element']}, reduced basis tolerance {cfg['reduced_tol']:g}; "
        f"{cfg['fe_distance']:g} m evaluated after {cfg['fe_lead_in']:g} m on the 100 m FE road). "
        f"{analysis.get('passes', 0)} passes, {total:.0f} s in all"
        + (
            " (flexible roads built or read: " + ", ".join(f"{k} {v:.1f} s" for k, v in builds.items()) + ")"
            if builds
            else ""
        )
        + "; timings on a shared 2-core machine. Why these road models and this mesh (what the finer "
        'meshes cost here): docs/reproduction.md, "Road models".',
        "",
        "How a table value is formed. The paper prints one a_w per case; for its case study (class B, "
        "friction 0.5, 15.89 t, 36 km/h) it prints 0.3748 m/s² and 9.33 %, exactly the means of its three "
        "seat rows (Table 8: 0.3721, 0.3662, 0.3861 m/s²; 9.09, 8.59, 10.31 %). hbr's table value is "
        "therefore the mean over the three passengers of each run (of a_w and of the annoyance rate), and "
        "the entries below are the ensemble's mean with the 5th–95th percentile of the runs in brackets "
        "(what one 100 m pass may give). `analysis.json` also has the 90 % interval of each mean.",
        "",
        "Two comfort methods (docs/comfort.md): **paper's** — un-weighted r.m.s. of the human body's "
        "vertical, "
        "the seat's roll and pitch accelerations, k = 1, 0.40, 0.63 as the paper prints them; **ISO 2631-1** "
        "— Wk on the seat surface's vertical, We on roll and pitch, k = 1, 0.63, 0.40 (the standard gives "
        "0.63 to roll and 0.40 to pitch: the paper swaps them). Annoyance: the paper's eq. 15–21 with "
        "δ = 0.3036, the value its own (a_w, annoyance) pairs imply (docs/comfort.md). (†) marks a reaction "
        "the paper prints that is not an ISO 2631-1 Annex C range containing its own a_w "
        '("slightly uncomfortable" read as Annex C\'s "a little uncomfortable").',
        "",
    ]
    return lines


def render_report(tables: dict, analysis: dict, command: str) -> str:
    """report.md's text."""
    lines = _header(tables, analysis, command)
    for name, rows in tables.items():
        lines += [f"## {STUDIES[name].title}", "", f"![{name}](figures/{name}.png)", ""]
        lines += _study_table(name, rows)
        lines += [""] + SECTIONS[name](tables, analysis) + [""]
        if name == "seat" and "seat_sensitivity" in analysis:
            lines += ["![seat sensitivity](figures/seat_sensitivity.png)", ""]
    lines += ["## Table 9: which parameter matters most", "", "![table 9](figures/table9.png)", ""]
    lines += table9_lines(analysis) + [""]
    lines += [
        "## Reaction labels",
        "",
        "The paper's Tables 4–8 label each a_w with an ISO 2631-1 reaction (its Table 1 is Annex C). Labels "
        "marked (†) above are not an Annex C range that contains the paper's own a_w — e.g. 0.6998 m/s² "
        'printed "uncomfortable" (Annex C: 0.5–1 fairly uncomfortable; "uncomfortable" starts at 0.8) '
        'and 0.8015 m/s² printed "extremely uncomfortable" (Annex C: > 2). Where Annex C\'s ranges '
        "overlap hbr lists both labels.",
        "",
    ]
    return "\n".join(lines)
