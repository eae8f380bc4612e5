"""The single TSA's OCP planner: its options (a weight, a time budget, a jerk bound) on the shared solve.

:class:`OCPPlanner` is the single device's :class:`~tsa_topp.ocp.shooting.ShootingPlanner` (warm
start, back-off loop and pieces written once for every device); :func:`cached_ocp` caches planners,
so :func:`plan_ocp` and :func:`plan_ocp_jerk` pay the CasADi build once per configuration. Every
plan is judged by :func:`~tsa_topp.verify.verify`; the back-off margin is in ``info.margin``.
"""
from __future__ import annotations

import functools
import math
import time

from ..checks import require_int, require_positive
from ..errors import InfeasibleTransitionError, InvalidParameterError
from ..phase_plane import phase_plane_profile, profile_to_trajectory
from ..trajectory import Trajectory
from ..transition import Transition
from .problem import DEFAULT_SMOOTHING, DEFAULT_TIME_BUDGET, OCPProblem, check_budget, check_weight
from .shooting import OCPSolution, ShootingPlanner, coarse_guess
from .transcription import DEFAULT_MAX_ITER, TSAStage

__all__ = ["OCPPlanner", "OCPSolution", "cached_ocp", "plan_ocp", "plan_ocp_jerk", "initial_guess",
           "reference_duration"]

#: phase-plane grids tried for the initial guess (a coarse grid is 4 ms; it can trip where a finer
#: one does not, so the finer ones are the fallback)
_GUESS_GRIDS = (200, 500, 2000)
#: ∫ (d^order s/dt^order)² dt of the minimum-effort rest-to-rest polynomial on [0, 1] (order 2:
#: ∫ s̈² of the cubic 3t² − 2t³ = 12; order 3: ∫ s⃛² of the quintic 10t³ − 15t⁴ + 6t⁵ = 720): the
#: scale of the smoothing cost, so a time-budget objective is O(1) for any stroke and duration
_QUINTIC_COST = {2: 12.0, 3: 720.0}


@functools.lru_cache(maxsize=256)
def reference_duration(transition: Transition) -> float:
    """t_f* a time budget refers to: the phase-plane time-optimal duration at its default grid [s]
    (first order in the grid, about 0.03 % above the continuous limit on 5 → 30 mm)."""
    return phase_plane_profile(transition).duration


def initial_guess(transition: Transition) -> Trajectory:
    """The phase-plane bang-bang on a coarse grid (not verified: it is only a starting point)."""
    return coarse_guess(transition, phase_plane_profile, profile_to_trajectory, _GUESS_GRIDS)


class OCPPlanner(ShootingPlanner):
    """The smooth time-optimal OCP for one device, built once, solved for many transitions.

    Parameters
    ----------
    params : TSAParams
    limits : Limits
    intervals : int — N equal shooting intervals
    variant : str — ``"ocp"`` (double integrator, the paper) or ``"ocp-jerk"`` (triple integrator)
    solver : str — ``"ipopt"`` or ``"fatrop"``
    """

    PROBLEM, STAGE, TRAJECTORY, GUESS = OCPProblem, TSAStage, Trajectory, staticmethod(initial_guess)

    def pieces(self, transition, breaks, s_coeffs, Z, U, h, T) -> Trajectory:
        return Trajectory.from_path_pieces(transition, breaks, s_coeffs)

    def solve(self, transition: Transition, smoothing_weight: float | None = None,
              warm_start: Trajectory | None = None, max_jerk: float | None = None,
              max_iter: int = DEFAULT_MAX_ITER, time_budget: float | None = None) -> Trajectory:
        """Plan ``transition``; see :func:`plan_ocp` for the parameters and the returned info.

        Smoothness: ``time_budget`` b (the smoothest plan with t_f ≤ (1 + b) t_f*) or
        ``smoothing_weight`` w_x (cost t_f + w_x · smoothing), not both; with neither, the variant's
        default (:data:`DEFAULT_TIME_BUDGET`, else :data:`DEFAULT_SMOOTHING`).
        """
        t0 = time.perf_counter()
        pb = self.problem
        self.check_transition(transition)
        if time_budget is not None and smoothing_weight is not None:
            raise InvalidParameterError(
                f"give either time_budget ({time_budget!r}) or smoothing_weight ({smoothing_weight!r}), not both"
            )
        if time_budget is None and smoothing_weight is None:
            time_budget = DEFAULT_TIME_BUDGET[pb.variant]
        budget = None if time_budget is None else check_budget(time_budget)
        w = None if budget is not None else check_weight(
            DEFAULT_SMOOTHING[pb.variant] if smoothing_weight is None else smoothing_weight)
        if max_jerk is not None:
            if pb.order != 3:
                raise InvalidParameterError("max_jerk applies to the ocp-jerk variant only")
            require_positive("max_jerk", max_jerk, "m/s³")
        require_int("max_iter", max_iter, 1)
        tr = self.transcription
        case = (transition.start, transition.goal, w, budget, max_jerk)
        t_star = reference_duration(transition) if budget is not None else None
        start = self.start(transition, warm_start, case)
        T = start.t_ref
        abs_delta = abs(transition.delta)
        u_bound = math.inf if max_jerk is None else max_jerk / abs_delta * T**3
        if budget is None:
            weight, time_weight, h_max = w, 1.0, math.inf
        else:
            # smoothing alone, scaled so that a minimum-jerk quintic of duration T costs ~1
            weight, time_weight, h_max = T ** (2 * pb.order) / (abs_delta**2 * _QUINTIC_COST[pb.order]), 0.0, \
                (1.0 + budget) * t_star / T
        what = f"w_x = {w:g}" if budget is None else f"time budget {budget:.3g}"

        def too_tight(margin: float):
            def error() -> Exception:
                jerk = "" if max_jerk is None else f" and |jerk| <= max_jerk = {max_jerk:g} m/s³"
                return InfeasibleTransitionError(
                    f"time_budget = {budget:.4g} ({100 * budget:.3g} %) is too tight for {pb.variant} at "
                    f"N = {pb.intervals}: no plan within (1 + {budget:.4g}) t_f* = {(1.0 + budget) * t_star * 1e3:.4g} ms "
                    f"keeps the limits{jerk} (t_f* = {t_star * 1e3:.4g} ms, margin {margin:.3g}); raise the "
                    f"budget or the intervals"
                )
            return error

        traj, margin, rounds, st = self.back_off(
            transition, start, weight, max_iter, lambda m: f", {what}, margin = {m:.3g}", time_weight=time_weight,
            bounds_at=lambda m: tr.bounds(m, u_bound, h_max), infeasible_at=None if budget is None else too_tight)
        t_cost, s_cost = (float(v) for v in tr.extra(st["x0"], st["p"]))
        return self.finish(traj, t0, start, case, margin, rounds, st, smoothing_weight=w, time_budget=budget,
                           t_f_star_s=t_star, cost_time=t_cost,
                           cost_smooth=s_cost if budget is None else s_cost / weight, max_jerk=max_jerk)


#: The cached :class:`OCPPlanner` of a configuration (params, limits, intervals, variant, solver),
#: built on first request.
cached_ocp = OCPPlanner.cached


def plan_ocp(transition: Transition, intervals: int = 100, smoothing_weight: float | None = None,
             solver: str = "ipopt", warm_start: Trajectory | None = None,
             max_iter: int = DEFAULT_MAX_ITER, time_budget: float | None = None) -> Trajectory:
    """The published smooth time-optimal OCP (double integrator on s̈, cost E16).

    Parameters
    ----------
    transition : Transition
    intervals : int — N equal shooting intervals
    smoothing_weight : float, optional — payload-space weight w_x of t_f + w_x ∫ Ẍ² ds [s⁵/m²], ≥ 0;
        default 0 (time-optimal) unless ``time_budget`` is given
    solver : str — ``"ipopt"`` or ``"fatrop"``
    warm_start : Trajectory, optional — a previous plan of the same configuration (primal-dual warm
        start from its ``warm_start``) or any plan of the transition (resampled at the nodes); default: phase-plane bang-bang
    max_iter : int — solver iterations allowed per NLP solve (IPOPT/fatrop ``max_iter``), ≥ 1; a
        hard cap on the re-planning time, reached it is a PlannerError naming the status
    time_budget : float, optional — b in (0, 10]: the plan with the least ∫ Ẍ² ds whose
        t_f ≤ (1 + b) t_f* (t_f* of the move, :func:`reference_duration`); not with ``smoothing_weight``

    Returns
    -------
    Trajectory — quadratic pieces, one per interval; its ``warm_start`` is the
    :class:`OCPSolution` a later solve can start from. ``info.details``: smoothing_weight (None
    under a budget), time_budget (None under a weight), t_f_star_s (the budget's reference, None
    under a weight), iterations (total over back-off rounds), last_iterations, solver,
    solver_status (the solver's return status), cost_time [s], cost_smooth (w_x · smoothing [s]
    under a weight, the smoothing integral [m²/s³] under a budget), intervals, warm_start (what
    this solve started from: "solution", "trajectory" or "phase-plane"), max_jerk.

    Raises
    ------
    InvalidParameterError — malformed option (negative/NaN weight, a budget outside (0, 10], both a
        budget and a weight, N < 10, unknown solver, max_iter < 1)
    InfeasibleTransitionError — no plan exists within the limits (or within the time budget)
    PlannerError — the solver did not converge (status and iteration count in the message)
    """
    return OCPPlanner.plan(transition, intervals, "ocp", solver, smoothing_weight, warm_start, max_iter=max_iter,
                           time_budget=time_budget)


def plan_ocp_jerk(transition: Transition, intervals: int = 100, time_budget: float | None = None,
                  smoothing_weight: float | None = None, max_jerk: float | None = None,
                  solver: str = "ipopt", warm_start: Trajectory | None = None,
                  max_iter: int = DEFAULT_MAX_ITER) -> Trajectory:
    """The jerk variant: triple integrator on s⃛, s̈ = 0 at both ends: torque continuous rest to rest.

    Parameters
    ----------
    transition : Transition
    intervals : int — N equal shooting intervals
    time_budget : float, optional — b in (0, 10]: the smoothest plan (least ∫ X⃛² dt) whose
        t_f ≤ (1 + b) t_f* of the move; default 0.05 (5 %) unless ``smoothing_weight`` is given
    smoothing_weight : float, optional — instead of a budget, the weight w_x of the cost
        t_f + w_x ∫ X⃛² dt [s⁶/m²], ≥ 0 (4e-7 is the knee of the 5 → 30 mm Pareto front)
    max_jerk : float, optional — hard payload jerk bound |X⃛| ≤ max_jerk [m/s³]
    solver, warm_start, max_iter : as in :func:`plan_ocp`

    Returns
    -------
    Trajectory — cubic pieces with continuous Ẍ; ``info`` and ``warm_start`` as in :func:`plan_ocp`.

    Raises
    ------
    InvalidParameterError, InfeasibleTransitionError, PlannerError — as in :func:`plan_ocp`
    """
    return OCPPlanner.plan(transition, intervals, "ocp-jerk", solver, smoothing_weight, warm_start, max_jerk,
                           max_iter, time_budget)
