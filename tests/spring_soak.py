"""Soak of the planner contract (tests/contract.py) over random spring-return devices
(tsa_topp.devices.spring_return): pulley radius, spring rate, preload, joint, limits and move drawn
at random; every registered planner on the equivalent single TSA of each problem.

    python -m tests.spring_soak --problems 300 --workers 2 --out spring_soak.json   (or: make soak-spring)

The same machinery and summary as tests/soak.py (run_problem, run_jobs, summarize); exit status 1
when any violation was found.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

if __package__ in (None, ""):  # run as a file: make the project importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np

from tsa_topp import Limits, Transition
from tsa_topp.analysis import registry
from tsa_topp.devices import SpringReturnParams, SpringReturnTransition
from tests.problems import SPEED_RANGE, TENSION_RANGE, TORQUE_RANGE
from tests.soak import run_jobs, run_problem, summarize

__all__ = ["SpringProblem", "spring_problem_from_unit", "random_spring_problems", "N_SPRING_DRAWS"]

N_SPRING_DRAWS = 11
PULLEY_RANGE = (6e-3, 20e-3)        # ρ [m]
RATE_RANGE = (0.03, 0.3)            # k_s [N·m/rad], log-uniform
PRELOAD_RANGE = (0.2, 2.5)          # −q₀ [rad]: the spring's free angle below q = 0
ZERO_RANGE = (2e-3, 25e-3)          # X⁰ [m]
INERTIA_RANGE = (0.5e-4, 8e-4)      # I_q [kg·m²], log-uniform


@dataclass(frozen=True)
class SpringProblem:
    """A random spring-return move; ``build()`` gives its single-TSA Transition or the typed error."""

    start: float     # joint angles [rad] (the summary prints them as "mm": read rad)
    goal: float
    params: SpringReturnParams
    limits: Limits
    label: str

    def build(self) -> Transition:
        return SpringReturnTransition(self.start, self.goal, self.params, self.limits).transition


def _lerp(lo, hi, u):
    return lo + (hi - lo) * u


def spring_problem_from_unit(u) -> SpringProblem:
    """Map ``N_SPRING_DRAWS`` numbers in [0, 1] to a problem: the device, the limits (the ranges
    of tests/problems.py) and two ends: in 85 % uniform over the angles where the spring alone
    holds T_min (q ≥ q₀ + ρ T_min / k_s; friction or the torque bound may still refuse one), in
    15 % over the whole range (refusals at rest: a spring too weak there)."""
    u = [min(max(float(v), 0.0), 1.0) for v in u]
    rho = _lerp(*PULLEY_RANGE, u[0])
    k_s = math.exp(_lerp(math.log(RATE_RANGE[0]), math.log(RATE_RANGE[1]), u[1]))
    q0 = -_lerp(*PRELOAD_RANGE, u[2])
    sp = SpringReturnParams(pulley_radius=rho, spring_rate=k_s, spring_free_angle=q0,
                            contraction_at_zero=_lerp(*ZERO_RANGE, u[3]),
                            joint_inertia=math.exp(_lerp(*np.log(INERTIA_RANGE), u[4])))
    limits = Limits(max_torque=_lerp(*TORQUE_RANGE, u[5]), max_speed=_lerp(*SPEED_RANGE, u[6]),
                    min_tension=_lerp(*TENSION_RANGE, u[7]))
    lo, hi = sp.angle_range
    held = q0 + rho * limits.min_tension / k_s
    if u[10] < 0.85 and held < hi:
        lo = max(lo, held)
    start, goal = _lerp(lo, hi, u[8]), _lerp(lo, hi, u[9])
    label = (f"rho {rho * 1e3:.3g} mm, k_s {k_s:.3g} N·m/rad, q0 {math.degrees(q0):.4g} deg, "
             f"{'up' if goal > start else 'down'}")
    return SpringProblem(float(start), float(goal), sp, limits, label)


def random_spring_problems(n: int, seed: int = 0) -> list[SpringProblem]:
    rng = np.random.default_rng(seed)
    return [spring_problem_from_unit(rng.uniform(size=N_SPRING_DRAWS)) for _ in range(n)]


def _one(args) -> dict:
    return run_problem(*args)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=300, help="problems generated (default 300)")
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--planners", nargs="+", default=registry.planner_names(), choices=registry.planner_names())
    ap.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--out", metavar="FILE.json", help="write every record")
    args = ap.parse_args(argv)
    problems = random_spring_problems(args.problems, args.seed)
    jobs = [(i, p, args.planners) for i, p in enumerate(problems)]
    t0 = time.perf_counter()
    records = run_jobs(_one, jobs, args.workers, every=50)
    if args.out:
        Path(args.out).write_text(json.dumps(records, indent=1))
    text, violations = summarize(records, args.planners, unit="rad")
    print(f"spring-return soak: {args.problems} problems, seed {args.seed}, {time.perf_counter() - t0:.0f} s wall, "
          f"{args.workers} worker(s)\n{text}")
    return 1 if violations else 0


if __name__ == "__main__":
    sys.exit(main())
