"""A scenario: everything one simulation needs, validated before any work starts, readable from TOML.

The default scenario is the paper's case study: road class B, 36 km/h, the IK-301 bus at full load
(15.89 t) with three passengers in the front, middle and rear rows, 100 m of evaluated road.
See ``examples/paper_case.toml`` for a commented file.
"""

from __future__ import annotations

import copy
import json
import sys
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from hbr import _validate as check
from hbr.vehicle import PAPER_ROWS, Bus, Passenger, Seat
from hbr.vehicle.bus import load_mass

__all__ = ["ROAD_MODELS", "COUPLINGS", "MESHES", "PassengerSpec", "Scenario"]

#: Road models hbr knows: "rigid" (the profile is the road), "full" (the 3D FE pavement of
#: hbr.pavement, coupled through moving contacts), "reduced" (the same FE road on a basis of
#: load-dependent Ritz vectors, built once and cached; docs/reduced.md).
ROAD_MODELS = ("rigid", "full", "reduced")
COUPLINGS = ("monolithic", "iterative")
MESHES = ("coarse", "default", "paper")
#: How vehicles meet the FE road: start on it in static equilibrium with the road preloaded, or start on
#: the rigid approach and drive onto it (the static load then arrives with the wheel).
ENTRIES = ("preloaded", "approach")
ROAD_CLASSES = tuple("ABCDEFGH")


@dataclass(frozen=True)
class PassengerSpec:
    """A passenger on a seat: ``x`` ahead of the CG (m), ``y`` left of the centre line (m). Human
    parameters default to the paper's 2-DOF model (kg, N/m, N·s/m)."""

    name: str
    x: float
    y: float = -0.45
    # The paper's values, taken from Passenger's defaults (one source).
    m0: float = Passenger.m0
    m1: float = Passenger.m1
    k1: float = Passenger.k1
    c1: float = Passenger.c1
    m2: float = Passenger.m2
    k2: float = Passenger.k2
    c2: float = Passenger.c2

    def __post_init__(self) -> None:
        check.label("passenger name", self.name)
        check.number("passenger x", self.x, "m")
        check.number("passenger y", self.y, "m")

    def build(self) -> tuple[Passenger, Seat]:
        p = Passenger(self.name, self.m0, self.m1, self.k1, self.c1, self.m2, self.k2, self.c2)
        return p, Seat(self.name, float(self.x), float(self.y))

    @classmethod
    def paper_three(cls) -> tuple[PassengerSpec, ...]:
        return tuple(cls(name, x) for name, x in PAPER_ROWS.items())


#: Scenario fields that Scenario.to_dict converts itself (the others are leaf values).
_NESTED = ("passengers", "pavement_points", "seed")
_IMMUTABLE = (str, int, float, bool, type(None))


def _leaf(value: object) -> object:
    """A field value as dataclasses.asdict copies it: immutable ones as they are, others deep-copied."""
    return value if type(value) in _IMMUTABLE else copy.deepcopy(value)


@dataclass(frozen=True)
class Scenario:
    """One simulation. Units: m, s, kg; ``speed_kmh`` in km/h (the only non-SI input).

    Road: ``road_model`` ("rigid"), ``road_class`` (ISO 8608 A–H) or ``profile_file`` (CSV, see
    :func:`hbr.roughness.load_profile`), ``seed``, ``profile_method`` ("fit" | "sine"), ``profile_dx``.
    ``seed``: a non-negative integer or a numpy SeedSequence. Vehicle: ``load`` (a load-case name of
    :data:`hbr.vehicle.LOAD_CASES` or the sprung mass in kg, at least the empty bus's 11 570 kg),
    ``passengers``, ``speed_kmh``. Time: ``dt``, ``distance`` (evaluated length, m), ``lead_in`` (m
    driven before the evaluation starts, so the start transient decays). Solver: Newmark ``beta``
    (0..0.5), ``gamma`` (0.5..1), ``coupling`` ("monolithic" | "iterative", with ``eps`` and
    ``max_iter`` for the paper's iteration), ``contact_loss`` (tyres cannot pull). FE road ("full"):
    ``mesh`` preset, ``element`` ("hex8" | "hex20"), interlayer ``friction`` (0..1, the paper's
    0.1–0.9; None = full bond), ``lane`` (1..6), ``entry``
    ("preloaded" | "approach"), ``tyre_contact`` ("patch": each tyre presses on a footprint sized by the
    contact pressure, :attr:`hbr.vehicle.Bus.contact_pressure`; "point": point forces, as in the
    paper — their deflection does not converge as the mesh is refined), ``pavement_points`` ((x, y) m
    where the road's surface displacement is
    recorded over time; default the quarter points of the lane's left wheel track). Reduced road
    ("reduced"): the FE road's settings, and ``reduced_tol``, the accuracy its basis is built for (the
    a-posteriori estimate of the deflection under a moving wheel, relative r.m.s.; default 0.5 %).
    ``distance`` None means 100 m on the rigid road and as far as the FE road allows on the others.
    """

    road_model: str = "rigid"
    road_class: str = "B"
    seed: int | np.random.SeedSequence = 1
    profile_method: str = "fit"
    profile_dx: float = 0.05
    profile_file: str | None = None
    speed_kmh: float = 36.0
    load: str | float = "full-load"  # a LOAD_CASES name or kg
    passengers: tuple[PassengerSpec, ...] = field(default_factory=PassengerSpec.paper_three)
    dt: float = 1.0e-3
    distance: float | None = None
    lead_in: float = 20.0
    beta: float = 0.25
    gamma: float = 0.5
    coupling: str = "monolithic"
    mesh: str = "coarse"
    element: str = "hex8"
    friction: float | None = 0.5
    lane: int = 3
    contact_loss: bool = False
    eps: float = 0.01
    max_iter: int = 50
    entry: str = "preloaded"
    tyre_contact: str = "patch"
    pavement_points: tuple[tuple[float, float], ...] | None = None
    reduced_tol: float = 0.005

    def __post_init__(self) -> None:
        if self.pavement_points is not None:  # TOML and JSON give lists
            pts = check.finite_array(
                "pavement_points", self.pavement_points, "m", shape=(None, 2), min_size=2
            )
            object.__setattr__(self, "pavement_points", tuple((float(x), float(y)) for x, y in pts))
        if isinstance(self.passengers, list):  # TOML and JSON give lists
            object.__setattr__(self, "passengers", tuple(self.passengers))
        if isinstance(self.seed, dict) and set(self.seed) == {"entropy", "spawn_key"}:  # to_dict's form
            ss = np.random.SeedSequence(self.seed["entropy"], spawn_key=tuple(self.seed["spawn_key"]))
            object.__setattr__(self, "seed", ss)
        self.validate()

    def __repr__(self) -> str:
        """The fields that differ from the default scenario (the paper's case study)."""

        def text(value: object) -> str:
            if isinstance(value, np.random.SeedSequence):
                return f"SeedSequence({value.entropy}, spawn_key={value.spawn_key})"
            return repr(value)

        changed = [
            f"{f.name}={text(getattr(self, f.name))}"
            for f in fields(self)
            if f.name != "passengers" and _differs(getattr(self, f.name), _DEFAULTS[f.name])
        ]
        if self.passengers != PassengerSpec.paper_three():
            changed.append(f"passengers={[p.name for p in self.passengers]}")
        return f"Scenario({', '.join(changed)})"

    # ---- validation ---------------------------------------------------------------------------

    def validate(self) -> None:
        """Check every field; raise ValueError naming the field, its value and what is allowed."""
        check.choice("road_model", self.road_model, ROAD_MODELS)
        if self.profile_file is None:
            check.choice("road_class", self.road_class, ROAD_CLASSES)
        elif not isinstance(self.profile_file, str | Path) or not str(self.profile_file):
            raise ValueError(f"profile_file must be a path to a profile CSV file, got {self.profile_file!r}")
        elif not Path(self.profile_file).is_file():
            raise ValueError(f"profile_file {str(self.profile_file)!r} does not exist (or is not a file)")
        check.seed("seed", self.seed)
        check.choice("profile_method", self.profile_method, ("fit", "sine"))
        check.positive("profile_dx", self.profile_dx, "m")
        if self.profile_file is None:
            from hbr.roughness import BAND

            # The synthesised profile must resolve the ISO 8608 band up to n_max (Nyquist).
            dx_max = 1.0 / (2.0 * BAND[1])
            if not self.profile_dx < dx_max:
                raise ValueError(
                    f"profile_dx = {self.profile_dx:g} m is too coarse for the ISO 8608 roughness band, "
                    f"which reaches {BAND[1]:g} cycles/m: need profile_dx < {dx_max:.4g} m (default 0.05)"
                )
        check.positive("speed_kmh", self.speed_kmh, "km/h")
        load_mass(self.load)
        check.positive("dt", self.dt, "s")
        if self.distance is not None:
            check.positive("distance", self.distance, "m")
        check.non_negative("lead_in", self.lead_in, "m")
        # Outside these the pass is wrong without failing: beta = 100 damps a_w a hundredfold. Below
        # beta = (gamma + 1/2)^2/4 Newmark is only conditionally stable; the core reports divergence.
        check.number(
            "gamma", self.gamma, lo=0.5, hi=1.0, what="a Newmark gamma in [0.5, 1] (0.5: no damping)"
        )
        check.number(
            "beta", self.beta, lo=0.0, hi=0.5, what="a Newmark beta in [0, 0.5] (0.25: average acceleration)"
        )
        if self.friction is not None:
            check.unit_interval(
                "friction", self.friction, "an interlayer friction coefficient in [0, 1] or None (full bond)"
            )
        check.integer("lane", self.lane, lo=1, hi=6)
        check.boolean("contact_loss", self.contact_loss)
        check.positive("eps", self.eps, "(relative)")
        check.integer("max_iter", self.max_iter, lo=1)
        check.choice("coupling", self.coupling, COUPLINGS)
        check.choice("entry", self.entry, ENTRIES)
        check.choice("tyre_contact", self.tyre_contact, ("patch", "point"))
        check.choice("mesh", self.mesh, MESHES)
        check.number(
            "reduced_tol",
            self.reduced_tol,
            lo=1e-5,
            hi=0.2,
            what="a relative accuracy between 1e-5 and 0.2 (default 0.005)",
        )
        check.choice("element", self.element, ("hex8", "hex20"))
        if not isinstance(self.passengers, tuple) or not all(
            isinstance(p, PassengerSpec) for p in self.passengers
        ):
            raise ValueError(f"passengers must be a tuple of PassengerSpec, got {self.passengers!r}")
        names = [p.name for p in self.passengers]
        if len(set(names)) != len(names):
            raise ValueError(f"passenger names must be unique, got {names}")

    # ---- derived ------------------------------------------------------------------------------

    @property
    def speed(self) -> float:
        """Speed in m/s."""
        return self.speed_kmh / 3.6

    #: Evaluated distance on the rigid road when ``distance`` is not given (m): the paper's 100 m road.
    RIGID_DISTANCE = 100.0

    def evaluated_distance(self, available: float | None = None) -> float:
        """The evaluated distance (m): ``distance``, or when None, 100 m on the rigid road and all the FE
        road allows (``available``: what is left after the lead-in) on the full road."""
        if self.distance is not None:
            return float(self.distance)
        if self.road_model == "rigid" or available is None:
            return self.RIGID_DISTANCE
        return float(available)

    def bus(self) -> Bus:
        seated = tuple(p.build() for p in self.passengers)
        point = {"contact_pressure": 0.0} if self.tyre_contact == "point" else {}
        return Bus.ik301(self.load, passengers=None, **point).with_passengers(*seated)

    # ---- I/O ----------------------------------------------------------------------------------

    def with_overrides(self, **changes: object) -> Scenario:
        """A copy with the given fields changed and validated. None is a value like any other
        (``friction=None``: full bond; ``distance=None``: the default distance)."""
        known = {f.name for f in fields(self)}
        unknown = sorted(set(changes) - known)
        if unknown:
            raise ValueError(f"unknown scenario field(s) {unknown}; allowed: {', '.join(sorted(known))}")
        return replace(self, **changes)

    def to_dict(self) -> dict[str, object]:
        """Plain, JSON-safe data that :meth:`from_dict` reads back (a SeedSequence seed becomes
        ``{"entropy": ..., "spawn_key": [...]}``)."""
        # What dataclasses.asdict gives, without its recursive deep copy of every immutable leaf (every
        # pass's Result holds its scenario's dict: asdict was a visible part of a campaign run's cost).
        d = {f.name: _leaf(getattr(self, f.name)) for f in fields(self) if f.name not in _NESTED}
        d["passengers"] = [{f.name: _leaf(getattr(p, f.name)) for f in fields(p)} for p in self.passengers]
        pts = self.pavement_points
        d["pavement_points"] = None if pts is None else tuple(tuple(_leaf(v) for v in pt) for pt in pts)
        if isinstance(self.seed, np.random.SeedSequence):
            d["seed"] = {"entropy": self.seed.entropy, "spawn_key": list(self.seed.spawn_key)}
        else:
            d["seed"] = _leaf(self.seed)
        return {f.name: d[f.name] for f in fields(self)}  # in field order, as asdict

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> Scenario:
        """From a flat dict of fields, or the sectioned TOML layout ([road], [vehicle], [simulation],
        [[passengers]]). Unknown keys are refused."""
        flat: dict[str, object] = {}
        sections = _section_keys()
        known = {f.name for f in fields(cls)}
        for key, value in data.items():
            if key in sections:
                if not isinstance(value, dict):
                    raise ValueError(f"[{key}] must be a table")
                for k, v in value.items():
                    if k not in sections[key]:
                        raise ValueError(f"unknown key {k!r} in [{key}]; allowed: {', '.join(sections[key])}")
                    name = sections[key][k]
                    if name in flat:
                        raise ValueError(f"[{key}] sets {name} twice (as {k!r} and under another name)")
                    flat[name] = v
            elif key == "passengers":
                if not isinstance(value, list):
                    raise ValueError("passengers must be a list of tables ([[passengers]])")
                specs = []
                pkeys = {f.name for f in fields(PassengerSpec)}
                for i, p in enumerate(value):
                    if not isinstance(p, dict):
                        raise ValueError(f"passengers[{i}] must be a table")
                    p = dict(p)
                    if "row" in p:
                        row = p.pop("row")
                        if row not in PAPER_ROWS:
                            raise ValueError(
                                f"passengers[{i}].row must be one of {list(PAPER_ROWS)}, got {row!r}"
                            )
                        p.setdefault("x", PAPER_ROWS[row])
                        p.setdefault("name", row)
                    bad = set(p) - pkeys
                    if bad:
                        raise ValueError(
                            f"unknown key(s) {sorted(bad)} in passengers[{i}]; allowed: {sorted(pkeys)}"
                        )
                    if "name" not in p or "x" not in p:
                        raise ValueError(f"passengers[{i}] needs 'name' and 'x' (or 'row')")
                    specs.append(PassengerSpec(**p))
                flat["passengers"] = tuple(specs)
            elif key in known:
                if key in flat:
                    raise ValueError(f"{key} is set twice (at the top and in a section)")
                flat[key] = value
            else:
                raise ValueError(
                    f"unknown scenario key {key!r}; allowed sections: road, vehicle, simulation, passengers"
                )
        if flat.get("friction") == FULL_BOND:  # TOML has no None
            flat["friction"] = None
        return cls(**flat)  # type: ignore[arg-type]

    @classmethod
    def from_toml(cls, path: str | Path) -> Scenario:
        return cls.from_dict(read_toml(path))

    def to_toml(self) -> str:
        """Every field as a sectioned TOML file that :meth:`from_toml` reads back to an equal scenario
        (``hbr run --print-config``). A relative ``profile_file`` is written absolute; ``friction = None``
        as ``"full-bond"``; None ``distance`` and ``pavement_points`` are left out (their defaults)."""
        d = self.to_dict()
        if self.profile_file is not None:
            d["profile_file"] = str(Path(self.profile_file).resolve())
        if d["friction"] is None:
            d["friction"] = FULL_BOND
        lines = [
            "# hbr scenario (hbr run --print-config); every key is documented in examples/paper_case.toml"
        ]
        for section, keys in SECTIONS.items():
            lines += ["", f"[{section}]"]
            for key, name in keys.items():
                if d.get(name) is not None:
                    lines.append(f"{key} = {_toml_value(d[name])}")
                elif name == "distance":
                    lines.append("# distance: not set (100 m on the rigid road, all the FE road allows)")
        for p in d["passengers"]:
            lines += ["", "[[passengers]]"] + [f"{k} = {_toml_value(v)}" for k, v in p.items()]
        return "\n".join(lines) + "\n"


def _toml_value(value: object) -> str:
    """A TOML literal of a scenario value (str, bool, int, float, list, {entropy, spawn_key} seed)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(value, int | float | np.integer | np.floating):
        return repr(value.item() if isinstance(value, np.generic) else value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + " }"
    raise TypeError(f"no TOML form for {value!r}")


#: Default value of each plain Scenario field (for its short repr).
_DEFAULTS = {f.name: f.default for f in fields(Scenario)}


def _differs(value: object, default: object) -> bool:
    if isinstance(value, np.random.SeedSequence) or type(value) is not type(default):
        return True
    return value != default


#: ``friction`` in TOML for a fully bonded pavement (None in Python).
FULL_BOND = "full-bond"
#: The sections of a scenario file: {section: {TOML key: Scenario field}}. The first key of a field is
#: its short TOML name; the field's own name is accepted too (one name everywhere, README).
SECTIONS: dict[str, dict[str, str]] = {
    "road": {
        "model": "road_model",
        "class": "road_class",
        "seed": "seed",
        "method": "profile_method",
        "dx": "profile_dx",
        "profile": "profile_file",
        "mesh": "mesh",
        "element": "element",
        "friction": "friction",
        "lane": "lane",
        "entry": "entry",
        "pavement_points": "pavement_points",
        "reduced_tol": "reduced_tol",
    },
    "vehicle": {"load": "load", "speed_kmh": "speed_kmh", "tyre_contact": "tyre_contact"},
    "simulation": {
        "dt": "dt",
        "distance": "distance",
        "lead_in": "lead_in",
        "beta": "beta",
        "gamma": "gamma",
        "coupling": "coupling",
        "contact_loss": "contact_loss",
        "eps": "eps",
        "max_iter": "max_iter",
    },
}


def _section_keys() -> dict[str, dict[str, str]]:
    """SECTIONS with each field's own name (and ``speed`` for ``speed_kmh``) as aliases."""
    out = {}
    for section, keys in SECTIONS.items():
        out[section] = {**keys, **{name: name for name in keys.values()}}
    out["vehicle"]["speed"] = "speed_kmh"
    return out


def read_toml(path: str | Path, what: str = "scenario") -> dict[str, object]:
    """The tables of a scenario (or ``what``) file, with a relative ``[road] profile`` resolved against
    the file's directory."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what} file {str(path)!r} does not exist")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ValueError(
            f"{what} file {str(path)!r} is not UTF-8 text (TOML must be): byte {exc.start} is "
            f"0x{exc.object[exc.start]:02x}"
        ) from None
    except OSError as exc:
        raise ValueError(f"{what} file {str(path)!r} cannot be read: {exc.strerror}") from None
    except RecursionError:
        raise ValueError(f"{what} file {str(path)!r} nests tables or arrays too deeply") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"{what} file {str(path)!r} is not valid TOML: {exc}") from None
    road = data.get("road", {})
    profile = road.get("profile") if isinstance(road, dict) else None
    if profile is not None and not isinstance(profile, str):
        raise ValueError(f"[road] profile in {str(path)!r} must be a path (a string), got {profile!r}")
    if isinstance(profile, str) and not Path(profile).is_absolute():
        road["profile"] = str(path.parent / road["profile"])
    return data
