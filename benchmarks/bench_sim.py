"""Benchmark: closed-loop simulation speed (real-time factor), realizations, the integrator step.

Run from the repository root::

    .venv/bin/python benchmarks/bench_sim.py [--repeats 7] [--json] [--before REV]

For each configuration, side by side in one process: the 1 kHz loop (quantized sensors, E17
reference gains or the LQR schedule) tracking the 5 -> 30 mm bang-bang plan with 1 s of hold, the
median over ``--repeats`` runs of the wall time of the loop (``TrackingResult.wall_time_s``: the
compiled kernel) and of the whole ``track`` call, and the real-time factor = simulated time /
median time. The substep rows show the price of a finer integrator step.

Realizations (issue 20): the ocp-jerk reference sequence (8 chained moves, the report's record
lengths) tracked on the default rig as 1 draw and as 16 draws side by side
(:func:`~tsa_topp.analysis.testbed.draws.track_chains`), medians of ``--repeats``. With
``--before REV`` the same sequence's one run is also timed on the code of git revision REV (built
into a temporary folder and run in a subprocess, in this same run), so ``draws16_over_before`` is
16 draws now against one draw then. JSON keys: ``realtime_factor`` (default case, whole
``track()``), ``one_draw_s``, ``draws16_s``, ``draws16_over_one``, ``before_one_draw_s`` and
``draws16_over_before`` (with ``--before``), ``cases`` (the table).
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
from tests.support.problems import reference_transition  # noqa: E402
from tsa_topp import plan_phase_plane  # noqa: E402

__all__ = ["main"]


_BEFORE_SNIPPET = r"""
import json, statistics, sys, time
from tsa_topp import Limits, TSAParams
from tsa_topp.analysis import registry
from tsa_topp.analysis.report.sequence import reference_sequence
from tsa_topp.analysis.testbed.chains import record_holds
from tsa_topp.analysis.testbed.facts import Rig
from tsa_topp.analysis.testbed.simulate import track_sequence
seq = reference_sequence(TSAParams(), Limits())
plans = {"ocp-jerk": [registry.plan(t, "ocp-jerk") for t in seq]}
holds = record_holds(plans)["ocp-jerk"]
opts = Rig().options()
times = []
for _ in range(int(sys.argv[1])):
    t0 = time.perf_counter()
    track_sequence(plans["ocp-jerk"], holds=holds, **opts)
    times.append(time.perf_counter() - t0)
print(json.dumps(statistics.median(times)))
"""


def _before(rev: str, repeats: int) -> float:
    """Median wall time of one run of the ocp-jerk sequence on the code of ``rev`` [s]."""
    import subprocess
    import tempfile

    root = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        src, site = Path(tmp) / "src", Path(tmp) / "site"
        src.mkdir()
        archive = subprocess.run(["git", "-C", str(root), "archive", rev], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                        "--target", str(site), str(src)], check=True, capture_output=True)
        env = dict(__import__("os").environ, PYTHONPATH=str(site), TSA_TOPP_CACHE=str(Path(tmp) / "cache"))
        out = subprocess.run([sys.executable, "-c", _BEFORE_SNIPPET, str(repeats)], check=True, capture_output=True,
                             text=True, env=env, cwd=tmp).stdout
    return float(json.loads(out))


def _draws(repeats: int) -> dict:
    from tsa_topp import Limits, TSAParams
    from tsa_topp.analysis import registry
    from tsa_topp.analysis.report.sequence import reference_sequence
    from tsa_topp.analysis.testbed.chains import record_holds
    from tsa_topp.analysis.testbed.draws import Draws, track_chains
    from tsa_topp.analysis.testbed.facts import Rig

    seq = reference_sequence(TSAParams(), Limits())
    plans = {"ocp-jerk": [registry.plan(t, "ocp-jerk") for t in seq]}
    holds = record_holds(plans)
    opts = Rig().options()
    track_chains(plans, holds, Draws(1), **opts)           # compiled code loaded once
    one = statistics.median(_wall(lambda: track_chains(plans, holds, Draws(1), **opts)) for _ in range(repeats))
    many = statistics.median(_wall(lambda: track_chains(plans, holds, Draws(16), **opts)) for _ in range(repeats))
    simulated = sum(t.duration + h for t, h in zip(plans["ocp-jerk"], holds["ocp-jerk"]))
    return {"sequence_simulated_s": simulated, "one_draw_s": one, "draws16_s": many, "draws16_over_one": many / one}


def _wall(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--before", metavar="REV", help="also time one run of the sequence on git revision REV")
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
    out = {"realtime_factor": rows[0]["realtime_factor_track"], **_draws(args.repeats), "cases": rows}
    if args.before:
        out["before"] = args.before
        out["before_one_draw_s"] = _before(args.before, args.repeats)
        out["draws16_over_before"] = out["draws16_s"] / out["before_one_draw_s"]
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"closed loop, 5 -> 30 mm bang-bang + 1 s hold = {sim_time:.3f} s simulated, "
              f"median of {args.repeats}")
        for r in rows:
            print(f"  {r['case']:40s} loop {r['loop_median_s'] * 1e3:7.2f} ms ({r['realtime_factor_loop']:5.0f}x)"
                  f"   track() {r['track_median_s'] * 1e3:7.2f} ms ({r['realtime_factor_track']:5.0f}x)")
        print(f"ocp-jerk reference sequence ({out['sequence_simulated_s']:.2f} s simulated): one draw "
              f"{out['one_draw_s'] * 1e3:.1f} ms, 16 draws {out['draws16_s'] * 1e3:.1f} ms "
              f"({out['draws16_over_one']:.1f}x one draw)")
        if args.before:
            print(f"  one draw on {args.before}: {out['before_one_draw_s'] * 1e3:.1f} ms; 16 draws now / one then = "
                  f"{out['draws16_over_before']:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
