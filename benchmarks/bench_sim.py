"""Benchmark: closed-loop simulation speed (real-time factor) and the integrator step.

Run from the repository root::

    .venv/bin/python benchmarks/bench_sim.py [--repeats 7] [--json]

For each configuration, side by side in one process: the 1 kHz loop (quantized sensors, E17
reference gains or the LQR schedule) tracking the 5 -> 30 mm bang-bang plan with 1 s of hold, the
median over ``--repeats`` runs of the wall time of the loop (``TrackingResult.wall_time_s``: plant
integration, sensors and controller; not the one-off plan evaluation) and of the whole ``track``
call, and the real-time factor = simulated time / median loop time. The target of issue 6 is
>= 50x. The substep rows show the price of a finer integrator step.
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from tsa_topp.analysis.testbed.controller import ReferenceGains, Sensors  # noqa: E402
from tsa_topp.analysis.testbed.estimators import VelocityEstimator  # noqa: E402
from tsa_topp.analysis.testbed.plant import PlantConfig  # noqa: E402
from tsa_topp.analysis.testbed.simulate import track  # noqa: E402
from tsa_topp.analysis.testbed.stability import lqr_schedule  # noqa: E402
from tests.problems import reference_transition  # noqa: E402
from tsa_topp import plan_phase_plane  # noqa: E402

__all__ = ["main"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    traj = plan_phase_plane(reference_transition())
    lqr = lqr_schedule()
    cases = {
        "reference gains, Kalman filter, 4 substeps (default)": dict(),
        "LQR schedule, 4 substeps": dict(gains=lqr),
        "reference gains, 8 substeps": dict(plant=PlantConfig(substeps=8)),
        "reference gains, 16 substeps": dict(plant=PlantConfig(substeps=16)),
        # the raw difference and a 2-state velocity filter (a generic state-space step) in place of the
        # Kalman filter's correct/predict (one plant-model evaluation per sample)
        "reference gains, raw difference": dict(sensors=Sensors(estimator=VelocityEstimator())),
        "reference gains, alpha-beta velocity": dict(sensors=Sensors(estimator=VelocityEstimator("alpha-beta", 100.0))),
        "old reading mNm-Jm (ablation)": dict(gains=ReferenceGains(units="mNm-Jm")),
    }
    loop = {k: [] for k in cases}
    total = {k: [] for k in cases}
    sim_time = None
    for _ in range(args.repeats):          # interleaved, so drifts of the machine hit every case
        for name, kw in cases.items():
            t0 = time.perf_counter()
            res = track(traj, hold=1.0, **kw)
            total[name].append(time.perf_counter() - t0)
            loop[name].append(res.wall_time_s)
            sim_time = res.duration
    rows = []
    for name in cases:
        ml, mt = statistics.median(loop[name]), statistics.median(total[name])
        rows.append({"case": name, "simulated_s": sim_time, "loop_median_s": ml, "track_median_s": mt,
                     "realtime_factor_loop": sim_time / ml, "realtime_factor_track": sim_time / mt})
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        print(f"closed loop, 5 -> 30 mm bang-bang + 1 s hold = {sim_time:.3f} s simulated, "
              f"median of {args.repeats}")
        for r in rows:
            print(f"  {r['case']:40s} loop {r['loop_median_s'] * 1e3:7.1f} ms ({r['realtime_factor_loop']:5.0f}x)"
                  f"   track() {r['track_median_s'] * 1e3:7.1f} ms ({r['realtime_factor_track']:5.0f}x)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
