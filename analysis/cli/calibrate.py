"""``tsa-topp calibrate``: the rig's unknowns judged on the four rig facts (docs/testbed.md §6).

Runs :func:`tsa_topp.analysis.testbed.calibration.sweep` over its whole grid and writes the result
(the admissible set, the default configuration and the planners' comparison over the admissible
set) as JSON, by default to ``calibration.json.gz`` in the current directory (never into the
installed package; the calibration ``tsa-topp report`` and docs/testbed.md read is the one shipped,
``analysis/testbed/data/calibration.json.gz`` in a clone: give that path as ``--out`` to replace
it). Its progress is a bar on a terminal and one line with counts every few seconds in a log
(:mod:`.progress`). About a minute on 2 cores (the run time is stored in the file).

``--scheduler tcp://HOST:PORT`` (or ``TSA_TOPP_SCHEDULER``) runs the same tasks on a Dask cluster
(docs/cluster.md), with the same result bit for bit; every finished task is journaled beside the
output (``OUT.tasks.jsonl``) and ``--resume`` goes on from there; ``--limit N`` (with ``--offset M``)
judges only N configurations of the grid in its fixed order.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from tsa_topp import InvalidParameterError, Limits, TSAParams, TSAToppError, load_toml
from tsa_topp.checks import require_int
from tsa_topp.errors import require_extra

from ..sweep import ProgressPrinter, journal_for, scheduler_from
from ..testbed import MODULES as TESTBED_MODULES

__all__ = ["add_calibrate_arguments", "run_calibrate", "DEFAULT_OUT"]

#: where ``calibrate`` writes without ``--out``: the current directory, never the installed package
DEFAULT_OUT = "calibration.json.gz"


def add_calibrate_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``tsa-topp calibrate``."""
    p.add_argument("--out", metavar="FILE.json", default=None,
                   help=f"where to write the result (default: {DEFAULT_OUT} in the current directory; "
                        f"--show without it: the calibration shipped with tsa-topp)")
    p.add_argument("--workers", type=int, default=2, metavar="N",
                   help="local processes (default 2; ignored with --scheduler)")
    p.add_argument("--scheduler", metavar="tcp://HOST:PORT", default=None,
                   help="run the tasks on this Dask scheduler's workers (default: $TSA_TOPP_SCHEDULER if set, "
                        "else local processes; needs tsa-topp[cluster])")
    p.add_argument("--resume", action="store_true",
                   help="skip the tasks already in the journal OUT.tasks.jsonl (refused if it is of other inputs)")
    p.add_argument("--limit", type=int, default=None, metavar="N",
                   help="judge only N configurations of the grid in its fixed order (needs --out)")
    p.add_argument("--offset", type=int, default=0, metavar="M",
                   help="with --limit: start at configuration M of the grid (0-based; needs --out)")
    p.add_argument("--params", metavar="FILE.toml", help="TSA parameters (and optional [limits]) file")
    p.add_argument("--no-progress", action="store_true",
                   help="no progress lines on stderr (a task that raises is still named)")
    p.add_argument("--show", action="store_true",
                   help="do not run: print the tables of the stored result (--out, default the package's) as Markdown")


def run_calibrate(args: argparse.Namespace) -> int:
    """Sweep, choose the default, write the file, print the verdict in a few lines."""
    require_extra(TESTBED_MODULES, "testbed", "tsa-topp calibrate")
    require_int("--workers", args.workers, 1)
    params, limits = TSAParams(), None
    if args.params:
        params, limits = load_toml(args.params)
    from ..testbed import calibration

    if args.show:
        stored = calibration.load(args.out or calibration.DATA_FILE)
        if stored is None:
            raise TSAToppError(f"no stored calibration at {args.out or calibration.DATA_FILE}: run tsa-topp calibrate")
        print(calibration.markdown_tables(stored), end="")
        return 0

    if (args.limit is not None or args.offset) and args.out is None:
        raise InvalidParameterError("--limit/--offset judge a slice of the grid: give --out FILE.json, a slice "
                                    "is not a calibration and gets a file named for it")
    scheduler = scheduler_from(args.scheduler)
    out = Path(args.out or DEFAULT_OUT)
    journal = journal_for(out)
    progress = ProgressPrinter("tsa-topp calibrate", every_s=5.0, failures_only=args.no_progress)
    res = calibration.sweep(params=params, limits=limits or Limits(), workers=args.workers, progress=progress,
                            scheduler=scheduler, journal=journal, resume=args.resume, limit=args.limit,
                            offset=args.offset)
    res["meta"]["command"] = "tsa-topp calibrate" + (f" --params {args.params}" if args.params else "") + (
        f" --offset {args.offset}" if args.offset else "") + (f" --limit {args.limit}" if args.limit is not None else "")
    out = calibration.write(res, out)
    journal.unlink(missing_ok=True)   # the result holds every task now
    n = len(calibration.configuration_rows(res))
    print(f"wrote {Path(out).resolve()}: {n} configurations, {res['admissible']['count']} admissible "
          f"(first failing fact: {', '.join(f'{k} {v}' for k, v in res['fails'].items())}), "
          f"{res['meta']['runtime_s']:.0f} s")
    print(f"default: {res['default']['configuration']}")
    print()
    print(calibration.markdown_tables(res), end="")
    return 0
