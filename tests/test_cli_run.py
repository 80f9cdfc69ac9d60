"""``hbr run``: what it prints, what it writes, --print-config round trips, one name per setting;
``hbr vehicle --modes`` labels over-damped modes."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hbr.cli import main
from hbr.scenario import Scenario

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    cap = capsys.readouterr()
    return code, cap.out, cap.err


def test_run_prints_a_table_says_wall_time_and_lists_every_file(tmp_path, capsys):
    out = tmp_path / "o"
    code, stdout, stderr = _run(capsys, "run", "--out", out)
    assert code == 0
    summary = json.loads((out / "summary.json").read_text())
    lines = stdout.splitlines()
    assert lines[0].split()[:3] == ["passenger", "a_w", "paper"]
    for p in summary["passengers"]:
        (row,) = [ln for ln in lines if ln.startswith(p["name"] + " ")]
        cells = row.split()
        assert float(cells[1]) == pytest.approx(p["a_w"]["paper"], abs=5e-4)
        assert float(cells[2]) == pytest.approx(p["a_w"]["iso2631"], abs=5e-4)
        assert f"{100 * p['annoyance_rate']['paper']:.1f} %" in row
        for words in p["reactions"].values():
            assert " to ".join(words) in row
    assert not any(c in stdout for c in "[]{}'")  # words, not a Python dict or list
    assert "simulation wall time" in stderr and summary["timing_s"]["simulate_wall"] > 0
    listed = {ln.strip() for ln in stderr.splitlines() if ln.startswith("  ")}
    on_disk = {str(f) for f in out.iterdir()}
    assert listed == on_disk and len(on_disk) >= 5  # summary, result, scenario, the figures
    assert f"wrote {len(on_disk)} file(s)" in stderr


def test_print_config_writes_the_full_scenario_and_that_file_runs(tmp_path, capsys):
    opts = ["--speed", "54", "--road-class", "C", "--seed", "4", "--load", "half-load", "--distance", "40"]
    code, toml_text, _ = _run(capsys, "run", *opts, "--print-config")
    assert code == 0
    path = tmp_path / "c.toml"
    path.write_text(toml_text)
    back = Scenario.from_toml(path)
    expected = Scenario(speed_kmh=54.0, road_class="C", seed=4, load="half-load", distance=40.0)
    assert back.to_dict() == expected.to_dict()
    code, _, _ = _run(capsys, "run", path, "--out", tmp_path / "a", "--no-plots")
    assert code == 0
    code, _, _ = _run(capsys, "run", *opts, "--out", tmp_path / "b", "--no-plots")
    assert code == 0
    a, b = (json.loads((tmp_path / d / "summary.json").read_text()) for d in ("a", "b"))
    assert a["passengers"] == b["passengers"]  # the same pass, bit for bit
    # and the scenario.toml every run writes is the same file
    assert (tmp_path / "a" / "scenario.toml").read_text() == (tmp_path / "b" / "scenario.toml").read_text()


@pytest.mark.parametrize(
    "scenario",
    [
        Scenario(),
        Scenario(
            friction=None, road_model="full", element="hex20", pavement_points=((10.0, 8.0), (20.0, 8.0))
        ),
        Scenario(seed=np.random.SeedSequence(2**100 + 7, spawn_key=(3, 1)), load=15000.0, lead_in=0.0),
    ],
)
def test_to_toml_round_trips_every_field(tmp_path, scenario):
    path = tmp_path / "s.toml"
    path.write_text(scenario.to_toml())
    assert Scenario.from_toml(path).to_dict() == scenario.to_dict()


def test_to_toml_writes_a_profile_file_absolute(tmp_path, monkeypatch):
    from hbr import roughness

    monkeypatch.chdir(tmp_path)
    roughness.iso8608("B", 130.0, 0.05, seed=1).to_csv("p.csv")
    sub = tmp_path / "elsewhere"
    sub.mkdir()
    (sub / "s.toml").write_text(Scenario(profile_file="p.csv").to_toml())
    assert Scenario.from_toml(sub / "s.toml").profile_file == str(tmp_path / "p.csv")


#: One setting, three spellings: the Scenario field, the TOML keys, the hbr run options.
ALIASES = [
    (
        {"road_class": "D"},
        ['[road]\nclass = "D"', '[road]\nroad_class = "D"', 'road_class = "D"'],
        [["--road-class", "D"], ["--class", "D"]],
    ),
    (
        {"profile_dx": 0.1},
        ["[road]\ndx = 0.1", "[road]\nprofile_dx = 0.1"],
        [["--profile-dx", "0.1"], ["--dx", "0.1"]],
    ),
    (
        {"speed_kmh": 54.0},
        ["[vehicle]\nspeed_kmh = 54.0", "[vehicle]\nspeed = 54.0"],
        [["--speed", "54"], ["--speed-kmh", "54"]],
    ),
    (
        {"road_model": "full"},
        ['[road]\nmodel = "full"', '[road]\nroad_model = "full"'],
        [["--road-model", "full"]],
    ),
    (
        {"profile_method": "sine"},
        ['[road]\nmethod = "sine"', '[road]\nprofile_method = "sine"'],
        [["--profile-method", "sine"]],
    ),
    ({"friction": None}, ['[road]\nfriction = "full-bond"'], []),
]


@pytest.mark.parametrize(("fields", "tomls", "options"), ALIASES, ids=[next(iter(a[0])) for a in ALIASES])
def test_one_setting_has_one_meaning_in_python_toml_and_cli(tmp_path, capsys, fields, tomls, options):
    expected = Scenario(**fields).to_dict()
    for i, text in enumerate(tomls):
        path = tmp_path / f"s{i}.toml"
        path.write_text(text + "\n")
        assert Scenario.from_toml(path).to_dict() == expected, text
    for opt in options:
        code, toml_text, _ = _run(capsys, "run", *opt, "--print-config")
        assert code == 0
        path = tmp_path / "cli.toml"
        path.write_text(toml_text)
        assert Scenario.from_toml(path).to_dict() == expected, opt


def test_a_setting_given_twice_in_one_file_is_refused(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[road]\nclass = "C"\nroad_class = "D"\n')
    with pytest.raises(ValueError, match=r"\[road\] sets road_class twice"):
        Scenario.from_toml(path)


def test_fe_options_on_the_rigid_road_are_refused_not_ignored(tmp_path, capsys):
    code, _, err = _run(capsys, "run", "--mesh", "paper", "--element", "hex20", "--out", tmp_path / "o")
    assert code == 2
    assert err.strip().splitlines()[-1] == (
        "hbr run: error: --mesh and --element set the FE road, but the road model is 'rigid' (the profile "
        "is the road): add --road-model full (or reduced), or leave them out"
    )
    assert not (tmp_path / "o").exists()


def test_a_profile_run_says_profile_not_class(tmp_path, capsys):
    from hbr import roughness

    roughness.iso8608("C", 100.0, 0.05, seed=2).to_csv(tmp_path / "short.csv")
    code, _, err = _run(
        capsys, "run", "--profile", tmp_path / "short.csv", "--out", tmp_path / "o", "--no-plots"
    )
    assert code == 2 and "class" not in err.splitlines()[0] and "profile " in err.splitlines()[0]
    assert "covers 99.95 m, shorter than the pass (127.00 m" in err and "--length 128" in err
    roughness.iso8608("C", 128.0, 0.05, seed=2).to_csv(tmp_path / "p.csv")
    code, _, err = _run(capsys, "run", "--profile", tmp_path / "p.csv", "--out", tmp_path / "o", "--no-plots")
    assert code == 0 and f"profile {tmp_path / 'p.csv'}" in err.splitlines()[0]
    summary = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert summary["road_class"] is None and summary["scenario"]["profile_file"] == str(tmp_path / "p.csv")


def test_cli_run_writes_summary(tmp_path, capsys):
    assert main(["run", "--out", str(tmp_path), "--no-plots", "--speed", "54", "--road-class", "C"]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["road_model"] == "rigid"
    assert summary["speed_kmh"] == 54
    names = [p["name"] for p in summary["passengers"]]
    assert names == ["front", "middle", "rear"]
    for p in summary["passengers"]:
        assert set(p["a_w"]) == {"paper", "iso2631"}
        assert 0.0 <= p["annoyance_rate"]["paper"] <= 1.0
        assert p["vdv"] > 0 and p["crest_factor"] > 1
        assert {"x", "y"} <= set(p["seat"])
    assert main(["run", "--out", str(tmp_path), "--road-class", "Q"]) == 2
    assert "road_class" in capsys.readouterr().err


def test_cli_run_with_plots(tmp_path):
    assert main(["run", str(EXAMPLES / "paper_case.toml"), "--out", str(tmp_path)]) == 0
    for name in ("summary.json", "time_histories.png", "spectra.png", "comfort.png", "result.npz"):
        assert (tmp_path / name).stat().st_size > 0
    assert not (tmp_path / "pavement.png").exists()  # rigid road: no pavement figure


def test_vehicle_modes_label_over_damped_modes(capsys):
    code, out, _ = _run(capsys, "vehicle", "--modes")
    assert code == 0
    rows = [ln for ln in out.splitlines() if ln[:8].strip().replace(".", "").isdigit()]
    assert len(rows) == 13
    for ln in rows:
        zeta = float(ln.split()[1])
        assert ("(over-damped)" in ln) == (zeta > 1.0), ln
    assert "Above 1 the mode is over-damped" in out
    code, out, _ = _run(capsys, "vehicle", "--modes", "--json")
    modes = json.loads(out)["modes"]
    assert [m["over_damped"] for m in modes] == [m["damping_ratio"] > 1.0 for m in modes]
    assert any(m["over_damped"] for m in modes)
    assert any(m["label"] == "bounce" for m in modes)
