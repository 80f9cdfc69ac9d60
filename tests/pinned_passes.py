"""The passes whose results tests/test_pinned_passes.py pins (values recorded before a refactoring of
the core, in tests/data/pinned_passes.json). ``python tests/pinned_passes.py`` records them again — only
when a change is *meant* to change the results; ``python tests/pinned_passes.py NAME ...`` records only
the named passes and keeps the others."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

import hbr
from hbr.roughness import Profile

DATA = Path(__file__).parent / "data" / "pinned_passes.json"
ROWS = (1, 7, 100, -1)
ARRAYS = ("q", "v", "a", "contact_force", "road_deflection")


def profile(length: float, dx: float) -> Profile:
    """A rough two-track profile made of integer arithmetic only (the same bits on every machine): a
    triangular-ish sequence of ± 5 mm steps, smoothed by a 3-point average."""
    n = int(round(length / dx)) + 1
    i = np.arange(n, dtype=np.int64)
    raw = np.vstack([(i * 7919 + 13) % 1009, (i * 104729 + 7) % 1013]).astype(float)
    raw = (raw / 1000.0 - 0.5) * 0.01
    z = raw.copy()
    z[:, 1:-1] = (raw[:, :-2] + raw[:, 1:-1] + raw[:, 2:]) / 3.0
    return Profile(x=np.arange(n) * dx, z=z, dx=dx)


def cases() -> dict[str, tuple[hbr.Scenario, float]]:
    """name -> (scenario, profile length in m)."""
    return {
        "rigid": (hbr.Scenario(lead_in=5.0, distance=40.0), 60.0),
        "rigid_contact_loss": (hbr.Scenario(lead_in=5.0, distance=20.0, contact_loss=True), 40.0),
        "fe_monolithic": (hbr.Scenario(road_model="full", mesh="coarse", lead_in=2.0, distance=3.0), 120.0),
        "fe_iterative": (
            hbr.Scenario(road_model="full", mesh="coarse", lead_in=1.0, distance=2.0, coupling="iterative"),
            120.0,
        ),
        "fe_contact_loss": (
            hbr.Scenario(road_model="full", mesh="coarse", lead_in=1.0, distance=2.0, contact_loss=True),
            120.0,
        ),
    }


def run(name: str) -> hbr.Result:
    sc, length = cases()[name]
    prof = profile(length, 0.05)
    if sc.road_model == "full":
        # Road coordinates: the profile starts before the road (the approach).
        from dataclasses import replace

        prof = replace(prof, x=prof.x - 10.0)
    return hbr.simulate(sc, profile=prof)


def values(result: hbr.Result) -> dict[str, object]:
    out: dict[str, object] = {"n": len(result.t)}
    for key in ARRAYS:
        arr = np.asarray(getattr(result, key))
        out[key] = {
            "rows": {str(r): arr[r].tolist() for r in ROWS},
            "sum_sq": float(np.sum(arr * arr)),
            "scale": float(np.max(np.abs(arr))),
        }
    return out


if __name__ == "__main__":
    names = sys.argv[1:] or list(cases())
    unknown = sorted(set(names) - set(cases()))
    if unknown:
        raise SystemExit(f"unknown pinned passes {unknown}; they are {list(cases())}")
    DATA.parent.mkdir(exist_ok=True)
    kept = json.loads(DATA.read_text()) if DATA.exists() else {}
    kept.update({name: values(run(name)) for name in names})
    DATA.write_text(json.dumps({name: kept[name] for name in cases() if name in kept}, indent=1))
    print(f"wrote {', '.join(names)} to {DATA}")
