"""Benchmark of the C export of the online planner (issue 14): table size, and the time of one
planned move and of one reference sample compiled with ``-O2`` on this machine.

Exports the default device's atlas (``tsa-topp export-c``; the atlas from the cache, ``--cache DIR``,
else the user's cache, prepared if missing: minutes) as double and as float, compiles each with
benchmarks/c/time_online.c (``cc`` with :data:`tsa_topp.online.export.C_FLAGS`, i.e. ``-O2``), and
runs the random moves of bench_online.py through it. Per move the C harness takes the median of
``--repeats`` calls. Prints and writes (``--json FILE``), per type: ``table_kB``, ``plan_p50_us``,
``plan_p99_us``, ``plan_max_us`` (moves planned from the atlas), ``sample_ns`` (median over moves of
the per-sample time), ``n_planned``, ``n_host`` (moves the C leaves to the host's exact planner), and the profile:
``fixed_us`` + ``checks_mean`` × ``check_us`` (least squares of plan time on checks made).

Run:  .venv/bin/python benchmarks/bench_export_c.py [--moves 1000] [--repeats 11] [--cache DIR]
      [--seed 14] [--json FILE] [--quick]
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_online import random_moves  # noqa: E402

from tsa_topp import Limits, TSAParams  # noqa: E402
from tsa_topp.online.check import SAMPLES_PER_PIECE  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=11, help="calls per move in C (median), at most 101")
    ap.add_argument("--cache", metavar="DIR", help="atlas cache (default: the user's, TSA_TOPP_CACHE)")
    ap.add_argument("--seed", type=int, default=14)
    ap.add_argument("--json", metavar="FILE")
    ap.add_argument("--quick", action="store_true", help="100 moves")
    args = ap.parse_args(argv)
    if args.quick:
        args.moves = 100
    from tsa_topp.online import CACHE_ENV, prepare
    from tsa_topp.online.export import compile_c, export_c

    if args.cache:
        os.environ[CACHE_ENV] = args.cache
    at = prepare(TSAParams(), Limits())
    lo, hi = at.ranges[0][0], min(at.ranges[0][1], at.ranges[1][1])
    moves = random_moves(args.moves, lo, hi, args.seed)
    text = f"{args.repeats}\n" + "".join(f"{t.start!r} {t.goal!r}\n" for t in moves)
    result = {"n_moves": len(moves), "repeats": args.repeats}
    with tempfile.TemporaryDirectory(prefix="tsa-topp-export-") as tmp:
        for real in ("double", "float"):
            out = Path(tmp) / real
            exp = export_c(out, real=real)
            exe = compile_c(exp, HERE / "c" / "time_online.c", out / "time_online")
            rows = [line.split() for line in subprocess.run([str(exe)], input=text, capture_output=True, text=True,
                                                            check=True).stdout.splitlines()]
            ok = [r for r in rows if r[0] == "0"]
            plan_us = np.array([float(r[1]) for r in ok]) / 1e3
            result[real] = {"table_kB": exp.table_bytes / 1024, "plan_p50_us": float(np.percentile(plan_us, 50)),
                            "plan_p99_us": float(np.percentile(plan_us, 99)), "plan_max_us": float(plan_us.max()),
                            "sample_ns": float(np.median([float(r[2]) for r in ok])),
                            "n_planned": len(ok), "n_host": len(rows) - len(ok)}
            # the profile: plan time = fixed + checks x one check, by least squares over the moves
            checks = np.array([float(r[3]) for r in ok])
            (per_check, fixed), *_ = np.linalg.lstsq(np.c_[checks, np.ones_like(checks)], plan_us, rcond=None)
            result[real].update(checks_mean=float(checks.mean()), check_us=float(per_check), fixed_us=float(fixed))
    print(f"C export of the online planner, {len(moves)} random moves (seed {args.seed}), compiled with -O2:")
    print(f"{'':8s} {'tables':>10s} {'plan p50':>10s} {'plan p99':>10s} {'plan max':>10s} {'sample':>9s} "
          f"{'planned':>8s} {'host':>6s}")
    for real in ("double", "float"):
        r = result[real]
        print(f"{real:8s} {r['table_kB']:8.1f}kB {r['plan_p50_us']:8.2f}us {r['plan_p99_us']:8.2f}us "
              f"{r['plan_max_us']:8.2f}us {r['sample_ns']:7.1f}ns {r['n_planned']:8d} {r['n_host']:6d}")
    for real in ("double", "float"):
        r = result[real]
        print(f"{real}: a plan = {r['fixed_us']:.1f} us (locate, blend, spline) + {r['checks_mean']:.2f} checks x "
              f"{r['check_us']:.1f} us (the full model at {SAMPLES_PER_PIECE} x N samples and the bound between them)")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
