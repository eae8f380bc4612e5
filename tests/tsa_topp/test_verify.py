"""The verifier flags every broken constraint and passes a motion that keeps them."""
import math

import numpy as np
import pytest

from tsa_topp import Limits, PlanInfo, Trajectory, Transition, model, plan_phase_plane, verify
from tsa_topp.verify import piece_extremes, piece_reach

from ..support.problems import reference_transition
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


# --------------------------------------------------------------------------- the tolerance, pinned
# A rest-to-rest quintic X(t) of 250 ms on 5 -> 30 mm, cut into three pieces so that the worst point of
# the judged constraint lies strictly inside the middle piece, at 0.37 of it (no node, and none of
# the points of a sparse 5-per-piece sampling, lands on it). Its worst value is found here without
# verify's sampling: by a bounded scalar optimization of the model along the polynomial, evaluated
# with numpy's own polyval; the limit is then set to put the worst point exactly k·tol beyond it.
_TF = 0.25  # s: fast enough that the torque peaks while accelerating, not at the goal
_QUINTIC = np.array([6.0, -15.0, 10.0, 0.0, 0.0, 0.0]) / np.array([_TF**5, _TF**4, _TF**3, 1.0, 1.0, 1.0])


def _state(t):
    """X, Ẋ, Ẍ of the quintic at times t (global polynomial, numpy.polyval)."""
    c = _QUINTIC * TR.delta + np.array([0, 0, 0, 0, 0, TR.start])
    return tuple(np.polyval(np.polyder(c, k), t) for k in range(3))


def _quantity(name, t):
    """The judged model quantity at times t: |τ| [N·m], |θ̇| [rad/s] or −T [N] (larger is worse)."""
    X, Xd, Xdd = _state(np.asarray(t, float))
    st = model.motor_state(TR.params, X, Xd, Xdd, TR.direction)
    return {"torque": np.abs(st.torque), "speed": np.abs(st.theta_dot), "tension": -st.tension}[name]


def _true_worst(name):
    from scipy.optimize import minimize_scalar

    grid = np.linspace(0.0, _TF, 2001)
    i = int(np.argmax(_quantity(name, grid)))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, grid.size - 1)]
    res = minimize_scalar(lambda t: -float(_quantity(name, t)), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-13})
    return float(res.x), -float(res.fun)


def _cut_around(t_star, where=0.37):
    """The quintic as three pieces with t_star at ``where`` of the middle one (local coefficients)."""
    h = min(0.2, 0.8 * t_star / where, 0.8 * (_TF - t_star) / (1.0 - where))
    a = t_star - where * h
    breaks = np.array([0.0, a, a + h, _TF])
    c = _QUINTIC * TR.delta + np.array([0, 0, 0, 0, 0, TR.start])
    local = []
    for b in breaks[:-1]:  # Taylor shift of the global polynomial to the piece's left end
        local.append([np.polyval(np.polyder(c, k), b) / math.factorial(k) for k in range(5, -1, -1)])
    return Trajectory(TR, breaks, np.array(local).T, PlanInfo("quintic in three pieces (test)"))


def _limits_for(name, worst, excess):
    """Limits putting the worst value ``excess`` (relative) beyond the judged bound, the others slack."""
    loose = dict(max_torque=1.0, max_speed=1e5, min_tension=1e-3)
    if name == "torque":
        loose["max_torque"] = worst / (1.0 + excess)
    elif name == "speed":
        loose["max_speed"] = worst / (1.0 + excess)
    else:  # T_min = −worst is the lowest tension: ratio T/T_min = 1 − excess
        loose["min_tension"] = -worst / (1.0 - excess)
    return Limits(**loose)


@pytest.mark.parametrize("name", ["torque", "speed", "tension"])
def test_a_violation_of_twice_tol_strictly_inside_a_piece_is_flagged_and_half_tol_is_not(name):
    t_star, worst = _true_worst(name)
    traj = _cut_around(t_star)
    h = np.diff(traj.breaks)
    inside = (t_star - traj.breaks[1]) / h[1]
    assert 0.3 < inside < 0.45, inside  # away from the nodes
    tol = 1e-6
    for excess, flagged in ((2.0 * tol, True), (0.5 * tol, False)):
        tr = TR.with_limits(_limits_for(name, worst, excess))
        # the construction: neither the nodes nor 5 evenly spaced samples per piece see it
        sparse = (traj.breaks[:-1, None] + np.linspace(0.0, 1.0, 5) * h[:, None]).ravel()
        limit_value = {"torque": tr.limits.max_torque, "speed": tr.limits.max_speed,
                       "tension": -tr.limits.min_tension}[name]
        assert np.max(_quantity(name, sparse)) < limit_value * (1.0 - 1e-4 if name != "tension" else 1.0 + 1e-4)
        r = verify(traj, tr, tol=tol)
        assert any(p.startswith(name) for p in r.problems) is flagged, (excess, r.summary())
        assert r.feasible is not flagged, r.summary()
        # the reported worst is the true one to far better than tol (dense sampling)
        assert r.checks[name].violation == pytest.approx(excess, abs=0.1 * tol)
        assert traj.breaks[1] < r.checks[name].t_worst < traj.breaks[2]


def test_the_tolerance_is_the_callers():
    # the same 2·tol violation is accepted under a tolerance of 4·tol: tol is what decides
    t_star, worst = _true_worst("torque")
    tr = TR.with_limits(_limits_for("torque", worst, 2e-6))
    assert not verify(_cut_around(t_star), tr, tol=1e-6).feasible
    assert verify(_cut_around(t_star), tr, tol=4e-6).feasible


def test_the_requested_device_is_judged_not_the_plans_own():
    # a plan made for the nominal device, judged as the move of a 30 % heavier payload: verify
    # evaluates the model with the requested device, so the heavier payload's torque is seen
    from dataclasses import replace

    plan = plan_phase_plane(TR)
    heavy = Transition(TR.start, TR.goal, replace(TR.params, mass=1.3 * TR.params.mass), TR.limits)
    assert verify(plan).feasible
    r = verify(plan, heavy)
    assert not r.feasible and r.checks["torque"].violation > 0.01, r.summary()
    # and the nominal judged as nominal through the argument is the plan's own verdict
    assert verify(plan, TR).checks["torque"].ratio == verify(plan).checks["torque"].ratio


@pytest.mark.parametrize("name", ["torque", "speed", "tension"])
@pytest.mark.parametrize("min_samples", [15, 60, 20000])
def test_the_sampling_error_estimate_covers_what_the_samples_miss(name, min_samples):
    # between samples the true worst ratio can exceed the sampled one; verify's estimate of that
    # (|Δ²r| / 8) must cover the miss measured against the true worst, on sparse and dense sampling
    t_star, worst = _true_worst(name)
    traj = _cut_around(t_star)
    tr = TR.with_limits(_limits_for(name, worst, 0.0))  # true worst ratio exactly 1
    r = verify(traj, tr, min_samples=min_samples)
    miss = r.checks[name].violation - 0.0  # ≤ 0: the sampled worst falls short of the true one
    assert -miss <= r.sampling_error[name] * (1 + 1e-9) + 1e-12, (miss, r.sampling_error[name])
    if min_samples == 20000:
        assert r.sampling_error[name] < 0.1 * r.tol  # dense sampling: far below the tolerance
    else:
        assert -miss > 1e-7  # the sparse samples do miss it


def test_ties_go_to_the_first_sample_in_time_and_nan_is_the_worst():
    # constant speed over 600 pieces (several of verify's blocks): the tension m Ẍ + b Ẋ + m g + F_c
    # is the same at every sample, so the worst tension is a tie that the first sample must win
    n, v = 600, 0.05
    breaks = np.linspace(0.0, 0.4, n + 1)
    coeffs = np.vstack([np.full(n, v), TR.start + v * breaks[:-1]])
    r = verify(Trajectory(TR, breaks, coeffs))
    T = model.tension(TR.params, TR.start, v, 0.0, TR.direction)
    assert r.checks["tension"].worst == T and r.checks["tension"].t_worst == 0.0
    assert r.checks["tension"].X_worst == TR.start
    assert r.n_samples == n * max(5, math.ceil(20000 / n))
    # past X = 0 the model is undefined (NaN): the NaN sample is the worst, and not feasible
    # (X = 5 mm − 0.1 m/s · t crosses zero at t = 50 ms, inside the first of two pieces)
    back = Trajectory(TR, [0.0, 0.1, 0.2], [[-0.1, -0.1], [TR.start, TR.start - 0.01]])
    with np.errstate(invalid="ignore"):
        rb = verify(back)
    c = rb.checks["torque"]
    assert not rb.feasible and math.isnan(c.ratio)
    m = max(5, math.ceil(20000 / 2))
    first_nan = 0.1 * math.ceil(0.05 / 0.1 * (m - 1)) / (m - 1)  # the first sample past X = 0
    assert c.t_worst == pytest.approx(first_nan, abs=1e-12) and c.X_worst < 0.0


def test_piece_extremes_is_the_same_along_rows_and_columns():
    # verify lays its samples out one piece per column, the pair verifier one per row
    rng = np.random.default_rng(4)
    signed = rng.normal(size=(7, 9))
    worst, miss = piece_extremes(signed, np.abs(signed), True, axis=1)
    worst_t, miss_t = piece_extremes(signed.T.copy(), np.abs(signed.T), True, axis=0)
    np.testing.assert_array_equal(worst, worst_t)
    np.testing.assert_array_equal(miss, miss_t)
    # against the definition, written out: max |s[j+1] − 2 s[j] + s[j−1]| / 8 per piece
    d2 = [max(abs(row[j + 1] - 2 * row[j] + row[j - 1]) for j in range(1, 8)) / 8 for row in signed]
    np.testing.assert_allclose(miss, d2, rtol=1e-14)
    assert piece_reach(signed, np.abs(signed), True) == pytest.approx(max(np.abs(signed).max(axis=1) + d2), rel=1e-14)
