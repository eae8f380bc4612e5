"""``tsa-topp export-c``: the online planner of a device as C99 for its microcontroller.

Prepares (or reads from the cache) the device's atlas, with its progress on stderr (minutes the
first time: a bar or one line per step, :mod:`.progress`), and writes ``<name>.h`` and ``<name>.c``
with :func:`tsa_topp.online.export.export_c` (docs/model.md §7.4).
"""
from __future__ import annotations

import argparse
import tempfile
from pathlib import Path
from typing import Callable


__all__ = ["add_export_arguments", "run_export", "prepare_with_progress"]


def add_export_arguments(p: argparse.ArgumentParser, percent: Callable[[str], float],
                         add_limit_arguments: Callable[[argparse.ArgumentParser], None]) -> None:
    """The options of ``tsa-topp export-c`` (``percent``: the ``--time-budget`` type; ``add_limit_arguments``:
    the limit flags, shared with ``plan``)."""
    from tsa_topp.online import DEFAULT_SPEC

    p.add_argument("--out", metavar="DIR", required=True, help="directory for <name>.h and <name>.c")
    p.add_argument("--params", metavar="FILE.toml", help="TSA parameters (and optional [limits]) file")
    add_limit_arguments(p)
    p.add_argument("--time-budget", dest="time_budget", type=percent, metavar="PCT",
                   help="the atlas's ocp-jerk time budget in %% of t_f* (default 5)")
    p.add_argument("--float", dest="real", action="store_const", const="float", default="double",
                   help="float tables and arithmetic (default double)")
    p.add_argument("--name", default="tsa_online", help="C prefix and file name (default tsa_online)")
    p.add_argument("--atlas-positions", type=int, default=DEFAULT_SPEC.positions, metavar="P",
                   help=f"atlas nodes over the position of a move (default {DEFAULT_SPEC.positions})")
    p.add_argument("--atlas-strokes", type=int, default=DEFAULT_SPEC.strokes, metavar="S",
                   help=f"atlas nodes over the log stroke (default {DEFAULT_SPEC.strokes})")
    p.add_argument("--intervals", type=int, default=DEFAULT_SPEC.intervals, metavar="N",
                   help=f"pieces of every plan (default {DEFAULT_SPEC.intervals})")
    p.add_argument("--no-progress", action="store_true", help="no progress of the atlas's preparation on stderr")


def run_export(args: argparse.Namespace, device_from_args: Callable, check_budget: Callable) -> int:
    """Export, then print what was written and the size of its tables (``device_from_args``: the
    device and limits of ``--params`` and the limit flags; ``check_budget``: ``--time-budget``)."""
    from dataclasses import replace

    from tsa_topp.online import DEFAULT_SPEC
    from tsa_topp.online.export import export_c

    params, limits = device_from_args(args)
    spec = replace(DEFAULT_SPEC, positions=args.atlas_positions, strokes=args.atlas_strokes, intervals=args.intervals)
    budget = check_budget(args.time_budget)
    _writable(Path(args.out))  # before the preparation (minutes), as export_c checks it
    if not args.no_progress:
        prepare_with_progress(params, limits, budget, spec)
    exp = export_c(args.out, params, limits, time_budget=budget, atlas=spec, real=args.real, name=args.name)
    print(f"wrote {exp.header} and {exp.source} ({exp.real}): tables {exp.table_bytes / 1024:.1f} kB, "
          f"{exp.nodes} nodes planned, {exp.refused} refused (by ocp-jerk, or a stroke below MIN_STROKE: moves in "
          f"their cells are planned on the host)")
    return 0


def _writable(out: Path) -> None:
    from tsa_topp import InvalidParameterError

    try:
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise InvalidParameterError(f"cannot write the C export to {out}: {exc.strerror or exc}") from None


def prepare_with_progress(params, limits, budget, spec) -> None:
    """Prepare the atlas (or read it from the cache) with its progress on stderr, counted in plans."""
    from tsa_topp.online import prepare

    from ..sweep import counted

    prepare(params, limits, budget, atlas=spec,
            progress=counted("tsa-topp export-c: preparing the atlas", unit="plan", every_s=5.0))
