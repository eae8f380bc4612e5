"""The executors of a sweep: in this process, on local processes, or on a Dask cluster.

Each ``run_*`` yields ``(index, outcome)`` as tasks finish, the outcome being :func:`execute`'s
(``("ok", result)`` or ``("error", text, traceback)``): one bad task never stops the others.
"""
from __future__ import annotations

import os
import pickle
import traceback
import uuid
from typing import Any, Iterator

from tsa_topp.errors import IncompleteSweepError, InvalidParameterError, require_extra

from .journal import code_version

__all__ = ["SCHEDULER_ENV", "DISTRIBUTED", "NO_SHARED", "execute", "one_blas_thread", "init_local", "execute_local",
           "execute_remote", "worker_code", "run_inline", "run_pool", "check_scheduler", "connect", "run_dask",
           "dask_workers", "check_workers", "scheduler_from"]

#: The environment variable naming the Dask scheduler (``tcp://HOST:PORT``) when no flag does.
SCHEDULER_ENV = "TSA_TOPP_SCHEDULER"
#: The package a cluster run needs (the extra ``tsa-topp[cluster]``).
DISTRIBUTED = "distributed"
NO_SHARED = object()   # "no shared state": fn(task) instead of fn(task, shared)


# --- running one task (in a worker) ----------------------------------------------------------------
def execute(payload: bytes, shared: Any = NO_SHARED) -> tuple:
    """Run one task: ``("ok", result)`` or ``("error", "Type: message", traceback)``; never raises
    for the task's own errors, so one bad task cannot stop the others."""
    fn, task = pickle.loads(payload)
    try:
        return ("ok", fn(task) if shared is NO_SHARED else fn(task, shared))
    except Exception as exc:   # reported with the task's inputs; the sweep goes on
        return ("error", f"{type(exc).__name__}: {exc}", traceback.format_exc())


_SHARED: Any = NO_SHARED   # a local worker process's copy of the shared state


def one_blas_thread() -> None:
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


def init_local(has_shared: bool, shared: Any) -> None:
    global _SHARED
    _SHARED = shared if has_shared else NO_SHARED   # the sentinel itself does not survive pickling (spawn)
    one_blas_thread()


def execute_local(payload: bytes) -> tuple:
    return execute(payload, _SHARED)


def execute_remote(payload: bytes, shared: Any = NO_SHARED) -> tuple:
    one_blas_thread()
    return execute(payload, shared)


def worker_code(modules: tuple[str, ...]) -> str:
    return code_version(tuple(modules))


# --- the executors: each yields (index, outcome) as tasks finish ----------------------------------
def run_inline(payloads: dict[int, bytes], shared: Any) -> Iterator[tuple[int, tuple]]:
    for i, p in payloads.items():
        yield i, execute(p, shared)


def run_pool(payloads: dict[int, bytes], shared: Any, workers: int, context: str) -> Iterator[tuple[int, tuple]]:
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    pool = ProcessPoolExecutor(workers, mp_context=mp.get_context(context), initializer=init_local,
                               initargs=(shared is not NO_SHARED, None if shared is NO_SHARED else shared))
    try:
        futures = {pool.submit(execute_local, p): i for i, p in payloads.items()}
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


def connect(address: str, timeout: float, modules: tuple[str, ...]) -> Any:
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
        check_workers(client, address, modules)
    except BaseException:
        client.close()
        raise
    return client


def run_dask(payloads: dict[int, bytes], shared: Any, client: Any, label: str) -> Iterator[tuple[int, tuple]]:
    from distributed import as_completed

    with client:
        extra = {} if shared is NO_SHARED else {"shared": client.scatter(shared, broadcast=True, hash=False)}
        run = uuid.uuid4().hex[:8]
        index = list(payloads)
        # one graph for every task (client.map), results streamed back as they finish
        futures = client.map(execute_remote, list(payloads.values()), key=[f"{label}-{run}-{i}" for i in index],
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


def dask_workers(client: Any) -> int:
    return len(client.scheduler_info().get("workers", {}))


def check_workers(client: Any, address: str, modules: tuple[str, ...]) -> None:
    """Refuse a cluster whose workers run other code than this process (or cannot import it)."""
    ours = code_version(modules)
    try:
        theirs = client.run(worker_code, modules)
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
