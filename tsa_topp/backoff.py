"""Verify-driven back-off, shared by every planner that imposes its bounds only at grid nodes.

A planner that keeps each bound at its nodes (or at both ends of each interval) can still exceed it
between them. :func:`plan_with_backoff` lets the exact :func:`~tsa_topp.verify.verify` judge the
continuous plan and, while a bound is exceeded by a relative excess v > tol, re-plans with the limits
tightened by a relative margin

    ε₀ = ``margin``,   ε_{n+1} = max(2 ε_n, ε_n + 2 v_n) + 1e-9

(past the measured excess, at least doubling so that the rounds end). A failure that no margin can
mend — a boundary condition or monotonicity, with every constraint kept — is reported at once.
"""
from __future__ import annotations

from typing import Any, Callable

from .errors import PlannerError
from .trajectory import Trajectory
from .verify import verify

__all__ = ["plan_with_backoff"]


def plan_with_backoff(
    plan_at: Callable[[float], Trajectory],
    name: str,
    margin: float = 0.0,
    max_rounds: int = 8,
    max_margin: float = 0.5,
    judge: Callable[[Any], Any] = verify,
) -> tuple[Trajectory, float, int]:
    """Plan, verify, back off, until the continuous plan keeps every bound.

    Parameters
    ----------
    plan_at : callable ``(margin) -> Trajectory`` — plans with the limits tightened by the relative
        ``margin`` (it may keep state between calls, e.g. a warm start)
    name : str — planner name for error messages
    margin : float — first relative margin ε₀ (≥ 0)
    max_rounds : int — plans tried at most
    max_margin : float — give up once the needed margin reaches this
    judge : callable — the verifier of the plans (default :func:`~tsa_topp.verify.verify`; the pair
        planners pass :func:`~tsa_topp.pair.verify.verify_pair`), returning a report with
        ``feasible``, ``max_violation``, ``tol`` and ``problems``

    Returns
    -------
    trajectory : Trajectory — the first plan :func:`verify` accepts
    margin : float — the margin it was planned with
    rounds : int — plans made (1 when the first was feasible)

    Raises
    ------
    PlannerError — still infeasible after ``max_rounds`` or beyond ``max_margin``, or rejected for a
        reason a margin cannot mend
    """
    report = None
    for rounds in range(1, max_rounds + 1):
        traj = plan_at(margin)
        report = judge(traj)
        if report.feasible:
            return traj, margin, rounds
        if report.max_violation <= report.tol:
            raise PlannerError(f"{name} plan rejected by the verifier: {'; '.join(report.problems)}")
        margin = max(2.0 * margin, margin + 2.0 * report.max_violation) + 1e-9
        if margin >= max_margin:
            break
    raise PlannerError(
        f"{name} plan still breaks a bound after {rounds} round(s) of back-off (next margin "
        f"{margin:.3g}, limit {max_margin:g}): {'; '.join(report.problems)}"
    )
