"""The detailed sections, each with its figure beside it: the longest move, every move, the κ
ratios, the phase plane, the Pareto sweep, plan times and stability."""
from __future__ import annotations

from typing import Any, Sequence

from ..experiment import LQR_KEY, REFERENCE_PLANNER
from .cells import MARKS, early_settling, fmt, over
from .outline import Section
from .page import Block, FigureFile, Heading, Paragraph, Table, figure_blocks
from .pareto import pareto_blocks
from .tables import PLAN_TIME_COLUMNS, kappa_table, longest_blocks, moves_blocks, stability_blocks

__all__ = ["detail_blocks"]


def detail_blocks(res: dict[str, Any], figures: Sequence[FigureFile]) -> list[Block]:
    B: list[Block] = []
    section = Section.LONGEST
    B.append(Heading(2, section.title))
    B.append(Paragraph(f"t_f* (exact phase-plane bang-bang, K = {res['reference']['gridpoints']}) = "
                   f"{fmt(res['reference']['tf_star_s'][res['reference']['longest_index']], 1e3)} ms. "
                   "Source 'tracked': closed-loop simulation at 1 kHz; 'plan': the planning model along "
                   "the plan, where the simulated plant left its valid range (no actual t_f, overshoot or "
                   "slack then; n/a). Actual t_f is the settling time of tsa_topp.analysis.testbed.metrics from the start of the "
                   "move; '(k/R not settled)' counts the draws whose payload was outside the band at the end of the "
                   "record, counted at the record's length (how they end is listed below the table). Tracked cells: "
                   f"{over(res)}; {MARKS}. {early_settling(res, res['table_longest'])}".rstrip()))
    B += longest_blocks(res["table_longest"])
    B += figure_blocks(figures, section)

    section = Section.MOVES
    B.append(Heading(2, section.title))
    B += moves_blocks(res)
    B += figure_blocks(figures, section)

    B.append(Heading(2, "Summary ratios over the sequence, reference gains"))
    B.append(Paragraph(f"Against {REFERENCE_PLANNER} (bang-bang). κ_t = mean of t_f,bang-bang / t_f,smooth "
                   "(tracked: actual settling times, E18; planned: calculated t_f). κ_P = ∫|τ_b θ̇_b| dt / "
                   "∫|τ_s θ̇_s| dt summed over the moves (E19). Both are computed per draw over the moves both "
                   f"planners tracked on every draw, then summarized: {over(res)}. A move that did not settle is "
                   "censored at its record, so that draw's κ_t is a bound (tsa_topp.analysis.testbed.metrics."
                   "kappa_t_bound: a lower bound where only bang-bang moves did not settle, an upper one where only "
                   "the smooth planner's did, undefined where both did); the kinds column counts the draws of each. "
                   f"{MARKS}. κ_t is n/a where the draws' values bound nothing (undefined draws, or bounds both "
                   "ways); 'κ_t > 1 on draws' counts the draws on which it holds (exact or a lower bound above 1). "
                   "The settled columns count the move-draws that settled."))
    B.append(kappa_table(res["kappa"]))
    lqr = res.get(LQR_KEY) or {}
    if lqr:
        B.append(Heading(2, "Results on the longest move, LQR gain schedule"))
        B.append(Paragraph("The same plans and columns, tracked under the LQR gain schedule instead of the "
                       "reference gains ('plan' rows and planned columns as above; n/a as above: no tracked value)."))
        B += longest_blocks(lqr["table_longest"])
        B.append(Heading(2, "Summary ratios over the sequence, LQR gain schedule"))
        B.append(Paragraph("As above, tracked under the LQR gain schedule (planned columns: the same plans; n/a, ≥ and ≤ "
                           "as above)."))
        B.append(kappa_table(lqr["kappa"]))

    section = Section.PHASE_PLANE
    if any(f.section is section for f in figures):
        B.append(Heading(2, section.title))
        B.append(Paragraph("The plans of the longest move in the phase plane (s, ṡ) with the admissible region and the "
                       "constraint curves, and their time scaling s(t), ṡ(t), s̈(t)."))
        B += figure_blocks(figures, section)

    B += pareto_blocks(res, figures)

    section = Section.PLAN_TIMES
    B.append(Heading(2, section.title))
    B.append(Paragraph("Wall time of one call through the registry (planning plus the planner's own "
                   "verification), default options, repeated runs in one process after a first call that "
                   "is timed apart (it may build and cache a solver). Other processes on the machine "
                   "share its cores; benchmarks/ holds the controlled timing runs. n/a: the planner failed "
                   "(its error in the last column)."))
    rows = [[n] + [fmt(e.get(k), sc) for k, _, sc in PLAN_TIME_COLUMNS] + [e.get("error", "")]
            for n, e in res["plan_times"].items()]
    B.append(Table(["planner"] + [h for _, h, _ in PLAN_TIME_COLUMNS] + ["error"], rows))
    B += figure_blocks(figures, section)

    section = Section.STABILITY
    B.append(Heading(2, section.title))
    if res["stability"]:
        B += stability_blocks(res["stability"])
    else:
        B.append(Paragraph("Not run."))
    B += figure_blocks(figures, section)
    return B
