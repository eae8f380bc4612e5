"""The report's pair part: bang-bang against smooth pair plans tracked on the simulated pair.

The reference pair's moves (−45° → +45° and back; the quick report: the first only, coarser plans
and a shorter hold) are planned by the bang-bang pair planners (the exact phase plane, the toppra
min-tension baseline) and the smooth one (``ocp-jerk``), each judged by :func:`tsa_topp.pair.verify_pair`,
and each planner's moves are tracked as one chained run on the default rig's unknowns
(:func:`~tsa_topp.analysis.testbed.draws.track_pair_sequence`, docs/testbed.md §8). Every
record of a move lasts the slowest plan of that move plus the hold, the same for every planner, so
∫|τ θ̇| dt compares like with like. κ_t (E18) and κ_P (E19) of each bang-bang planner are taken
against ``ocp-jerk``. A planner's own error on a move is recorded in ``problems``.
"""
from __future__ import annotations

import math
from typing import Any

from tsa_topp import TSAToppError
from tsa_topp.pair import PairTrajectory, PairTransition, verify_pair

from .. import registry
from ..testbed.facts import Rig
from ..testbed.metrics import kappa_p, kappa_t
from ..testbed.draws import track_pair_sequence
from ..testbed.pair_simulate import REFERENCE_PAIR_MOVES_DEG, PairTrackingResult, pair_rig

__all__ = ["run_pair", "PAIR_BANG_BANG", "PAIR_SMOOTH", "PAIR_MOVE_KEYS"]

#: The bang-bang pair planners and the smooth one they are compared with.
PAIR_BANG_BANG = ("phase-plane", "toppra-min-tension")
PAIR_SMOOTH = "ocp-jerk"
#: Per-move keys of results.json "pair" (the tracked metrics, SI).
PAIR_MOVE_KEYS = ("planned_tf_s", "settling_time_s", "settled", "overshoot_pct", "max_tracking_error_rad",
                  "tension_min_1_N", "tension_min_2_N", "tension_max_1_N", "tension_max_2_N", "slack_time_1_s",
                  "slack_time_2_s", "torque_min_1_Nm", "torque_max_1_Nm", "torque_min_2_Nm", "torque_max_2_Nm",
                  "energy_1_J", "energy_2_J", "energy_J", "record_s", "band_rad")


def _options(name: str, quick: bool) -> dict[str, Any]:
    if not quick:
        return {}
    return {"phase-plane": {"gridpoints": 250}, "toppra-min-tension": {"gridpoints": 250},
            PAIR_SMOOTH: {"intervals": 40}}.get(name, {})


def run_pair(quick: bool, problems: list[str], rig: Rig | None = None
             ) -> tuple[dict[str, Any], dict[str, list[PairTrajectory]], dict[str, list[PairTrackingResult]]]:
    """Plan, verify and track the pair's reference moves; returns (results["pair"], plans, tracks)."""
    rig = rig or Rig()
    moves = REFERENCE_PAIR_MOVES_DEG[:1] if quick else REFERENCE_PAIR_MOVES_DEG
    hold = 0.4 if quick else 1.0
    transitions = [PairTransition(math.radians(a), math.radians(b)) for a, b in moves]
    names = list(PAIR_BANG_BANG) + [PAIR_SMOOTH]
    plans: dict[str, list[PairTrajectory]] = {}
    out: dict[str, Any] = {"moves_deg": [list(m) for m in moves], "hold_s": hold, "smooth": PAIR_SMOOTH,
                           "bang_bang": list(PAIR_BANG_BANG), "rig": rig.as_dict(), "planners": {}, "kappa": {}}
    for name in names:
        row = []
        for tr in transitions:
            try:
                traj = registry.plan_pair(tr, name, **_options(name, quick))
            except TSAToppError as exc:
                problems.append(f"pair {name} {math.degrees(tr.start):g}° -> {math.degrees(tr.goal):g}°: {exc}")
                row = []
                break
            if not verify_pair(traj).feasible:
                problems.append(f"pair {name}: plan fails verify_pair")
            row.append(traj)
        if row:
            plans[name] = row
    longest = [max(p[i].duration for p in plans.values()) for i in range(len(transitions))] if plans else []
    tracks: dict[str, list[PairTrackingResult]] = {}
    options = pair_rig(rig)
    for name, row in plans.items():
        holds = [longest[i] - t.duration + hold for i, t in enumerate(row)]
        tracks[name] = track_pair_sequence(row, holds=holds, **options)
        out["planners"][name] = {"moves": [{k: r.metrics.as_dict()[k] for k in PAIR_MOVE_KEYS} for r in tracks[name]],
                                 "options": _options(name, quick)}
    for name in PAIR_BANG_BANG:
        if name in tracks and PAIR_SMOOTH in tracks:
            kt = kappa_t(tracks[name], tracks[PAIR_SMOOTH])
            out["kappa"][name] = {"kappa_t_tracked": kt if math.isfinite(kt) else None,
                                  "kappa_P_tracked": kappa_p(tracks[name], tracks[PAIR_SMOOTH])}
    return out, plans, tracks
