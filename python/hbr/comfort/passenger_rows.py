"""One flat row of scalars per passenger: the comfort record campaigns store and summaries are built from.

    row = passenger_metrics(human, seat, fs)          # {key: float | int | bool | str}
    rows = metric_rows({"front": human_f, ...}, {"front": seat_f, ...}, fs)

``human`` and ``seat`` map axis names to accelerations (m/s², rad/s²) of one passenger, sampled together
at ``fs`` Hz: the "paper" method is evaluated on ``human`` (the paper takes the vertical acceleration of
the body's centre of mass, with the seat's roll and pitch), "iso2631", the Annex B health lines and the
Annex D motion sickness lines on ``seat`` (where ISO 2631-1 measures). ``human=None``: the paper's method
on the seat signals too.

Keys (docs/comfort.md lists them); units in the names: ``m_s2`` m/s², ``rad_s2`` rad/s², ``m_s1_75``
m/s^1.75, ``rad_s1_75`` rad/s^1.75, ``m_s1_5`` m/s^1.5, ``_s`` seconds; annoyance is a fraction 0..1.
``M`` is the method ("paper", "iso2631"), ``AX`` an axis the method uses (z, roll, pitch; for "iso2631"
also x, y, yaw when given):

- ``a_w_M_m_s2`` point vibration total value a_v; ``a_w_M_AX_<unit>`` weighted r.m.s. per axis
- ``vdv_M_m_s1_75`` (Σ (k·VDV)⁴)^¼; ``vdv_M_AX_<unit>``; ``mtvv_M_AX_<unit>`` (1 s running r.m.s.)
- ``crest_factor_M_AX``; ``crest_factor_max_M``; ``crest_flag_M`` (any axis above 9)
- ``annoyance_M`` (fraction); ``reactions_M`` (Annex C labels joined by "; ")
- ``health_*``: governing axes, A(8), VDV over the exposure and their zones (Annex B, seat x, y, z)
- ``motion_sickness_evaluated`` (bool), ``motion_sickness_reliable`` (bool), ``motion_sickness_note``
  (why computed or skipped), ``a_wf_m_s2``, ``msdv_z_m_s1_5`` (over the exposure),
  ``msdv_z_measured_m_s1_5``, ``vomiting_percent``: 0.0 when not evaluated (the flag says so)
- ``duration_s``, ``exposure_s``, ``annoyance_delta``, ``exact_weighting`` (bool)

Every value is finite; the key set depends only on the axes given, so every row of a run (and of runs
with the same signals) has the same keys.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from functools import lru_cache

from hbr.comfort.annoyance import DELTA
from hbr.comfort.report import ComfortReport, MethodResult, _check_options, _evaluate_sets, _set_suffixes

__all__ = ["metric_rows", "metric_rows_many", "passenger_metrics"]

_ROTATIONS = ("roll", "pitch", "yaw")


def _unit(axis: str, power: str = "2") -> str:
    return ("rad_s" if axis in _ROTATIONS else "m_s") + power


@lru_cache(maxsize=64)
def _axis_keys(m: str, axes: tuple[str, ...]) -> tuple[tuple[str, str, str, str], ...]:
    """(a_w, vdv, mtvv, crest factor) key names of each axis of method ``m`` (built once per axis set)."""
    return tuple(
        (f"a_w_{m}_{ax}_{_unit(ax)}", f"vdv_{m}_{ax}_{_unit(ax, '1_75')}", f"mtvv_{m}_{ax}_{_unit(ax)}",
         f"crest_factor_{m}_{ax}")
        for ax in axes
    )  # fmt: skip


def _method_keys(m: str, r: MethodResult) -> dict[str, float | bool | str]:
    metrics = list(r.axes.values())
    keys = _axis_keys(m, tuple(r.axes))
    row: dict[str, float | bool | str] = {f"a_w_{m}_m_s2": r.a_v}
    row.update((k[0], s.a_w) for k, s in zip(keys, metrics, strict=True))
    row[f"vdv_{m}_m_s1_75"] = r.vdv_total
    row.update((k[1], s.vdv) for k, s in zip(keys, metrics, strict=True))
    row.update((k[2], s.mtvv) for k, s in zip(keys, metrics, strict=True))
    row.update((k[3], s.crest_factor) for k, s in zip(keys, metrics, strict=True))
    row[f"crest_factor_max_{m}"] = r.max_crest_factor
    row[f"crest_flag_{m}"] = r.crest_flag
    row[f"annoyance_{m}"] = r.annoyance_rate
    row[f"reactions_{m}"] = "; ".join(r.reactions)
    return row


def _rows(paper: ComfortReport, iso: ComfortReport, exact: bool) -> dict[str, dict[str, float | bool | str]]:
    rows = {}
    for name, p_iso in iso.passengers.items():
        row: dict[str, float | bool | str] = {"duration_s": p_iso.duration_s, "exposure_s": iso.exposure_s}
        row.update(_method_keys("paper", paper[name].results["paper"]))
        row.update(_method_keys("iso2631", p_iso.results["iso2631"]))
        h = p_iso.health
        assert h is not None  # "iso2631" needs z, so the health lines always exist
        row.update(
            health_axis_a_w=h.axis_a_w,
            health_a8_m_s2=h.a8,
            health_a8_zone=h.a8_zone,
            health_axis_vdv=h.axis_vdv,
            health_vdv_exposure_m_s1_75=h.vdv_exposure,
            health_vdv_zone=h.vdv_zone,
        )
        ms = p_iso.motion_sickness
        row.update(
            motion_sickness_evaluated=ms is not None,
            motion_sickness_reliable=ms is not None and ms.reliable,
            motion_sickness_note=p_iso.motion_sickness_note,
            a_wf_m_s2=0.0 if ms is None else ms.a_wf,
            msdv_z_m_s1_5=0.0 if ms is None else ms.msdv_exposure,
            msdv_z_measured_m_s1_5=0.0 if ms is None else ms.msdv_measured,
            vomiting_percent=0.0 if ms is None else ms.vomiting_percent,
            annoyance_delta=p_iso.results["iso2631"].delta,
            exact_weighting=bool(exact),
        )
        rows[name] = row
    return rows


def metric_rows(
    human: Mapping[str, Mapping[str, object]] | None,
    seat: Mapping[str, Mapping[str, object]],
    fs: float,
    *,
    exact: bool = False,
    motion_sickness: bool | None = None,
    exposure_s: float | None = None,
    delta: float = DELTA,
    tau: float = 1.0,
    running: str = "linear",
    threads: int = 1,
) -> dict[str, dict[str, float | bool | str]]:
    """{passenger: flat row} for several passengers at once (signals shared between passengers, such as
    the bus's roll and pitch, are weighted once). ``human``, ``seat``: {passenger: {axis: array}} with the
    same passengers; see the module docstring and :func:`hbr.comfort.evaluate` for the options. Records
    may differ in length between passengers (each row has its own ``duration_s`` and motion sickness
    choice); the default ``exposure_s`` is then the longest record of the call, so give ``exposure_s``
    when the rows are to be compared as daily exposures."""
    (rows,) = metric_rows_many(
        [(human, seat)],
        fs,
        exact=exact,
        motion_sickness=motion_sickness,
        exposure_s=exposure_s,
        delta=delta,
        tau=tau,
        running=running,
        threads=threads,
    )
    return rows


def metric_rows_many(
    records: Iterable[tuple[Mapping[str, Mapping[str, object]] | None, Mapping[str, Mapping[str, object]]]],
    fs: float,
    *,
    exact: bool = False,
    motion_sickness: bool | None = None,
    exposure_s: float | None = None,
    delta: float = DELTA,
    tau: float = 1.0,
    running: str = "linear",
    threads: int = 1,
) -> list[dict[str, dict[str, float | bool | str]]]:
    """``[metric_rows(human, seat, fs, ...) for human, seat in records]``, the same rows bit for bit, the
    signals of all the records weighted and measured together (:func:`hbr.comfort.evaluate_many`): what
    a Monte Carlo batch of passes spends least on. Each record keeps its own default exposure; a bad
    record is refused before any work, the message ending "(set i)" (i: its index)."""
    records = list(records)
    for i, (human, seat) in enumerate(records):
        if human is not None and (not isinstance(human, Mapping) or set(human) != set(seat)):
            got = sorted(human) if isinstance(human, Mapping) else type(human).__name__
            where = f" (set {i})" if len(records) > 1 else ""
            raise ValueError(
                f"human must name the same passengers as seat ({sorted(seat)}), got {got}{where}"
                if isinstance(seat, Mapping)
                else f"seat must be a mapping {{passenger: {{axis: acceleration array}}}}{where}"
            )
    options = _check_options(fs, ("iso2631", "paper"), exposure_s, delta, tau, running, exact, threads)
    iso_m, paper_m = options.methods
    # One pool for both evaluations of every record: the seat signals by ISO 2631-1 (with the health
    # and Annex D lines), the human ones by the paper's method — the bus's roll and pitch, which both
    # use, are checked and stacked once.
    n = len(records)
    where = _set_suffixes(n)
    reports = _evaluate_sets(
        [seat for _, seat in records] + [seat if human is None else human for human, seat in records],
        options,
        [[iso_m]] * n + [[paper_m]] * n,
        [True] * n + [False] * n,
        [motion_sickness] * n + [False] * n,
        where + where,
        stages=[range(n), range(n, 2 * n)],  # refused as the two evaluations would be, ISO's first
    )
    iso, paper = reports[:n], reports[n:]
    return [_rows(p, s, exact) for p, s in zip(paper, iso, strict=True)]


def passenger_metrics(
    human: Mapping[str, object] | None, seat: Mapping[str, object], fs: float, **options
) -> dict[str, float | bool | str]:
    """The flat metric row of one passenger (see the module docstring): ``human`` {axis: array} for the
    paper's method (None: ``seat``), ``seat`` {axis: array} for ISO 2631-1, sampled at ``fs`` Hz;
    ``options``: the keyword options of :func:`metric_rows` (``exact``, ``motion_sickness``,
    ``exposure_s``, ``delta``, ``tau``, ``running``, ``threads``)."""
    rows = metric_rows(None if human is None else {"passenger": human}, {"passenger": seat}, fs, **options)
    return rows["passenger"]
