"""What the report says, in order: the blocks that :mod:`tsa_topp.analysis.report.writer` renders as
Markdown and HTML.

Order (a reader's): the finding and the headline table with its figure first; then the rig, the
facts it meets on this machine and how it was calibrated; the comparison over every admissible rig
and under model error with its figure; the ablation and what drives the string slack; each detailed
section with its own figure beside it; parameters and provenance last. Every number printed comes
from ``results.json`` (:func:`.cells.fmt` only scales units and rounds); a tracked number is printed
as its median over the draws with its p5–p95 interval (:func:`.cells.spread_text`), and R beside it.

- :mod:`.page` — the block types (:class:`~.page.Heading`, :class:`~.page.Paragraph`,
  :class:`~.page.Table`, :class:`~.page.Bullets`, :class:`~.page.Figure`) and the figure files
- :mod:`.outline` — the sections (:class:`~.outline.Section`: a figure's place is its member)
- :mod:`.cells` — numbers, spreads, marks and n/a
- :mod:`.finding` — the three sentences the report opens with
- :mod:`.headline`, :mod:`.rig`, :mod:`.ablation`, :mod:`.details`, :mod:`.pair`, :mod:`.provenance` — the sections
- :mod:`.tables` — the per-planner tables they share
"""
from __future__ import annotations

from typing import Any, Mapping, Sequence

from ..experiment import fact_problems
from .ablation import ablation_blocks
from .cells import fmt, kappa_t_text, spread_text
from .details import detail_blocks
from .finding import finding
from .headline import HEADLINE_COLUMNS, headline_blocks
from .outline import Section
from .page import Block, Bullets, FigureFile, Heading, Paragraph, render_markdown, unplaced
from .pair import PAIR_COLUMNS, PAIR_KAPPA_COLUMNS, pair_blocks
from .provenance import provenance_blocks
from .rig import rig_blocks, spread_blocks
from .tables import KAPPA_COLUMNS, LONGEST_COLUMNS, PLAN_TIME_COLUMNS, kappa_markdown, longest_markdown

__all__ = ["blocks", "figure_files", "fmt", "spread_text", "kappa_t_text", "render_markdown", "longest_markdown",
           "kappa_markdown", "finding", "Section", "Block", "FigureFile", "HEADLINE_COLUMNS", "LONGEST_COLUMNS",
           "KAPPA_COLUMNS", "PLAN_TIME_COLUMNS", "PAIR_COLUMNS", "PAIR_KAPPA_COLUMNS"]


def figure_files(records: Mapping[str, Mapping[str, str]]) -> list[FigureFile]:
    """The figures of ``results.json`` (meta.figures: stem -> record), in drawing order."""
    return [FigureFile.from_json(stem, r) for stem, r in records.items()]


def blocks(res: dict[str, Any], figures: Sequence[FigureFile] = ()) -> list[Block]:
    """The whole report as blocks, in reading order (module docstring).

    Parameters
    ----------
    res : dict — a ``results.json`` (as written by :func:`~tsa_topp.analysis.report.writer.write_report`)
    figures : the drawn figures (:func:`figure_files` of ``res["meta"]["figures"]``); none: no figure shown

    Raises
    ------
    ValueError — a figure whose section the report did not print (it would be missing from the page)
    """
    meta = res["meta"]
    mode = "quick (reduced sequence and sweeps)" if meta["quick"] else "full"
    B: list[Block] = [Heading(1, "TSA smooth time-optimal planning: benchmark report"),
                      Paragraph(finding(res)),
                      Paragraph(f"Generated {meta['generated_utc']} by `{meta['command']}`, mode: {mode}. Every number "
                                "below is in results.json (SI there, display units here); parameters and provenance "
                                "at the end.")]
    B += headline_blocks(res, figures)
    B += rig_blocks(res)
    B += spread_blocks(res, figures)
    B += ablation_blocks(res)
    B += detail_blocks(res, figures)
    B += pair_blocks(res, figures)
    B.append(Heading(2, "Problems met while running"))
    # a fact of the default rig that fails is a problem whether or not the run that wrote it listed it
    problems = res["problems"] + [p for p in fact_problems(res.get("facts") or {}) if p not in res["problems"]]
    B.append(Bullets(problems or ["none"]))
    B += provenance_blocks(res)
    left = unplaced(figures, B)
    if left:   # a bug of the report, not of the user's input
        raise ValueError(f"figure(s) {', '.join(left)} belong to a section the report did not print")
    return B
