"""hbr.campaign: seeding (run i independent of order, total and engine), distributions against their
analytic moments, spec validation before any run, the store (atomic chunks, resume, extension), engines
giving identical rows, failures recorded per run, and the campaign mean against a direct simulate loop."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from scipy import stats

import hbr
from hbr import _allocator
from hbr.campaign import (
    Campaign,
    CampaignError,
    Choice,
    Fixed,
    LogNormal,
    Normal,
    PythonFunction,
    Store,
    Uniform,
    resume,
    run,
    status,
)
from hbr.campaign.worker import run_chunk
from hbr.cli import main as cli_main

ROOT = Path(__file__).resolve().parent.parent
# Short passes keep the suite fast: 5 m lead-in, 20 m evaluated (the physics is the same).
SHORT = hbr.Scenario(distance=20.0, lead_in=5.0)


def short_campaign(runs: int = 24, seed: int = 11, **kw) -> Campaign:
    vary = {"road_class": Choice(["A", "B", "C"], p=[0.2, 0.5, 0.3]), "speed_kmh": Uniform(30.0, 60.0)}
    return Campaign(SHORT, vary=kw.pop("vary", vary), runs=runs, seed=seed, **kw)


# ---- seeding ---------------------------------------------------------------------------------------


def test_run_streams_are_the_spawned_children_of_the_master_seed():
    camp = short_campaign(runs=5, seed=2026)
    children = np.random.SeedSequence(2026).spawn(40)
    for i in (0, 3, 39):
        assert np.array_equal(camp.seed_sequence(i).generate_state(4), children[i].generate_state(4))
        grand = children[i].spawn(3)
        assert np.array_equal(camp.seed_sequence(i, 1).generate_state(4), grand[1].generate_state(4))


def test_a_run_draws_the_same_whatever_the_total_and_the_order():
    a, b = short_campaign(runs=10), short_campaign(runs=5000)
    plans = [b.plan(i) for i in (7, 3, 0)]
    for p in plans:
        q = a.plan(p.run)
        assert q.params == p.params and q.scenario == p.scenario
    assert len({a.plan(i).params["seed"] for i in range(10)}) == 10  # a new roughness per run


def test_adding_a_varied_field_leaves_the_other_draws_alone():
    a = short_campaign()
    b = short_campaign(vary={**a.vary, "load": Choice(["no-load", "full-load"])})
    for i in range(5):
        pa, pb = a.plan(i).params, b.plan(i).params
        assert all(pa[k] == pb[k] for k in pa)


# ---- distributions ---------------------------------------------------------------------------------


def _draws(dist, n=20000, seed=5):
    rng = np.random.default_rng(seed)
    return np.array([dist.sample(rng) for _ in range(n)])


def test_truncated_normal_and_lognormal_match_their_analytic_moments():
    n = 20000
    tn = _draws(Normal(1.0, 2.0, low=0.0, high=3.0), n)
    ref = stats.truncnorm((0.0 - 1.0) / 2.0, (3.0 - 1.0) / 2.0, loc=1.0, scale=2.0)
    assert tn.min() >= 0.0 and tn.max() <= 3.0
    assert abs(tn.mean() - ref.mean()) < 4 * ref.std() / math.sqrt(n)
    ln = _draws(LogNormal.from_mean_cv(3.0, 0.5), n)
    s2 = math.log1p(0.25)
    assert abs(np.log(ln).mean() - (math.log(3.0) - s2 / 2)) < 4 * math.sqrt(s2 / n)
    assert abs(np.log(ln).std() - math.sqrt(s2)) < 0.02
    cut = _draws(LogNormal(0.0, 1.0, low=0.5, high=2.0), n)
    assert cut.min() >= 0.5 and cut.max() <= 2.0
    ks = stats.kstest(np.log(cut), stats.truncnorm(math.log(0.5), math.log(2.0)).cdf)
    assert ks.pvalue > 1e-3


def test_choice_frequencies_and_uniform_range():
    draws = _draws(Choice(["a", "b", "c"], p=[0.2, 0.5, 0.3]), 20000)
    for v, p in zip("abc", (0.2, 0.5, 0.3), strict=True):
        assert abs(np.mean(draws == v) - p) < 4 * math.sqrt(p * (1 - p) / 20000)
    u = _draws(Uniform(30.0, 60.0), 20000)
    assert u.min() >= 30.0 and u.max() < 60.0 and abs(u.mean() - 45.0) < 4 * 30 / math.sqrt(12 * 20000)
    assert Fixed(7).sample(np.random.default_rng(0)) == 7


def _one_third(rng):
    return 0.3 + 0.1 * rng.random()


def test_a_python_function_draws_from_the_run_stream():
    camp = short_campaign(runs=3, vary={"friction": PythonFunction(_one_third)})
    f = [camp.plan(i).params["friction"] for i in range(3)]
    assert all(0.3 <= v < 0.4 for v in f) and len(set(f)) == 3
    again = Campaign.from_dict(json.loads(json.dumps(camp.to_dict())))  # importable by name
    assert [again.plan(i).params["friction"] for i in range(3)] == f


# ---- validation ------------------------------------------------------------------------------------

VARY = "[campaign]\nruns = 5\n[campaign.vary]\n"
BAD = [
    ("[campaign]\nruns = 10\nrnus = 3\n", r"unknown key\(s\) \['rnus'\]"),
    ("[campaign]\nruns = -5\n", r"runs must be an integer >= 1, got -5"),
    (
        VARY + 'road_class = { dist = "choice", values = ["B", "C"], p = [0.5, 0.6] }\n',
        r"road_class: probabilities must sum to 1",
    ),
    (
        '[campaign]\nruns = 5\n[campaign.vary]\nspeed_kmh = { dist = "uniform", low = 60, high = 30 }\n',
        r"speed_kmh: the range is empty",
    ),
    (
        '[campaign]\nruns = 5\n[campaign.vary]\nspeed_kmh = { dist = "weibull", k = 2 }\n',
        r"speed_kmh: unknown distribution 'weibull'",
    ),
    (
        '[campaign]\nruns = 5\n[campaign.vary]\nroad_class = { dist = "choice", values = ["B", "Z"] }\n',
        r"road_class = 'Z': road_class must be one of",
    ),
    ("[campaign]\nruns = 5\n[campaign.vary]\nspeed = 3\n", r"\[campaign.vary\] unknown key 'speed'"),
    (
        VARY + 'speed_kmh = { dist = "normal", mean = 40, std = 5, low = -20, high = 0 }\n',
        r"run 0 draws speed_kmh = .*speed_kmh must be a positive",
    ),
]


@pytest.mark.parametrize(("text", "match"), BAD)
def test_bad_specs_fail_before_any_run_with_one_message(tmp_path, capsys, text, match):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    out = tmp_path / "store"
    assert cli_main(["campaign", "run", str(spec), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hbr campaign: error:") and len(err.splitlines()) == 1
    import re

    assert re.search(match, err), err
    assert not out.exists()


def test_example_campaign_files_are_valid():
    camp = Campaign.from_toml(ROOT / "examples" / "campaign.toml")
    assert camp.runs >= 1 and camp.vary and camp.plan(0).scenario.road_class in "ABCD"
    traffic = Campaign.from_toml(ROOT / "examples" / "campaign_traffic.toml")
    assert traffic.traffic.vehicles == 3 and traffic.traffic.bus_load.values == (
        "no-load",
        "half-load",
        "full-load",
    )
    assert 20.0 <= traffic.plan(3).scenario.speed_kmh <= 60.0


# ---- engines and store -----------------------------------------------------------------------------


def test_24_runs_give_identical_rows_with_1_worker_2_local_workers_and_dask(tmp_path):
    camp = short_campaign(runs=24, chunk=5)
    run(camp, tmp_path / "one", workers=1)
    run(camp, tmp_path / "pool", workers=2)
    run(camp, tmp_path / "dask", engine="dask", workers=2)
    one = Store(tmp_path / "one").read()
    assert one.num_rows == 24 * 3 and sorted(set(one.column("run").to_pylist())) == list(range(24))
    assert "a_w_iso2631_m_s2" in one.column_names and "a_w_paper_m_s2" in one.column_names
    for other in ("pool", "dask"):
        assert Store(tmp_path / other).read().equals(one), other


def test_pool_processes_take_the_environment_and_folder_of_the_moment_the_pool_starts(tmp_path, monkeypatch):
    # The forkserver serving the pools outlives them: a later pool's processes must still see this
    # process's environment and working directory as they are now (e.g. HBR_CACHE_DIR), not the
    # server's from its start.
    from hbr.campaign.engine import LocalPoolEngine

    with LocalPoolEngine(2) as eng:  # starts the server if no earlier test did
        assert eng._pool.submit(os.getpid).result() != os.getpid()
    monkeypatch.setenv("HBR_TEST_POOL_ENV", "second pool")
    monkeypatch.chdir(tmp_path)
    with LocalPoolEngine(2) as eng:
        assert eng._pool.submit(os.getenv, "HBR_TEST_POOL_ENV").result() == "second pool"
        assert eng._pool.submit(os.getcwd).result() == str(tmp_path)


def test_a_longer_campaign_extends_a_shorter_one(tmp_path):
    run(short_campaign(runs=6), tmp_path / "short")
    st = resume(tmp_path / "short", runs=10)
    assert st.done == 10 and st.missing == 0
    run(short_campaign(runs=10), tmp_path / "long")
    assert Store(tmp_path / "short").read().equals(Store(tmp_path / "long").read())
    assert json.loads((tmp_path / "short" / "manifest.json").read_text())["spec"]["runs"] == 10


def test_run_refuses_an_existing_store_and_resume_a_missing_one(tmp_path):
    run(short_campaign(runs=2), tmp_path / "s")
    with pytest.raises(ValueError, match="already holds a campaign; continue it with"):
        run(short_campaign(runs=2), tmp_path / "s")
    with pytest.raises(ValueError, match="is not a campaign store"):
        resume(tmp_path / "nothing")


def test_failed_runs_are_recorded_and_the_campaign_goes_on(tmp_path):
    # dt = 0.05 s cannot resolve the bus's wheel hop: those runs fail in simulate, the others run.
    camp = short_campaign(runs=12, vary={"dt": Choice([1e-3, 0.05], p=[0.5, 0.5])})
    st = run(camp, tmp_path / "s")
    bad = {i for i in range(12) if camp.plan(i).params["dt"] == 0.05}
    assert 0 < len(bad) < 12 and st.failed == len(bad) and st.done == 12
    fails = Store(tmp_path / "s").failures()
    assert {r for r, _ in fails} == bad and all("cannot resolve the highest mode" in e for _, e in fails)
    ok = Store(tmp_path / "s").read()
    assert set(ok.column("run").to_pylist()) == set(range(12)) - bad


def test_a_campaign_whose_runs_all_fail_stops_with_the_first_error(tmp_path):
    camp = short_campaign(runs=30, vary={"dt": 0.05})
    with pytest.raises(CampaignError, match="run 0 failed.*cannot resolve the highest mode"):
        run(camp, tmp_path / "s")
    assert Store(tmp_path / "s").chunk_files() == []


def test_batched_rigid_runs_give_the_rows_of_single_runs_bit_for_bit(monkeypatch):
    """A chunk's rigid-road bus runs go through the lockstep many-run path keeping accelerations only
    (hbr.simulation.batch_metrics; more than one block of the core, a partial last one); every row equals
    the one of the run simulated alone (run_rows), value for value, and a failing run's row carries the
    single run's error."""
    from hbr.campaign import worker
    from hbr.simulation import batch

    vary = {
        "road_class": Choice(["A", "C"]),
        "speed_kmh": Uniform(30.0, 60.0),
        "dt": Choice([1e-3, 0.05], p=[0.9, 0.1]),
    }
    camp = short_campaign(runs=21, vary=vary)
    calls = []
    real = batch._core.simulate_batch

    def spy(*a, **k):
        calls.append((len(a[2]), k["record"]))
        return real(*a, **k)

    monkeypatch.setattr(batch._core, "simulate_batch", spy)
    batched = run_chunk(camp, list(range(21)))
    assert sum(n for n, _ in calls) == sum(camp.plan(i).params["dt"] == 1e-3 for i in range(21)) > 16
    assert {r for _, r in calls} == {"accelerations"} and max(n for n, _ in calls) == worker.BATCH
    monkeypatch.setattr(worker, "_batched_rows", lambda campaign, runs: {})
    single = run_chunk(camp, list(range(21)))
    assert batched.equals(single)
    errors = [e for e in batched.column("error").to_pylist() if e is not None]
    assert errors and all("cannot resolve the highest mode" in e for e in errors)


def test_a_chunk_raises_the_heap_thresholds_an_environment_fixed_and_puts_them_back(monkeypatch):
    """Dask's workers start with MALLOC_TRIM_THRESHOLD_=65536 (every array above 128 kB then mapped and
    faulted in afresh): a chunk runs with glibc's thresholds raised, restores the environment's values
    and releases the kept memory; without such a variable, or with a malformed one, it changes nothing."""
    from hbr.campaign import worker

    class FakeLibc:
        def __init__(self):
            self.calls = []

        def mallopt(self, param, value):
            self.calls.append(("mallopt", param, value))
            return 1

        def malloc_trim(self, pad):
            self.calls.append(("malloc_trim", pad))
            return 1

    monkeypatch.delenv("MALLOC_MMAP_THRESHOLD_", raising=False)
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "65536")
    libc = FakeLibc()
    with worker.heap_for_runs(libc):
        assert libc.calls == [("mallopt", -3, 16 << 20), ("mallopt", -1, 256 << 20)]
    assert libc.calls[2:] == [("mallopt", -3, 128 * 1024), ("mallopt", -1, 65536), ("malloc_trim", 0)]
    monkeypatch.setenv("MALLOC_TRIM_THRESHOLD_", "lots")
    libc = FakeLibc()
    with worker.heap_for_runs(libc):
        pass
    assert libc.calls == []
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_")
    libc = FakeLibc()
    with worker.heap_for_runs(libc):  # nothing fixed: glibc adapts by itself
        pass
    assert libc.calls == []
    assert _allocator.glibc() is None or hasattr(_allocator.glibc(), "mallopt")


def test_chunks_cover_the_runs_in_order_and_shrink_towards_the_end():
    from hbr.campaign.runner import MIN_CHUNK, _chunks

    for n, chunk, workers in ((600, 50, 2), (2000, 50, 4), (24, 5, 2), (17, 50, 4), (3, 50, 1), (10, 3, 2)):
        missing = list(range(5, 5 + n))
        chunks = _chunks(missing, chunk, workers)
        assert [r for c in chunks for r in c] == missing
        assert all(1 <= len(c) <= chunk for c in chunks)
        assert all(len(c) >= min(MIN_CHUNK, chunk) for c in chunks[:-1])
        if chunk >= MIN_CHUNK:  # whole lockstep batches but the last
            assert all(len(c) % MIN_CHUNK == 0 for c in chunks[:-1])
    sizes = [len(c) for c in _chunks(list(range(600)), 50, 2)]
    assert sizes[0] == 48 and sizes[-1] < 2 * MIN_CHUNK  # the last chunks are small: no long tail
    assert sizes == sorted(sizes[:-1], reverse=True) + sizes[-1:]


def test_chunks_are_written_atomically(tmp_path):
    camp = short_campaign(runs=3)
    store = Store.create(tmp_path / "s", camp.to_dict())
    store.write_chunk(run_chunk(camp, [0, 1, 2]))
    files = sorted(p.name for p in (tmp_path / "s" / "chunks").iterdir())
    assert files == ["runs-0000000-0000002.parquet"]  # no temporary file left behind
    with pytest.raises(RuntimeError, match="stored twice"):
        store.write_chunk(run_chunk(camp, [0, 1, 2]))


def test_keep_histories_writes_one_npz_per_run(tmp_path):
    run(short_campaign(runs=2, keep_histories=True), tmp_path / "s")
    files = sorted(p.name for p in (tmp_path / "s" / "histories").iterdir())
    assert files == ["run-0000000-vehicle-0.npz", "run-0000001-vehicle-0.npz"]
    res = hbr.Result.load(tmp_path / "s" / "histories" / files[1])
    assert res.scenario["seed"] == short_campaign().roughness_seed(1)


# ---- resumption after SIGKILL ----------------------------------------------------------------------


def test_sigkill_after_the_first_chunk_then_resume_stores_every_run_once(tmp_path):
    runs = 2000
    spec = tmp_path / "c.toml"
    spec.write_text(
        "[simulation]\ndistance = 12.0\nlead_in = 2.0\n"
        f"[campaign]\nruns = {runs}\nseed = 99\nchunk = 50\n"
        '[campaign.vary]\nroad_class = { dist = "choice", values = ["B", "C"] }\n'
    )
    out = tmp_path / "store"
    env = {**os.environ, "PYTHONPATH": str(ROOT / "python")}
    proc = subprocess.Popen(
        [sys.executable, "-m", "hbr.cli", "campaign", "run", str(spec), "--out", str(out), "--workers", "2"],
        env=env,
        stderr=subprocess.PIPE,
        start_new_session=True,
    )
    t0 = time.monotonic()
    while not list((out / "chunks").glob("runs-*.parquet")):
        assert proc.poll() is None, proc.stderr.read().decode()
        assert time.monotonic() - t0 < 120
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    before = status(out)
    assert 0 < before.done < runs
    st = resume(out, workers=2)
    assert st.done == runs and st.missing == 0 and st.failed == 0
    table = Store(out).read()
    assert sorted(table.column("run").to_pylist()) == sorted(r for r in range(runs) for _ in range(3))
    # Values equal an uninterrupted campaign's (same spec, another store, another chunking).
    run(Campaign.from_toml(spec, chunk=128), tmp_path / "uninterrupted", workers=2)
    assert table.equals(Store(tmp_path / "uninterrupted").read())


# ---- against a direct loop -------------------------------------------------------------------------


def test_mean_a_w_over_200_class_b_runs_matches_a_direct_simulate_loop(tmp_path):
    camp = Campaign(SHORT.with_overrides(road_class="B"), runs=200, seed=4)
    run(camp, tmp_path / "s", workers=2)
    table = Store(tmp_path / "s").read()
    direct = []
    for i in range(200):
        res = hbr.simulate(SHORT.with_overrides(road_class="B", seed=camp.roughness_seed(i)))
        direct.extend(row["a_w_iso2631_m_s2"] for row in res.metrics().values())
    got = np.array(table.column("a_w_iso2631_m_s2").to_pylist())
    assert got.size == len(direct) == 600
    assert np.mean(got) == pytest.approx(np.mean(direct), rel=1e-12)
    assert np.std(got) > 0.05 * np.mean(got)  # the roughness realisations differ


# ---- roads built once per worker -------------------------------------------------------------------


@pytest.mark.slow
def test_a_worker_builds_the_fe_road_once_for_all_its_runs(monkeypatch, tmp_path):
    from hbr.campaign import worker

    built = []
    real_build, key = worker.ROAD_BUILDERS["full"]

    def counting(scenario, systems):
        built.append(scenario.seed)
        return real_build(scenario, systems)

    monkeypatch.setattr(worker, "_ROADS", {})
    monkeypatch.setitem(worker.ROAD_BUILDERS, "full", (counting, key))
    base = hbr.Scenario(road_model="full", mesh="coarse", distance=12.0, lead_in=1.0)
    camp = Campaign(base, vary={"speed_kmh": Uniform(30.0, 40.0)}, runs=2, seed=1)
    table = run_chunk(camp, [0, 1])
    assert table.column("error").null_count == table.num_rows and len(built) == 1
    # The rows equal simulate's own (which builds its road itself).
    direct = hbr.simulate(camp.plan(1).scenario).metrics()["rear"]["a_w_iso2631_m_s2"]
    assert table.column("a_w_iso2631_m_s2").to_pylist()[5] == direct
    # Another interlayer friction is another road.
    worker.worker_road(base.with_overrides(friction=0.9), [base.bus().system()])
    assert len(built) == 2


def test_dask_through_a_scheduler_address_gives_the_same_rows(tmp_path):
    from dask.distributed import LocalCluster

    camp = short_campaign(runs=4)
    run(camp, tmp_path / "local")
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        run(camp, tmp_path / "remote", scheduler=cluster.scheduler_address)
    assert Store(tmp_path / "remote").read().equals(Store(tmp_path / "local").read())


def test_a_campaign_with_a_lambda_resumes_when_given_the_campaign(tmp_path):
    camp = short_campaign(runs=2, vary={"friction": PythonFunction(lambda rng: 0.2 + 0.5 * rng.random())})
    run(camp, tmp_path / "s", engine="inprocess")
    with pytest.raises(ValueError, match="cannot be imported by name .* campaign=\\.\\.\\."):
        resume(tmp_path / "s", runs=3)
    assert resume(tmp_path / "s", runs=3, campaign=camp).done == 3
    other = short_campaign(runs=2, seed=99, vary=camp.vary)
    with pytest.raises(ValueError, match="differs from the one stored"):
        resume(tmp_path / "s", campaign=other)


def test_a_store_runs_one_campaign_process_at_a_time(tmp_path):
    run(short_campaign(runs=2), tmp_path / "s")
    with Store(tmp_path / "s").writer():
        with pytest.raises(ValueError, match="another process is running the campaign"):
            resume(tmp_path / "s", runs=4)
    assert resume(tmp_path / "s", runs=4).done == 4


@pytest.mark.slow
def test_a_worker_reads_the_reduced_road_once_and_rows_equal_simulate(monkeypatch, tmp_path):
    from hbr.campaign import worker

    monkeypatch.setenv("HBR_CACHE_DIR", str(tmp_path / "cache"))
    built = []
    real_build, key = worker.ROAD_BUILDERS["reduced"]

    def counting(scenario, systems):
        built.append(scenario.seed)
        return real_build(scenario, systems)

    monkeypatch.setattr(worker, "_ROADS", {})
    monkeypatch.setitem(worker.ROAD_BUILDERS, "reduced", (counting, key))
    base = hbr.Scenario(road_model="reduced", mesh="coarse", distance=12.0, lead_in=1.0)
    camp = Campaign(base, vary={"speed_kmh": Uniform(30.0, 40.0)}, runs=3, seed=2)
    table = run_chunk(camp, [0, 1, 2])
    assert table.column("error").null_count == table.num_rows == 9 and len(built) == 1
    direct = hbr.simulate(camp.plan(2).scenario)  # builds its road itself (from the disk cache)
    assert direct.info["reduced_road"]["source"] == "cache"
    # Runs at different speeds do not share their tyres' places: each is simulate's own pass.
    assert table.column("a_w_paper_m_s2").to_pylist()[6] == direct.metrics()["front"]["a_w_paper_m_s2"]
    # Runs that differ only in their roughness step in lockstep on copies of the road (eight a block):
    # simulate's values to round-off, the same bits whatever runs share the chunk.
    rough = Campaign(base, vary={"road_class": Choice(["B", "C"])}, runs=5, seed=3)
    together, alone = run_chunk(rough, [0, 1, 2, 3, 4]), run_chunk(rough, [4])
    assert together.slice(12).to_pylist() == alone.to_pylist() and len(built) == 1
    want = hbr.simulate(rough.plan(4).scenario).metrics()["rear"]["a_w_iso2631_m_s2"]
    assert together.column("a_w_iso2631_m_s2").to_pylist()[14] == pytest.approx(want, rel=1e-9)
    # Another load is another footprint, hence another basis (another key).
    light = base.with_overrides(load="no-load")
    assert key(light, [light.bus().system()]) != key(base, [base.bus().system()])
    assert key(base.with_overrides(seed=9), [base.bus().system()]) == key(base, [base.bus().system()])
