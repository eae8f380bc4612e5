"""Solve the built pair OCP for one move: warm start, back-off loop, the returned PairTrajectory.

:class:`PairOCPPlanner` holds one transcription (built once per params, limits, N, variant,
solver) and re-solves it for any move and weights; :func:`get_pair_planner` caches planners, as
:func:`tsa_topp.ocp.cached_ocp` does. The initial guess is the pair's phase-plane bang-bang on a
coarse grid, T₂ included (or any PairTrajectory of the move, resampled at the nodes, or a previous
solution of the same configuration: primal-dual warm start). The node constraints start backed off
by the single device's ε₀ = 5e-4 (100/N)²; :func:`~tsa_topp.pair.verify.verify_pair` judges every
plan and the margin is raised past a measured excess (:func:`tsa_topp.backoff.plan_with_backoff`).
"""
from __future__ import annotations

import functools
import time
from typing import Any

import numpy as np

from ...backoff import plan_with_backoff
from ...checks import require_instance, require_int
from ...errors import InfeasibleTransitionError, InvalidParameterError
from ...ocp.planner import MARGIN_AT_100, OCPSolution, solve_round
from ...plan_info import PlanInfo
from ..params import PairLimits, PairParams
from ..phase_plane import pair_profile, profile_to_pair_trajectory
from ..trajectory import PairTrajectory
from ..transition import PairTransition
from ..verify import verify_pair
from .problem import (DEFAULT_COCONTRACTION_WEIGHT, DEFAULT_SMOOTHING, DEFAULT_TENSION_RATE_WEIGHT, PairOCPProblem,
                      check_weights)
from .transcription import DEFAULT_MAX_ITER, TENSION_SCALE, PairTranscription, build

__all__ = ["PairOCPPlanner", "get_pair_planner", "plan_pair_ocp", "plan_pair_ocp_jerk", "pair_initial_guess"]

_MAX_MARGIN_ROUNDS = 6
_GUESS_GRIDS = (200, 500, 1000)


def pair_initial_guess(transition: PairTransition) -> PairTrajectory:
    """The pair phase-plane bang-bang on a coarse grid (not verified: only a starting point)."""
    err: Exception | None = None
    for K in _GUESS_GRIDS:
        try:
            return profile_to_pair_trajectory(transition, pair_profile(transition, K))
        except InfeasibleTransitionError as exc:
            err = exc
    raise err  # type: ignore[misc]


class PairOCPPlanner:
    """The pair's smooth time-optimal OCP for one pair, built once, solved for many moves.

    Parameters
    ----------
    params : PairParams
    limits : PairLimits
    intervals : int — N equal shooting intervals
    variant : str — ``"ocp"`` or ``"ocp-jerk"``
    solver : str — ``"ipopt"``
    """

    def __init__(self, params: PairParams, limits: PairLimits, intervals: int = 100, variant: str = "ocp",
                 solver: str = "ipopt") -> None:
        self.problem = PairOCPProblem(params, limits, intervals, variant, solver)
        self.transcription: PairTranscription = build(self.problem)

    def _resample(self, traj: PairTrajectory) -> tuple[np.ndarray, float]:
        """A decision vector from any trajectory of the move, sampled at N + 1 equal times."""
        tr, N, order = self.transcription, self.problem.intervals, self.problem.order
        T = traj.duration
        t = np.linspace(0.0, T, N + 1)
        s, sd, sdd = traj.path(t)
        s[0], s[-1], sd[0], sd[-1] = 0.0, 1.0, 0.0, 0.0
        sd = np.maximum(sd, 0.0)
        piece = np.clip(np.searchsorted(traj.breaks, t, side="right") - 1, 0, traj.breaks.size - 2)
        T2 = traj.tension(t, piece)[0] / TENSION_SCALE
        h = T / N
        Z = np.zeros((N + 1, tr.nz))
        U = np.zeros((N, tr.nu))
        Z[:, 0], Z[:, 1], Z[:, -1] = s, sd * T, 1.0
        if order == 2:
            U[:, 0] = np.diff(sd) / h * T**2
            U[:, 1], U[:, 2] = T2[:-1], T2[1:]
        else:
            sdd[0] = sdd[-1] = 0.0
            Z[:, 2], Z[:, 3] = sdd * T**2, T2
            U[:, 0] = np.diff(sdd) / h * T**3
            U[:, 1] = np.diff(T2) / h * T
        return tr.pack(Z, U), T

    def solve(self, transition: PairTransition, smoothing_weight: float | None = None,
              tension_rate_weight: float = DEFAULT_TENSION_RATE_WEIGHT,
              cocontraction_weight: float = DEFAULT_COCONTRACTION_WEIGHT,
              warm_start: PairTrajectory | None = None, max_iter: int = DEFAULT_MAX_ITER) -> PairTrajectory:
        """Plan ``transition``; see :func:`plan_pair_ocp` for the parameters and the returned info."""
        t0 = time.perf_counter()
        pb = self.problem
        require_instance("transition", transition, PairTransition)
        if transition.params != pb.params or transition.limits != pb.limits:
            raise InvalidParameterError("transition params/limits differ from the ones this PairOCPPlanner was built for")
        w = DEFAULT_SMOOTHING[pb.variant] if smoothing_weight is None else smoothing_weight
        w, w_T, w_c = check_weights(w, tension_rate_weight, cocontraction_weight)
        require_int("max_iter", max_iter, 1)
        tr = self.transcription
        case = (transition.start, transition.goal, w, w_T, w_c)
        margin = MARGIN_AT_100 * (100.0 / pb.intervals) ** 2
        sol = None
        if warm_start is not None:
            if not isinstance(warm_start, PairTrajectory):
                raise InvalidParameterError(
                    f"warm_start must be a PairTrajectory or None, got {type(warm_start).__name__}")
            sol = warm_start.warm_start
            if not (isinstance(sol, OCPSolution) and sol.problem == pb):
                sol = None
        if sol is not None:
            x0, lam_x, lam_g, T = sol.x, sol.lam_x, sol.lam_g, sol.t_ref
            margin = sol.margin if sol.case == case else margin
            source = "solution"
        else:
            guess = warm_start if warm_start is not None else pair_initial_guess(transition)
            x0, T = self._resample(guess)
            lam_x = lam_g = None
            source = "trajectory" if warm_start is not None else "phase-plane"
        st: dict[str, Any] = {"x0": x0, "lam_x": lam_x, "lam_g": lam_g, "iterations": 0}

        def plan_at(m: float) -> PairTrajectory:
            p = [transition.start, transition.delta, transition.direction, T, w, w_T, w_c, m]
            solve_round(tr, st, p, tr.bounds(m), max_iter, f"pair {pb.variant} (N = {pb.intervals}",
                        f", w_x = {w:g}, margin = {m:.3g}")
            return self._trajectory(transition, st["x0"], T)

        traj, margin, rounds = plan_with_backoff(plan_at, f"pair {pb.variant}", margin=margin,
                                                 max_rounds=_MAX_MARGIN_ROUNDS, judge=verify_pair)
        t_cost, s_cost, r_cost, c_cost = (float(v) for v in tr.extra(st["x0"], st["p"]))
        traj.info = PlanInfo(pb.variant, time.perf_counter() - t0, rounds, margin, details=dict(
            smoothing_weight=w, tension_rate_weight=w_T, cocontraction_weight=w_c, iterations=st["iterations"],
            last_iterations=st["n_iter"], solver=pb.solver, solver_status=st["status"], cost_time=t_cost,
            cost_smooth=s_cost, cost_tension_rate=r_cost, cost_cocontraction=c_cost, intervals=pb.intervals,
            warm_start=source,
        ))
        traj.warm_start = OCPSolution(pb, st["x0"], st["lam_x"], st["lam_g"], T, margin, case)
        return traj

    def _trajectory(self, transition: PairTransition, x: np.ndarray, T: float) -> PairTrajectory:
        """The solution's own pieces: s(t) of degree 2 or 3, T₂(t) linear on every interval."""
        N, order = self.problem.intervals, self.problem.order
        Z, U = self.transcription.unpack(x)
        h = float(np.mean(Z[:, -1])) * T / N
        breaks = h * np.arange(N + 1)
        s, sd = Z[:N, 0], Z[:N, 1] / T
        if order == 2:
            s_coeffs = np.vstack([0.5 * U[:, 0] / T**2, sd, s])
            t_coeffs = np.vstack([(U[:, 2] - U[:, 1]) * TENSION_SCALE / h, U[:, 1] * TENSION_SCALE])
        else:
            s_coeffs = np.vstack([U[:, 0] / T**3 / 6.0, 0.5 * Z[:N, 2] / T**2, sd, s])
            t_coeffs = np.vstack([U[:, 1] * TENSION_SCALE / T, Z[:N, 3] * TENSION_SCALE])
        return PairTrajectory.from_path_pieces(transition, breaks, s_coeffs, t_coeffs)


@functools.lru_cache(maxsize=16)
def get_pair_planner(params: PairParams, limits: PairLimits, intervals: int, variant: str,
                     solver: str = "ipopt") -> PairOCPPlanner:
    """The cached :class:`PairOCPPlanner` of a configuration (built on first request)."""
    return PairOCPPlanner(params, limits, intervals, variant, solver)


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
    require_instance("transition", transition, PairTransition)
    planner = get_pair_planner(transition.params, transition.limits, intervals, "ocp", solver)
    return planner.solve(transition, smoothing_weight, DEFAULT_TENSION_RATE_WEIGHT, cocontraction_weight,
                         warm_start, max_iter)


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
    require_instance("transition", transition, PairTransition)
    planner = get_pair_planner(transition.params, transition.limits, intervals, "ocp-jerk", solver)
    return planner.solve(transition, smoothing_weight, tension_rate_weight, cocontraction_weight, warm_start, max_iter)
