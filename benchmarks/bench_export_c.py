"""Benchmark of the C export of the online planner (issue 14): table size, and the time of one
planned move and of one reference sample compiled with ``-O2`` on this machine.

Exports the default device's atlas (``tsa-topp export-c``; the atlas from the cache, ``--cache DIR``,
else the user's cache, prepared if missing: minutes) as double and as float, compiles each with
benchmarks/c/time_online.c (``cc`` with :data:`tsa_topp.online.export.C_FLAGS`, i.e. ``-O2``), and
runs the random moves of bench_online.py through it. Per move the C harness takes the median of
``--repeats`` calls. Prints and writes (``--json FILE``), per type: ``table_kB``, ``plan_p50_us``,
``plan_p99_us``, ``plan_max_us`` (moves planned from the atlas), ``sample_ns`` (median over moves of
the per-sample time), ``n_planned``, ``n_host`` (moves the C leaves to the host's exact planner), and the profile:
``fixed_us`` + ``checks_mean`` × ``check_us`` (least squares of plan time on checks made). The host
build keeps the move's path on the stack (``KEEP_PATH``, the default: the model's X-only terms once
per plan, the fixed part), so a check is the rest of the model at each sample.

``--target cortex-m7``: instead, the float export cross-compiled for a 216 MHz Cortex-M7
(``arm-none-eabi-gcc``, :data:`tsa_topp.online.firmware.M7_FLAGS`, ``KEEP_PATH`` 0: the whole model
at every sample of every check, no workspace) and run in the ``unicorn``
emulator, every instruction counted (:mod:`tsa_topp.online.firmware`: one cycle per instruction,
VDIV.F32/VSQRT.F32 14 cycles). Prints and writes ``plan_cycles_p50``, ``plan_cycles_p99``,
``plan_cycles_max`` (moves planned), ``sample_cycles`` (the largest over ``--samples`` reference
samples per planned move), ``sample_cycles_p50``, ``flash_bytes`` (code + tables), ``ram_bytes`` (the
plan struct + the deepest stack of any call), ``double_symbols`` (double-precision symbols in the
linked image: must be 0), ``n_planned``, ``n_moves``, the cycle model, and ``plan_ms_p99`` at 216 MHz.

Run:  .venv/bin/python benchmarks/bench_export_c.py [--moves 1000] [--repeats 11] [--cache DIR]
      [--seed 14] [--json FILE] [--quick] [--target host|cortex-m7] [--samples 20]
"""
from __future__ import annotations

import argparse
import json
import os
import re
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
    ap.add_argument("--target", choices=("host", "cortex-m7"), default="host")
    ap.add_argument("--samples", type=int, default=20, help="cortex-m7: reference samples timed per move")
    args = ap.parse_args(argv)
    if args.quick:
        args.moves = 100
    if args.target == "cortex-m7":
        return cortex_m7(args)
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
        print(f"{real}: a plan = {r['fixed_us']:.1f} us (locate, blend, the path and its X-only terms) + "
              f"{r['checks_mean']:.2f} checks x {r['check_us']:.1f} us (the rest of the model at {SAMPLES_PER_PIECE - 1} "
              f"x N + 1 samples and the bound between them)")
    if args.json:
        Path(args.json).write_text(json.dumps(result, indent=2) + "\n")
    return 0


#: names of double-precision helpers and double math functions (any of them in the image: not float)
DOUBLE_SYMBOL = re.compile(r"^(__aeabi_[dl]\w*|__aeabi_[fi]2d|__aeabi_d2\w+|__\w*df\w*|(sqrt|log|exp|asin|acos|atan2?|"
                           r"sin|cos|tan|pow|fabs|floor|ceil|fmod|hypot|cbrt|log1p|expm1)|__ieee754_\w*[^f])$")


def cortex_m7(args) -> int:
    """The float export on the emulated Cortex-M7 (see the module docstring)."""
    from tsa_topp.online import CACHE_ENV, prepare
    from tsa_topp.online.export import export_c
    from tsa_topp.online.firmware import CYCLES_PER_INSTRUCTION, DIVIDE_CYCLES, M7, build_m7

    if args.cache:
        os.environ[CACHE_ENV] = args.cache
    at = prepare(TSAParams(), Limits())
    lo, hi = at.ranges[0][0], min(at.ranges[0][1], at.ranges[1][1])
    moves = random_moves(args.moves, lo, hi, args.seed)
    with tempfile.TemporaryDirectory(prefix="tsa-topp-m7-") as tmp:
        exp = export_c(Path(tmp), real="float")
        img = build_m7(exp, Path(tmp) / "m7")
        emu = M7(img)
        symbols = [name for name in img.symbols if DOUBLE_SYMBOL.match(name)]
        plan, sample, stack, planned, checks = [], [], 0, 0, []
        for tr in moves:
            c = emu.call("m7_plan", tr.start, tr.goal)
            stack = max(stack, c.stack_bytes)
            if c.result != 0:
                continue
            planned += 1
            plan.append(c.cycles)
            checks.append(int.from_bytes(emu.read("m7_checks"), "little", signed=True))
            duration = np.frombuffer(emu.read("m7_plan_buf", 16), dtype="<f4")[3]
            worst = 0
            for t in np.linspace(0.0, float(duration) * 1.05, args.samples):
                s = emu.call("m7_sample", float(t))
                worst = max(worst, s.cycles)
                stack = max(stack, s.stack_bytes)
            sample.append(worst)
    plan = np.array(plan)
    res = {"target": "cortex-m7", "clock_hz": 216e6, "cycles_per_instruction": CYCLES_PER_INSTRUCTION,
           "vdiv_vsqrt_cycles": DIVIDE_CYCLES, "n_moves": len(moves), "n_planned": planned,
           "plan_cycles_p50": float(np.percentile(plan, 50)), "plan_cycles_p99": float(np.percentile(plan, 99)),
           "plan_cycles_max": int(plan.max()), "plan_ms_p99": float(np.percentile(plan, 99)) / 216e3,
           "checks_mean": float(np.mean(checks)), "sample_cycles": int(max(sample)),
           "sample_cycles_p50": float(np.median(sample)), "flash_bytes": img.flash_bytes,
           "ram_bytes": img.plan_bytes + stack, "plan_struct_bytes": img.plan_bytes, "stack_bytes": stack,
           "static_ram_bytes": img.static_ram_bytes, "double_symbols": len(symbols), "double_symbol_names": symbols}
    for k, v in res.items():
        print(f"{k:22s} {v:.6g}" if isinstance(v, float) else f"{k:22s} {v}")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
