"""A vehicle as plain data for the core (:class:`VehicleSystem`), its natural modes and time-step check."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from hbr._validate import finite_array as _finite_array
from hbr._validate import positive as _positive
from hbr.vehicle.passenger import Passenger, Seat

#: The bus's own DOFs, in the order of :meth:`Bus.system`: body bounce (m), pitch, roll (rad), wheels (m).
BUS_DOFS = ("z_b", "pitch", "roll", "z_fl", "z_fr", "z_rl", "z_rr")


#: Longest tyre footprint (m) hbr accepts along the road: real ones are 0.1–0.4 m; longer ones come from
#: a contact pressure that is far too low (1 Pa once gave footprints longer than the road).
MAX_FOOTPRINT_LENGTH = 1.0

#: (M, K, tyre stiffnesses and DOFs, dt, points per period) of the checks VehicleSystem.check_dt passed.
_DT_PASSED: set[tuple] = set()

#: The arrays (and the pressure) the vehicle-only part of VehicleSystem.core_dict comes from.
_CORE_FIELDS = (
    "M",
    "C",
    "K",
    "gravity",
    "contact_dof",
    "contact_k",
    "contact_c",
    "contact_x",
    "contact_y",
    "contact_track",
    "contact_tyres",
    "contact_tyre_width",
    "contact_tyre_spacing",
    "contact_pressure",
)

#: The vehicle-only part of VehicleSystem.core_dict (matrices, contacts, static tyre forces, footprints)
#: by the content of _CORE_FIELDS: every run of a campaign drives the same vehicle, and forming it costs
#: ~0.2 ms a call (a static solve and the footprints' checks), a tenth of a rigid-road pass.
_CORE_STATIC: dict[tuple, dict[str, object]] = {}


def _content(v) -> object:
    """A hashable value that changes with ``v``'s content (an array's type, shape and bytes)."""
    if v is None or isinstance(v, float | int):
        return v
    a = v if isinstance(v, np.ndarray) else np.asarray(v)
    return (a.dtype.char, a.shape, a.tobytes())


@dataclass(frozen=True)
class Mode:
    """An undamped natural mode: frequency (Hz), modal damping ratio estimate φᵀCφ / (2ωφᵀMφ), label
    (which DOF group holds most kinetic energy) and the mass-normalised shape."""

    frequency_hz: float
    damping_ratio: float
    label: str
    shape: np.ndarray

    def as_dict(self) -> dict[str, object]:
        return {
            "frequency_hz": self.frequency_hz,
            "damping_ratio": self.damping_ratio,
            "label": self.label,
            "shape": [float(v) for v in self.shape],
        }


@dataclass(frozen=True)
class VehicleSystem:
    """A vehicle as plain data for the core: matrices (n × n, without tyres), gravity loads, contacts
    and output points. Built by :meth:`Bus.system`; any other vehicle can be given in this form."""

    dof_names: tuple[str, ...]
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    gravity: np.ndarray
    #: per contact: DOF index, tyre k (N/m), c (N·s/m), position (x ahead of CG, y left, m), track index
    contact_names: tuple[str, ...]
    contact_dof: np.ndarray
    contact_k: np.ndarray
    contact_c: np.ndarray
    contact_x: np.ndarray
    contact_y: np.ndarray
    contact_track: np.ndarray
    #: output points: name -> row vector mapping q to the point's vertical displacement
    seat_rows: dict[str, np.ndarray] = field(default_factory=dict)
    #: tyre footprints on a flexible road: contact pressure (Pa; 0 = point contacts, as in the paper),
    #: per contact the tyres side by side, their contact width (m) and centre spacing (m)
    contact_pressure: float = 0.0
    contact_tyres: np.ndarray | None = None
    contact_tyre_width: np.ndarray | None = None
    contact_tyre_spacing: np.ndarray | None = None
    #: passengers: name -> (seat, passenger, index of m1 DOF, index of m2 DOF)
    passengers: dict[str, tuple[Seat, Passenger, int, int]] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (
            f"VehicleSystem({len(self.dof_names)} DOFs, {len(self.contact_names)} contacts "
            f"{list(self.contact_names)}, {len(self.passengers)} passenger(s) {list(self.passengers)}, "
            f"contact pressure {self.contact_pressure:g} Pa)"
        )

    @property
    def n(self) -> int:
        return len(self.dof_names)

    def with_tyres(self) -> tuple[np.ndarray, np.ndarray]:
        """K and C with the tyre springs and dampers on their wheel DOFs (as the core adds them)."""
        from hbr import _core

        return _core.vehicle_with_tyres(
            np.ascontiguousarray(self.K, float),
            np.ascontiguousarray(self.C, float),
            [int(v) for v in self.contact_dof],
            [float(v) for v in self.contact_k],
            [float(v) for v in self.contact_c],
        )

    def static_state(self) -> tuple[np.ndarray, np.ndarray]:
        """Static equilibrium on a smooth rigid road: displacements q_s (m, rad) under gravity and the
        compressive tyre forces (N), from (K + tyres)·q_s = gravity."""
        K, _ = self.with_tyres()
        qs = np.linalg.solve(K, self.gravity)
        forces = -self.contact_k * qs[self.contact_dof]
        return qs, forces

    def static_displacement(self, ground: np.ndarray) -> np.ndarray:
        """Displacement from the smooth-road equilibrium (m, rad) when the road surface under the
        contacts is at heights ``ground`` (m): (K + tyres)·q = E·(k_t ∘ ground)."""
        K, _ = self.with_tyres()
        f = np.zeros(self.n)
        nc = len(self.contact_dof)
        ground = _finite_array("ground", ground, "m", shape=(nc,))
        np.add.at(f, self.contact_dof, self.contact_k * ground)
        return np.linalg.solve(K, f)

    def modes(self) -> list[Mode]:
        """Undamped natural modes with tyres, sorted by frequency."""
        from scipy.linalg import eigh

        K, C = self.with_tyres()
        w2, phi = eigh(K, self.M)
        groups = self._dof_groups()
        bus = tuple(self.dof_names[:7]) == BUS_DOFS
        modes = []
        for i in range(len(w2)):
            v = phi[:, i]
            w = float(np.sqrt(max(w2[i], 0.0)))
            zeta = float(v @ C @ v / (2 * w)) if w > 0 else float("nan")
            energy = v * (self.M @ v)
            shares = {g: float(energy[idx].sum()) for g, idx in groups.items()}
            label = max(shares, key=shares.get)
            if bus and label == "body":
                # bounce, pitch or roll: whichever body coordinate dominates its kinetic energy
                body = {name: float(energy[j]) for j, name in enumerate(("bounce", "pitch", "roll"))}
                label = max(body, key=body.get)
            elif bus and label in ("front axle", "rear axle"):
                j = 3 if label == "front axle" else 5
                label += " hop" if v[j] * v[j + 1] > 0 else " tramp (roll)"
            modes.append(Mode(w / (2 * np.pi), zeta, label, v / np.max(np.abs(v))))
        return modes

    def _dof_groups(self) -> dict[str, list[int]]:
        """Which DOFs make up each labelled part: the bus's body and axles (:meth:`Bus.system`'s first
        seven DOFs) and passengers; any other vehicle is labelled by the DOF that dominates a mode."""
        if tuple(self.dof_names[:7]) != BUS_DOFS:
            return {name: [i] for i, name in enumerate(self.dof_names)}
        groups: dict[str, list[int]] = {"body": [0, 1, 2], "front axle": [3, 4], "rear axle": [5, 6]}
        for name, (_seat, _p, i1, i2) in self.passengers.items():
            groups[f"passenger {name} branch 1"] = [i1]
            groups[f"passenger {name} branch 2"] = [i2]
        return groups

    def check_dt(self, dt: float, points_per_period: float = 10.0) -> None:
        """Refuse a time step that cannot resolve the highest natural mode with ``points_per_period``
        steps per period (Newmark's period error is then below ~1.7 %)."""
        dt = _positive("dt", dt)
        # The highest frequency depends on M, K and the tyres only: a check passed for the same matrices
        # (every run of a campaign) is not repeated (the eigenproblem cost ~0.3 ms a run).
        key = (
            np.ascontiguousarray(self.M, float).tobytes(),
            np.ascontiguousarray(self.K, float).tobytes(),
            np.asarray(self.contact_k, float).tobytes(),
            tuple(int(v) for v in self.contact_dof),
            dt,
            float(points_per_period),
        )
        if key in _DT_PASSED:
            return
        top = max(self.modes(), key=lambda m: m.frequency_hz)
        limit = 1.0 / (points_per_period * top.frequency_hz)
        if dt > limit:
            raise ValueError(
                f"dt = {dt:g} s cannot resolve the highest mode ({top.label}, {top.frequency_hz:.2f} Hz): "
                f"need dt <= 1/({points_per_period:g}·f) = {limit:.3g} s"
            )
        if len(_DT_PASSED) >= 256:
            _DT_PASSED.clear()
        _DT_PASSED.add(key)

    def footprints(self, forces: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """Each contact's footprint (the core's ``contact_patch_*`` arrays): ``count`` tyres side by side
        at ``spacing`` (m), each a rectangle ``width`` (m) across and ``length`` (m) along the road that
        carries its share of the static force (N; default: :meth:`static_state`) at the contact
        pressure: length = P / (pressure · count · width). The footprint keeps this size during the pass
        (the linear model's contact patch). Zero pressure: points (length = width = 0)."""
        nc = len(self.contact_dof)
        if forces is None:
            forces = self.static_state()[1]
        forces = _finite_array("forces", forces, "N", shape=(nc,))
        if self.contact_pressure == 0:
            zeros = np.zeros(nc)
            return {"length": zeros, "width": zeros, "count": np.ones(nc, int), "spacing": zeros}
        count = np.ones(nc, int) if self.contact_tyres is None else np.asarray(self.contact_tyres, int)
        pressure = _positive("contact_pressure", self.contact_pressure)
        width = np.asarray(self.contact_tyre_width, float) if self.contact_tyre_width is not None else None
        if width is None or width.shape != (nc,) or not np.all(width > 0):
            raise ValueError(
                f"contact_tyre_width must give a positive width (m) for each of the {nc} contacts when "
                f"contact_pressure > 0, got {self.contact_tyre_width!r}"
            )
        spacing = np.zeros(nc)
        if self.contact_tyre_spacing is not None:
            spacing = np.asarray(self.contact_tyre_spacing, float)
        if np.any(forces <= 0):
            raise ValueError(f"footprints need compressive static tyre forces, got {forces} N")
        length = forces / (pressure * count * width)
        if np.max(length) > MAX_FOOTPRINT_LENGTH:
            need = float(np.max(forces / (count * width))) / MAX_FOOTPRINT_LENGTH
            raise ValueError(
                f"contact_pressure = {pressure:g} Pa makes tyre footprints up to {np.max(length):.3g} m "
                "long; "
                f"a tyre's is at most {MAX_FOOTPRINT_LENGTH:g} m: use contact_pressure >= {need:.3g} Pa "
                "(0.7 MPa is typical) or 0 for point contacts"
            )
        return {
            "length": length,
            "width": width,
            "count": count,
            "spacing": np.where(count > 1, spacing, 0.0),
        }

    def core_dict(self, *, x0: float, speed: float, y0: float = 0.0) -> dict[str, object]:
        """The dict the core's ``simulate_pass`` takes, starting at static equilibrium at ``x0`` (m),
        ``y0`` (m) and ``speed`` (m/s). Its vehicle-only part is formed once per vehicle content (its
        arrays read-only copies, shared between calls; the lists and the dict are the caller's own)."""
        key = tuple(_content(getattr(self, name)) for name in _CORE_FIELDS)
        static = _CORE_STATIC.get(key)
        if static is None:
            static = self._core_static()
            if len(_CORE_STATIC) >= 64:
                _CORE_STATIC.clear()
            _CORE_STATIC[key] = static
        d = {k: list(v) if isinstance(v, list) else v for k, v in static.items()}
        d.update(x0=float(x0), y0=float(y0), speed=float(speed), q0=np.zeros(self.n), v0=np.zeros(self.n))
        return d

    def _core_static(self) -> dict[str, object]:
        """The vehicle-only part of :meth:`core_dict` (arrays as read-only copies)."""
        _, forces = self.static_state()
        fp = self.footprints(forces)

        def frozen(a) -> np.ndarray:
            a = np.array(a, dtype=float, order="C")
            a.setflags(write=False)
            return a

        return {
            "contact_patch_length": [float(v) for v in fp["length"]],
            "contact_patch_width": [float(v) for v in fp["width"]],
            "contact_patch_count": [int(v) for v in fp["count"]],
            "contact_patch_spacing": [float(v) for v in fp["spacing"]],
            "M": frozen(self.M),
            "C": frozen(self.C),
            "K": frozen(self.K),
            "contact_dof": [int(v) for v in self.contact_dof],
            "contact_track": [int(v) for v in self.contact_track],
            "contact_k": frozen(self.contact_k),
            "contact_c": frozen(self.contact_c),
            "contact_x": frozen(self.contact_x),
            "contact_y": frozen(self.contact_y),
            "contact_static_force": frozen(forces),
        }
