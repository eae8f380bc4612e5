"""The ``tsa-topp`` command line.

Units at this edge only, converted once on the way in: positions in mm, torque in mN·m, speed in
rad/s, tension in N. Every error of the project's hierarchy becomes one line on stderr and its exit
code (:mod:`.exit_codes`: 2 bad input, 3 infeasible or refused); a plan that fails verify for the
move requested exits 3; a reader that closes stdout ends the command quietly.
"""
from __future__ import annotations

import argparse
import math
import os
import re
import sys
from typing import Any, Sequence

from tsa_topp import InvalidParameterError, Limits, TSAParams, TSAToppError, Transition, load_toml, verify
from tsa_topp.errors import require_extra

from ..testbed import MODULES as TESTBED_MODULES
from tsa_topp.ocp.problem import MAX_TIME_BUDGET

from .. import registry
from . import pair as pair_cli
from . import spring_return as spring_cli
from .exit_codes import ExitCode, exit_code_of, table
from .output import add_info, limits_record, plan_keys, print_summary, run_plan
from . import words
from .words import limit_flag
from . import testbed  # options only; the testbed itself is imported when a command runs
from .calibrate import add_calibrate_arguments, run_calibrate
from .export_c import add_export_arguments, run_export
from .identify import add_excite_arguments, add_identify_arguments, run_excite, run_identify
from .params import add_params_arguments, run_params
from .report import add_report_arguments, run_report

__all__ = ["main", "build_parser"]

MM = 1e-3      # m per mm
MNM = 1e-3     # N·m per mN·m


def _add_limit_args(p: argparse.ArgumentParser) -> None:
    """The limit flags (in their edge units; :func:`device_from_args` converts them)."""
    p.add_argument("--torque", type=float, metavar="MNM", help="motor torque bound [mN·m] (default 35)")
    p.add_argument("--speed", type=float, metavar="RAD_S", help="motor speed bound [rad/s] (default 1000)")
    p.add_argument("--tension-min", type=float, metavar="N", help="minimum string tension [N] (default 5)")


def _add_problem_args(p: argparse.ArgumentParser, required: bool = True, device: str = "single") -> None:
    # ``plan`` takes either device: there --from/--to are checked by the command (see _cmd_plan)
    p.add_argument("--from", dest="start_mm", type=float, required=required, metavar="MM",
                   help="start contraction X_i [mm]")
    p.add_argument("--to", dest="goal_mm", type=float, required=required, metavar="MM",
                   help="goal contraction X_f [mm]")
    p.add_argument("--params", metavar="FILE.toml", help="TSA parameters (and optional limits) file "
                   "(--device pair: a pair file, [pair] and [tsa] or [tsa_1]/[tsa_2]; --device spring-return: "
                   "[tsa] and [joint]); tsa-topp params --template writes a commented one")
    _add_limit_args(p)
    # the choices of the --device given (main reads it first): a method of another device is refused by argparse
    p.add_argument("--method", default="phase-plane", choices=registry.planner_names(device),
                   help="planner (default phase-plane); " + "; ".join(
                       f"--device {d}: {', '.join(registry.planner_names(d))}" for d in registry.DEVICES))
    p.add_argument("--gridpoints", type=int, metavar="K", help="path grid size (phase-plane, toppra)")
    p.add_argument("--intervals", type=int, metavar="N", help="shooting intervals (ocp, ocp-jerk)")
    p.add_argument("--time-budget", dest="time_budget", type=_percent, metavar="PCT",
                   help="smoothness as time: the smoothest plan with t_f <= (1 + PCT/100) t_f*, in %% of "
                        "t_f* (ocp, ocp-jerk; e.g. 5 or 5%%; default 5 for ocp-jerk)")
    p.add_argument("--smoothing", type=float, metavar="W",
                   help="instead of a budget, the smoothing weight w_x of t_f + w_x * smoothing (ocp: s^5/m^2, "
                        "ocp-jerk: s^6/m^2); 0 is pure time-optimal")
    p.add_argument("--jerk", type=float, metavar="M_S3", help="payload jerk limit [m/s³] (ruckig)")
    p.add_argument("--solver", metavar="NAME", help="solver backend of the planner (toppra, ocp)")
    p.add_argument("--max-iter", dest="max_iter", type=int, metavar="N",
                   help="solver iterations allowed per NLP solve (ocp, ocp-jerk; default 500)")
    p.add_argument("--parametrizer", metavar="NAME", help="toppra parametrizer")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error form: one line on stderr, exit code 2 (its default
    prints the whole usage block first), with "did you mean" for a mistyped flag or choice and,
    for a method of another device, the device it plans. Subcommand parsers inherit it."""

    def add_argument(self, *names, **kwargs):
        _FLAGS.update(dict.fromkeys(n for n in names if isinstance(n, str) and n.startswith("--")))
        return super().add_argument(*names, **kwargs)

    def error(self, message: str):  # type: ignore[override]
        message = words.with_suggestions(message, _FLAGS)
        m = re.match(r"argument --method: invalid choice: '([^']*)'", message)
        if m:
            others = [d for d in registry.DEVICES if m.group(1) in registry.planner_names(d)]
            if others:
                message += f"; {m.group(1)} plans --device {', '.join(others)}"
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


#: every flag any parser of the command line declares (an unknown flag is reported by the top parser)
_FLAGS: dict[str, None] = {}


def _device_of(argv: Sequence[str]) -> str:
    """The ``--device`` of ``argv`` (default single; an unknown one is argparse's to refuse)."""
    for i, a in enumerate(argv):
        if a.startswith("--device="):
            value = a.partition("=")[2]
        elif a == "--device" and i + 1 < len(argv):
            value = argv[i + 1]
        else:
            continue
        if value in registry.DEVICES:
            return value
    return "single"


def build_parser(device: str = "single") -> argparse.ArgumentParser:
    """The parser; ``device`` sets the ``--method`` choices of ``plan`` and ``track``."""
    parser = _Parser(prog="tsa-topp", description=__doc__.splitlines()[0], epilog=table(),
                     formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("plan", help="plan one rest-to-rest transition and verify it")
    p.add_argument("--device", choices=("single", "pair", spring_cli.DEVICE), default="single",
                   help="single: one TSA lifting a payload (--from/--to in mm); pair: the antagonistic pair "
                        "(--from-deg/--to-deg); spring-return: a TSA on a joint against a return spring "
                        "([--from-deg/--to-deg], default its reference move 0 -> 90 deg)")
    _add_problem_args(p, required=False, device=device)
    pair_cli.add_pair_arguments(p)
    p.add_argument("--export", metavar="FILE.csv", help="write the 1 kHz samples with unit headers, and their "
                   "provenance (version, device, limits, method) beside it as FILE.csv.json")
    p.set_defaults(parser=p)
    add_report_arguments(sub.add_parser("report", help="run the benchmark (docs/testbed.md), write the report"))

    p = sub.add_parser("track", help="plan, then track it in closed loop on the simulated testbed (1 kHz E17)")
    p.add_argument("--device", choices=("single", "pair"), default="single",
                   help="single: the single rig (--from/--to in mm); pair: the antagonistic pair (--from-deg/--to-deg)")
    testbed.add_track_arguments(p, lambda q: _add_problem_args(q, required=False,
                                                               device="pair" if device == "pair" else "single"))
    pair_cli.add_pair_arguments(p)
    testbed.add_track_plan_arguments(p)
    p.set_defaults(parser=p)
    testbed.add_stability_arguments(sub.add_parser("stability", help="linearized stability of the "
                                                     "tracking loop over the stroke"))
    testbed.add_facts_arguments(sub.add_parser("facts", help="judge one configuration of the rig on the rig facts "
                                               "F1-F4 over its draws; exit 0 exactly when it is admissible"))
    add_calibrate_arguments(sub.add_parser("calibrate", help="judge the rig's unknowns on the rig facts "
                                             "F1-F4, write the admissible set and the default (tens of minutes)"))
    add_excite_arguments(sub.add_parser("excite", help="plan the identification experiments for your rig (verified, "
                                        "one 1 kHz CSV)"), _add_limit_args)
    add_identify_arguments(sub.add_parser("identify", help="fit the model to your rig's logs: a parameter file with "
                                          "intervals, and the planning margin they mean"))
    add_params_arguments(sub.add_parser("params", help="write a commented example parameter file (--template): every "
                                        "key with its unit, reference value and plausible range"))
    p = sub.add_parser("export-c", help="write the online planner of a device as C99 (tables, no malloc, math.h "
                                        "only) for the rig's microcontroller")
    add_export_arguments(p, _percent, _add_limit_args)
    return parser


#: flags whose value is a limit: (Limits field, unit at this edge, SI per unit)
_LIMIT_FLAGS = {"torque": ("max_torque", "mN·m", MNM), "speed": ("max_speed", "rad/s", 1.0),
                "tension_min": ("min_tension", "N", 1.0)}
#: library names of options whose unit is the same at the edge: an error about one names the flag
FLAG_NAMES = {"AtlasSpec.positions": "--atlas-positions", "AtlasSpec.strokes": "--atlas-strokes",
              "AtlasSpec.intervals": "--intervals", "Transition.start": "--from", "Transition.goal": "--to",
              "Transition stroke |goal - start|": "stroke |--to - --from|", "max_jerk": "--jerk",
              "smoothing_weight": "--smoothing", "gridpoints": "--gridpoints", "intervals": "--intervals",
              "max_iter": "--max-iter", "hold": "--hold", "PlantConfig.damping_ratio": "--damping",
              "cutoff_hz": "--velocity-cutoff", "samples": "--velocity-samples",
              "KalmanEstimator.disturbance_noise": "--kalman-noise",
              "PlantConfig.stiffness_scale": "--stiffness-scale", "PlantConfig.coulomb_scale": "--coulomb-scale",
              "PlantConfig.stiction_ratio": "--stiction-ratio", "realizations": "--realizations", "seed": "--seed",
              "scheduler": "--scheduler", "resume": "--resume", "limit": "--limit", "offset": "--offset"}


def _percent(text: str) -> float:
    """``--time-budget``: a percentage ("5" or "5%") as the fraction the library takes, converted once."""
    try:
        return float(text.strip().removesuffix("%")) / 100.0
    except ValueError:
        raise argparse.ArgumentTypeError(f"invalid percentage: {text!r}") from None


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def transition_from_args(args: argparse.Namespace) -> Transition:
    """Build the Transition from CLI arguments (mm, mN·m → SI here, once).

    A bad flag value is refused in the flag's own unit (``--torque = -3 mN·m must be > 0``), before
    it is converted; the library's messages stay SI."""
    for name in ("start_mm", "goal_mm"):
        value = getattr(args, name)
        if not math.isfinite(value):
            raise InvalidParameterError(f"{'--from' if name == 'start_mm' else '--to'} = {value:g} mm must be a finite number")
    params, limits = device_from_args(args)
    return words.transition(args.start_mm, args.goal_mm, params, limits, _limit_flags_given(args))


def _limit_flags_given(args: argparse.Namespace) -> set[str]:
    return {n for n in _LIMIT_FLAGS if getattr(args, n, None) is not None}


def provenance(args: argparse.Namespace, limits) -> dict[str, Any]:
    """What a plan was made of, for its summary, JSON and CSV sidecar: the device (the ``--params``
    file or "default"), the limits used and where they came from, the method and its options."""
    flags = [_flag(n) for n in ("torque", "speed", "tension_min", "tension_max") if getattr(args, n, None) is not None]
    parts = ([f"{args.params} [limits]"] if args.params and _has_limits_table(args.params) else []) + flags
    return {"device": getattr(args, "device", "single"), "params_file": args.params or "default",
            "limits": limits_record(limits), "limits_from": ", ".join(parts) or "default",
            "method_options": {words.OPTION_FLAGS.get(k, k): v for k, v in method_options(args).items()}}


def _has_limits_table(path: str) -> bool:
    from tsa_topp.params import read_toml

    return any(t.startswith("limits") for t in read_toml(path, "parameter file"))


def device_from_args(args: argparse.Namespace, load=load_toml, default=TSAParams, default_limits=Limits
                     ) -> tuple[Any, Any]:
    """The device of ``--params`` read by ``load`` (default the reference rig, ``default()``; its
    limits, or ``default_limits()``) with the limit flags applied (mN·m → N·m here, once; on every
    side of a pair); a bad flag value is refused in the flag's own unit."""
    params, limits = default(), None
    if args.params:
        params, limits = load(args.params)
    limits = limits or default_limits()
    overrides = {}
    for name, (field, unit, si) in _LIMIT_FLAGS.items():
        value = getattr(args, name)
        if value is not None:
            overrides[field] = limit_flag(_flag(name), value, field, unit, si)
    if overrides:
        limits = limits.replaced(**overrides)
    return params, limits


def flag_message(message: str) -> str:
    """An input error's message with library option names replaced by the flags that set them
    (only names whose unit is the same at the edge and in the library, see :data:`FLAG_NAMES`)."""
    for name, flag in FLAG_NAMES.items():
        message = re.sub(rf"(?<![\w.\-]){re.escape(name)} = ", f"{flag} = ", message)
    return message


def method_options(args: argparse.Namespace) -> dict[str, Any]:
    """The planner options given on the command line (only those set), in library units."""
    names = ("gridpoints", "intervals", "smoothing", "time_budget", "jerk", "solver", "parametrizer", "max_iter")
    opts = {n: getattr(args, n) for n in names if getattr(args, n, None) is not None}
    if "jerk" in opts:
        opts["max_jerk"] = opts.pop("jerk")
    if "smoothing" in opts:
        opts["smoothing_weight"] = opts.pop("smoothing")
    if "time_budget" in opts:
        if "smoothing_weight" in opts:
            raise InvalidParameterError("give either --time-budget or --smoothing, not both")
        check_budget_flag(opts["time_budget"])
    device = getattr(args, "device", "single")
    spec = registry.get_planner(args.method, device)
    words.check_options(args.method, device, spec.options, opts)
    return opts


def check_budget_flag(budget: float | None) -> float | None:
    """``--time-budget`` (a fraction here, given in %) refused in its own unit when out of range."""
    if budget is not None:
        pct = 100.0 * budget
        if not (math.isfinite(pct) and 0.0 < pct <= 100.0 * MAX_TIME_BUDGET):
            raise InvalidParameterError(f"--time-budget = {pct:g} % must be in (0, {100 * MAX_TIME_BUDGET:g}] %")
    return budget


def plan_record(traj, report) -> dict[str, Any]:
    """The JSON object of ``plan``: stable keys first, then the planner's own report."""
    tr = traj.transition
    return add_info(plan_keys(traj, report, {"from_mm": tr.start / MM, "to_mm": tr.goal / MM}), traj.info.to_json())


def _device_flags(args: argparse.Namespace) -> bool:
    """True for ``--device pair``; refuses (one line, exit 2) the other device's position flags."""
    single, pair = ("start_mm", "goal_mm"), ("start_deg", "goal_deg", "tension_max")
    if args.device == "pair":
        given = [n for n in single if getattr(args, n) is not None]
        if given:
            args.parser.error("--from/--to are the single device's contractions [mm]; --device pair takes "
                              "--from-deg/--to-deg")
        return True
    if any(getattr(args, n) is not None for n in pair):
        args.parser.error("--from-deg/--to-deg/--tension-max apply to --device pair only")
    missing = [f for n, f in zip(single, ("--from", "--to")) if getattr(args, n) is None]
    if missing:
        args.parser.error(f"the following arguments are required: {', '.join(missing)}")
    return False


def _cmd_plan(args: argparse.Namespace) -> int:
    if args.device == spring_cli.DEVICE:
        if args.start_mm is not None or args.goal_mm is not None or args.tension_max is not None:
            args.parser.error("--from/--to/--tension-max do not apply to --device spring-return; it takes "
                              "--from-deg/--to-deg")
        return spring_cli.run_spring_return_plan(args, method_options(args),
                                                 lambda a: device_from_args(a, *spring_cli.LOADER),
                                                 lambda traj, report: {**plan_record(traj, report),
                                                                       **provenance(args, traj.transition.limits)})
    if _device_flags(args):
        return pair_cli.run_pair_plan(args, method_options(args), lambda a: device_from_args(a, *pair_cli.LOADER),
                                      lambda limits: provenance(args, limits))
    tr = transition_from_args(args)

    def summary(traj, report, rec):
        header = f"{rec['method']}: {rec['from_mm']:g} mm -> {rec['to_mm']:g} mm"
        print_summary(header, traj, report, rec, args.export)

    return run_plan(args, tr, method_options(args), verify,
                    lambda traj, report: {**plan_record(traj, report), **provenance(args, tr.limits)}, tr.params,
                    summary)


def _cmd_report(args: argparse.Namespace) -> int:
    return run_report(args)


def _cmd_track(args: argparse.Namespace) -> int:
    require_extra(TESTBED_MODULES, "testbed", "tsa-topp track")
    if args.plan is not None or args.true_params is not None or args.log is not None:
        return testbed.run_track_plan(args)
    if _device_flags(args):
        return testbed.run_pair_track(args, method_options(args), lambda a: device_from_args(a, *pair_cli.LOADER),
                                      lambda limits: provenance(args, limits))
    return testbed.run_track(args, transition_from_args, method_options,
                             lambda traj, report: {**plan_record(traj, report),
                                                   **provenance(args, traj.transition.limits)})


def _cmd_facts(args: argparse.Namespace) -> int:
    require_extra(TESTBED_MODULES, "testbed", "tsa-topp facts")
    return testbed.run_facts(args)


def _cmd_stability(args: argparse.Namespace) -> int:
    require_extra(TESTBED_MODULES, "testbed", "tsa-topp stability")
    return testbed.run_stability(args)


_COMMANDS = {"plan": _cmd_plan, "report": _cmd_report, "track": _cmd_track, "stability": _cmd_stability, "facts": _cmd_facts,
             "calibrate": run_calibrate, "identify": run_identify, "params": run_params,
             "excite": lambda args: run_excite(args, device_from_args), "export-c": lambda args: run_export(args, device_from_args, check_budget_flag)}


def _stdout_to_devnull() -> None:
    """Point stdout at /dev/null, so that the interpreter's flush at exit cannot fail again (the
    Python documentation's note on SIGPIPE)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # a stdout without a file descriptor (embedded, tests)
        pass


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; returns its :class:`~.exit_codes.ExitCode` (the table in ``--help``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser(_device_of(argv)).parse_args(argv)
    try:
        code = _COMMANDS[args.command](args)
        sys.stdout.flush()  # a closed or full stdout fails here, inside the guard, not at exit
        return code
    except BrokenPipeError:
        _stdout_to_devnull()
        return ExitCode.CLOSED_PIPE
    except TSAToppError as exc:
        text = flag_message(str(exc)) if isinstance(exc, InvalidParameterError) else str(exc)
        print(f"tsa-topp: error: {text}", file=sys.stderr)
        return exit_code_of(exc)
    except OSError as exc:
        if exc.filename is not None:  # a file the library should have named in a typed error: a bug
            raise
        # every file the commands write is the library's (typed errors); one without a name is stdout
        _stdout_to_devnull()
        print(f"tsa-topp: error: cannot write the output: {exc.strerror or exc}", file=sys.stderr)
        return ExitCode.BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
