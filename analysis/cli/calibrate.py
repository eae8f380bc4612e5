"""``tsa-topp calibrate``: the rig's unknowns judged on the four rig facts (docs/testbed.md §6).

Runs :func:`tsa_topp.analysis.testbed.calibration.sweep` over its whole grid and writes the result
(the admissible set, the default configuration and the planners' comparison over the admissible
set) as JSON, by default into the package's data file that ``tsa-topp report`` and docs/testbed.md
read. Takes tens of minutes on 2 cores (the run time is stored in the file).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from tsa_topp import Limits, TSAParams, TSAToppError, load_toml
from tsa_topp.checks import require_int
from tsa_topp.errors import require_extra

from ..testbed import MODULES as TESTBED_MODULES

__all__ = ["add_calibrate_arguments", "run_calibrate"]


def add_calibrate_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``tsa-topp calibrate``."""
    p.add_argument("--out", metavar="FILE.json", default=None,
                   help="where to write the result (default: the package's data/calibration.json)")
    p.add_argument("--workers", type=int, default=2, metavar="N", help="processes (default 2)")
    p.add_argument("--params", metavar="FILE.toml", help="TSA parameters (and optional [limits]) file")
    p.add_argument("--no-progress", action="store_true", help="no progress lines on stderr")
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

    t0 = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if not args.no_progress and (done % 100 == 0 or done == total):
            print(f"tsa-topp calibrate: {done}/{total} combinations, {time.perf_counter() - t0:.0f} s",
                  file=sys.stderr, flush=True)

    res = calibration.sweep(params=params, limits=limits or Limits(), workers=args.workers, progress=progress)
    res["meta"]["command"] = "tsa-topp calibrate" + (f" --params {args.params}" if args.params else "")
    out = calibration.write(res, args.out or calibration.DATA_FILE)
    n = len(calibration.configuration_rows(res))
    print(f"wrote {Path(out).resolve()}: {n} configurations, {res['admissible']['count']} admissible "
          f"(first failing fact: {', '.join(f'{k} {v}' for k, v in res['fails'].items())}), "
          f"{res['meta']['runtime_s']:.0f} s")
    print(f"default: {res['default']['configuration']}")
    print()
    print(calibration.markdown_tables(res), end="")
    return 0
