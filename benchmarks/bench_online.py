"""Benchmark of the online planner (issue 14): plan time over random moves, t_f against the exact
``ocp-jerk``, the one-time preparation, and the yardsticks measured in the same run.

One run prints and writes (``--json FILE``):

* ``prepare_s`` — :func:`tsa_topp.online.prepare` of the default device, limits and budget into a
  fresh temporary cache (``--cache DIR``: an existing cache instead; then it is the load time and
  ``prepare_cached`` is true);
* ``online_p50_ms``, ``online_p99_ms`` — percentiles over ``--moves`` random moves of the median of
  ``--repeats`` calls of ``plan_online`` each (moves the atlas does not cover are planned by the
  exact ``ocp-jerk`` and counted in ``n_fallback``; their times are in the percentiles);
  ``n_infeasible`` — online plans the dense :func:`~tsa_topp.verify` rejects (must be 0);
* ``tf_ratio_median``, ``tf_ratio_max`` (and min) — online t_f / exact ``ocp-jerk`` t_f (same budget)
  over the first ``--ratio-moves`` moves;
* ``plain_toppra_ms`` — toppra's own velocity/acceleration 1-DoF problem at N = 100 (as
  bench_toppra.py); ``ruckig_us`` — a plain 1-DoF ``Ruckig.calculate``; ``ocp_jerk_warm_ms`` —
  ``plan_ocp_jerk`` warm from its own solution of the same move; ``phase_plane_ms`` —
  ``plan_phase_plane``; ``verify_ms`` — the dense verify; all on 5 -> 30 mm, medians;
* ``online_breakdown_us`` — blend, one sampled check, building the Trajectory, on 5 -> 30 mm;
* ``compiled`` — when the compiled kernels ran (``--compiled``, :mod:`tsa_topp.compiled`; default
  ``always``: a process that plans many moves, numba's start-up paid before the first timed call)
  and ``compiled_loaded`` — whether they did.

The moves: the default device, ends uniform over the atlas's range, 30 % short strokes (log-uniform
from 1 µm to 0.5 mm, as the soak), up or down with equal odds; seeded.

Run:  .venv/bin/python benchmarks/bench_online.py [--moves 1000] [--ratio-moves 200] [--repeats 3]
      [--cache DIR] [--seed 14] [--json FILE] [--quick] [--clock wall|cpu] [--compiled always|auto|never]
"""
from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from timing import median_time, timed_median  # noqa: E402

from tsa_topp import Limits, TSAParams, Transition, compiled, plan_phase_plane, verify  # noqa: E402
from tsa_topp.errors import TSAToppError  # noqa: E402

__all__ = ["main", "random_moves"]


def random_moves(n: int, lo: float, hi: float, seed: int) -> list[Transition]:
    """``n`` default-device moves with ends in [lo, hi] m (see the module docstring)."""
    rng = np.random.default_rng(seed)
    out: list[Transition] = []
    while len(out) < n:
        start = rng.uniform(lo, hi)
        up = rng.uniform() < 0.5
        room = (hi - start) if up else (start - lo)
        if rng.uniform() < 0.3:
            stroke = min(math.exp(rng.uniform(math.log(1e-6), math.log(0.5e-3))), room)
        else:
            stroke = rng.uniform(1e-6, max(room, 1e-6))
        goal = min(max(start + (stroke if up else -stroke), lo), hi)
        try:
            out.append(Transition(float(start), float(goal)))
        except TSAToppError:
            continue
    return out


def plain_ruckig_us(repeats: int = 2000, clock=time.perf_counter) -> float:
    """A plain 1-DoF jerk-limited ``Ruckig.calculate`` (5 -> 30 mm, constant limits) [µs]."""
    from ruckig import InputParameter, Ruckig, Trajectory as RTraj

    inp = InputParameter(1)
    inp.current_position, inp.target_position = [5e-3], [30e-3]
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = inp.target_acceleration = [0.0]
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [0.5], [5.0], [1500.0]
    otg, traj = Ruckig(1), RTraj(1)
    return 1e6 * median_time(lambda: otg.calculate(inp, traj), repeats, clock)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=1000)
    ap.add_argument("--ratio-moves", type=int, default=200, help="moves also planned by the exact ocp-jerk")
    ap.add_argument("--repeats", type=int, default=3, help="calls per move (median)")
    ap.add_argument("--cache", metavar="DIR", help="an existing atlas cache (default: a fresh temporary one)")
    ap.add_argument("--seed", type=int, default=14)
    ap.add_argument("--max-dilation", type=float, default=None, help="plan_online's max_dilation (default its own)")
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--quick", action="store_true", help="100 moves, 20 ratio moves")
    ap.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                    help="wall time, or CPU time of this process (for a machine other jobs share)")
    ap.add_argument("--compiled", choices=("always", "auto", "never"), default="always",
                    help="when the compiled kernels run (tsa_topp.compiled): always (default: a process that "
                         "plans many moves, after numba's start-up), auto (a fresh process), never (numpy)")
    args = ap.parse_args(argv)
    with compiled.using(args.compiled):
        return _measure(args)


def _measure(args) -> int:
    clock = {"wall": time.perf_counter, "cpu": time.process_time}[args.clock]
    if args.quick:
        args.moves, args.ratio_moves = 100, 20
    import os

    from tsa_topp.online import CACHE_ENV, get_atlas, plan_online, prepare
    from tsa_topp.online.planner import blend_trajectory, DEFAULT_TIME_BUDGET
    from tsa_topp.online.check import SampledCheck
    from tsa_topp.ocp import plan_ocp_jerk

    opts = {} if args.max_dilation is None else {"max_dilation": args.max_dilation}
    tmp = None
    if args.cache:
        os.environ[CACHE_ENV] = args.cache
    else:
        tmp = tempfile.TemporaryDirectory(prefix="tsa-topp-atlas-")
        os.environ[CACHE_ENV] = tmp.name
    params, limits = TSAParams(), Limits()
    t0 = time.perf_counter()
    at = prepare(params, limits)
    prepare_s = time.perf_counter() - t0
    cached = at.origin == "disk" and at.computed == 0
    lo, hi = at.ranges[0][0], min(at.ranges[0][1], at.ranges[1][1])
    moves = random_moves(args.moves, lo, hi, args.seed)
    plan_online(moves[0], **opts)  # numba's start-up (in mode always), not in the first move's time

    times, sources, infeasible, evaluations = [], [], 0, []
    plans = []
    for tr in moves:
        t, traj = timed_median(lambda: plan_online(tr, **opts), args.repeats, clock)
        times.append(t)
        sources.append(traj.info.source)
        evaluations.append(traj.info.details.get("evaluations", 0))
        infeasible += not verify(traj).feasible
        plans.append(traj)
    ratios = []
    for tr, traj in zip(moves[:args.ratio_moves], plans):
        try:
            ratios.append(traj.duration / plan_ocp_jerk(tr, time_budget=DEFAULT_TIME_BUDGET).duration)
        except TSAToppError:
            pass

    ref = Transition(5e-3, 30e-3)
    from bench_toppra import plain_toppra

    plain = median_time(plain_toppra(ref, 100), 21, clock)
    prev = plan_ocp_jerk(ref)
    warm = median_time(lambda: plan_ocp_jerk(ref, warm_start=prev), 7, clock)
    pp = median_time(lambda: plan_phase_plane(ref), 11, clock)
    plan = plan_phase_plane(ref)
    ver = median_time(lambda: verify(plan), 21, clock)
    blend = at.blend(ref)
    t_blend = median_time(lambda: at.blend(ref), 201, clock)
    check = SampledCheck(ref, blend.coeffs)
    t_check_init = median_time(lambda: SampledCheck(ref, blend.coeffs), 201, clock)
    t_check = median_time(lambda: check(blend.duration), 201, clock)
    t_traj = median_time(lambda: blend_trajectory(ref, blend.coeffs, blend.duration), 201, clock)

    ms = np.array(times) * 1e3
    res = {
        "online_p50_ms": float(np.percentile(ms, 50)), "online_p99_ms": float(np.percentile(ms, 99)),
        "plain_toppra_ms": plain * 1e3, "ruckig_us": plain_ruckig_us(clock=clock),
        "ocp_jerk_warm_ms": warm * 1e3, "phase_plane_ms": pp * 1e3, "verify_ms": ver * 1e3,
        "prepare_s": prepare_s, "prepare_cached": cached, "atlas_nodes": int(at.status.size),
        "tf_ratio_median": float(np.median(ratios)), "tf_ratio_max": float(np.max(ratios)),
        "tf_ratio_min": float(np.min(ratios)), "n_ratio_moves": len(ratios),
        "n_moves": len(moves), "clock": args.clock, "max_dilation": opts.get("max_dilation", "default"), "n_fallback": sum(s != "atlas" for s in sources), "n_infeasible": int(infeasible),
        "online_atlas_p50_ms": float(np.percentile(ms[[s == "atlas" for s in sources]], 50)),
        "checks_per_plan_mean": float(np.mean([e for e, s in zip(evaluations, sources) if s == "atlas"])),
        "online_breakdown_us": {"blend": t_blend * 1e6, "check_setup": t_check_init * 1e6,
                                "check_per_duration": t_check * 1e6, "trajectory": t_traj * 1e6},
        "p50_vs_plain_toppra": float(np.percentile(ms, 50)) / (plain * 1e3),
        "compiled": args.compiled, "compiled_loaded": compiled.status().loaded,
    }
    for k, v in res.items():
        print(f"{k:24s} {v:.4g}" if isinstance(v, float) else f"{k:24s} {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    if tmp is not None:
        tmp.cleanup()
    return 0 if infeasible == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
