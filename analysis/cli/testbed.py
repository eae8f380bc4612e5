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

from .exit_codes import ExitCode
from .output import print_provenance, verdict

__all__ = ["add_track_arguments", "run_track", "add_track_plan_arguments", "run_track_plan", "run_pair_track", "add_stability_arguments", "run_stability",
           "add_facts_arguments", "run_facts"]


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


def _add_draw_args(p: argparse.ArgumentParser) -> None:
    from ..testbed import DEFAULT_DRAWS

    p.add_argument("--realizations", type=int, default=DEFAULT_DRAWS, metavar="N",
                   help=f"draws of sensor noise, start offset and last-bit jitter (default {DEFAULT_DRAWS}; "
                        "docs/testbed.md §4.1): every tracked number is the median over them, with its p5-p95 spread")
    p.add_argument("--seed", type=int, default=0, metavar="S", help="seed of the draws (default 0)")


def _draws(args: argparse.Namespace):
    from tsa_topp.checks import require_int

    from ..testbed.draws import Draws

    require_int("--realizations", args.realizations, 1)
    require_int("--seed", args.seed, 0)
    return Draws(args.realizations, args.seed)


def add_track_arguments(p: argparse.ArgumentParser, add_problem_args) -> None:
    """Options of ``track``: the problem options of ``plan`` plus the loop's."""
    add_problem_args(p)
    _add_loop_args(p)
    _add_draw_args(p)
    p.add_argument("--hold", type=float, default=None, metavar="S",
                   help="time simulated after the plan ends [s] (default 1.0)")


def add_facts_arguments(p: argparse.ArgumentParser) -> None:
    """Options of ``facts``: the rig (the loop's options) and the draws."""
    _add_loop_args(p)
    _add_draw_args(p)
    p.add_argument("--params", metavar="FILE.toml", help="TSA parameters (and optional [limits]) file")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of the verdicts")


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
    from ..testbed.draws import spread, track_draws
    from ..testbed.simulate import DEFAULT_HOLD

    tr = transition_from_args(args)
    draws = _draws(args)
    traj = registry.plan(tr, args.method, **method_options(args))
    report = verify(traj, tr)
    cfg, sensors, gains, rig = _loop(args, tr.params)
    runs = track_draws(traj, draws, gains=gains, plant=cfg, sensors=sensors,
                       hold=DEFAULT_HOLD if args.hold is None else args.hold)
    rec = plan_record(traj, report)
    metrics = [r.metrics.as_dict() for r in runs]
    spreads: dict[str, list] = {}
    for key, value in metrics[0].items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) and value is not None:
            continue
        if key == "settling_time_s":    # censored at the record where a draw did not settle
            sp = spread([r.metrics.settling_bound_s for r in runs], censored=sum(not r.metrics.settled for r in runs))
        else:
            sp = spread([m[key] if m[key] is not None else float("nan") for m in metrics])
        rec[key] = _finite(sp.median)
        spreads[key] = [_finite(sp.low), _finite(sp.high)]
    rec["settled"] = all(r.metrics.settled for r in runs)
    rec["settled_draws"] = sum(r.metrics.settled for r in runs)
    rec.update(realizations=draws.count, seed=draws.seed, spread=spreads)
    rec.update(gains=args.gains, estimator=sensors.estimator.label, rig=rig.as_dict(),
               units=args.units, damping_ratio=cfg.damping_ratio,
               sim_wall_time_s=sum(r.wall_time_s for r in runs), slack_intervals_s=runs[0].slack_intervals())
    if args.json:
        print(json.dumps(rec, indent=2))
        return verdict(report)

    def show(key: str, scale: float, fmt: str) -> str:
        lo, hi = spreads[key]
        if rec[key] is None:
            return "n/a"
        return f"{rec[key] * scale:{fmt}} [{(lo or 0) * scale:{fmt}}-{(hi or 0) * scale:{fmt}}]"

    ts = show("settling_time_s", 1e3, ".1f") + " ms"
    if rec["settled_draws"] < draws.count:
        ts += f" ({draws.count - rec['settled_draws']} of {draws.count} draws not settled: at least the record)"
    print(f"{rec['method']} tracked ({args.gains} gains, 1 kHz, {rec['estimator']}): "
          f"{rec['from_mm']:g} mm -> {rec['to_mm']:g} mm; median [p5-p95] over {draws.count} draws (seed {draws.seed})")
    print_provenance(rec)
    print(f"  t_f calc   = {rec['planned_tf_s'] * 1e3:.1f} ms   t_f actual = {ts} (band {rec['band_m'] * 1e3:.3g} mm)")
    print(f"  overshoot  = {show('overshoot_pct', 1.0, '.2f')} %   max |X - X*| = {show('max_tracking_error_m', 1e3, '.2f')} mm")
    print(f"  tension    = min {show('tension_min_N', 1.0, '.2f')} N, max {show('tension_max_N', 1.0, '.2f')} N   "
          f"slack {show('slack_time_s', 1e3, '.1f')} ms")
    print(f"  torque     = min {show('torque_min_Nm', 1e3, '.1f')}, max {show('torque_max_Nm', 1e3, '.1f')} mN·m   "
          f"RMS power {show('rms_power_W', 1.0, '.3f')} W   ∫|τθ̇| {show('energy_J', 1.0, '.3f')} J")
    return verdict(report)


def run_facts(args: argparse.Namespace) -> int:
    """F1–F4 of a configuration over its draws; exit 0 exactly when it is admissible, 3 when not."""
    from tsa_topp import Limits, TSAParams, load_toml

    from ..testbed import calibration, facts

    params, limits = (load_toml(args.params) if args.params else (TSAParams(), None))
    draws = _draws(args)
    _, _, _, rig = _loop(args, params)
    plans, seq, _ = calibration.sequence_plans(params, limits or Limits())
    runs: dict[str, Any] = {}
    rec = facts.check(rig, plans, draws, seq, runs)
    verdicts = facts.verdicts(rec)
    out = {"admissible": rec["admissible"], "fails": rec["fails"], "realizations": draws.count, "seed": draws.seed,
           "rig": rec["rig"], "facts": verdicts, "required_margin": {"F1": facts.RADIUS_LIMIT, "F2-F4": facts.MARGIN},
           "records": rec}
    if rec["admissible"]:   # the headline of the comparison on this rig, from F4's runs
        from ..report.sequence import longest_index

        comp = calibration.comparison_draws(runs["f4"], longest=longest_index(seq))
        out["headline"] = {name: {key: {"median": k[key], "interval": comp["kappa_spread"][name][key],
                                        "held_fraction": comp["held"][name][key]} for key in ("kappa_t", "kappa_P")}
                           for name, k in comp["kappa"].items()}
    if args.json:
        from ..testbed.metrics import json_ready

        print(json.dumps(json_ready(out), indent=2))
    else:
        print(f"rig facts of {', '.join(f'{k}={v}' for k, v in rec['rig'].items())} over {draws.count} draws "
              f"(seed {draws.seed}):")
        for name, v in verdicts.items():
            state = "not judged (an earlier fact fails)" if v["pass"] is None else ("holds" if v["pass"] else "FAILS")
            print(f"  {name:<8} {state:<10} {v['text']}")
        print("admissible" if rec["admissible"] else f"not admissible: {rec['fails']} fails")
        for name, h in out.get("headline", {}).items():
            print(f"  against phase-plane, {name}: κ_t {h['kappa_t']['median']:.3f} "
                  f"[{h['kappa_t']['interval'][0]:.3f}-{h['kappa_t']['interval'][1]:.3f}], κ_P {h['kappa_P']['median']:.3f} "
                  f"[{h['kappa_P']['interval'][0]:.3f}-{h['kappa_P']['interval'][1]:.3f}] (median [p5-p95] over the draws)")
    return ExitCode.OK if rec["admissible"] else ExitCode.INFEASIBLE


def run_pair_track(args: argparse.Namespace, options: dict[str, Any], device_of, provenance) -> int:
    """``track --device pair``: plan the pair move, verify it, track it on the simulated pair with the
    single rig's unknowns (docs/testbed.md §8) and print the metrics (per side where they are);
    ``device_of(args)`` gives the pair and its limits, ``provenance(limits)`` the device file,
    limits and method keys of the record."""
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
    tr = pair_transition_from_args(args, device_of)
    traj = registry.plan(tr, args.method, **options)
    report = verify_pair(traj, tr)
    _, _, _, rig = _loop(args, TSAParams())
    res = track_pair(traj, hold=DEFAULT_HOLD if args.hold is None else args.hold, **pair_rig(rig, tr.params))
    m = res.metrics
    rec = {**pair_plan_record(traj, report), **provenance(tr.limits)}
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
    print_provenance(rec)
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


def add_track_plan_arguments(p: argparse.ArgumentParser) -> None:
    """``track --plan PLAN.csv --true-params HIDDEN.toml --log LOG.csv``: a planned CSV on the rig
    built from hidden parameters, logged as the rig's sensors measure (docs/identification.md §5)."""
    p.add_argument("--plan", metavar="PLAN.csv", help="track this plan CSV (excite's or plan --export's) instead "
                   "of planning --from/--to; needs --true-params and --log")
    p.add_argument("--true-params", dest="true_params", metavar="HIDDEN.toml",
                   help="with --plan: the device the simulated rig is built from (the controller keeps --params)")
    p.add_argument("--log", metavar="LOG.csv", help="with --plan: write what the rig's sensors measured (log format)")
    p.add_argument("--feedback", choices=("full", "motor"), default="full",
                   help="with --plan: E17 as the rig runs it, or its motor gains only (identification runs "
                        "of a device far from the model)")
    p.add_argument("--no-load-cell", dest="no_load_cell", action="store_true",
                   help="with --plan: the log has no tension_N column")


def run_track_plan(args: argparse.Namespace) -> int:
    """Track a plan CSV on the rig built from ``--true-params``; write the sensors' log."""
    from tsa_topp import InvalidParameterError, Limits, TSAParams, load_toml

    from ..identify.experiments import read_plan
    from ..identify.logs import SLACK_TENSION, write_log
    from ..identify.simulated import LogSensors, rig_log, track_plan

    missing = [f for f, v in (("--plan", args.plan), ("--true-params", args.true_params), ("--log", args.log)) if v is None]
    if missing:
        raise InvalidParameterError(f"track --plan needs --plan, --true-params and --log together; missing {', '.join(missing)}")
    given = [f for f, v in (("--from", args.start_mm), ("--to", args.goal_mm)) if v is not None]
    if given or args.device != "single":
        raise InvalidParameterError(f"--plan tracks the plan file on the single rig: drop {', '.join(given) or '--device pair'}")
    if args.seed < 0:
        raise InvalidParameterError(f"--seed = {args.seed} must be >= 0")
    params, limits = (load_toml(args.params) if args.params else (TSAParams(), None))
    true, _ = load_toml(args.true_params)
    moves, rests = read_plan(args.plan, params, limits or Limits())
    _, _, _, rig = _loop(args, params)
    results = track_plan(moves, rests, true, controller_params=params, feedback=args.feedback, seed=args.seed, rig=rig)
    log = rig_log(results, LogSensors(load_cell=not args.no_load_cell), seed=args.seed, source=args.log)
    rows = write_log(args.log, log)
    tension = [float(r.tension_min.min()) for r in results]
    rec = {"plan": args.plan, "log": args.log, "rows": rows, "duration_s": log.duration, "moves": len(moves),
           "feedback": args.feedback, "seed": args.seed, "tension_min_N": min(tension),
           "slack_time_s": float(sum(r.slack_time.sum() for r in results)),
           "saturated_samples": int(sum((abs(r.torque) >= rig.plant().max_torque * (1 - 1e-9)).sum() for r in results)),
           "load_cell": not args.no_load_cell}
    if args.json:
        print(json.dumps(rec, indent=2))
    else:
        print(f"tracked {len(moves)} moves of {args.plan} on the rig of {args.true_params} ({args.feedback} feedback, "
              f"seed {args.seed}): {log.duration:.2f} s")
        print(f"  min tension {rec['tension_min_N']:.2f} N, slack {rec['slack_time_s'] * 1e3:.1f} ms, "
              f"{rec['saturated_samples']} samples at the driver's saturation")
        print(f"  wrote {rows} samples of t_s, theta_rad, X_m, torque_Nm{'' if args.no_load_cell else ', tension_N'} "
              f"to {args.log}")
    if rec["tension_min_N"] <= SLACK_TENSION:
        print(f"tsa-topp: error: the string went slack on the rig (min tension {rec['tension_min_N']:.3g} N): "
              "identify refuses this log", file=__import__("sys").stderr)
        return ExitCode.INFEASIBLE
    return ExitCode.OK
