"""The hbr command never shows a traceback: bad paths, undecodable or hostile files, failures and
Ctrl-C give one line on stderr and a non-zero exit."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import hbr
import hbr.simulation
from hbr.cli import main


def _run(capsys, *argv):
    code = main(list(argv))
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


def test_empty_or_wrong_out_is_refused_before_work(tmp_path, capsys):
    code, err = _run(capsys, "run", "--out", "")
    assert code == 2 and err == ["hbr run: error: --out must name an output directory, got an empty string"]
    f = tmp_path / "file"
    f.write_text("x")
    code, err = _run(capsys, "run", "--out", str(f))
    assert code == 2 and err[-1] == f"hbr run: error: --out {str(f)!r} exists and is not a directory"
    code, err = _run(capsys, "run", "--out", str(f / "below"))
    assert code == 2 and err[-1].startswith(f"hbr run: error: --out {str(f / 'below')!r} cannot be created")


def test_undecodable_and_deeply_nested_scenarios(tmp_path, capsys):
    bad = tmp_path / "latin1.toml"
    bad.write_bytes("[vehicle]\n# caf\xe9\n".encode("latin-1"))
    code, err = _run(capsys, "run", str(bad), "--out", str(tmp_path / "o"))
    assert code == 2 and len(err) == 1
    assert (
        err[0]
        == f"hbr run: error: scenario file {str(bad)!r} is not UTF-8 text (TOML must be): byte 15 is 0xe9"
    )
    deep = tmp_path / "deep.toml"
    deep.write_text("a = " + "[" * 50000 + "]" * 50000 + "\n")
    code, err = _run(capsys, "run", str(deep), "--out", str(tmp_path / "o"))
    assert code == 2 and err == [
        f"hbr run: error: scenario file {str(deep)!r} nests tables or arrays too deeply"
    ]
    broken = tmp_path / "broken.toml"
    broken.write_text("[road\n")
    code, err = _run(capsys, "run", str(broken), "--out", str(tmp_path / "o"))
    assert code == 2 and len(err) == 1 and "is not valid TOML" in err[0]


def test_a_profile_that_is_not_a_profile_is_not_echoed(tmp_path, capsys):
    secret = tmp_path / "passwd"
    secret.write_text("root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1:daemon:/usr/sbin\n")
    sc = tmp_path / "s.toml"
    sc.write_text(f'[road]\nprofile = "{secret}"\n')
    code, err = _run(capsys, "run", str(sc), "--out", str(tmp_path / "o"), "--no-plots")
    assert code == 2 and err[-1].startswith("hbr run: error: path=")
    assert "line 2 is not numeric" in err[-1] and "0:0" not in err[-1] and "daemon" not in err[-1]
    assert not (tmp_path / "o" / "summary.json").exists()


def test_ctrl_c_exits_130_without_traceback(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(hbr.simulation, "simulate", interrupted)
    code, err = _run(capsys, "run", "--out", str(tmp_path / "o"))
    assert code == 130 and err[-1] == "hbr run: interrupted"
    assert not (tmp_path / "o" / "summary.json").exists()


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process is POSIX")
def test_a_real_sigint_during_the_core_pass_exits_130(tmp_path):
    """A real Ctrl-C (SIGINT) while the Rust core is stepping the FE-road pass: the core polls for
    signals, the pass stops, and the command exits 130 with one line and no traceback."""
    env = dict(os.environ, PYTHONPATH=str(Path(hbr.__file__).parents[1]))
    argv = ["run", "--road-model", "full", "--mesh", "coarse", "--out", str(tmp_path / "o"), "--no-plots"]
    err_path = tmp_path / "stderr"
    with open(err_path, "wb") as err_file:
        child = subprocess.Popen(
            [sys.executable, "-m", "hbr.cli", *argv], stdout=subprocess.DEVNULL, stderr=err_file, env=env
        )
        try:
            deadline = time.monotonic() + 120.0
            # Wait until the pass itself reports progress (stepping in Rust), then interrupt it.
            while b"coupling: step" not in err_path.read_bytes():
                assert child.poll() is None, err_path.read_text()
                assert time.monotonic() < deadline, "the pass never started"
                time.sleep(0.05)
            child.send_signal(signal.SIGINT)
            code = child.wait(timeout=30)
        finally:
            child.kill()
            child.wait()
    err = err_path.read_text()
    assert code == 130, err
    assert "Traceback" not in err
    assert err.replace("\r", "\n").strip().splitlines()[-1] == "hbr run: interrupted"
    assert not (tmp_path / "o" / "summary.json").exists()


@pytest.mark.parametrize("argv", [["--speed", "1e-6"], ["--dt", "1e-9"]])
def test_runs_too_large_for_memory_fail_with_one_line(tmp_path, capsys, argv):
    code, err = _run(capsys, "run", "--out", str(tmp_path / "o"), "--no-plots", *argv)
    assert code == 1 and len(err) == 2  # the start line, then the failure
    assert err[1].startswith("hbr run: failed: MemoryError: ")


def test_bad_values_name_the_option(tmp_path, capsys):
    code, err = _run(capsys, "run", "--out", str(tmp_path / "o"), "--load", "15.89")
    assert code == 2 and err[-1].startswith("hbr run: error: load must be a load-case name")


def test_vtu_options_are_refused_off_the_fe_road(tmp_path, capsys):
    out = str(tmp_path / "o")
    code, err = _run(capsys, "run", "--out", out, "--vtu", str(tmp_path / "v"))
    assert code == 2 and "--vtu writes the FE road's response: it needs --road-model full" in err[-1]
    code, err = _run(capsys, "run", "--out", out, "--road-model", "full", "--vtu", "v", "--vtu-every", "0")
    assert code == 2 and "--vtu-every must be an integer K >= 1" in err[-1]
    code, err = _run(capsys, "run", "--out", out, "--vtu-layers", "0")
    assert code == 2 and err[-1] == "hbr run: error: --vtu-layers needs --vtu DIR"
    code, err = _run(
        capsys, "run", "--out", out, "--road-model", "full", "--vtu", "v", "--vtu-layers", "top,9"
    )
    assert code == 2 and "--vtu-layers: 'top' is not a layer; give names ['upper', 'lower'," in err[-1]
    assert not (tmp_path / "v").exists()


def test_full_road_run_writes_the_pavement_figure_and_a_vtu_series(tmp_path, capsys):
    import xml.etree.ElementTree as ET

    out, vtu = tmp_path / "o", tmp_path / "vtu"
    argv = ["run", "--out", str(out), "--road-model", "full", "--distance", "10", "--lead-in", "2"]
    argv += ["--dt", "0.002", "--vtu", str(vtu), "--vtu-every", "100", "--vtu-layers", "none"]
    code, err = _run(capsys, *argv)
    assert code == 0, err
    for name in (
        "summary.json",
        "result.npz",
        "time_histories.png",
        "spectra.png",
        "comfort.png",
        "pavement.png",
    ):
        assert (out / name).stat().st_size > 0
    sets = ET.parse(vtu / "road.pvd").getroot().find("Collection").findall("DataSet")
    assert [d.get("file") for d in sets] == [f"road_{s:06d}.vtu" for s in range(0, 601, 100)]
    assert any(line.endswith("road.pvd (7 time steps)") for line in err)


def test_version_names_the_core_and_the_heap_thresholds(capsys):
    assert main(["--version"]) == 0
    out = capsys.readouterr().out
    info = hbr.build_info()
    assert out.startswith(f"hbr {info['hbr']} (core: faer {info['faer']}")
    assert out.rstrip().endswith(f"; glibc heap thresholds: {info['allocator']})")
