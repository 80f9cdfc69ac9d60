"""The reduced road's on-disk cache (hbr.road_cache) and ``hbr road build|list|clear``: hits, rebuilds
on a changed parameter or model version, truncated / corrupted / stale files rejected in one line and
rebuilt, two processes building the same key at once."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hbr import _core, road_cache
from hbr.cli import main
from hbr.pavement import MeshSpec, Pavement
from hbr.road_models import FeRoad, reduced_key_content, reduced_road, wheel_paths
from hbr.scenario import Scenario

#: A small mesh (10 m x 2.5 m elements): builds in well under a second.
TINY = MeshSpec(dx=10.0, dy=2.5, nz=(1, 1, 1, 1, 2))


@pytest.fixture(autouse=True)
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("HBR_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache" / "reduced"


def _road(**kw):
    sc = Scenario(road_model="reduced", **kw)
    return reduced_road(sc, sc.bus().system(), mesh=TINY)


def _file(road) -> Path:
    return Path(road.cache) / f"{road.report['key']}.npz"


def test_the_cache_folder_follows_hbr_cache_dir_and_the_platform(monkeypatch, tmp_path):
    monkeypatch.setenv("HBR_CACHE_DIR", str(tmp_path / "x"))
    assert road_cache.cache_dir() == tmp_path / "x" / "reduced"
    monkeypatch.delenv("HBR_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    if sys.platform.startswith("linux"):
        assert road_cache.cache_dir() == tmp_path / "xdg" / "hbr" / "reduced"


def test_a_basis_is_built_once_then_read(cache):
    first = _road()
    assert first.report["source"] == "built" and _file(first).is_file()
    again = _road()
    assert again.report["source"] == "cache"
    for k, a in first.arrays.items():
        assert np.array_equal(a, again.arrays[k]), k
    # No pickle: the file is plain arrays and JSON.
    with np.load(_file(first), allow_pickle=False) as data:
        meta = json.loads(str(data["_meta"]))
    assert meta["version"] == _core.reduced_model_version() and meta["key"] == first.report["key"]


@pytest.mark.parametrize(
    "change", [{"reduced_tol": 0.01}, {"friction": 0.3}, {"lane": 2}, {"load": "no-load"}]
)
def test_a_changed_parameter_rebuilds(change):
    base = _road()
    other = _road(**change)
    assert other.report["source"] == "built" and other.report["key"] != base.report["key"]
    assert _road().report["source"] == "cache"


def _one_line(err: str) -> str:
    """The one warning (logger "hbr.road_cache") that a cache file was rejected."""
    lines = [line for line in err.splitlines() if "reduced road cache" in line]
    assert len(lines) == 1, err
    assert "rebuilding" in lines[0]
    return lines[0]


def test_a_basis_read_once_is_reused_in_the_process_while_its_file_is_unchanged(monkeypatch):
    road = _road()
    key = road.report["key"]
    first = road_cache.load(key)
    reads = []
    real = np.load
    monkeypatch.setattr(np, "load", lambda *a, **k: reads.append(a) or real(*a, **k))
    again = road_cache.load(key)
    assert reads == [] and again[0] is first[0]  # the same arrays, the file not read again
    assert not again[0]["psi"].flags.writeable  # shared: read-only
    # A file replaced since (a rebuild by another process: a new file renamed onto the key) is read.
    arrays = {k: np.array(v) for k, v in first[0].items()}
    arrays["omega2"] = arrays["omega2"] * 2.0
    road_cache.save(key, arrays, {k: v for k, v in first[1].items() if k not in ("checksum", "key")})
    third = road_cache.load(key)
    assert len(reads) == 1 and np.array_equal(third[0]["omega2"], arrays["omega2"])
    # A removed file is not served from memory.
    _file(road).unlink()
    assert road_cache.load(key) is None


def test_a_truncated_file_is_rejected_and_rebuilt(caplog):
    road = _road()
    path = _file(road)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    caplog.clear()
    again = _road()
    assert "unreadable" in _one_line(caplog.text)
    assert again.report["source"] == "built"
    assert np.array_equal(again.arrays["psi"], road.arrays["psi"])
    assert _road().report["source"] == "cache"  # the rebuilt file is whole


def test_a_flipped_byte_is_rejected_and_rebuilt(caplog):
    road = _road()
    path = _file(road)
    data = bytearray(path.read_bytes())
    # Flip a byte inside the stored basis values (uncompressed npz: the array bytes are in the file).
    psi = np.ascontiguousarray(road.arrays["psi"]).tobytes()
    at = bytes(data).find(psi[:64]) + 4096
    data[at] ^= 0x10
    path.write_bytes(bytes(data))
    caplog.clear()
    assert _road().report["source"] == "built"
    _one_line(caplog.text)  # zip CRC or the checksum: either way reported and rebuilt


def test_a_consistent_file_with_altered_values_fails_the_checksum(caplog):
    road = _road()
    path = _file(road)
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    arrays["omega2"] = arrays["omega2"] * (1 + 1e-12)  # a valid zip whose contents changed
    np.savez(path, **arrays)
    caplog.clear()
    assert _road().report["source"] == "built"
    assert "checksum" in _one_line(caplog.text)


def test_a_version_bump_rebuilds_and_a_stale_file_is_rejected(monkeypatch, caplog):
    road = _road()
    old = _file(road)
    version = road_cache.model_version()
    monkeypatch.setattr(road_cache, "model_version", lambda: version + 1)
    sc = Scenario(road_model="reduced")
    pav = Pavement.wang2020(friction=sc.friction, lane=sc.lane)
    paths = wheel_paths(sc.bus().system(), road.y_centre)
    key = road_cache.basis_key(reduced_key_content(pav, TINY, "hex8", "paper", paths, sc.reduced_tol))
    assert key != road.report["key"]
    # An old file found under the new key (copied by hand, say) is stale: reported and rebuilt.
    (old.parent / f"{key}.npz").write_bytes(old.read_bytes())
    caplog.clear()
    new = _road()
    assert new.report["key"] == key and new.report["source"] == "built"
    assert "stale" in _one_line(caplog.text)


_WORKER = """
import sys
from hbr.pavement import MeshSpec
from hbr.road_models import reduced_road
from hbr.scenario import Scenario
sc = Scenario(road_model="reduced")
r = reduced_road(sc, sc.bus().system(), mesh=MeshSpec(dx=10.0, dy=2.5, nz=(1, 1, 1, 1, 2)))
print(r.report["source"], float(abs(r.arrays["psi"]).sum()))
"""


def test_two_processes_building_the_same_key_at_once(cache):
    env = {**os.environ, "PYTHONPATH": str(Path(road_cache.__file__).parents[1])}
    procs = [
        subprocess.Popen(
            [sys.executable, "-c", _WORKER],
            env=env,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        for _ in range(2)
    ]
    outs = [p.communicate(timeout=300) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1] for o in outs]
    sources = sorted(o[0].split()[0] for o in outs)
    assert sources == ["built", "cache"]  # one built under the lock, the other read its file
    assert outs[0][0].split()[1] == outs[1][0].split()[1]
    files = list(cache.glob("*.npz"))
    assert len(files) == 1 and not list(cache.glob(".*.tmp"))
    assert _road().report["source"] == "cache"


def test_the_build_refuses_what_does_not_fit_before_allocating():
    sc = Scenario(road_model="full")
    model = Pavement.wang2020().build(mesh=TINY)
    data = FeRoad(model=model, length=100.0, y_centre=0.0, record_names=[], record_dofs=[]).core_data()
    paths = wheel_paths(sc.bus().system(), 9.375)
    with pytest.raises(MemoryError, match="reduced road.s build .* would need .* GB .* are available"):
        _core.build_reduced_road(data, paths, memory_limit=14_000_000)
    with pytest.raises(ValueError, match="reduced_tol"):
        _core.build_reduced_road(data, paths, tol=2.0)


def test_cli_road_build_list_clear(capsys, cache):
    assert main(["road", "build", "--mesh", "coarse", "--tol", "0.01"]) == 0
    out = capsys.readouterr().out
    assert "reduced road (built): coarse mesh" in out
    assert main(["road", "list"]) == 0
    out = capsys.readouterr().out
    assert "1 reduced road(s)" in out and "coarse" in out
    assert main(["road", "build", "--mesh", "coarse", "--tol", "0.01"]) == 0
    assert "reduced road (cache)" in capsys.readouterr().out
    assert main(["road", "clear"]) == 0
    assert "removed 1 reduced road(s)" in capsys.readouterr().err
    assert not list(cache.glob("*.npz"))
