"""Ruckig baseline: safe under the TSA's exact constraints, never faster than t_f*, expansion at
the verify boundary, exact pieces, typed errors."""
import json
import math

import numpy as np
import pytest
import ruckig

from tsa_topp.analysis.cli.main import main as cli_main
from tsa_topp.baselines import ruckig_planner
from tsa_topp.baselines.ruckig_planner import (
    DEFAULT_MAX_JERK, EXPANSION_RTOL, RuckigLimits, guaranteed_limits, plan_ruckig, ruckig_trajectory,
)
from tsa_topp import (
    InfeasibleTransitionError, InvalidParameterError, Limits, PlannerError, TSAParams, Transition, model, verify,
)
from tsa_topp.phase_plane import phase_plane_profile

from ..support.problems import LIMIT_SETS, grid_transitions, reference_transition, spread_transitions


def _phase_plane_limit(tr: Transition) -> float:
    """Lower estimate of the true t_f*: t*(4000) minus its own discretization error.

    The discrete profile is conservative and first-order convergent (tests/tsa_topp), so
    t*(2000) − t*(4000) estimates the error left at K = 4000 (Richardson).
    """
    t2, t4 = phase_plane_profile(tr, 2000).duration, phase_plane_profile(tr, 4000).duration
    return t4 - max(t2 - t4, 0.0)


def _transitions():
    trs = grid_transitions(LIMIT_SETS["reference"])  # 42, every pair of 7 points, both directions
    trs += spread_transitions(4, LIMIT_SETS["tight"], seed=5) + spread_transitions(4, LIMIT_SETS["loose"], seed=5)
    return trs


def test_every_plan_is_feasible_and_not_faster_than_the_phase_plane():
    trs = _transitions()
    assert len(trs) >= 30 and {t.direction for t in trs} == {1.0, -1.0}
    ratios = []
    for tr in trs:
        guaranteed = plan_ruckig(tr, expand=False)
        traj = plan_ruckig(tr)
        for plan in (guaranteed, traj):
            r = verify(plan)
            assert r.feasible, (tr, plan.info, r.summary())
            assert r.jerk_peak <= DEFAULT_MAX_JERK * (1 + 1e-9)
            assert r.accel_jump_max < 1e-6  # continuous acceleration, hence torque
            assert r.boundary["start_acceleration_m_s2"] < 1e-9 and r.boundary["goal_acceleration_m_s2"] < 1e-9
        assert traj.duration <= guaranteed.duration * (1 + 1e-12)  # expansion never lengthens
        t_star = _phase_plane_limit(tr)
        assert traj.duration >= t_star, (tr, traj.duration, t_star)  # faster than t_f* would be a bug
        ratios.append(traj.duration / t_star)
    print(f"t_f / t_f* over {len(trs)} transitions: min {min(ratios):.3f}, median "
          f"{np.median(ratios):.3f}, max {max(ratios):.3f}")


@pytest.mark.parametrize("limits_name", ["reference", "tight"])
def test_guaranteed_box_keeps_every_bound_at_every_reachable_state(limits_name):
    """Checked with the model functions directly on a grid 16× finer than the planner's own."""
    p = TSAParams()
    lim = LIMIT_SETS[limits_name]
    for tr in [Transition(1e-3, 35e-3, p, lim), Transition(35e-3, 2e-3, p, lim), Transition(12e-3, 20e-3, p, lim)]:
        box = guaranteed_limits(tr)
        assert box.min_acceleration < 0 < box.max_acceleration and box.max_velocity > 0
        X = np.linspace(tr.start, tr.goal, 2049)[None, :]
        Xd = tr.direction * np.linspace(0.0, box.max_velocity, 1025)[:, None]
        assert np.all(np.abs(Xd) <= model.jacobian(p, X) * lim.max_speed * (1 + 1e-12))
        worst = {}
        for a in (box.min_acceleration, box.max_acceleration):  # τ increases with Ẍ: the ends suffice
            tau = model.motor_torque(p, X, Xd, a, tr.direction)
            T = model.tension(p, X, Xd, a, tr.direction)
            assert np.all(np.abs(tau) <= lim.max_torque) and np.all(T >= lim.min_tension), (tr, a)
            worst[a] = max(np.max(np.abs(tau)) / lim.max_torque, np.max(lim.min_tension / T))
        # not needlessly conservative: each end of the box touches a bound within the 1e-3 back-off
        assert all(w > 0.99 for w in worst.values()), worst


def test_trajectory_is_ruckigs_profile_exactly():
    tr = reference_transition()
    lim = RuckigLimits(0.3, 3.0, -2.5)
    traj = ruckig_trajectory(tr, lim, 400.0)
    inp = ruckig.InputParameter(1)
    inp.current_position, inp.target_position = [tr.start], [tr.goal]
    inp.max_velocity, inp.max_acceleration, inp.min_acceleration = [0.3], [3.0], [-2.5]
    inp.max_jerk = [400.0]
    ref = ruckig.Trajectory(1)
    ruckig.Ruckig(1).calculate(inp, ref)
    assert traj.duration == pytest.approx(ref.duration, rel=1e-14)
    t = np.linspace(0.0, ref.duration, 397)
    X, Xd, Xdd, Xddd = traj.derivatives(t)
    expected = np.array([[v[0] for v in ref.at_time(float(ti))] for ti in t])
    assert np.max(np.abs(X - expected[:, 0])) < 1e-12
    assert np.max(np.abs(Xd - expected[:, 1])) < 1e-10
    assert np.max(np.abs(Xdd - expected[:, 2])) < 1e-8
    assert set(np.round(np.abs(Xddd), 9)) <= {0.0, 400.0}
    assert traj.info is None and traj.warm_start is None


@pytest.mark.parametrize("start, goal", [(5e-3, 30e-3), (30e-3, 5e-3), (20e-3, 21e-3)])
def test_expansion_stops_one_step_before_verify_fails(start, goal):
    tr = Transition(start, goal)
    traj = plan_ruckig(tr)
    info = traj.info.details
    assert info["expansion_converged"]
    base = RuckigLimits(info["max_velocity_guaranteed"], info["max_acceleration_guaranteed"],
                        info["min_acceleration_guaranteed"])
    factors = [info[f"{n}_scale"] for n in ("velocity", "max_acceleration", "min_acceleration")]
    assert all(f >= 1.0 for f in factors)  # never below the guaranteed limits
    assert info["max_velocity_final"] >= base.max_velocity
    assert info["max_acceleration_final"] >= base.max_acceleration
    assert info["min_acceleration_final"] <= base.min_acceleration
    assert verify(ruckig_trajectory(tr, base.scaled(factors), DEFAULT_MAX_JERK)).feasible
    binding = [info[f"{n}_binding"] for n in ("velocity", "max_acceleration", "min_acceleration")]
    assert any(binding)
    for i, is_binding in enumerate(binding):
        more = list(factors)
        more[i] *= 1 + EXPANSION_RTOL
        beyond = verify(ruckig_trajectory(tr, base.scaled(more), DEFAULT_MAX_JERK))
        # a binding factor sits on the boundary; a non-binding one is unused by the profile
        assert beyond.feasible is (not is_binding), (i, beyond.summary())


def test_up_move_is_torque_bound():
    """5 → 30 mm: the acceleration limit rides the torque bound, the cruise never reaches the ceiling."""
    traj = plan_ruckig(reference_transition())
    assert traj.info.details["max_acceleration_binding"] and not traj.info.details["velocity_binding"]
    m = verify(traj).margins
    assert m["torque"] > 0.999 and m["speed"] < 0.95
    assert traj.duration < 0.8 * traj.info.details["duration_guaranteed_s"]  # the expansion is worth its cost


@pytest.mark.parametrize("bad", [0.0, -5.0, math.nan, math.inf, "500", True])
def test_invalid_jerk_is_refused(bad):
    with pytest.raises(InvalidParameterError, match="max_jerk"):
        plan_ruckig(reference_transition(), max_jerk=bad)


@pytest.mark.parametrize("bad", [0.0, -1e-3, 0.5, math.nan])
def test_invalid_rtol_is_refused(bad):
    with pytest.raises(InvalidParameterError, match="rtol"):
        plan_ruckig(reference_transition(), rtol=bad)


@pytest.mark.parametrize("kw", [{"x_nodes": 1}, {"v_nodes": 2.5}, {"x_nodes": True}])
def test_invalid_grid_is_refused(kw):
    with pytest.raises(InvalidParameterError, match="_nodes"):
        guaranteed_limits(reference_transition(), **kw)


def test_segment_without_admissible_constant_limits_is_infeasible():
    # T_min equal to the resting tension of a downward move: the payload may not accelerate down
    p = TSAParams()
    t_rest = model.tension(p, 0.03, 0.0, 0.0, -1.0)
    tr = Transition(0.03, 0.005, p, Limits(min_tension=t_rest))
    with pytest.raises(InfeasibleTransitionError, match="both signs"):
        plan_ruckig(tr)


def test_ruckig_rejection_is_a_planner_error_with_its_code():
    with pytest.raises(PlannerError, match=r"ErrorInvalidInput \(-100\)"):
        ruckig_trajectory(reference_transition(), RuckigLimits(0.2, 3.0, 0.0), 500.0)


def test_ruckig_error_result_is_a_planner_error_with_its_code(monkeypatch):
    class Failing:
        def __init__(self, dofs):
            pass

        def calculate(self, inp, out):
            return ruckig.Result.ErrorExecutionTimeCalculation

    monkeypatch.setattr(ruckig_planner.ruckig, "Ruckig", Failing)
    with pytest.raises(PlannerError, match=r"ErrorExecutionTimeCalculation \(-110\)"):
        plan_ruckig(reference_transition())


def test_cli_plans_with_ruckig(capsys):
    assert cli_main(["plan", "--from", "5", "--to", "30", "--method", "ruckig", "--jerk", "50", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["method"] == "ruckig" and rec["feasible"] and rec["max_jerk"] == 50.0
    assert rec["jerk_peak_m_s3"] <= 50.0 * (1 + 1e-9) and rec["accel_jump_max_m_s2"] < 1e-6
    assert rec["search_iterations"] >= 1 and rec["velocity_scale"] >= 1.0


def test_default_jerk_is_the_peak_jerk_of_the_ocp_default_plan():
    from tsa_topp.ocp import plan_ocp_jerk

    peak = verify(plan_ocp_jerk(reference_transition())).jerk_peak
    assert abs(peak / DEFAULT_MAX_JERK - 1) < 0.05, (
        f"the default OCP plan of 5 -> 30 mm now peaks at {peak} m/s³: update DEFAULT_MAX_JERK and its comment")
