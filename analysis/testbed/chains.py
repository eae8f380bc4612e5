"""Chained runs of a planned sequence on the testbed, one per planner, with comparable records.

Every planner's run of move i lasts max_p t_f,p(i) + ``hold`` (:func:`record_holds`), so records of
plans compared with each other cover the same window (RMS power, ∫|τ θ̇| dt); the report and the F4
fact (:mod:`.facts`) use the same records.
"""
from __future__ import annotations

from typing import Any, Callable, Iterable

from tsa_topp import Trajectory

from .plant import SimulationError
from .simulate import DEFAULT_HOLD, TrackingResult, track_sequence

__all__ = ["record_holds", "track_plans"]


def _segments(trajs: list[Trajectory | None]) -> list[list[int]]:
    """Runs of consecutive move indices that have a plan (a failed move breaks the chain)."""
    out: list[list[int]] = []
    for i, traj in enumerate(trajs):
        if traj is None:
            continue
        if out and out[-1][-1] == i - 1:
            out[-1].append(i)
        else:
            out.append([i])
    return out


def record_holds(plans: dict[str, list[Trajectory | None]], hold: float = DEFAULT_HOLD) -> dict[str, list[float | None]]:
    """Per planner and move, the time to simulate after the plan so that every planner's record of
    move i lasts max_p t_f,p(i) + ``hold`` [s] (None where there is no plan)."""
    moves = len(next(iter(plans.values()), []))
    record = [max((p[i].duration for p in plans.values() if p[i] is not None), default=0.0) + hold
              for i in range(moves)]
    return {n: [None if t is None else record[i] - t.duration for i, t in enumerate(trajs)]
            for n, trajs in plans.items()}


def track_plans(plans: dict[str, list[Trajectory | None]], problems: list[str], hold: float = DEFAULT_HOLD,
                wrap: Callable[[list], Iterable] = iter, holds: dict[str, list[float | None]] | None = None,
                **options: Any) -> dict[str, list[TrackingResult | None]]:
    """Track each planner's plans of the sequence as one continuous chained run of the testbed.

    :func:`~.simulate.track_sequence`: move i + 1 starts where the plant ended move i (an
    overshoot or a payload held off target by stiction is where the next move begins). A move the
    planner failed on breaks the chain: the next chain starts from rest at its move's start. Record
    lengths are equal per move across planners: move i lasts max_p t_f,p(i) + ``hold``.

    Parameters
    ----------
    plans : planner name -> one Trajectory (or None: the planner failed) per move, same length each
    problems : list the chains the plant could not complete are appended to (as text)
    hold : float — time simulated after the slowest plan of each move ends [s]
    wrap : callable — wraps the list of (planner, chain) jobs (a progress bar)
    holds : optional — per planner and move, the time after the plan (default :func:`record_holds`
        of ``plans`` and ``hold``; pass those of a larger set of plans to track a subset of it with
        the same record lengths)
    **options — passed to every :func:`~.simulate.track` call, the same for every planner (gains,
        plant, sensors: the rig)

    Returns
    -------
    dict — planner name -> one TrackingResult per move (None where there was no plan, or where the
    plant left its valid range in that chain: :class:`~.plant.SimulationError`, a result of
    the plans, recorded in ``problems``)
    """
    holds = record_holds(plans, hold) if holds is None else holds
    out: dict[str, list[TrackingResult | None]] = {n: [None] * len(h) for n, h in holds.items()}
    jobs = [(n, seg) for n, trajs in plans.items() for seg in _segments(trajs)]
    for name, seg in wrap(jobs):
        trajs = [plans[name][i] for i in seg]
        try:
            runs = track_sequence(trajs, holds=[holds[name][i] for i in seg], **options)
        except SimulationError as exc:
            problems.append(f"tracking {name} moves {seg[0] + 1}-{seg[-1] + 1} (one chained run): {exc}")
            continue
        for i, res in zip(seg, runs):
            out[name][i] = res
    return out
