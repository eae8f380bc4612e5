"""A pair move is refused, naming the binding limit, when an end is out of range or cannot be held."""
import math

import pytest

from tsa_topp import InfeasibleTransitionError, InvalidParameterError, Limits
from tsa_topp.pair import PairLimits, PairParams, PairTransition
from tsa_topp.pair.model import motor_torques

from ...support.problems import pair_edge_cases, pair_transition


def test_reference_move_and_its_direction():
    tr = pair_transition(-45.0, 45.0)
    assert tr.direction == 1.0 and tr.delta == pytest.approx(math.pi / 2)
    assert pair_transition(45.0, -45.0).direction == -1.0


@pytest.mark.parametrize("params, goal, match", [
    (PairParams(), 1.2, r"beyond 1 rad \(57.3°\) the joint range ends \(max_angle\)"),
    (PairParams(rest_contraction=12.6e-3, max_angle=1.5), 1.2, r"beyond 1 rad .* string 2 would be released below 0.1 mm"),
    (PairParams(rest_contraction=45e-3, max_angle=2.0, min_angle=-2.0), 0.6,
     r"string 1 would be contracted beyond 0.3 L = 50.7 mm"),
])
def test_an_end_out_of_range_names_the_bound(params, goal, match):
    with pytest.raises(InvalidParameterError, match=match):
        PairTransition(0.0, goal, params)


def test_a_rest_that_cannot_be_held_names_the_motor_torque_and_bound():
    with pytest.raises(InfeasibleTransitionError,
                       match=r"holding torque_1 at the goal \(0.8 rad \(45.84°\)\) is 35.36 mN·m .* beyond max_torque_1 = 35"):
        PairTransition(0.0, 0.8, PairParams(gravity_torque=0.52))
    # downwards the other motor holds the link
    with pytest.raises(InfeasibleTransitionError, match=r"holding torque_2 at the start .* beyond max_torque_2 = 25"):
        PairTransition(-0.9, 0.0, PairParams(gravity_torque=0.45), PairLimits.both(Limits(max_torque=25e-3)))
    with pytest.raises(InfeasibleTransitionError, match=r"holding tension_1 at the goal .* beyond max_tension_1 = 20 N"):
        PairTransition(0.0, 0.8, limits=PairLimits(max_tension_1=20.0))


def test_the_edge_cases_can_be_held_at_both_ends():
    for name, tr in pair_edge_cases().items():
        for at_goal in (False, True):
            q = tr.goal if at_goal else tr.start
            tau1, tau2, T1 = motor_torques(tr.params, q, 0.0, 0.0, tr.rest_tension(at_goal), tr.direction)
            assert max(abs(tau1), abs(tau2)) <= tr.limits.side_1.max_torque, name
