"""Benchmark: ruckig planning time (guaranteed limits + expansion) beside the phase plane, and the
price of constant limits (how far ruckig's t_f is above t_f*).

Run from the repository root::

    .venv/bin/python benchmarks/bench_ruckig.py [--repeats 5] [--jerk 1500] [--methods phase-plane,ocp-jerk]
                                                [--quick]

Every planner runs on the same transitions in the same process, interleaved per transition, and
each time is the median of ``--repeats`` wall-clock runs of the whole planner call (verification
included where the planner does it). t_f* is the phase-plane profile at K = 4000, minus its own
discretization error estimated from K = 2000 (first-order Richardson), i.e. a lower estimate of
the continuous limit; the ratio t_f / t_f* is therefore not flattered. The column "j->inf" is the
same planner at a jerk limit of 1e5 m/s³: it separates the price of constant limits from that of
the jerk limit.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from analysis import registry  # noqa: E402
from tsa_topp.baselines.ruckig_planner import DEFAULT_MAX_JERK, plan_ruckig  # noqa: E402
from tests.support.problems import grid_transitions  # noqa: E402
from timing import timed_median  # noqa: E402
from tsa_topp.phase_plane import phase_plane_profile  # noqa: E402

__all__ = ["main"]

NEAR_INFINITE_JERK = 1e5  # m/s³: acceleration ramps of ~0.05 ms, far below every phase here


def _t_star(tr) -> float:
    t2, t4 = phase_plane_profile(tr, 2000).duration, phase_plane_profile(tr, 4000).duration
    return t4 - max(t2 - t4, 0.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5, help="runs per planner and transition (median)")
    ap.add_argument("--jerk", type=float, default=DEFAULT_MAX_JERK, help="ruckig jerk limit [m/s³]")
    ap.add_argument("--methods", default="all",
                    help="other registry planners timed beside ruckig with their default options, comma "
                         "separated; 'all' (default): every registered planner")
    ap.add_argument("--quick", action="store_true", help="every third transition only")
    ap.add_argument("--json", metavar="FILE", help="also write the per-transition rows as JSON")
    args = ap.parse_args(argv)
    if args.methods == "all":
        others = [m for m in registry.planner_names() if m != "ruckig"]
    else:
        others = [m for m in args.methods.split(",") if m]
    for m in others:
        registry.get_planner(m)

    rows = []
    trs = grid_transitions()[::3] if args.quick else grid_transitions()
    print(f"{len(trs)} transitions (reference limits), {args.repeats} repeats, ruckig jerk {args.jerk:g} m/s³; "
          f"plan times are medians [ms] of whole planner calls")
    head = f"{'from':>5} {'to':>5} | {'t_f* ms':>8} {'ruckig':>8} {'ratio':>6} {'j->inf':>6} {'guar.':>6} | " \
           f"{'ruckig ms':>9} {'guar. ms':>8} {'iters':>5}" + "".join(f" | {m[:10]:>10}" for m in others)
    print(head)
    for tr in trs:
        t_star = _t_star(tr)
        t_full, traj = timed_median(lambda: plan_ruckig(tr, max_jerk=args.jerk), args.repeats)
        t_guar, guar = timed_median(lambda: plan_ruckig(tr, max_jerk=args.jerk, expand=False), args.repeats)
        stiff = plan_ruckig(tr, max_jerk=NEAR_INFINITE_JERK)
        row = {
            "from_mm": tr.start * 1e3, "to_mm": tr.goal * 1e3, "t_star_s": t_star,
            "ruckig_tf_s": traj.duration, "ruckig_guaranteed_tf_s": guar.duration,
            "ratio": traj.duration / t_star, "guaranteed_ratio": guar.duration / t_star,
            "stiff_jerk_ratio": stiff.duration / t_star,
            "ruckig_plan_s": t_full, "ruckig_guaranteed_plan_s": t_guar,
            "search_iterations": traj.info.details["search_iterations"],
            "full_verify_calls": traj.info.details["full_verify_calls"],
        }
        line = (f"{row['from_mm']:5.0f} {row['to_mm']:5.0f} | {t_star * 1e3:8.2f} {traj.duration * 1e3:8.2f} "
                f"{row['ratio']:6.3f} {row['stiff_jerk_ratio']:6.3f} {row['guaranteed_ratio']:6.3f} | {t_full * 1e3:9.1f} {t_guar * 1e3:8.1f} "
                f"{row['search_iterations']:5d}")
        for m in others:
            t_m, _ = timed_median(lambda: registry.plan(tr, m), args.repeats)
            row[f"{m}_plan_s"] = t_m
            line += f" | {t_m * 1e3:10.1f}"
        rows.append(row)
        print(line, flush=True)

    def med(key):
        return statistics.median(r[key] for r in rows)

    print("\nmedians over transitions:")
    print(f"  t_f / t_f*  expanded {med('ratio'):.3f} (min {min(r['ratio'] for r in rows):.3f}, "
          f"max {max(r['ratio'] for r in rows):.3f});  at jerk {NEAR_INFINITE_JERK:g} m/s³ "
          f"{med('stiff_jerk_ratio'):.3f};  guaranteed limits only {med('guaranteed_ratio'):.3f}")
    print(f"  plan time   ruckig with expansion {med('ruckig_plan_s') * 1e3:.1f} ms "
          f"({med('search_iterations'):.0f} verify calls, {med('full_verify_calls'):.0f} of them full), guaranteed only {med('ruckig_guaranteed_plan_s') * 1e3:.1f} ms"
          + "".join(f", {m} {med(m + '_plan_s') * 1e3:.1f} ms" for m in others))
    if args.json:
        Path(args.json).write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
