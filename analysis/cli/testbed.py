"""``tsa-topp track`` and ``tsa-topp stability``: the simulated testbed from the command line.

Both run the default rig of docs/testbed.md §6 (gain reading, estimator, plant unknowns as
calibrated) unless an option changes one of its parts.

Units at this edge: positions in mm, torque in mN·m in the text output; the JSON keys name their
unit (SI values).
"""
from __future__ import annotations

import argparse
import json
import math
from typing import Any

from .output import verdict

__all__ = ["add_track_arguments", "run_track", "run_pair_track", "add_stability_arguments", "run_stability"]


ESTIMATOR_CHOICES = ("kalman", "difference", "average", "lowpass1", "lowpass2", "alpha-beta")


def _add_loop_args(p: argparse.ArgumentParser) -> None:
    from ..testbed.controller import DEFAULT_UNITS, UNIT_READINGS
    from ..testbed.plant import REACTIONS

    p.add_argument("--gains", choices=("reference", "lqr"), default="reference",
                   help="E17 reference gains or the python-control LQR schedule")
    p.add_argument("--units", choices=tuple(UNIT_READINGS), default=DEFAULT_UNITS,
                   help=f"reading of the E17 gain units (default {DEFAULT_UNITS}; docs/testbed.md)")
    p.add_argument("--estimator", "--velocity", dest="estimator", choices=ESTIMATOR_CHOICES, default=None,
                   help="the firmware's state estimate: the disturbance-augmented Kalman filter (the default "
                        "rig's) or a velocity filter on both encoders (ablation)")
    p.add_argument("--kalman-noise", type=float, metavar="ALPHA",
                   help="Kalman filter: disturbance increments per sample as a fraction of the Coulomb levels "
                        "(default: the calibrated value)")
    p.add_argument("--velocity-samples", type=int, default=4, metavar="M",
                   help="M of --estimator average (default 4)")
    p.add_argument("--velocity-cutoff", type=float, metavar="HZ",
                   help="cutoff / bandwidth of --estimator lowpass1, lowpass2, alpha-beta [Hz]")
    p.add_argument("--damping", type=float, metavar="ZETA",
                   help="string damping ratio of the rig: the plant's, and the Kalman filter's design model "
                        "(default: the calibrated value)")
    p.add_argument("--stiffness-scale", type=float, metavar="K",
                   help="true / identified string stiffness of the plant (default: the calibrated value)")
    p.add_argument("--coulomb-scale", type=float, metavar="C",
                   help="true / identified Coulomb friction of the plant (default: the calibrated value)")
    p.add_argument("--stiction-ratio", type=float, metavar="S",
                   help="break-away / sliding friction of the plant (default: the calibrated value)")
    p.add_argument("--reaction", choices=REACTIONS, default="potential",
                   help="reaction torque of the string: from the plant's potential (default) or E7's (ablation)")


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
                   help="also F1 alone: worst max|z| per estimator and string damping (the full "
                        "calibration is tsa-topp calibrate)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a table")


def _loop(args: argparse.Namespace, params):
    """(plant, sensors, gains, rig) of the command line: the default rig with the options given."""
    import dataclasses

    from tsa_topp import InvalidParameterError

    from ..testbed.controller import Sensors
    from ..testbed.estimators import VelocityEstimator
    from ..testbed.facts import Rig
    from ..testbed.kalman import KalmanEstimator
    from ..testbed.stability import lqr_schedule

    rig = Rig(params=params, units=args.units, reaction=args.reaction)
    changes = {k: v for k, v in (("damping_ratio", args.damping), ("stiffness_scale", args.stiffness_scale),
                                 ("coulomb_scale", args.coulomb_scale), ("stiction_ratio", args.stiction_ratio))
               if v is not None}
    est = Sensors().estimator
    kalman = args.estimator == "kalman" or (args.estimator is None and isinstance(est, KalmanEstimator))
    if args.kalman_noise is not None and not kalman:
        raise InvalidParameterError(f"--kalman-noise applies to --estimator kalman, not {args.estimator}")
    if args.velocity_cutoff is not None and kalman:
        raise InvalidParameterError("--velocity-cutoff applies to the velocity filters, not the Kalman filter "
                                    "(--estimator lowpass1, lowpass2, alpha-beta)")
    if kalman:
        if args.kalman_noise is not None or args.estimator == "kalman":
            est = KalmanEstimator() if args.kalman_noise is None else KalmanEstimator(disturbance_noise=args.kalman_noise)
    elif args.estimator is not None:  # a bad estimator setting is an InvalidParameterError: one line, exit 2
        est = VelocityEstimator(args.estimator, args.velocity_cutoff, args.velocity_samples)
    rig = dataclasses.replace(rig, estimator=est, **changes)
    cfg, sensors = rig.plant(), rig.sensors()
    gains = lqr_schedule(config=cfg) if args.gains == "lqr" else rig.gains()
    return cfg, sensors, gains, rig


def _finite(v: Any) -> Any:
    return None if isinstance(v, float) and not math.isfinite(v) else v


def run_track(args: argparse.Namespace, transition_from_args, method_options, plan_record) -> int:
    """Plan, verify, track in closed loop and print the metrics."""
    from tsa_topp import verify

    from .. import registry
    from ..testbed.simulate import DEFAULT_HOLD, track

    tr = transition_from_args(args)
    traj = registry.plan(tr, args.method, **method_options(args))
    report = verify(traj, tr)
    cfg, sensors, gains, rig = _loop(args, tr.params)
    res = track(traj, gains=gains, plant=cfg, sensors=sensors,
                hold=DEFAULT_HOLD if args.hold is None else args.hold)
    rec = plan_record(traj, report)
    rec.update({k: _finite(v) for k, v in res.metrics.as_dict().items()})
    rec.update(gains=args.gains, estimator=sensors.estimator.label, rig=rig.as_dict(),
               units=args.units, damping_ratio=cfg.damping_ratio,
               sim_wall_time_s=res.wall_time_s, slack_intervals_s=res.slack_intervals())
    if args.json:
        print(json.dumps(rec, indent=2))
        return verdict(report)
    m = res.metrics
    ts = f"{m.settling_time_s * 1e3:.1f} ms" if m.settled else "not settled"
    print(f"{rec['method']} tracked ({args.gains} gains, 1 kHz, {rec['estimator']}): "
          f"{rec['from_mm']:g} mm -> {rec['to_mm']:g} mm")
    print(f"  t_f calc   = {m.planned_tf_s * 1e3:.1f} ms   t_f actual = {ts} (band {m.band_m * 1e3:.3g} mm)")
    print(f"  overshoot  = {m.overshoot_pct:.2f} %   max |X - X*| = {m.max_tracking_error_m * 1e3:.2f} mm")
    print(f"  tension    = [{m.tension_min_N:.2f}, {m.tension_max_N:.2f}] N   slack {m.slack_time_s * 1e3:.1f} ms")
    print(f"  torque     = [{m.torque_min_Nm * 1e3:.1f}, {m.torque_max_Nm * 1e3:.1f}] mN·m   "
          f"RMS power {m.rms_power_W:.3f} W   ∫|τθ̇| {m.energy_J:.3f} J")
    return verdict(report)


def run_pair_track(args: argparse.Namespace, options: dict[str, Any]) -> int:
    """``track --device pair``: plan the pair move, verify it, track it on the simulated pair with the
    single rig's unknowns (docs/testbed.md §8) and print the metrics (per side where they are)."""
    from tsa_topp import InvalidParameterError, TSAParams
    from tsa_topp.checks import require_number
    from tsa_topp.pair import verify_pair

    from .. import registry
    from ..testbed.pair_simulate import pair_rig, track_pair
    from ..testbed.simulate import DEFAULT_HOLD
    from .pair import pair_plan_record, pair_transition_from_args

    if args.gains != "reference":
        raise InvalidParameterError(f"--gains {args.gains} is the single device's schedule; --device pair runs "
                                    "the reference E17 gains on each motor")
    if args.estimator not in (None, "kalman"):
        raise InvalidParameterError(f"--estimator {args.estimator} is the single device's; --device pair runs "
                                    "the pair's Kalman filter (--estimator kalman)")
    if args.hold is not None:  # refused before the planner runs
        require_number("hold", args.hold, 0.0, unit="s")
    tr = pair_transition_from_args(args)
    traj = registry.plan_pair(tr, args.method, **options)
    report = verify_pair(traj, tr)
    _, _, _, rig = _loop(args, TSAParams())
    res = track_pair(traj, hold=DEFAULT_HOLD if args.hold is None else args.hold, **pair_rig(rig, tr.params))
    m = res.metrics
    rec = pair_plan_record(traj, report)
    rec.update({k: _finite(v) for k, v in m.as_dict().items()})
    rec.update(tension_min_N=min(m.tension_min_1_N, m.tension_min_2_N),
               tension_max_N=max(m.tension_max_1_N, m.tension_max_2_N),
               torque_min_Nm=min(m.torque_min_1_Nm, m.torque_min_2_Nm),
               torque_max_Nm=max(m.torque_max_1_Nm, m.torque_max_2_Nm),
               gains=args.gains, estimator=f"pair {res.sensors.estimator.label}", rig=rig.as_dict(), units=args.units,
               damping_ratio=res.plant.damping_ratio, sim_wall_time_s=res.wall_time_s)
    if args.json:
        print(json.dumps(rec, indent=2))
        return verdict(report)
    ts = f"{m.settling_time_s * 1e3:.1f} ms" if m.settled else "not settled"
    print(f"{rec['method']} (pair) tracked (reference gains per motor, 1 kHz, {rec['estimator']}): "
          f"{rec['from_deg']:g}° -> {rec['to_deg']:g}°")
    print(f"  t_f calc   = {m.planned_tf_s * 1e3:.1f} ms   t_f actual = {ts} (band {math.degrees(m.band_rad):.3g}°)")
    print(f"  overshoot  = {m.overshoot_pct:.2f} %   max |q - q*| = {math.degrees(m.max_tracking_error_rad):.2f}°")
    for i in (1, 2):
        g = lambda k: getattr(m, k.format(i))  # noqa: E731
        print(f"  side {i}: tension [{g('tension_min_{}_N'):.2f}, {g('tension_max_{}_N'):.2f}] N   slack "
              f"{g('slack_time_{}_s') * 1e3:.1f} ms   torque [{g('torque_min_{}_Nm') * 1e3:.1f}, "
              f"{g('torque_max_{}_Nm') * 1e3:.1f}] mN·m   ∫|τθ̇| {g('energy_{}_J'):.3f} J")
    return verdict(report)


def run_stability(args: argparse.Namespace) -> int:
    """Print the linearized stability sweep over the stroke."""
    from tsa_topp import TSAParams, load_toml

    from ..testbed.stability import calibration_table, stability_sweep

    params = load_toml(args.params)[0] if args.params else TSAParams()
    cfg, sensors, gains, rig = _loop(args, params)
    sw = stability_sweep(gains=gains, config=cfg, sensors=sensors)
    rows = [{k: _finite(v) for k, v in r.items()} for r in sw.records()]
    cal = calibration_table(params=params) if args.calibration else None
    if args.json:
        rec = {"gains": args.gains, "estimator": sensors.estimator.label, "rig": rig.as_dict(),
               "units": args.units, "damping_ratio": cfg.damping_ratio, "all_stable": sw.all_stable, "points": rows}
        if cal is not None:
            rec["calibration"] = cal
        print(json.dumps(rec, indent=2))
        return 0
    units = f" ({args.units})" if args.gains == "reference" else ""
    print(f"linearized loop at rest, ZOH 1 kHz + 1 sample delay, {args.gains} gains{units}, "
          f"string damping {cfg.damping_ratio:g}, estimator: {sensors.estimator.label}")
    print("least-damped mode: the closed-loop pole with the smallest damping ratio (s = ln z / T_s)")
    print(f"{'X0 [mm]':>8} {'stable':>6} {'max|z|':>8} {'zeta least':>10} {'wn least':>9} {'GM [x]':>7} {'PM [deg]':>8}")
    for r in sw.records():
        print(f"{r['X0_mm']:8.1f} {str(r['stable']):>6} {r['spectral_radius']:8.5f} {r['zeta_least']:10.3f} "
              f"{r['wn_least_rad_s']:9.1f} {r['gain_margin']:7.3f} {r['phase_margin_deg']:8.2f}")
    print(f"all stable: {sw.all_stable}")
    if cal is not None:
        print("F1 alone (reference gains): worst max|z| over the stroke; < 1 is stable everywhere")
        print(f"{'estimator':>24} " + " ".join(f"z={z:<5g}" for z in cal["damping_ratios"]))
        for name, row in zip(cal["estimators"], cal["worst_radius"]):
            print(f"{name:>24} " + " ".join(f"{v:7.4f}" for v in row))
        print("gain-unit readings at the default damping: "
              + ", ".join(f"{u}: {v:.4f}" for u, v in cal["units"].items()))
    return 0
