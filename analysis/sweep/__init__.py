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

import json
import logging
import pickle
import time
from pathlib import Path
from typing import Any, Callable, Sequence

from tsa_topp.errors import IncompleteSweepError

from .executors import (DISTRIBUTED, NO_SHARED, SCHEDULER_ENV, check_scheduler, connect, dask_workers, run_dask,
                        run_inline, run_pool, scheduler_from)
from .journal import Journal, canonical, check_resume, code_version, head, journal_for, read_journal, short, task_key
from .progress import Progress, ProgressPrinter, TaskFailure, stage, steps

__all__ = ["SCHEDULER_ENV", "DISTRIBUTED", "run_tasks", "scheduler_from", "code_version", "task_key", "canonical",
           "Progress", "ProgressPrinter", "TaskFailure", "journal_for", "read_journal", "check_resume",
           "check_scheduler", "steps", "stage"]

_LOG = logging.getLogger(__name__)


# --- the seam --------------------------------------------------------------------------------------
def run_tasks(fn: Callable, tasks: Sequence[Any], *, shared: Any = NO_SHARED, workers: int = 1,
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
        client = connect(check_scheduler(scheduler), connect_timeout, modules)
    try:
        book = None
        if journal is not None:
            book = Journal(Path(journal), head(label, header, modules), resume)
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
    n_workers = dask_workers(client) if client is not None else (1 if inline else workers)

    def report(failure: TaskFailure | None = None) -> None:
        nonlocal n_workers
        if client is not None and (failure is not None or done == len(tasks) or done % 25 == 0):
            n_workers = dask_workers(client)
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
        outcomes = run_dask(pending, shared, client, label)
    elif inline:
        outcomes = run_inline(pending, shared)
    else:
        outcomes = run_pool(pending, shared, workers, context)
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
                failure = TaskFailure(i, short(describe(tasks[i])), outcome[1], outcome[2])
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
