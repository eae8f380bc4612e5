"""``tsa-topp report``: the benchmark report of docs/model.md §5.2 (report.md, report.html, results.json, figures).

:func:`write_report` runs :func:`~tsa_topp.analysis.report.experiment.run_experiment`, draws
:mod:`tsa_topp.analysis.report.figures`, and renders one list of blocks twice — as Markdown and as a self-contained
HTML page (figures inlined as base64 PNG). The tracked tables come twice, labelled: under the
reference gains (the headline, top-level keys of ``results.json``) and under the LQR gain schedule
(the same keys inside ``results.json["lqr_schedule"]``). Every number printed comes from ``results.json``; the
tables only scale units (s → ms, N·m → mN·m) and round to four significant digits.

Everything is written into a temporary sibling directory that replaces ``out`` only when complete,
so an error never leaves a partial report that looks finished.
"""
from __future__ import annotations

import base64
import datetime as _dt
import html
import json
import math
import os
import shutil
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from tsa_topp import InvalidParameterError, Limits, TSAParams

from .experiment import KNEE_TOLERANCE, LQR_KEY, REFERENCE_PLANNER, TABLE_KEYS, Experiment, run_experiment

__all__ = ["write_report", "render_markdown", "render_html", "fmt",
           "longest_markdown", "kappa_markdown",
           "LONGEST_COLUMNS", "KAPPA_COLUMNS", "PLAN_TIME_COLUMNS", "REPORT_FILES"]

#: Files every report directory holds besides the figures.
REPORT_FILES = ("report.md", "report.html", "results.json")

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


def _clean(obj: Any) -> Any:
    """JSON-safe copy: non-finite floats become null (JSON has no NaN or infinity)."""
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, np.generic):  # numpy scalars
        return _clean(obj.item())
    return obj


def _table(headers: list[str], rows: list[list[str]]) -> tuple:
    return ("table", headers, rows)


def _settle(r: dict[str, Any]) -> str:
    return "not settled" if r["tf_actual_s"] is None else f"{fmt(r['tf_actual_s'], 1e3)} ms"


def _tracked_text(r: dict[str, Any], bb: dict[str, Any], k: dict[str, Any]) -> str:
    """One controller's tracked numbers of a planner (bang-bang's in brackets)."""
    return (f"actual t_f {_settle(r)} (bang-bang {_settle(bb)}), overshoot {fmt(r['overshoot_pct'])} % "
            f"({fmt(bb['overshoot_pct'])} %), min tension {fmt(r['tension_min_N'])} N ({fmt(bb['tension_min_N'])} N), "
            f"slack {fmt(r['slack_time_s'], 1e3)} ms ({fmt(bb['slack_time_s'], 1e3)} ms), RMS power "
            f"{fmt(r['rms_power_W'])} W ({fmt(bb['rms_power_W'])} W); over the sequence "
            f"κ_P = {fmt(k.get('kappa_P_tracked'))}, κ_t = {fmt(k.get('kappa_t_tracked'))} "
            f"(settled pairs: {fmt(k.get('kappa_t_tracked_settled'))})")


def _summary(res: dict[str, Any]) -> list[tuple]:
    """One line per smooth planner against bang-bang on the longest move, from the tables' numbers:
    tracked under the reference gains, then under the LQR schedule (when it was run)."""
    rows = res["table_longest"]
    lqr = res.get(LQR_KEY) or {}
    bb = rows.get(REFERENCE_PLANNER)
    smooth = [n for n, d in res["meta"]["planners"].items() if d["smooth"] and "error" not in rows.get(n, {"error": 1})]
    if not bb or "error" in bb or not smooth:
        return [("p", "Summary: n/a (needs the bang-bang plan and at least one smooth plan).")]
    items = []
    for n in smooth:
        r = rows[n]
        text = f"{n}: calculated t_f {fmt(r['tf_over_star'])} × t_f*"
        if r["source"] == "tracked" and bb["source"] == "tracked":
            text += "; reference gains: " + _tracked_text(r, bb, res["kappa"].get(n, {}))
        else:
            text += f"; planned RMS power {fmt(r['rms_power_W'])} W (bang-bang {fmt(bb['rms_power_W'])} W); not tracked"
        lr, lb = (lqr.get("table_longest") or {}).get(n, {}), (lqr.get("table_longest") or {}).get(REFERENCE_PLANNER, {})
        if lr.get("source") == "tracked" and lb.get("source") == "tracked":
            text += "; LQR gain schedule: " + _tracked_text(lr, lb, lqr["kappa"].get(n, {}))
        elif lqr:
            text += "; LQR gain schedule: not tracked"
        items.append(text)
    head = (f"Summary on the longest move against {REFERENCE_PLANNER} (bang-bang, t_f* = "
            f"{fmt(res['table_longest'][REFERENCE_PLANNER]['tf_calc_s'], 1e3)} ms):")
    return [("h", 2, "Summary"), ("p", head), ("list", items)]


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


def _blocks(res: dict[str, Any], figures: dict[str, dict[str, str]]) -> list[tuple]:
    meta = res["meta"]
    B: list[tuple] = [("h", 1, "TSA smooth time-optimal planning: benchmark report")]
    mode = "quick (reduced sequence and sweeps)" if meta["quick"] else "full"
    B.append(("p", f"Generated {meta['generated_utc']} by `{meta['command']}`, mode: {mode}. "
                   "Every number below is in results.json (SI there, display units here)."))
    B += _summary(res)
    B.append(("h", 2, "What was run"))
    seq = ", ".join(f"{a:g}→{b:g}" for a, b in meta["sequence_mm"])
    B.append(("p", f"Reference sequence (mm, rest to rest, chained): {seq}. The per-planner table is "
                   f"for the longest move, {meta['sequence_mm'][res['reference']['longest_index']][0]:g}→"
                   f"{meta['sequence_mm'][res['reference']['longest_index']][1]:g} mm. Parameters from: "
                   f"{meta['params_source']}."))
    p = meta["params_SI"]
    B.append(_table(["parameter", "value", "unit"],
                    [[sym, fmt(p[f], sc), unit] for f, sym, sc, unit in _PARAM_ROWS]))
    lim = meta["limits_SI"]
    B.append(("p", f"Limits: |τ| ≤ {fmt(lim['max_torque'], 1e3)} mN·m, |θ̇| ≤ {fmt(lim['max_speed'])} rad/s, "
                   f"T ≥ {fmt(lim['min_tension'])} N."))
    B.append(_table(["planner", "smooth", "description"],
                    [[n, fmt(d["smooth"]), d["description"]] for n, d in meta["planners"].items()]))
    setup = meta.get("tracking_setup")
    if setup:
        def kv(d):
            return "; ".join(f"{k} = {v}" for k, v in d.items())

        B.append(("p", f"Simulated testbed (tsa_topp.analysis.testbed.simulate.track_sequence with the defaults of track, SI): gains {setup['gains']}. "
                       f"Plant: {kv(setup['plant'])}. Sensors: {kv(setup['sensors'])}. {_tracking_mode(res)}"))
    lqr_setup = (res.get(LQR_KEY) or {}).get("tracking_setup")
    if lqr_setup:
        B.append(("p", f"Second controller: the {res[LQR_KEY]['controller']}, gains {lqr_setup['gains']}, "
                       "designed on the same plant and run on the same plant and sensors, the same chained "
                       "runs and record lengths; its tables are labelled 'LQR gain schedule' "
                       f"(results.json key {LQR_KEY})."))
    cfg = meta["config"]
    B.append(("p", f"Sizes: plan times over {cfg['repeats']} repeated calls, N ∈ {cfg['n_values']}; Pareto "
                   f"sweeps at {cfg['sweep_factors']} × each planner's default; t_f* from the phase plane "
                   f"at K = {res['reference']['gridpoints']}."))
    vers = ", ".join(f"{k} {v}" for k, v in meta["versions"].items())
    B.append(("p", f"Versions: {vers}."))

    B.append(("h", 2, "Results on the longest move, reference gains"))
    B.append(("p", f"t_f* (exact phase-plane bang-bang, K = {res['reference']['gridpoints']}) = "
                   f"{fmt(res['reference']['tf_star_s'][res['reference']['longest_index']], 1e3)} ms. "
                   "Source 'tracked': closed-loop simulation at 1 kHz; 'plan': the planning model along "
                   "the plan, where the simulated plant left its valid range (no actual t_f, overshoot or "
                   "slack then). Actual t_f is the settling time of tsa_topp.analysis.testbed.metrics from the start of the "
                   "move; 'not settled' means the payload was outside the band at the end of the record "
                   "(how each record ends is listed below the table). Tracked under the reference gains "
                   "(the headline: the testbed's own controller)."))
    B += _longest_blocks(res["table_longest"])
    lqr = res.get(LQR_KEY) or {}
    if lqr:
        B.append(("h", 2, "Results on the longest move, LQR gain schedule"))
        B.append(("p", "The same plans and columns, tracked under the LQR gain schedule instead of the "
                       "reference gains ('plan' rows and planned columns as above)."))
        B += _longest_blocks(lqr["table_longest"])

    B.append(("h", 2, "Summary ratios over the sequence, reference gains"))
    B.append(("p", f"Against {REFERENCE_PLANNER} (bang-bang). κ_t = mean of t_f,bang-bang / t_f,smooth "
                   "(tracked: actual settling times, E18; planned: calculated t_f). κ_P = ∫|τ_b θ̇_b| dt / "
                   "∫|τ_s θ̇_s| dt summed over the moves (E19). Tracked κ_t is n/a unless every move of both "
                   "planners settled within the simulated record (the settled columns count them); the 'settled "
                   "pairs' column is E18 over the moves where both did. Tracked under the reference gains."))
    B.append(_kappa_table(res["kappa"]))
    if lqr:
        B.append(("h", 2, "Summary ratios over the sequence, LQR gain schedule"))
        B.append(("p", "As above, tracked under the LQR gain schedule (planned columns: the same plans)."))
        B.append(_kappa_table(lqr["kappa"]))

    B.append(("h", 2, "Plan times on the longest move"))
    B.append(("p", "Wall time of one call through the registry (planning plus the planner's own "
                   "verification), default options, repeated runs in one process after a first call that "
                   "is timed apart (it may build and cache a solver). Other processes on the machine "
                   "share its cores; benchmarks/ holds the controlled timing runs."))
    rows = [[n] + [fmt(e.get(k), sc) for k, _, sc in PLAN_TIME_COLUMNS] + [e.get("error", "")]
            for n, e in res["plan_times"].items()]
    B.append(_table(["planner"] + [h for _, h, _ in PLAN_TIME_COLUMNS] + ["error"], rows))

    B.append(("h", 2, "Smoothness against time (Pareto sweep on the longest move)"))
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

    B.append(("h", 2, "Linearized stability over the stroke"))
    B += _stability_blocks(res["stability"])

    B.append(("h", 2, "Every move of the sequence"))
    B += _moves_blocks(res)

    B.append(("h", 2, "Figures"))
    for stem, f in figures.items():
        B.append(("fig", f["png"], f"{f['caption']} ({f['png']}, {f['svg']})"))
    B.append(("h", 2, "Problems met while running"))
    B.append(("list", res["problems"] or ["none"]))
    return B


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


def render_html(blocks: list[tuple], figdir: Path) -> str:
    """The blocks as one self-contained HTML page (PNG figures inlined as base64)."""
    e = html.escape
    body = []
    for b in blocks:
        if b[0] == "h":
            body.append(f"<h{b[1]}>{e(b[2])}</h{b[1]}>")
        elif b[0] == "p":
            body.append(f"<p>{e(b[1])}</p>")
        elif b[0] == "table":
            head = "".join(f"<th>{e(h)}</th>" for h in b[1])
            rows = "".join("<tr>" + "".join(f"<td>{e(c)}</td>" for c in r) + "</tr>" for r in b[2])
            body.append(f"<table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody></table>")
        elif b[0] == "fig":
            data = base64.b64encode((figdir / b[1]).read_bytes()).decode("ascii")
            body.append(f'<figure><img alt="{e(b[2])}" src="data:image/png;base64,{data}">'
                        f"<figcaption>{e(b[2])}</figcaption></figure>")
        elif b[0] == "list":
            body.append("<ul>" + "".join(f"<li>{e(i)}</li>" for i in b[1]) + "</ul>")
    style = ("body{font-family:sans-serif;max-width:60em;margin:2em auto;padding:0 1em}"
             "table{border-collapse:collapse;margin:1em 0;font-size:90%}"
             "td,th{border:1px solid #bbb;padding:3px 6px;text-align:right}"
             "img{max-width:100%}figcaption{font-style:italic}")
    return ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>tsa-topp benchmark report</title>"
            f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n")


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
) -> dict[str, Any]:
    """Run the experiment and write the report directory ``out``.

    Parameters
    ----------
    out : directory to create or replace (only once the new report is complete)
    params, limits : the TSA and its limits (defaults: reference)
    quick : bool — reduced run (< 60 s)
    progress : bool — tqdm progress bars on stderr
    params_source, command : provenance printed in the report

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
        exp = run_experiment(params, limits, quick=quick, progress=progress)
        exp.results["meta"]["generated_utc"] = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
        exp.results["meta"]["command"] = command
        exp.results["meta"]["params_source"] = params_source
        _check_table(exp)
        from .figures import save_all  # matplotlib only once a report is really drawn

        figures = save_all(exp, tmp)
        exp.results["meta"]["figures"] = figures
        results = _clean(exp.results)
        (tmp / "results.json").write_text(json.dumps(results, indent=1, ensure_ascii=False) + "\n")
        blocks = _blocks(results, figures)
        (tmp / "report.md").write_text(render_markdown(blocks))
        (tmp / "report.html").write_text(render_html(blocks, tmp))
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
