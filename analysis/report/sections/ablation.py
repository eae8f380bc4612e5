"""The ablation: one part of the default rig changed at a time, and what drives the string slack."""
from __future__ import annotations

from typing import Any

from ..claims import SLACK_ABLATIONS
from ..experiment import REFERENCE_PLANNER
from .cells import MARKS, fmt, kappa_t_text, loop_cell, over, spread_text
from .outline import Section
from .page import Block, Bullets, Heading, Paragraph, Table

__all__ = ["ablation_blocks"]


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
           f"of {d['draws']} draws (slack {loop_cell(d, 'slack_time_s', 1e3)} ms), minimum tension "
           f"{loop_cell(d, 'tension_min_N', 1.0)} N, and a commanded feedback of up to "
           f"{loop_cell(d, 'feedback_max_Nm', 1e3)} mN·m on top of τ*, which holds the applied torque at the "
           f"±{fmt(sat, 1e3)} mN·m driver saturation for {loop_cell(d, 'saturated_samples', 1.0)} samples."]
    slack, taut = [], []
    for n, rec in runs.items():
        if n == "default":
            continue
        lp = (rec.get("loop") or {}).get(name)
        if lp is None:
            continue
        what = (f"{SLACK_ABLATIONS[n]} ({n}): slack on {lp['slack_draws']} of {lp['draws']} draws "
                f"({loop_cell(lp, 'slack_time_s', 1e3)} ms, after t_f {loop_cell(lp, 'slack_after_tf_s', 1e3)} ms), "
                f"minimum tension {loop_cell(lp, 'tension_min_N', 1.0)} N, overshoot "
                f"{loop_cell(lp, 'overshoot_pct', 1.0)} %, {loop_cell(lp, 'saturated_samples', 1.0)} saturated samples")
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


def ablation_blocks(res: dict[str, Any]) -> list[Block]:
    abl = res.get("ablation") or {}
    if not abl:
        return []
    B: list[Block] = [Heading(2, Section.ABLATION.title)]
    default = abl.get("default")
    same = [n for n, a in abl.items() if n != "default" and default and a["rig"] == default["rig"] and not a["options"]]
    B.append(Paragraph("The same plans and chained runs as the headline with one change each (the sequence tracked for "
                   f"{REFERENCE_PLANNER} and the smooth planners), every variant over the same draws: "
                   f"{over(res)}. {MARKS}. 'settled' counts the move-draws that settled, per planner. n/a: the "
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
    B.append(Table(["variant", "planner", "actual t_f 5→30 [ms]", "overshoot [%]", "min tension [N]", "slack [ms]",
                     "κ_t [-]", "κ_P [-]", "settled"], rows))
    B.append(Bullets([f"{n}: {a['change']}" for n, a in abl.items()]))
    name, runs = _slack_focus(res)
    if name is not None:
        i = res["reference"]["longest_index"]
        a, b = res["meta"]["sequence_mm"][i]
        B.append(Heading(3, f"What drives the string slack: {name} on {a:g}→{b:g} mm"))
        B.append(Paragraph(f"The variants that take away or weaken one part of the loop, on {name}'s longest move, "
                       f"{over(res)}: slack time (over the record, and from the end of the plan on), draws with any "
                       "slack, minimum string tension, the largest feedback the controller commanded on top of τ* "
                       "(|v − τ*|, before the driver's saturation), samples of applied torque at the saturation, "
                       "overshoot. n/a: the planner's run did not complete on every draw."))
        keys = (("slack_time_s", 1e3), ("slack_after_tf_s", 1e3), ("tension_min_N", 1.0), ("feedback_max_Nm", 1e3),
                ("saturated_samples", 1.0), ("overshoot_pct", 1.0))
        rows = []
        for n, rec in runs.items():
            lp = (rec.get("loop") or {}).get(name)
            rows.append([n, "n/a" if lp is None else f"{lp['slack_draws']}/{lp['draws']}"]
                        + [loop_cell(lp, k, sc) for k, sc in keys])
        B.append(Table(["variant", "draws with slack", "slack [ms]", "slack after t_f [ms]", "min tension [N]",
                         "peak feedback v − τ* [mN·m]", "saturated samples", "overshoot [%]"], rows))
        B.append(Bullets(_slack_finding(res)))
    return B
