"""The three sentences the report opens with, written from ``results.json`` alone.

1. what bang-bang does on the longest move, tracked on the default rig;
2. the smooth planner that settles it soonest, against bang-bang (t_f, overshoot, slack, κ);
3. where the published claims hold: on the default rig's medians, over the admissible rigs and under
   model error.

Nothing here is a fixed statement: a planner, a number or a verdict that changes in the results
changes the sentence, and a missing part says that it is missing.
"""
from __future__ import annotations

from typing import Any

from ..claims import CLAIMS
from ..experiment import REFERENCE_PLANNER
from .cells import fmt, kappa_t_text

__all__ = ["finding", "fastest_smooth"]


def _tracked(row: dict[str, Any] | None) -> bool:
    return bool(row) and "error" not in row and row.get("source") == "tracked" and row.get("tf_actual_s") is not None


def fastest_smooth(res: dict[str, Any]) -> str | None:
    """The smooth planner with the shortest tracked actual t_f (median over the draws) on the longest
    move, ties broken by the planners' order; None when no smooth plan was tracked."""
    table = res.get("table_longest") or {}
    smooth = [n for n, d in res["meta"]["planners"].items() if d["smooth"] and _tracked(table.get(n))]
    return min(smooth, key=lambda n: table[n]["tf_actual_s"], default=None)


def _held(counts: dict[str, list[int]] | None) -> list[str]:
    """The claims held on every configuration where they were decided, by name."""
    return [c for c, *_ in CLAIMS if counts and counts.get(c) and counts[c][1] and counts[c][0] == counts[c][1]]


def _claims_sentence(res: dict[str, Any], name: str) -> str:
    dflt = (res.get("claims_default") or {}).get(name)
    if not dflt:
        return f"The published claims were not judged for {name} in this run (the comparison parts were not run)."
    held = _held(dflt)
    decided = [c for c, *_ in CLAIMS if dflt.get(c) and dflt[c][1]]
    failed = [c for c in decided if c not in held]
    if held and not failed:
        text = f"On the default rig's medians {name} holds every published claim against bang-bang ({', '.join(held)})"
    elif held:
        text = (f"On the default rig's medians {name} holds {len(held)} of the {len(decided)} published claims against "
                f"bang-bang ({', '.join(held)}; not: {', '.join(failed)})")
    else:
        text = f"On the default rig's medians {name} holds none of the published claims against bang-bang"
    spans = []
    for label, block in (("admissible rigs", res.get("admissible") or {}), ("model-error plants", res.get("model_error") or {})):
        counts = (block.get("claims") or {}).get(name)
        if counts and "settles sooner" in counts and counts["settles sooner"][1]:
            k, n = counts["settles sooner"]
            spans.append(f"on {k} of {n} {label}")
    return text + ("; it settles sooner " + " and ".join(spans) if spans
                   else "; no admissible-set or model-error comparison ran") + "."


def finding(res: dict[str, Any]) -> str:
    """The report's finding in three sentences (module docstring), numbers as the tables print them."""
    table = res.get("table_longest") or {}
    i = res["reference"]["longest_index"]
    a, b = res["meta"]["sequence_mm"][i]
    R = (res["meta"].get("draws") or {}).get("count")
    bb = table.get(REFERENCE_PLANNER)
    name = fastest_smooth(res)
    if not _tracked(bb) or name is None:
        return ("Finding: n/a — this run did not track both the bang-bang plan and a smooth plan on the longest "
                "move, so there is no comparison to state (see the tables and Problems below).")
    s = table[name]
    k = (res.get("kappa") or {}).get(name) or {}
    first = (f"Finding: on the longest move ({a:g}→{b:g} mm) of the default rig, tracked at 1 kHz (medians over "
             f"{R} draws), the bang-bang plan ({REFERENCE_PLANNER}, t_f* = {fmt(res['reference']['tf_star_s'][i], 1e3)} ms) "
             f"settles "
             f"in {fmt(bb['tf_actual_s'], 1e3)} ms with {fmt(bb['overshoot_pct'])} % overshoot and "
             f"{fmt(bb['slack_time_s'], 1e3)} ms of string slack.")
    second = (f"The smooth planner that settles soonest, {name}, is planned {fmt(s['tf_over_star'])} × t_f* "
              f"({fmt(s['tf_calc_s'], 1e3)} ms) yet settles in {fmt(s['tf_actual_s'], 1e3)} ms with "
              f"{fmt(s['overshoot_pct'])} % overshoot and {fmt(s['slack_time_s'], 1e3)} ms of slack; over the whole "
              f"sequence κ_t = {kappa_t_text(k)} (bang-bang's settling time over {name}'s: above 1, {name} "
              f"settles sooner) and κ_P = {fmt(k.get('kappa_P_tracked'))} (bang-bang's motor energy over {name}'s).")
    return f"{first} {second} {_claims_sentence(res, name)}"
