"""Smoothness against time: the Pareto sweeps on the longest move, their knees, and where one
planner's sweep runs below another's."""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..experiment import KNEE_TOLERANCE
from .cells import fmt
from .outline import Section
from .page import Block, FigureFile, Heading, Paragraph, Table, figure_blocks

__all__ = ["pareto_blocks", "lower_beyond"]

#: What each swept option does to the peak jerk (why one sweep can run below another).
_OPTION_MEANS = {
    "max_jerk": "bounds the peak jerk itself (the profile rides at ±the bound: the least peak for its duration)",
    "smoothing_weight": "weighs an integral of the squared jerk or acceleration against t_f (it lowers the "
                        "jerk on average, not its peak)",
}


def _points(entry: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    pts = sorted((t, j) for t, j in zip(entry["tf_s"], entry["jerk_peak_1khz_m_s3"]) if j is not None and j > 0)
    return (np.array([p[0] for p in pts]), np.array([p[1] for p in pts])) if pts else (np.empty(0), np.empty(0))


def lower_beyond(a: dict[str, Any], b: dict[str, Any]) -> tuple[float, bool] | None:
    """Where sweep ``a`` runs below sweep ``b`` at the long end of the t_f range they share.

    Both sweeps' peak jerk is interpolated (in log) on the union of their swept t_f inside the shared
    range. Returns (the shortest such t_f [s] from which on ``a`` is lower at every point, whether
    ``b`` is lower somewhere shorter), or None when ``a`` is not lower at the longest shared t_f."""
    ta, ja = _points(a)
    tb, jb = _points(b)
    if ta.size < 2 or tb.size < 2:
        return None
    lo, hi = max(ta[0], tb[0]), min(ta[-1], tb[-1])
    grid = np.unique(np.concatenate([ta, tb]))
    grid = grid[(grid >= lo) & (grid <= hi)]
    if grid.size < 2:
        return None
    lower = np.interp(grid, ta, np.log(ja)) < np.interp(grid, tb, np.log(jb))
    if not lower[-1]:
        return None
    k = grid.size - 1
    while k > 0 and lower[k - 1]:
        k -= 1
    return float(grid[k]), k > 0


def _crossings(planners: dict[str, Any]) -> list[str]:
    """One sentence per pair of sweeps where one runs below the other at the long end, then why (once
    per swept option involved)."""
    out, options = [], []
    for a, ea in planners.items():
        for b, eb in planners.items():
            found = None if a == b else lower_beyond(ea, eb)
            if found is None:
                continue
            t, crossed = found
            where = (f"for t_f ≥ {fmt(t, 1e3)} ms (nearer t_f* {b} is the smoother one)" if crossed
                     else f"over the whole t_f range both sweeps cover (from {fmt(t, 1e3)} ms)")
            out.append(f"{a} has a lower peak jerk than {b} {where}.")
            options += [(n, e["option"]) for n, e in ((a, ea), (b, eb)) if e["option"] in _OPTION_MEANS]
    said = {}
    for name, option in options:
        said.setdefault(option, []).append(name)
    if len(said) > 1:
        why = [" and ".join(f"{n}'s" for n in dict.fromkeys(names)) + f" {option} {_OPTION_MEANS[option]}"
               for option, names in said.items()]
        out.append("Why: " + "; ".join(why) + ".")
    return out


def pareto_blocks(res: dict[str, Any], figures: Sequence[FigureFile]) -> list[Block]:
    section = Section.PARETO
    B: list[Block] = [Heading(2, section.title)]
    par = res["pareto"]
    B.append(Paragraph("Each planner's smoothing option swept around its default; peak jerk from 1 kHz samples "
                       "of Ẍ (tsa_topp.ocp.pareto.jerk_metrics), finite even where Ẍ jumps. Knee: the smoothest "
                       f"swept plan with t_f within {KNEE_TOLERANCE:.0%} of t_f* (n/a: no swept plan is). Plans are "
                       "not tracked here (no draws)."))
    rows = []
    for name, e in par["planners"].items():
        k = e.get("knee")
        rows.append([name, e["option"], fmt(e["default"]), str(len(e["tf_s"]))]
                    + ([fmt(k["value"]), fmt(k["tf_s"], 1e3), fmt(k["jerk_peak_1khz_m_s3"])] if k else ["n/a"] * 3))
    B.append(Table(["planner", "swept option", "default", "plans", "knee value", "knee t_f [ms]",
                    "knee peak jerk [m/s³]"], rows))
    crossings = _crossings(par["planners"])
    if crossings:
        B.append(Paragraph("Where the sweeps cross in the figure: " + " ".join(crossings)))
    B += figure_blocks(figures, section)
    return B
