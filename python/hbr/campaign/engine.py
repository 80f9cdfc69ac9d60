"""Engines: where a campaign's chunks run. Each hands chunks of run numbers to
:func:`hbr.campaign.worker.write_chunk`, which simulates them and writes their rows into the store in
the worker process, and yields a :class:`~hbr.campaign.worker.ChunkDone` per chunk as it completes: the
parent process only counts (results are not sent back through it). A Dask cluster whose workers run on
other machines returns the tables instead (the store is on this one), and the runner writes them. A
run's rows depend on its number and the spec only, so every engine and worker count gives the same
rows, bit for bit.

- ``"inprocess"``: this process, one chunk after another (``workers=1``).
- ``"local"``: a pool of ``workers`` processes on this machine, forked from a "forkserver" that has
  imported hbr (where the platform has one; "spawn" elsewhere): no state forked from the parent, the
  core's thread pools included, and a worker ready in ~30 ms rather than ~1 s once the server runs.
- ``"dask"``: Dask distributed — a ``LocalCluster`` of ``workers`` single-threaded processes, the
  scheduler at ``scheduler`` (an address, e.g. ``tcp://10.0.0.5:8786``) or a given
  ``dask.distributed.Client``. Every worker must have hbr installed (same version).
"""

from __future__ import annotations

import os
from collections.abc import Iterator

from hbr.campaign.spec import Campaign
from hbr.campaign.worker import ChunkDone, run_chunk, write_chunk

__all__ = ["ENGINES", "make_engine", "InProcessEngine", "LocalPoolEngine", "DaskEngine"]

ENGINES = ("inprocess", "local", "dask")

Chunks = list[list[int]]


class InProcessEngine:
    """Chunks run one after another in this process."""

    workers = 1

    def __enter__(self) -> InProcessEngine:
        return self

    def __exit__(self, *exc: object) -> None:
        return None

    def map(
        self, campaign: Campaign, chunks: Chunks, store_path: str, history_dir: str | None
    ) -> Iterator[ChunkDone]:
        for runs in chunks:
            yield write_chunk(campaign, runs, store_path, history_dir)


#: What the forkserver imports before it forks a pool's processes: everything a chunk needs.
PRELOAD = ["hbr.campaign.worker"]


def pool_context():
    """The multiprocessing context of the local pool: "forkserver" preloading :data:`PRELOAD` where the
    platform has it, else "spawn". The server starts with the first pool of this process (importing hbr
    there takes about a second, as a spawned process would) and serves every later pool: their
    processes fork from it with hbr imported (~30 ms to a worker's first chunk against 0.8-1.3 s
    spawned; 600 paper runs on 2 workers 2.8-3.3 s against 3.3-4.4 s, alternated, 2026-12-25). It
    forks from a process that has only imported modules, never from this one (whose thread pools
    may be running)."""
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return multiprocessing.get_context("spawn")
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(PRELOAD)  # no effect once the server runs (its modules are loaded)
    return ctx


def _adopt(environ: dict[str, str], path: list[str], cwd: str) -> None:
    """A pool process takes this process's environment, ``sys.path`` and working directory as they are
    when the pool starts (a forkserver's children would otherwise have the server's, from its start):
    e.g. ``HBR_CACHE_DIR`` set between two campaigns reaches the second one's workers."""
    import sys

    os.environ.clear()
    os.environ.update(environ)
    sys.path[:] = path
    os.chdir(cwd)


class LocalPoolEngine:
    """Chunks run on ``workers`` local processes: this one and a pool of ``workers - 1``
    (:func:`pool_context`). This process takes chunks too while the pool starts (the first pool of a
    process imports hbr in a fresh one, about a second) and whenever it has nothing to collect: a
    worker that has not started would leave a core idle that long."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool = None

    def __enter__(self) -> LocalPoolEngine:
        import sys
        from concurrent.futures import ProcessPoolExecutor

        self._pool = ProcessPoolExecutor(
            self.workers - 1,
            mp_context=pool_context(),
            initializer=_adopt,
            initargs=(dict(os.environ), list(sys.path), os.getcwd()),
        )
        return self

    def __exit__(self, *exc: object) -> None:
        if self._pool is not None:
            # Every chunk done: the workers only have to exit, which this process need not wait for
            # (0.16-0.24 s of a 5-8 s campaign, 2026-12-25; interpreter exit joins them). After an
            # error, wait: no worker may still write a chunk once the call has returned.
            self._pool.shutdown(wait=exc[0] is not None, cancel_futures=True)

    def map(
        self, campaign: Campaign, chunks: Chunks, store_path: str, history_dir: str | None
    ) -> Iterator[ChunkDone]:
        from collections import deque
        from concurrent.futures import FIRST_COMPLETED, wait

        todo = deque(chunks)
        # Two chunks in flight per pool process: one running, one queued behind it.
        depth = 2 * (self.workers - 1)
        running: set = set()
        try:
            while todo or running:
                while todo and len(running) < depth:
                    running.add(
                        self._pool.submit(write_chunk, campaign, todo.popleft(), store_path, history_dir)
                    )
                done = {f for f in running if f.done()}
                if not done and todo:
                    # Nothing to collect: this process runs the next chunk itself (in order: the chunks
                    # shrink towards the end, so that the workers finish together).
                    yield write_chunk(campaign, todo.popleft(), store_path, history_dir)
                    continue
                if not done:
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                for fut in done:
                    running.discard(fut)
                    yield fut.result()
        finally:
            for fut in running:
                fut.cancel()


class DaskEngine:
    """Chunks run on a Dask distributed cluster: a new ``LocalCluster`` of ``workers`` processes, the
    scheduler at ``scheduler``, or ``client``."""

    def __init__(self, workers: int = 2, scheduler: str | None = None, client=None) -> None:
        self.workers = workers
        self.scheduler = scheduler
        self._client = client
        self._owned: list[object] = []
        #: every worker runs on this machine (it writes the store itself)
        self.local = False

    def __enter__(self) -> DaskEngine:
        try:
            from dask.distributed import Client, LocalCluster
        except ImportError:
            raise ValueError(
                "engine 'dask' needs dask.distributed: pip install 'hbr[campaign]' (or 'dask[distributed]')"
            ) from None
        if self._client is None:
            if self.scheduler is not None:
                self._client = Client(self.scheduler)
            else:
                cluster = LocalCluster(
                    n_workers=self.workers, threads_per_worker=1, processes=True, dashboard_address=None
                )
                self._owned.append(cluster)
                self._client = Client(cluster)
            self._owned.insert(0, self._client)
        addresses = list(self._client.scheduler_info().get("workers", {}))
        self.workers = len(addresses) or self.workers
        self.local = bool(addresses) and all(_on_this_machine(a) for a in addresses)
        return self

    def __exit__(self, *exc: object) -> None:
        for obj in self._owned:
            obj.close()

    def map(
        self, campaign: Campaign, chunks: Chunks, store_path: str, history_dir: str | None
    ) -> Iterator[ChunkDone]:
        from dask.distributed import as_completed

        client = self._client
        [spec] = client.scatter([campaign], broadcast=True)
        if self.local:
            futures = [
                client.submit(write_chunk, spec, runs, store_path, history_dir, pure=False) for runs in chunks
            ]
        else:
            futures = [client.submit(_remote_chunk, spec, runs, pure=False) for runs in chunks]
        try:
            for fut in as_completed(futures):
                yield fut.result()
        finally:
            client.cancel(futures)


def _remote_chunk(campaign: Campaign, runs: list[int]) -> ChunkDone:
    """A chunk on a worker of another machine: its table goes back to the runner, which writes it (no
    histories: their directory is on this machine)."""
    return ChunkDone(list(runs), run_chunk(campaign, runs, None))


def _on_this_machine(address: str) -> bool:
    """Whether a Dask worker's address (``tcp://host:port``) is on this machine (it can write the store)."""
    import socket
    from urllib.parse import urlparse

    host = urlparse(address).hostname or ""
    if host in ("localhost", "127.0.0.1", "::1", socket.gethostname()):
        return True
    try:
        return host in socket.gethostbyname_ex(socket.gethostname())[2]
    except OSError:
        return False


def make_engine(engine: str = "local", workers: int = 1, scheduler: str | None = None, client=None):
    """The engine named ``engine`` ("local" with one worker runs in this process)."""
    if client is not None or scheduler is not None:
        engine = "dask"
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(map(repr, ENGINES))}; got {engine!r}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if engine == "dask":
        return DaskEngine(workers, scheduler, client)
    if engine == "inprocess" or workers == 1:
        return InProcessEngine()
    return LocalPoolEngine(workers)
