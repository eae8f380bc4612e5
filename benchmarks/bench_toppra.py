"""Benchmark of the toppra baseline (issue 3): plan time against the phase-plane planner and
against toppra's own plain problem, growth with N, and t_f convergence.

Every time is the median of ``--repeats`` runs on this machine, all in one run, side by side:

* ``toppra plan``   — ``plan_toppra`` end to end (all re-linearization iterates, the verify
  calls and any back-off round);
* ``per solve``     — one linearize-and-solve iterate, split into the TSA rows (building and
  proving them) and the time inside toppra (solver set-up and reachability);
* ``plain toppra``  — the yardstick: toppra's own 1-DoF problem with constant velocity and
  acceleration limits (``JointVelocityConstraint``, ``JointAccelerationConstraint``), same path,
  same number of gridpoints, seidel;
* ``phase-plane``   — ``plan_phase_plane`` on the same N (its grid has 24 extra end intervals).

t_f is compared with the phase-plane reference on 4000 intervals (t_f*).

Run:  .venv/bin/python benchmarks/bench_toppra.py [--repeats 7] [--quick]
"""
from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from tsa_topp.baselines.toppra_planner import plan_toppra, theta_gridpoints, toppra_profile  # noqa: E402
from timing import median_time  # noqa: E402
from tsa_topp import TSAToppError, Transition, plan_phase_plane  # noqa: E402

GRIDPOINTS = (50, 100, 200, 400, 800)
TRANSITIONS = ((5e-3, 30e-3), (30e-3, 5e-3), (1e-3, 45e-3), (45e-3, 1e-3), (40e-3, 44e-3))




def plain_toppra(tr: Transition, N: int):
    """toppra's own velocity/acceleration-limited 1-DoF problem on the same path and grid size."""
    import toppra

    path = toppra.SplineInterpolator([0.0, 1.0], [[tr.start], [tr.goal]], bc_type="natural")
    vel = toppra.constraint.JointVelocityConstraint(np.array([[-0.5, 0.5]]))  # m/s
    acc = toppra.constraint.JointAccelerationConstraint(np.array([[-8.0, 5.0]]))  # m/s²
    grid = theta_gridpoints(tr, N)

    def run():
        algo = toppra.algorithm.TOPPRA([vel, acc], path, gridpoints=grid, solver_wrapper="seidel")
        algo.compute_parameterization(0.0, 0.0)
        if algo.problem_data.return_code != toppra.algorithm.ParameterizationReturnCode.Ok:
            raise RuntimeError("plain toppra failed")

    return run


def per_solve(tr: Transition, N: int, repeats: int) -> tuple[float, float, int]:
    """Median (rows, toppra) time of one iterate [s], and the iterate count."""
    rows, inside = [], []
    its = 0
    for _ in range(repeats):
        tp = toppra_profile(tr, N)
        its = tp.iterations
        rows.append(tp.linearization_time_s / its)
        inside.append(tp.solve_time_s / its)
    return statistics.median(rows), statistics.median(inside), its


def phase_plane_time(tr: Transition, N: int, repeats: int) -> tuple[float, float]:
    try:
        t_f = plan_phase_plane(tr, N).duration
    except TSAToppError:
        return float("nan"), float("nan")
    return median_time(lambda: plan_phase_plane(tr, N), repeats), t_f


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="two transitions, N up to 400")
    args = ap.parse_args(argv)
    grids = GRIDPOINTS[:-1] if args.quick else GRIDPOINTS
    cases = [Transition(a, b) for a, b in (TRANSITIONS[:2] if args.quick else TRANSITIONS)]
    plan_toppra(cases[0], 50)  # import toppra (and matplotlib, which toppra imports) once, untimed

    t_star = {tr: plan_phase_plane(tr, 4000).duration for tr in cases}
    rows = {N: [] for N in grids}
    for tr in cases:
        for N in grids:
            traj = plan_toppra(tr, N)
            t_plan = median_time(lambda: plan_toppra(tr, N), args.repeats)
            t_rows, t_inside, its = per_solve(tr, N, args.repeats)
            t_plain = median_time(plain_toppra(tr, N), args.repeats)
            t_pp, tf_pp = phase_plane_time(tr, N, args.repeats)
            rows[N].append(dict(tr=tr, plan=t_plan, rows=t_rows, inside=t_inside, its=its,
                                rounds=traj.info.rounds, plain=t_plain, pp=t_pp,
                                err=traj.duration / t_star[tr] - 1.0, err_pp=tf_pp / t_star[tr] - 1.0))

    print(f"toppra baseline, medians of {args.repeats} runs, median over {len(cases)} transitions "
          f"({', '.join(f'{tr.start * 1e3:g}->{tr.goal * 1e3:g} mm' for tr in cases)})")
    head = (f"{'N':>5} {'toppra plan':>12} {'per solve':>10} {'= rows':>8} {'+ toppra':>9} {'plain':>8} "
            f"{'solve/plain':>11} {'toppra-only/plain':>17} {'phase-plane':>12} {'iters':>6}")
    print(head)
    print("-" * len(head))
    ms = 1e3
    for N in grids:
        r = rows[N]
        med = {k: statistics.median(x[k] for x in r) for k in ("plan", "rows", "inside", "plain")}
        pp = [x["pp"] for x in r if np.isfinite(x["pp"])]
        pp_txt = f"{statistics.median(pp) * ms:9.2f} ms" if pp else "      error"
        solve = med["rows"] + med["inside"]
        print(f"{N:5d} {med['plan'] * ms:9.2f} ms {solve * ms:7.2f} ms {med['rows'] * ms:5.2f} ms "
              f"{med['inside'] * ms:6.2f} ms {med['plain'] * ms:5.2f} ms {solve / med['plain']:10.2f}x "
              f"{med['inside'] / med['plain']:16.2f}x {pp_txt} {max(x['its'] for x in r):6d}"
              + ("" if len(pp) == len(r) else f"  (phase-plane failed on {len(r) - len(pp)})"))
    first, last = grids[0], grids[-1]
    grow = {k: statistics.median(x[k] for x in rows[last]) / statistics.median(x[k] for x in rows[first])
            for k in ("plan", "plain")}
    print(f"growth N {first} -> {last} (x{last // first}): toppra plan x{grow['plan']:.1f}, "
          f"plain toppra x{grow['plain']:.1f}")

    print("\nt_f convergence: t_f / t_f*(4000) - 1 [%]  (toppra | phase-plane on the same N)")
    print(f"{'transition':>16} " + " ".join(f"{'N=' + str(N):>17}" for N in grids))
    for i, tr in enumerate(cases):
        cells = []
        for N in grids:
            x = rows[N][i]
            pp = f"{x['err_pp'] * 100:+.3f}" if np.isfinite(x["err_pp"]) else "  err "
            cells.append(f"{x['err'] * 100:+.3f} | {pp}")
        print(f"{tr.start * 1e3:6.1f}->{tr.goal * 1e3:5.1f} mm " + " ".join(f"{c:>17}" for c in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
