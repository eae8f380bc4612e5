"""The per-planner tables: the longest move, every move of the sequence, κ_t / κ_P, stability."""
from __future__ import annotations

from typing import Any

from ..experiment import LQR_KEY
from .cells import MARKS, fmt, fraction, kappa_t_text, kinds, not_settled, over, row_cell, spread_text
from .page import Block, Bullets, Paragraph, Table, render_markdown

__all__ = ["LONGEST_COLUMNS", "KAPPA_COLUMNS", "PLAN_TIME_COLUMNS", "stability_blocks", "actual_cell", "moves_blocks",
           "longest_blocks", "kappa_table", "longest_markdown", "kappa_markdown"]

# (json key, header with unit, display scale); the tracked keys print their spread
LONGEST_COLUMNS = (
    ("tf_calc_s", "calculated t_f [ms]", 1e3),
    ("tf_over_star", "t_f / t_f* [-]", 1.0),
    ("tf_actual_s", "actual t_f [ms]", 1e3),
    ("overshoot_pct", "overshoot [%]", 1.0),
    ("tension_min_N", "T min [N]", 1.0),
    ("tension_max_N", "T max [N]", 1.0),
    ("torque_min_Nm", "τ min [mN·m]", 1e3),
    ("torque_max_Nm", "τ max [mN·m]", 1e3),
    ("rms_power_W", "RMS power [W]", 1.0),
    ("slack_time_s", "slack time [ms]", 1e3),
)
#: The planned columns of the κ table (the tracked ones print their spread and kinds).
KAPPA_COLUMNS = (
    ("kappa_t_plan", "κ_t planned [-]", 1.0),
    ("kappa_P_plan", "κ_P planned [-]", 1.0),
    ("tracked_transitions", "moves tracked [-]", 1.0),
)
PLAN_TIME_COLUMNS = (
    ("median_s", "median [ms]", 1e3),
    ("min_s", "min [ms]", 1e3),
    ("max_s", "max [ms]", 1e3),
    ("repeats", "runs [-]", 1.0),
    ("first_call_s", "first call [ms]", 1e3),
)
#: The headline table: (header, where the default value is, key, display scale, distribution key).

def stability_blocks(st: dict[str, Any]) -> list[Block]:
    B: list[Block] = [Paragraph(f"Reference gains stable over the whole sweep: {fmt(st['all_stable'])}; LQR schedule: "
                            f"{fmt(st['lqr_all_stable'])}. Spectral radius = largest closed-loop |z|; ζ and ω_n are "
                            "those of the least-damped mode (tsa_topp.analysis.testbed.stability.least_damped: the one that rings; "
                            "the largest-|z| pole is real and slow, ζ = 1); gain margin as a factor. The linear loop "
                            "has no draws (nothing drawn changes it). n/a: a margin that does not exist (no "
                            "crossover).")]
    rows = []
    for i, x in enumerate(st["X0_m"]):
        rows.append([fmt(x, 1e3), fmt(st["stable"][i]), fmt(st["spectral_radius"][i]),
                     fmt(st["damping_ratio_least"][i]), fmt(st["wn_least_rad_s"][i]), fmt(st["gain_margin"][i]),
                     fmt(st["phase_margin_deg"][i]), fmt(st["lqr_stable"][i]), fmt(st["lqr_damping_ratio_least"][i])])
    B.append(Table(["X₀ [mm]", "stable", "spectral radius [-]", "least-damped ζ [-]", "least-damped ω_n [rad/s]",
                     "gain margin [-]", "phase margin [deg]", "LQR stable", "LQR least-damped ζ [-]"], rows))
    B.append(Paragraph("Sensitivity to the unknown string damping (docs/testbed.md): the reference gains over the "
                   "same grid with the plant's damping ratio scaled, all else as configured; first unstable X₀ "
                   "n/a: stable at every point."))
    B.append(Table(["damping ratio [-]", "stable over the stroke", "unstable points [-]",
                     "first unstable X₀ [mm]", "max spectral radius [-]", "min least-damped ζ [-]"],
                    [[fmt(r["damping_ratio"]), fmt(r["all_stable"]), fmt(r["unstable_points"]),
                      fmt(r["first_unstable_X0_m"], 1e3), fmt(r["max_spectral_radius"]),
                      fmt(r["min_damping_ratio_least"])] for r in st["damping_sensitivity"]]))
    return B


def actual_cell(m: dict[str, Any] | None) -> str:
    """A move record's actual t_f: 'median [p5–p95]' with censored quantiles marked, and how many
    draws did not settle; '-' where the move was not tracked."""
    if m is None:
        return "-"
    cell = spread_text(m["settling_time_s"], m["spread"]["settling_time_s"], 1e3, m["settling_bounds"])
    if not m["settled"]:
        cell += f" ({m['draws'] - m['settled_draws']}/{m['draws']} not settled, {m['stuck_draws']} stuck)"
    return cell


def moves_blocks(res: dict[str, Any]) -> list[Block]:
    """Planned and actual t_f of every move, per planner."""
    names = list(res["plans"])
    rows = []
    for i, (a, b) in enumerate(res["meta"]["sequence_mm"]):
        cells = [f"{a:g}→{b:g}", fmt(res["reference"]["tf_star_s"][i], 1e3)]
        for n in names:
            r = res["plans"][n][i]
            cells.append("failed" if "error" in r else fmt(r["tf_s"], 1e3) + ("" if r["feasible"] else " (infeasible)"))
        rows.append(cells)
    B = [Paragraph("Calculated t_f of every plan ('failed': the planner's own error, listed under Problems)."),
         Table(["move [mm]", "t_f* [ms]"] + [f"{n} t_f [ms]" for n in names], rows)]
    for tracking, label, tag in ((res["tracking"], "reference gains", ""),
                                 ((res.get(LQR_KEY) or {}).get("tracking"), "LQR gain schedule", ", LQR")):
        if not tracking:
            continue
        B.append(Paragraph(f"Actual t_f under the {label} (tracked settling time from the start of the move), "
                       f"{over(res)}; '(k/R not settled, s stuck)': k draws outside the band at the end of the "
                       "record, s of them at rest there (held by friction), counted at the record's length; "
                       f"{MARKS}; '-': not tracked."))
        rows = [[f"{a:g}→{b:g}"] + [actual_cell(tracking[n][i]) for n in names]
                for i, (a, b) in enumerate(res["meta"]["sequence_mm"])]
        B.append(Table(["move [mm]"] + [f"{n} actual t_f{tag} [ms]" for n in names], rows))
    return B



def longest_blocks(table: dict[str, Any]) -> list[Block]:
    """The per-planner table on the longest move for one controller, and how unsettled records end."""
    rows = [[name, row.get("source", "failed")] + [row_cell(row, k, sc) for k, _, sc in LONGEST_COLUMNS]
            for name, row in table.items()]
    B = [Table(["planner", "source"] + [h for _, h, _ in LONGEST_COLUMNS], rows)]
    if not_settled(table):
        B.append(Bullets(not_settled(table)))
    return B



def kappa_table(kappa: dict[str, Any]) -> Table:
    rows = []
    for n, e in kappa.items():
        held = e.get("held") or {}
        draws = e.get("draws") or 0
        rows.append([n, fmt(e["smooth"]), kappa_t_text(e), kinds(e.get("kappa_t_kinds")),
                     fraction(None if "kappa_t" not in held else round(held["kappa_t"] * draws), draws),
                     spread_text(e.get("kappa_P_tracked"), e.get("kappa_P_interval")),
                     fraction(None if "kappa_P" not in held else round(held["kappa_P"] * draws), draws)]
                    + [fmt(e.get(k), sc) for k, _, sc in KAPPA_COLUMNS]
                    + [fraction(e.get("settled_reference"), e.get("move_draws")),
                       fraction(e.get("settled"), e.get("move_draws"))])
    return Table(["planner", "smooth", "κ_t tracked (E18) [-]", "κ_t draws exact/lower/upper/undefined",
                   "κ_t > 1 on draws", "κ_P tracked (E19) [-]", "κ_P > 1 on draws"]
                  + [h for _, h, _ in KAPPA_COLUMNS] + ["bang-bang settled [move-draws]", "settled [move-draws]"], rows)


def longest_markdown(table: dict[str, Any]) -> str:
    """The report's longest-move table of one controller (``results["table_longest"]`` or
    ``results["lqr_schedule"]["table_longest"]``) as Markdown, with how unsettled records end."""
    return render_markdown(longest_blocks(table))


def kappa_markdown(kappa: dict[str, Any]) -> str:
    """The report's κ_t / κ_P table of one controller (``results["kappa"]`` or
    ``results["lqr_schedule"]["kappa"]``) as Markdown."""
    return render_markdown([kappa_table(kappa)])
