"""The ``tsa-topp`` command line.

Units at this edge only, converted once on the way in: positions in mm, torque in mN·m, speed in
rad/s, tension in N. Every error of the project's hierarchy becomes one line on stderr and exit
code 2.
"""
from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from typing import Any, Sequence

from tsa_topp import Limits, TSAParams, TSAToppError, Transition, load_toml, verify

from . import registry

__all__ = ["main", "build_parser"]

MM = 1e-3      # m per mm
MNM = 1e-3     # N·m per mN·m


def _add_problem_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--from", dest="start_mm", type=float, required=True, metavar="MM",
                   help="start contraction X_i [mm]")
    p.add_argument("--to", dest="goal_mm", type=float, required=True, metavar="MM",
                   help="goal contraction X_f [mm]")
    p.add_argument("--params", metavar="FILE.toml", help="TSA parameters (and optional limits) file")
    p.add_argument("--torque", type=float, metavar="MNM", help="motor torque bound [mN·m] (default 35)")
    p.add_argument("--speed", type=float, metavar="RAD_S", help="motor speed bound [rad/s] (default 1000)")
    p.add_argument("--tension-min", type=float, metavar="N", help="minimum string tension [N] (default 5)")
    p.add_argument("--method", default="phase-plane", choices=registry.planner_names(),
                   help="planner (default phase-plane)")
    p.add_argument("--gridpoints", type=int, metavar="K", help="path grid size (phase-plane, toppra)")
    p.add_argument("--intervals", type=int, metavar="N", help="shooting intervals (ocp, ocp-jerk)")
    p.add_argument("--smoothing", type=float, metavar="W",
                   help="payload-space smoothing weight w_x (ocp, ocp-jerk); 0 is pure time-optimal")
    p.add_argument("--jerk", type=float, metavar="M_S3", help="payload jerk limit [m/s³] (ruckig)")
    p.add_argument("--solver", metavar="NAME", help="solver backend of the planner (toppra, ocp)")
    p.add_argument("--max-iter", dest="max_iter", type=int, metavar="N",
                   help="solver iterations allowed per NLP solve (ocp, ocp-jerk; default 500)")
    p.add_argument("--parametrizer", metavar="NAME", help="toppra parametrizer")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error form: one line on stderr, exit code 2 (its default
    prints the whole usage block first). Subcommand parsers inherit it."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="tsa-topp", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan", help="plan one rest-to-rest transition and verify it")
    _add_problem_args(p)
    p.add_argument("--export", metavar="FILE.csv", help="write the 1 kHz samples with unit headers")
    from . import report  # its options live with it; matplotlib is imported only when it runs

    report.add_arguments(sub.add_parser("report", help="run the benchmark of spec §4, write the report"))
    from . import track_cli  # the simulated testbed; control/scipy are imported only when it runs

    track_cli.add_track_arguments(sub.add_parser("track", help="plan, then track it in closed loop on the "
                                                 "simulated testbed (1 kHz E17)"), _add_problem_args)
    track_cli.add_stability_arguments(sub.add_parser("stability", help="linearized stability of the "
                                                     "tracking loop over the stroke"))
    return parser


def transition_from_args(args: argparse.Namespace) -> Transition:
    """Build the Transition from CLI arguments (mm, mN·m → SI here, once)."""
    params, limits = TSAParams(), None
    if args.params:
        params, limits = load_toml(args.params)
    limits = limits or Limits()
    overrides = {}
    if args.torque is not None:
        overrides["max_torque"] = args.torque * MNM
    if args.speed is not None:
        overrides["max_speed"] = args.speed
    if args.tension_min is not None:
        overrides["min_tension"] = args.tension_min
    if overrides:
        limits = dataclasses.replace(limits, **overrides)
    return Transition(args.start_mm * MM, args.goal_mm * MM, params, limits)


def method_options(args: argparse.Namespace) -> dict[str, Any]:
    """The planner options given on the command line (only those set)."""
    names = ("gridpoints", "intervals", "smoothing", "jerk", "solver", "parametrizer", "max_iter")
    opts = {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
    if "jerk" in opts:
        opts["max_jerk"] = opts.pop("jerk")
    if "smoothing" in opts:
        opts["smoothing_weight"] = opts.pop("smoothing")
    return opts


def plan_record(traj, report) -> dict[str, Any]:
    """The JSON object of ``plan``: stable keys first, then the planner's own report."""
    tr = traj.transition
    rec: dict[str, Any] = {
        "method": traj.info.get("method"),
        "from_mm": tr.start / MM,
        "to_mm": tr.goal / MM,
        "duration_s": traj.duration,
        "plan_time_s": traj.info.get("plan_time_s"),
        "feasible": report.feasible,
        "margins": report.margins,
        "jerk_peak_m_s3": report.jerk_peak,
        "accel_jump_max_m_s2": report.accel_jump_max,
    }
    for k, v in traj.info.items():
        if k not in rec and (v is None or isinstance(v, (int, float, str, bool))):
            rec[k] = v
    return rec


def _cmd_plan(args: argparse.Namespace) -> int:
    tr = transition_from_args(args)
    traj = registry.plan(tr, args.method, **method_options(args))
    report = verify(traj)
    rec = plan_record(traj, report)
    if args.export:
        try:
            rec["export_rows"] = traj.to_csv(args.export)
        except OSError as exc:
            raise TSAToppError(f"cannot write {args.export}: {exc.strerror}") from None
        rec["export"] = args.export
    if args.json:
        print(json.dumps(rec, indent=2))
    else:
        print(f"{rec['method']}: {rec['from_mm']:g} mm -> {rec['to_mm']:g} mm")
        print(f"  t_f        = {traj.duration * 1e3:.3f} ms   (planned in {rec['plan_time_s'] * 1e3:.1f} ms)")
        print(f"  feasible   = {report.feasible}")
        m = report.margins
        print(f"  max |tau|  = {m['torque']:.4f} of limit   max |theta_dot| = {m['speed']:.4f} of limit")
        print(f"  min T      = {m['tension']:.4f} of T_min")
        for p in report.problems:
            print(f"  problem: {p}")
        if args.export:
            print(f"  wrote {rec['export_rows']} samples at 1 kHz to {args.export}")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from . import report

    return report.run_cli(args)


def _cmd_track(args: argparse.Namespace) -> int:
    from . import track_cli

    return track_cli.run_track(args, transition_from_args, method_options, plan_record)


def _cmd_stability(args: argparse.Namespace) -> int:
    from . import track_cli

    return track_cli.run_stability(args)


_COMMANDS = {"plan": _cmd_plan, "report": _cmd_report, "track": _cmd_track, "stability": _cmd_stability}


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except TSAToppError as exc:
        print(f"tsa-topp: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
