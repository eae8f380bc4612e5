"""Benchmark of the OCP planners (issue 4): plan time against the baselines, growth with N,
IPOPT against fatrop, and the smoothing sweep (Pareto front and its knee).

Every time is the median of ``--repeats`` runs of the same transition on this machine, all in one
run. Run:  .venv/bin/python benchmarks/bench_ocp.py [--repeats 15] [--quick] [--json out.json]
          [--sections baselines,intervals,solvers,sweep]

"warm" means warm-started from the previous solution of the same case (the re-plan of a move);
"next" means warm-started from the solution of another move (the next transition of a sequence);
"cold" starts from the phase-plane bang-bang on a coarse grid. Each plan includes its verify()
calls (the back-off loop needs them), as do the baselines'.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from analysis import registry  # noqa: E402
from timing import median_time  # noqa: E402
from tsa_topp import PlannerError, Transition, plan_phase_plane  # noqa: E402
from tsa_topp.ocp import OCPPlanner, knee, pareto_sweep  # noqa: E402
from tsa_topp.ocp.problem import DEFAULT_SMOOTHING  # noqa: E402
from tests.support.problems import reference_transition, spread_transitions  # noqa: E402




def bench_vs_baselines(tr: Transition, repeats: int) -> dict:
    print("\n== plan time, N = 100, 5 -> 30 mm (median of %d) ==" % repeats)
    neighbour = Transition(6e-3, 29e-3, tr.params, tr.limits)
    out = {}
    for name in ("phase-plane", "toppra", "ruckig"):
        if name in registry.PLANNERS:
            out[name] = median_time(lambda: registry.plan(tr, name), repeats)
    if "toppra" in registry.PLANNERS:  # same grid size as the OCP
        out["toppra K=100"] = median_time(lambda: registry.plan(tr, "toppra", gridpoints=100), repeats)
    for variant in ("ocp", "ocp-jerk"):
        pl = OCPPlanner(tr.params, tr.limits, 100, variant, "ipopt")
        first = pl.solve(tr)
        other = pl.solve(neighbour)
        out[f"{variant} cold"] = median_time(lambda: pl.solve(tr), repeats)
        out[f"{variant} warm"] = median_time(lambda: pl.solve(tr, warm_start=first), repeats)
        out[f"{variant} next"] = median_time(lambda: pl.solve(tr, warm_start=other), repeats)
        w = pl.solve(tr, warm_start=first)
        print(f"  {variant:8s} iterations cold {first.info.details['iterations']}, warm {w.info.details['iterations']}, "
              f"rounds {w.info.rounds}, margin {w.info.margin:.2e}")
    base = "toppra K=100" if "toppra" in out else "phase-plane"
    for k, v in out.items():
        print(f"  {k:16s} {v * 1e3:8.2f} ms   ({v / out[base]:5.2f} x {base})")
    return {"times_s": out, "baseline": base}


def bench_vs_intervals(tr: Transition, repeats: int, Ns) -> dict:
    print("\n== growth with N (ocp-jerk, default weight; build once, then median of %d) ==" % repeats)
    rows = []
    for N in Ns:
        t0 = time.perf_counter()
        pl = OCPPlanner(tr.params, tr.limits, N, "ocp-jerk", "ipopt")
        first = pl.solve(tr)
        build = time.perf_counter() - t0
        r = max(3, repeats // (1 + N // 200))
        cold = median_time(lambda: pl.solve(tr), r)
        warm = median_time(lambda: pl.solve(tr, warm_start=first), r)
        it = pl.solve(tr).info.details["iterations"]
        rows.append(dict(N=N, build_s=build, cold_s=cold, warm_s=warm, iterations=it, t_f=first.duration))
        print(f"  N = {N:4d}: build+first {build:7.2f} s  cold {cold * 1e3:8.1f} ms ({it} it)  "
              f"warm {warm * 1e3:7.2f} ms  t_f {first.duration * 1e3:.3f} ms")
    n = np.log([r["N"] for r in rows])
    for key in ("cold_s", "warm_s"):
        slope = np.polyfit(n, np.log([r[key] for r in rows]), 1)[0]
        print(f"  log-log slope of {key[:-2]} time vs N: {slope:.2f}")
    return {"rows": rows}


def bench_solvers(repeats: int) -> dict:
    print("\n== ipopt vs fatrop, N = 100 (cold plan; success on 10 transitions) ==")
    trs = [reference_transition()] + spread_transitions(9)
    out = {}
    for variant in ("ocp", "ocp-jerk"):
        for solver in ("ipopt", "fatrop"):
            pl = OCPPlanner(trs[0].params, trs[0].limits, 100, variant, solver)
            ok, its, tfs = 0, [], []
            for tr in trs:
                try:
                    traj = pl.solve(tr)
                    ok += 1
                    its.append(traj.info.details["iterations"])
                    tfs.append(traj.duration)
                except PlannerError:
                    pass
            try:
                pl.solve(trs[0])
                t = median_time(lambda: pl.solve(trs[0]), repeats)
            except PlannerError:
                t = float("nan")
            out[f"{variant}/{solver}"] = dict(success=ok, of=len(trs), cold_s=t,
                                              median_iterations=float(np.median(its)) if its else None)
            print(f"  {variant:8s} {solver:6s}: {ok}/{len(trs)} solved, cold {t * 1e3:7.1f} ms on 5->30, "
                  f"median iterations {np.median(its) if its else float('nan'):.0f}")
    return out


def bench_sweep(tr: Transition, quick: bool) -> dict:
    t_star = plan_phase_plane(tr).duration
    print(f"\n== w_x sweep, 5 -> 30 mm, N = 100 (t_f* = {t_star * 1e3:.3f} ms, phase-plane K=2000) ==")
    per = 5 if quick else 10
    out = {"t_star_s": t_star}
    for variant, lo, hi in (("ocp-jerk", -10, -5), ("ocp", -6, -1)):
        weights = np.r_[0.0, np.logspace(lo, hi, (hi - lo) * per + 1)]
        pts = pareto_sweep(tr, weights, variant)
        print(f"  {variant}: w_x   t_f/t_f*-1   peak jerk [m/s³] (1 kHz)   ∫jerk² dt [m²/s⁵] (1 kHz)   Ẍ jump")
        for p in pts:
            print(f"    {p.weight:9.3e}  {p.duration / t_star - 1:+8.4f}  {p.jerk_peak:9.4g} ({p.jerk_peak_1khz:9.4g})"
                  f"  {p.jerk_sq:9.4g} ({p.jerk_sq_1khz:9.4g})  {p.accel_jump:.3g}")
        k = knee(pts, t_star)
        print(f"  knee ({variant}): w_x = {k.weight:.3g}, t_f {k.duration / t_star - 1:+.2%}, "
              f"peak jerk {k.jerk_peak:.4g} m/s³ (1 kHz {k.jerk_peak_1khz:.4g})")
        out[variant] = {"points": [p.__dict__ for p in pts], "knee_weight": k.weight}
    w = DEFAULT_SMOOTHING["ocp-jerk"]
    print(f"\n  default ocp-jerk weight {w:g} on other strokes (t_f / t_f* - 1):")
    pl = OCPPlanner(tr.params, tr.limits, 100, "ocp-jerk", "ipopt")
    rel = []
    for other in spread_transitions(10):
        ts = plan_phase_plane(other).duration
        rel.append(pl.solve(other, w).duration / ts - 1)
        print(f"    {other.start * 1e3:5.1f} -> {other.goal * 1e3:5.1f} mm: {rel[-1]:+.3f}")
    out["default_other_strokes"] = rel
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--quick", action="store_true", help="N up to 400, coarser sweep")
    ap.add_argument("--json", metavar="FILE", help="also write the numbers as JSON")
    ap.add_argument("--sections", default="baselines,intervals,solvers,sweep",
                    help="comma-separated subset of baselines,intervals,solvers,sweep")
    args = ap.parse_args(argv)
    tr = reference_transition()
    Ns = (50, 100, 200, 400) if args.quick else (50, 100, 200, 400, 800)
    sections = {
        "baselines": lambda: bench_vs_baselines(tr, args.repeats),
        "intervals": lambda: bench_vs_intervals(tr, args.repeats, Ns),
        "solvers": lambda: bench_solvers(args.repeats),
        "sweep": lambda: bench_sweep(tr, args.quick),
    }
    res = {name: sections[name]() for name in args.sections.split(",")}
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
