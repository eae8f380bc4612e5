"""``tsa-topp track`` and ``tsa-topp stability``: the simulated testbed from the command line.

Units at this edge: positions in mm, torque in mN·m in the text output; the JSON keys name their
unit (SI values).
"""
from __future__ import annotations

import argparse
import json
import math
from typing import Any

__all__ = ["add_track_arguments", "run_track", "add_stability_arguments", "run_stability"]


def _add_loop_args(p: argparse.ArgumentParser) -> None:
    from ..testbed.controller import DEFAULT_UNITS, UNIT_READINGS
    from ..testbed.estimators import ESTIMATOR_KINDS

    p.add_argument("--gains", choices=("reference", "lqr"), default="reference",
                   help="E17 reference gains or the python-control LQR schedule")
    p.add_argument("--units", choices=tuple(UNIT_READINGS), default=DEFAULT_UNITS,
                   help=f"reading of the E17 gain units (default {DEFAULT_UNITS}; docs/testbed.md)")
    p.add_argument("--velocity", choices=ESTIMATOR_KINDS, default=None,
                   help="velocity estimator on both encoders (default: raw difference; "
                        "--velocity-cutoff alone gives the first-order low-pass)")
    p.add_argument("--velocity-samples", type=int, default=4, metavar="M",
                   help="M of --velocity average (default 4)")
    p.add_argument("--damping", type=float, metavar="ZETA",
                   help="string damping ratio of the plant (default: the calibrated value)")
    p.add_argument("--velocity-cutoff", type=float, metavar="HZ",
                   help="cutoff / bandwidth of the velocity filter [Hz] (default: raw difference)")


def add_track_arguments(p: argparse.ArgumentParser, add_problem_args) -> None:
    """Options of ``track``: the problem options of ``plan`` plus the loop's."""
    add_problem_args(p)
    _add_loop_args(p)
    p.add_argument("--hold", type=float, default=None, metavar="S",
                   help="time simulated after the plan ends [s] (default 1.0)")


def add_stability_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``stability``."""
    _add_loop_args(p)
    p.add_argument("--params", metavar="FILE.toml", help="TSA parameters file")
    p.add_argument("--calibration", action="store_true",
                   help="also the calibration table: worst max|z| per velocity cutoff and string damping")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def _loop(args: argparse.Namespace, params):
    from ..testbed.controller import ReferenceGains, Sensors
    from ..testbed.estimators import VelocityEstimator
    from ..testbed.plant import PlantConfig
    from ..testbed.stability import lqr_schedule

    cfg = PlantConfig(params=params) if args.damping is None else PlantConfig(params=params, damping_ratio=args.damping)
    if args.velocity is None:
        sensors = Sensors(velocity_cutoff_hz=args.velocity_cutoff)
    else:  # a bad estimator setting is an InvalidParameterError: one line, exit 2, as everywhere
        sensors = Sensors(velocity=VelocityEstimator(args.velocity, args.velocity_cutoff, args.velocity_samples))
    gains = lqr_schedule(config=cfg) if args.gains == "lqr" else ReferenceGains(units=args.units, params=params)
    return cfg, sensors, gains


def _finite(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def run_track(args: argparse.Namespace, transition_from_args, method_options, plan_record) -> int:
    """Plan, verify, track in closed loop and print the metrics."""
    from tsa_topp import verify

    from .. import registry
    from ..testbed.simulate import DEFAULT_HOLD, track

    tr = transition_from_args(args)
    traj = registry.plan(tr, args.method, **method_options(args))
    report = verify(traj)
    cfg, sensors, gains = _loop(args, tr.params)
    res = track(traj, gains=gains, plant=cfg, sensors=sensors,
                hold=DEFAULT_HOLD if args.hold is None else args.hold)
    rec = plan_record(traj, report)
    rec.update({k: _finite(v) for k, v in res.metrics.as_dict().items()})
    rec.update(gains=args.gains, units=args.units, velocity_estimator=sensors.estimator.label,
               damping_ratio=cfg.damping_ratio, velocity_cutoff_hz=sensors.velocity_cutoff_hz,
               sim_wall_time_s=res.wall_time_s, slack_intervals_s=res.slack_intervals())
    if args.json:
        print(json.dumps(rec, indent=2))
        return 0
    m = res.metrics
    ts = f"{m.settling_time_s * 1e3:.1f} ms" if m.settled else "not settled"
    print(f"{rec['method']} tracked ({args.gains} gains, 1 kHz): {rec['from_mm']:g} mm -> {rec['to_mm']:g} mm")
    print(f"  t_f calc   = {m.planned_tf_s * 1e3:.1f} ms   t_f actual = {ts} (band {m.band_m * 1e3:.3g} mm)")
    print(f"  overshoot  = {m.overshoot_pct:.2f} %   max |X - X*| = {m.max_tracking_error_m * 1e3:.2f} mm")
    print(f"  tension    = [{m.tension_min_N:.2f}, {m.tension_max_N:.2f}] N   slack {m.slack_time_s * 1e3:.1f} ms")
    print(f"  torque     = [{m.torque_min_Nm * 1e3:.1f}, {m.torque_max_Nm * 1e3:.1f}] mN·m   "
          f"RMS power {m.rms_power_W:.3f} W   ∫|τθ̇| {m.energy_J:.3f} J")
    return 0


def run_stability(args: argparse.Namespace) -> int:
    """Print the linearized stability sweep over the stroke."""
    from tsa_topp import TSAParams, load_toml

    from ..testbed.stability import calibration_table, stability_sweep

    params = load_toml(args.params)[0] if args.params else TSAParams()
    cfg, sensors, gains = _loop(args, params)
    sw = stability_sweep(gains=gains, config=cfg, sensors=sensors)
    rows = [{k: _finite(v) for k, v in r.items()} for r in sw.records()]
    cal = calibration_table(params=params) if args.calibration else None
    if args.json:
        rec = {"gains": args.gains, "units": args.units, "velocity_estimator": sensors.estimator.label,
               "damping_ratio": cfg.damping_ratio, "velocity_cutoff_hz": sensors.velocity_cutoff_hz,
               "all_stable": sw.all_stable, "points": rows}
        if cal is not None:
            rec["calibration"] = cal
        print(json.dumps(rec, indent=2))
        return 0
    units = f" ({args.units})" if args.gains == "reference" else ""
    print(f"linearized loop at rest, ZOH 1 kHz + 1 sample delay, {args.gains} gains{units}, "
          f"string damping {cfg.damping_ratio:g}, velocity: {sensors.estimator.label}")
    print("least-damped mode: the closed-loop pole with the smallest damping ratio (s = ln z / T_s)")
    print(f"{'X0 [mm]':>8} {'stable':>6} {'max|z|':>8} {'zeta least':>10} {'wn least':>9} {'GM [x]':>7} {'PM [deg]':>8}")
    for r in sw.records():
        print(f"{r['X0_mm']:8.1f} {str(r['stable']):>6} {r['spectral_radius']:8.5f} {r['zeta_least']:10.3f} "
              f"{r['wn_least_rad_s']:9.1f} {r['gain_margin']:7.3f} {r['phase_margin_deg']:8.2f}")
    print(f"all stable: {sw.all_stable}")
    if cal is not None:
        print("calibration (reference gains): worst max|z| over the stroke; < 1 is stable everywhere")
        print(f"{'velocity':>14} " + " ".join(f"z={z:<5g}" for z in cal["damping_ratios"]))
        for fc, row in zip(cal["cutoffs_hz"], cal["worst_radius"]):
            name = "raw diff" if fc is None else f"LP {fc:g} Hz"
            print(f"{name:>14} " + " ".join(f"{v:7.4f}" for v in row))
        print("gain-unit readings at the default damping: "
              + ", ".join(f"{u}: {v:.4f}" for u, v in cal["units"].items()))
    return 0
