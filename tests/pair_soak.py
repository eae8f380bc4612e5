"""Long soak of the pair planner contract (tests/pair_contract.py) over the pair problem space of
tests/problems.py: every registered pair planner on every problem.

    python -m tests.pair_soak --problems 500 --workers 2 --out pair_soak.json     (or: make soak-pair)

``--scheduler``, ``--resume`` as in tests/soak.py (docs/cluster.md).

Prints, per planner: problems tried, planned, refused (by error type, one message each) and
violations (must be 0), the cross-planner t_f orderings and t_f against the t_f* lower bound.
Exit status 1 when any violation was found.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

if __package__ in (None, ""):  # run as a file: make the project importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tsa_topp.analysis import registry
from tests.pair_contract import PAIR_ORDERINGS, pair_time_bound, run_pair_planner
from tests.problems import random_pair_problems
from tsa_topp.analysis.sweep import scheduler_from
from tests.soak import add_executor_arguments, run_problem, soak_records, summarize


def _one(args) -> dict:
    index, problem, planners = args
    return run_problem(index, problem, planners, pair_time_bound, run_pair_planner)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=500, help="problems generated (default 500)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--planners", nargs="+", default=registry.pair_planner_names(),
                    choices=registry.pair_planner_names())
    add_executor_arguments(ap)
    args = ap.parse_args(argv)
    problems = random_pair_problems(args.problems, args.seed)
    jobs = [(i, p, args.planners) for i, p in enumerate(problems)]
    t0 = time.perf_counter()
    records = soak_records(_one, jobs, args, {"soak": "pair", "seed": args.seed, "planners": args.planners},
                           label="pair soak")
    if records is None:
        return 1
    text, violations = summarize(records, args.planners, PAIR_ORDERINGS, unit="rad")
    where = scheduler_from(args.scheduler) or f"{args.workers} worker(s)"
    print(f"pair soak: {args.problems} problems, seed {args.seed}, {time.perf_counter() - t0:.0f} s wall, {where}\n{text}")
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
