"""Long soak of the planner contract (tests/support/contract.py) over a device's random problem space
(tests/support/problems.py): every planner registered for the device on every problem.

    python -m tests.soak --problems 2000 --workers 2 --out soak.json                       (make soak)
    python -m tests.soak --device pair --problems 500 --workers 2 --out pair_soak.json    (make soak-pair)
    python -m tests.soak --device spring-return --problems 300 --out spring_soak.json     (make soak-spring)
    python -m tests.soak --problems 2000 --scheduler tcp://HOST:8786 --out soak.json --resume

``--device`` is one of the registry's devices (the spring-return joint's random devices are planned
as their equivalent single TSAs). ``--scheduler`` (or ``TSA_TOPP_SCHEDULER``) runs the problems on a
Dask cluster whose workers have the repository on PYTHONPATH (docs/cluster.md); with ``--out``
every finished problem is journaled in ``OUT.tasks.jsonl`` and ``--resume`` goes on from there. The
records are the same on every executor (``plan_time``, a wall-clock measurement, aside). Prints,
per planner: problems tried, planned, refused (by error type, with one message each) and
violations (must be 0), then the cross-planner t_f ordering over the problems every planner
planned. Exit status 1 when any violation was found.
"""
from __future__ import annotations

import argparse
import collections
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

if __package__ in (None, ""):  # run as a file: make the project importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import numpy as np

from tsa_topp.analysis import registry
from tsa_topp.analysis.sweep import ProgressPrinter, journal_for, run_tasks, scheduler_from
from tests.support.contract import CONTRACTS, ORDERINGS, run_planner, time_bound
from tests.support.problems import random_pair_problems, random_problems, random_spring_problems
from tsa_topp import TSAToppError
from tsa_topp.errors import IncompleteSweepError

__all__ = ["SOAK_MODULES", "SOAKS", "Soak", "run_problem", "run_problem_job", "run_jobs", "soak_records",
           "summarize", "main"]

#: The modules of the repository the soaks' tasks run (their code enters the sweep's code version)
SOAK_MODULES = ("tests.support.soak", "tests.support.contract", "tests.support.problems")


@dataclass(frozen=True)
class Soak:
    """A device's soak: its problem generator ``(n, seed) -> problems``, the default number of
    problems, the unit its ends are printed in (``"mm"`` or ``"rad"``) and the contract its
    problems are judged by (:data:`~tests.support.contract.CONTRACTS`)."""

    problems: Callable[[int, int], list]
    default_problems: int
    unit: str
    planned_as: str = "single"


#: The soak of every device of the registry (``--device``).
SOAKS = {"single": Soak(random_problems, 2000, "mm"), "pair": Soak(random_pair_problems, 500, "rad", "pair"),
         "spring-return": Soak(random_spring_problems, 300, "rad")}


def run_problem(index: int, problem, planners) -> dict:
    """The record of one problem: its transition error, or the t_f* bound and every planner's outcome."""
    rec: dict = {"index": index, "label": problem.label, "start": problem.start, "goal": problem.goal}
    try:
        tr = problem.build()
    except TSAToppError as exc:
        rec["transition_error"] = f"{type(exc).__name__}: {exc}"
        return rec
    try:
        bound = time_bound(tr)
        rec["t_star_lower"] = bound.lower
    except TSAToppError as exc:
        bound = None
        rec["bound_error"] = f"{type(exc).__name__}: {exc}"
    out = {}
    for name in planners:
        t0 = time.perf_counter()
        o = run_planner(name, tr, bound)
        out[name] = {"kind": o.kind, "error": o.error, "message": o.message, "duration": o.duration,
                     "problems": o.problems, "plan_time": time.perf_counter() - t0}
    rec["planners"] = out
    return rec


def run_problem_job(job: tuple) -> dict:
    """:func:`run_problem` of one job ``(index, problem, planners)``: a task of the soak's sweep."""
    return run_problem(*job)


def run_jobs(worker, jobs: list, workers: int, *, scheduler: str | None = None, out: str | None = None,
             resume: bool = False, header: dict | None = None, label: str = "soak") -> list[dict]:
    """``worker(job)`` for every job (:func:`tsa_topp.analysis.sweep.run_tasks`: ``workers`` spawned
    processes, or the Dask ``scheduler``), journaled beside ``out`` when given; the records in job
    order. A job that raises is named with its inputs and the others go on
    (:class:`~tsa_topp.errors.IncompleteSweepError` at the end)."""
    return run_tasks(worker, jobs, workers=workers, scheduler=scheduler_from(scheduler),
                     journal=journal_for(out) if out else None, resume=resume, header=header,
                     progress=ProgressPrinter(label), label=label, context="spawn", modules=SOAK_MODULES)


def add_executor_arguments(ap: argparse.ArgumentParser) -> None:
    """``--workers``, ``--scheduler``, ``--resume`` and ``--out`` of the soak."""
    ap.add_argument("--workers", type=int, default=2, help="local processes (default 2; ignored with --scheduler)")
    ap.add_argument("--scheduler", metavar="tcp://HOST:PORT",
                    help="run on this Dask scheduler's workers (default $TSA_TOPP_SCHEDULER, else local processes)")
    ap.add_argument("--out", metavar="FILE.json", help="write every record (the journal: FILE.json.tasks.jsonl)")
    ap.add_argument("--resume", action="store_true", help="with --out: skip the problems already in its journal")


def soak_records(worker, jobs: list, args: argparse.Namespace, header: dict, label: str = "soak") -> list[dict] | None:
    """The records of every job (:func:`run_jobs` with the executor arguments), written to ``--out``
    (first: they outlive an interrupted print) and the journal removed; None, after naming every
    problem that raised, when some did (their journal stays for ``--resume``)."""
    if args.resume and not args.out:
        raise SystemExit(f"{label}: --resume needs --out (the journal is OUT.tasks.jsonl)")
    try:
        records = run_jobs(worker, jobs, args.workers, scheduler=args.scheduler, out=args.out, resume=args.resume,
                           header=header, label=label)
    except IncompleteSweepError as exc:
        for f in exc.failures:
            print(f"  FAILED {f.line()}", file=sys.stderr)
        return None
    if args.out:
        Path(args.out).write_text(json.dumps(records, indent=1))
        journal_for(args.out).unlink(missing_ok=True)
    return records


def summarize(records: list[dict], planners: list[str], orderings=ORDERINGS, unit: str = "mm") -> tuple[str, int]:
    """Summary text and violation count; ``orderings`` (the device contract's) and the ends'
    ``unit`` ("mm" or "rad") are the device's."""
    scale = 1e3 if unit == "mm" else 1.0
    lines = []
    built = [r for r in records if "planners" in r]
    refused_tr = collections.Counter(r["transition_error"].split(":")[0] for r in records if "transition_error" in r)
    lines.append(f"problems generated: {len(records)}; refused by Transition: {len(records) - len(built)} "
                 f"({dict(refused_tr)}); handed to the planners: {len(built)}")
    violations = 0
    for name in planners:
        res = [r["planners"][name] for r in built]
        kinds = collections.Counter(x["kind"] for x in res)
        errs = collections.Counter(x["error"] for x in res if x["kind"] == "refused")
        times = np.array([x["plan_time"] for x in res])
        violations += kinds["violation"]
        lines.append(f"\n{name}: tried {len(res)}, planned {kinds['planned']}, refused {kinds['refused']}, "
                     f"violations {kinds['violation']}   (median call {np.median(times) * 1e3:.1f} ms)")
        for err, n in errs.most_common():
            example = next(x["message"] for x in res if x["error"] == err)
            lines.append(f"    refused {n} x {err}, e.g. {example[:160]}")
        for r in built:
            x = r["planners"][name]
            if x["kind"] == "violation":
                lines.append(f"    VIOLATION #{r['index']} ({r['label']}, {r['start'] * scale:.5g} -> "
                             f"{r['goal'] * scale:.5g} {unit}): {'; '.join(x['problems'])[:300]}")
    all_planned = [r for r in built if all(r["planners"][n]["kind"] == "planned" for n in planners)]
    lines.append(f"\nt_f ordering over the {len(all_planned)} problems every planner planned:")
    for fast, slow, slack in orderings:
        if fast not in planners or slow not in planners or not all_planned:
            continue
        q = np.array([r["planners"][slow]["duration"] / r["planners"][fast]["duration"] for r in all_planned])
        broken = int(np.sum(q < 1.0 - slack))
        lines.append(f"    t_f({slow}) >= t_f({fast}) x (1 - {slack:g}): broken on {broken}; "
                     f"ratio min {q.min():.5f} median {np.median(q):.5f} max {q.max():.5f}")
    for name in planners:
        q = np.array([r["planners"][name]["duration"] / r["t_star_lower"] for r in built
                      if r["planners"][name]["kind"] == "planned" and "t_star_lower" in r])
        if q.size:
            lines.append(f"    {name}: t_f / (t_f* lower bound) min {q.min():.5f} median {np.median(q):.5f} "
                         f"max {q.max():.4f}")
    return "\n".join(lines), violations


def main(argv=None) -> int:
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--device", choices=registry.DEVICES, default="single")
    device = pre.parse_known_args(argv)[0].device
    soak, names = SOAKS[device], registry.planner_names(device)
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--device", choices=registry.DEVICES, default="single",
                    help="the device whose planners are soaked (default single)")
    ap.add_argument("--problems", type=int, default=soak.default_problems,
                    help=f"problems generated (default {soak.default_problems} for {device})")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--planners", nargs="+", default=names, choices=names)
    add_executor_arguments(ap)
    ap.add_argument("--summarize", metavar="FILE.json", help="only print the summary of a run written by --out")
    args = ap.parse_args(argv)
    orderings = CONTRACTS[soak.planned_as].orderings
    if args.summarize:
        records = json.loads(Path(args.summarize).read_text())
        names = [n for n in args.planners if all(n in r.get("planners", {n: 0}) for r in records)]
        text, violations = summarize(records, names, orderings, soak.unit)
        print(f"soak records from {args.summarize}\n{text}")
        return 1 if violations else 0
    jobs = [(i, p, args.planners) for i, p in enumerate(soak.problems(args.problems, args.seed))]
    label = "soak" if device == "single" else f"{device} soak"
    t0 = time.perf_counter()
    records = soak_records(run_problem_job, jobs, args, {"soak": device, "seed": args.seed, "planners": args.planners},
                           label=label)
    if records is None:
        return 1
    text, violations = summarize(records, args.planners, orderings, soak.unit)
    where = scheduler_from(args.scheduler) or f"{args.workers} worker(s)"
    print(f"{label}: {args.problems} problems, seed {args.seed}, {time.perf_counter() - t0:.0f} s wall, {where}\n{text}")
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
