"""Benchmark: identification (issue 24) — fit time of a 60 s, 1 kHz log and the round-trip study.

Run from the repository root::

    .venv/bin/python benchmarks/bench_identify.py [--devices 20] [--duration 60] [--json OUT.json] [--quick]

1. **Fit time**: the 60 s excitation of ``tsa-topp excite`` tracked on the reference device, the
   median wall time of :func:`~tsa_topp.analysis.identify.fit.identify` over ``--repeats`` fits
   (goal <= 10 s on 2 cores; the timings share the cores, run on a quiet machine).
2. **Round trip**: ``--devices`` hidden devices, every parameter uniform within ±30 % of the
   reference (seeded), the same excitation run on each (motor feedback), identified from the log
   only; per parameter the largest and the median |error| and the fraction of devices whose
   truth lies in the 95 % interval, with and without a load cell. Plus the published device itself.
3. **It pays off**: per device, the 5 -> 30 mm (scaled to L) phase-plane plan on the identified
   device under the backed-off limits, verified on the hidden device; tracked on it (8 draws, the
   controller on the identified model) against the same move planned and tracked on the truth:
   the median t_f actual and overshoot of the identified plan inside the p5-p95 of the true one's.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from tsa_topp import Limits, TSAParams, Transition, verify  # noqa: E402
from tsa_topp.analysis import registry  # noqa: E402
from tsa_topp.analysis.identify.experiments import ExcitationSpec, excitation  # noqa: E402
from tsa_topp.analysis.identify.fit import FIT_FIELDS, identify  # noqa: E402
from tsa_topp.analysis.identify.planning import planning_margin, reference_moves  # noqa: E402
from tsa_topp.analysis.identify.roundtrip import hidden_devices, round_trip  # noqa: E402
from tsa_topp.analysis.identify.simulated import LogSensors, rig_log, track_plan  # noqa: E402
from tsa_topp.analysis.testbed.draws import Draws, spread, track_draws  # noqa: E402
from tsa_topp.analysis.testbed.facts import Rig  # noqa: E402


def fit_time(plan, repeats: int) -> dict:
    log = rig_log(track_plan(plan.moves, plan.rests, TSAParams(), feedback="motor", seed=0))
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        identify([log])
        times.append(time.perf_counter() - t0)
    return {"log_s": log.duration, "samples": log.n, "median_s": statistics.median(times), "times_s": times}


def pays_off(truth: TSAParams, result, draws: Draws) -> dict:
    a, b = reference_moves(truth.length)[0]
    lim = Limits()
    margin = planning_margin(result, lim)
    ident = registry.plan(Transition(a, b, result.params, margin.limits), "phase-plane")
    on_truth = verify(ident, Transition(a, b, truth, lim))
    ref = registry.plan(Transition(a, b, truth, lim), "phase-plane")
    rig = Rig()

    def tracked(plan, model):
        o = Rig(params=model).options(truth)
        runs = track_draws(plan, draws, **o)
        return (spread([r.metrics.settling_bound_s for r in runs]), spread([r.metrics.overshoot_pct for r in runs]))

    (ts_i, os_i), (ts_t, os_t) = tracked(ident, result.params), tracked(ref, truth)
    del rig
    return {"margin": margin.margin, "verify_on_truth": on_truth.feasible,
            "worst_violation": on_truth.max_violation,
            "tf_identified_s": ts_i.median, "tf_true_interval_s": [ts_t.low, ts_t.high],
            "overshoot_identified_pct": os_i.median, "overshoot_true_interval_pct": [os_t.low, os_t.high],
            # within the interval, or no worse than the true plan's own spread allows (a faster
            # settling or a smaller overshoot than the truth's interval is not a failure)
            "tf_ok": ts_i.median <= ts_t.high, "overshoot_ok": os_i.median <= max(os_t.high, 1e-9)}


def study(plan, devices: int, load_cell: bool, with_payoff: bool) -> dict:
    rows, t0 = [], time.perf_counter()
    for k, truth in enumerate(hidden_devices(devices, seed=2024)):
        rt = round_trip(truth, plan, seed=k, sensors=LogSensors(load_cell=load_cell))
        row = rt.as_dict()
        if with_payoff:
            row["pays_off"] = pays_off(truth, rt.result, Draws(8, k))
        rows.append(row)
        print(f"  device {k:2d}: max |error| {100 * max(abs(v) for v in rt.errors.values()):.2f} %, "
              f"covered {sum(bool(c) for c in rt.covered.values())}/{len(FIT_FIELDS)}, fit {rt.result.fit_time_s:.1f} s"
              + (f", verify on truth {row['pays_off']['verify_on_truth']}, t_f ok {row['pays_off']['tf_ok']}"
                 if with_payoff else ""), flush=True)
    per = {}
    for f in FIT_FIELDS:
        e = np.array([abs(r["relative_error"][f]) for r in rows])
        c = [r["covered"][f] for r in rows if r["covered"][f] is not None]
        per[f] = {"max_abs_error_pct": 100 * float(e.max()), "median_abs_error_pct": 100 * float(np.median(e)),
                  "coverage": float(np.mean(c)) if c else None,
                  "unidentified": sum(f in r["unidentified"] for r in rows)}
    out = {"devices": devices, "load_cell": load_cell, "per_parameter": per, "rows": rows,
           "wall_s": time.perf_counter() - t0}
    if with_payoff:
        out["verify_on_truth"] = sum(r["pays_off"]["verify_on_truth"] for r in rows)
        out["tf_ok"] = sum(r["pays_off"]["tf_ok"] for r in rows)
        out["overshoot_ok"] = sum(r["pays_off"]["overshoot_ok"] for r in rows)
    return out


def table(res: dict) -> str:
    lines = [f"| parameter | max abs error | median abs error | 95 % interval holds the truth |", "|---|---|---|---|"]
    for f, v in res["per_parameter"].items():
        cov = "n/a" if v["coverage"] is None else f"{v['coverage']:.0%}"
        lines.append(f"| {f} | {v['max_abs_error_pct']:.2f} % | {v['median_abs_error_pct']:.2f} % | {cov} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--devices", type=int, default=20)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--quick", action="store_true", help="3 devices, 30 s, one fit timed")
    ap.add_argument("--json", metavar="OUT.json")
    args = ap.parse_args(argv)
    if args.quick:
        args.devices, args.duration, args.repeats = 3, 30.0, 1
    plan = excitation(spec=ExcitationSpec(duration=args.duration, sweep_s=min(8.0, args.duration / 8)))
    out = {"duration_s": plan.duration}
    out["fit_time"] = fit_time(plan, args.repeats)
    print(f"fit time of a {out['fit_time']['log_s']:.1f} s log at 1 kHz ({out['fit_time']['samples']} samples): "
          f"median {out['fit_time']['median_s']:.2f} s over {args.repeats}", flush=True)
    ref = round_trip(TSAParams(), plan, seed=99)
    out["published"] = ref.as_dict()
    print("published device: " + ", ".join(f"{f} {100 * e:+.2f} %{'' if ref.covered[f] else ' (outside)'}"
                                            for f, e in ref.errors.items()), flush=True)
    for load_cell in (True, False):
        print(f"round trip over {args.devices} hidden devices, load cell {load_cell}:", flush=True)
        res = study(plan, args.devices, load_cell, with_payoff=load_cell)
        out["load_cell" if load_cell else "no_load_cell"] = res
        print(table(res))
        if load_cell:
            print(f"pays off: verify on the hidden device {res['verify_on_truth']}/{args.devices}, t_f within "
                  f"{res['tf_ok']}/{args.devices}, overshoot within {res['overshoot_ok']}/{args.devices}", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2, default=float))
    return 0


if __name__ == "__main__":
    sys.exit(main())
