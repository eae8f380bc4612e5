"""``tsa-topp excite`` and ``tsa-topp identify``: from a rig's logs to a parameter file
(docs/identification.md).

Units at this edge: every log and plan file is SI (its column names say the unit); ``--known``
and ``--bound`` take SI values of the :class:`~tsa_topp.TSAParams` fields; the text output shows
mm, mN·m and percent.
"""
from __future__ import annotations

import argparse
import json
import math
import re
from pathlib import Path

from tsa_topp import InvalidParameterError, Limits, TSAParams, TSAToppError, load_toml, save_toml

from .exit_codes import ExitCode

__all__ = ["add_excite_arguments", "run_excite", "add_identify_arguments", "run_identify", "parse_assignments"]


def add_excite_arguments(p: argparse.ArgumentParser, add_limit_args) -> None:
    p.add_argument("--out", required=True, metavar="PLAN.csv", help="where to write the plan (1 kHz, the project's CSV)")
    p.add_argument("--params", metavar="FILE.toml", help="your guess of the device (default: the reference rig)")
    p.add_argument("--duration", type=float, default=60.0, metavar="S", help="length of the plan [s] (default 60)")
    p.add_argument("--seed", type=int, default=0, metavar="N", help="seed of the fast moves' levels (default 0)")
    p.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    add_limit_args(p)


def run_excite(args: argparse.Namespace, device_from_args) -> int:
    from ..identify.experiments import ExcitationSpec, excitation

    if not (math.isfinite(args.duration) and args.duration > 0):
        raise InvalidParameterError(f"--duration = {args.duration:g} s must be finite and > 0")
    params, limits = device_from_args(args)
    sweep = min(8.0, max(1.0, args.duration / 8.0))
    if args.duration < 2.0 * sweep + 1.0:
        raise InvalidParameterError(f"--duration = {args.duration:g} s is too short: at least {2 * sweep + 1:g} s "
                                    "(two sweeps and a second of fast moves)")
    if args.seed < 0:
        raise InvalidParameterError(f"--seed = {args.seed} must be >= 0")
    ex = excitation(params, limits, ExcitationSpec(duration=args.duration, seed=args.seed, sweep_s=sweep))
    rows = ex.to_csv(args.out)
    worst = ex.worst()
    rec = {"out": args.out, "rows": rows, "duration_s": ex.duration, "moves": len(ex.moves),
           "sweeps": ex.kinds.count("sweep"), "fast_moves": ex.kinds.count("fast"), "verified": ex.feasible,
           "worst": worst, "range_m": [ex.spec.low * params.length, ex.spec.high * params.length]}
    if args.json:
        print(json.dumps(rec, indent=2))
    else:
        print(f"excitation: {rec['sweeps']} quasi-static sweeps and {rec['fast_moves']} fast moves over "
              f"{rec['range_m'][0] * 1e3:.3g}-{rec['range_m'][1] * 1e3:.3g} mm, {ex.duration:.1f} s")
        print(f"  every move verified: {ex.feasible} (worst |tau| {worst['torque']:.3f}, |theta_dot| {worst['speed']:.3f} "
              f"of the bounds each was planned under; min T {worst['tension']:.3f} of its floor)")
        print(f"  wrote {rows} samples at 1 kHz to {args.out}")
        print("  run it on the rig, log t_s, theta_rad, X_m, torque_Nm (and tension_N), then: tsa-topp identify LOG.csv")
    return ExitCode.OK if ex.feasible else ExitCode.INFEASIBLE


def add_identify_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("logs", nargs="+", metavar="LOG.csv", help="rig logs to fit (docs/identification.md §2)")
    p.add_argument("--out", required=True, metavar="PARAMS.toml", help="where to write the identified parameters")
    p.add_argument("--params", metavar="FILE.toml", help="initial guess (and the rig's [limits]); default the reference rig")
    p.add_argument("--known", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter you know, fixed in the fit (SI, TSAParams field names: mass=2.05)")
    p.add_argument("--bound", action="append", default=[], metavar="NAME=LO:HI", help="bounds of a parameter (SI)")
    p.add_argument("--validate", action="append", default=[], metavar="LOG.csv",
                   help="a log not used in the fit: the fit quality per channel on it")
    p.add_argument("--column", action="append", default=[], metavar="CANON=NAME[*FACTOR]",
                   help="your log's column for a canonical one (theta_rad=enc*0.0015339808)")
    p.add_argument("--torque-constant", type=float, metavar="NM_PER_A",
                   help="torque constant k_t: the torque is current_A x k_t")
    p.add_argument("--window", type=float, default=None, metavar="S", help="derivative filter window [s] (default 0.05)")
    p.add_argument("--reaction", choices=("potential", "E7"), default="potential",
                   help="the string's reaction in the torque relation (docs/identification.md §3)")
    p.add_argument("--report", metavar="DIR", help="write identification.json and the fit and residual figures here")
    p.add_argument("--samples", type=int, default=32, metavar="N",
                   help="devices drawn from the estimate for the planning margin (default 32)")
    p.add_argument("--no-backoff", action="store_true",
                   help="write the rig's limits unchanged (default: backed off by the planning margin)")
    p.add_argument("--json", action="store_true", help="print the result as JSON instead of a table")


def parse_assignments(items: list[str], flag: str, pair: bool = False) -> dict:
    """``NAME=VALUE`` (or ``NAME=LO:HI`` with ``pair``) strings as a dict of floats."""
    out: dict = {}
    for item in items:
        m = re.fullmatch(r"\s*([A-Za-z_]+)\s*=\s*(\S+)\s*", item)
        if not m:
            raise InvalidParameterError(f"{flag} {item!r}: expected NAME={'LO:HI' if pair else 'VALUE'}")
        name, text = m.groups()
        try:
            value = tuple(float(v) for v in text.split(":")) if pair else float(text)
        except ValueError:
            raise InvalidParameterError(f"{flag} {item!r}: {text!r} is not {'LO:HI' if pair else 'a number'}") from None
        if pair and len(value) != 2:
            raise InvalidParameterError(f"{flag} {item!r}: expected two numbers LO:HI")
        out[name] = value
    return out


def _flagged(exc: InvalidParameterError, flag: str) -> InvalidParameterError:
    return InvalidParameterError(f"{flag}: {exc}")


def run_identify(args: argparse.Namespace) -> int:
    from ..identify.fit import FIT_FIELDS, NUISANCE, FitOptions, channel_fit, fit_series, identify
    from ..identify.logs import ColumnMap, read_log
    from ..identify.planning import planning_margin

    guess, limits = (load_toml(args.params) if args.params else (TSAParams(), None))
    limits = limits or Limits()
    known = parse_assignments(args.known, "--known")
    bounds = parse_assignments(args.bound, "--bound", pair=True)
    for flag, names in (("--known", known), ("--bound", bounds)):
        for name in names:
            if name not in FIT_FIELDS + NUISANCE:
                raise InvalidParameterError(f"{flag} {name}: not a fitted parameter; valid: "
                                            f"{', '.join(FIT_FIELDS + NUISANCE)}")
    if args.samples < 1:
        raise InvalidParameterError(f"--samples = {args.samples} must be >= 1")
    if args.window is not None and not (math.isfinite(args.window) and args.window > 0):
        raise InvalidParameterError(f"--window = {args.window:g} s must be finite and > 0")
    columns = ColumnMap.parse(args.column, args.torque_constant)
    logs = [read_log(path, columns) for path in args.logs]
    held_out = [read_log(path, columns) for path in args.validate]
    try:
        opt = FitOptions(known=known, bounds=bounds, reaction=args.reaction,
                         **({"window_s": args.window} if args.window is not None else {}))
    except InvalidParameterError as exc:
        raise _flagged(exc, "--known/--bound") from None
    res = identify(logs, guess, opt)
    validation = channel_fit(res, held_out) if held_out else []
    try:
        margin = planning_margin(res, limits, samples=args.samples)
    except TSAToppError as exc:
        margin = None
        margin_error = str(exc)
    out_limits = limits if (args.no_backoff or margin is None) else margin.limits
    try:
        save_toml(args.out, res.params, out_limits)
    except OSError as exc:
        raise TSAToppError(f"cannot write {args.out}: {exc.strerror}") from None
    rec = json.loads(res.to_json())
    rec["validation"] = [c.as_dict() for c in validation]
    rec["planning"] = margin.as_dict() if margin is not None else {"error": margin_error}
    rec["out"] = args.out
    if args.report:
        from tsa_topp.errors import require_extra

        Path(args.report).mkdir(parents=True, exist_ok=True)
        (Path(args.report) / "identification.json").write_text(json.dumps(rec, indent=2))
        require_extra("matplotlib", "report", "tsa-topp identify --report (figures)")
        from ..report.figures import save_identification

        rec["figures"] = save_identification(fit_series(res, logs), fit_series(res, held_out) if held_out else [],
                                             args.report)
    if args.json:
        print(json.dumps(rec, indent=2))
        return ExitCode.OK
    _print_table(res, validation, margin, rec, args)
    return ExitCode.OK


def _print_table(res, validation, margin, rec, args) -> None:
    lvl = res.options.level
    print(f"identified from {len(res.logs)} log(s), {res.samples} residuals, in {res.fit_time_s:.1f} s "
          f"(sensitivity: condition {res.condition:.3g}, rank {res.rank} of {len(res.estimates) - sum(e.status == 'known' for e in res.estimates.values())})")
    print(f"  {'parameter':<17}{'value':>13}  {'unit':<10}{lvl:.0%} interval{'':>24}status")
    for e in res.estimates.values():
        ci = "" if not math.isfinite(e.std) else f"[{e.low:.6g}, {e.high:.6g}] (±{100 * (e.high - e.value) / abs(e.value) if e.value else math.inf:.2g} %)"
        print(f"  {e.name:<17}{e.value:>13.6g}  {e.unit:<10}{ci:<44}{e.status}")
    for c in res.channels:
        print(f"  fit        {c.channel:<9} RMS {c.rms:.3g} {c.unit}, R² {c.r2:.5f} ({c.samples} samples, {c.log})")
    for c in validation:
        print(f"  validation {c.channel:<9} RMS {c.rms:.3g} {c.unit}, R² {c.r2:.5f} ({c.samples} samples, {c.log})")
    for w in res.warnings:
        print(f"  warning: {w}")
    if margin is not None:
        lim = margin.limits
        print(f"  planning: plans at the full limits pass verify on {margin.feasible_unbacked:.0%} of {margin.samples} "
              f"devices drawn from the estimate; backed off by {margin.margin:.2%} on {margin.feasible_backed:.0%}")
        print(f"            (|tau| <= {lim.max_torque * 1e3:.4g} mN·m, |theta_dot| <= {lim.max_speed:.5g} rad/s, "
              f"T >= {lim.min_tension:.4g} N{', not written: --no-backoff' if args.no_backoff else ', written to [limits]'})")
    else:
        print(f"  planning: {rec['planning']['error']}")
    print(f"  wrote {args.out}" + (f"; report in {args.report}" if args.report else ""))
