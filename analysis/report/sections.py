"""What the report says, in order: the blocks that :mod:`.writer` renders as Markdown and HTML.

Order (a reader's, issue 13): the headline table and the tracking figure first; then the rig, the
facts it meets on this machine and how it was calibrated; the comparison over every admissible rig
and under model error with its figure; the ablation and what drives the string slack; each detailed
section with its own figure beside it; parameters and provenance last. Every number printed comes
from ``results.json`` (:func:`fmt` only scales units and rounds); a tracked number is printed as
its median over the draws with its p5–p95 interval (:func:`spread_text`), and R beside it.
"""
from __future__ import annotations

import math
from typing import Any

from .claims import CLAIMS, QUANTITIES, SLACK_ABLATIONS
from .experiment import KNEE_TOLERANCE, LQR_KEY, REFERENCE_PLANNER, fact_problems

__all__ = ["blocks", "fmt", "spread_text", "kappa_t_text", "render_markdown", "longest_markdown", "kappa_markdown",
           "HEADLINE_COLUMNS", "LONGEST_COLUMNS", "KAPPA_COLUMNS", "PLAN_TIME_COLUMNS", "SECTION_FIGURES",
           "HEADLINE_TITLE", "PROVENANCE_TITLE", "PAIR_TITLE", "PAIR_COLUMNS", "PAIR_KAPPA_COLUMNS",
           "ABLATION_TITLE", "FACTS_TITLE"]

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
HEADLINE_TITLE = "Headline: bang-bang against smooth plans on the default rig"
PROVENANCE_TITLE = "Parameters and provenance"
ABLATION_TITLE = "Ablation: one part of the default rig changed at a time"
FACTS_TITLE = "The rig: calibrated against the four rig facts"
#: Which figure sits in which section (stem -> section title); the headline one comes first.
SECTION_FIGURES = {
    "fig1_tracking": HEADLINE_TITLE,
    "fig2_distributions": "Over every admissible rig and under model error",
    "fig3_sequence": "Every move of the sequence",
    "fig4_torque_power": "Results on the longest move, reference gains",
    "fig5_phase_plane": "Phase plane and time scaling",
    "fig6_time_scaling": "Phase plane and time scaling",
    "fig7_stability": "Linearized stability over the stroke",
    "fig8_pareto": "Smoothness against time (Pareto sweep on the longest move)",
    "fig9_plan_time": "Plan times on the longest move",
    "fig10_pair": "The antagonistic pair tracked on the testbed",
}
#: Title of the pair's section; its per-move table: (json key, header with unit, display scale).
PAIR_TITLE = "The antagonistic pair tracked on the testbed"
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
_PARAM_ROWS = (  # (field, symbol, display scale, unit)
    ("length", "L", 1e3, "mm"), ("radius", "r", 1e3, "mm"), ("mass", "m", 1.0, "kg"),
    ("inertia", "I", 1e7, "g·cm²"), ("motor_coulomb", "τ_c", 1e3, "mN·m"),
    ("motor_viscous", "b_θ", 1e6, "µN·m·s/rad"), ("payload_coulomb", "F_c", 1.0, "N"),
    ("payload_viscous", "b_X", 1.0, "N·s/m"), ("k_radial", "K_r*", 1e-3, "(E10, ×10³)"),
    ("k_axial", "K_L*", 1e-3, "(E10, ×10³)"), ("gravity", "g", 1.0, "m/s²"),
)


def fmt(value: Any, scale: float = 1.0) -> str:
    """A table cell: four significant digits of value × scale, ``n/a`` for a missing value."""
    if value is None or isinstance(value, str):
        return "n/a"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int) and scale == 1.0:
        return str(value)
    v = float(value) * scale
    return f"{v:.4g}" if math.isfinite(v) else "n/a"


def render_markdown(blocks: list[tuple]) -> str:
    """The blocks as GitHub-flavoured Markdown."""
    out = []
    for b in blocks:
        if b[0] == "h":
            out.append("#" * b[1] + " " + b[2])
        elif b[0] == "p":
            out.append(b[1])
        elif b[0] == "table":
            out.append("| " + " | ".join(b[1]) + " |")
            out.append("|" + "---|" * len(b[1]))
            out += ["| " + " | ".join(c.replace("|", "/") for c in row) + " |" for row in b[2]]
        elif b[0] == "fig":
            out.append(f"![{b[2]}]({b[1]})\n\n*{b[2]}*")
        elif b[0] == "list":
            out += [f"- {item}" for item in b[1]]
        out.append("")
    return "\n".join(out)


def _table(headers: list[str], rows: list[list[str]]) -> tuple:
    return ("table", headers, rows)


# --- tracked numbers over the draws ----------------------------------------------------------------
def spread_text(value: Any, interval: Any = None, scale: float = 1.0, bounds: Any = None, sign: str = "") -> str:
    """A tracked number as 'median [p5–p95]' in display units.

    ``bounds`` (three booleans: p5, median, p95) puts '≥' before a quantile that reads a draw whose
    move did not settle (its settling time is censored at the record: at least that); ``sign`` goes
    before all three (κ_t bounds: '≥' lower, '≤' upper). 'n/a' without a value."""
    if value is None or isinstance(value, str):
        return "n/a"
    b = list(bounds or (False, False, False))

    def one(v: Any, i: int) -> str:
        return ("≥" if b[i] else sign) + fmt(v, scale)

    text = one(value, 1)
    if interval and interval[0] is not None and interval[1] is not None:
        text += f" [{one(interval[0], 0)}–{one(interval[1], 2)}]"
    return text


_KAPPA_SIGN = {"exact": "", "lower": "≥", "upper": "≤"}


def kappa_t_text(entry: dict[str, Any] | None) -> str:
    """Tracked κ_t of a κ entry: its median and interval over the draws, '≥' / '≤' where the draws'
    values are bounds one way (``kappa_t_kind``), 'n/a' where they bound nothing ("mixed")."""
    e = entry or {}
    kind = e.get("kappa_t_kind")
    if e.get("kappa_t_tracked") is None or kind not in _KAPPA_SIGN:
        return "n/a"
    return spread_text(e["kappa_t_tracked"], e.get("kappa_t_interval"), sign=_KAPPA_SIGN[kind])


def _over(res: dict[str, Any]) -> str:
    """How every spread reads: 'median [p5–p95] over R draws (seed s)'."""
    d = res["meta"].get("draws") or {}
    return f"median [p5–p95] over {d.get('count')} draws (seed {d.get('seed')})"


#: What the marks in a tracked cell mean (printed where they can appear).
MARKS = ("≥: a lower bound — the quantile reads a draw whose move did not settle within its record (its "
         "settling time is at least the record), or κ_t over draws on which only bang-bang moves did not settle "
         "(≤: only the smooth planner's)")
#: Why a tracked cell can be n/a.
NA_TRACKED = ("n/a: no tracked value — where the plant left its valid range the row's values are the plan's and "
              "it has no actual t_f, overshoot or slack; κ_t is n/a where the draws' values bound nothing (a draw "
              "on which moves of both planners did not settle, or bounds both ways)")


def _draws_text(res: dict[str, Any]) -> str:
    d = res["meta"].get("draws") or {}
    if not d:
        return ""
    return (f"Each tracked number is its {_over(res)}: R = {d['count']} realizations of what no rig controls "
            f"(sensor noise of {fmt(d['encoder_noise'])} counts on both encoders, a start offset within "
            f"±{fmt(d['start_offset'], 1e6)} µm, last-bit jitter {fmt(d['jitter'])} on the gains and τ*; "
            "tsa_topp.analysis.testbed.draws), the same draws for every planner.")


def _tracking_mode(res: dict[str, Any]) -> str:
    """How the sequence was tracked and how long each record is."""
    return ("Each planner's sequence is tracked as one continuous run per draw (tsa_topp.analysis.testbed.draws."
            "track_chains): a move starts where the plant ended the previous one, nothing is reset; a move the "
            "planner failed on breaks the chain, which restarts from rest. Move i's record lasts the slowest plan "
            f"of that move plus {fmt(res['meta']['hold_s'])} s, the same for every planner (so RMS power and "
            f"∫|τ θ̇| dt are over the same window). {_draws_text(res)}")


def _unsettled(row: dict[str, Any]) -> str:
    """' (k/R not settled)' for a tracked record with draws that did not settle, else ''."""
    if row.get("settled", True) or "draws" not in row:
        return ""
    return f" ({row['draws'] - row['settled_draws']}/{row['draws']} not settled)"


def _not_settled(table: dict[str, Any]) -> list[str]:
    """The longest-move rows (``table``: one controller's) with draws that did not settle, with how
    those records end."""
    out = []
    for name, r in table.items():
        if r.get("source") == "tracked" and not r.get("settled", True):
            k, R = r["draws"] - r["settled_draws"], r["draws"]
            how = ("every one at rest outside the band (held by friction: a longer record does not settle it)"
                   if r["stuck"] else f"{r['stuck_draws']} of them at rest outside the band, the others still moving")
            out.append(f"{name}: not settled on {k} of {R} draws, {how}; actual t_f counts them at the record's "
                       f"length (censored); median end error {fmt(r['end_error_m'], 1e6)} µm, band {fmt(r['band_m'], 1e6)} µm")
    return out


def _stability_blocks(st: dict[str, Any]) -> list[tuple]:
    B: list[tuple] = [("p", f"Reference gains stable over the whole sweep: {fmt(st['all_stable'])}; LQR schedule: "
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
    B.append(_table(["X₀ [mm]", "stable", "spectral radius [-]", "least-damped ζ [-]", "least-damped ω_n [rad/s]",
                     "gain margin [-]", "phase margin [deg]", "LQR stable", "LQR least-damped ζ [-]"], rows))
    B.append(("p", "Sensitivity to the unknown string damping (docs/testbed.md): the reference gains over the "
                   "same grid with the plant's damping ratio scaled, all else as configured; first unstable X₀ "
                   "n/a: stable at every point."))
    B.append(_table(["damping ratio [-]", "stable over the stroke", "unstable points [-]",
                     "first unstable X₀ [mm]", "max spectral radius [-]", "min least-damped ζ [-]"],
                    [[fmt(r["damping_ratio"]), fmt(r["all_stable"]), fmt(r["unstable_points"]),
                      fmt(r["first_unstable_X0_m"], 1e3), fmt(r["max_spectral_radius"]),
                      fmt(r["min_damping_ratio_least"])] for r in st["damping_sensitivity"]]))
    return B


def _actual_cell(m: dict[str, Any] | None) -> str:
    """A move record's actual t_f: 'median [p5–p95]' with censored quantiles marked, and how many
    draws did not settle; '-' where the move was not tracked."""
    if m is None:
        return "-"
    cell = spread_text(m["settling_time_s"], m["spread"]["settling_time_s"], 1e3, m["settling_bounds"])
    if not m["settled"]:
        cell += f" ({m['draws'] - m['settled_draws']}/{m['draws']} not settled, {m['stuck_draws']} stuck)"
    return cell


def _moves_blocks(res: dict[str, Any]) -> list[tuple]:
    """Planned and actual t_f of every move, per planner."""
    names = list(res["plans"])
    rows = []
    for i, (a, b) in enumerate(res["meta"]["sequence_mm"]):
        cells = [f"{a:g}→{b:g}", fmt(res["reference"]["tf_star_s"][i], 1e3)]
        for n in names:
            r = res["plans"][n][i]
            cells.append("failed" if "error" in r else fmt(r["tf_s"], 1e3) + ("" if r["feasible"] else " (infeasible)"))
        rows.append(cells)
    B = [("p", "Calculated t_f of every plan ('failed': the planner's own error, listed under Problems)."),
         _table(["move [mm]", "t_f* [ms]"] + [f"{n} t_f [ms]" for n in names], rows)]
    for tracking, label, tag in ((res["tracking"], "reference gains", ""),
                                 ((res.get(LQR_KEY) or {}).get("tracking"), "LQR gain schedule", ", LQR")):
        if not tracking:
            continue
        B.append(("p", f"Actual t_f under the {label} (tracked settling time from the start of the move), "
                       f"{_over(res)}; '(k/R not settled, s stuck)': k draws outside the band at the end of the "
                       "record, s of them at rest there (held by friction), counted at the record's length; "
                       f"{MARKS}; '-': not tracked."))
        rows = [[f"{a:g}→{b:g}"] + [_actual_cell(tracking[n][i]) for n in names]
                for i, (a, b) in enumerate(res["meta"]["sequence_mm"])]
        B.append(_table(["move [mm]"] + [f"{n} actual t_f{tag} [ms]" for n in names], rows))
    return B


def _row_cell(row: dict[str, Any], key: str, scale: float) -> str:
    """A longest-move table cell: the plan's or a tracked spread (with censored marks on actual t_f)."""
    spread = (row.get("spread") or {}).get(key)
    if spread is None:
        return fmt(row.get(key), scale)
    bounds = row.get("settling_bounds") if key == "tf_actual_s" else None
    return spread_text(row.get(key), spread, scale, bounds) + (_unsettled(row) if key == "tf_actual_s" else "")


def _longest_blocks(table: dict[str, Any]) -> list[tuple]:
    """The per-planner table on the longest move for one controller, and how unsettled records end."""
    rows = [[name, row.get("source", "failed")] + [_row_cell(row, k, sc) for k, _, sc in LONGEST_COLUMNS]
            for name, row in table.items()]
    B = [_table(["planner", "source"] + [h for _, h, _ in LONGEST_COLUMNS], rows)]
    if _not_settled(table):
        B.append(("list", _not_settled(table)))
    return B


def _fraction(k: Any, n: Any) -> str:
    return "n/a" if k is None or not n else f"{k}/{n}"


def _kinds(k: dict[str, int] | None) -> str:
    return "n/a" if not k else "/".join(str(k.get(c, 0)) for c in ("exact", "lower", "upper", "undefined"))


def _kappa_table(kappa: dict[str, Any]) -> tuple:
    rows = []
    for n, e in kappa.items():
        held = e.get("held") or {}
        draws = e.get("draws") or 0
        rows.append([n, fmt(e["smooth"]), kappa_t_text(e), _kinds(e.get("kappa_t_kinds")),
                     _fraction(None if "kappa_t" not in held else round(held["kappa_t"] * draws), draws),
                     spread_text(e.get("kappa_P_tracked"), e.get("kappa_P_interval")),
                     _fraction(None if "kappa_P" not in held else round(held["kappa_P"] * draws), draws)]
                    + [fmt(e.get(k), sc) for k, _, sc in KAPPA_COLUMNS]
                    + [_fraction(e.get("settled_reference"), e.get("move_draws")),
                       _fraction(e.get("settled"), e.get("move_draws"))])
    return _table(["planner", "smooth", "κ_t tracked (E18) [-]", "κ_t draws exact/lower/upper/undefined",
                   "κ_t > 1 on draws", "κ_P tracked (E19) [-]", "κ_P > 1 on draws"]
                  + [h for _, h, _ in KAPPA_COLUMNS] + ["bang-bang settled [move-draws]", "settled [move-draws]"], rows)


def longest_markdown(table: dict[str, Any]) -> str:
    """The report's longest-move table of one controller (``results["table_longest"]`` or
    ``results["lqr_schedule"]["table_longest"]``) as Markdown, with how unsettled records end."""
    return render_markdown(_longest_blocks(table))


def kappa_markdown(kappa: dict[str, Any]) -> str:
    """The report's κ_t / κ_P table of one controller (``results["kappa"]`` or
    ``results["lqr_schedule"]["kappa"]``) as Markdown."""
    return render_markdown([_kappa_table(kappa)])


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
    return _row_cell(row, key, scale)


def _headline_table(res: dict[str, Any]) -> tuple:
    rows = []
    for name, row in res["table_longest"].items():
        rows.append([name + (" (bang-bang)" if name == REFERENCE_PLANNER else "")]
                    + [_headline_cell(res, name, row, where, key, scale) for _, where, key, scale, _ in HEADLINE_COLUMNS])
    return _table(["planner"] + [h for h, *_ in HEADLINE_COLUMNS], rows)


def _admissible_range_table(res: dict[str, Any]) -> tuple:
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
    return _table(["planner"] + [h for h, *_ in HEADLINE_COLUMNS[1:]], rows)


def _word(better: bool) -> str:
    return "yes" if better else "no"


def _held_text(counts: dict[str, list[int]] | None, draws: dict[str, Any] | None) -> str:
    """'settles sooner yes (16/16 draws); …' for the default rig: on the medians, and per draw."""
    parts = []
    for claim, *_ in CLAIMS:
        c, d = (counts or {}).get(claim), (draws or {}).get(claim)
        verdict = "n/a" if not c or not c[1] else _word(bool(c[0]))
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
        text = (f"{n} against bang-bang on the default rig, {_over(res)}: calculated t_f {fmt(r['tf_over_star'])} × "
                f"t_f*; on 5→30 mm overshoot {_row_cell(r, 'overshoot_pct', 1.0)} % (bang-bang "
                f"{_row_cell(bb, 'overshoot_pct', 1.0)} %), slack {_row_cell(r, 'slack_time_s', 1e3)} ms "
                f"({_row_cell(bb, 'slack_time_s', 1e3)} ms), min tension {_row_cell(r, 'tension_min_N', 1.0)} N "
                f"({_row_cell(bb, 'tension_min_N', 1.0)} N); over the sequence κ_t = {kappa_t_text(k)}, "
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


def _headline(res: dict[str, Any], figures: dict[str, dict[str, str]]) -> list[tuple]:
    rig = (res.get("meta") or {}).get("rig") or {}
    adm = res.get("admissible") or {}
    B: list[tuple] = [("h", 2, HEADLINE_TITLE)]
    B.append(("p", "Per planner: 5→30 mm (calculated and actual t_f, overshoot, minimum tension, slack, RMS power) and "
                   f"the whole sequence (κ_t E18 and κ_P E19 against {REFERENCE_PLANNER}), tracked at 1 kHz on the "
                   f"default rig ({_rig_text(rig)}). Tracked cells: {_over(res)}; the figure shows draw 0. "
                   f"'(k/R not settled)': draws whose move did not settle, counted at the record's length. {MARKS}. "
                   f"ref.: the reference of κ. 'failed': the planner failed on the move. {NA_TRACKED}."))
    B.append(_headline_table(res))
    B += _figure_blocks(figures, HEADLINE_TITLE)
    B.append(("list", _summary_items(res)))
    if adm.get("available"):
        cal = adm.get("draws") or {}
        text = (f"The same quantities over the {adm['count']} admissible rigs (configurations of the rig's unknowns "
                "that meet all four rig facts, below): min–max of each rig's median over its "
                f"{cal.get('count', 'n/a')} draws (the stored calibration)")
        if not adm.get("same_sequence", True):
            text += "; κ over the calibration's full sequence, which is not this report's"
        B.append(("p", text + ". n/a: no admissible rig holds a value for it (the calibration did not judge the "
                               "planner)."))
        B.append(_admissible_range_table(res))
    else:
        B.append(("p", "No admissible-set range: " + adm.get("reason", "the admissible set was not read") + "."))
    return B


def _rig_text(rig: dict[str, Any]) -> str:
    if not rig:
        return "n/a"
    return (f"gain reading {rig['units']}, {rig['estimator']}, string damping ζ_s = {fmt(rig['damping_ratio'])}, "
            f"stiffness ×{fmt(rig['stiffness_scale'])}, Coulomb friction ×{fmt(rig['coulomb_scale'])}, stiction "
            f"ratio {fmt(rig['stiction_ratio'])}, reaction torque from the {rig['reaction']}")


def _figure_blocks(figures: dict[str, dict[str, str]], section: str) -> list[tuple]:
    return [("fig", f["png"], f"{f['caption']} ({f['png']}, {f['svg']})")
            for stem, f in figures.items() if SECTION_FIGURES.get(stem) == section]


# --- the rig, its facts, the admissible set, model error, ablation --------------------------------
def _facts_blocks(res: dict[str, Any]) -> list[tuple]:
    """The default rig's facts as judged by this run, on this machine."""
    f = res.get("facts") or {}
    if not f:
        return [("p", "The default rig's facts were not judged in this run (part facts not run).")]
    v = f["verdicts"]
    state = {True: "holds", False: "FAILS", None: "not judged"}
    rows = []
    for name, rec in v.items():
        room = ("n/a" if rec["margin"] is None else fmt(rec["margin"]) + " in |z|" if name == "F1"
                else f"{fmt(100 * rec['margin'])} % of the limit")
        rows.append([name, state[rec["pass"]], room, rec["text"] or "n/a"])
    verdict = "admissible" if f["admissible"] else f"not admissible: {f['fails']} fails (listed under Problems)"
    return [("p", f"The default rig's facts judged by this run on this machine (tsa_topp.analysis.testbed.facts.check, as "
                  f"`tsa-topp facts`): over {f['draws']} draws (seed {f['seed']}), F4 over this report's planners "
                  f"({', '.join(f['planners'])}) and sequence; a fact holds only on every draw with "
                  f"{fmt(100 * f['required_margin']['F2-F4'])} % of its limit to spare (F1: worst |z| ≤ "
                  f"{fmt(f['required_margin']['F1'])}). Verdict: {verdict}. 'not judged', n/a: the check stops at "
                  "the first fact that fails."),
            _table(["fact", "verdict", "room left", "detail"], rows)]


def _rig_blocks(res: dict[str, Any]) -> list[tuple]:
    adm = res.get("admissible") or {}
    B: list[tuple] = [("h", 2, FACTS_TITLE)]
    B.append(("p", "The simulated testbed's unknowns — the reading of the E17 gain units, the firmware's estimator, "
                   "the string damping ζ_s, the string stiffness scale, the Coulomb friction scale and the stiction "
                   "ratio — are judged on four facts about the source's rig only, never on the planners' comparison: "
                   "F1 the reference loop is stable over the stroke, F2 it does not chatter (RMS torque change < 2 mN·m, "
                   "no saturated sample) on a slow plan and while holding, F3 it tracks the slow plan within 0.2 mm, "
                   "F4 every move of the reference sequence planned by every registered planner settles (F4-bound: "
                   "before any simulation, the friction dead band fits in every move's settling band). "
                   "docs/testbed.md §6 gives the tables."))
    B += _facts_blocks(res)
    if not adm.get("available"):
        B.append(("p", "Admissible set: not shown — " + adm.get("reason", "not run") + "."))
        return B
    src = adm["source"]
    cal = adm.get("draws") or {}
    B.append(("p", f"Admissible: {adm['count']} of {adm['total']} configurations (each judged over "
                   f"{cal.get('count', 'n/a')} draws). First fact failed by the others: "
                   + ", ".join(f"{f} {c}" for f, c in adm["fails"].items())
                   + f". Default chosen by the rule: {adm['rule']} Default: {adm['default']}. Data: "
                   f"{src.get('command')} on {src.get('generated_utc')}, {fmt(src.get('runtime_s'))} s on "
                   f"{src.get('workers')} workers (results.json key admissible)."))
    if adm.get("notes"):
        B.append(("list", adm["notes"]))
    return B


def _distribution_table(res: dict[str, Any]) -> tuple:
    adm = (res.get("admissible") or {}).get("distribution") or {}
    me = (res.get("model_error") or {}).get("distribution") or {}
    names = list(dict.fromkeys(list(adm) + list(me)))
    rows = []
    for name in names:
        for key, _, label, scale in QUANTITIES:
            a, m = adm.get(name, {}).get(key), me.get(name, {}).get(key)
            if a is None and m is None:
                continue
            d = (m or a)["default"]         # this report's own run of the default rig (medians)
            cells = [name, label, fmt(d, scale)]
            for e in (a, m):
                cells += ([fmt(e["min"], scale), fmt(e["median"], scale), fmt(e["max"], scale),
                           f"{e['n']}/{e['of']}" + (f" (+{e['bounds']} bounds)" if e.get("bounds") else "")]
                          if e else ["n/a"] * 4)
            rows.append(cells)
    return _table(["planner", "quantity", "default", "admissible min", "admissible median", "admissible max",
                   "admissible n", "model error min", "model error median", "model error max", "model error n"], rows)


def _claims_table(res: dict[str, Any]) -> tuple:
    adm = (res.get("admissible") or {}).get("claims") or {}
    me = (res.get("model_error") or {}).get("claims") or {}
    dflt = res.get("claims_default") or {}
    draws = res.get("claims_default_draws") or {}
    rows = []
    for name in dict.fromkeys(list(dflt) + list(adm) + list(me)):
        for claim, *_, text in CLAIMS:
            a, m, d = adm.get(name, {}).get(claim), me.get(name, {}).get(claim), dflt.get(name, {}).get(claim)
            per = draws.get(name, {}).get(claim)
            rows.append([name, text, "n/a" if not d or not d[1] else _word(bool(d[0])),
                         "n/a" if not per else f"{per[0]}/{per[1]}",
                         "n/a" if not a else f"{a[0]}/{a[1]}", "n/a" if not m else f"{m[0]}/{m[1]}"])
    return _table(["planner", "claim (against bang-bang)", "default rig (medians)", "default rig: draws held",
                   "admissible rigs", "model-error plants"], rows)


def _spread_blocks(res: dict[str, Any], figures: dict[str, dict[str, str]]) -> list[tuple]:
    title = "Over every admissible rig and under model error"
    me = res.get("model_error") or {}
    B: list[tuple] = [("h", 2, title)]
    text = ("Each quantity on the default rig (its median over the draws), then the min / median / max of the "
            "configurations' medians over (a) every admissible configuration (from the stored calibration: the same "
            "chained runs and record lengths as this report) and (b) the model-error plants")
    if me:
        text += (f": {me['plants']} plants drawn with seed {me['seed']}, each over {me.get('realizations')} draws, each "
                 "parameter uniformly within ± " + ", ".join(f"{k} {fmt(100 * v)} %" for k, v in me["spreads"].items())
                 + " around the default rig, while the planner, the controller and the estimator keep the nominal "
                 f"model; every move of every compared planner settled on every draw on {me['settled_all']} of them")
    text += (". n: configurations where the value is defined / compared; '+k bounds': configurations left out of "
             "min/median/max because their median is a bound (κ_t where draws had unsettled moves, an actual t_f "
             "whose median draw did not settle). n/a: not computed there (only the bang-bang and smooth planners "
             "are tracked under model error; the calibration holds only the planners it judged), or no "
             "configuration defines it.")
    B.append(("p", text))
    B.append(_distribution_table(res))
    B += _figure_blocks(figures, title)
    R = (res["meta"].get("draws") or {}).get("count")
    B.append(("p", "Where each published claim holds (strict comparisons with bang-bang's value on the same "
                   "configuration): a claim holds on a configuration when it holds on its medians over the draws; "
                   f"on the default rig the next column says on how many of its {R} draws it holds (each draw "
                   "against bang-bang's same draw; κ_t > 1 counts where the draw's κ_t is exact or a lower bound). "
                   "k/n: held on k of the n configurations where the medians decide it. n/a: not decided — the "
                   "planner's run did not complete, or κ_t's median is a bound pointing the wrong way or bounds "
                   "nothing."))
    B.append(_claims_table(res))
    return B


def _loop_cell(loop: dict[str, Any] | None, key: str, scale: float) -> str:
    if not loop:
        return "n/a"
    bounds = loop.get("settling_bounds") if key == "settling_time_s" else None
    return spread_text(loop.get(key), loop["spread"].get(key), scale, bounds)


def _slack_focus(res: dict[str, Any]) -> tuple[str | None, dict[str, Any]]:
    """The planner the slack finding is told for and the slack ablations that ran (default first)."""
    abl = res.get("ablation") or {}
    name = res.get("ablation_focus")
    runs = {n: a for n, a in abl.items() if n == "default" or n in SLACK_ABLATIONS}
    if name is None or "default" not in runs or not (runs["default"].get("loop") or {}).get(name):
        return None, {}
    return name, runs


def _slacks(loop: dict[str, Any] | None) -> bool | None:
    """Whether the string goes slack on most draws (None without a record)."""
    if not loop:
        return None
    return loop["slack_draws"] * 2 > loop["draws"]


def _slack_finding(res: dict[str, Any]) -> list[str]:
    """What drives the string slack, in sentences built from the ablation's numbers only."""
    name, runs = _slack_focus(res)
    if name is None:
        return []
    i = res["reference"]["longest_index"]
    a, b = res["meta"]["sequence_mm"][i]
    lim = res["meta"]["limits_SI"]
    plan = res["plans"][name][i]
    d = runs["default"]["loop"][name]
    sat = ((res["meta"].get("tracking_setup") or {}).get("plant") or {}).get("max_torque")
    src = res.get("ablation_source") or {}
    out = [f"The source tracked the published smooth plan with its string taut (minimum tension "
           f"{fmt(src.get('tension_min_N'))} N) and its torque within ±{fmt(src.get('torque_abs_max_Nm'), 1e3)} mN·m. "
           f"Here {name} on {a:g}→{b:g} mm, planned with T ≥ {fmt(lim['min_tension'])} N and |τ| ≤ "
           f"{fmt(lim['max_torque'], 1e3)} mN·m (its own torque within [{fmt(plan['torque_min_Nm'], 1e3)}, "
           f"{fmt(plan['torque_max_Nm'], 1e3)}] mN·m), is tracked on the default rig with slack on {d['slack_draws']} "
           f"of {d['draws']} draws (slack {_loop_cell(d, 'slack_time_s', 1e3)} ms), minimum tension "
           f"{_loop_cell(d, 'tension_min_N', 1.0)} N, and a commanded feedback of up to "
           f"{_loop_cell(d, 'feedback_max_Nm', 1e3)} mN·m on top of τ*, which holds the applied torque at the "
           f"±{fmt(sat, 1e3)} mN·m driver saturation for {_loop_cell(d, 'saturated_samples', 1.0)} samples."]
    slack, taut = [], []
    for n, rec in runs.items():
        if n == "default":
            continue
        lp = (rec.get("loop") or {}).get(name)
        if lp is None:
            continue
        what = (f"{SLACK_ABLATIONS[n]} ({n}): slack on {lp['slack_draws']} of {lp['draws']} draws "
                f"({_loop_cell(lp, 'slack_time_s', 1e3)} ms, after t_f {_loop_cell(lp, 'slack_after_tf_s', 1e3)} ms), "
                f"minimum tension {_loop_cell(lp, 'tension_min_N', 1.0)} N, overshoot "
                f"{_loop_cell(lp, 'overshoot_pct', 1.0)} %, {_loop_cell(lp, 'saturated_samples', 1.0)} saturated samples")
        (slack if _slacks(lp) else taut).append((n, what))
    if slack:
        out.append("The string goes slack on most draws with " + "; ".join(w for _, w in slack) + ".")
    if taut:
        out.append("It stays taut on most draws with " + "; ".join(w for _, w in taut) + ".")
    if not _slacks(d):
        cause = [n for n, _ in slack]
        said = []
        if "feedback ×0.5" in cause or "feedforward only" in cause:
            said.append("the E17 feedback is what keeps the string taut: it damps the ringing of the series-elastic "
                        "string while the plan decelerates with its tension at its minimum "
                        f"{fmt(plan['tension_min_N'])} N (the limit T ≥ {fmt(lim['min_tension'])} N), and less of it "
                        "lets the string go slack")
        if "string damping ζ_s 0.4" in cause:
            said.append("the string's own damping does the same: with less of it the string goes slack")
        innocent = [n for n, _ in taut if n in ("no computation delay", "ideal sensors")]
        if innocent:
            said.append(" and ".join({"no computation delay": "the computation delay",
                                      "ideal sensors": "the sensors' noise and quantization"}[n] for n in innocent)
                        + (" is" if len(innocent) == 1 else " are") + " not the cause")
        ff = (runs.get("feedforward only") or {}).get("loop", {}).get(name)
        if d["saturated_samples"] and ff is not None and not ff["saturated_samples"]:
            said.append("the same feedback is what drives the applied torque to the driver's limit: without it no "
                        "sample saturates, and the plan's own torque stays within "
                        f"±{fmt(lim['max_torque'], 1e3)} mN·m")
        if said:
            out.append("So: " + "; ".join(said) + ". The plant is not tuned to remove the disagreement.")
    return out


def _ablation_blocks(res: dict[str, Any]) -> list[tuple]:
    abl = res.get("ablation") or {}
    if not abl:
        return []
    B: list[tuple] = [("h", 2, ABLATION_TITLE)]
    default = abl.get("default")
    same = [n for n, a in abl.items() if n != "default" and default and a["rig"] == default["rig"] and not a["options"]]
    B.append(("p", "The same plans and chained runs as the headline with one change each (the sequence tracked for "
                   f"{REFERENCE_PLANNER} and the smooth planners), every variant over the same draws: "
                   f"{_over(res)}. {MARKS}. 'settled' counts the move-draws that settled, per planner. n/a: the "
                   "planner's run did not complete on every draw (listed under Problems), or κ_t bounds nothing."
                   + (f" Identical to the default rig: {', '.join(same)} (the change is the default's own value)."
                      if same else "")))
    rows = []
    for name, a in abl.items():
        for planner, lo in a["longest"].items():
            k, sp = a["kappa"].get(planner, {}), a["longest_spread"].get(planner, {})
            loop = (a.get("loop") or {}).get(planner) or {}
            rows.append([name, planner,
                         spread_text(lo["settling_time_s"], sp.get("settling_time_s"), 1e3, loop.get("settling_bounds")),
                         spread_text(lo["overshoot_pct"], sp.get("overshoot_pct")),
                         spread_text(lo["tension_min_N"], sp.get("tension_min_N")),
                         spread_text(lo["slack_time_s"], sp.get("slack_time_s"), 1e3),
                         "ref." if planner == REFERENCE_PLANNER else kappa_t_text(
                             {"kappa_t_tracked": k.get("kappa_t"), "kappa_t_interval": a["kappa_spread"][planner]["kappa_t"],
                              "kappa_t_kind": k.get("kappa_t_kind")}),
                         "ref." if planner == REFERENCE_PLANNER else spread_text(
                             k.get("kappa_P"), a["kappa_spread"][planner]["kappa_P"]),
                         f"{a['settled'].get(planner, 0)}/{a['moves'] * a['draws']}"])
    B.append(_table(["variant", "planner", "actual t_f 5→30 [ms]", "overshoot [%]", "min tension [N]", "slack [ms]",
                     "κ_t [-]", "κ_P [-]", "settled"], rows))
    B.append(("list", [f"{n}: {a['change']}" for n, a in abl.items()]))
    name, runs = _slack_focus(res)
    if name is not None:
        i = res["reference"]["longest_index"]
        a, b = res["meta"]["sequence_mm"][i]
        B.append(("h", 3, f"What drives the string slack: {name} on {a:g}→{b:g} mm"))
        B.append(("p", f"The variants that take away or weaken one part of the loop, on {name}'s longest move, "
                       f"{_over(res)}: slack time (over the record, and from the end of the plan on), draws with any "
                       "slack, minimum string tension, the largest feedback the controller commanded on top of τ* "
                       "(|v − τ*|, before the driver's saturation), samples of applied torque at the saturation, "
                       "overshoot. n/a: the planner's run did not complete on every draw."))
        keys = (("slack_time_s", 1e3), ("slack_after_tf_s", 1e3), ("tension_min_N", 1.0), ("feedback_max_Nm", 1e3),
                ("saturated_samples", 1.0), ("overshoot_pct", 1.0))
        rows = []
        for n, rec in runs.items():
            lp = (rec.get("loop") or {}).get(name)
            rows.append([n, "n/a" if lp is None else f"{lp['slack_draws']}/{lp['draws']}"]
                        + [_loop_cell(lp, k, sc) for k, sc in keys])
        B.append(_table(["variant", "draws with slack", "slack [ms]", "slack after t_f [ms]", "min tension [N]",
                         "peak feedback v − τ* [mN·m]", "saturated samples", "overshoot [%]"], rows))
        B.append(("list", _slack_finding(res)))
    return B


# --- the report ------------------------------------------------------------------------------------
def _provenance_blocks(res: dict[str, Any]) -> list[tuple]:
    meta = res["meta"]
    B: list[tuple] = [("h", 2, PROVENANCE_TITLE)]
    seq = ", ".join(f"{a:g}→{b:g}" for a, b in meta["sequence_mm"])
    i = res["reference"]["longest_index"]
    B.append(("p", f"Reference sequence (mm, rest to rest, chained): {seq}. The per-planner tables are for the longest "
                   f"move, {meta['sequence_mm'][i][0]:g}→{meta['sequence_mm'][i][1]:g} mm. Parameters from: "
                   f"{meta['params_source']}."))
    p = meta["params_SI"]
    B.append(_table(["parameter", "value", "unit"], [[sym, fmt(p[f], sc), unit] for f, sym, sc, unit in _PARAM_ROWS]))
    lim = meta["limits_SI"]
    B.append(("p", f"Limits: |τ| ≤ {fmt(lim['max_torque'], 1e3)} mN·m, |θ̇| ≤ {fmt(lim['max_speed'])} rad/s, "
                   f"T ≥ {fmt(lim['min_tension'])} N."))
    B.append(_table(["planner", "smooth", "description"],
                    [[n, fmt(d["smooth"]), d["description"]] for n, d in meta["planners"].items()]))
    setup = meta.get("tracking_setup")
    if setup:
        def kv(d):
            return "; ".join(f"{k} = {v}" for k, v in d.items())

        B.append(("p", f"Simulated testbed (tsa_topp.analysis.testbed.draws.track_chains on the default rig, SI; "
                       f"draw 0's set-up, its noise levels the draws'): gains {setup['gains']}. Plant: "
                       f"{kv(setup['plant'])}. Sensors: {kv(setup['sensors'])}. {_tracking_mode(res)}"))
    lqr_setup = (res.get(LQR_KEY) or {}).get("tracking_setup")
    if lqr_setup:
        B.append(("p", f"Second controller: the {res[LQR_KEY]['controller']}, gains {lqr_setup['gains']}, "
                       "designed on the same plant and run on the same plant and sensors, the same chained "
                       "runs, record lengths and draws; its tables are labelled 'LQR gain schedule' "
                       f"(results.json key {LQR_KEY})."))
    cfg = meta["config"]
    B.append(("p", f"Sizes: plan times over {cfg['repeats']} repeated calls, N ∈ {cfg['n_values']}; Pareto "
                   f"sweeps at {cfg['sweep_factors']} × each planner's default; t_f* from the phase plane "
                   f"at K = {res['reference']['gridpoints']}; {cfg.get('model_error_plants')} model-error plants; "
                   f"{cfg.get('draws')} draws of every tracked run (the facts, the default rig under both "
                   f"controllers, every model-error plant and ablation); run time {fmt(meta.get('runtime_s'))} s."))
    vers = ", ".join(f"{k} {v}" for k, v in meta["versions"].items())
    B.append(("p", f"Versions: {vers}."))
    return B


def _detail_blocks(res: dict[str, Any], figures: dict[str, dict[str, str]]) -> list[tuple]:
    B: list[tuple] = []
    title = "Results on the longest move, reference gains"
    B.append(("h", 2, title))
    B.append(("p", f"t_f* (exact phase-plane bang-bang, K = {res['reference']['gridpoints']}) = "
                   f"{fmt(res['reference']['tf_star_s'][res['reference']['longest_index']], 1e3)} ms. "
                   "Source 'tracked': closed-loop simulation at 1 kHz; 'plan': the planning model along "
                   "the plan, where the simulated plant left its valid range (no actual t_f, overshoot or "
                   "slack then; n/a). Actual t_f is the settling time of tsa_topp.analysis.testbed.metrics from the start of the "
                   "move; '(k/R not settled)' counts the draws whose payload was outside the band at the end of the "
                   "record, counted at the record's length (how they end is listed below the table). Tracked cells: "
                   f"{_over(res)}; {MARKS}."))
    B += _longest_blocks(res["table_longest"])
    B += _figure_blocks(figures, title)

    title = "Every move of the sequence"
    B.append(("h", 2, title))
    B += _moves_blocks(res)
    B += _figure_blocks(figures, title)

    B.append(("h", 2, "Summary ratios over the sequence, reference gains"))
    B.append(("p", f"Against {REFERENCE_PLANNER} (bang-bang). κ_t = mean of t_f,bang-bang / t_f,smooth "
                   "(tracked: actual settling times, E18; planned: calculated t_f). κ_P = ∫|τ_b θ̇_b| dt / "
                   "∫|τ_s θ̇_s| dt summed over the moves (E19). Both are computed per draw over the moves both "
                   f"planners tracked on every draw, then summarized: {_over(res)}. A move that did not settle is "
                   "censored at its record, so that draw's κ_t is a bound (tsa_topp.analysis.testbed.metrics."
                   "kappa_t_bound: a lower bound where only bang-bang moves did not settle, an upper one where only "
                   "the smooth planner's did, undefined where both did); the kinds column counts the draws of each. "
                   f"{MARKS}. κ_t is n/a where the draws' values bound nothing (undefined draws, or bounds both "
                   "ways); 'κ_t > 1 on draws' counts the draws on which it holds (exact or a lower bound above 1). "
                   "The settled columns count the move-draws that settled."))
    B.append(_kappa_table(res["kappa"]))
    lqr = res.get(LQR_KEY) or {}
    if lqr:
        B.append(("h", 2, "Results on the longest move, LQR gain schedule"))
        B.append(("p", "The same plans and columns, tracked under the LQR gain schedule instead of the "
                       "reference gains ('plan' rows and planned columns as above)."))
        B += _longest_blocks(lqr["table_longest"])
        B.append(("h", 2, "Summary ratios over the sequence, LQR gain schedule"))
        B.append(("p", "As above, tracked under the LQR gain schedule (planned columns: the same plans)."))
        B.append(_kappa_table(lqr["kappa"]))

    title = "Phase plane and time scaling"
    if any(SECTION_FIGURES.get(s) == title for s in figures):
        B.append(("h", 2, title))
        B.append(("p", "The plans of the longest move in the phase plane (s, ṡ) with the admissible region and the "
                       "constraint curves, and their time scaling s(t), ṡ(t), s̈(t)."))
        B += _figure_blocks(figures, title)

    title = "Smoothness against time (Pareto sweep on the longest move)"
    B.append(("h", 2, title))
    par = res["pareto"]
    B.append(("p", "Each planner's smoothing option swept around its default; peak jerk from 1 kHz samples "
                   "of Ẍ (tsa_topp.ocp.pareto.jerk_metrics), finite even where Ẍ jumps. Knee: the smoothest "
                   f"swept plan with t_f within {KNEE_TOLERANCE:.0%} of t_f* (n/a: no swept plan is). Plans are "
                   "not tracked here (no draws)."))
    rows = []
    for name, e in par["planners"].items():
        k = e.get("knee")
        rows.append([name, e["option"], fmt(e["default"]), str(len(e["tf_s"]))]
                    + ([fmt(k["value"]), fmt(k["tf_s"], 1e3), fmt(k["jerk_peak_1khz_m_s3"])] if k else ["n/a"] * 3))
    B.append(_table(["planner", "swept option", "default", "plans", "knee value", "knee t_f [ms]",
                     "knee peak jerk [m/s³]"], rows))
    B += _figure_blocks(figures, title)

    title = "Plan times on the longest move"
    B.append(("h", 2, title))
    B.append(("p", "Wall time of one call through the registry (planning plus the planner's own "
                   "verification), default options, repeated runs in one process after a first call that "
                   "is timed apart (it may build and cache a solver). Other processes on the machine "
                   "share its cores; benchmarks/ holds the controlled timing runs. n/a: the planner failed "
                   "(its error in the last column)."))
    rows = [[n] + [fmt(e.get(k), sc) for k, _, sc in PLAN_TIME_COLUMNS] + [e.get("error", "")]
            for n, e in res["plan_times"].items()]
    B.append(_table(["planner"] + [h for _, h, _ in PLAN_TIME_COLUMNS] + ["error"], rows))
    B += _figure_blocks(figures, title)

    title = "Linearized stability over the stroke"
    B.append(("h", 2, title))
    if res["stability"]:
        B += _stability_blocks(res["stability"])
    else:
        B.append(("p", "Not run."))
    B += _figure_blocks(figures, title)
    return B


def _pair_blocks(res: dict[str, Any], figures: dict[str, dict[str, str]]) -> list[tuple]:
    pair = res.get("pair") or {}
    if not pair:
        return []
    moves = ", ".join(f"{a:g}° → {b:g}°" for a, b in pair["moves_deg"])
    B: list[tuple] = [("h", 2, PAIR_TITLE)]
    B.append(("p", f"The reference pair (docs/model.md §6.1) on its reference moves ({moves}), planned by the "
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
    B.append(_table(head, rows))
    if pair["kappa"]:
        B.append(("p", f"Against {pair['smooth']}: κ_t = mean of t_f,bang-bang / t_f,smooth (actual settling times, "
                       "E18), κ_P = ∫|τ θ̇| dt of both motors summed over the moves, bang-bang over smooth (E19)."))
        B.append(_table(["planner"] + [h for _, h, _ in PAIR_KAPPA_COLUMNS],
                        [[n] + [fmt(k[c], s) for c, _, s in PAIR_KAPPA_COLUMNS] for n, k in pair["kappa"].items()]))
    B += _figure_blocks(figures, PAIR_TITLE)
    return B


def blocks(res: dict[str, Any], figures: dict[str, dict[str, str]]) -> list[tuple]:
    """The whole report as blocks, in reading order (module docstring)."""
    meta = res["meta"]
    mode = "quick (reduced sequence and sweeps)" if meta["quick"] else "full"
    B: list[tuple] = [("h", 1, "TSA smooth time-optimal planning: benchmark report"),
                      ("p", f"Generated {meta['generated_utc']} by `{meta['command']}`, mode: {mode}. Every number "
                            "below is in results.json (SI there, display units here); parameters and provenance at the end.")]
    B += _headline(res, figures)
    B += _rig_blocks(res)
    B += _spread_blocks(res, figures)
    B += _ablation_blocks(res)
    B += _detail_blocks(res, figures)
    B += _pair_blocks(res, figures)
    B.append(("h", 2, "Problems met while running"))
    # a fact of the default rig that fails is a problem whether or not the run that wrote it listed it
    problems = res["problems"] + [p for p in fact_problems(res.get("facts") or {}) if p not in res["problems"]]
    B.append(("list", problems or ["none"]))
    B += _provenance_blocks(res)
    return B
