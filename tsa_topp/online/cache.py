"""The on-disk cache of prepared atlases: where it lives, the key, atomic reads and writes.

An atlas is stored as one ``.npz`` file named by a SHA-256 key of everything it depends on: every
field of :class:`~tsa_topp.TSAParams` and :class:`~tsa_topp.Limits`, the time budget, the atlas
spec (resolution, stroke range, intervals) and :data:`FORMAT_VERSION`. Any change of any of them
gives another key, so a changed device is never answered from a stale file: it is rebuilt. The file
also holds the key's description; a file whose description does not match its name (a hash
collision, a hand-copied file) is ignored and rebuilt.

The location is ``$TSA_TOPP_CACHE`` when set, else ``$XDG_CACHE_HOME/tsa-topp`` or
``~/.cache/tsa-topp``. Writes go to a temporary file renamed over the target, so a reader (another
process) sees either the old or the new file, never half of one.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from dataclasses import asdict
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import InvalidParameterError

__all__ = ["CACHE_ENV", "FORMAT_VERSION", "cache_dir", "cache_key", "load", "save"]

#: environment variable overriding the cache directory
CACHE_ENV = "TSA_TOPP_CACHE"
#: bumped whenever what a node stores or how it is computed changes: old files are then never read
FORMAT_VERSION = 2


def cache_dir() -> Path:
    """The cache directory (not created here): ``$TSA_TOPP_CACHE``, else the user cache dir."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "tsa-topp"


def describe(params: Any, limits: Any, budget: float, spec: Any) -> str:
    """The canonical text of everything an atlas depends on (floats by repr: exact)."""
    doc = {"format": FORMAT_VERSION, "params": asdict(params), "limits": asdict(limits),
           "time_budget": budget, "spec": asdict(spec)}
    return json.dumps(doc, sort_keys=True, default=repr)


def cache_key(description: str) -> str:
    """SHA-256 hex digest of :func:`describe`'s text (the file name)."""
    return hashlib.sha256(description.encode()).hexdigest()


def _path(key: str) -> Path:
    return cache_dir() / f"atlas-{key}.npz"


def load(description: str) -> dict[str, np.ndarray] | None:
    """The arrays stored under ``description``'s key, or None (no file, unreadable, or a file
    whose stored description differs: never a stale answer)."""
    path = _path(cache_key(description))
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["description"]) != description:
                return None
            return {k: data[k] for k in data.files if k != "description"}
    except (OSError, KeyError, ValueError):
        return None


def save(description: str, arrays: dict[str, np.ndarray]) -> Path:
    """Write ``arrays`` under ``description``'s key atomically; returns the file written.

    Raises
    ------
    InvalidParameterError — the cache directory cannot be created or written (names it and
        :data:`CACHE_ENV`)
    """
    path = _path(cache_key(description))
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".atlas-", suffix=".npz", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as fh:
                np.savez(fh, description=np.array(description), **arrays)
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
