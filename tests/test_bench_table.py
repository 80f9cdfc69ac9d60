"""benches/table.py: README.md's benchmark table is what the script makes of the committed runner JSON
in benches/results/ (no hand-copied numbers), and the script's formatting rules."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _table_module():
    spec = importlib.util.spec_from_file_location("bench_table", ROOT / "benches" / "table.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_readme_table_equals_the_table_generated_from_the_committed_json():
    table = _table_module()
    readme = (ROOT / "README.md").read_text()
    assert table.render(readme, table.table()) == readme, "run: python benches/table.py"
    assert table.main(["--check"]) == 0


def test_each_entry_comes_from_the_newest_file_holding_it(tmp_path):
    table = _table_module()
    machine = {"cpu": "test cpu", "cores": 2, "read_bandwidth_GBps": 9.5, "load_average": [3.0, 2.0, 1.0]}

    def write(name, results):
        (tmp_path / name).write_text(json.dumps({"machine": machine, "quick": False, "results": results}))

    write("a_2026-01-01_quiet.json", {"x": {"value": 2.0, "unit": "x", "min": 1.5, "max": 3.0, "wall_s": 4}})
    write(
        "a_2026-02-01_contended.json",
        {
            "x": {"value": 1234.5, "unit": "x", "min": 1000.0, "max": 2000.0, "meaning": "m (target >= 3)"},
            "y": {"value": None, "missing": ["peerlib"], "wall_s": 1},
            "z": {
                "value": 0.5,
                "unit": "s",
                "t": {"median": 0.5, "min": 0.4, "max": 0.7},
                "meaning": "; target < 1 s",
            },
        },
    )
    text = table.table(tmp_path)
    assert "| `x` | >= 3 | 1 234× (1 000–2 000) | `a_2026-02-01_contended.json` |" in text
    assert "| `y` |  | peer not installed: peerlib |" in text
    assert "| `z` | < 1 s | 0.5 s (0.4–0.7) |" in text
    assert "test cpu, 2 cores, read bandwidth 9.5 GB/s, load average 3.0 at the start" in text
    # A --quick run, however new, does not stand in for an entry a full-mode run measured.
    (tmp_path / "a_2026-03-01_quiet_quick.json").write_text(
        json.dumps({"machine": machine, "quick": True, "results": {"x": {"value": 9.0}, "w": {"value": 7.0}}})
    )
    text = table.table(tmp_path)
    assert "`a_2026-02-01_contended.json` |" in text.split("| `x` |")[1].splitlines()[0]
    assert "| `w` |  | 7 | `a_2026-03-01_quiet_quick.json` |" in text
    with pytest.raises(ValueError, match="lacks the markers"):
        table.render("no markers here", text)


def _row_of_runs(tmp_path, entry: str, runs: tuple[tuple[str, float], ...]) -> str:
    """The table row of ``entry`` when each (file name, value) of ``runs`` is a full-mode results file."""
    table = _table_module()
    machine = {"cpu": "c", "cores": 2, "read_bandwidth_GBps": 1.0}
    for name, value in runs:
        results = {entry: {"value": value, "unit": "x"}}
        (tmp_path / name).write_text(json.dumps({"machine": machine, "quick": False, "results": results}))
    return table.table(tmp_path).split(f"| `{entry}` |")[1].splitlines()[0]


def test_the_newest_run_wins_whatever_its_file_is_named(tmp_path):
    """Files are ordered by the date in their name, not alphabetically: an entry measured again by
    another runner invocation ("coupled_..." sorts before "fe_step_...") shows its newer value."""
    runs = (("fe_step_2026-01-01_quiet_full.json", 1.13), ("coupled_2026-02-01_quiet_full.json", 1.25))
    row = _row_of_runs(tmp_path, "coupled_step_vs_solve", runs)
    assert "1.25×" in row and "coupled_2026-02-01_quiet_full.json" in row


def test_a_later_session_suffix_wins_on_the_same_day(tmp_path):
    """Same date: "_s10" is newer than "_s9b" and "_s8" (numbers compared as numbers, not as text)."""
    runs = (
        ("rigid_2026-03-01_quiet_s10.json", 3.5),
        ("rigid_2026-03-01_quiet_s9b.json", 2.5),
        ("rigid_2026-03-01_quiet_s8.json", 1.5),
        ("rigid_2026-03-01_quiet.json", 0.5),
    )
    row = _row_of_runs(tmp_path, "mc_rigid_vs_numpy_batched", runs)
    assert "3.5×" in row and "rigid_2026-03-01_quiet_s10.json" in row
