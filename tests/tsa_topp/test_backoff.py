"""The shared verify-driven back-off."""
from dataclasses import replace

import numpy as np
import pytest

from tsa_topp import PlannerError, Trajectory, verify
from tsa_topp.backoff import plan_with_backoff
from tsa_topp.phase_plane import phase_plane_profile, profile_to_trajectory

from ..support.problems import reference_transition
from .test_trajectory import quintic

TR = reference_transition()


def overshooting_planner(excess: float):
    """Plans as if the torque bound were (1 + excess − margin) τ_n: infeasible until margin ≥ excess."""
    calls = []

    def plan_at(margin: float) -> Trajectory:
        calls.append(margin)
        lim = replace(TR.limits, max_torque=TR.limits.max_torque * (1.0 + excess - margin))
        return profile_to_trajectory(TR, phase_plane_profile(TR, 500, lim))

    return plan_at, calls


def test_margin_grows_past_the_excess_until_feasible():
    plan_at, calls = overshooting_planner(2e-3)
    traj, margin, rounds = plan_with_backoff(plan_at, "test")
    assert verify(traj).feasible
    assert rounds == len(calls) >= 2 and np.all(np.diff(calls) > 0)
    assert margin >= 2e-3 - 1e-6  # the plan only passes once the margin covers the excess


def test_gives_up_with_a_typed_error():
    plan_at, calls = overshooting_planner(0.02)
    with pytest.raises(PlannerError, match=r"test plan still breaks a bound after 1 round.*torque ratio"):
        plan_with_backoff(plan_at, "test", max_rounds=1)
    with pytest.raises(PlannerError, match=r"next margin 0.04.*limit 0.01"):
        plan_with_backoff(plan_at, "test", max_margin=0.01)


def test_a_boundary_error_is_not_backed_off():
    slow = quintic(TR, 1.0)  # far inside every limit
    c = slow.coeffs.copy()
    c[-1] += 1e-6  # starts (and ends) 1 µm off: no margin can mend that
    short = Trajectory(TR, slow.breaks, c)
    calls = []

    def plan_at(margin):
        calls.append(margin)
        return short

    with pytest.raises(PlannerError, match="rejected by the verifier.*position"):
        plan_with_backoff(plan_at, "test")
    assert calls == [0.0]
