"""The rig, the facts it meets on this machine, the admissible set and the model-error comparison."""
from __future__ import annotations

from typing import Any, Sequence

from ..claims import CLAIMS, QUANTITIES
from .cells import fmt, settings_text, word
from .outline import Section
from .page import Block, Bullets, FigureFile, Heading, Paragraph, Table, figure_blocks

__all__ = ["rig_blocks", "spread_blocks"]


# --- the rig, its facts, the admissible set, model error, ablation --------------------------------
def _facts_blocks(res: dict[str, Any]) -> list[Block]:
    """The default rig's facts as judged by this run, on this machine."""
    f = res.get("facts") or {}
    if not f:
        return [Paragraph("The default rig's facts were not judged in this run (part facts not run).")]
    v = f["verdicts"]
    state = {True: "holds", False: "FAILS", None: "not judged"}
    rows = []
    for name, rec in v.items():
        room = ("n/a" if rec["margin"] is None else fmt(rec["margin"]) + " in |z|" if name == "F1"
                else f"{fmt(100 * rec['margin'])} % of the limit")
        rows.append([name, state[rec["pass"]], room, rec["text"] or "n/a"])
    verdict = "admissible" if f["admissible"] else f"not admissible: {f['fails']} fails (listed under Problems)"
    return [Paragraph(f"The default rig's facts judged by this run on this machine (tsa_topp.analysis.testbed.facts.check, as "
                  f"`tsa-topp facts`): over {f['draws']} draws (seed {f['seed']}), F4 over this report's planners "
                  f"({', '.join(f['planners'])}) and sequence; a fact holds only on every draw with "
                  f"{fmt(100 * f['required_margin']['F2-F4'])} % of its limit to spare (F1: worst |z| ≤ "
                  f"{fmt(f['required_margin']['F1'])}). Verdict: {verdict}. 'not judged', n/a: the check stops at "
                  "the first fact that fails."),
            Table(["fact", "verdict", "room left", "detail"], rows)]


def rig_blocks(res: dict[str, Any]) -> list[Block]:
    adm = res.get("admissible") or {}
    B: list[Block] = [Heading(2, Section.FACTS.title)]
    B.append(Paragraph("The simulated testbed's unknowns — the reading of the E17 gain units, the firmware's estimator, "
                   "the string damping ζ_s, the string stiffness scale, the Coulomb friction scale and the stiction "
                   "ratio — are judged on four facts about the source's rig only, never on the planners' comparison: "
                   "F1 the reference loop is stable over the stroke, F2 it does not chatter (RMS torque change < 2 mN·m, "
                   "no saturated sample) on a slow plan and while holding, F3 it tracks the slow plan within 0.2 mm, "
                   "F4 every move of the reference sequence planned by every registered planner settles (F4-bound: "
                   "before any simulation, the friction dead band fits in every move's settling band). "
                   "docs/testbed.md §6 gives the tables."))
    B += _facts_blocks(res)
    if not adm.get("available"):
        B.append(Paragraph("Admissible set: not shown — " + adm.get("reason", "not run") + "."))
        return B
    src = adm["source"]
    cal = adm.get("draws") or {}
    B.append(Paragraph(f"Admissible: {adm['count']} of {adm['total']} configurations (each judged over "
                   f"{cal.get('count', 'n/a')} draws). First fact failed by the others: "
                   + ", ".join(f"{f} {c}" for f, c in adm["fails"].items())
                   + f". Default chosen by the rule: {adm['rule']} Default: {settings_text(adm['default'])}. Data: "
                   f"{src.get('command')} on {src.get('generated_utc')}, {fmt(src.get('runtime_s'))} s on "
                   f"{src.get('workers')} workers (results.json key admissible)."))
    if adm.get("notes"):
        B.append(Bullets(adm["notes"]))
    return B


def _distribution_table(res: dict[str, Any]) -> Table:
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
    return Table(["planner", "quantity", "default", "admissible min", "admissible median", "admissible max",
                   "admissible n", "model error min", "model error median", "model error max", "model error n"], rows)


def _claims_table(res: dict[str, Any]) -> Table:
    adm = (res.get("admissible") or {}).get("claims") or {}
    me = (res.get("model_error") or {}).get("claims") or {}
    dflt = res.get("claims_default") or {}
    draws = res.get("claims_default_draws") or {}
    rows = []
    for name in dict.fromkeys(list(dflt) + list(adm) + list(me)):
        for claim, *_, text in CLAIMS:
            a, m, d = adm.get(name, {}).get(claim), me.get(name, {}).get(claim), dflt.get(name, {}).get(claim)
            per = draws.get(name, {}).get(claim)
            rows.append([name, text, "n/a" if not d or not d[1] else word(bool(d[0])),
                         "n/a" if not per else f"{per[0]}/{per[1]}",
                         "n/a" if not a else f"{a[0]}/{a[1]}", "n/a" if not m else f"{m[0]}/{m[1]}"])
    return Table(["planner", "claim (against bang-bang)", "default rig (medians)", "default rig: draws held",
                   "admissible rigs", "model-error plants"], rows)


def spread_blocks(res: dict[str, Any], figures: Sequence[FigureFile]) -> list[Block]:
    title = Section.SPREAD
    me = res.get("model_error") or {}
    B: list[Block] = [Heading(2, title.title)]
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
    B.append(Paragraph(text))
    B.append(_distribution_table(res))
    B += figure_blocks(figures, title)
    R = (res["meta"].get("draws") or {}).get("count")
    B.append(Paragraph("Where each published claim holds (strict comparisons with bang-bang's value on the same "
                   "configuration): a claim holds on a configuration when it holds on its medians over the draws; "
                   f"on the default rig the next column says on how many of its {R} draws it holds (each draw "
                   "against bang-bang's same draw; κ_t > 1 counts where the draw's κ_t is exact or a lower bound). "
                   "k/n: held on k of the n configurations where the medians decide it. n/a: not decided — the "
                   "planner's run did not complete, or κ_t's median is a bound pointing the wrong way or bounds "
                   "nothing."))
    B.append(_claims_table(res))
    return B
