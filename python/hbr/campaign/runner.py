"""Run, resume and inspect a campaign stored in a directory (:mod:`hbr.campaign.store`).

:func:`run` starts a campaign in a new store, :func:`resume` continues one after a crash or SIGKILL
(completed chunks are kept, the missing runs run, none twice; ``runs=`` extends it), :func:`status`
says how far it is. The runner plans the missing runs into chunks, hands them to an engine
(:mod:`hbr.campaign.engine`) and writes each chunk as it completes. A run that fails is recorded with
its error and the campaign goes on — unless the first chunk to complete holds no successful run at all:
then the spec is broken for every run, and the campaign stops with that chunk's first error.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, replace
from pathlib import Path

from hbr.campaign.engine import make_engine
from hbr.campaign.progress import progress_bar
from hbr.campaign.spec import Campaign
from hbr.campaign.store import Store

__all__ = ["CampaignError", "Status", "run", "resume", "status"]


class CampaignError(RuntimeError):
    """Every run of the first completed chunk failed: the campaign stopped (message: the first error)."""


@dataclass(frozen=True)
class Status:
    """How far a stored campaign is: runs planned, stored (done), failed and missing."""

    path: str
    runs: int
    done: int
    failed: int
    missing: int
    seed: int
    hbr_version: str

    def text(self) -> str:
        state = "complete" if self.missing == 0 else f"{self.missing} missing (resume to finish)"
        return (
            f"{self.path}: {self.done}/{self.runs} runs stored ({self.failed} failed), {state}; "
            f"master seed {self.seed}, written by hbr {self.hbr_version}"
        )


#: The smallest chunk the runner makes (unless ``chunk`` is smaller): one lockstep batch of the bus's
#: runs (:data:`hbr.campaign.worker.BATCH`).
MIN_CHUNK = 8


def _chunks(missing: list[int], chunk: int, workers: int) -> list[list[int]]:
    """Consecutive runs in chunks of at most ``chunk`` runs, each at most half of a worker's share
    of the runs still to plan, and no smaller than :data:`MIN_CHUNK`: chunks shrink towards the end of
    the campaign, so that the workers finish together (the last chunks of 50 paper runs left one worker
    idle ~0.3 s of a 5 s campaign, 2026-12-25). Sizes are whole lockstep batches (multiples of
    :data:`MIN_CHUNK` when ``chunk`` allows, all but the last chunk): a chunk of 25 ran its last run
    alone in a block of the core's lanes, idle lanes costing as much as busy ones. A chunk's size
    does not change its rows."""
    whole = MIN_CHUNK if chunk >= MIN_CHUNK else 1
    cap = chunk // whole * whole
    out = []
    i = 0
    while i < len(missing):
        left = len(missing) - i
        share = math.ceil(math.ceil(left / (2 * workers)) / whole) * whole
        size = max(min(MIN_CHUNK, chunk), min(cap, share))
        if left - size < min(MIN_CHUNK, chunk) and left <= chunk:  # no runt: the last takes the rest
            size = left
        out.append(missing[i : i + size])
        i += size
    return out


@dataclass(frozen=True)
class _EngineChoice:
    """The engine that runs the chunks ("inprocess" | "local" | "dask") on ``workers`` workers (or a Dask
    ``scheduler`` address / ``client``), as :func:`run` and :func:`resume` are given it."""

    name: str
    workers: int
    scheduler: str | None
    client: object

    def make(self):
        return make_engine(self.name, self.workers, self.scheduler, self.client)


def _execute(campaign: Campaign, store: Store, engine: _EngineChoice, progress: bool | None) -> Status:
    """Run the campaign's missing runs chunk by chunk into ``store``, writing each chunk as it completes."""
    done, n_failed = store.done_and_failed()
    missing = [i for i in range(campaign.runs) if i not in done]
    history_dir = None
    if campaign.keep_histories:
        history_dir = str(store.path / "histories")
        Path(history_dir).mkdir(exist_ok=True)
    if missing:
        eng = engine.make()
        with eng, progress_bar(campaign.runs, len(done), enabled=progress) as bar:
            any_success = bool(done) and n_failed < len(done)
            chunks = _chunks(missing, campaign.chunk, eng.workers)
            for done in eng.map(campaign, chunks, str(store.path), history_dir):
                if done.table is not None:  # not written by the worker: every run failed, or remote
                    errors = done.table.column("error")
                    all_failed = errors.null_count == 0
                    if all_failed and not any_success:
                        first = errors[0].as_py()
                        raise CampaignError(
                            f"run {done.runs[0]} failed, and so did every run of its chunk: {first}"
                        )
                    store.write_chunk(done.table)
                    any_success = any_success or not all_failed
                else:
                    any_success = True
                bar.advance(len(set(done.runs)))
    return status(store.path)


def run(
    campaign: Campaign,
    out: str | Path,
    *,
    engine: str = "local",
    workers: int = 1,
    scheduler: str | None = None,
    client=None,
    progress: bool | None = None,
) -> Status:
    """Run ``campaign`` into a new store at ``out`` with ``engine`` ("inprocess" | "local" | "dask")
    on ``workers`` workers (or a Dask ``scheduler`` address / ``client``). ``progress``: show a bar
    (None: when stderr is a terminal). Returns the store's :class:`Status`."""
    choice = _EngineChoice(engine, workers, scheduler, client)
    choice.make()  # validates before the store is made
    store = Store.create(out, campaign.to_dict())
    with store.writer():
        return _execute(campaign, store, choice, progress)


def load(out: str | Path) -> tuple[Campaign, Store]:
    """The campaign stored at ``out`` and its store."""
    store = Store(out)
    return Campaign.from_dict(store.manifest["spec"]), store


def resume(
    out: str | Path,
    *,
    runs: int | None = None,
    campaign: Campaign | None = None,
    engine: str = "local",
    workers: int = 1,
    scheduler: str | None = None,
    client=None,
    progress: bool | None = None,
) -> Status:
    """Continue the campaign stored at ``out``: its missing runs run, the stored ones are kept. ``runs``
    extends (or, never below what is stored, shortens) it; ``campaign``: the same campaign as a Python
    object, needed when its spec holds functions the manifest cannot import."""
    store = Store(out)
    spec = store.manifest["spec"]
    if campaign is None:
        campaign = Campaign.from_dict(spec)
    else:
        stored = {k: v for k, v in spec.items() if k not in ("runs", "chunk", "keep_histories")}
        if json.loads(json.dumps(campaign.identity())) != stored:
            raise ValueError(f"the given campaign differs from the one stored in {str(out)!r}")
    with store.writer():
        if runs is not None:
            campaign = replace(campaign, runs=runs)
            store.update_spec(campaign.to_dict())
        return _execute(campaign, store, _EngineChoice(engine, workers, scheduler, client), progress)


def status(out: str | Path) -> Status:
    """How far the campaign stored at ``out`` is."""
    store = Store(out)
    spec = store.manifest["spec"]
    done, failed = store.done_and_failed()
    runs = int(spec["runs"])
    return Status(
        path=str(out),
        runs=runs,
        done=len(done),
        failed=failed,
        missing=len(set(range(runs)) - done),
        seed=int(store.manifest["seed"]),
        hbr_version=str(store.manifest["hbr_version"]),
    )
