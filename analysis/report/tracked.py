"""The sequence tracked on the default rig: under one controller over the draws, the κ ratios, the
longest-move table, and the rig facts F1–F4 judged on this machine — each a typed result of :mod:`.parts`."""
from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from tsa_topp import TSAParams

from .. import registry
from ..testbed import facts
from ..testbed.chains import record_holds
from ..testbed.draws import Draws, track_chains
from ..testbed.facts import Rig
from ..testbed.simulate import DEFAULT_HOLD, TrackingResult
from . import closed_loop
from .measure import REFERENCE_PLANNER
from .parts import FactsResult, Reference, SequencePlans, TrackedSequence

__all__ = ["TABLE_KEYS", "TRACKED_KEYS", "track_sequence", "kappas", "longest_table", "judge_facts", "fact_problems"]

#: Columns of the per-planner table on the longest move.
TABLE_KEYS = ("tf_calc_s", "tf_over_star", "tf_actual_s", "overshoot_pct", "tension_min_N", "tension_max_N",
              "torque_min_Nm", "torque_max_Nm", "rms_power_W", "slack_time_s")
#: The tracked columns of the longest-move table: table key -> key of a move record.
TRACKED_KEYS = {"tf_actual_s": "settling_time_s", "overshoot_pct": "overshoot_pct", "slack_time_s": "slack_time_s",
                "tension_min_N": "tension_min_N", "tension_max_N": "tension_max_N", "torque_min_Nm": "torque_min_Nm",
                "torque_max_Nm": "torque_max_Nm", "rms_power_W": "rms_power_W"}


def track_runs(seq: SequencePlans, draws: Draws, controller: str, params: TSAParams) -> dict[str, list[list]]:
    """Every planner's sequence tracked under ``controller`` over ``draws`` on the default rig: one
    :func:`~tsa_topp.analysis.testbed.draws.track_chains` call (every chain and draw side by side)."""
    opts = Rig(params=params).options()
    if controller != "reference":
        opts["gains"] = closed_loop.controller_gains(controller, params)
    return track_chains(dict(seq.trajectories), record_holds(dict(seq.trajectories), DEFAULT_HOLD), draws, **opts)


def _draw0(runs: Mapping[str, list[list]]) -> dict[str, list[TrackingResult | None]]:
    """Draw 0's runs (what the figures draw): None where that draw did not track the move."""
    return {n: [r if isinstance(r, TrackingResult) else None for r in chains[0]] for n, chains in runs.items()}


def kappas(seq: SequencePlans, runs: Mapping[str, list[list]]) -> dict[str, Any]:
    """κ_t (E18) and κ_P (E19) of every other planner against the bang-bang reference: planned from
    the plans, tracked per draw from ``runs`` (one controller's) and summarized over the draws."""
    out: dict[str, Any] = {}
    ref = seq.records.get(REFERENCE_PLANNER)
    if ref is None:
        return out
    for name, rows in seq.records.items():
        if name == REFERENCE_PLANNER:
            continue
        pairs = [(b, s) for b, s in zip(ref, rows) if "error" not in b and "error" not in s]
        entry: dict[str, Any] = {"smooth": registry.PLANNERS[name].smooth, "transitions": len(pairs),
                                 "of": len(rows), "kappa_t_plan": None, "kappa_P_plan": None}
        if pairs:
            entry["kappa_t_plan"] = float(np.mean([b["tf_s"] / s["tf_s"] for b, s in pairs]))
            entry["kappa_P_plan"] = float(sum(b["abs_energy_J"] for b, _ in pairs)
                                          / sum(s["abs_energy_J"] for _, s in pairs))
        entry.update(closed_loop.kappas(runs.get(REFERENCE_PLANNER, []), runs.get(name, [])))
        out[name] = entry
    return out


def longest_table(seq: SequencePlans, reference: Reference, moves: Mapping[str, Any]) -> dict[str, Any]:
    """One row per planner on the longest move: tracked values (from ``moves``, per-move records
    of one controller: medians over the draws, their [p5, p95] under ``spread``) when tracked, else
    planned ones. ``tf_actual_s`` is the median of the censored settling times (``settling_bounds``:
    which of p5, median, p95 are lower bounds); ``settled_draws`` of ``draws`` settled."""
    i = reference.longest_index
    rows: dict[str, Any] = {}
    for name, records in seq.records.items():
        plan = records[i]
        if "error" in plan:
            rows[name] = {"error": plan["error"], "tf_over_star": None, **{k: None for k in TABLE_KEYS}}
            continue
        trk = (moves.get(name) or [None] * (i + 1))[i]
        row = {"tf_calc_s": plan["tf_s"], "source": "tracked" if trk else "plan",
               "tf_over_star": plan["tf_s"] / reference.tf_star_s[i]}
        for key, mkey in TRACKED_KEYS.items():   # no actual t_f, overshoot or slack from a plan
            row[key] = trk[mkey] if trk else plan.get(mkey) if mkey.startswith(("tension", "torque", "rms")) else None
        if trk:
            row["spread"] = {key: trk["spread"][mkey] for key, mkey in TRACKED_KEYS.items()}
            row.update({k: trk[k] for k in ("settled", "settled_draws", "draws", "settling_bounds", "slack_draws")})
            if not trk["settled"]:  # how the unsettled draws end (medians over all draws)
                row.update(stuck=trk["stuck"], stuck_draws=trk["stuck_draws"], end_error_m=trk["end_error_m"],
                           band_m=trk["band_m"])
        rows[name] = row
    return rows


def track_sequence(seq: SequencePlans, reference: Reference, runs: Mapping[str, list[list]], controller: str,
                   problems: list[str]) -> TrackedSequence:
    """The tracked sequence of ``runs`` (as :func:`track_runs` returns them) under ``controller``:
    per-move records (:func:`~.closed_loop.move_record`: medians over the draws, intervals, censored
    settling), κ against bang-bang, the longest-move table, draw 0's runs and set-up."""
    found = closed_loop.chain_problems(runs)
    problems += found if controller == "reference" else [f"{controller} gains: {p}" for p in found]
    n = len(reference.tf_star_s)
    moves = {name: [closed_loop.move_record([ch[i] for ch in chains]) for i in range(n)]
             for name, chains in runs.items()}
    tracks = _draw0(runs)
    first = next((r for rs in tracks.values() for r in rs if r is not None), None)
    setup = None if first is None else closed_loop.tracking_setup(first)
    return TrackedSequence(controller, moves, kappas(seq, runs), longest_table(seq, reference, moves), setup, tracks)


def fact_problems(record: dict[str, Any]) -> list[str]:
    """One line per fact of a ``results["facts"]`` record that fails (the Problems of a run; the
    report prints them from the record too, so a stored results.json says what it holds)."""
    if not record:
        return []
    verdicts = record["verdicts"]
    unjudged = [n for n, v in verdicts.items() if v["pass"] is None]
    return [f"the default rig fails fact {name} on this machine ({record['draws']} draws): {v['text']}"
            + (f"; not judged after it: {', '.join(unjudged)}" if unjudged else "")
            for name, v in verdicts.items() if v["pass"] is False]


def judge_facts(seq: SequencePlans, transitions: list, params: TSAParams, draws: Draws,
                problems: list[str]) -> tuple[FactsResult, dict | None]:
    """F1–F4 of the default rig judged on this machine over ``draws`` (:func:`~tsa_topp.analysis.testbed.facts.check`,
    F4 over this report's planners and sequence): (result, F4's runs or None). Every fact that fails
    is a problem of the run: the stored calibration admitted this rig on the machine that wrote it."""
    found: dict[str, Any] = {}
    rec = facts.check(Rig(params=params), dict(seq.trajectories), draws, transitions, found)
    out = FactsResult(rec["admissible"], rec["fails"], draws.count, draws.seed, facts.verdicts(rec),
                      {"F1": facts.RADIUS_LIMIT, "F2-F4": facts.MARGIN}, tuple(seq.trajectories), rec)
    problems += fact_problems(out.to_json())
    return out, found.get("f4")
