"""How a pavement is meshed: element sizes, presets (coarse, default, paper) and the grid lines, with
the wheel tracks on node lines."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from hbr import _validate as check

if TYPE_CHECKING:
    from hbr.pavement.data import Pavement


@dataclass(frozen=True)
class MeshSpec:
    """Element sizes dx, dy (m; must divide length and width), subdivisions ``nz`` of each layer (top
    to bottom), geometric grading ratio of the element thickness in the soil (bottom layer, growing
    downwards, >= 1), and whether grid lines are moved onto the wheel tracks. ``x_lines`` / ``y_lines``
    replace the uniform lines when given (then dx / dy are ignored)."""

    dx: float = 5.0
    dy: float = 2.5
    nz: tuple[int, ...] | None = None
    soil_grading: float = 1.0
    snap_tracks: bool = True
    x_lines: tuple[float, ...] | None = None
    y_lines: tuple[float, ...] | None = None

    #: name -> (dx, dy, sub-divisions of the soil; one element per layer above, 2 per layer in "paper"
    #: for layers >= 0.2 m), soil grading
    PRESETS = {"coarse": (5.0, 2.5, 4, 1.0), "default": (1.0, 0.75, 8, 1.0), "paper": (0.5, 0.5, 12, 1.0)}

    @classmethod
    def preset(cls, name: str, pavement: Pavement) -> MeshSpec:
        """'coarse' (tests: seconds), 'default' (minutes; 100 x 30 x 12 on the paper's road), 'paper'
        (200 x 45 x 18 on the paper's road)."""
        if name not in cls.PRESETS:
            raise ValueError(f"mesh must be a preset name {tuple(cls.PRESETS)} or a MeshSpec, got {name!r}")
        dx, dy, n_soil, grading = cls.PRESETS[name]
        above = [2 if (name == "paper" and la.thickness >= 0.2 - 1e-12) else 1 for la in pavement.layers[:-1]]
        return cls(dx, dy, (*above, n_soil), grading)

    def _nz(self, pav: Pavement) -> tuple[int, ...]:
        nz = self.nz if self.nz is not None else (1,) * (len(pav.layers) - 1) + (4,)
        if len(nz) != len(pav.layers) or not all(isinstance(n, (int, np.integer)) and n >= 1 for n in nz):
            raise ValueError(
                f"nz={nz!r}: expected {len(pav.layers)} integers >= 1 (one per layer, top to bottom)"
            )
        return tuple(int(n) for n in nz)

    def _divisions(self, size: float, extent: float, name: str, extent_name: str) -> int:
        if not (math.isfinite(size) and 0 < size <= extent):
            raise ValueError(
                f"{name}={size!r} does not fit {extent_name}={extent}: allowed 0 < {name} <= {extent}"
            )
        n = round(extent / size)
        if abs(n * size - extent) > 1e-9 * extent:
            raise ValueError(
                f"{name}={size!r} does not divide {extent_name}={extent} ({extent / size:.3f} elements); "
                f"choose {extent_name}/n, e.g. {extent / max(n, 1):.6g}"
            )
        return n

    def counts(self, pav: Pavement) -> tuple[int, int, int]:
        """(nx, ny, nz) element counts, validating the sizes first."""
        nx = len(self.x_lines) - 1 if self.x_lines else self._divisions(self.dx, pav.length, "dx", "length")
        ny = len(self.y_lines) - 1 if self.y_lines else self._divisions(self.dy, pav.width, "dy", "width")
        return nx, ny, sum(self._nz(pav))

    def grid(self, pav: Pavement):
        """Grid lines (x, y, z bottom-up), the layer of each z-cell (bottom-up, layer 0 = soil) and the
        interfaces as (z-plane index, k_s)."""
        nx, ny, _ = self.counts(pav)
        xs = (
            self._explicit(self.x_lines, pav.length, "x_lines")
            if self.x_lines
            else np.linspace(0, pav.length, nx + 1)
        )
        if self.y_lines:
            ys = self._explicit(self.y_lines, pav.width, "y_lines")
        else:
            ys = np.linspace(0, pav.width, ny + 1)
            if self.snap_tracks and pav.wheel_tracks:
                ys = self._snap(ys, pav.wheel_tracks)
        check.number("soil_grading", self.soil_grading, lo=1.0, what="a finite cell-growth ratio >= 1")
        nz = self._nz(pav)
        z = [0.0]
        cells = []  # layer index (top-down) of each cell, top-down
        for li, (la, n) in enumerate(zip(pav.layers, nz, strict=True)):
            r = self.soil_grading if li == len(pav.layers) - 1 else 1.0
            w = r ** np.arange(n)
            for t in la.thickness * w / w.sum():
                z.append(z[-1] - t)
                cells.append(li)
        z[-1] = -pav.depth
        zs = np.array(z[::-1])
        nl = len(pav.layers)
        cell_layer = [nl - 1 - c for c in cells[::-1]]  # bottom-up, layer 0 = soil
        planes = []
        below = 0
        for li in range(nl - 1, 0, -1):  # interface between layer li-1 (above) and li (below)
            below += nz[li]
            planes.append((below, pav.bonding[li - 1]))
        return np.asarray(xs, float), np.asarray(ys, float), zs, cell_layer, planes

    @staticmethod
    def _explicit(lines, extent, name):
        v = np.asarray(lines, float)
        if (
            v.ndim != 1
            or len(v) < 2
            or np.any(np.diff(v) <= 0)
            or abs(v[0]) > 1e-12
            or abs(v[-1] - extent) > 1e-9
        ):
            raise ValueError(f"{name}: expected increasing lines from 0 to {extent}, got {v[:3]}...{v[-2:]}")
        return v

    @staticmethod
    def _snap(ys: np.ndarray, tracks: Sequence[float]) -> np.ndarray:
        ys = ys.copy()
        dy = ys[1] - ys[0]
        moved = set()
        last = 0
        for t in sorted(tracks):
            # Move the nearest interior line above the last moved one onto the track; when there is none
            # within dy (two tracks of an edge lane share their nearest line on a coarse grid), insert
            # a line at the track, so every lane meshes on every preset.
            free = [i for i in range(last + 1, len(ys) - 1) if abs(ys[i] - t) <= dy]
            if free:
                m = min(free, key=lambda i: abs(ys[i] - t))
                ys[m] = t
            else:
                m = int(np.searchsorted(ys, t))
                ys = np.insert(ys, m, t)
            moved.add(m)
            last = m
        if np.any(np.diff(ys) < 0.2 * dy):
            raise ValueError(f"wheel_tracks {tuple(tracks)} too close to each other or the edge for dy={dy}")
        return ys
