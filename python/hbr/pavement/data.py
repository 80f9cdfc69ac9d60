"""The pavement as data: layers (Table 2), interlayer bonding, wheel tracks and lanes."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

from hbr import _core
from hbr import _validate as check

if TYPE_CHECKING:
    from hbr.pavement.mesh import MeshSpec
    from hbr.pavement.model import RoadModel

#: Table 2 of the paper as printed (tests check it against shared/reference/paper_tables.json).
TABLE2 = [
    {"layer": n, "thickness_m": t, "E_MPa": e, "poisson": nu, "density_kg_m3": r, "damping_ratio": 0.05}
    for n, t, e, nu, r in (
        ("upper", 0.10, 1400, 0.25, 2500),
        ("lower", 0.10, 1200, 0.25, 2500),
        ("base", 0.20, 1000, 0.25, 2400),
        ("subbase", 0.20, 900, 0.25, 2300),
        ("soil_foundation", 5.40, 40, 0.4, 1900),
    )
]

#: Interface shear stiffness (N/m³) that the rule below assigns to friction coefficient 0.5.
K_S_REFERENCE = 1.0e9


def friction_to_shear_stiffness(mu: float, k_ref: float = K_S_REFERENCE) -> float:
    """Interface shear stiffness k_s (N/m³) for the paper's interlayer friction coefficient ``mu``.

    Modelling assumption (docs/pavement.md): k_s = k_ref · mu / (1 − mu), so mu = 0 is no bond,
    mu → 1 full bond, mu = 0.5 gives k_ref (1e9 N/m³: of the order of G/h of a 0.1 m asphalt layer,
    and of interlayer shear reaction moduli usually quoted from direct shear tests, ~1e8–1e10 N/m³).
    """
    mu = check.unit_interval("mu", mu, "an interlayer friction coefficient in [0, 1]")
    k_ref = check.positive("k_ref", k_ref, "N/m^3")
    return math.inf if mu == 1.0 else k_ref * mu / (1.0 - mu)


@dataclass(frozen=True)
class Layer:
    """One pavement layer: thickness (m), Young's modulus E (Pa), Poisson's ratio nu, density rho
    (kg/m³), damping ratio zeta (fraction of critical)."""

    thickness: float
    E: float
    nu: float
    rho: float
    zeta: float = 0.05
    name: str = ""

    def __post_init__(self) -> None:
        # Python and numpy reals (np.int64(5) is a modulus); not bool, str, None, complex, NaN/inf.
        of = f" of layer {self.name!r}" if self.name else ""
        check.positive(f"thickness{of}", self.thickness, "m")
        check.positive(f"E{of}", self.E, "Pa")
        check.number(
            f"nu{of}",
            self.nu,
            lo=-1.0,
            hi=0.5,
            lo_open=True,
            hi_open=True,
            what="a Poisson's ratio in (-1, 0.5)",
        )
        check.positive(f"rho{of}", self.rho, "kg/m^3")
        check.number(f"zeta{of}", self.zeta, lo=0.0, hi=1.0, hi_open=True, what="a damping ratio in [0, 1)")

    @property
    def wave_speeds(self) -> tuple[float, float]:
        """(Vp, Vs) in m/s."""
        return _core.fe_wave_speeds(float(self.E), float(self.nu), float(self.rho))


def _bond_value(b: object, i: int) -> float:
    if b == "full" or b is None:
        return math.inf
    if b == "none":
        return 0.0
    if isinstance(b, (int, float)) and (b >= 0) and not math.isnan(b):
        return float(b)
    raise ValueError(f"bonding[{i}]={b!r}: expected 'full', 'none' or k_s >= 0 in N/m^3 (inf = full bond)")


@dataclass(frozen=True)
class Pavement:
    """Layers (top to bottom; the last is the soil foundation), plan geometry, lanes, wheel tracks and
    the bonding of each interface (k_s in N/m³ per interface, top to bottom; inf = full bond,
    0 = no bond; 'full'/'none' accepted)."""

    layers: tuple[Layer, ...]
    length: float = 100.0
    width: float = 22.5
    lanes: tuple[float, ...] = ()
    wheel_tracks: tuple[float, ...] = ()
    bonding: tuple[float, ...] | None = None
    #: Drucker–Prager strength of the soil (last layer): cohesion (Pa) and friction angle (degrees).
    soil_cohesion: float = 20.0e3
    soil_friction_angle: float = 25.0

    def __post_init__(self) -> None:
        layers = tuple(self.layers)
        if not layers or not all(isinstance(la, Layer) for la in layers):
            raise ValueError("layers: expected a non-empty sequence of Layer")
        object.__setattr__(self, "layers", layers)
        check.positive("length", self.length, "m")
        check.positive("width", self.width, "m")
        for name, ys in (("lanes", self.lanes), ("wheel_tracks", self.wheel_tracks)):
            ys = tuple(float(y) for y in ys)
            for y in ys:
                if not (0.0 < y < self.width):
                    raise ValueError(f"{name}: y={y!r} m lies outside the road (0 < y < width={self.width})")
            object.__setattr__(self, name, ys)
        n_if = len(layers) - 1
        bonding = (math.inf,) * n_if if self.bonding is None else tuple(self.bonding)
        if len(bonding) != n_if:
            raise ValueError(f"bonding: expected {n_if} values (one per interface), got {len(bonding)}")
        object.__setattr__(self, "bonding", tuple(_bond_value(b, i) for i, b in enumerate(bonding)))
        check.non_negative("soil_cohesion", self.soil_cohesion, "Pa")
        check.number(
            "soil_friction_angle",
            self.soil_friction_angle,
            lo=0.0,
            hi=90.0,
            hi_open=True,
            what="a friction angle in [0, 90) degrees",
        )

    @property
    def depth(self) -> float:
        """Total depth (m): the sum of the layer thicknesses."""
        return float(sum(la.thickness for la in self.layers))

    @classmethod
    def wang2020(cls, friction: float | None = 0.5, track_width: float = 2.0, lane: int = 3) -> Pavement:
        """The paper's road (Table 2): five layers on 100 m x 22.5 m x 6 m, six lanes of 3.75 m.

        ``friction``: the paper's interlayer friction coefficient (0.5 in its case study) mapped to k_s
        by :func:`friction_to_shear_stiffness` on every interface; None = full bond. Wheel tracks (an
        assumption, the paper gives none): lane ``lane`` (1..6, from y = 0) centre ± track_width/2.
        """
        rows = TABLE2
        layers = tuple(
            Layer(
                r["thickness_m"],
                r["E_MPa"] * 1e6,
                r["poisson"],
                r["density_kg_m3"],
                r["damping_ratio"],
                r["layer"],
            )
            for r in rows
        )
        lanes = tuple(3.75 * (i + 0.5) for i in range(6))
        check.integer("lane", lane, lo=1, hi=6)
        yc = lanes[lane - 1]
        tracks = (yc - track_width / 2, yc + track_width / 2)
        ks = math.inf if friction is None else friction_to_shear_stiffness(friction)
        return cls(layers, 100.0, 22.5, lanes, tracks, (ks,) * (len(layers) - 1))

    def with_bonding(self, bonding: float | str | Sequence[float | str]) -> Pavement:
        """A copy with another bonding (one value for every interface, or one per interface)."""
        if isinstance(bonding, (str, int, float)):
            bonding = (bonding,) * (len(self.layers) - 1)
        return replace(self, bonding=tuple(bonding))

    def rayleigh_frequencies(self) -> tuple[float, float]:
        """Default Rayleigh fit frequencies (Hz): f1 = Vs/(4H) of the soil over the whole depth (first
        shear mode of the soil column) and f2 = 20 Hz (above the bus's wheel-hop band, ~10–15 Hz)."""
        return self.layers[-1].wave_speeds[1] / (4.0 * self.depth), 20.0

    def build(self, element: str = "hex8", mesh: str | MeshSpec = "coarse", **options: object) -> RoadModel:
        """Build the FE model (:func:`hbr.pavement.model.build_road`). ``element``: 'hex8' | 'hex20';
        ``mesh``: preset name or MeshSpec. Options: ``boundary`` 'paper' (sides normal-constrained,
        bottom fixed) or 'lysmer' (sides normal-constrained with tangential dashpots, bottom free with
        dashpots ρVp normal, ρVs tangential); ``constraints`` overrides the fixed components per face,
        e.g. {'bottom': 'xyz', 'xmin': ''}; ``rayleigh_frequencies`` (f1, f2) in Hz (default
        :meth:`rayleigh_frequencies`); ``progress``: report each stage on stderr."""
        from hbr.pavement.model import build_road

        return build_road(self, element, mesh, **options)
