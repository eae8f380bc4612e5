"""A Transition checks itself: range, distinct ends, rest feasibility."""
import math

import pytest

from tsa_topp import InfeasibleTransitionError, InvalidParameterError, Limits, TSAParams, Transition, model


def test_goal_beyond_30_percent():
    with pytest.raises(InvalidParameterError, match=r"goal = 59.15 mm \(35% contraction\).*50.7 mm"):
        Transition(5e-3, 0.35 * 0.169)


@pytest.mark.parametrize("bad", [math.nan, -1e-3, 0.0])
def test_start_outside_range(bad):
    with pytest.raises(InvalidParameterError, match="start"):
        Transition(bad, 0.03)


def test_start_equals_goal():
    with pytest.raises(InvalidParameterError, match="start == Transition.goal = 20 mm"):
        Transition(0.02, 0.02)


def test_torque_bound_below_holding_torque_at_goal():
    hold = model.motor_torque(TSAParams(), 0.03, 0.0, 0.0, 1.0)
    with pytest.raises(InfeasibleTransitionError, match=r"holding torque at the goal \(30 mm\).*max_torque = 15 mN"):
        Transition(5e-3, 0.03, limits=Limits(max_torque=15e-3))
    Transition(5e-3, 0.03, limits=Limits(max_torque=hold * 1.01))  # just above: accepted


def test_min_tension_above_resting_tension():
    p = TSAParams()
    rest_down = p.mass * p.gravity - p.payload_coulomb  # friction helps gravity on the way down
    with pytest.raises(InfeasibleTransitionError, match="resting tension .* below min_tension = 19 N"):
        Transition(0.03, 0.005, limits=Limits(min_tension=19.0))
    assert rest_down < 19.0
    Transition(0.005, 0.03, limits=Limits(min_tension=19.0))  # upward: m g + F_c = 22.2 N at rest


def test_direction_and_delta():
    t = Transition(0.03, 0.01)
    assert t.direction == -1.0 and t.delta == pytest.approx(-0.02)
