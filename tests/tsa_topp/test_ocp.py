"""Tests of the smooth time-optimal OCP planner (tsa_topp.ocp), issue 4.

Reference values come from other code: the phase-plane planner (a different algorithm) for t_f*,
and the exact verifier for feasibility, jerk and acceleration jumps.
"""
from __future__ import annotations

import json
import math

import numpy as np
import pytest

from tsa_topp import (InfeasibleTransitionError, InvalidParameterError, Transition, model, PlannerError,
                      phase_plane_profile, plan_phase_plane, verify)
from tsa_topp.ocp import (DEFAULT_SMOOTHING, DEFAULT_TIME_BUDGET, OCPSolution, cached_ocp, knee, pareto_sweep, plan_ocp,
                          plan_ocp_jerk)
from tsa_topp.ocp.pareto import jerk_metrics

from ..support.problems import reference_transition, spread_transitions

#: measured: N = 100 → 200 changes t_f by 0.16 % (ocp, first order in 1/N) and 0.09 % (ocp-jerk)
REFINEMENT_TOL = 0.3e-2


@pytest.fixture(scope="module")
def reference():
    tr = reference_transition()
    return tr, plan_phase_plane(tr).duration


def test_time_optimal_limit_reproduces_phase_plane():
    trs = [reference_transition()] + spread_transitions(10)
    assert {t.direction for t in trs} == {1.0, -1.0}
    for tr in trs:
        t_star = plan_phase_plane(tr).duration
        traj = plan_ocp(tr, intervals=100, smoothing_weight=0.0)
        rep = verify(traj)
        assert rep.feasible, rep.summary()
        assert traj.degree == 2 and traj.breaks.size == 101
        # within 0.5 % of t_f*, and never faster than it (phase-plane K=2000 is ~0.03 % above the limit)
        assert t_star * (1 - 1e-3) <= traj.duration <= t_star * 1.005, (tr, traj.duration, t_star)
        assert traj.info.details["solver_status"] == "Solve_Succeeded"
        assert traj.info.details["cost_smooth"] == 0.0
        assert traj.info.details["cost_time"] == pytest.approx(traj.duration, rel=1e-9)


def test_jerk_variant_is_smooth_rest_to_rest(reference):
    tr, t_star = reference
    traj = plan_ocp_jerk(tr, intervals=100)
    rep = verify(traj)
    assert rep.feasible, rep.summary()
    assert traj.degree == 3
    assert rep.accel_jump_max < 1e-6  # continuous Ẍ, hence torque
    assert rep.boundary["start_acceleration_m_s2"] < 1e-6
    assert rep.boundary["goal_acceleration_m_s2"] < 1e-6
    # torque leaves and reaches the holding torque without a step (bang-bang jumps to ±τ_n)
    d = tr.direction
    tau = traj.evaluate([0.0, traj.duration]).torque
    hold = [model.motor_torque(tr.params, x, 0.0, 0.0, d) for x in (tr.start, tr.goal)]
    assert np.allclose(tau, hold, rtol=0, atol=1e-6 * tr.limits.max_torque)
    # the default is a 5 % time budget: slower than the limit by exactly what it allows
    assert traj.info.details["time_budget"] == DEFAULT_TIME_BUDGET["ocp-jerk"] == 0.05
    assert traj.info.details["smoothing_weight"] is None
    assert t_star < traj.duration <= 1.05 * t_star * (1 + 1e-8)
    assert traj.info.details["cost_smooth"] > 0.0


# t_f* of the budget from the phase plane (another algorithm), not from the OCP's own report
BUDGET_MOVES = [(5e-3, 30e-3), (30e-3, 5e-3), (5e-3, 5.5e-3), (20e-3, 20.01e-3), (1e-3, 40e-3)]


@pytest.mark.parametrize("start, goal", BUDGET_MOVES)
def test_time_budget_sets_the_duration_on_every_stroke(start, goal):
    # a fixed weight gives +5 % on 5 -> 30 mm but +24 % on 0.5 mm and 2.7 x on 10 µm (measured);
    # the budget is the same fraction of each move's own limit
    tr = Transition(start, goal)
    t_star = phase_plane_profile(tr).duration
    traj = plan_ocp_jerk(tr)
    rep = verify(traj)
    assert rep.feasible and rep.accel_jump_max < 1e-6, rep.summary()
    assert traj.duration == pytest.approx(1.05 * t_star, rel=1e-7)
    assert traj.info.details["t_f_star_s"] == pytest.approx(t_star, rel=1e-12)


def test_budget_plan_is_the_smoothest_within_its_time(reference):
    # any plan no slower than the budget's t_f is a candidate of its NLP, so none is smoother:
    # the weight plan of the old default (t_f = 1.04991 t_f*) and every faster budget
    tr, _ = reference
    budget = plan_ocp_jerk(tr, time_budget=0.05)
    weight = plan_ocp_jerk(tr, smoothing_weight=4e-7)
    assert weight.duration <= budget.duration
    assert jerk_metrics(budget)["jerk_sq"] <= jerk_metrics(weight)["jerk_sq"] * (1 + 1e-6)
    pts = pareto_sweep(tr, budgets=[0.02, 0.05, 0.1, 0.2])
    assert all(p.feasible for p in pts) and [p.time_budget for p in pts] == [0.02, 0.05, 0.1, 0.2]
    assert all(np.diff([p.jerk_sq for p in pts]) < 0) and all(np.diff([p.duration for p in pts]) > 0)


def test_budget_below_the_grid_resolution_is_refused_naming_it(reference):
    # at N = 100 the fastest jerk-continuous plan is ~1 % over t_f* (1.0104 measured, ~1/N)
    tr, _ = reference
    with pytest.raises(InfeasibleTransitionError, match=r"time_budget = 0.005 \(0.5 %\) is too tight for ocp-jerk at N = 100"):
        plan_ocp_jerk(tr, time_budget=0.005)
    assert plan_ocp_jerk(tr, time_budget=0.005, intervals=400).duration <= 1.005 * phase_plane_profile(tr).duration * (1 + 1e-8)


def test_paper_variant_takes_a_budget_too(reference):
    tr, t_star = reference
    traj = plan_ocp(tr, time_budget=0.1)
    assert verify(traj).feasible and traj.info.details["time_budget"] == 0.1
    assert traj.duration == pytest.approx(1.1 * phase_plane_profile(tr).duration, rel=1e-7)
    assert plan_ocp(tr).info.details["time_budget"] is None  # the paper variant defaults to time-optimal


@pytest.mark.parametrize("budget", [0.0, -0.05, 11.0, float("nan"), "5%", True])
def test_bad_budget_is_a_typed_error(budget):
    with pytest.raises(InvalidParameterError, match="time_budget"):
        plan_ocp_jerk(reference_transition(), time_budget=budget)


def test_budget_and_weight_together_are_refused():
    with pytest.raises(InvalidParameterError, match="either time_budget"):
        plan_ocp_jerk(reference_transition(), time_budget=0.05, smoothing_weight=4e-7)


def test_sweep_is_monotone(reference):
    tr, t_star = reference
    pts = pareto_sweep(tr, [1e-9, 1e-8, 1e-7, 1e-6, 1e-5], "ocp-jerk", intervals=100)
    assert all(p.feasible for p in pts)
    peaks = [p.jerk_peak for p in pts]
    durations = [p.duration for p in pts]
    assert all(np.diff(peaks) < 0), peaks
    assert all(np.diff(durations) > 0), durations
    assert all(np.diff([p.jerk_sq for p in pts]) < 0)
    assert durations[0] > t_star
    k = knee(pts, t_star)
    assert k.duration <= 1.05 * t_star and k.weight == 1e-7  # 1e-6 is 8 % slower (measured)
    # the paper variant trades t_f for ∫Ẍ² ds, its acceleration still jumps
    pts = pareto_sweep(tr, [0.0, 1e-4, 1e-3, 1e-2], "ocp", intervals=100)
    assert all(np.diff([p.duration for p in pts]) > 0)
    assert all(p.feasible and math.isinf(p.jerk_peak) for p in pts)


@pytest.mark.parametrize("plan", [plan_ocp, plan_ocp_jerk])
def test_refining_the_grid_converges(reference, plan):
    # under a weight (under a budget t_f is set by the budget, whatever N)
    tr, t_star = reference
    w = DEFAULT_SMOOTHING["ocp" if plan is plan_ocp else "ocp-jerk"]
    t50, t100, t200 = (plan(tr, intervals=n, smoothing_weight=w).duration for n in (50, 100, 200))
    assert abs(t200 - t100) < abs(t100 - t50)
    assert abs(t200 - t100) < REFINEMENT_TOL * t200
    if plan is plan_ocp:  # approaches the bang-bang limit from above
        assert t_star < t200 < t100 < t50


def test_warm_start_does_not_change_the_answer(reference):
    tr, _ = reference
    cold = plan_ocp_jerk(tr, intervals=100, smoothing_weight=3e-7)
    from_solution = plan_ocp_jerk(tr, intervals=100, smoothing_weight=3e-7, warm_start=cold)
    other = plan_ocp_jerk(tr, intervals=100, smoothing_weight=1e-6)
    from_other = plan_ocp_jerk(tr, intervals=100, smoothing_weight=3e-7, warm_start=other)
    from_bang_bang = plan_ocp_jerk(tr, intervals=100, smoothing_weight=3e-7, warm_start=plan_phase_plane(tr))
    assert isinstance(cold.warm_start, OCPSolution) and cold.warm_start.problem.variant == "ocp-jerk"
    assert plan_phase_plane(tr).warm_start is None  # only an OCP plan carries a solution to start from
    assert from_solution.info.details["warm_start"] == "solution"
    assert from_bang_bang.info.details["warm_start"] == "trajectory"
    assert from_solution.info.details["iterations"] <= 3 < cold.info.details["iterations"]
    t = np.linspace(0.0, cold.duration, 301)
    for traj in (from_solution, from_other, from_bang_bang):
        assert verify(traj).feasible
        assert traj.duration == pytest.approx(cold.duration, rel=1e-6)
        assert np.max(np.abs(traj.evaluate(t).X - cold.evaluate(t).X)) < 1e-7  # m


def test_fatrop_matches_ipopt_on_the_paper_variant(reference):
    tr, _ = reference
    a = plan_ocp(tr, intervals=100, solver="ipopt")
    b = plan_ocp(tr, intervals=100, solver="fatrop")
    assert b.info.details["solver"] == "fatrop" and verify(b).feasible
    assert b.duration == pytest.approx(a.duration, rel=1e-5)


def test_build_once():
    tr = reference_transition()
    p1 = cached_ocp(tr.params, tr.limits, 100, "ocp", "ipopt")
    plan_ocp(tr, intervals=100)
    assert cached_ocp(tr.params, tr.limits, 100, "ocp", "ipopt") is p1


@pytest.mark.parametrize("weight", [-1e-7, float("nan"), float("inf"), "1e-7"])
def test_bad_weight_is_a_typed_error(weight):
    with pytest.raises(InvalidParameterError, match="smoothing_weight"):
        plan_ocp_jerk(reference_transition(), smoothing_weight=weight)


def test_bad_options_are_typed_errors():
    tr = reference_transition()
    with pytest.raises(InvalidParameterError, match="intervals = 5"):
        plan_ocp(tr, intervals=5)
    with pytest.raises(InvalidParameterError, match="solver 'snopt' unknown"):
        plan_ocp(tr, solver="snopt")
    with pytest.raises(InvalidParameterError, match="max_jerk = -1"):
        plan_ocp_jerk(tr, max_jerk=-1.0)


def test_solver_failure_is_a_planner_error_with_status():
    # 10 µm/s³ would need ~40 s for 25 mm, beyond the 100 × t_f* the transcription admits
    with pytest.raises(PlannerError, match=r"ipopt did not converge.*status Infeasible_Problem_Detected after \d+ iterations"):
        plan_ocp_jerk(reference_transition(), smoothing_weight=4e-7, max_jerk=1e-5)
    # under a budget the same fault is the budget's: a typed infeasibility naming both bounds
    with pytest.raises(InfeasibleTransitionError, match=r"too tight .* and \|jerk\| <= max_jerk = 1e-05 m/s³"):
        plan_ocp_jerk(reference_transition(), max_jerk=1e-5)


def test_hard_jerk_bound_is_kept(reference):
    tr, _ = reference
    traj = plan_ocp_jerk(tr, smoothing_weight=0.0, max_jerk=500.0)
    rep = verify(traj)
    assert rep.feasible and rep.jerk_peak <= 500.0 * (1 + 1e-6)
    assert rep.jerk_peak > 450.0  # the bound is what limits the plan


def test_cli_json_reports_the_ocp_fields(capsys):
    from tsa_topp.analysis.cli.main import main

    assert main(["plan", "--from", "30", "--to", "5", "--method", "ocp-jerk", "--smoothing", "2e-7",
                 "--intervals", "60", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["method"] == "ocp-jerk" and rec["feasible"] is True
    assert rec["smoothing_weight"] == 2e-7 and rec["intervals"] == 60 and rec["solver"] == "ipopt"
    assert rec["iterations"] > 0 and rec["accel_jump_max_m_s2"] < 1e-6


# --------------------------------------------------------------------------- the scaffolding every device shares
@pytest.mark.parametrize("device, variant, nz, nu, rows", [
    ("single", "ocp", 3, 1, 3), ("single", "ocp-jerk", 4, 1, 3),
    ("pair", "ocp", 3, 3, 6), ("pair", "ocp-jerk", 5, 2, 6),  # T₂ two controls / a state and its rate
])
def test_one_transcription_lays_out_every_devices_stage(device, variant, nz, nu, rows):
    from tsa_topp import Limits, TSAParams
    from tsa_topp.ocp.problem import OCPProblem
    from tsa_topp.ocp.transcription import TSAStage, build
    from tsa_topp.pair import PairLimits, PairParams
    from tsa_topp.pair.ocp import PairOCPProblem
    from tsa_topp.pair.ocp.transcription import PairStage

    N = 10
    pb = OCPProblem(TSAParams(), Limits(), N, variant, "ipopt") if device == "single" else \
        PairOCPProblem(PairParams(), PairLimits(), N, variant)
    tr = build(pb, (TSAStage if device == "single" else PairStage)(pb))
    assert (tr.nz, tr.nu, tr.stage.rows) == (nz, nu, rows) and tr.nx == (N + 1) * nz + N * nu
    # gap rows, rest rows at both ends, path rows: at both ends of every interval (ocp) or every node
    points = 2 * N if variant == "ocp" else N + 1
    assert tr.ng == N * nz + 2 * pb.order + points * rows
    lbx, ubx, lbg, ubg = tr.bounds(0.01)
    assert lbx.size == ubx.size == tr.nx and lbg.size == ubg.size == tr.ng and np.all(lbg <= ubg)
    rng = np.random.default_rng(1)
    Z, U = rng.normal(size=(N + 1, nz)), rng.normal(size=(N, nu))
    Z2, U2 = tr.unpack(tr.pack(Z, U))
    assert np.array_equal(Z, Z2) and np.array_equal(U, U2)
    # the interval duration is the last stage entry, bounded; a margin tightens every finite row bound
    assert np.all(lbx[nz - 1::nz + nu][:N] == 1e-2)
    lo0, hi0 = tr.stage.row_bounds(0.0)
    lo, hi = tr.stage.row_bounds(0.01)
    assert all(a >= b for a, b in zip(lo, lo0)) and all(a <= b for a, b in zip(hi, hi0)) and lo != lo0
