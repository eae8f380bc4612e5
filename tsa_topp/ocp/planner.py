"""Solve the built OCP for one transition: warm start, back-off loop, the returned Trajectory.

:class:`OCPPlanner` holds one transcription (built once per params, limits, N, variant, solver)
and re-solves it for any transition and weight; :func:`cached_ocp` caches planners, so
:func:`plan_ocp` and :func:`plan_ocp_jerk` pay the CasADi build once per configuration.

The node constraints do not see the states between nodes. A constrained quantity g(t) that keeps
its bound at both ends of an interval of length h can exceed it inside by at most h²/8 · max|g̈|,
so the node bounds start backed off by a relative margin ε₀ = MARGIN_AT_100 · (100/N)² (second
order in h; MARGIN_AT_100 covers the excess measured at N = 100 for w_x > 0: 1.5e-4 for ``ocp``,
3.4e-4 for ``ocp-jerk`` at its default weight). Every plan is then judged by
:func:`~tsa_topp.verify.verify` (dense sampling of the returned polynomials with the exact model);
if a bound is still exceeded in between, ε is raised past the measured excess and the NLP re-solved
from its own solution (:mod:`tsa_topp.backoff`, shared with the other planners; ε is in
``info.margin``). The sequence of margins depends only on the
case, never on the warm start.
"""
from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from ..errors import InfeasibleTransitionError, InvalidParameterError, PlannerError
from ..params import Limits, TSAParams
from ..phase_plane import phase_plane_profile, profile_to_trajectory
from ..plan_info import PlanInfo
from ..trajectory import Trajectory
from ..transition import Transition
from ..backoff import plan_with_backoff
from ..checks import require_instance, require_int, require_positive
from .problem import DEFAULT_SMOOTHING, DEFAULT_TIME_BUDGET, OCPProblem, check_budget, check_weight
from .transcription import DEFAULT_MAX_ITER, Transcription, build

__all__ = ["OCPPlanner", "OCPSolution", "cached_ocp", "plan_ocp", "plan_ocp_jerk", "initial_guess",
           "reference_duration", "solve_round"]

_MAX_MARGIN_ROUNDS = 6
#: initial relative back-off at N = 100 (scaled by (100/N)², see the module docstring)
MARGIN_AT_100 = 5e-4
#: phase-plane grids tried for the initial guess (a coarse grid is 4 ms; it can trip where a finer
#: one does not, so the finer ones are the fallback)
_GUESS_GRIDS = (200, 500, 2000)
_OK_STATUS = {"Solve_Succeeded", "Solved_To_Acceptable_Level", "Success"}
_INFEASIBLE_STATUS = {"Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility"}
#: ∫ (d^order s/dt^order)² dt of the minimum-effort rest-to-rest polynomial on [0, 1] (order 2:
#: ∫ s̈² of the cubic 3t² − 2t³ = 12; order 3: ∫ s⃛² of the quintic 10t³ − 15t⁴ + 6t⁵ = 720): the
#: scale of the smoothing cost, so a time-budget objective is O(1) for any stroke and duration
_QUINTIC_COST = {2: 12.0, 3: 720.0}


@dataclass(frozen=True)
class OCPSolution:
    """Raw NLP solution kept as ``Trajectory.warm_start`` for primal-dual warm starts.

    Attributes
    ----------
    problem : OCPProblem — the configuration it solves
    x, lam_x, lam_g : ndarray — decision vector and multipliers (scaled, see transcription)
    t_ref : float — the reference duration the scaled variables refer to [s]
    margin : float — the back-off margin it was solved with
    case : tuple — (start, goal, weight, max_jerk) it solves; a re-solve of the same case starts
        from its margin, any other case from margin 0, so that the margin (and thus the answer)
        never depends on where the solver was started
    """

    problem: OCPProblem
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    t_ref: float
    margin: float
    case: tuple


@functools.lru_cache(maxsize=256)
def reference_duration(transition: Transition) -> float:
    """t_f* a time budget refers to: the phase-plane time-optimal duration at its default grid [s]
    (first order in the grid, about 0.03 % above the continuous limit on 5 → 30 mm)."""
    return phase_plane_profile(transition).duration


def solve_round(transcription, st: dict[str, Any], p: list, bounds: tuple, max_iter: int, label: str,
                detail: str, infeasible: Callable[[], Exception] | None = None) -> None:
    """One NLP solve of a back-off round, from ``st``'s primal(-dual) point; ``st`` gets the solution.

    Parameters
    ----------
    transcription : the built NLP (``solver(warm, max_iter)`` and ``problem.solver``)
    st : dict — ``x0``, ``lam_x``, ``lam_g`` (None for a primal start) and the running ``iterations``;
        on return also ``p``, ``status``, ``n_iter``
    p : list — the parameter vector; bounds : (lbx, ubx, lbg, ubg)
    label, detail : message parts naming the problem ("ocp (N = 100") and the case (", w_x = …")
    infeasible : callable, optional — the error to raise when the solver reports the problem
        infeasible (a time budget the grid cannot meet is the caller's to explain)

    Raises
    ------
    PlannerError — CasADi raised (NaN in the model) or the solver did not converge (status named)
    """
    lbx, ubx, lbg, ubg = bounds
    name = transcription.problem.solver
    args: dict[str, Any] = dict(x0=np.clip(st["x0"], lbx, ubx), p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
    if st["lam_x"] is not None:
        args.update(lam_x0=st["lam_x"], lam_g0=st["lam_g"])
    try:
        solver = transcription.solver(warm=st["lam_x"] is not None, max_iter=int(max_iter))
        res = solver(**args)
    except RuntimeError as exc:  # CasADi raises on evaluation errors (NaN in the model)
        raise PlannerError(f"{name} failed on {label}): {exc}") from None
    stats = solver.stats()
    status = str(stats.get("return_status", stats.get("unified_return_status", "?")))
    n_iter = int(stats.get("iter_count", -1))
    st["iterations"] += max(n_iter, 0)
    if not (stats.get("success", False) or status in _OK_STATUS):
        if infeasible is not None and status in _INFEASIBLE_STATUS:
            raise infeasible()
        raise PlannerError(f"{name} did not converge on {label}{detail}): status {status} after {n_iter} iterations")
    st["x0"] = np.asarray(res["x"]).ravel()
    st["lam_x"], st["lam_g"] = np.asarray(res["lam_x"]).ravel(), np.asarray(res["lam_g"]).ravel()
    st.update(p=p, status=status, n_iter=n_iter)


def initial_guess(transition: Transition) -> Trajectory:
    """The phase-plane bang-bang on a coarse grid (not verified: it is only a starting point)."""
    err: Exception | None = None
    for K in _GUESS_GRIDS:
        try:
            return profile_to_trajectory(transition, phase_plane_profile(transition, K))
        except InfeasibleTransitionError as exc:
            err = exc
    raise err  # type: ignore[misc]


class OCPPlanner:
    """The smooth time-optimal OCP for one device, built once, solved for many transitions.

    Parameters
    ----------
    params : TSAParams
    limits : Limits
    intervals : int — N equal shooting intervals
    variant : str — ``"ocp"`` (double integrator, the paper) or ``"ocp-jerk"`` (triple integrator)
    solver : str — ``"ipopt"`` or ``"fatrop"``
    """

    def __init__(self, params: TSAParams, limits: Limits, intervals: int = 100,
                 variant: str = "ocp", solver: str = "ipopt") -> None:
        self.problem = OCPProblem(params, limits, intervals, variant, solver)
        self.transcription: Transcription = build(self.problem)

    # --- warm start ----------------------------------------------------------------------------
    def _resample(self, traj: Trajectory) -> tuple[np.ndarray, float]:
        """A decision vector from any trajectory of the same transition, sampled at the nodes."""
        tr = self.transcription
        N, order = self.problem.intervals, self.problem.order
        T = traj.duration
        t = np.linspace(0.0, T, N + 1)
        s, sd, sdd = traj.path(t)
        s[0], s[-1], sd[0], sd[-1] = 0.0, 1.0, 0.0, 0.0
        sd = np.maximum(sd, 0.0)
        h = T / N
        Z = np.zeros((N + 1, tr.nz))
        Z[:, 0], Z[:, 1], Z[:, order] = s, sd * T, 1.0
        if order == 2:
            U = np.diff(sd) / h * T**2
        else:
            sdd[0] = sdd[-1] = 0.0
            Z[:, 2] = sdd * T**2
            U = np.diff(sdd) / h * T**3
        return tr.pack(Z, U), T

    # --- solve ---------------------------------------------------------------------------------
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
        if transition.params != pb.params or transition.limits != pb.limits:
            raise InvalidParameterError(
                "transition params/limits differ from the ones this OCPPlanner was built for"
            )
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
        margin0 = MARGIN_AT_100 * (100.0 / pb.intervals) ** 2
        t_star = reference_duration(transition) if budget is not None else None
        sol = None
        if warm_start is not None:
            if not isinstance(warm_start, Trajectory):
                raise InvalidParameterError(f"warm_start must be a Trajectory or None, got {type(warm_start).__name__}")
            sol = warm_start.warm_start
            if not (isinstance(sol, OCPSolution) and sol.problem == pb):
                sol = None
        if sol is not None:
            x0, lam_x, lam_g, T = sol.x, sol.lam_x, sol.lam_g, sol.t_ref
            margin = sol.margin if sol.case == case else margin0
            source = "solution"
        else:
            guess = warm_start if warm_start is not None else initial_guess(transition)
            x0, T = self._resample(guess)
            lam_x = lam_g = None
            margin = margin0
            source = "trajectory" if warm_start is not None else "phase-plane"
        abs_delta = abs(transition.delta)
        u_bound = math.inf if max_jerk is None else max_jerk / abs_delta * T**3
        if budget is None:
            weight, time_weight, h_max = w, 1.0, math.inf
        else:
            # smoothing alone, scaled so that a minimum-jerk quintic of duration T costs ~1
            weight, time_weight, h_max = T ** (2 * pb.order) / (abs_delta**2 * _QUINTIC_COST[pb.order]), 0.0, \
                (1.0 + budget) * t_star / T
        st: dict[str, Any] = {"x0": x0, "lam_x": lam_x, "lam_g": lam_g, "iterations": 0}
        what = f"w_x = {w:g}" if budget is None else f"time budget {budget:.3g}"

        def plan_at(margin: float) -> Trajectory:
            # each back-off round re-solves from the previous round's primal-dual solution
            p = [transition.start, transition.delta, transition.direction, T, weight, margin, time_weight]

            def too_tight() -> Exception:
                jerk = "" if max_jerk is None else f" and |jerk| <= max_jerk = {max_jerk:g} m/s³"
                return InfeasibleTransitionError(
                    f"time_budget = {budget:.4g} ({100 * budget:.3g} %) is too tight for {pb.variant} at "
                    f"N = {pb.intervals}: no plan within (1 + {budget:.4g}) t_f* = {(1.0 + budget) * t_star * 1e3:.4g} ms "
                    f"keeps the limits{jerk} (t_f* = {t_star * 1e3:.4g} ms, margin {margin:.3g}); raise the "
                    f"budget or the intervals"
                )

            solve_round(tr, st, p, tr.bounds(margin, u_bound, h_max), max_iter, f"{pb.variant} (N = {pb.intervals}",
                        f", {what}, margin = {margin:.3g}", None if budget is None else too_tight)
            return self._trajectory(transition, st["x0"], T)

        traj, margin, rounds = plan_with_backoff(plan_at, pb.variant, margin=margin,
                                                 max_rounds=_MAX_MARGIN_ROUNDS)
        _, t_cost, s_cost = (float(v) for v in tr.extra(st["x0"], st["p"]))
        traj.info = PlanInfo(pb.variant, time.perf_counter() - t0, rounds, margin, details=dict(
            smoothing_weight=w, time_budget=budget, t_f_star_s=t_star, iterations=st["iterations"],
            last_iterations=st["n_iter"], solver=pb.solver, solver_status=st["status"], cost_time=t_cost,
            cost_smooth=s_cost if budget is None else s_cost / weight, intervals=pb.intervals, warm_start=source,
            max_jerk=max_jerk,
        ))
        traj.warm_start = OCPSolution(pb, st["x0"], st["lam_x"], st["lam_g"], T, margin, case)
        return traj

    def _trajectory(self, transition: Transition, x: np.ndarray, T: float) -> Trajectory:
        """The solution's own polynomial pieces of s(t) (degree 2 or 3) as a Trajectory."""
        N, order = self.problem.intervals, self.problem.order
        Z, U = self.transcription.unpack(x)
        h = float(np.mean(Z[:, order])) * T / N
        breaks = h * np.arange(N + 1)
        s, sd = Z[:N, 0], Z[:N, 1] / T
        if order == 2:
            coeffs = np.vstack([0.5 * U / T**2, sd, s])
        else:
            coeffs = np.vstack([U / T**3 / 6.0, 0.5 * Z[:N, 2] / T**2, sd, s])
        return Trajectory.from_path_pieces(transition, breaks, coeffs)


@functools.lru_cache(maxsize=32)
def cached_ocp(params: TSAParams, limits: Limits, intervals: int, variant: str, solver: str) -> OCPPlanner:
    """The cached :class:`OCPPlanner` of a configuration (built on first request)."""
    return OCPPlanner(params, limits, intervals, variant, solver)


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
    require_instance("transition", transition, Transition)
    planner = cached_ocp(transition.params, transition.limits, intervals, "ocp", solver)
    return planner.solve(transition, smoothing_weight, warm_start, max_iter=max_iter, time_budget=time_budget)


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
    require_instance("transition", transition, Transition)
    planner = cached_ocp(transition.params, transition.limits, intervals, "ocp-jerk", solver)
    return planner.solve(transition, smoothing_weight, warm_start, max_jerk, max_iter, time_budget)
