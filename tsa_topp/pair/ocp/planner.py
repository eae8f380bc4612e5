"""The pair's OCP planner on the solve written once (:class:`tsa_topp.ocp.shooting.ShootingPlanner`:
warm start, back-off from ε₀ = 5e-4 (100/N)², judged by :func:`~tsa_topp.pair.verify.verify_pair`):
its weights, and its free tension T₂ in the warm start (by default the pair's phase-plane bang-bang
on a coarse grid) and in the pieces. :func:`cached_pair_ocp` caches planners.
"""
from __future__ import annotations

import time

import numpy as np

from ...checks import require_int
from ...ocp.problem import check_weight
from ...ocp.shooting import ShootingPlanner, coarse_guess
from ...ocp.transcription import DEFAULT_MAX_ITER
from ..phase_plane import pair_profile, profile_to_pair_trajectory
from ..trajectory import PairTrajectory
from ..transition import PairTransition
from ..verify import verify_pair
from .problem import DEFAULT_COCONTRACTION_WEIGHT, DEFAULT_SMOOTHING, DEFAULT_TENSION_RATE_WEIGHT, PairOCPProblem
from .transcription import TENSION_SCALE, PairStage

__all__ = ["PairOCPPlanner", "cached_pair_ocp", "plan_pair_ocp", "plan_pair_ocp_jerk", "pair_initial_guess"]


def pair_initial_guess(transition: PairTransition) -> PairTrajectory:
    """The pair phase-plane bang-bang on a coarse grid (not verified: only a starting point)."""
    return coarse_guess(transition, pair_profile, profile_to_pair_trajectory, (200, 500, 1000))


class PairOCPPlanner(ShootingPlanner):
    """The pair's smooth time-optimal OCP for one pair (PairParams, PairLimits, N intervals, variant
    ``"ocp"`` or ``"ocp-jerk"``, solver ``"ipopt"``), built once, solved for many moves."""

    PROBLEM, STAGE, TRAJECTORY, LABEL = PairOCPProblem, PairStage, PairTrajectory, "pair "
    JUDGE, GUESS, CACHE_SIZE = staticmethod(verify_pair), staticmethod(pair_initial_guess), 16

    def resample_free(self, traj, t, h, T, Z, U) -> None:
        T2 = traj.tension(t)[0] / TENSION_SCALE   # t in [0, t_f]: each node's piece as PiecewiseMotion.locate finds it
        if self.problem.order == 2:
            U[:, 1], U[:, 2] = T2[:-1], T2[1:]
        else:
            Z[:, 3] = T2
            U[:, 1] = np.diff(T2) / h * T

    def pieces(self, transition, breaks, s_coeffs, Z, U, h, T) -> PairTrajectory:
        """T₂ linear on every interval: from its two ends (``ocp``) or its state and rate (``ocp-jerk``)."""
        if self.problem.order == 2:
            t_coeffs = np.vstack([(U[:, 2] - U[:, 1]) * TENSION_SCALE / h, U[:, 1] * TENSION_SCALE])
        else:
            t_coeffs = np.vstack([U[:, 1] * TENSION_SCALE / T, Z[:-1, 3] * TENSION_SCALE])
        return PairTrajectory.from_path_pieces(transition, breaks, s_coeffs, t_coeffs)

    def solve(self, transition: PairTransition, smoothing_weight: float | None = None,
              tension_rate_weight: float = DEFAULT_TENSION_RATE_WEIGHT,
              cocontraction_weight: float = DEFAULT_COCONTRACTION_WEIGHT,
              warm_start: PairTrajectory | None = None, max_iter: int = DEFAULT_MAX_ITER) -> PairTrajectory:
        """Plan ``transition``; see :func:`plan_pair_ocp` for the parameters and the returned info."""
        t0 = time.perf_counter()
        pb = self.problem
        self.check_transition(transition)
        w = check_weight(DEFAULT_SMOOTHING[pb.variant] if smoothing_weight is None else smoothing_weight)
        w_T, w_c = (check_weight(v, n) for v, n in ((tension_rate_weight, "tension_rate_weight"),
                                                    (cocontraction_weight, "cocontraction_weight")))
        require_int("max_iter", max_iter, 1)
        case = (transition.start, transition.goal, w, w_T, w_c)
        start = self.start(transition, warm_start, case)
        traj, margin, rounds, st = self.back_off(transition, start, w, max_iter,
                                                 lambda m: f", w_x = {w:g}, margin = {m:.3g}", extra=(w_T, w_c))
        t_cost, s_cost, r_cost, c_cost = (float(v) for v in self.transcription.extra(st["x0"], st["p"]))
        return self.finish(traj, t0, start, case, margin, rounds, st, smoothing_weight=w, tension_rate_weight=w_T,
                           cocontraction_weight=w_c, cost_time=t_cost, cost_smooth=s_cost, cost_tension_rate=r_cost,
                           cost_cocontraction=c_cost)


#: The cached :class:`PairOCPPlanner` of a configuration (built on first request).
cached_pair_ocp = PairOCPPlanner.cached


def plan_pair_ocp(transition: PairTransition, intervals: int = 100,
                  smoothing_weight: float = DEFAULT_SMOOTHING["ocp"],
                  cocontraction_weight: float = DEFAULT_COCONTRACTION_WEIGHT, solver: str = "ipopt",
                  warm_start: PairTrajectory | None = None, max_iter: int = DEFAULT_MAX_ITER) -> PairTrajectory:
    """The published smooth OCP for the pair: double integrator on s̈, T₂ free at both ends of every
    interval, cost t_f + w_x ∫Ẍ² ds + w_c ∫T₂ dt.

    Parameters
    ----------
    transition : PairTransition
    intervals : int — N equal shooting intervals (≥ 10)
    smoothing_weight : float — string-space w_x [s⁵/m²], ≥ 0 (0: time-optimal)
    cocontraction_weight : float — w_c [1/N], ≥ 0: the least-co-contraction tie-breaker
    solver : str — ``"ipopt"``
    warm_start : PairTrajectory, optional — a previous plan of this configuration (primal-dual) or any
        plan of the move (resampled); default: the pair phase-plane bang-bang
    max_iter : int — IPOPT iterations allowed per NLP solve (≥ 1)

    Returns
    -------
    PairTrajectory — quadratic q pieces and linear T₂ pieces, one per interval; its ``warm_start``
    is the :class:`~tsa_topp.ocp.OCPSolution` a later solve can start from. ``info.details``:
    smoothing_weight, cocontraction_weight, iterations, last_iterations, solver, solver_status,
    cost_time, cost_smooth, cost_cocontraction [s], intervals, warm_start (what this solve started
    from).

    Raises
    ------
    InvalidParameterError, InfeasibleTransitionError, PlannerError
    """
    return PairOCPPlanner.plan(transition, intervals, "ocp", solver, smoothing_weight, DEFAULT_TENSION_RATE_WEIGHT,
                               cocontraction_weight, warm_start, max_iter)


def plan_pair_ocp_jerk(transition: PairTransition, intervals: int = 100,
                       smoothing_weight: float = DEFAULT_SMOOTHING["ocp-jerk"],
                       tension_rate_weight: float = DEFAULT_TENSION_RATE_WEIGHT,
                       cocontraction_weight: float = DEFAULT_COCONTRACTION_WEIGHT, solver: str = "ipopt",
                       warm_start: PairTrajectory | None = None, max_iter: int = DEFAULT_MAX_ITER) -> PairTrajectory:
    """The jerk variant for the pair: triple integrator on s⃛, s̈ = 0 at both ends, T₂ a state with
    its rate as control, so both motor torques are continuous from rest to rest.

    Parameters
    ----------
    transition : PairTransition
    intervals : int — N equal shooting intervals
    smoothing_weight : float — string-space w_x of w_x ∫X⃛² dt [s⁶/m²], ≥ 0
    tension_rate_weight : float — w_T of w_T ∫Ṫ₂² dt [s²/N²], ≥ 0
    cocontraction_weight, solver, warm_start, max_iter : as in :func:`plan_pair_ocp`

    Returns
    -------
    PairTrajectory — cubic q pieces (q̈ continuous, 0 at both ends), T₂ continuous and linear per
    interval; ``info`` as in :func:`plan_pair_ocp` plus tension_rate_weight, cost_tension_rate.
    """
    return PairOCPPlanner.plan(transition, intervals, "ocp-jerk", solver, smoothing_weight, tension_rate_weight,
                               cocontraction_weight, warm_start, max_iter)
