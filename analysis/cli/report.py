"""``tsa-topp report``: its options and the command. The report itself is
:mod:`tsa_topp.analysis.report.writer`, imported only when the command runs (it needs the ``report``
extra: toppra, python-control, matplotlib, tqdm)."""
from __future__ import annotations

import argparse
from pathlib import Path

from tsa_topp import Limits, TSAParams, TSAToppError, load_toml
from tsa_topp.errors import require_extra

__all__ = ["add_report_arguments", "run_report"]

#: where ``--params`` comes from when it is not given
BUILTIN_SOURCE = "built-in reference testbed (docs/model.md, parameter table)"


def add_report_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``tsa-topp report``."""
    p.add_argument("--out", default="report", metavar="DIR",
                   help="report directory, replaced only once the new report is complete (default report/)")
    p.add_argument("--quick", action="store_true", help="reduced sequence and sweeps (< 60 s, used by the tests)")
    p.add_argument("--params", metavar="FILE.toml", help="TSA parameters (and optional [limits]) file")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress on stderr (a bar per stage on a terminal; in a log a line per stage "
                        "with its count at the start, every 30 s and at the end)")


def run_report(args: argparse.Namespace) -> int:
    """Load the parameters first, so a bad file fails before anything is written."""
    params, limits, source = TSAParams(), None, BUILTIN_SOURCE
    if args.params:
        params, limits = load_toml(args.params)
        source = f"{args.params}" + ("" if limits else " (no [limits] table: reference limits)")
    for module in ("matplotlib", "tqdm", "toppra", "control", "numba"):
        require_extra(module, "report", "tsa-topp report")
    from ..report.writer import REPORT_FILES, write_report

    command = "tsa-topp report" + (" --quick" if args.quick else "") + (f" --params {args.params}" if args.params else "")
    try:
        res = write_report(args.out, params, limits or Limits(), quick=args.quick, progress=not args.no_progress,
                           params_source=source, command=command)
    except OSError as exc:  # unwritable --out: one line and exit 2 like every other user error
        raise TSAToppError(f"cannot write the report to {args.out}: {exc.strerror or exc}") from None
    print(f"wrote {Path(args.out).resolve()}: {', '.join(REPORT_FILES)} and {2 * len(res['meta']['figures'])} figure files")
    return 0
