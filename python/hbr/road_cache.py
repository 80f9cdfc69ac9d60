"""The on-disk cache of reduced road bases: built once, reused by every pass with the same road.

A basis is stored as one ``.npz`` file (plain arrays, no pickle) named by its key — the SHA-256 of
everything that changes the basis (pavement, mesh, element, boundary, bonding, wheel paths, tolerance,
probe, and the core's model version) — with a SHA-256 checksum of its arrays inside. Files are written
to a temporary name in the same folder and renamed (atomic), under a per-key lock so two processes
building the same key do not both build it. A truncated, corrupted or stale file is reported in one
line on stderr, removed and rebuilt — never used.

Folder: ``$HBR_CACHE_DIR`` when set, else the platform's user cache folder + ``hbr`` (Linux
``$XDG_CACHE_HOME/hbr`` or ``~/.cache/hbr``, macOS ``~/Library/Caches/hbr``, Windows
``%LOCALAPPDATA%\\hbr\\Cache``), subfolder ``reduced``.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)

__all__ = ["cache_dir", "basis_key", "load", "save", "entries", "clear", "lock"]

SUFFIX = ".npz"


def cache_dir() -> Path:
    """The folder reduced bases are cached in (created on first write)."""
    env = os.environ.get("HBR_CACHE_DIR")
    if env:
        base = Path(env)
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches" / "hbr"
    elif os.name == "nt":
        base = Path(os.environ.get("LOCALAPPDATA", Path.home() / "AppData" / "Local")) / "hbr" / "Cache"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "hbr"
    return base / "reduced"


def model_version() -> int:
    """The core's reduced-model version (part of every key)."""
    from hbr import _core

    return int(_core.reduced_model_version())


def basis_key(content: dict) -> str:
    """SHA-256 (hex) of the canonical JSON of ``content`` plus the model version."""
    text = json.dumps({"version": model_version(), **content}, sort_keys=True, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
        h.update(a.reshape(-1).view(np.uint8))  # the bytes of tobytes(), hashed where they are
    return h.hexdigest()


def _path(key: str) -> Path:
    return cache_dir() / f"{key}{SUFFIX}"


def _reject(path: Path, why: str) -> None:
    log.warning("[hbr] reduced road cache: %s %s; rebuilding", path.name, why)
    with contextlib.suppress(OSError):
        path.unlink()


#: Bases read in this process, by file: (the file's identity when read, arrays, metadata). A campaign
#: or a study runs many passes on one road: each finds its basis here instead of reading and
#: checksumming the file again (~5 ms on the coarse mesh, ~0.3 s on the default one). The entry is used
#: only while the file is the one read (same inode, size and modification time): a file replaced,
#: rebuilt, truncated or removed since is read (and checked) again. The few most recent are kept.
_MEMO: dict[str, tuple[tuple[int, int, int], dict[str, np.ndarray], dict]] = {}
_MEMO_SIZE = 2


def _identity(path: Path) -> tuple[int, int, int] | None:
    try:
        st = path.stat()
    except OSError:
        return None
    return (st.st_ino, st.st_size, st.st_mtime_ns)


def load(key: str) -> tuple[dict[str, np.ndarray], dict] | None:
    """The cached arrays and metadata for ``key``, or None when absent or unusable (then reported).
    The arrays are read-only (a basis read once in the process is shared by the passes that use it)."""
    path = _path(key)
    ident = _identity(path)
    if ident is None or not path.is_file():
        return None
    hit = _MEMO.get(str(path))
    if hit is not None and hit[0] == ident:
        return hit[1], hit[2]
    try:
        with np.load(path, allow_pickle=False) as data:
            meta = json.loads(str(data["_meta"]))
            arrays = {k: data[k] for k in data.files if k != "_meta"}
    except Exception as exc:  # a truncated or garbled zip, a missing member, bad JSON
        _reject(path, f"is unreadable ({type(exc).__name__}: {exc})")
        return None
    if meta.get("version") != model_version() or meta.get("key") != key:
        _reject(path, f"is stale (model version {meta.get('version')}, now {model_version()})")
        return None
    if meta.get("checksum") != _checksum(arrays):
        _reject(path, "fails its checksum (corrupted)")
        return None
    for a in arrays.values():
        a.flags.writeable = False
    _MEMO.pop(str(path), None)
    _MEMO[str(path)] = (ident, arrays, meta)
    while len(_MEMO) > _MEMO_SIZE:
        _MEMO.pop(next(iter(_MEMO)))
    return arrays, meta


def save(key: str, arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write atomically: a temporary file in the cache folder, flushed, then renamed onto the key."""
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    meta = {**meta, "version": model_version(), "key": key, "checksum": _checksum(arrays)}
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=f".{key[:16]}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez(fh, _meta=np.array(json.dumps(meta)), **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, _path(key))
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return _path(key)


@contextlib.contextmanager
def lock(key: str):
    """An exclusive per-key lock (a lock file, flock on POSIX): one process builds, the others wait and
    then find the result in the cache."""
    folder = cache_dir()
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / f".{key}.lock", "a+b") as fh:
        try:
            import fcntl
        except ImportError:  # pragma: no cover - Windows: atomic rename alone keeps files whole
            yield
            return
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def entries() -> list[dict]:
    """What is cached: per file its key, size (bytes), and the description stored with it."""
    folder = cache_dir()
    out = []
    for path in sorted(folder.glob(f"*{SUFFIX}")) if folder.is_dir() else []:
        desc: dict = {}
        try:
            with np.load(path, allow_pickle=False) as data:
                desc = json.loads(str(data["_meta"])).get("description", {})
        except Exception:
            desc = {"unreadable": True}
        out.append({"key": path.stem, "path": str(path), "bytes": path.stat().st_size, **desc})
    return out


def clear() -> tuple[int, int]:
    """Remove every cached basis (and stale temporary and lock files): (files removed, bytes freed)."""
    folder = cache_dir()
    n = size = 0
    if folder.is_dir():
        for path in (
            list(folder.glob(f"*{SUFFIX}")) + list(folder.glob(".*.tmp")) + list(folder.glob(".*.lock"))
        ):
            with contextlib.suppress(OSError):
                s = path.stat().st_size
                path.unlink()
                if path.suffix == SUFFIX:
                    n, size = n + 1, size + s
    return n, size
