"""What the report says, in order: the blocks that :mod:`.writer` renders as Markdown and HTML.

Order (a reader's, issue 13): the headline table and the tracking figure first; then the rig and how
it was calibrated; the comparison over every admissible rig and under model error with its figure;
the ablation; each detailed section with its own figure beside it; parameters and provenance last.
Every number printed comes from ``results.json`` (:func:`fmt` only scales units and rounds).
"""
from __future__ import annotations

import math
from typing import Any

from .claims import CLAIMS, QUANTITIES
from .experiment import KNEE_TOLERANCE, LQR_KEY, REFERENCE_PLANNER

__all__ = ["blocks", "fmt", "render_markdown", "longest_markdown", "kappa_markdown", "HEADLINE_COLUMNS",
           "LONGEST_COLUMNS", "KAPPA_COLUMNS", "PLAN_TIME_COLUMNS", "SECTION_FIGURES", "HEADLINE_TITLE",
           "PROVENANCE_TITLE", "PAIR_TITLE", "PAIR_COLUMNS", "PAIR_KAPPA_COLUMNS"]

# (json key, header with unit, display scale)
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
KAPPA_COLUMNS = (
    ("kappa_t_tracked", "κ_t tracked (E18) [-]", 1.0),
    ("kappa_t_tracked_settled", "κ_t tracked, settled pairs [-]", 1.0),
    ("settled_pairs", "settled pairs [-]", 1.0),
    ("kappa_P_tracked", "κ_P tracked (E19) [-]", 1.0),
    ("kappa_t_plan", "κ_t planned [-]", 1.0),
    ("kappa_P_plan", "κ_P planned [-]", 1.0),
    ("transitions", "moves [-]", 1.0),
    ("settled_reference", "bang-bang settled [-]", 1.0),
    ("settled", "settled [-]", 1.0),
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


def _tracking_mode(res: dict[str, Any]) -> str:
    """How the sequence was tracked and how long each record is."""
    return ("Each planner's sequence is tracked as one continuous run (tsa_topp.analysis.testbed.simulate.track_sequence): "
            "a move starts where the plant ended the previous one, nothing is reset; a move the planner "
            "failed on breaks the chain, which restarts from rest. Move i's record lasts the slowest plan "
            f"of that move plus {fmt(res['meta']['hold_s'])} s, the same for every planner (so RMS power and "
            "∫|τ θ̇| dt are over the same window).")


def _not_settled(table: dict[str, Any]) -> list[str]:
    """The longest-move rows (``table``: one controller's) without an actual t_f, with how their records end."""
    out = []
    for name, r in table.items():
        if r.get("source") == "tracked" and r["tf_actual_s"] is None:
            how = ("at rest outside the band (held by friction: a longer record does not settle it)"
                   if r["stuck"] else "still moving at the end of the record")
            out.append(f"{name}: not settled, {how}; end error {fmt(r['end_error_m'], 1e6)} µm, "
                       f"band {fmt(r['band_m'], 1e6)} µm")
    return out


def _stability_blocks(st: dict[str, Any]) -> list[tuple]:
    B: list[tuple] = [("p", f"Reference gains stable over the whole sweep: {fmt(st['all_stable'])}; LQR schedule: "
                            f"{fmt(st['lqr_all_stable'])}. Spectral radius = largest closed-loop |z|; ζ and ω_n are "
                            "those of the least-damped mode (tsa_topp.analysis.testbed.stability.least_damped: the one that rings; "
                            "the largest-|z| pole is real and slow, ζ = 1); gain margin as a factor.")]
    rows = []
    for i, x in enumerate(st["X0_m"]):
        rows.append([fmt(x, 1e3), fmt(st["stable"][i]), fmt(st["spectral_radius"][i]),
                     fmt(st["damping_ratio_least"][i]), fmt(st["wn_least_rad_s"][i]), fmt(st["gain_margin"][i]),
                     fmt(st["phase_margin_deg"][i]), fmt(st["lqr_stable"][i]), fmt(st["lqr_damping_ratio_least"][i])])
    B.append(_table(["X₀ [mm]", "stable", "spectral radius [-]", "least-damped ζ [-]", "least-damped ω_n [rad/s]",
                     "gain margin [-]", "phase margin [deg]", "LQR stable", "LQR least-damped ζ [-]"], rows))
    B.append(("p", "Sensitivity to the unknown string damping (docs/testbed.md): the reference gains over the "
                   "same grid with the plant's damping ratio scaled, all else as configured."))
    B.append(_table(["damping ratio [-]", "stable over the stroke", "unstable points [-]",
                     "first unstable X₀ [mm]", "max spectral radius [-]", "min least-damped ζ [-]"],
                    [[fmt(r["damping_ratio"]), fmt(r["all_stable"]), fmt(r["unstable_points"]),
                      fmt(r["first_unstable_X0_m"], 1e3), fmt(r["max_spectral_radius"]),
                      fmt(r["min_damping_ratio_least"])] for r in st["damping_sensitivity"]]))
    return B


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
    B = [_table(["move [mm]", "t_f* [ms]"] + [f"{n} t_f [ms]" for n in names], rows)]
    for tracking, label, tag in ((res["tracking"], "reference gains", ""),
                                 ((res.get(LQR_KEY) or {}).get("tracking"), "LQR gain schedule", ", LQR")):
        if not tracking:
            continue
        B.append(("p", f"Actual t_f under the {label} (tracked settling time from the start of the move); "
                       "'not settled (stuck)': at rest outside the band at the end of the record, "
                       "'not settled (moving)': still moving; '-': not tracked."))
        rows = []
        for i, (a, b) in enumerate(res["meta"]["sequence_mm"]):
            cells = [f"{a:g}→{b:g}"]
            for n in names:
                m = tracking[n][i]
                cells.append("-" if m is None else fmt(m["settling_time_s"], 1e3) if m["settled"]
                             else "not settled (stuck)" if m["stuck"] else "not settled (moving)")
            rows.append(cells)
        B.append(_table(["move [mm]"] + [f"{n} actual t_f{tag} [ms]" for n in names], rows))
    return B


def _longest_blocks(table: dict[str, Any]) -> list[tuple]:
    """The per-planner table on the longest move for one controller, and how unsettled records end."""
    rows = []
    for name, row in table.items():
        cells = [fmt(row.get(k), sc) for k, _, sc in LONGEST_COLUMNS]
        if row.get("source") == "tracked" and row.get("tf_actual_s") is None:
            cells[[k for k, _, _ in LONGEST_COLUMNS].index("tf_actual_s")] = "not settled"
        rows.append([name, row.get("source", "failed")] + cells)
    B = [_table(["planner", "source"] + [h for _, h, _ in LONGEST_COLUMNS], rows)]
    if _not_settled(table):
        B.append(("list", _not_settled(table)))
    return B


def _kappa_table(kappa: dict[str, Any]) -> tuple:
    rows = [[n, fmt(e["smooth"])] + [fmt(e.get(k), sc) for k, _, sc in KAPPA_COLUMNS] for n, e in kappa.items()]
    return _table(["planner", "smooth"] + [h for _, h, _ in KAPPA_COLUMNS], rows)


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
    """" [min–max]" of a distribution entry, or "" when there is none."""
    if not dist or dist.get("min") is None:
        return ""
    return f" [{fmt(dist['min'], scale)}–{fmt(dist['max'], scale)}]"


def _headline_table(res: dict[str, Any]) -> tuple:
    block = res.get("admissible") or {}
    adm = block.get("distribution") or {}
    seq_only = {"kappa_t", "kappa_P"} if not block.get("same_sequence", True) else set()   # κ: over another sequence
    rows = []
    for name, row in res["table_longest"].items():
        cells = [name + (" (bang-bang)" if name == REFERENCE_PLANNER else "")]
        for _, where, key, scale, dkey in HEADLINE_COLUMNS:
            if where == "kappa":
                if name == REFERENCE_PLANNER:
                    cells.append("ref.")
                    continue
                value = (res["kappa"].get(name) or {}).get(key)
            else:
                value = row.get(key)
            cell = fmt(value, scale) if not (key == "tf_actual_s" and row.get("source") == "tracked" and value is None) \
                else "not settled"
            cells.append(cell + (_range(adm.get(name, {}).get(dkey), scale) if dkey and dkey not in seq_only else ""))
        rows.append(cells)
    return _table(["planner"] + [h for h, *_ in HEADLINE_COLUMNS], rows)


def _word(better: bool) -> str:
    return "yes" if better else "no"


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
        text = (f"{n} against bang-bang on the default rig: calculated t_f {fmt(r['tf_over_star'])} × t_f*; on 5→30 mm "
                f"overshoot {fmt(r['overshoot_pct'])} % ({fmt(bb['overshoot_pct'])} %), slack "
                f"{fmt(r['slack_time_s'], 1e3)} ms ({fmt(bb['slack_time_s'], 1e3)} ms), min tension "
                f"{fmt(r['tension_min_N'])} N ({fmt(bb['tension_min_N'])} N); over the sequence "
                f"κ_t = {fmt(k.get('kappa_t_tracked'))}, κ_P = {fmt(k.get('kappa_P_tracked'))}")
        for label, block in (("admissible rigs", adm), ("model-error plants", me)):
            counts = (block.get("claims") or {}).get(n)
            if counts:
                held = "; ".join(f"{c} on {k_}/{n_}" for c, (k_, n_) in counts.items())
                text += f". Claims held on the {label}: {held}"
        items.append(text)
    return items


def _headline(res: dict[str, Any], figures: dict[str, dict[str, str]]) -> list[tuple]:
    rig = (res.get("meta") or {}).get("rig") or {}
    adm = res.get("admissible") or {}
    B: list[tuple] = [("h", 2, HEADLINE_TITLE)]
    where = (f"; in brackets the range over the {adm['count']} admissible rigs (configurations of the rig's "
             "unknowns that meet all four rig facts, below)" if adm.get("available") else
             "; no admissible-set range: " + adm.get("reason", "the admissible set was not read"))
    B.append(("p", "Per planner: 5→30 mm (calculated and actual t_f, overshoot, minimum tension, slack, RMS power) and "
                   f"the whole sequence (κ_t E18 and κ_P E19 against {REFERENCE_PLANNER}), tracked at 1 kHz on the "
                   f"default rig ({_rig_text(rig)}){where}."))
    B.append(_headline_table(res))
    B += _figure_blocks(figures, HEADLINE_TITLE)
    B.append(("list", _summary_items(res)))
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


# --- the rig, the admissible set, model error, ablation -------------------------------------------
def _rig_blocks(res: dict[str, Any]) -> list[tuple]:
    adm = res.get("admissible") or {}
    B: list[tuple] = [("h", 2, "The rig: calibrated against the four rig facts")]
    B.append(("p", "The simulated testbed's unknowns — the reading of the E17 gain units, the firmware's estimator, "
                   "the string damping ζ_s, the string stiffness scale, the Coulomb friction scale and the stiction "
                   "ratio — are judged on four facts about the source's rig only, never on the planners' comparison: "
                   "F1 the reference loop is stable over the stroke, F2 it does not chatter (RMS torque change < 2 mN·m, "
                   "no saturated sample) on a slow plan and while holding, F3 it tracks the slow plan within 0.2 mm, "
                   "F4 every move of the reference sequence planned by every registered planner settles. "
                   "docs/testbed.md §6 gives the tables."))
    if not adm.get("available"):
        B.append(("p", "Admissible set: not shown — " + adm.get("reason", "not run") + "."))
        return B
    src = adm["source"]
    B.append(("p", f"Admissible: {adm['count']} of {adm['total']} configurations. First fact failed by the others: "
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
            d = (m or a)["default"]         # this report's own run of the default rig
            cells = [name, label, fmt(d, scale)]
            for e in (a, m):
                cells += ([fmt(e["min"], scale), fmt(e["median"], scale), fmt(e["max"], scale), f"{e['n']}/{e['of']}"]
                          if e else ["n/a"] * 4)
            rows.append(cells)
    return _table(["planner", "quantity", "default", "admissible min", "admissible median", "admissible max",
                   "admissible n", "model error min", "model error median", "model error max", "model error n"], rows)


def _claims_table(res: dict[str, Any]) -> tuple:
    adm = (res.get("admissible") or {}).get("claims") or {}
    me = (res.get("model_error") or {}).get("claims") or {}
    dflt = res.get("claims_default") or {}
    rows = []
    for name in dict.fromkeys(list(dflt) + list(adm) + list(me)):
        for claim, *_, text in CLAIMS:
            a, m, d = adm.get(name, {}).get(claim), me.get(name, {}).get(claim), dflt.get(name, {}).get(claim)
            rows.append([name, text, "n/a" if not d or not d[1] else _word(bool(d[0])),
                         "n/a" if not a else f"{a[0]}/{a[1]}", "n/a" if not m else f"{m[0]}/{m[1]}"])
    return _table(["planner", "claim (against bang-bang)", "default rig", "admissible rigs", "model-error plants"], rows)


def _spread_blocks(res: dict[str, Any], figures: dict[str, dict[str, str]]) -> list[tuple]:
    title = "Over every admissible rig and under model error"
    me = res.get("model_error") or {}
    B: list[tuple] = [("h", 2, title)]
    text = ("Each quantity on the default rig, then its min / median / max over (a) every admissible configuration "
            "(from the stored calibration: the same chained runs and record lengths as this report) and (b) the "
            "model-error plants")
    if me:
        text += (f": {me['plants']} plants drawn with seed {me['seed']}, each parameter uniformly within ± "
                 + ", ".join(f"{k} {fmt(100 * v)} %" for k, v in me["spreads"].items())
                 + " around the default rig, while the planner, the controller and the estimator keep the nominal "
                 f"model; every move of every compared planner settled on {me['settled_all']} of them")
    text += ". n: configurations where the value is defined (κ_t needs every move of both planners to settle) / compared."
    B.append(("p", text))
    B.append(_distribution_table(res))
    B += _figure_blocks(figures, title)
    B.append(("p", "Where each published claim holds (strict comparisons, bang-bang's value on the same configuration):"))
    B.append(_claims_table(res))
    return B


def _ablation_blocks(res: dict[str, Any]) -> list[tuple]:
    abl = res.get("ablation") or {}
    if not abl:
        return []
    B: list[tuple] = [("h", 2, "Ablation: one part of the default rig changed at a time")]
    B.append(("p", "The same plans and chained runs as the headline with one change each (the sequence tracked for "
                   f"{REFERENCE_PLANNER} and the smooth planners). κ_t is n/a where a move did not settle; 'settled' "
                   "counts the moves that did, per planner."))
    rows = []
    for name, a in abl.items():
        for planner, lo in a["longest"].items():
            k = a["kappa"].get(planner, {})
            rows.append([name, planner, fmt(lo["settling_time_s"], 1e3), fmt(lo["overshoot_pct"]),
                         fmt(lo["tension_min_N"]), fmt(lo["slack_time_s"], 1e3),
                         "ref." if planner == REFERENCE_PLANNER else fmt(k.get("kappa_t")),
                         "ref." if planner == REFERENCE_PLANNER else fmt(k.get("kappa_P")),
                         f"{a['settled'].get(planner, 0)}/{a['moves']}"])
    B.append(_table(["variant", "planner", "actual t_f 5→30 [ms]", "overshoot [%]", "min tension [N]", "slack [ms]",
                     "κ_t [-]", "κ_P [-]", "settled"], rows))
    B.append(("list", [f"{n}: {a['change']}" for n, a in abl.items()]))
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

        B.append(("p", f"Simulated testbed (tsa_topp.analysis.testbed.simulate.track_sequence with the defaults of "
                       f"track, SI): gains {setup['gains']}. Plant: {kv(setup['plant'])}. Sensors: "
                       f"{kv(setup['sensors'])}. {_tracking_mode(res)}"))
    lqr_setup = (res.get(LQR_KEY) or {}).get("tracking_setup")
    if lqr_setup:
        B.append(("p", f"Second controller: the {res[LQR_KEY]['controller']}, gains {lqr_setup['gains']}, "
                       "designed on the same plant and run on the same plant and sensors, the same chained "
                       "runs and record lengths; its tables are labelled 'LQR gain schedule' "
                       f"(results.json key {LQR_KEY})."))
    cfg = meta["config"]
    B.append(("p", f"Sizes: plan times over {cfg['repeats']} repeated calls, N ∈ {cfg['n_values']}; Pareto "
                   f"sweeps at {cfg['sweep_factors']} × each planner's default; t_f* from the phase plane "
                   f"at K = {res['reference']['gridpoints']}; {cfg.get('model_error_plants')} model-error plants; "
                   f"run time {fmt(meta.get('runtime_s'))} s."))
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
                   "slack then). Actual t_f is the settling time of tsa_topp.analysis.testbed.metrics from the start of the "
                   "move; 'not settled' means the payload was outside the band at the end of the record "
                   "(how each record ends is listed below the table)."))
    B += _longest_blocks(res["table_longest"])
    B += _figure_blocks(figures, title)

    title = "Every move of the sequence"
    B.append(("h", 2, title))
    B += _moves_blocks(res)
    B += _figure_blocks(figures, title)

    B.append(("h", 2, "Summary ratios over the sequence, reference gains"))
    B.append(("p", f"Against {REFERENCE_PLANNER} (bang-bang). κ_t = mean of t_f,bang-bang / t_f,smooth "
                   "(tracked: actual settling times, E18; planned: calculated t_f). κ_P = ∫|τ_b θ̇_b| dt / "
                   "∫|τ_s θ̇_s| dt summed over the moves (E19). Tracked κ_t is n/a unless every move of both "
                   "planners settled within the simulated record (the settled columns count them); the 'settled "
                   "pairs' column is E18 over the moves where both did."))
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
                   f"swept plan with t_f within {KNEE_TOLERANCE:.0%} of t_f*."))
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
                   "share its cores; benchmarks/ holds the controlled timing runs."))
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
                   "pair whatever --params gives the single device."))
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
    B.append(("list", res["problems"] or ["none"]))
    B += _provenance_blocks(res)
    return B
