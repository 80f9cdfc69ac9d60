"""From passenger signals to a comfort report: :func:`evaluate`.

    report = evaluate({"front": {"z": az, "roll": aroll, "pitch": apitch}, ...}, fs=1000.0,
                      methods=("paper", "iso2631"), exposure_s=3600.0)
    report.to_dict()       # JSON-serialisable (plain floats, lists, strings)
    report.to_markdown()   # tables

Signals: seat-surface accelerations of each passenger, translations in m/s² ("x", "y", "z"), rotations in
rad/s² ("roll", "pitch", "yaw"), all of one passenger sampled together at ``fs`` Hz. Each passenger gets,
per method: the a_w of every axis the method uses, the total value a_v, the Annex C reactions and the
annoyance rate of a_v, and VDV, MTVV and crest factor per axis (crest factor > 9 flagged: the basic r.m.s.
method is then not sufficient and VDV/MTVV are the measures to use). Beyond the paper, per passenger:
health guidance (Annex B) and motion sickness (Annex D) lines, for an exposure ``exposure_s`` (default: the
signal duration).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from hbr import _validate as check
from hbr.comfort._checks import check_duration, check_fs, check_signal
from hbr.comfort.annex_c import reactions
from hbr.comfort.annoyance import DELTA, _check_delta, annoyance_rate
from hbr.comfort.frequency_weighting import check_rate
from hbr.comfort.health import MSDV_MIN_DURATION, HealthAssessment, MotionSickness, a8, health_assessment
from hbr.comfort.health import motion_sickness as _motion_sickness
from hbr.comfort.jobs import run_exact, run_fast
from hbr.comfort.methods import AXES, Method, get_method
from hbr.comfort.metrics import CREST_FACTOR_LIMIT, RUNNING_METHODS, SignalMetrics, _check_tau

__all__ = ["ComfortReport", "MethodResult", "PassengerReport", "evaluate", "evaluate_many"]


@dataclass(frozen=True)
class MethodResult:
    """One passenger evaluated by one method. a_w, a_v in m/s² (rotations weighted by k in m/rad)."""

    method: str
    description: str
    factor_set: str
    axes: dict[str, SignalMetrics]
    factors: dict[str, float]
    a_v: float
    vdv_total: float
    reactions: list[str]
    annoyance_rate: float
    delta: float
    ignored_axes: list[str]

    @property
    def crest_flag(self) -> bool:
        return any(m.crest_flag for m in self.axes.values())

    @property
    def max_crest_factor(self) -> float:
        return max(m.crest_factor for m in self.axes.values())

    def to_dict(self) -> dict[str, object]:
        return {
            "method": self.method,
            "description": self.description,
            "factor_set": self.factor_set,
            "factors": dict(self.factors),
            "a_w": {ax: m.a_w for ax, m in self.axes.items()},
            "a_v": self.a_v,
            "reactions": list(self.reactions),
            "annoyance_rate": self.annoyance_rate,
            "annoyance_delta": self.delta,
            "vdv_total": self.vdv_total,
            "crest_flag": self.crest_flag,
            "max_crest_factor": self.max_crest_factor,
            "axes": {ax: m.to_dict() for ax, m in self.axes.items()},
            "ignored_axes": list(self.ignored_axes),
        }


@dataclass(frozen=True)
class PassengerReport:
    name: str
    results: dict[str, MethodResult]
    health: HealthAssessment | None
    motion_sickness: MotionSickness | None
    #: length of this passenger's record (s)
    duration_s: float = 0.0
    #: whether this passenger's Annex D lines were computed, and why
    motion_sickness_note: str = ""

    def __repr__(self) -> str:
        rated = ", ".join(f"{m} a_v {r.a_v:.3g} m/s²" for m, r in self.results.items())
        return f"PassengerReport({self.name!r}, {self.duration_s:g} s, {rated})"

    def to_dict(self) -> dict[str, object]:
        return {
            "duration_s": self.duration_s,
            "methods": {m: r.to_dict() for m, r in self.results.items()},
            "health": None if self.health is None else self.health.to_dict(),
            "motion_sickness": None if self.motion_sickness is None else self.motion_sickness.to_dict(),
            "motion_sickness_note": self.motion_sickness_note,
        }


@dataclass(frozen=True)
class ComfortReport:
    """Per-passenger comfort results; every result names the method that produced it."""

    fs: float
    duration_s: float
    exposure_s: float
    methods: tuple[str, ...]
    tau: float
    running: str
    passengers: dict[str, PassengerReport] = field(default_factory=dict)
    #: whether the Annex D (motion sickness) lines were computed, and why
    motion_sickness_note: str = ""

    def __getitem__(self, passenger: str) -> PassengerReport:
        return self.passengers[passenger]

    def __repr__(self) -> str:
        rated = "; ".join(
            f"{name}: " + ", ".join(f"{m} a_v {r.a_v:.3g} m/s²" for m, r in p.results.items())
            for name, p in self.passengers.items()
        )
        return (
            f"ComfortReport({len(self.passengers)} passenger(s), {self.duration_s:g} s at {self.fs:g} Hz; "
            f"{rated}; .to_markdown() for the tables)"
        )

    def _repr_markdown_(self) -> str:
        """Jupyter shows the report as its Markdown tables."""
        return self.to_markdown()

    def to_dict(self) -> dict[str, object]:
        return {
            "fs_hz": self.fs,
            "duration_s": self.duration_s,
            "exposure_s": self.exposure_s,
            "methods": list(self.methods),
            "running_rms": {"tau_s": self.tau, "integration": self.running},
            "motion_sickness_note": self.motion_sickness_note,
            "units": {
                "a_w": "m/s² (translation), rad/s² (rotation); a_v in m/s²",
                "vdv": "m/s^1.75 (rad/s^1.75 for rotation)",
                "msdv": "m/s^1.5",
                "annoyance_rate": "fraction 0..1",
            },
            "passengers": {name: p.to_dict() for name, p in self.passengers.items()},
        }

    def to_markdown(self) -> str:
        lines = [
            f"Comfort evaluation: {len(self.passengers)} passenger(s), {self.duration_s:g} s at "
            f"{self.fs:g} Hz, "
            f"methods {', '.join(self.methods)}; running r.m.s. {self.running}, τ = {self.tau:g} s.",
            "",
            "| passenger | method | a_v (m/s²) | reactions (ISO 2631-1 Annex C) | annoyance (%) | VDV total "
            "(m/s^1.75) | max crest factor |",
            "|---|---|---|---|---|---|---|",
        ]
        for name, p in self.passengers.items():
            for m, r in p.results.items():
                flag = f" > {CREST_FACTOR_LIMIT:g}: use VDV/MTVV" if r.crest_flag else ""
                lines.append(
                    f"| {name} | {m} | {r.a_v:.4f} | {'; '.join(r.reactions)} | "
                    f"{100 * r.annoyance_rate:.2f} | "
                    f"{r.vdv_total:.4f} | {r.max_crest_factor:.2f}{flag} |"
                )
        lines += [
            "",
            "| passenger | method | axis | weighting | k | a_w | VDV | MTVV | crest factor |",
            "|---|---|---|---|---|---|---|---|---|",
        ]
        for name, p in self.passengers.items():
            for m, r in p.results.items():
                for ax, s in r.axes.items():
                    lines.append(
                        f"| {name} | {m} | {ax} | {s.weighting or 'none'} | {r.factors[ax]:.2f} | "
                        f"{s.a_w:.4f} | "
                        f"{s.vdv:.4f} | {s.mtvv:.4f} | {s.crest_factor:.2f} |"
                    )
        if self.motion_sickness_note.startswith("skipped"):
            lines += [
                "",
                f"Annex D lines skipped (motion sickness): {self.motion_sickness_note[len('skipped: ') :]}.",
            ]
        extra = [(n, p) for n, p in self.passengers.items() if p.health or p.motion_sickness]
        if extra:
            lines += [
                "",
                f"Beyond the paper (ISO 2631-1 Annex B health, Annex D motion sickness), exposure "
                f"{self.exposure_s:g} s:",
                "",
                "| passenger | A(8) (m/s²) | A(8) vs 0.43-0.87 | VDV exposure (m/s^1.75) | VDV vs 8.5-17 | "
                "MSDV_z (m/s^1.5) | may vomit (%) |",
                "|---|---|---|---|---|---|---|",
            ]
            for name, p in extra:
                h, ms = p.health, p.motion_sickness
                hcols = (
                    f"{h.a8:.4f} ({h.axis_a_w}) | {h.a8_zone} | "
                    f"{h.vdv_exposure:.4f} ({h.axis_vdv}) | {h.vdv_zone}"
                    if h
                    else "– | – | – | –"
                )
                mcols = (
                    f"{ms.msdv_exposure:.4f}{'' if ms.reliable else ' (unreliable: short signal)'} | "
                    f"{ms.vomiting_percent:.3f}"
                    if ms
                    else "– | –"
                )
                lines.append(f"| {name} | {hcols} | {mcols} |")
        return "\n".join(lines) + "\n"


def _passenger_signals(
    name: str, axes: object, fs: float, tau: float, checked: dict[int, tuple[object, np.ndarray]]
) -> dict[str, np.ndarray]:
    """One passenger's {axis: signal}, checked; ``checked``: id(array) -> (array, checked array) of the
    arrays checked so far in this evaluation (each array object is checked once)."""
    if not isinstance(axes, Mapping):
        raise ValueError(
            f"signals[{name!r}] must map axis names ({', '.join(AXES)}) to acceleration arrays; got "
            f"{type(axes).__name__} (signals is {{passenger: {{axis: array}}}})"
        )
    out: dict[str, np.ndarray] = {}
    n = None
    for axis, sig in axes.items():
        if axis not in AXES:
            raise ValueError(f"signals[{name!r}] has unknown axis {axis!r}; allowed: {', '.join(AXES)}")
        seen = checked.get(id(sig))
        if seen is not None and seen[0] is sig:
            x = seen[1]
        else:
            x = check_signal(sig, f"signals[{name!r}][{axis!r}]")
            checked[id(sig)] = (sig, x)
        if x.ndim != 1:
            raise ValueError(
                f"signals[{name!r}][{axis!r}] must be 1-D (one time history), got shape {x.shape}"
            )
        if n is not None and x.size != n:
            raise ValueError(
                f"signals[{name!r}]: all axes must have the same number of samples; {axis!r} has {x.size}, "
                f"others {n}"
            )
        n = x.size
        check_duration(x.size, fs, tau, f"signals[{name!r}][{axis!r}]", "(one running-r.m.s. time tau)")
        out[axis] = x
    return out


def evaluate(
    signals: Mapping[str, Mapping[str, object]],
    fs: float,
    methods: Iterable[str] = ("paper", "iso2631"),
    exposure_s: float | None = None,
    delta: float = DELTA,
    tau: float = 1.0,
    running: str = "linear",
    health: bool = True,
    motion_sickness: bool | None = None,
    exact: bool = False,
    threads: int = 1,
) -> ComfortReport:
    """Evaluate passenger comfort; see the module docstring. ``signals``: {passenger: {axis: array}}.

    ``methods``: names among "paper", "iso2631". ``exposure_s``: daily exposure for the health and motion
    sickness lines (default: the signal duration). ``delta``: coefficient of variation of the annoyance
    rate. ``tau``, ``running``: running r.m.s. integration time (s) and "linear" / "exponential".
    ``motion_sickness``: Annex D lines (Wf) — None (default): only for records of at least 60 s, the
    shortest that resolve Wf's 0.1-0.5 Hz band; True: always (shorter ones marked unreliable); False:
    never. The report's ``motion_sickness_note`` says which applied and why.
    ``exact``: weight each (signal, weighting) separately by overlap-save, the reference implementation;
    the default weights identical signals once, all weightings of a signal from one FFT, and computes the
    metrics of all signals together (the same numbers to ~1e-13 relative). ``threads``: workers for the
    FFTs (default 1: no thread is started).
    """
    return evaluate_many(
        [signals],
        fs,
        methods,
        exposure_s=exposure_s,
        delta=delta,
        tau=tau,
        running=running,
        health=health,
        motion_sickness=motion_sickness,
        exact=exact,
        threads=threads,
    )[0]


def evaluate_many(
    signal_sets: Iterable[Mapping[str, Mapping[str, object]]],
    fs: float,
    methods: Iterable[str] = ("paper", "iso2631"),
    exposure_s: float | None = None,
    delta: float = DELTA,
    tau: float = 1.0,
    running: str = "linear",
    health: bool = True,
    motion_sickness: bool | None = None,
    exact: bool = False,
    threads: int = 1,
) -> list[ComfortReport]:
    """``[evaluate(s, fs, ...) for s in signal_sets]``, the same reports bit for bit, with the signals of
    all the sets weighted and measured together: signals of one length are stacked across the sets (one
    FFT and one vectorised measurement per stack, not per set), which is what many short evaluations —
    the passes of a Monte Carlo campaign — spend most of their time on otherwise. Each set is its own
    evaluation (its own default exposure, its own passengers); the options are :func:`evaluate`'s and
    apply to every set. A bad set is refused before any work, the message ending "(set i)"."""
    options = _check_options(fs, methods, exposure_s, delta, tau, running, exact, threads)
    sets = list(signal_sets)
    n = len(sets)
    return _evaluate_sets(
        sets, options, [options.methods] * n, [bool(health)] * n, [motion_sickness] * n, _set_suffixes(n)
    )


def _set_suffixes(n: int) -> list[str]:
    """What a refusal of set i of n ends with: " (set i)", nothing when there is one set."""
    return [f" (set {i})" if n > 1 else "" for i in range(n)]


@dataclass(frozen=True)
class _Options:
    """:func:`evaluate_many`'s options once checked (:func:`_check_options`); units as there."""

    fs: float
    methods: list[Method]
    exposure_s: float | None
    delta: float
    tau: float
    running: str
    exact: bool
    threads: int


def _check_options(
    fs: float, methods: Iterable[str], exposure_s: float | None, delta: float, tau: float, running: str,
    exact: bool, threads: int,
) -> _Options:  # fmt: skip
    """:func:`evaluate_many`'s options checked before any work."""
    fs = check_fs(fs)
    threads = check.integer("threads", threads, lo=1)
    if isinstance(methods, str):
        methods = (methods,)
    method_objs = [get_method(m) for m in methods]
    if not method_objs:
        raise ValueError("methods must name at least one method: 'paper', 'iso2631'")
    if running not in RUNNING_METHODS:
        raise ValueError(f"running must be one of {', '.join(map(repr, RUNNING_METHODS))}; got {running!r}")
    tau = _check_tau(tau)
    _check_delta(delta)
    if exposure_s is not None:
        a8(1.0, exposure_s)  # validates the exposure before any work
    return _Options(fs, method_objs, exposure_s, delta, tau, running, bool(exact), threads)


def _evaluate_sets(
    sets: list[Mapping[str, Mapping[str, object]]],
    options: _Options,
    methods_of: list[list[Method]],
    health_of: list[bool],
    motion_sickness_of: list[bool | None],
    where_of: list[str],
    stages: list[range] | None = None,
) -> list[ComfortReport]:
    """The reports of ``sets`` under ``options`` (but its methods), set i by ``methods_of[i]``
    with its health lines when ``health_of[i]`` and its Annex D choice ``motion_sickness_of[i]``, all
    the sets' signals weighted and measured in one pool; a refusal of set i ends with ``where_of[i]``.
    ``stages``: consecutive ranges of the sets checked one after the other (default: all at once), so
    that sets standing for separate evaluations are refused in the order those would refuse them. One
    array object given for several signals (a bus's roll and pitch shared by its passengers and their
    records) is checked once."""
    o = options
    fs, exposure_s, delta, tau, running = o.fs, o.exposure_s, o.delta, o.tau, o.running
    # A passenger of set i is (i, name) below: the sets share one pool of weighting and measuring jobs.
    prepared: dict[tuple[int, str], dict[str, np.ndarray]] = {}
    durations: list[float] = [0.0] * len(sets)
    checked: dict[int, tuple[object, np.ndarray]] = {}
    ms_choice: dict[tuple[int, str], tuple[bool, str]] = {}
    jobs: dict[tuple[tuple[int, str], str, str | None], None] = {}
    # Stage by stage, everything is checked before the next stage's signals are: each stage is refused
    # as the evaluation it stands for would refuse it on its own (signals, then the Annex D choice, the
    # methods' axes and the sample rate the weightings need).
    for stage in stages if stages is not None else [range(len(sets))]:
        mine_keys: list[tuple[int, str]] = []
        for i in stage:
            signals = sets[i]
            if not isinstance(signals, Mapping) or not signals:
                what = "{passenger: {axis: acceleration array}}"
                raise ValueError(f"signals must be a non-empty mapping {what}{where_of[i]}")
            try:
                mine = {
                    str(name): _passenger_signals(str(name), axes, fs, tau, checked)
                    for name, axes in signals.items()
                }
            except ValueError as exc:
                if where_of[i]:
                    raise ValueError(f"{exc}{where_of[i]}") from None
                raise
            prepared.update(((i, name), sig) for name, sig in mine.items())
            mine_keys.extend((i, name) for name in mine)
            durations[i] = max(x.size / fs for sig in mine.values() for x in sig.values())
        # Annex D per passenger, by the length of its own record.
        for key in mine_keys:
            ms_choice[key] = _motion_sickness_choice(motion_sickness_of[key[0]], _length(prepared[key], fs))
        # Every (passenger, axis, weighting) is weighted once and measured once.
        first_job = len(jobs)
        for key in mine_keys:
            sig = prepared[key]
            for m in methods_of[key[0]]:
                missing = [ax for ax in m.required if ax not in sig]
                if missing:
                    raise ValueError(
                        f"method {m.name!r} needs axes {', '.join(m.required)}; passenger {key[1]!r} lacks "
                        f"{', '.join(missing)}" + where_of[key[0]]
                    )
                for ax in sig:
                    if ax in m.weightings:
                        jobs[(key, ax, m.weightings[ax])] = None
            if health_of[key[0]]:
                for ax in ("x", "y", "z"):
                    if ax in sig:
                        jobs[(key, ax, "Wd" if ax != "z" else "Wk")] = None
            if ms_choice[key][0] and "z" in sig:
                jobs[(key, "z", "Wf")] = None
        for w in dict.fromkeys(w for _, _, w in list(jobs)[first_job:] if w is not None):
            check_rate(fs, w)
    if not sets:
        return []
    exposures = [d if exposure_s is None else float(exposure_s) for d in durations]

    run = run_exact if options.exact else run_fast
    done = run(list(jobs), prepared, fs, tau, running, options.threads)  # type: ignore[arg-type]

    def total(key: tuple[int, str], m: Method) -> float:
        sig = prepared[key]
        terms = [(m.factor(ax) * done[(key, ax, w)].a_w) ** 2 for ax, w in m.weightings.items() if ax in sig]  # type: ignore[union-attr,index]
        return float(np.sqrt(sum(terms)))

    a_vs = {(key, m.name): total(key, m) for key in prepared for m in methods_of[key[0]]}
    # One vectorised call for all the annoyance rates (its scalar overhead dominates otherwise).
    annoyance = dict(zip(a_vs, map(float, annoyance_rate(np.array(list(a_vs.values())), delta)), strict=True))
    passengers: list[dict[str, PassengerReport]] = [{} for _ in sets]
    for key, sig in prepared.items():
        i, name = key
        results: dict[str, MethodResult] = {}
        for m in methods_of[i]:
            axes = {ax: done[(key, ax, m.weightings[ax])] for ax in sig if ax in m.weightings}  # type: ignore[index]
            factors = {ax: m.factor(ax) for ax in axes}
            a_v = a_vs[(key, m.name)]
            vdv_total = float(sum((factors[ax] * s.vdv) ** 4 for ax, s in axes.items()) ** 0.25)  # type: ignore[union-attr]
            results[m.name] = MethodResult(
                method=m.name,
                description=m.description,
                factor_set=m.factor_set,
                axes=axes,  # type: ignore[arg-type]
                factors=factors,
                a_v=a_v,
                vdv_total=vdv_total,
                reactions=reactions(a_v),  # type: ignore[arg-type]
                annoyance_rate=annoyance[(key, m.name)],
                delta=float(delta),
                ignored_axes=[ax for ax in sig if ax not in m.weightings],
            )
        h = None
        seat = [ax for ax in ("x", "y", "z") if ax in sig]
        if health_of[i] and seat:
            hm = {ax: done[(key, ax, "Wd" if ax != "z" else "Wk")] for ax in seat}  # type: ignore[index]
            h = health_assessment(
                {ax: s.a_w for ax, s in hm.items()},  # type: ignore[union-attr]
                {ax: s.vdv for ax, s in hm.items()},  # type: ignore[union-attr]
                sig[seat[0]].size / fs,
                exposures[i],
            )
        ms = None
        if ms_choice[key][0] and "z" in sig:
            ms = _motion_sickness(done[(key, "z", "Wf")], fs, exposures[i])  # type: ignore[arg-type,index]
        passengers[i][name] = PassengerReport(
            name=name,
            results=results,
            health=h,
            motion_sickness=ms,
            duration_s=_length(sig, fs),
            motion_sickness_note=ms_choice[key][1],
        )
    reports = []
    for i, mine in enumerate(passengers):
        notes = sorted({p.motion_sickness_note for p in mine.values()})
        reports.append(
            ComfortReport(
                fs=fs,
                duration_s=durations[i],
                exposure_s=exposures[i],
                methods=tuple(m.name for m in methods_of[i]),
                tau=tau,
                running=running,
                passengers=mine,
                motion_sickness_note=notes[0] if len(notes) == 1 else "per passenger: " + " | ".join(notes),
            )
        )
    return reports


def _length(sig: dict[str, np.ndarray], fs: float) -> float:
    """Duration (s) of one passenger's record (all its axes have the same length)."""
    return next(iter(sig.values())).size / fs


def _motion_sickness_choice(asked: object, duration: float) -> tuple[bool, str]:
    """Whether the Annex D lines are computed, and the sentence that says why (or why not)."""
    if asked is not None and not isinstance(asked, (bool, np.bool_)):
        raise ValueError(f"motion_sickness must be True, False or None (automatic), got {asked!r}")
    short = duration < MSDV_MIN_DURATION
    if asked is None:
        if short:
            return False, (
                f"skipped: the record lasts {duration:g} s, shorter than the {MSDV_MIN_DURATION:g} s that "
                "resolve Wf (0.1-0.5 Hz); motion_sickness=True computes it anyway (marked unreliable)"
            )
        return True, f"computed: the record lasts {duration:g} s (>= {MSDV_MIN_DURATION:g} s)"
    if not asked:
        return False, "skipped: not asked for (motion_sickness=False)"
    if short:
        return True, (
            f"computed as asked, unreliable: the record lasts {duration:g} s, shorter than the "
            f"{MSDV_MIN_DURATION:g} s that resolve Wf (0.1-0.5 Hz)"
        )
    return True, "computed as asked"
