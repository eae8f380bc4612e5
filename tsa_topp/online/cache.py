"""The on-disk cache of prepared atlases: where it lives, the key, verified reads, atomic writes.

An atlas is stored as one ``.npz`` file named by a SHA-256 key of everything it depends on: every
field of :class:`~tsa_topp.TSAParams` and :class:`~tsa_topp.Limits`, the time budget, the atlas
spec (resolution, stroke range, intervals) and :data:`FORMAT_VERSION`. Any change of any of them
gives another key, so a changed device is never answered from a stale file: it is rebuilt.

Nothing read from disk is trusted. A file holds, beside its arrays, the key's description and a
SHA-256 :func:`checksum` of the arrays; :func:`load` returns the arrays only when the file reads
completely (any exception while reading counts: a truncated zip, a bad CRC, a missing member), its
description matches, its checksum matches and the caller's structural check (``validate``: the
atlas checks every node, :meth:`~tsa_topp.online.atlas.Atlas.stored_problem`) finds nothing wrong.
Anything else is discarded — the file deleted, one warning logged — and the caller rebuilds it.

The location is ``$TSA_TOPP_CACHE`` when set, else ``$XDG_CACHE_HOME/tsa-topp`` or
``~/.cache/tsa-topp``. Writes go to a temporary file, flushed to disk and renamed over the target,
so a reader (another process) sees either the old or the new file, never half of one; a writer
killed before the rename leaves its temporary file, which a later read or write deletes once it is
:data:`ORPHAN_AGE` old.
"""
from __future__ import annotations

import functools
import hashlib
import json
import logging
import os
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..errors import InvalidParameterError

__all__ = ["CACHE_ENV", "FORMAT_VERSION", "ORPHAN_AGE", "cache_dir", "cache_key", "checksum", "describe", "load",
           "save", "path_of"]

#: environment variable overriding the cache directory
CACHE_ENV = "TSA_TOPP_CACHE"
#: bumped whenever what a node stores or how it is computed changes: old files are then never read
#: (3: every node a cold-started ocp-jerk plan, its t_f* stored, the file checksummed; 4: the nodes
#: at the atlas's bent stroke coordinate and sin^(4/3) positions)
FORMAT_VERSION = 4
#: a temporary file this old [s] is an orphan of a killed writer (a save takes milliseconds; the
#: age leaves room for a slow disk, so that a live writer's file is never taken)
ORPHAN_AGE = 600.0

_LOG = logging.getLogger(__name__)
_TEMP_PREFIX = ".atlas-"
_RESERVED = ("description", "checksum")


def cache_dir() -> Path:
    """The cache directory (not created here): ``$TSA_TOPP_CACHE``, else the user cache dir.

    Read from the environment on every call (a changed variable is another directory), resolved
    once per distinct value: every online query asks for it."""
    get = os.environ.get
    env = get(CACHE_ENV)
    if env:  # the others do not matter then: one read (every online query asks)
        return _cache_dir(env, None, None)
    xdg = get("XDG_CACHE_HOME")
    return _cache_dir(None, xdg, None) if xdg else _cache_dir(None, None, get("HOME"))


@functools.lru_cache(maxsize=32)
def _cache_dir(env: str | None, xdg: str | None, home: str | None) -> Path:
    """:func:`cache_dir` of these environment values (``home``: what ``expanduser`` reads)."""
    if env:
        return Path(env)
    base = xdg or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tsa-topp"


def describe(params: Any, limits: Any, budget: float, spec: Any) -> str:
    """The canonical text of everything an atlas depends on (floats by repr: exact)."""
    doc = {"format": FORMAT_VERSION, "params": asdict(params), "limits": asdict(limits),
           "time_budget": budget, "spec": asdict(spec)}
    return json.dumps(doc, sort_keys=True, default=repr)


def cache_key(description: str) -> str:
    """SHA-256 hex digest of :func:`describe`'s text (the file name)."""
    return hashlib.sha256(description.encode()).hexdigest()


def path_of(description: str) -> Path:
    """The file that holds ``description``'s atlas (whether or not it exists)."""
    return cache_dir() / f"atlas-{cache_key(description)}.npz"


def checksum(arrays: dict[str, np.ndarray]) -> str:
    """SHA-256 hex digest of named arrays: every name, dtype, shape and byte, in name order."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}\0{a.dtype.str}\0{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _clean_orphans(directory: Path) -> None:
    """Delete the temporary files of writers killed before their rename (older than ORPHAN_AGE)."""
    now = time.time()
    try:
        for tmp in directory.glob(f"{_TEMP_PREFIX}*.npz"):
            if now - tmp.stat().st_mtime > ORPHAN_AGE:
                tmp.unlink(missing_ok=True)
    except OSError:  # a directory we cannot list or clean is not the reader's problem
        pass


def _read(path: Path, description: str, validate: Callable[[dict[str, np.ndarray]], str] | None) -> dict:
    """The file's arrays, or the reason they cannot be used (a str)."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}  # every member read (its CRC checked) here, inside the guard
    if any(k not in arrays for k in _RESERVED):
        return "no description or checksum"
    stored, digest = str(arrays.pop("description")), str(arrays.pop("checksum"))
    if stored != description:
        return "it describes another configuration"
    if digest != checksum(arrays):
        return "its checksum does not match its arrays"
    problem = validate(arrays) if validate is not None else ""
    return problem or arrays


def load(description: str, validate: Callable[[dict[str, np.ndarray]], str] | None = None
         ) -> dict[str, np.ndarray] | None:
    """The arrays stored under ``description``'s key, verified; None when there is nothing usable.

    Parameters
    ----------
    description : str — :func:`describe`'s text
    validate : callable, optional — ``validate(arrays)`` returns what is wrong with them ("" when
        nothing is): the caller's structural check

    Returns
    -------
    dict or None — None where no file exists, and where the file cannot be used: it fails to read
    (any exception), describes another configuration, fails its checksum or ``validate``. Such a
    file is deleted and one warning logged (``tsa_topp.online.cache``): the caller rebuilds it.
    """
    path = path_of(description)
    _clean_orphans(path.parent)
    try:
        got = _read(path, description, validate)
    except (FileNotFoundError, NotADirectoryError):  # nothing stored (the directory may not even be one)
        return None
    except Exception as exc:  # noqa: BLE001 — whatever a damaged file raises, it is rebuilt, never a crash
        got = " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
    if isinstance(got, dict):
        return got
    _LOG.warning("tsa-topp: discarded the atlas cache file %s (%s); it is rebuilt", path, got)
    try:
        path.unlink(missing_ok=True)
    except OSError:  # a read-only cache: the file stays, and is discarded again on the next read
        pass
    return None


def save(description: str, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``arrays`` (with the description and their checksum) under ``description``'s key
    atomically; returns the file written.

    Raises
    ------
    InvalidParameterError — the cache directory cannot be created or written (names it and
        :data:`CACHE_ENV`)
    """
    if any(k in arrays for k in _RESERVED):
        raise InvalidParameterError(f"array names {', '.join(_RESERVED)} are the cache's own")
    path = path_of(description)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        _clean_orphans(path.parent)
        fd, tmp = tempfile.mkstemp(prefix=_TEMP_PREFIX, suffix=".npz", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, description=np.array(description), checksum=np.array(checksum(arrays)), **arrays)
                fh.flush()
                os.fsync(fh.fileno())  # on disk before the rename: after a crash the old file or the new, whole
            os.chmod(tmp, 0o644)  # mkstemp makes it private; the cache is shared like any user cache
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    except OSError as exc:
        raise InvalidParameterError(
            f"atlas cache directory {path.parent} is not writable ({exc.strerror}); set {CACHE_ENV} "
            f"to a writable directory"
        ) from None
    return path
