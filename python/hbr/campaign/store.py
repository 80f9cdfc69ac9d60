"""A campaign's store: a directory with a manifest and a Parquet dataset, safe against crashes.

Layout::

    DIR/manifest.json          spec (hbr.campaign.Campaign.to_dict), hbr version, master seed, created
    DIR/chunks/runs-0000000-0000049.parquet   one file per chunk of runs, written atomically
    DIR/histories/run-0000012.npz             time histories, only with keep_histories

A chunk is written to a temporary file in ``chunks/``, flushed to disk and renamed into place
(``os.replace`` is atomic on POSIX): a chunk is either complete or absent, never half-written. The runs
a store holds are the ``run`` values of its chunk files; a resumed campaign runs the others.

Rows: one per (run, vehicle, passenger) — ``run``, ``vehicle`` (index in the traffic stream, 0 = the
base scenario's bus), ``vehicle_type``, ``passenger``, the sampled fields (``seed`` is the roughness
seed), the flat comfort metrics of :meth:`hbr.result.Result.metrics` (units in the names) and
``error`` (null; a failed run is one row with its error message and nulls elsewhere).
"""

from __future__ import annotations

import json
import os
import time
from contextlib import contextmanager
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

__all__ = ["Store", "MANIFEST", "STORE_FORMAT", "write_chunk_file"]

MANIFEST = "manifest.json"
#: Version of the store's layout (bumped when it changes incompatibly).
STORE_FORMAT = 1


def _atomic_write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "wb") as fh:
        fh.write(data)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def write_chunk_file(chunk_dir: Path, table: pa.Table) -> Path:
    """Write one chunk's rows into ``chunk_dir`` atomically (temporary file, fsync, rename), named by its
    run range: what :meth:`Store.write_chunk` does, callable by a worker process that holds no
    :class:`Store` (the parent holds the writer lock)."""
    runs = table.column("run").to_pylist()
    name = f"runs-{min(runs):07d}-{max(runs):07d}.parquet"
    final = Path(chunk_dir) / name
    if final.exists():
        raise RuntimeError(
            f"chunk {name} already exists in {final.parent.parent}: a run would be stored twice"
        )
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, compression="zstd")
    _atomic_write_bytes(final, sink.getvalue().to_pybytes())
    return final


class Store:
    """The store at ``path`` (see the module docstring). :meth:`create` makes a new one, the
    constructor opens an existing one."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        manifest = self.path / MANIFEST
        if not manifest.is_file():
            raise ValueError(
                f"{str(self.path)!r} is not a campaign store (no {MANIFEST}); start one with hbr campaign run"
            )
        self.manifest = json.loads(manifest.read_text())
        if self.manifest.get("format") != STORE_FORMAT:
            raise ValueError(
                f"{str(self.path)!r} has store format {self.manifest.get('format')!r}; this hbr reads "
                f"format {STORE_FORMAT}"
            )

    @classmethod
    def create(cls, path: str | Path, spec: dict[str, object]) -> Store:
        """A new store for the campaign ``spec`` (:meth:`Campaign.to_dict`). Refuses a directory that
        already holds a store (resume it instead) or other files."""
        import hbr

        path = Path(path)
        if (path / MANIFEST).exists():
            raise ValueError(
                f"{str(path)!r} already holds a campaign; continue it with `hbr campaign resume {path}` "
                "or choose another --out"
            )
        if path.exists() and any(path.iterdir()):
            raise ValueError(f"--out {str(path)!r} is a non-empty directory that is not a campaign store")
        (path / "chunks").mkdir(parents=True, exist_ok=True)
        manifest = {
            "format": STORE_FORMAT,
            "hbr_version": hbr.__version__,
            "seed": spec["seed"],
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "spec": spec,
        }
        _atomic_write_bytes(path / MANIFEST, json.dumps(manifest, indent=2).encode())
        return cls(path)

    @contextmanager
    def writer(self):
        """Hold the store's writer lock (``DIR/.writer.lock``, an advisory ``flock``) while a campaign
        runs: a second run or resume of the same store fails at once instead of computing runs twice.
        Released when the process ends, however it ends."""
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX: no lock
            yield
            return
        with open(self.path / ".writer.lock", "a") as fh:
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                raise ValueError(
                    f"another process is running the campaign in {str(self.path)!r}; wait for it or stop it"
                ) from None
            try:
                yield
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)

    def update_spec(self, spec: dict[str, object]) -> None:
        """Record a changed spec (more runs, another chunk size) in the manifest, atomically."""
        self.manifest["spec"] = spec
        _atomic_write_bytes(self.path / MANIFEST, json.dumps(self.manifest, indent=2).encode())

    # ---- chunks ---------------------------------------------------------------------------------

    @property
    def chunk_dir(self) -> Path:
        return self.path / "chunks"

    def chunk_files(self) -> list[Path]:
        return sorted(self.chunk_dir.glob("runs-*.parquet"))

    def write_chunk(self, table: pa.Table) -> Path:
        """Write one chunk's rows atomically (temporary file, fsync, rename); named by its run range."""
        return write_chunk_file(self.chunk_dir, table)

    def runs_and_errors(self) -> list[tuple[int, str | None]]:
        """(run, error message or None) of every stored run, in one read of the two columns per chunk
        (``ParquetFile.read``: 1.9 ms a chunk file, where ``read_table`` took 3.5 ms a column set)."""
        out: list[tuple[int, str | None]] = []
        for f in self.chunk_files():
            with pq.ParquetFile(f) as pf:
                t = pf.read(columns=["run", "error"])
            out.extend(zip(t.column("run").to_pylist(), t.column("error").to_pylist(), strict=True))
        return out

    def done_runs(self) -> set[int]:
        """The runs the store holds (completed or failed)."""
        return {run for run, _ in self.runs_and_errors()}

    def done_and_failed(self) -> tuple[set[int], int]:
        """The runs the store holds and how many of them failed, from one read of the chunks."""
        stored = self.runs_and_errors()
        return {run for run, _ in stored}, sum(err is not None for _, err in stored)

    def read(self, *, errors: bool = False) -> pa.Table:
        """All rows, sorted by (run, vehicle, passenger order); ``errors=True`` keeps failed runs' rows."""
        tables = [pq.read_table(f) for f in self.chunk_files()]
        if not tables:
            return pa.table({"run": pa.array([], pa.int64())})
        table = pa.concat_tables(tables, promote_options="permissive")
        if "row" in table.column_names:
            table = table.sort_by([("run", "ascending"), ("row", "ascending")])
        if not errors and "error" in table.column_names:
            import pyarrow.compute as pc

            table = table.filter(pc.is_null(table.column("error")))
        return table

    def failures(self) -> list[tuple[int, str]]:
        """(run, error message) of every failed run, by run."""
        return sorted((run, err) for run, err in self.runs_and_errors() if err is not None)

    def history_path(self, run: int, vehicle: int) -> Path:
        (self.path / "histories").mkdir(exist_ok=True)
        return self.path / "histories" / f"run-{run:07d}-vehicle-{vehicle}.npz"
