"""The piecewise-polynomial base every device's trajectory shares: channels, evaluation, layout."""
import numpy as np
import pytest

from tsa_topp import InvalidParameterError
from tsa_topp.piecewise import PiecewiseMotion, PlannedMotion, derivative, horner
from tsa_topp.plan_info import PlanInfo


class TwoChannels(PiecewiseMotion):
    """A test device: a motion y and a second channel z on the same breaks."""

    CHANNELS = ("y", "z")


BREAKS = [0.0, 0.5, 1.5]
Y = np.array([[1.0, -2.0], [0.0, 3.0], [2.0, 0.25]])  # y = t² + 2 on piece 0, −2τ² + 3τ + 0.25 on piece 1
Z = np.array([[4.0, 7.0]])                            # z piecewise constant


def test_values_follow_each_piece_and_rest_outside():
    m = TwoChannels(BREAKS, Y, Z)
    t = np.array([-1.0, 0.25, 0.5, 1.0, 1.5, 3.0])
    y, yd, ydd, yddd = m.values("y", t)
    np.testing.assert_allclose(y, [2.0, 2.0625, 0.25, 1.25, 1.25, 1.25], rtol=1e-15)  # held outside
    np.testing.assert_allclose(yd, [0.0, 0.5, 3.0, 1.0, -1.0, 0.0], rtol=1e-15)       # rest outside
    np.testing.assert_array_equal(ydd, [0.0, 2.0, -4.0, -4.0, -4.0, 0.0])
    assert np.all(yddd == 0.0)
    z, zd = m.values("z", t, orders=(0, 1))
    np.testing.assert_array_equal(z, [4.0, 4.0, 7.0, 7.0, 7.0, 7.0])
    assert np.all(zd == 0.0)
    # an explicit piece gives the one-sided value at a break
    assert m.values("y", [0.5], piece=np.array([0]), orders=(0,))[0][0] == 2.25
    assert m.degree == 2 and m.duration == 1.5


def test_piece_ends_and_derivative_coefficients():
    m = TwoChannels(BREAKS, Y, Z)
    start, end = m.piece_ends(0)
    np.testing.assert_array_equal(start, [2.0, 0.25])
    np.testing.assert_allclose(end, [2.25, 1.25], rtol=1e-15)
    np.testing.assert_array_equal(m.piece_ends(1, "z")[0], [0.0, 0.0])
    np.testing.assert_array_equal(derivative(Y, 1), [[2.0, -4.0], [0.0, 3.0]])
    np.testing.assert_array_equal(derivative(Y, 5), np.zeros((1, 2)))
    assert horner(np.array([1.0, -1.0, 2.0]), 3.0) == 8.0


@pytest.mark.parametrize("block", [None, 4, 100])
def test_dense_layout_covers_every_piece_end_to_end(block):
    m = TwoChannels(BREAKS, Y, Z)
    parts = list(m.dense_layout(10, 3, block))
    t = np.concatenate([p[1] for p in parts])
    assert t.shape == (2, 5) and len(parts) == (1 if block is None or block >= 10 else 2)
    np.testing.assert_array_equal(t[:, 0], [0.0, 0.5])
    np.testing.assert_array_equal(t[:, -1], [0.5, 1.5])
    np.testing.assert_array_equal(np.concatenate([p[2] for p in parts]), t - np.array([[0.0], [0.5]]))


@pytest.mark.parametrize("breaks, y, z, match", [
    ([0.0, 1.0, 0.5], Y, Z, "increase strictly"),
    ([0.1, 0.5, 1.5], Y, Z, "start at 0"),
    ([0.0, 1.5], Y, Z, r"y must have shape \(deg\+1, 1\) for breaks of shape \(2,\)"),
    (BREAKS, Y, [[1.0, np.nan]], "must be finite"),
    (BREAKS, Y, [[np.inf, -np.inf]], "must be finite"),
    ([0.0, np.nan, 1.5], Y, Z, "must be finite"),
    ([0.0, 0.5, np.inf], Y, Z, "must be finite"),
    ([0.0, 0.5, 0.5], Y, Z, "increase strictly"),
    ([0.0], Y, Z, "breaks must have shape"),
])
def test_malformed_pieces_are_refused_naming_the_channel(breaks, y, z, match):
    with pytest.raises(InvalidParameterError, match=match):
        TwoChannels(breaks, y, z)


def test_a_missing_or_extra_channel_is_refused():
    with pytest.raises(InvalidParameterError, match=r"takes 2 coefficient arrays \(y, z\), got 1"):
        TwoChannels(BREAKS, Y)
    with pytest.raises(InvalidParameterError, match="got 3"):
        TwoChannels(BREAKS, Y, Z, Z)


class Move:
    """A test device's move: ends in metres."""

    def __init__(self, start, goal):
        self.start, self.goal, self.delta = start, goal, goal - start


class Planned(PlannedMotion):
    CHANNELS, MOVE = ("y", "z"), Move


def test_a_planned_motion_checks_its_move_and_report_and_builds_from_path_pieces():
    move = Move(1.0, 3.0)
    s = np.array([[0.5, -0.5], [0.0, 1.0], [0.0, 0.5]])  # s = t²/2, then 0.5 + τ − τ²/2 on [0, 1]
    m = Planned.from_path_pieces(move, [0.0, 1.0, 2.0], s, [[4.0, 7.0]], info=PlanInfo("test"))
    np.testing.assert_array_equal(m.y, [[1.0, -1.0], [0.0, 2.0], [1.0, 2.0]])  # y = 1 + 2 s
    assert m.info.method == "test" and m.warm_start is None and m.transition is move
    assert repr(m) == "Planned(test, 1 -> 3, t_f = 2000 ms, 2 pieces)"
    with pytest.raises(InvalidParameterError, match="Planned.transition"):
        Planned("x", [0.0, 1.0], [[1.0]], [[2.0]])
    with pytest.raises(InvalidParameterError, match="Planned.info"):
        Planned(move, [0.0, 1.0], [[1.0]], [[2.0]], info="phase-plane")
