"""Comparable records of a planned sequence: every planner's run of move i lasts max_p t_f,p(i) +
``hold`` (:func:`record_holds`), so records of plans compared with each other cover the same window
(RMS power, ∫|τ θ̇| dt); the report and the F4 fact (:mod:`.facts`) use the same records, tracked as
chained runs over the draws by :func:`~.draws.track_chains`.
"""
from __future__ import annotations

from tsa_topp import Trajectory

from .simulate import DEFAULT_HOLD

__all__ = ["record_holds"]


def record_holds(plans: dict[str, list[Trajectory | None]], hold: float = DEFAULT_HOLD) -> dict[str, list[float | None]]:
    """Per planner and move, the time to simulate after the plan so that every planner's record of
    move i lasts max_p t_f,p(i) + ``hold`` [s] (None where there is no plan)."""
    moves = len(next(iter(plans.values()), []))
    record = [max((p[i].duration for p in plans.values() if p[i] is not None), default=0.0) + hold
              for i in range(moves)]
    return {n: [None if t is None else record[i] - t.duration for i, t in enumerate(trajs)]
            for n, trajs in plans.items()}
