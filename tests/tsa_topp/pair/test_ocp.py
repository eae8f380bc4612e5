"""The pair's smooth OCPs (tsa_topp.pair.ocp): t_f* reproduced at w_x = 0, torques continuous on
both motors in the jerk variant, the Pareto front and its knee, warm starts. Reference values come
from other code: the pair phase plane for t_f*, verify_pair for feasibility and continuity."""
import numpy as np
import pytest

from tsa_topp.pair import pair_profile, verify_pair
from tsa_topp.pair.model import motor_torques
from tsa_topp.pair.ocp import DEFAULT_SMOOTHING, get_pair_planner, pair_pareto_sweep, plan_pair_ocp, plan_pair_ocp_jerk
from tsa_topp.ocp import knee

from ...problems import pair_reference_cases, reference_pair_transitions


@pytest.fixture(scope="module")
def reference():
    tr = reference_pair_transitions()[0]
    return tr, pair_profile(tr, 2000).duration


@pytest.mark.parametrize("case", ["reference -45° -> +45°", "no gravity -45° -> +45°", "1° at 10°",
                                  "different strings -30° -> +50°", "T_max 40 N"])
def test_time_optimal_limit_reproduces_the_phase_plane(case):
    tr = pair_reference_cases()[case]
    t_star = pair_profile(tr, 2000).duration
    traj = plan_pair_ocp(tr)
    rep = verify_pair(traj)
    assert rep.feasible, rep.summary()
    assert traj.degree == 2 and traj.breaks.size == 101 and traj.info["status"] == "Solve_Succeeded"
    # within 0.5 % of t_f*, never faster than it beyond the phase plane's own error (~2.5e-4 at K = 2000)
    assert t_star * (1 - 5e-4) <= traj.duration <= t_star * 1.005, (traj.duration, t_star)


def test_jerk_variant_has_continuous_torques_on_both_motors(reference):
    tr, t_star = reference
    traj = plan_pair_ocp_jerk(tr)
    rep = verify_pair(traj)
    assert rep.feasible, rep.summary()
    assert traj.degree == 3 and rep.accel_jump_max < 1e-6
    assert rep.torque_jump_max < 1e-9 and rep.tension_jump_max < 1e-6  # N·m, N
    assert rep.boundary["start_acceleration_m_s2"] < 1e-8 and rep.boundary["goal_acceleration_m_s2"] < 1e-8
    # the torques leave and reach the holding torques of the plan's own end tensions without a step
    smp = traj.evaluate([0.0, traj.duration])
    for k, q in enumerate((tr.start, tr.goal)):
        hold = motor_torques(tr.params, q, 0.0, 0.0, smp.tension_2[k], tr.direction)
        assert abs(smp.torque_1[k] - hold[0]) < 1e-6 * 35e-3 and abs(smp.torque_2[k] - hold[1]) < 1e-6 * 35e-3
    assert traj.info["smoothing_weight"] == DEFAULT_SMOOTHING["ocp-jerk"]
    assert t_star < traj.duration <= 1.05 * t_star


def test_sweep_is_monotone_and_the_default_is_its_knee(reference):
    tr, t_star = reference
    pts = pair_pareto_sweep(tr, [1e-8, 1e-7, 2e-7, 4e-7, 1e-6])
    assert all(p.feasible for p in pts)
    assert all(np.diff([p.jerk_peak for p in pts]) < 0) and all(np.diff([p.duration for p in pts]) > 0)
    assert knee(pts, t_star).weight == DEFAULT_SMOOTHING["ocp-jerk"]  # 4e-7 is 6.9 % slower (measured)
    pts = pair_pareto_sweep(tr, [0.0, 1e-4, 1e-3], "ocp")
    assert all(np.diff([p.duration for p in pts]) > 0) and all(p.feasible and np.isinf(p.jerk_peak) for p in pts)


def test_refining_the_grid_approaches_t_f_star_from_above(reference):
    tr, t_star = reference
    t50, t100 = (plan_pair_ocp(tr, intervals=n).duration for n in (50, 100))
    assert t_star < t100 < t50 and (t100 - t_star) < 0.7 * (t50 - t_star)


def test_warm_start_and_the_cached_problem(reference):
    tr, _ = reference
    cold = plan_pair_ocp_jerk(tr, smoothing_weight=1e-7)
    again = plan_pair_ocp_jerk(tr, smoothing_weight=1e-7, warm_start=cold)
    from_other = plan_pair_ocp_jerk(tr, smoothing_weight=1e-7, warm_start=plan_pair_ocp_jerk(tr, smoothing_weight=5e-7))
    assert again.info["warm_start"] == "solution" and again.info["iterations"] <= 3 < cold.info["iterations"]
    for traj in (again, from_other):
        assert verify_pair(traj).feasible and traj.duration == pytest.approx(cold.duration, rel=1e-6)
    assert get_pair_planner(tr.params, tr.limits, 100, "ocp-jerk") is get_pair_planner(tr.params, tr.limits, 100, "ocp-jerk")
