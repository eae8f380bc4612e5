"""What a task is and the journal of finished tasks.

A task's key (:func:`task_key`) hashes its canonical inputs (:func:`canonical`) and the code that runs
it (:func:`code_version`); the journal (:class:`Journal`, a JSON-lines file: a header line, then one
record per finished task) lets a re-run with ``resume`` skip every task it holds, and refuses a
journal of other inputs or other code (:func:`check_resume`).
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import json
import logging
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from tsa_topp.errors import InvalidParameterError

__all__ = ["canonical", "dumps", "encode", "short", "code_version", "task_key", "NUMERICS", "FORMAT", "journal_for",
           "read_journal", "differences", "head", "resumable", "check_resume", "Journal"]

#: Format of the journal's header line.
FORMAT = 1
_LOG = logging.getLogger("tsa_topp.analysis.sweep")


# --- what a task is: its canonical inputs, its key, the code that runs it --------------------------
def canonical(obj: Any) -> Any:
    """A JSON-ready, exact description of ``obj`` (a task's inputs) for hashing and for messages.

    Dataclasses become ``{"__type__": name, field: value, ...}``, mappings keep their order,
    tuples and lists become lists, numpy scalars and arrays Python numbers and lists, enums their
    value; floats stay floats (``json`` writes them exactly, ``repr``). Anything else is its ``repr``.
    """
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"__type__": type(obj).__qualname__,
                **{f.name: canonical(getattr(obj, f.name)) for f in dataclasses.fields(obj)}}
    if isinstance(obj, dict):
        return {str(k): canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return {"__ndarray__": str(obj.dtype), "shape": list(obj.shape), "data": canonical(obj.ravel().tolist())}
    if isinstance(obj, np.generic):
        return canonical(obj.item())
    if isinstance(obj, enum.Enum):
        return canonical(obj.value)
    if obj is None or isinstance(obj, (bool, int, float, str)):
        return obj
    return repr(obj)


def dumps(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), ensure_ascii=False, allow_nan=True, default=encode)


#: The distributions whose versions enter :func:`code_version` (their arithmetic is the tasks')
NUMERICS = ("numpy", "scipy", "casadi", "ruckig", "numba", "llvmlite", "control", "toppra")


@functools.lru_cache(maxsize=None)
def code_version(modules: tuple[str, ...] = ()) -> str:
    """The version of the code a sweep runs: ``tsa-topp <version>+<hash>``, the hash (12 hex digits)
    of every ``.py`` file of the installed ``tsa_topp`` packages (core, baselines, analysis), of
    ``modules`` (more importable modules whose code the tasks run, e.g. ``("tests.soak",)``) and of
    the installed versions of the numerical packages the tasks compute with (:data:`NUMERICS`).

    Any change to that code changes the version: a journal written by other code is not resumed, and
    a Dask worker that runs other code is refused."""
    import importlib
    from importlib import metadata

    import tsa_topp

    h = hashlib.sha256()
    for name in NUMERICS:
        try:
            h.update(f"{name} {metadata.version(name)}\n".encode())
        except metadata.PackageNotFoundError:
            h.update(f"{name} -\n".encode())
    roots = []
    for name in ("tsa_topp", "tsa_topp.baselines", "tsa_topp.analysis"):
        roots += [Path(p) for p in importlib.import_module(name).__path__]
    files = sorted({f for r in roots for f in r.rglob("*.py") if "__pycache__" not in f.parts})
    for name in modules:
        files.append(Path(importlib.import_module(name).__file__))
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return f"tsa-topp {tsa_topp.__version__}+{h.hexdigest()[:12]}"


def task_key(inputs: Any, code: str) -> str:
    """The key of a task: 20 hex digits of the SHA-256 of its canonical inputs and the code version."""
    return hashlib.sha256((code + "\n" + dumps(canonical(inputs))).encode()).hexdigest()[:20]


def short(inputs: Any, width: int = 300) -> str:
    text = dumps(canonical(inputs))
    return text if len(text) <= width else text[: width - 1] + "…"


# --- the journal -----------------------------------------------------------------------------------
def journal_for(out: str | Path) -> Path:
    """The journal beside an output file: ``OUT.tasks.jsonl``."""
    out = Path(out)
    return out.with_name(out.name + ".tasks.jsonl")


def read_journal(path: str | Path) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    """The header and the records of a journal (the last line is skipped when a kill cut it short);
    ``(None, [])`` when there is no such file."""
    path = Path(path)
    if not path.exists():
        return None, []
    lines = path.read_text(encoding="utf-8").splitlines()
    if not lines:
        return None, []
    try:
        head = json.loads(lines[0])
    except json.JSONDecodeError:
        head = None
    if not isinstance(head, dict) or head.get("tsa_topp_sweep") != FORMAT:
        raise InvalidParameterError(f"resume = {str(path)!r} is not a sweep journal (its first line is no header)")
    records = []
    for line in lines[1:]:
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:   # a record cut short by a kill: that task runs again
            continue
    return head, records


def differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in list(dict.fromkeys([*old, *new])):
            out += differences(old.get(k, "<absent>"), new.get(k, "<absent>"), f"{prefix}{k}.")
        return out
    return [] if old == new else [f"{prefix[:-1] or 'header'} ({short(old, 60)} there, {short(new, 60)} now)"]


def head(label: str, header: dict[str, Any] | None, modules: Sequence[str] = ()) -> dict[str, Any]:
    return {"tsa_topp_sweep": FORMAT, "label": label, "code": code_version(tuple(modules)),
            "header": canonical(header or {})}


def resumable(path: Path, head: dict[str, Any]) -> list[dict[str, Any]] | None:
    """The records of the journal at ``path`` if it was written for ``head`` (None: no journal);
    InvalidParameterError for a journal of other inputs, other code or another sweep."""
    old, records = read_journal(path)
    if old is None:
        return None
    diff = differences({"code": old.get("code"), **(old.get("header") or {})},
                        {"code": head["code"], **head["header"]})
    if diff or old.get("label") != head["label"]:
        raise InvalidParameterError(
            f"resume = {str(path)!r} was written for other inputs or other code: "
            f"{'; '.join(diff[:4]) or 'another sweep, ' + repr(old.get('label'))}; remove it or run without resume")
    return records


def check_resume(journal: str | Path, header: dict[str, Any] | None, label: str = "sweep",
                 modules: Sequence[str] = ()) -> None:
    """Refuse at once (InvalidParameterError) a journal that :func:`run_tasks` with these arguments
    and ``resume=True`` would refuse — before a sweep spends time preparing its tasks."""
    resumable(Path(journal), head(label, header, modules))


class Journal:
    """The open journal: checks a resumed one, appends one line per finished task."""

    def __init__(self, path: Path, head: dict[str, Any], resume: bool):
        self.path = path
        self.done: dict[str, str] = {}    # key -> the record's line, for tasks that finished
        records = resumable(path, head) if resume else None
        if records is not None:
            for rec in records:
                if "result" in rec and "key" in rec:
                    self.done[rec["key"]] = dumps(rec["result"])
            self._cut_partial_line()
            self.file = open(path, "a", encoding="utf-8")
            return
        if resume:
            _LOG.info("resume: no journal at %s, starting afresh", path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.file = open(path, "w", encoding="utf-8")
            self.file.write(dumps(head) + "\n")
            self.file.flush()
        except OSError as exc:
            raise InvalidParameterError(f"journal = {str(path)!r} cannot be written ({exc.strerror or exc})") from None

    def _cut_partial_line(self) -> None:
        with open(self.path, "rb+") as f:
            data = f.read()
            end = data.rfind(b"\n") + 1
            if end != len(data):
                f.truncate(end)

    def write(self, record: dict[str, Any]) -> str:
        line = dumps(record)
        self.file.write(line + "\n")
        self.file.flush()   # a killed sweep keeps every line written
        return line

    def close(self) -> None:
        self.file.close()


def encode(obj: Any) -> Any:
    """What ``json`` cannot write itself, as it can: numpy scalars and arrays, dataclasses."""
    if isinstance(obj, (np.ndarray, np.generic)):
        return obj.tolist()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    raise TypeError(f"a task's result holds a {type(obj).__name__}, which a journal cannot hold")
