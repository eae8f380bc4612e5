"""The verifier flags every broken constraint and passes a motion that keeps them."""
import numpy as np
import pytest

from tsa_topp import Limits, Trajectory, model, plan_phase_plane, verify

from ..problems import reference_transition
from .test_trajectory import quintic

TR = reference_transition()


@pytest.fixture(scope="module")
def bang():
    return plan_phase_plane(TR)


def test_slow_motion_passes():
    r = verify(quintic(TR, 1.0))
    assert r.feasible, r.summary()
    assert r.margins["torque"] < 1 and r.margins["speed"] < 1 and r.margins["tension"] > 1
    assert r.accel_jump_max == 0.0


@pytest.mark.parametrize("name, limits", [
    ("torque", Limits(max_torque=34.5e-3)),
    ("speed", Limits(max_speed=990.0)),
    ("tension", Limits(min_tension=5.1)),
])
def test_each_broken_constraint_is_flagged(bang, name, limits):
    r = verify(bang, TR.with_limits(limits))
    assert not r.feasible
    assert r.checks[name].violation > 1e-3
    assert any(p.startswith(name) for p in r.problems)
    others = [k for k in r.checks if k != name]
    assert all(r.checks[k].violation <= 1e-6 for k in others)


def test_fast_quintic_breaks_torque_and_tension():
    r = verify(quintic(TR, 0.08))
    assert not r.feasible and r.checks["torque"].ratio > 1 and r.checks["tension"].ratio < 1


def test_wrong_goal_and_reversal_are_flagged():
    c = np.array([6, -15, 10, 0, 0, 0], float)[:, None] / np.array([0.5**5, 0.5**4, 0.5**3, 1, 1, 1])[:, None]
    wrong = Trajectory.from_path_pieces(TR, [0.0, 0.5], c * 0.98)
    r = verify(wrong)
    assert not r.feasible and r.boundary["goal_position_m"] == pytest.approx(0.02 * 0.025, rel=1e-6)
    back = Trajectory(TR, [0.0, 1.0], [[-0.05], [0.05], [0.005]])  # X = 5 mm + 0.05 t − 0.05 t²
    assert not verify(back).monotone


@pytest.mark.parametrize("limits", [None, Limits(max_torque=34.5e-3, max_speed=990.0, min_tension=5.1)])
def test_report_is_the_model_on_every_piece_from_end_to_end(bang, limits):
    # the same samples evaluated the straightforward way: per-sample piece index, the general
    # Trajectory.derivatives and the model functions one by one
    tr = TR if limits is None else TR.with_limits(limits)
    r = verify(bang, tr)
    n = bang.breaks.size - 1
    m = max(5, int(np.ceil(20000 / n)))
    piece = np.repeat(np.arange(n), m)
    h = np.diff(bang.breaks)
    t = np.minimum(bang.breaks[piece] + np.tile(np.linspace(0, 1, m), n) * h[piece], bang.breaks[piece + 1])
    X, Xd, Xdd, Xddd = bang.derivatives(t, piece)
    p, lim = tr.params, tr.limits
    tau = model.motor_torque(p, X, Xd, Xdd, tr.direction)
    T = model.tension(p, X, Xd, Xdd, tr.direction)
    speed = np.abs(Xd) / (model.jacobian(p, X) * lim.max_speed)
    assert r.n_samples == t.size
    assert r.checks["torque"].ratio == np.max(np.abs(tau)) / lim.max_torque
    assert r.checks["torque"].t_worst == t[np.argmax(np.abs(tau))]
    assert r.checks["speed"].ratio == pytest.approx(np.max(speed), rel=1e-15)
    assert r.checks["tension"].ratio == np.min(T) / lim.min_tension
    assert r.checks["tension"].X_worst == X[np.argmin(T)]
    assert r.jerk_peak == np.max(np.abs(Xddd))
    inner = bang.breaks[1:-1]
    jumps = bang.derivatives(inner, piece=np.arange(1, n))[2] - bang.derivatives(inner, piece=np.arange(n - 1))[2]
    assert r.accel_jump_max == np.max(np.abs(jumps))
    end = bang.derivatives([bang.duration], piece=np.array([n - 1]))
    assert r.boundary["goal_position_m"] == abs(end[0][0] - TR.goal)
    assert r.boundary["goal_velocity_m_s"] == abs(end[1][0])
    assert r.feasible == (limits is None)
