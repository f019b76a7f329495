"""Persistent result cache (diskcache) with corruption recovery, cross-process leases and in-process dedup.

Location: the ``directory`` argument, else ``$SLOSH_CACHE_DIR``, else ``~/.cache/slosh/results``.

Entries are ``.npz`` bytes (NumPy arrays and a JSON header, never pickles), so they load with any
Python/NumPy version and a damaged entry is *detected* (zip checksum, header key, array shapes) and
treated as missing: :meth:`Cache.get` returns None, deletes it, and the caller recomputes. Callers build
keys with :func:`make_key` from a JSON-ready description that must include every input of the result
(for sweeps: the full parameter set, the grid, the direction, the solver settings and
:data:`~slosh_core.versions.MODEL_VERSION` / ``KERNEL_VERSION``).

Computing something once (:meth:`Cache.claim`):

- in one process, the first caller of a key registers a :class:`concurrent.futures.Future`; later callers
  get that future and wait on it (no polling);
- across processes (and hosts sharing the directory), the first caller takes a *lease*: an entry added
  atomically with ``Cache.add`` that expires after ``lease`` seconds and is renewed by the owner after
  every stored piece. Others poll for the result. Guarantee: a piece is computed once while its owner
  lives and renews; if the owner dies, its lease runs out within ``lease`` seconds and a waiter takes
  over, resuming from the owner's last stored partial piece. If an owner stalls longer than ``lease``
  between renewals, a second process may compute the same piece; results are deterministic, so the only
  cost is the duplicated work. An owner on this host whose process is gone (``kill -9``) is detected by
  its pid and its lease broken at once instead of waited out; an owner on another host is only seen to
  be gone when its lease runs out (:meth:`Cache.holder` says who and when, for the waiter's message).

Faults heal by themselves: an index (``cache.db``) that SQLite cannot read as a database is moved aside
to ``cache.db.corrupt-<UTC timestamp>-<pid>`` (kept for inspection) and a new one is made, with one
``RuntimeWarning``; a full disk (:func:`is_full`) makes the call that meets it run without the cache
(its caller warns) and the next call tries the cache again.
"""

from __future__ import annotations

import errno
import hashlib
import io
import json
import math
import os
import sqlite3
import threading
import time
import uuid
import warnings
from concurrent.futures import Future
from pathlib import Path

import numpy as np

DEFAULT_LEASE = 60.0
"""Seconds a claim lives without renewal (the owner renews after every stored chunk, every ~0.2 s)."""


def default_directory() -> Path:
    """Return ``$SLOSH_CACHE_DIR`` or ``~/.cache/slosh/results``."""
    root = os.environ.get("SLOSH_CACHE_DIR") or os.path.join(os.path.expanduser("~"), ".cache", "slosh", "results")
    return Path(root)


def make_key(kind: str, description: dict) -> str:
    """Return ``'<kind>/<sha256>'`` of the canonical JSON of ``description`` (floats round-trip exactly)."""
    text = json.dumps(description, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return f"{kind}/{hashlib.sha256(text.encode()).hexdigest()}"


def encode(key: str, arrays: dict[str, np.ndarray], header: dict | None = None) -> bytes:
    """Return ``.npz`` bytes holding ``arrays``, ``header`` (JSON) and ``key``."""
    buf = io.BytesIO()
    meta = json.dumps({"key": key, "header": header or {}}, allow_nan=True)
    np.savez(buf, __meta__=np.array(meta), **{k: np.asarray(v) for k, v in arrays.items()})
    return buf.getvalue()


def decode(key: str, blob) -> tuple[dict[str, np.ndarray], dict]:
    """Return ``(arrays, header)`` of an :func:`encode` blob; raise ``ValueError`` if it is damaged or not ``key``'s."""
    if not isinstance(blob, (bytes, bytearray)):
        raise ValueError(f"entry is a {type(blob).__name__}, not bytes")
    try:
        with np.load(io.BytesIO(blob), allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as exc:  # zip/format errors come in many types
        raise ValueError(f"entry is unreadable: {type(exc).__name__}: {exc}") from exc
    try:
        meta = json.loads(str(arrays.pop("__meta__")))
    except (KeyError, ValueError) as exc:
        raise ValueError("entry has no readable header") from exc
    if meta.get("key") != key:
        raise ValueError("entry belongs to another key")
    return arrays, meta.get("header", {})


class Cache:
    """A diskcache-backed store of result pieces (see the module docstring for keys and guarantees).

    ``directory``: where (None: :func:`default_directory`); ``size_limit`` bytes before diskcache evicts
    least-recently stored entries; ``lease`` seconds a claim lives without renewal.
    """

    _inflight: dict[tuple[str, str], Future] = {}
    _inflight_lock = threading.Lock()

    def __init__(self, directory: str | os.PathLike | None = None, size_limit: int = 2**30,
                 lease: float = DEFAULT_LEASE) -> None:
        self.directory = Path(directory) if directory is not None else default_directory()
        self.directory.mkdir(parents=True, exist_ok=True)
        self._dc = _open_index(self.directory, size_limit)
        self.lease = float(lease)
        self.owner = f"{os.uname().nodename}:{os.getpid()}:{uuid.uuid4().hex[:8]}"

    def __repr__(self) -> str:
        return f"Cache({str(self.directory)!r})"

    # -- plain storage -------------------------------------------------------------------------------
    def get(self, key: str) -> tuple[dict[str, np.ndarray], dict] | None:
        """Return ``(arrays, header)`` stored at ``key``, or None if absent, unreadable or damaged (then deleted)."""
        try:
            blob = self._dc.get(key, default=None, retry=True)
        except Exception:  # noqa: BLE001 - an entry diskcache cannot read (bad pickle, missing file) is a miss
            self.delete(key)
            return None
        if blob is None:
            return None
        try:
            return decode(key, blob)
        except ValueError:
            self.delete(key)
            return None

    def put(self, key: str, arrays: dict[str, np.ndarray], header: dict | None = None) -> None:
        """Store ``arrays`` and ``header`` at ``key`` (replacing what was there)."""
        self._dc.set(key, encode(key, arrays, header), retry=True)

    def put_many(self, items: dict[str, tuple[dict, dict]], delete: tuple[str, ...] = ()) -> None:
        """Store several ``key: (arrays, header)`` pieces and delete ``delete`` in one transaction."""
        blobs = {k: encode(k, a, h) for k, (a, h) in items.items()}
        with self._dc.transact(retry=True):
            for k, b in blobs.items():
                self._dc.set(k, b, retry=True)
            for k in delete:
                self._dc.delete(k, retry=True)

    def delete(self, key: str) -> None:
        """Remove ``key`` if present."""
        try:
            self._dc.delete(key, retry=True)
        except Exception:  # noqa: BLE001 - deleting a damaged entry must not fail the caller
            pass

    def __contains__(self, key: str) -> bool:
        return key in self._dc

    def raw(self):
        """Return the underlying ``diskcache.Cache`` (for maintenance and tests)."""
        return self._dc

    def clear(self) -> None:
        """Remove every entry."""
        self._dc.clear(retry=True)

    def close(self) -> None:
        self._dc.close()

    # -- computing once ------------------------------------------------------------------------------
    def claim(self, key: str) -> tuple[str, Future | None]:
        """Try to become the one computing ``key``.

        Returns ``('owner', future)``: compute, then :meth:`finish` (or :meth:`fail`) with ``future`` (also
        when the disk is too full to write the lease: then only this process's callers are deduplicated);
        ``('thread', future)``: another thread of this process computes it, wait on ``future``;
        ``('process', None)``: another process holds the lease, poll :meth:`get` / :meth:`claim` again.
        """
        ident = (str(self.directory), key)
        with Cache._inflight_lock:
            found = Cache._inflight.get(ident)
            if found is not None:
                return "thread", found
            if not self._take_lease(key):
                return "process", None
            future: Future = Future()
            Cache._inflight[ident] = future
            return "owner", future

    def renew(self, keys) -> None:
        """Extend this owner's leases of ``keys`` by another ``lease`` seconds (none on a full disk: they expire)."""
        for key in keys:
            lk = self._lease_key(key)
            try:
                if self._dc.get(lk, retry=True) == self.owner:
                    self._dc.touch(lk, expire=self.lease, retry=True)
                else:  # expired and possibly taken: take it back if it is free
                    self._dc.add(lk, self.owner, expire=self.lease, retry=True)
            except sqlite3.OperationalError as exc:
                if not is_full(exc):
                    raise

    def finish(self, key: str, future: Future, value=None) -> None:
        """Release the claim of ``key`` and resolve its in-process waiters with ``value``."""
        self._release(key)
        future.set_result(value)

    def fail(self, key: str, future: Future, exc: BaseException) -> None:
        """Release the claim of ``key``; in-process waiters see ``exc`` and may claim it themselves."""
        self._release(key)
        future.set_exception(exc)

    def _release(self, key: str) -> None:
        lk = self._lease_key(key)
        with Cache._inflight_lock:
            Cache._inflight.pop((str(self.directory), key), None)
        try:
            with self._dc.transact(retry=True):
                if self._dc.get(lk) == self.owner:
                    self._dc.delete(lk)
        except Exception:  # noqa: BLE001 - a lease left behind expires by itself
            pass

    def holder(self, key: str) -> tuple[str, float] | None:
        """Return ``(owner, seconds until its lease runs out)`` of the lease on ``key``, or None if it is free.

        ``owner`` is ``'host:pid:tag'``.
        """
        try:
            owner, expires = self._dc.get(self._lease_key(key), default=None, expire_time=True, retry=True)
        except Exception:  # noqa: BLE001 - an unreadable lease is reported as free; the next claim retries
            return None
        if owner is None:
            return None
        return str(owner), (math.inf if expires is None else max(0.0, expires - time.time()))

    def _take_lease(self, key: str) -> bool:
        """Add this owner's lease on ``key``, breaking a lease whose owner process on this host is gone;
        return whether this owner holds it (True as well when the disk is too full to write it)."""
        lk = self._lease_key(key)
        try:
            if self._dc.add(lk, self.owner, expire=self.lease, retry=True):
                return True
            with self._dc.transact(retry=True):
                owner = self._dc.get(lk)
                if owner is None or not _owner_is_dead(str(owner)):
                    return False
                self._dc.delete(lk)
            return self._dc.add(lk, self.owner, expire=self.lease, retry=True)
        except sqlite3.OperationalError as exc:
            if is_full(exc):
                return True
            raise

    @staticmethod
    def _lease_key(key: str) -> str:
        return "lease/" + key


def is_full(exc: BaseException) -> bool:
    """Return whether ``exc`` says the disk (or the database) is full: ``ENOSPC``/``EDQUOT`` or SQLite's
    "database or disk is full"."""
    if isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return True
    return isinstance(exc, sqlite3.OperationalError) and "full" in str(exc)


def _owner_is_dead(owner: str) -> bool:
    """Return whether the owner ``'host:pid:tag'`` of a lease is a process of this host that no longer exists."""
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    if host != os.uname().nodename or not pid.isdigit():
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return True
    except OSError:  # alive but another user's (EPERM), or a pid this platform cannot check
        return False
    return False


def _open_index(directory: Path, size_limit: int):
    """Return the ``diskcache.Cache`` at ``directory``; an index SQLite cannot read (not a database,
    malformed) is moved aside to ``cache.db.corrupt-<UTC timestamp>-<pid>``, with one warning, and a new one made."""
    import diskcache

    def open_():
        dc = diskcache.Cache(str(directory), size_limit=size_limit, timeout=60)
        try:
            len(dc)  # reads the index: a damaged one fails here if not already on opening
        except BaseException:
            dc.close()
            raise
        return dc

    try:
        return open_()
    except sqlite3.DatabaseError as exc:
        if isinstance(exc, sqlite3.OperationalError):  # locked, full, unopenable: not damage
            raise
        stamp = f"{time.strftime('%Y%m%dT%H%M%SZ', time.gmtime())}-{os.getpid()}"
        kept = directory / f"cache.db.corrupt-{stamp}"
        for suffix in ("", "-wal", "-shm"):
            try:
                os.replace(directory / f"cache.db{suffix}", directory / f"cache.db{suffix}.corrupt-{stamp}")
            except FileNotFoundError:  # no journal, or another process moved it first
                pass
        warnings.warn(f"the result cache index in {directory} was unreadable ({exc}); it was moved to {kept} "
                      "and a new, empty index was made", RuntimeWarning, stacklevel=2)
        return open_()


def resolve_cache(cache=None, cache_dir: str | os.PathLike | None = None) -> Cache | None:
    """Return the :class:`Cache` to use: ``False`` → None (no caching); a :class:`Cache` → itself;
    None → the cache at ``cache_dir`` (or :func:`default_directory`).

    An explicit ``cache_dir`` that cannot be opened raises ``ValueError``; if the *default* location
    cannot be opened (read-only home, …), or the disk is full (:func:`is_full`), a warning is issued and
    the work runs without a cache (a full disk: for this call; the next one tries again).
    """
    if cache is False:
        return None
    if isinstance(cache, Cache):
        return cache
    if cache is None or cache is True:
        directory = Path(cache_dir) if cache_dir is not None else default_directory()
        try:
            return _open(directory)
        except Exception as exc:  # noqa: BLE001 - OSError, sqlite3 errors, diskcache timeouts
            if is_full(exc):
                warnings.warn(f"the result cache at {directory} cannot be opened: {exc}; this call runs without "
                              "a cache", RuntimeWarning, stacklevel=3)
                return None
            if cache_dir is not None:
                raise ValueError(f"cache_dir = {str(cache_dir)!r} cannot be used: {exc}") from exc
            warnings.warn(f"the result cache at {directory} cannot be used ({exc}); running without a cache",
                          RuntimeWarning, stacklevel=3)
            return None
    raise TypeError(f"cache = {cache!r} is not allowed: use None (default location), False (off) or a Cache")


_OPEN: dict[str, Cache] = {}
_OPEN_LOCK = threading.Lock()


def _open(directory: Path) -> Cache:
    key = str(directory.expanduser().resolve())
    with _OPEN_LOCK:
        if key not in _OPEN:
            _OPEN[key] = Cache(key)
        return _OPEN[key]
