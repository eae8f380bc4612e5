"""Benchmark of the pair planners (issue 15): t_f and plan time side by side on the reference moves
(−45° ↔ +45°), the OCPs cold, warm (re-plan of the same move) and next (from another move's
solution), the build of a new pair configuration, and the phase plane's time against its grid.

Every time is the median of ``--repeats`` runs in this one process. Run:
    .venv/bin/python benchmarks/bench_pair.py [--repeats 9] [--quick]
Each plan includes its verify_pair calls (the back-off loop needs them).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from analysis import registry  # noqa: E402
from timing import median_time, timed_median  # noqa: E402
from tsa_topp.pair import PairParams, pair_profile  # noqa: E402
from tsa_topp.pair.ocp import PairOCPPlanner  # noqa: E402
from tests.support.problems import pair_transition, reference_pair_transitions  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--quick", action="store_true", help="3 repeats")
    args = ap.parse_args(argv)
    reps = 3 if args.quick else args.repeats
    tr = reference_pair_transitions()[0]
    neighbour = pair_transition(-40.0, 40.0)
    t_star = pair_profile(tr, 4000).duration
    print(f"== pair, -45° -> +45°: t_f and plan time (median of {reps}); t_f* (K = 4000) = {t_star * 1e3:.3f} ms ==")
    rows = {}
    for name in ("phase-plane", "toppra-min-tension"):
        dt, traj = timed_median(lambda: registry.plan(tr, name), reps)
        rows[name] = (traj.duration, dt)
    for variant in ("ocp", "ocp-jerk"):
        t0 = time.perf_counter()
        pl = PairOCPPlanner(tr.params, tr.limits, 100, variant)
        first = pl.solve(tr)
        build = time.perf_counter() - t0
        other = pl.solve(neighbour)
        rows[f"{variant} cold"] = (first.duration, median_time(lambda: pl.solve(tr), reps))
        rows[f"{variant} warm"] = (first.duration, median_time(lambda: pl.solve(tr, warm_start=first), reps))
        rows[f"{variant} next"] = (first.duration, median_time(lambda: pl.solve(tr, warm_start=other), reps))
        rows[f"{variant} new pair (build + first solve)"] = (first.duration, build)
    for k, (tf, dt) in rows.items():
        print(f"  {k:36s} t_f = {tf * 1e3:8.3f} ms ({tf / t_star:6.4f} x t_f*)   plan {dt * 1e3:8.1f} ms")
    print("\n== pair phase plane: profile time and t_f against the grid K ==")
    for K in (250, 500, 1000, 2000, 4000):
        dt, prof = timed_median(lambda: pair_profile(tr, K), max(1, reps // 3))
        print(f"  K = {K:5d}   t_f = {prof.duration * 1e3:.4f} ms ({prof.duration / t_star - 1:+.2e})   {dt * 1e3:7.1f} ms")
    print("\n== what planning the co-contraction buys: optimized t_f* against the min-tension baseline ==")
    cases = {"reference -45° -> +45°": tr, "reference +45° -> -45°": reference_pair_transitions()[1],
             "no gravity": pair_transition(-45.0, 45.0, PairParams(gravity_torque=0.0)),
             "string 2 shorter, lighter-geared (L 140 mm, r 0.6 mm, I 2.5 g·cm²)": pair_transition(
                 -30.0, 50.0, PairParams(tsa_2=PairParams().tsa_2.__class__(length=0.14, radius=0.6e-3, inertia=25e-7)))}
    for name, case in cases.items():
        opt, pol = (pair_profile(case, 2000, policy=p).duration for p in ("optimal", "min-tension"))
        base = registry.plan(case, "toppra-min-tension").duration
        print(f"  {name:62s} t_f* {opt * 1e3:8.3f} ms   policy exact {pol / opt - 1:+.2%}   toppra baseline "
              f"{base / opt - 1:+.2%}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
