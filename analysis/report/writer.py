"""``tsa-topp report``: the benchmark report of docs/model.md §5.2 (report.md, report.html, results.json, figures).

:func:`write_report` runs :func:`~tsa_topp.analysis.report.experiment.run_experiment`, draws
:mod:`tsa_topp.analysis.report.figures`, and renders one list of blocks (:func:`.sections.blocks`: what
the report says, in reading order) twice — as Markdown and as a self-contained HTML page (figures
inlined as base64 PNG). Every number printed comes from ``results.json``; the tables only scale
units (s → ms, N·m → mN·m) and round to four significant digits.

Everything is written into a temporary sibling directory that replaces ``out`` only when complete,
so an error never leaves a partial report that looks finished.
"""
from __future__ import annotations

import datetime as _dt
import json
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Any, Sequence

from tsa_topp import InvalidParameterError, Limits, TSAParams

from ..testbed.metrics import json_ready
from .experiment import LQR_KEY, TABLE_KEYS, Experiment, run_experiment
from .sections import (KAPPA_COLUMNS, LONGEST_COLUMNS, PLAN_TIME_COLUMNS, Block, blocks, fmt, kappa_markdown,
                       longest_markdown, render_markdown)

__all__ = ["write_report", "render_markdown", "render_html", "fmt",
           "longest_markdown", "kappa_markdown",
           "LONGEST_COLUMNS", "KAPPA_COLUMNS", "PLAN_TIME_COLUMNS", "REPORT_FILES"]

#: Files every report directory holds besides the figures.
REPORT_FILES = ("report.md", "report.html", "results.json")


def render_html(blocks: Sequence[Block], figdir: Path) -> str:
    """The blocks as one self-contained HTML page (PNG figures inlined as base64)."""
    body = "".join(b.html(figdir) for b in blocks)
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse;margin:1em 0;font-size:90%}"
             "td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}"
             "img{max-width:100%}figcaption{font-style:italic}")
    return ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>tsa-topp benchmark report</title>"
            f"<style>{style}</style></head><body>{body}</body></html>\n")


def _check_table(exp: Experiment) -> None:
    tables = [exp.results["table_longest"]] + ([exp.results[LQR_KEY]["table_longest"]] if exp.results[LQR_KEY] else [])
    missing = [k for k in TABLE_KEYS if any(k not in r for t in tables for r in t.values())]
    if missing:  # the experiment and the table disagree: a bug, not a user error
        raise RuntimeError(f"table keys missing from results: {missing}")


def write_report(
    out: str | Path = "report",
    params: TSAParams | None = None,
    limits: Limits | None = None,
    quick: bool = False,
    progress: bool = True,
    params_source: str = "built-in reference testbed (docs/model.md §1.3)",
    command: str = "tsa-topp report",
    experiment: Experiment | None = None,
) -> dict[str, Any]:
    """Run the experiment and write the report directory ``out``.

    Parameters
    ----------
    out : directory to create or replace (only once the new report is complete)
    params, limits : the TSA and its limits (defaults: reference)
    quick : bool — reduced run (< 60 s)
    progress : bool — tqdm progress bars on stderr
    params_source, command : provenance printed in the report
    experiment : Experiment, optional — an experiment already run (then ``params``, ``limits`` and
        ``quick`` are those it was run with, and only the figures and files are made here)

    Returns
    -------
    dict — the results written to ``results.json``

    Raises
    ------
    InvalidParameterError — ``out`` exists and is not a directory; errors of the experiment.
    """
    out = Path(out).resolve()
    if out.exists() and not out.is_dir():
        raise InvalidParameterError(f"--out {out} exists and is not a directory")
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.partial-", dir=out.parent))
    try:
        t0 = time.perf_counter()
        exp = experiment or run_experiment(params, limits, quick=quick, progress=progress)
        exp.results["meta"]["generated_utc"] = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        exp.results["meta"]["command"] = command
        exp.results["meta"]["params_source"] = params_source
        _check_table(exp)
        from .figures import save_all  # matplotlib only once a report is really drawn

        figures = save_all(exp, tmp, progress)
        exp.results["meta"]["figures"] = {f.stem: f.to_json() for f in figures}
        exp.results["meta"]["runtime_s"] = time.perf_counter() - t0
        results = json_ready(exp.results)
        (tmp / "results.json").write_text(json.dumps(results, indent=1, ensure_ascii=False) + "\n")
        page = blocks(results, figures)
        (tmp / "report.md").write_text(render_markdown(page))
        (tmp / "report.html").write_text(render_html(page, tmp))
        os.chmod(tmp, 0o755)  # mkdtemp makes it owner-only
        if out.exists():
            old = out.with_name(f".{out.name}.old-{os.getpid()}")
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old, ignore_errors=True)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return results
