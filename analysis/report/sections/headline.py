"""The headline: the per-planner table on the longest move, its figure, what the comparison shows,
and the same quantities over the admissible rigs."""
from __future__ import annotations

from typing import Any, Sequence

from ..claims import CLAIMS
from ..experiment import REFERENCE_PLANNER
from .cells import MARKS, NA_TRACKED, early_settling, fmt, kappa_t_text, over, rig_text, row_cell, spread_text, word
from .outline import Section
from .page import Block, Bullets, FigureFile, Heading, Paragraph, Table, figure_blocks

__all__ = ["HEADLINE_COLUMNS", "headline_blocks"]

#: The headline table: (header, where the default value is, key, display scale, distribution key).
HEADLINE_COLUMNS = (
    ("calculated t_f [ms]", "table", "tf_calc_s", 1e3, None),
    ("actual t_f [ms]", "table", "tf_actual_s", 1e3, "settling_time_s"),
    ("overshoot [%]", "table", "overshoot_pct", 1.0, "overshoot_pct"),
    ("min tension [N]", "table", "tension_min_N", 1.0, "tension_min_N"),
    ("slack [ms]", "table", "slack_time_s", 1e3, "slack_time_s"),
    ("RMS power [W]", "table", "rms_power_W", 1.0, "rms_power_W"),
    ("κ_t [-]", "kappa", "kappa_t_tracked", 1.0, "kappa_t"),
    ("κ_P [-]", "kappa", "kappa_P_tracked", 1.0, "kappa_P"),
)

# --- the headline ---------------------------------------------------------------------------------
def _range(dist: dict[str, Any] | None, scale: float) -> str:
    """"min–max" of a distribution entry, or "n/a" when there is none."""
    if not dist or dist.get("min") is None:
        return "n/a"
    return f"{fmt(dist['min'], scale)}–{fmt(dist['max'], scale)}"


def _headline_cell(res: dict[str, Any], name: str, row: dict[str, Any], where: str, key: str, scale: float) -> str:
    if where == "kappa":
        if name == REFERENCE_PLANNER:
            return "ref."
        k = res["kappa"].get(name) or {}
        return kappa_t_text(k) if key == "kappa_t_tracked" else spread_text(k.get(key), k.get("kappa_P_interval"))
    if "error" in row:
        return "failed"
    return row_cell(row, key, scale)


def _headline_table(res: dict[str, Any]) -> Table:
    rows = []
    for name, row in res["table_longest"].items():
        rows.append([name + (" (bang-bang)" if name == REFERENCE_PLANNER else "")]
                    + [_headline_cell(res, name, row, where, key, scale) for _, where, key, scale, _ in HEADLINE_COLUMNS])
    return Table(["planner"] + [h for h, *_ in HEADLINE_COLUMNS], rows)


def _admissible_range_table(res: dict[str, Any]) -> Table:
    """Per planner, min–max over the admissible rigs of each rig's median (the headline's columns)."""
    block = res.get("admissible") or {}
    adm = block.get("distribution") or {}
    other = not block.get("same_sequence", True)
    rows = []
    for name in res["table_longest"]:
        cells = [name]
        for _, where, _, scale, dkey in HEADLINE_COLUMNS[1:]:
            if where == "kappa" and name == REFERENCE_PLANNER:
                cells.append("ref.")
            else:
                cells.append(_range(adm.get(name, {}).get(dkey), scale) + (" (full sequence)" if where == "kappa" and other else ""))
        rows.append(cells)
    return Table(["planner"] + [h for h, *_ in HEADLINE_COLUMNS[1:]], rows)



def _held_text(counts: dict[str, list[int]] | None, draws: dict[str, Any] | None) -> str:
    """'settles sooner yes (16/16 draws); …' for the default rig: on the medians, and per draw."""
    parts = []
    for claim, *_ in CLAIMS:
        c, d = (counts or {}).get(claim), (draws or {}).get(claim)
        verdict = "n/a" if not c or not c[1] else word(bool(c[0]))
        parts.append(f"{claim} {verdict}" + (f" ({d[0]}/{d[1]} draws)" if d else ""))
    return "; ".join(parts)


def _summary_items(res: dict[str, Any]) -> list[str]:
    """What the comparison shows, one line per smooth planner, numbers from results.json only."""
    table, kappa = res["table_longest"], res["kappa"]
    bb = table.get(REFERENCE_PLANNER)
    smooth = [n for n, d in res["meta"]["planners"].items() if d["smooth"] and "error" not in table.get(n, {"error": 1})]
    if not bb or "error" in bb or not smooth:
        return ["n/a: needs the bang-bang plan and at least one smooth plan"]
    adm, me = res.get("admissible") or {}, res.get("model_error") or {}
    items = []
    for n in smooth:
        r, k = table[n], kappa.get(n, {})
        text = (f"{n} against bang-bang on the default rig, {over(res)}: calculated t_f {fmt(r['tf_over_star'])} × "
                f"t_f*; on 5→30 mm overshoot {row_cell(r, 'overshoot_pct', 1.0)} % (bang-bang "
                f"{row_cell(bb, 'overshoot_pct', 1.0)} %), slack {row_cell(r, 'slack_time_s', 1e3)} ms "
                f"({row_cell(bb, 'slack_time_s', 1e3)} ms), min tension {row_cell(r, 'tension_min_N', 1.0)} N "
                f"({row_cell(bb, 'tension_min_N', 1.0)} N); over the sequence κ_t = {kappa_t_text(k)}, "
                f"κ_P = {spread_text(k.get('kappa_P_tracked'), k.get('kappa_P_interval'))}")
        if res.get("claims_default", {}).get(n):
            text += (". Claims on the default rig (on the medians; on how many draws): "
                     + _held_text(res["claims_default"][n], (res.get("claims_default_draws") or {}).get(n)))
        for label, block in (("admissible rigs", adm), ("model-error plants", me)):
            counts = (block.get("claims") or {}).get(n)
            if counts:
                held = "; ".join(f"{c} on {k_}/{n_}" for c, (k_, n_) in counts.items())
                text += f". Claims held on the {label} (on each one's medians): {held}"
        items.append(text)
    return items


def headline_blocks(res: dict[str, Any], figures: Sequence[FigureFile]) -> list[Block]:
    rig = (res.get("meta") or {}).get("rig") or {}
    adm = res.get("admissible") or {}
    early = early_settling(res, res["table_longest"])
    B: list[Block] = [Heading(2, Section.HEADLINE.title)]
    B.append(Paragraph("Per planner: 5→30 mm (calculated and actual t_f, overshoot, minimum tension, slack, RMS power) and "
                   f"the whole sequence (κ_t E18 and κ_P E19 against {REFERENCE_PLANNER}), tracked at 1 kHz on the "
                   f"default rig ({rig_text(rig)}). Tracked cells: {over(res)}; the figure shows draw 0. "
                   f"'(k/R not settled)': draws whose move did not settle, counted at the record's length. {MARKS}. "
                   f"ref.: the reference of κ. 'failed': the planner failed on the move. {NA_TRACKED}."
                       + (" " + early if early else "")))
    B.append(_headline_table(res))
    B += figure_blocks(figures, Section.HEADLINE)
    B.append(Bullets(_summary_items(res)))
    if adm.get("available"):
        cal = adm.get("draws") or {}
        text = (f"The same quantities over the {adm['count']} admissible rigs (configurations of the rig's unknowns "
                "that meet all four rig facts, below): min–max of each rig's median over its "
                f"{cal.get('count', 'n/a')} draws (the stored calibration)")
        if not adm.get("same_sequence", True):
            text += "; κ over the calibration's full sequence, which is not this report's"
        B.append(Paragraph(text + ". n/a: no admissible rig holds a value for it (the calibration did not judge the "
                               "planner)."))
        B.append(_admissible_range_table(res))
    else:
        B.append(Paragraph("No admissible-set range: " + adm.get("reason", "the admissible set was not read") + "."))
    return B
