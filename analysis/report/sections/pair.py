"""The antagonistic pair tracked on the testbed."""
from __future__ import annotations

import math
from typing import Any, Sequence

from .cells import fmt
from .outline import Section
from .page import Block, FigureFile, Heading, Paragraph, Table, figure_blocks

__all__ = ["PAIR_COLUMNS", "PAIR_KAPPA_COLUMNS", "pair_blocks"]

#: The pair's per-move table: (json key, header with unit, display scale).
PAIR_COLUMNS = (
    ("planned_tf_s", "calculated t_f [ms]", 1e3),
    ("settling_time_s", "actual t_f [ms]", 1e3),
    ("overshoot_pct", "overshoot [%]", 1.0),
    ("max_tracking_error_rad", "max tracking error of q [°]", 180.0 / math.pi),
    ("tension_min_1_N", "T₁ min [N]", 1.0),
    ("tension_min_2_N", "T₂ min [N]", 1.0),
    ("slack_time_1_s", "slack 1 [ms]", 1e3),
    ("slack_time_2_s", "slack 2 [ms]", 1e3),
    ("energy_J", "motor energy, both [J]", 1.0),
)
PAIR_KAPPA_COLUMNS = (("kappa_t_tracked", "κ_t tracked (E18) [-]", 1.0), ("kappa_P_tracked", "κ_P tracked (E19) [-]", 1.0))

def pair_blocks(res: dict[str, Any], figures: Sequence[FigureFile]) -> list[Block]:
    pair = res.get("pair") or {}
    if not pair:
        return []
    moves = ", ".join(f"{a:g}° → {b:g}°" for a, b in pair["moves_deg"])
    B: list[Block] = [Heading(2, Section.PAIR.title)]
    B.append(Paragraph(f"The reference pair (docs/model.md §6.1) on its reference moves ({moves}), planned by the "
                   f"bang-bang pair planners ({', '.join(pair['bang_bang'])}) and the smooth {pair['smooth']}, "
                   "tracked on the simulated pair (docs/testbed.md §8): each side the single rig's motor and "
                   "string with the default rig's unknowns, the joint with its sticking friction and gravity; "
                   "sensing by both motor encoders and a joint encoder (X_i and Ẋ_i from the joint estimate "
                   "through E20), the single rig's Kalman filter generalized to the pair, E17 with the reference "
                   "gains on each motor with the plan's feedforward torque, 1 kHz. Each planner's moves are one "
                   f"chained run; every record of a move lasts the slowest plan of the move plus {fmt(pair['hold_s'])} s. "
                   "Actual t_f: settling within max(2 % of the step, two joint counts). The pair is the reference "
                   "pair whatever --params gives the single device. The pair is tracked once per move (no realizations "
                   "drawn: its loop does not run over draws yet)."))
    head = ["planner", "move"] + [h for _, h, _ in PAIR_COLUMNS]
    rows = []
    for name, e in pair["planners"].items():
        for (a, b), m in zip(pair["moves_deg"], e["moves"]):
            rows.append([name, f"{a:g}° → {b:g}°"] + [fmt(m[k], s) if k != "settling_time_s" or m["settled"]
                                                       else "not settled" for k, _, s in PAIR_COLUMNS])
    B.append(Table(head, rows))
    if pair["kappa"]:
        B.append(Paragraph(f"Against {pair['smooth']}: κ_t = mean of t_f,bang-bang / t_f,smooth (actual settling times, "
                       "E18), κ_P = ∫|τ θ̇| dt of both motors summed over the moves, bang-bang over smooth (E19)."))
        B.append(Table(["planner"] + [h for _, h, _ in PAIR_KAPPA_COLUMNS],
                        [[n] + [fmt(k[c], s) for c, _, s in PAIR_KAPPA_COLUMNS] for n, k in pair["kappa"].items()]))
    B += figure_blocks(figures, Section.PAIR)
    return B
