"""The result of one pass: named time histories (SI units) and what is computed from them.

:class:`Result` holds one vehicle's histories of a pass (:func:`hbr.simulation.simulate` names them) and
gives the comfort reports (``comfort()``), the flat per-passenger metrics (``metrics()``), the plain-data
summary (``summary()``), the check that it is a result (``validate()``) and persistence (``save()`` /
``Result.load()``, one .npz file).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from hbr import _validate as check
from hbr import files
from hbr.errors import ResultFileError, SimulationError

__all__ = ["Result", "MIN_EVALUATED_S", "SEAT_AXES", "HUMAN_AXES"]


@dataclass
class Result:
    """Time histories of one pass (SI units: m, rad, s, N; accelerations m/s², rad/s²).

    ``t`` (n,) s. ``body``: {"z", "pitch", "roll"} each with displacement/velocity/acceleration arrays
    under keys "q", "v", "a". ``wheels``: {contact name: {"q", "v", "a"}}. ``contact_force`` (n, 4) N
    (compressive, static + dynamic), ``roughness`` (n, 4) m and ``contact_x`` (n, 4) m under each tyre.
    ``seats`` and ``humans``: per passenger, the seat-surface vertical acceleration ("z", m/s²) and roll
    and pitch accelerations (rad/s²); the human body's vertical acceleration (its centre of mass: m0, m1,
    m2 mass-weighted, "z"). ``eval_start`` is the first sample after the lead-in.
    """

    scenario: dict
    t: np.ndarray
    dof_names: list[str]
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    contact_names: list[str]
    contact_force: np.ndarray
    road_deflection: np.ndarray
    roughness: np.ndarray
    contact_x: np.ndarray
    seats: dict[str, dict[str, np.ndarray]]
    humans: dict[str, dict[str, np.ndarray]]
    seat_positions: dict[str, dict[str, float]]
    eval_start: int
    info: dict = field(default_factory=dict)
    #: FE road: surface displacement (m, up) over time at recorded points, by name
    pavement: dict[str, np.ndarray] = field(default_factory=dict)
    #: FE road with ``simulate(..., road_snapshots=k)``: its displacement every k-th step
    #: (:class:`hbr.pavement.RoadHistory`; in memory only, not written by :meth:`save`)
    road_history: object | None = field(default=None, repr=False, compare=False)

    def __repr__(self) -> str:
        sc = self.scenario
        road = (
            f"profile {sc.get('profile_file')}" if sc.get("profile_file") else f"class {sc.get('road_class')}"
        )
        n = self.t.size
        return (
            f"Result({sc.get('road_model')} road, {road}, {sc.get('speed_kmh'):g} km/h, "
            f"load {sc.get('load')}, "
            f"{len(self.seats)} passenger(s) {list(self.seats)}, {n} samples over {self.t[-1]:.3g} s at "
            f"{self.fs:g} Hz, evaluated from {self.t[self.eval_start]:.3g} s)"
        )

    # ---- named views -----------------------------------------------------------------------

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])

    @property
    def fs(self) -> float:
        return 1.0 / self.dt

    def dof(self, name: str) -> dict[str, np.ndarray]:
        if name not in self.dof_names:
            raise ValueError(f"unknown DOF {name!r}; DOFs: {self.dof_names}")
        i = self.dof_names.index(name)
        return {"q": self.q[:, i], "v": self.v[:, i], "a": self.a[:, i]}

    @property
    def body(self) -> dict[str, dict[str, np.ndarray]]:
        return {"z": self.dof("z_b"), "pitch": self.dof("pitch"), "roll": self.dof("roll")}

    @property
    def wheels(self) -> dict[str, dict[str, np.ndarray]]:
        names = ("z_fl", "z_fr", "z_rl", "z_rr")
        return {c: self.dof(n) for c, n in zip(self.contact_names, names, strict=True)}

    def contact_lost_s(self) -> np.ndarray:
        """Per tyre: the time (s) without contact force over the whole pass.

        A tyre counts as unloaded where its force is at most 1e-9 of its mean (≈ static) force: the
        force is a difference of quantities of the static load's size, so "zero" carries round-off of
        ~1e-16 of it (a lifted tyre reads 1e-12..1e-11 N, not 0).
        """
        f = np.ascontiguousarray(self.contact_force.T)  # rows: faster reductions
        floor = 1e-9 * np.abs(f.mean(axis=1))
        return np.count_nonzero(f <= floor[:, None], axis=1) * self.dt

    def dynamic_load_coefficient(self) -> np.ndarray:
        """Per tyre: std of the contact force / its mean over the evaluation window (-)."""
        f = np.ascontiguousarray(self.contact_force[self.eval_start :].T)  # rows: ~5x faster reductions
        return f.std(axis=1) / f.mean(axis=1)

    # ---- comfort ---------------------------------------------------------------------------

    def comfort_signals(self, vertical: str) -> dict[str, dict[str, np.ndarray]]:
        """Per passenger {"z", "roll", "pitch"} over the evaluation window. ``vertical``: "human" (the
        body's centre of mass — the paper's choice) or "seat" (the seat surface — ISO 2631-1's)."""
        return _comfort_signals(
            self.seats, self.humans, self.t.size, self.eval_start, self.dt, self.scenario, vertical
        )

    def comfort(self, methods=("paper", "iso2631"), **kwargs) -> dict[str, object]:
        """Comfort reports by method (:func:`hbr.comfort.evaluate`): "paper" on the human body's vertical
        acceleration, "iso2631" on the seat surface's (where ISO 2631-1 measures); both use the seat's
        roll and pitch. Extra keyword arguments go to ``evaluate``."""
        from hbr import comfort

        if isinstance(methods, str):
            methods = (methods,)
        reports = {}
        for m in methods:
            vertical = "human" if m == "paper" else "seat"
            reports[m] = comfort.evaluate(self.comfort_signals(vertical), self.fs, methods=(m,), **kwargs)
        return reports

    def metrics(
        self, *, exact: bool = False, motion_sickness: bool | None = None, threads: int = 1
    ) -> dict[str, dict[str, float | int | bool | str]]:
        """{passenger: one flat dict of scalars}, units in the key names (:func:`hbr.comfort.metric_rows`,
        keys listed in docs/comfort.md), plus ``seat_x_m`` and ``seat_y_m`` (seat position in the body
        frame, m). The same keys for every passenger and every pass; every value finite.

        ``exact``: the reference weighting (overlap-save per signal) instead of the default (the same filter
        from one FFT per signal). ``motion_sickness``: None (default) computes the Annex D lines only for
        evaluated records of at least 60 s; True always, False never (``motion_sickness_note`` says which).
        ``threads``: FFT workers (default 1).
        """
        return _metrics_of_histories(
            self.seats,
            self.humans,
            self.seat_positions,
            self.t.size,
            self.eval_start,
            self.dt,
            self.scenario,
            exact=exact,
            motion_sickness=motion_sickness,
            threads=threads,
        )

    # ---- summary and persistence -----------------------------------------------------------

    def summary(
        self, *, exact: bool = False, motion_sickness: bool | None = None, threads: int = 1
    ) -> dict[str, object]:
        """Plain-data summary (what ``hbr run`` writes as summary.json), built from :meth:`metrics`: per
        passenger the grouped values below and the flat row itself under "metrics"."""
        rows = self.metrics(exact=exact, motion_sickness=motion_sickness, threads=threads)
        methods = ("paper", "iso2631")
        sickness = ("a_wf_m_s2", "msdv_z_m_s1_5", "msdv_z_measured_m_s1_5", "vomiting_percent")
        axes = ("z", "roll", "pitch")
        unit = {"z": "m_s2", "roll": "rad_s2", "pitch": "rad_s2"}
        passengers = []
        for name, row in rows.items():
            passengers.append(
                {
                    "name": name,
                    "seat": {"x": row["seat_x_m"], "y": row["seat_y_m"]},
                    "a_w": {m: row[f"a_w_{m}_m_s2"] for m in methods},
                    "a_w_axes": {m: {ax: row[f"a_w_{m}_{ax}_{unit[ax]}"] for ax in axes} for m in methods},
                    "annoyance_rate": {m: row[f"annoyance_{m}"] for m in methods},
                    "reactions": {m: str(row[f"reactions_{m}"]).split("; ") for m in methods},
                    "vdv": row["vdv_iso2631_m_s1_75"],
                    "mtvv": {ax: row[f"mtvv_iso2631_{ax}_{unit[ax]}"] for ax in axes},
                    "crest_factor": row["crest_factor_max_iso2631"],
                    "crest_factor_above_9": row["crest_flag_iso2631"],
                    "health": {k[len("health_") :]: v for k, v in row.items() if k.startswith("health_")},
                    "motion_sickness": {
                        "evaluated": row["motion_sickness_evaluated"],
                        "reliable": row["motion_sickness_reliable"],
                        "note": row["motion_sickness_note"],
                        **({k: row[k] for k in sickness} if row["motion_sickness_evaluated"] else {}),
                    },
                    "metrics": row,
                }
            )
        out = {
            "road_model": self.scenario["road_model"],
            "coupling": self.scenario["coupling"],
            "road_class": self.scenario["road_class"] if self.scenario.get("profile_file") is None else None,
            "speed_kmh": self.scenario["speed_kmh"],
            "dt": self.dt,
            "duration_s": float(self.t[-1]),
            "evaluated_from_s": float(self.t[self.eval_start]),
            "passengers": passengers,
            "contact_lost_s": dict(zip(self.contact_names, map(float, self.contact_lost_s()), strict=True)),
            "dynamic_load_coefficient": dict(
                zip(self.contact_names, map(float, self.dynamic_load_coefficient()), strict=True)
            ),
            "scenario": self.scenario,
            "info": self.info,
        }
        bad = _non_finite_keys(out)
        if bad:  # a summary is a table row and a JSON file: NaN is an error, never an entry
            raise SimulationError(f"the summary has non-finite values at {', '.join(bad[:5])}")
        return out

    def validate(self) -> None:
        """Check that this is a result: ``t`` uniform and increasing, every history finite, float and
        of the length of ``t``, one column per DOF / contact, the passengers' signals complete.
        Raises ``ValueError`` naming the field."""
        t = self.t
        if not (isinstance(t, np.ndarray) and t.dtype == np.float64 and t.ndim == 1 and t.size >= 2):
            raise ValueError(f"t must be a float64 array of at least 2 times, got {_describe(t)}")
        n = t.size
        names = (
            [("q", self.q, len(self.dof_names)), ("v", self.v, len(self.dof_names))]
            + [("a", self.a, len(self.dof_names))]
            + [(k, getattr(self, k), len(self.contact_names)) for k in _CONTACT_ARRAYS]
        )
        for name, arr, cols in names:
            _check_history(name, arr, (n, cols))
        for key, group, axes in (("seats", self.seats, SEAT_AXES), ("humans", self.humans, HUMAN_AXES)):
            if set(group) != set(self.seat_positions):
                raise ValueError(
                    f"{key} must name the passengers of seat_positions {sorted(self.seat_positions)}"
                )
            for pname, sig in group.items():
                if set(sig) != set(axes):
                    raise ValueError(f"{key}[{pname!r}] must hold {sorted(axes)}, got {sorted(sig)}")
                for axis, arr in sig.items():
                    _check_history(f"{key}[{pname!r}][{axis!r}]", arr, (n,))
        for pname, arr in self.pavement.items():
            _check_history(f"pavement[{pname!r}]", arr, (n,))
        if not check.all_finite(t):
            raise ValueError("t contains NaN or inf")
        dt = np.diff(t)
        # np.allclose(dt, dt[0], rtol=1e-9, atol=0) for finite dt, without its temporaries
        if not (dt[0] > 0 and float(np.max(np.abs(dt - dt[0]))) <= 1e-9 * float(dt[0])):
            raise ValueError(f"t must be uniformly increasing, got steps from {dt.min():g} to {dt.max():g} s")
        if (
            isinstance(self.eval_start, bool)
            or not isinstance(self.eval_start, int)
            or not 0 <= self.eval_start < n
        ):
            raise ValueError(
                f"eval_start must be an integer sample index in 0..{n - 1}, got {self.eval_start!r}"
            )

    def save(self, path: str | Path) -> Path:
        """Save to ``path`` (.npz: arrays, plus the scenario and metadata as JSON inside), atomically:
        an interrupted save leaves the file that was there. ``.npz`` is appended unless present."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(path.suffix + ".npz")
        arrays = {
            "t": self.t,
            "q": self.q,
            "v": self.v,
            "a": self.a,
            "contact_force": self.contact_force,
            "road_deflection": self.road_deflection,
            "roughness": self.roughness,
            "contact_x": self.contact_x,
        }
        for name in self.seats:
            check.label("passenger name", name)
            for key, arr in self.seats[name].items():
                arrays[f"seat/{name}/{key}"] = arr
            for key, arr in self.humans[name].items():
                arrays[f"human/{name}/{key}"] = arr
        for name, arr in self.pavement.items():
            check.label("pavement point name", name)
            arrays[f"pavement/{name}"] = arr
        meta = {
            "scenario": self.scenario,
            "dof_names": self.dof_names,
            "contact_names": self.contact_names,
            "seat_positions": self.seat_positions,
            "eval_start": self.eval_start,
            "info": self.info,
        }
        arrays["_meta"] = np.array(json.dumps(meta, allow_nan=False))
        return files.write_npz(path, arrays)

    @classmethod
    def load(cls, path: str | Path) -> Result:
        """Read a file written by :meth:`save` and validate it as strictly as a computed result
        (:meth:`validate`); anything wrong raises :class:`hbr.ResultFileError` naming the file."""
        path = Path(path)
        data = files.read_npz(path)

        def fail(what: str) -> ResultFileError:
            return ResultFileError(f"{str(path)!r} is not a readable hbr result file: {what}")

        missing = sorted({"_meta", "t", "q", "v", "a", *_CONTACT_ARRAYS} - set(data))
        if missing:
            raise fail(f"members {missing} are missing")
        meta_arr = data["_meta"]
        if meta_arr.dtype.kind != "U" or meta_arr.shape != ():
            raise fail(f"_meta must be a JSON string, got {_describe(meta_arr)}")
        try:
            meta = json.loads(str(meta_arr))
        except ValueError as exc:
            raise fail(f"_meta is not valid JSON ({exc})") from None
        want = {"scenario": dict, "dof_names": list, "contact_names": list, "seat_positions": dict}
        want |= {"eval_start": int, "info": dict}
        for key, kind in want.items():
            if not isinstance(meta, dict) or not isinstance(meta.get(key), kind):
                raise fail(f"_meta[{key!r}] must be a {kind.__name__}")
        if not all(isinstance(v, str) for v in meta["dof_names"] + meta["contact_names"]):
            raise fail("dof_names and contact_names must be strings")
        seats: dict[str, dict[str, np.ndarray]] = {}
        humans: dict[str, dict[str, np.ndarray]] = {}
        pavement: dict[str, np.ndarray] = {}
        for key in data:
            parts = key.split("/")
            if parts[0] in ("seat", "human") and len(parts) == 3:
                (seats if parts[0] == "seat" else humans).setdefault(parts[1], {})[parts[2]] = data[key]
            elif parts[0] == "pavement" and len(parts) == 2:
                pavement[parts[1]] = data[key]
            elif len(parts) != 1:
                raise fail(f"unexpected member {key!r}")
        res = cls(
            scenario=meta["scenario"],
            t=data["t"],
            dof_names=meta["dof_names"],
            q=data["q"],
            v=data["v"],
            a=data["a"],
            contact_names=meta["contact_names"],
            contact_force=data["contact_force"],
            road_deflection=data["road_deflection"],
            roughness=data["roughness"],
            contact_x=data["contact_x"],
            seats=seats,
            humans=humans,
            seat_positions=meta["seat_positions"],
            eval_start=meta["eval_start"],
            info=meta["info"],
            pavement=pavement,
        )
        try:
            res.validate()
        except ValueError as exc:
            raise fail(str(exc)) from None
        return res


def _comfort_signals(
    seats: dict[str, dict[str, np.ndarray]],
    humans: dict[str, dict[str, np.ndarray]],
    n: int,
    eval_start: int,
    dt: float,
    scenario: dict,
    vertical: str,
) -> dict[str, dict[str, np.ndarray]]:
    """:meth:`Result.comfort_signals` of a pass's passenger histories (``n`` samples at ``dt`` s, the
    evaluation from sample ``eval_start``; ``scenario`` as in :attr:`Result.scenario`, for the messages)."""
    if vertical not in ("human", "seat"):
        raise ValueError(f"vertical must be 'human' or 'seat', got {vertical!r}")
    if not seats:
        raise ValueError(
            "this pass carried no passengers (Scenario passengers is empty), so there is no comfort to "
            "rate; give at least one PassengerSpec in passengers"
        )
    m = n - eval_start
    if m * dt < MIN_EVALUATED_S:
        raise ValueError(
            f"the evaluated pass lasts {m * dt:.3g} s (distance {scenario.get('distance')} m at speed_kmh "
            f"{scenario.get('speed_kmh')}); comfort needs at least {MIN_EVALUATED_S:g} s (the running r.m.s. "
            "time): increase distance or lower speed_kmh"
        )
    out = {}
    for name, seat in seats.items():
        z = humans[name]["z"] if vertical == "human" else seat["z"]
        sig = {"z": z, "roll": seat["roll"], "pitch": seat["pitch"]}
        # From eval_start 0 the arrays themselves (not views): signals shared between passengers and
        # between the human and seat records stay one object, which the comfort pool checks once.
        out[name] = sig if eval_start == 0 else {ax: x[eval_start:] for ax, x in sig.items()}
    return out


def _metrics_of_histories(
    seats: dict[str, dict[str, np.ndarray]],
    humans: dict[str, dict[str, np.ndarray]],
    seat_positions: dict[str, dict[str, float]],
    n: int,
    eval_start: int,
    dt: float,
    scenario: dict,
    *,
    exact: bool = False,
    motion_sickness: bool | None = None,
    threads: int = 1,
) -> dict[str, dict[str, float | int | bool | str]]:
    """:meth:`Result.metrics` of a pass's passenger histories (arguments as in :func:`_comfort_signals`):
    what a Result with these histories returns, for callers that keep no whole Result."""
    args = (seats, humans, seat_positions, n, eval_start, dt, scenario)
    (rows,) = _metrics_of_many_histories(
        [args], exact=exact, motion_sickness=motion_sickness, threads=threads
    )
    return rows


def _metrics_of_many_histories(
    passes: list[tuple], *, exact: bool = False, motion_sickness: bool | None = None, threads: int = 1
) -> list[dict[str, dict[str, float | int | bool | str]]]:
    """``[_metrics_of_histories(*p, ...) for p in passes]``, bit for bit, the comfort of all the passes
    (sampled at one dt) weighted and measured together (:func:`hbr.comfort.metric_rows_many`): what a
    Monte Carlo batch keeps of its passes (:func:`hbr.simulation.batch_metrics`)."""
    from hbr import comfort

    if not passes:
        return []
    dts = {p[5] for p in passes}
    if len(dts) > 1:
        raise ValueError(f"the passes are sampled at different dt ({sorted(dts)} s)")
    (dt,) = dts
    records = []
    for seats, humans, _, n, eval_start, p_dt, scenario in passes:
        args = (seats, humans, n, eval_start, p_dt, scenario)
        records.append((_comfort_signals(*args, "human"), _comfort_signals(*args, "seat")))
    rows_of = comfort.metric_rows_many(
        records, 1.0 / dt, exact=exact, motion_sickness=motion_sickness, threads=threads
    )
    out = []
    for (_, _, seat_positions, *_), rows in zip(passes, rows_of, strict=True):
        one: dict[str, dict[str, float | int | bool | str]] = {}
        for name, row in rows.items():
            pos = seat_positions[name]
            one[name] = {"seat_x_m": float(pos["x"]), "seat_y_m": float(pos["y"]), **row}
        out.append(one)
    return out


#: Shortest evaluated pass (s) the comfort methods take: one running r.m.s. time (ISO 2631-1 §6.3.1).
MIN_EVALUATED_S = 1.0
#: The (n, contacts) histories of a Result.
_CONTACT_ARRAYS = ("contact_force", "road_deflection", "roughness", "contact_x")
SEAT_AXES = ("z", "roll", "pitch")
HUMAN_AXES = ("z", "z1", "z2")


def _all_finite(value: object) -> bool:
    """No NaN/inf float in nested dicts and lists (the fast test: no paths formed)."""
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, float):  # numpy's float64 is a float
            if not math.isfinite(v):
                return False
        elif isinstance(v, dict):
            stack.extend(v.values())
        elif isinstance(v, list | tuple):
            stack.extend(v)
        elif isinstance(v, np.floating) and not np.isfinite(v):
            return False
    return True


def _non_finite_keys(value: object, where: str = "") -> list[str]:
    """Paths (``passengers[0].a_w.paper``) of the NaN/inf floats in nested dicts and lists."""
    if not where and _all_finite(value):
        return []
    if isinstance(value, dict):
        return [p for k, v in value.items() for p in _non_finite_keys(v, f"{where}.{k}" if where else str(k))]
    if isinstance(value, list | tuple):
        return [p for i, v in enumerate(value) for p in _non_finite_keys(v, f"{where}[{i}]")]
    if isinstance(value, float | np.floating) and not np.isfinite(value):
        return [where]
    return []


def _describe(arr: object) -> str:
    if isinstance(arr, np.ndarray):
        return f"shape {arr.shape}, dtype {arr.dtype}"
    return type(arr).__name__


def _check_history(name: str, arr: object, shape: tuple[int, ...]) -> None:
    if not (isinstance(arr, np.ndarray) and arr.dtype == np.float64 and arr.shape == shape):
        raise ValueError(f"{name} must be a float64 array of shape {shape}, got {_describe(arr)}")
    if not check.all_finite(arr):
        raise ValueError(f"{name} contains {int(np.sum(~np.isfinite(arr)))} NaN or inf value(s)")
