"""Benchmark: the calibration's sweep on 1 and 2 workers, local processes and a loopback Dask cluster.

Run from the repository root (it starts ``dask scheduler`` / ``dask worker`` processes on 127.0.0.1
and stops them)::

    .venv/bin/python benchmarks/bench_sweep.py [--offset 13155] [--limit 300] [--noop 1000] [--repeats 1] [--json] [--quick]

One run of each (``--repeats N``: the median of N), side by side in this process, on the same slice of the grid
(``tsa-topp calibrate --offset --limit``; by default configurations 13,155 … 13,454: 20 tasks of
the consistent gain reading with the Kalman filter α = 0.01, ζ_s = 0.25 … 0.4, of which 8 judge
admissible configurations — every planner's F4 runs over 16 draws, 3–4 s a task — and the others
fail the dead-band bound or F2 in under 0.2 s): in this process (1 worker), 2 local processes, a Dask cluster of 1
worker and of 2 workers. The sequence's plans are made once before (their time is printed apart:
every executor needs them and none parallelizes them); this process and every Dask worker are warmed
first (:func:`warm`: imports, the Kalman design, the compiled loop read from its cache; printed
apart; the local processes are forked from the warm process). Every worker, and this process, runs
its BLAS on one thread (as the sweep's workers do): 1 worker is 1 core. Every result is compared with
the first, run time and executor aside.

Overhead per task: ``--noop`` tasks that return at once, each reading the shared plans (as the
calibration's tasks do), on each executor: wall time / tasks.

Kill and resume: ``tsa-topp calibrate --workers 2`` on the slice in a subprocess, SIGKILLed once its
journal holds half the tasks, then ``--resume``: the tasks it re-ran and whether its file equals the
uninterrupted run's. JSON keys: ``plans_s``, ``runs`` (executor -> wall time), ``speedup_local``,
``speedup_dask``, ``same_result``, ``ceiling`` (:func:`ceiling` before and after: what two
processes of a CPU loop gain on this machine at that time), ``overhead_s`` (executor -> s per task), ``kill`` (``at``,
``tasks``, ``rerun``, ``same_result``), ``loadavg``.
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tsa_topp import Limits, TSAParams  # noqa: E402
from tsa_topp.analysis.sweep import journal_for, read_journal, run_tasks  # noqa: E402
from tsa_topp.analysis.testbed import calibration  # noqa: E402
from tsa_topp.analysis.testbed.draws import Draws  # noqa: E402
from tsa_topp.analysis.testbed.metrics import json_ready  # noqa: E402
from tests.support.loopback import LoopbackCluster  # noqa: E402
from benchmarks.timing import timed_median  # noqa: E402

__all__ = ["main", "noop", "warm"]

RUN_KEYS = ("runtime_s", "generated_utc", "workers", "executor", "command")


def noop(task: int, shared: dict) -> int:
    """A task that does nothing but read the shared state: the executor's own cost."""
    return task + len(shared)


def warm() -> float:
    """Warm a process for the calibration's tasks: its imports, the Kalman design, the compiled loop
    read from numba's cache (one fact of the default rig on one draw); returns the time it took [s]."""
    t0 = time.perf_counter()
    from tsa_topp.analysis.testbed.facts import Rig, fact_f1, fact_f2_f3

    fact_f1(Rig())
    fact_f2_f3(Rig(), Draws(1))
    return time.perf_counter() - t0


def _spin(n: int = 4_000_000) -> float:
    t0 = time.perf_counter()
    x = 0
    for i in range(n):
        x += i * i
    return time.perf_counter() - t0


def ceiling() -> float:
    """What the machine offers now: a pure-Python loop twice in one process against once in each of
    two processes (2.0 on two idle cores; less while other processes take the cores) [-]."""
    import multiprocessing as mp

    t0 = time.perf_counter()
    _spin(), _spin()
    serial = time.perf_counter() - t0
    with mp.get_context("fork").Pool(2) as pool:
        pool.map(_spin, [100])   # started
        t0 = time.perf_counter()
        pool.map(_spin, [4_000_000, 4_000_000], chunksize=1)
        parallel = time.perf_counter() - t0
    return serial / parallel


def _comparable(res: dict) -> str:
    res = json_ready(res)
    return json.dumps({**res, "meta": {k: v for k, v in res["meta"].items() if k not in RUN_KEYS}}, sort_keys=True)


def _timed(fn, repeats: int = 1) -> tuple[float, object]:
    """Median wall time [s] of ``repeats`` calls of ``fn`` and the last call's result."""
    return timed_median(fn, repeats)


def _kill_and_resume(offset: int, limit: int, where: Path) -> dict:
    out = where / "killed.json"
    journal = journal_for(out)
    argv = [sys.executable, "-m", "tsa_topp.analysis.cli", "calibrate", "--workers", "2", "--offset", str(offset),
            "--limit", str(limit), "--out", str(out), "--no-progress"]
    tasks = len(calibration.tasks_of(calibration.GRID, TSAParams(), 0, Draws(), limit, offset))
    proc = subprocess.Popen(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 1800
    while proc.poll() is None and time.monotonic() < deadline:
        if journal.exists() and len(read_journal(journal)[1]) >= tasks // 2:
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    at = len(read_journal(journal)[1])
    resumed_s, res = _timed(lambda: subprocess.run(argv + ["--resume"], capture_output=True, text=True))
    return {"tasks": tasks, "at": at, "rerun": tasks - at, "resumed_s": resumed_s, "exit": res.returncode,
            "result": calibration.load(out)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--offset", type=int, default=13155, help="first configuration of the slice (default 13155)")
    ap.add_argument("--limit", type=int, default=300, help="configurations of the slice (default 300)")
    ap.add_argument("--noop", type=int, default=1000, help="no-op tasks for the overhead per task (default 1000)")
    ap.add_argument("--quick", action="store_true", help="a smaller slice (30 configurations) and 300 no-op tasks")
    ap.add_argument("--repeats", type=int, default=1,
                    help="runs of each executor, the median reported (default 1: one run each, side by side)")
    ap.add_argument("--no-kill", action="store_true", help="skip the kill-and-resume run")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    if args.quick:
        args.limit, args.noop = 30, 300
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)   # 1 worker is 1 core here too, as in every worker process (tsa_topp.analysis.sweep)
    load0, ceiling0 = os.getloadavg(), ceiling()
    plans_s, (plans, _, _) = _timed(lambda: calibration.sequence_plans(TSAParams(), Limits()))
    sweep = lambda **kw: calibration.sweep(offset=args.offset, limit=args.limit, **kw)  # noqa: E731
    runs, results = {}, {}
    warm_s = warm()
    n = args.repeats
    runs["local, 1 worker (this process)"], results["l1"] = _timed(lambda: sweep(workers=1), n)
    runs["local, 2 processes"], results["l2"] = _timed(lambda: sweep(workers=2), n)
    overhead, cold = {}, {}
    tasks = list(range(args.noop))
    overhead["in this process"] = _timed(lambda: run_tasks(noop, tasks, shared=plans))[0] / args.noop
    overhead["2 local processes"] = _timed(lambda: run_tasks(noop, tasks, shared=plans, workers=2))[0] / args.noop
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "a").mkdir()
        from benchmarks.bench_sweep import noop as importable, warm as warm_worker   # by reference: not __main__'s

        with LoopbackCluster(tmp / "a", workers=1) as c:
            cold["1 worker"] = max(c.client.run(warm_worker).values())
            runs["Dask, 1 worker"], results["d1"] = _timed(lambda: sweep(scheduler=c.address), n)
            c.start_worker()
            c.wait_for(2)
            cold["second worker"] = max(c.client.run(warm_worker).values())
            runs["Dask, 2 workers"], results["d2"] = _timed(lambda: sweep(scheduler=c.address), n)

            overhead["Dask, 2 workers"] = _timed(lambda: run_tasks(importable, tasks, shared=plans, scheduler=c.address,
                                                                   modules=("benchmarks.bench_sweep",)))[0] / args.noop
        kill = None if args.no_kill else _kill_and_resume(args.offset, args.limit, tmp)
    ref = _comparable(results["l1"])
    same = {k: _comparable(v) == ref for k, v in results.items()}
    n_tasks = len(calibration.tasks_of(calibration.GRID, TSAParams(), 0, Draws(), args.limit, args.offset))
    out = {"repeats": n, "offset": args.offset, "limit": args.limit, "tasks": n_tasks, "plans_s": plans_s, "runs": runs,
           "speedup_local": runs["local, 1 worker (this process)"] / runs["local, 2 processes"],
           "speedup_dask": runs["Dask, 1 worker"] / runs["Dask, 2 workers"],
           "speedup_dask_vs_local": runs["local, 1 worker (this process)"] / runs["Dask, 2 workers"],
           "same_result": same, "overhead_s": overhead, "cold_start_s": {"this process": warm_s, **cold}, "loadavg": [load0, os.getloadavg()],
           "ceiling": [ceiling0, ceiling()]}
    if kill is not None:
        result = kill.pop("result")
        kill["same_result"] = result is not None and _comparable(result) == ref
        out["kill"] = kill
    if args.json:
        print(json.dumps(out, indent=1))
        return 0
    print(f"calibration slice: configurations {args.offset} … {args.offset + args.limit - 1} ({n_tasks} tasks); "
          f"plans of the sequence {plans_s:.1f} s (once, before)")
    print(f"{'executor':<34} {'wall [s]':>9}  same result as the first" + (f"   (median of {n} runs)" if n > 1 else ""))
    for name, key in zip(runs, ("l1", "l2", "d1", "d2")):
        print(f"{name:<34} {runs[name]:>9.2f}  {same[key]}")
    print(f"speed-up 2 workers / 1: local {out['speedup_local']:.2f}x, Dask {out['speedup_dask']:.2f}x "
          f"(Dask 2 workers against this process: {out['speedup_dask_vs_local']:.2f}x)")
    print(f"warm-up of a process (imports, Kalman design, the compiled loop from its cache; not in the times above): "
          f"this process {warm_s:.1f} s, a Dask worker {cold['1 worker']:.1f} s, a second {cold['second worker']:.1f} s")
    print("overhead per task (no-op tasks reading the shared plans): " + ", ".join(
        f"{k} {v * 1e3:.2f} ms" for k, v in overhead.items()))
    if kill is not None:
        print(f"killed at {kill['at']}/{kill['tasks']} tasks, resumed: re-ran {kill['rerun']} in {kill['resumed_s']:.1f} s "
              f"(exit {kill['exit']}), same result as uninterrupted: {kill['same_result']}")
    print(f"the machine's ceiling (a CPU loop on 2 processes against 1; 2.00 on idle cores): before "
          f"{out['ceiling'][0]:.2f}x, after {out['ceiling'][1]:.2f}x")
    print(f"load average (1, 5, 15 min) before {load0[0]:.1f}, {load0[1]:.1f}, {load0[2]:.1f}; after "
          f"{out['loadavg'][1][0]:.1f}, {out['loadavg'][1][1]:.1f}, {out['loadavg'][1][2]:.1f} (2 cores, shared)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
