r"""The executor seam of every sweep: the same tasks on local processes or on a Dask cluster.

:func:`run_tasks` runs ``fn`` over a list of tasks and returns the results **in task order**, whatever
ran them:

- **locally** (the default, no server): in this process for ``workers=1``, else on ``workers``
  processes (``fork`` by default: they inherit the imported solvers);
- **on a cluster**: ``scheduler="tcp://HOST:PORT"`` (``--scheduler`` or :data:`SCHEDULER_ENV` at the
  command line) sends the same tasks to a ``dask.distributed`` scheduler and its workers (the extra
  ``tsa-topp[cluster]``; docs/cluster.md). A worker that dies has its tasks re-run on the others by
  the scheduler.

A task's result depends on its inputs only (every task carries its own seed), so the results are the
same bit for bit on every executor and every number of workers. State too large to send with every
task (the calibration's plans, ~1 MB) is ``shared``: handed to each local process once by fork, and
broadcast once to every Dask worker (``Client.scatter(..., broadcast=True)``).

**Journal.** With ``journal=PATH`` every finished task is appended to a JSON-lines file as it
arrives: a header line (the sweep's ``header`` — the inputs common to every task — and the
:func:`code_version`), then one record per task with its key (:func:`task_key`: a hash of the task's
inputs and the code version). A sweep re-run with ``resume=True`` skips every task whose key is in
the journal, and refuses a journal of other inputs or other code; a killed sweep loses at most the
tasks in flight. The results of a journaled sweep are those read back from its records (JSON: tuples
become lists, numpy scalars Python numbers), so a resumed sweep returns exactly what an uninterrupted
one does.

**Faults.** A task that raises does not stop the sweep: it is reported (its inputs and the error, on
the log and to ``progress``) and recorded in the journal as a failure, the other tasks go on, and
:class:`~tsa_topp.errors.IncompleteSweepError` is raised at the end with every result that was
computed (a re-run with ``resume=True`` runs only the failed tasks again).

**Progress.** ``progress`` is called with a :class:`Progress` (done / total, rate, ETA, workers)
after every task; :class:`ProgressPrinter` writes it to a terminal (one line, rewritten) or to a log
(a line every ``every_s`` seconds).
"""
from __future__ import annotations

import dataclasses
import enum
import functools
import hashlib
import json
import logging
import math
import os
import pickle
import sys
import time
import traceback
import uuid
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence, TextIO

import numpy as np

from tsa_topp.errors import IncompleteSweepError, InvalidParameterError, require_extra

__all__ = ["SCHEDULER_ENV", "DISTRIBUTED", "run_tasks", "scheduler_from", "code_version", "task_key", "canonical",
           "Progress", "ProgressPrinter", "TaskFailure", "journal_for", "read_journal", "check_resume",
           "check_scheduler"]

#: The environment variable naming the Dask scheduler (``tcp://HOST:PORT``) when no flag does.
SCHEDULER_ENV = "TSA_TOPP_SCHEDULER"
#: The package a cluster run needs (the extra ``tsa-topp[cluster]``).
DISTRIBUTED = "distributed"
#: Format of the journal's header line.
_FORMAT = 1
_LOG = logging.getLogger(__name__)
_NONE = object()   # "no shared state": fn(task) instead of fn(task, shared)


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


def _dumps(obj: Any) -> str:
    return json.dumps(obj, separators=(",", ":"), ensure_ascii=False, allow_nan=True, default=_encode)


#: The distributions whose versions enter :func:`code_version` (their arithmetic is the tasks')
_NUMERICS = ("numpy", "scipy", "casadi", "ruckig", "numba", "llvmlite", "control", "toppra")


@functools.lru_cache(maxsize=None)
def code_version(modules: tuple[str, ...] = ()) -> str:
    """The version of the code a sweep runs: ``tsa-topp <version>+<hash>``, the hash (12 hex digits)
    of every ``.py`` file of the installed ``tsa_topp`` packages (core, baselines, analysis), of
    ``modules`` (more importable modules whose code the tasks run, e.g. ``("tests.soak",)``) and of
    the installed versions of the numerical packages the tasks compute with (:data:`_NUMERICS`).

    Any change to that code changes the version: a journal written by other code is not resumed, and
    a Dask worker that runs other code is refused."""
    import importlib
    from importlib import metadata

    import tsa_topp

    h = hashlib.sha256()
    for name in _NUMERICS:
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
    return hashlib.sha256((code + "\n" + _dumps(canonical(inputs))).encode()).hexdigest()[:20]


def _short(inputs: Any, width: int = 300) -> str:
    text = _dumps(canonical(inputs))
    return text if len(text) <= width else text[: width - 1] + "…"


# --- progress and failures -------------------------------------------------------------------------
@dataclass(frozen=True)
class Progress:
    """Where a sweep is.

    Attributes
    ----------
    done : int — tasks finished (resumed ones included), failed ones included
    total : int — tasks of the sweep
    failed : int — tasks that raised
    resumed : int — tasks taken from the journal, not run
    elapsed_s : float — wall time since the sweep started [s]
    workers : int — workers running the tasks (local processes, or the Dask workers now connected)
    failure : TaskFailure or None — the failure that was just reported, if any
    """

    done: int
    total: int
    failed: int
    resumed: int
    elapsed_s: float
    workers: int
    failure: "TaskFailure | None" = None

    @property
    def rate(self) -> float:
        """Tasks finished per second by this run (resumed ones do not count) [1/s]."""
        ran = self.done - self.resumed
        return ran / self.elapsed_s if self.elapsed_s > 0 and ran > 0 else 0.0

    @property
    def eta_s(self) -> float:
        """Seconds left at the current rate (inf before the first task finished) [s]."""
        left = self.total - self.done
        return 0.0 if left == 0 else (left / self.rate if self.rate > 0 else math.inf)

    def line(self, label: str = "sweep") -> str:
        """One line: ``label: done/total (pct), rate, ETA, workers, failed``."""
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta = "-" if not math.isfinite(self.eta_s) else _clock(self.eta_s)
        extra = (f", {self.resumed} resumed" if self.resumed else "") + (f", {self.failed} failed" if self.failed else "")
        return (f"{label}: {self.done}/{self.total} tasks ({pct:.0f} %), {self.rate:.2f} tasks/s, "
                f"elapsed {_clock(self.elapsed_s)}, ETA {eta}, {self.workers} worker(s){extra}")


def _clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised: its index, its inputs (canonical JSON, shortened), the error and its traceback."""

    index: int
    inputs: str
    error: str
    traceback: str = ""

    def line(self) -> str:
        return f"task {self.index} raised {self.error} (inputs: {self.inputs})"


class ProgressPrinter:
    """A ``progress`` for :func:`run_tasks` that writes :meth:`Progress.line` to ``stream``.

    On a terminal the line is rewritten in place (at most every 0.2 s); elsewhere (a log file, a
    pipe) a line is written every ``every_s`` seconds. The last state and every failure always get a
    line of their own.

    Parameters
    ----------
    label : str — the sweep's name at the head of each line
    stream : text stream — default ``sys.stderr``
    every_s : float — seconds between lines when ``stream`` is not a terminal [s]
    failures_only : bool — write the failures only (no progress lines)
    """

    def __init__(self, label: str = "sweep", stream: TextIO | None = None, every_s: float = 30.0,
                 failures_only: bool = False):
        self.label, self.stream, self.every_s, self.failures_only = label, stream, every_s, failures_only
        self._last = -math.inf
        self._open = False   # a rewritten terminal line awaits its newline

    def __call__(self, p: Progress) -> None:
        stream = self.stream or sys.stderr
        tty = getattr(stream, "isatty", lambda: False)()
        now = time.monotonic()
        if p.failure is not None:
            self._write(stream, p.failure.line(), tty, final=True)
        if self.failures_only:
            return
        last = p.done == p.total
        if last or now - self._last >= (0.2 if tty else self.every_s):
            self._last = now
            self._write(stream, p.line(self.label), tty, final=last)

    def _write(self, stream: TextIO, text: str, tty: bool, final: bool) -> None:
        if tty:
            stream.write("\r\x1b[2K" + text + ("\n" if final else ""))
            self._open = not final
        else:
            stream.write(text + "\n")
        stream.flush()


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
    if not isinstance(head, dict) or head.get("tsa_topp_sweep") != _FORMAT:
        raise InvalidParameterError(f"resume = {str(path)!r} is not a sweep journal (its first line is no header)")
    records = []
    for line in lines[1:]:
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:   # a record cut short by a kill: that task runs again
            continue
    return head, records


def _differences(old: Any, new: Any, prefix: str = "") -> list[str]:
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in list(dict.fromkeys([*old, *new])):
            out += _differences(old.get(k, "<absent>"), new.get(k, "<absent>"), f"{prefix}{k}.")
        return out
    return [] if old == new else [f"{prefix[:-1] or 'header'} ({_short(old, 60)} there, {_short(new, 60)} now)"]


def _head(label: str, header: dict[str, Any] | None, modules: Sequence[str] = ()) -> dict[str, Any]:
    return {"tsa_topp_sweep": _FORMAT, "label": label, "code": code_version(tuple(modules)),
            "header": canonical(header or {})}


def _resumable(path: Path, head: dict[str, Any]) -> list[dict[str, Any]] | None:
    """The records of the journal at ``path`` if it was written for ``head`` (None: no journal);
    InvalidParameterError for a journal of other inputs, other code or another sweep."""
    old, records = read_journal(path)
    if old is None:
        return None
    diff = _differences({"code": old.get("code"), **(old.get("header") or {})},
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
    _resumable(Path(journal), _head(label, header, modules))


class _Journal:
    """The open journal: checks a resumed one, appends one line per finished task."""

    def __init__(self, path: Path, head: dict[str, Any], resume: bool):
        self.path = path
        self.done: dict[str, str] = {}    # key -> the record's line, for tasks that finished
        records = _resumable(path, head) if resume else None
        if records is not None:
            for rec in records:
                if "result" in rec and "key" in rec:
                    self.done[rec["key"]] = _dumps(rec["result"])
            self._cut_partial_line()
            self.file = open(path, "a", encoding="utf-8")
            return
        if resume:
            _LOG.info("resume: no journal at %s, starting afresh", path)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self.file = open(path, "w", encoding="utf-8")
            self.file.write(_dumps(head) + "\n")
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
        line = _dumps(record)
        self.file.write(line + "\n")
        self.file.flush()   # a killed sweep keeps every line written
        return line

    def close(self) -> None:
        self.file.close()


def _encode(obj: Any) -> Any:
    """What ``json`` cannot write itself, as it can: numpy scalars and arrays, dataclasses."""
    if isinstance(obj, (np.ndarray, np.generic)):
        return obj.tolist()
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return dataclasses.asdict(obj)
    raise TypeError(f"a task's result holds a {type(obj).__name__}, which a journal cannot hold")


# --- running one task (in a worker) ----------------------------------------------------------------
def _execute(payload: bytes, shared: Any = _NONE) -> tuple:
    """Run one task: ``("ok", result)`` or ``("error", "Type: message", traceback)``; never raises
    for the task's own errors, so one bad task cannot stop the others."""
    fn, task = pickle.loads(payload)
    try:
        return ("ok", fn(task) if shared is _NONE else fn(task, shared))
    except Exception as exc:   # reported with the task's inputs; the sweep goes on
        return ("error", f"{type(exc).__name__}: {exc}", traceback.format_exc())


_SHARED: Any = _NONE   # a local worker process's copy of the shared state


def _one_blas_thread() -> None:
    """One BLAS thread in this worker process (threadpoolctl, where installed): N workers on N cores,
    not N × N threads (the Dask nanny does the same with OPENBLAS_NUM_THREADS=1)."""
    global _LIMITED
    if _LIMITED:
        return
    _LIMITED = True
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:
        return
    threadpool_limits(1)


_LIMITED = False


def _init_local(has_shared: bool, shared: Any) -> None:
    global _SHARED
    _SHARED = shared if has_shared else _NONE   # the sentinel itself does not survive pickling (spawn)
    _one_blas_thread()


def _execute_local(payload: bytes) -> tuple:
    return _execute(payload, _SHARED)


def _execute_remote(payload: bytes, shared: Any = _NONE) -> tuple:
    _one_blas_thread()
    return _execute(payload, shared)


def _worker_code(modules: tuple[str, ...]) -> str:
    return code_version(tuple(modules))


# --- the executors: each yields (index, outcome) as tasks finish ----------------------------------
def _run_inline(payloads: dict[int, bytes], shared: Any) -> Iterator[tuple[int, tuple]]:
    for i, p in payloads.items():
        yield i, _execute(p, shared)


def _run_pool(payloads: dict[int, bytes], shared: Any, workers: int, context: str) -> Iterator[tuple[int, tuple]]:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(workers, mp_context=mp.get_context(context), initializer=_init_local,
                               initargs=(shared is not _NONE, None if shared is _NONE else shared))
    try:
        futures = {pool.submit(_execute_local, p): i for i, p in payloads.items()}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
    except BrokenProcessPool as exc:
        raise IncompleteSweepError(f"a local worker process died ({exc}); the finished tasks are in the journal, "
                                   "if one is kept: run again with resume to go on", [], []) from None
    finally:   # stopped early too (an interrupt): the tasks not started are dropped, not waited for
        pool.shutdown(wait=True, cancel_futures=True)


def check_scheduler(address: str) -> str:
    """``address`` (``tcp://HOST:PORT``; a bare ``HOST:PORT`` is TCP) if Dask can dial it, else
    InvalidParameterError; MissingDependencyError without ``tsa-topp[cluster]``."""
    require_extra(DISTRIBUTED, "cluster", "a sweep on a Dask cluster (scheduler)")
    from distributed.comm import get_address_host_port, parse_address
    from distributed.comm.registry import get_backend

    try:
        scheme, _ = parse_address(address)
        get_backend(scheme)
        if scheme in ("tcp", "tls", "ws", "wss"):
            get_address_host_port(address)
    except ValueError as exc:
        raise InvalidParameterError(f"scheduler = {address!r} is not a scheduler address ({exc}); "
                                    "give tcp://HOST:PORT") from None
    return address


def _connect(address: str, timeout: float, modules: tuple[str, ...]) -> Any:
    """A Dask client of ``address`` with at least one worker, every worker running this code."""
    from distributed import Client

    try:
        client = Client(address, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise InvalidParameterError(f"scheduler = {address!r} did not answer within {timeout:g} s ({exc}): start "
                                    "`dask scheduler` there, or give another address") from None
    try:
        try:
            client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            raise InvalidParameterError(f"scheduler = {address!r} has no worker after {timeout:g} s: start "
                                        "`dask worker` processes for it") from None
        _check_workers(client, address, modules)
    except BaseException:
        client.close()
        raise
    return client


def _run_dask(payloads: dict[int, bytes], shared: Any, client: Any, label: str) -> Iterator[tuple[int, tuple]]:
    from distributed import as_completed

    with client:
        extra = {} if shared is _NONE else {"shared": client.scatter(shared, broadcast=True, hash=False)}
        run = uuid.uuid4().hex[:8]
        index = list(payloads)
        # one graph for every task (client.map), results streamed back as they finish
        futures = client.map(_execute_remote, list(payloads.values()), key=[f"{label}-{run}-{i}" for i in index],
                             pure=False, **extra)
        where = {f.key: i for f, i in zip(futures, index)}
        done = as_completed(futures, loop=client.loop, with_results=True, raise_errors=False)
        del futures   # as_completed holds them; each is released once its result is read
        for fut, result in done:
            i = where.pop(fut.key)
            if fut.status == "error":   # KilledWorker (it killed its workers) or a lost dependency
                exc = result[1]
                result = ("error", f"{type(exc).__name__}: {exc}", "")
            elif fut.status == "cancelled" or not isinstance(result, tuple):
                result = ("error", f"cancelled: {result}", "")
            fut.release()
            yield i, result


def _dask_workers(client: Any) -> int:
    return len(client.scheduler_info().get("workers", {}))


def _check_workers(client: Any, address: str, modules: tuple[str, ...]) -> None:
    """Refuse a cluster whose workers run other code than this process (or cannot import it)."""
    ours = code_version(modules)
    try:
        theirs = client.run(_worker_code, modules)
    except Exception as exc:
        raise InvalidParameterError(f"scheduler = {address!r}: a worker cannot load the sweep's code "
                                    f"({type(exc).__name__}: {exc}); install the same tsa-topp on every worker "
                                    "(and, for the soaks, put the repository on PYTHONPATH)") from None
    other = {w: v for w, v in theirs.items() if v != ours}
    if other:
        w, v = next(iter(other.items()))
        raise InvalidParameterError(f"scheduler = {address!r}: {len(other)} worker(s) run other code ({w}: {v}; "
                                    f"here: {ours}); install the same tsa-topp on every worker")


def scheduler_from(flag: str | None) -> str | None:
    """The scheduler to use: ``flag`` when given, else :data:`SCHEDULER_ENV` when set and not empty,
    else None (local processes)."""
    value = flag if flag is not None else os.environ.get(SCHEDULER_ENV)
    value = value.strip() if value else value
    return value or None


# --- the seam --------------------------------------------------------------------------------------
def run_tasks(fn: Callable, tasks: Sequence[Any], *, shared: Any = _NONE, workers: int = 1,
              scheduler: str | None = None, journal: str | Path | None = None, resume: bool = False,
              header: dict[str, Any] | None = None, describe: Callable[[Any], Any] | None = None,
              progress: Callable[[Progress], None] | None = None, label: str = "sweep",
              context: str = "fork", connect_timeout: float = 20.0, modules: Sequence[str] = ()) -> list:
    """``fn(task)`` (``fn(task, shared)`` when ``shared`` is given) for every task; the results in task order.

    Parameters
    ----------
    fn : callable — a module-level function (it is pickled by reference to reach the workers)
    tasks : sequence — every task's inputs (seeds included); picklable
    shared : optional — state every task reads and none changes, sent once to each worker
    workers : int — local processes (1: in this process); ignored with ``scheduler``
    scheduler : str, optional — a Dask scheduler, ``tcp://HOST:PORT`` (see :func:`scheduler_from`)
    journal : path, optional — the JSON-lines file every finished task is appended to
    resume : bool — skip the tasks the journal holds (it must be of the same ``header`` and code)
    header : dict, optional — JSON-ready inputs common to every task (the grid, the parameters):
        a journal of another header is refused
    describe : callable, optional — a task's inputs as they enter its key (default the task itself)
    progress : callable, optional — called with a :class:`Progress` after every task
    label : str — the sweep's name (journal, Dask task keys, progress lines)
    context : str — the start method of local processes ("fork", or "spawn" for a fresh interpreter);
        each local process and Dask worker runs its BLAS on one thread (threadpoolctl)
    connect_timeout : float — seconds to wait for the scheduler and its first worker [s]
    modules : sequence of str — more modules whose code the tasks run, for :func:`code_version`

    Returns
    -------
    list — one result per task, in task order (read back from the journal when there is one)

    Raises
    ------
    IncompleteSweepError — after every other task finished, when some tasks raised; ``.failures``
        lists them (:class:`TaskFailure`) and ``.results`` holds every result (None where failed)
    InvalidParameterError — an unreachable scheduler, workers running other code, a journal of other inputs
    MissingDependencyError — ``scheduler`` without ``tsa-topp[cluster]``
    """
    from tsa_topp.checks import require_int

    workers = require_int("workers", workers, 1)
    tasks = list(tasks)
    modules = tuple(modules)
    code = code_version(modules)
    describe = describe or (lambda t: t)
    keys = [task_key(describe(t), code) for t in tasks]
    client = None
    if scheduler is not None:   # connected before the journal is touched: a bad address leaves nothing
        client = _connect(check_scheduler(scheduler), connect_timeout, modules)
    try:
        book = None
        if journal is not None:
            book = _Journal(Path(journal), _head(label, header, modules), resume)
    except BaseException:
        if client is not None:
            client.close()
        raise
    results: list[Any] = [None] * len(tasks)
    failures: list[TaskFailure] = []
    t0 = time.perf_counter()
    resumed = 0
    pending: dict[int, bytes] = {}
    for i, (t, k) in enumerate(zip(tasks, keys)):
        if book is not None and k in book.done:
            results[i] = json.loads(book.done[k])
            resumed += 1
        else:
            pending[i] = pickle.dumps((fn, t), protocol=pickle.HIGHEST_PROTOCOL)
    done = resumed
    inline = client is None and (workers == 1 or len(pending) <= 1)
    n_workers = _dask_workers(client) if client is not None else (1 if inline else workers)

    def report(failure: TaskFailure | None = None) -> None:
        nonlocal n_workers
        if client is not None and (failure is not None or done == len(tasks) or done % 25 == 0):
            n_workers = _dask_workers(client)
        p = Progress(done, len(tasks), len(failures), resumed, time.perf_counter() - t0, n_workers, failure)
        if failure is not None:   # a warning where no progress callback reports it
            _LOG.log(logging.INFO if progress else logging.WARNING, "%s: %s", label, failure.line())
            _LOG.debug("%s", failure.traceback)
        if done == len(tasks) or done % 100 == 0:
            _LOG.info(p.line(label))
        if progress is not None:
            progress(p)

    if resumed:
        _LOG.info("%s: %d of %d tasks resumed from %s", label, resumed, len(tasks), journal)
        report()
    if client is not None:
        outcomes = _run_dask(pending, shared, client, label)
    elif inline:
        outcomes = _run_inline(pending, shared)
    else:
        outcomes = _run_pool(pending, shared, workers, context)
    try:
        for i, outcome in outcomes:
            done += 1
            failure = None
            if outcome[0] == "ok" and book is not None:
                try:
                    line = book.write({"index": i, "key": keys[i], "result": outcome[1]})
                    outcome = ("ok", json.loads(line)["result"])
                except TypeError as exc:   # a result the journal cannot hold: that task fails
                    outcome = ("error", f"TypeError: {exc}", "")
            if outcome[0] == "ok":
                results[i] = outcome[1]
            else:
                failure = TaskFailure(i, _short(describe(tasks[i])), outcome[1], outcome[2])
                failures.append(failure)
                if book is not None:
                    book.write({"index": i, "key": keys[i], "error": failure.error, "inputs": failure.inputs})
            report(failure)
    except IncompleteSweepError as exc:
        raise IncompleteSweepError(str(exc), results, failures) from None
    finally:
        if book is not None:
            book.close()
        if client is not None:
            client.close()
    if failures:
        failures.sort(key=lambda f: f.index)
        first = failures[0]
        raise IncompleteSweepError(
            f"{label}: {len(failures)} of {len(tasks)} tasks raised (the first: {first.line()})"
            + ("; every other task is in the journal: run again with resume to re-run only these" if book else ""),
            results, failures)
    return results
