"""The solve of a built OCP, written once for every device: warm start, back-off rounds, pieces.

:class:`ShootingPlanner` holds one transcription (built once per problem: device parameters,
limits, N, variant, solver) and re-solves it for any move. A device's planner names its problem,
stage, trajectory and verifier, and adds only what is its own (its options, its free channels in
the warm start and in the returned pieces, its plan information):

* **warm start** — a previous solution of the same problem (primal-dual, :class:`OCPSolution`),
  any plan of the move resampled at N + 1 equal times, or by default the device's phase-plane
  bang-bang on a coarse grid (:func:`coarse_guess`);
* **back-off** — the node constraints do not see the states between nodes. A constrained quantity
  g(t) that keeps its bound at both ends of an interval of length h can exceed it inside by at most
  h²/8 · max|g̈|, so the node bounds start backed off by a relative margin
  ε₀ = MARGIN_AT_100 · (100/N)² (second order in h; MARGIN_AT_100 covers the excess measured at
  N = 100 for w_x > 0: 1.5e-4 for ``ocp``, 3.4e-4 for ``ocp-jerk`` at its default weight). The
  device's verifier judges every plan (dense sampling with the exact model); if a bound is still
  exceeded in between, ε is raised past the measured excess and the NLP re-solved from its own
  solution (:func:`tsa_topp.backoff.plan_with_backoff`). The sequence of margins depends only on
  the case, never on the warm start.
"""
from __future__ import annotations

import functools
import time
from dataclasses import dataclass
from typing import Any, Callable, ClassVar

import numpy as np

from ..backoff import plan_with_backoff
from ..checks import require_instance
from ..errors import InfeasibleTransitionError, InvalidParameterError, PlannerError
from ..plan_info import PlanInfo
from ..verify import verify
from .problem import OCPProblem
from .transcription import Stage, Transcription, build

__all__ = ["ShootingPlanner", "OCPSolution", "Start", "solve_round", "coarse_guess", "MARGIN_AT_100",
           "MAX_MARGIN_ROUNDS"]

MAX_MARGIN_ROUNDS = 6
#: initial relative back-off at N = 100 (scaled by (100/N)², see the module docstring)
MARGIN_AT_100 = 5e-4
_OK_STATUS = {"Solve_Succeeded", "Solved_To_Acceptable_Level", "Success"}
_INFEASIBLE_STATUS = {"Infeasible_Problem_Detected", "Restoration_Failed", "Local_Infeasibility"}


@dataclass(frozen=True)
class OCPSolution:
    """Raw NLP solution kept as ``Trajectory.warm_start`` for primal-dual warm starts.

    Attributes
    ----------
    problem : OCPProblem — the configuration it solves
    x, lam_x, lam_g : ndarray — decision vector and multipliers (scaled, see transcription)
    t_ref : float — the reference duration the scaled variables refer to [s]
    margin : float — the back-off margin it was solved with
    case : tuple — the move and the options it solves; a re-solve of the same case starts from its
        margin, any other case from margin 0, so that the margin (and thus the answer) never
        depends on where the solver was started
    """

    problem: OCPProblem
    x: np.ndarray
    lam_x: np.ndarray
    lam_g: np.ndarray
    t_ref: float
    margin: float
    case: tuple


@dataclass(frozen=True)
class Start:
    """Where a solve starts: the point, its reference duration T_ref [s], the first margin and
    where the point came from (``"solution"``, ``"trajectory"`` or ``"phase-plane"``)."""

    x0: np.ndarray
    lam_x: np.ndarray | None
    lam_g: np.ndarray | None
    t_ref: float
    margin: float
    source: str


def coarse_guess(transition, profile: Callable, to_trajectory: Callable, grids: tuple[int, ...]):
    """The phase-plane bang-bang of the first grid of ``grids`` that plans the move (not verified:
    only a starting point; a coarse grid can trip where a finer one does not)."""
    err: Exception | None = None
    for K in grids:
        try:
            return to_trajectory(transition, profile(transition, K))
        except InfeasibleTransitionError as exc:
            err = exc
    raise err  # type: ignore[misc]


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


class ShootingPlanner:
    """The multiple-shooting OCP of one device configuration, built once, solved for many moves.

    A device's subclass sets :attr:`PROBLEM`, :attr:`STAGE`, :attr:`TRAJECTORY` (the type of its
    plans), :attr:`LABEL` (the prefix of its messages), :attr:`JUDGE` and :attr:`GUESS`, and
    implements :meth:`pieces`; :meth:`resample_free` when its stage has free channels.

    Parameters
    ----------
    params, limits : the device's parameters and limits
    intervals : int — N equal shooting intervals
    variant : str — ``"ocp"`` or ``"ocp-jerk"``
    solver : str — one of the problem's solvers
    """

    PROBLEM: ClassVar[type] = OCPProblem
    STAGE: ClassVar[type] = Stage
    TRAJECTORY: ClassVar[type]
    LABEL: ClassVar[str] = ""
    #: the device's verifier of a plan (a report with ``feasible``, ``max_violation``, ``tol``)
    JUDGE: ClassVar[Callable] = staticmethod(verify)
    #: ``(transition) -> plan``: the device's default starting plan (:func:`coarse_guess`)
    GUESS: ClassVar[Callable]
    #: configurations whose planner :meth:`cached` keeps, per subclass
    CACHE_SIZE: ClassVar[int] = 32

    def __init_subclass__(cls, **kwargs) -> None:
        super().__init_subclass__(**kwargs)
        cls._built = functools.lru_cache(maxsize=cls.CACHE_SIZE)(cls)

    @classmethod
    def cached(cls, params, limits, intervals: int = 100, variant: str = "ocp", solver: str = "ipopt"):
        """The cached planner of a configuration (built on first request: the CasADi build is paid
        once per configuration)."""
        return cls._built(params, limits, intervals, variant, solver)

    @classmethod
    def plan(cls, transition, intervals: int, variant: str, solver: str, *args, **kwargs):
        """Plan ``transition`` (a move of the device's type) with the :meth:`cached` planner of its
        configuration: :meth:`solve` (``transition``, ``*args``, ``**kwargs``)."""
        require_instance("transition", transition, cls.TRAJECTORY.MOVE)
        planner = cls.cached(transition.params, transition.limits, intervals, variant, solver)
        return planner.solve(transition, *args, **kwargs)

    def __init__(self, params, limits, intervals: int = 100, variant: str = "ocp", solver: str = "ipopt") -> None:
        self.problem = self.PROBLEM(params, limits, intervals, variant, solver)
        self.transcription: Transcription = build(self.problem, self.STAGE(self.problem))

    # --- what a device adds --------------------------------------------------------------------
    def resample_free(self, traj, t: np.ndarray, h: float, T: float, Z: np.ndarray, U: np.ndarray) -> None:
        """Fill the stage's own states and controls of Z (N+1, nz) and U (N, nu) from ``traj`` at ``t``."""

    def pieces(self, transition, breaks: np.ndarray, s_coeffs: np.ndarray, Z: np.ndarray, U: np.ndarray,
               h: float, T: float):
        """The device's plan from the breaks [s], the pieces of s(t) and the solution's Z, U."""
        raise NotImplementedError

    # --- written once --------------------------------------------------------------------------
    @property
    def name(self) -> str:
        """The planner's name in messages ("ocp", "pair ocp-jerk", …)."""
        return f"{self.LABEL}{self.problem.variant}"

    def check_transition(self, transition) -> None:
        """InvalidParameterError unless ``transition`` is a move of the device's type (the
        :attr:`TRAJECTORY`'s ``MOVE``) with the params and limits this was built for."""
        require_instance("transition", transition, self.TRAJECTORY.MOVE)
        pb = self.problem
        if transition.params != pb.params or transition.limits != pb.limits:
            raise InvalidParameterError(
                f"transition params/limits differ from the ones this {type(self).__name__} was built for"
            )

    def start(self, transition, warm_start, case: tuple) -> Start:
        """The starting point of a solve of ``case`` from ``warm_start`` (see the module docstring)."""
        pb = self.problem
        margin0 = MARGIN_AT_100 * (100.0 / pb.intervals) ** 2
        sol = None
        if warm_start is not None:
            if not isinstance(warm_start, self.TRAJECTORY):
                raise InvalidParameterError(
                    f"warm_start must be a {self.TRAJECTORY.__name__} or None, got {type(warm_start).__name__}")
            sol = warm_start.warm_start
            if not (isinstance(sol, OCPSolution) and sol.problem == pb):
                sol = None
        if sol is not None:
            return Start(sol.x, sol.lam_x, sol.lam_g, sol.t_ref, sol.margin if sol.case == case else margin0,
                         "solution")
        guess = warm_start if warm_start is not None else self.GUESS(transition)
        x0, T = self.resample(guess)
        return Start(x0, None, None, T, margin0, "trajectory" if warm_start is not None else "phase-plane")

    def resample(self, traj) -> tuple[np.ndarray, float]:
        """A decision vector from any plan of the move, sampled at N + 1 equal times, and its t_f [s]."""
        tr = self.transcription
        N, order = self.problem.intervals, self.problem.order
        T = traj.duration
        t = np.linspace(0.0, T, N + 1)
        s, sd, sdd = traj.path(t)
        s[0], s[-1], sd[0], sd[-1] = 0.0, 1.0, 0.0, 0.0
        sd = np.maximum(sd, 0.0)
        h = T / N
        Z = np.zeros((N + 1, tr.nz))
        U = np.zeros((N, tr.nu))
        Z[:, 0], Z[:, 1], Z[:, -1] = s, sd * T, 1.0
        if order == 2:
            U[:, 0] = np.diff(sd) / h * T**2
        else:
            sdd[0] = sdd[-1] = 0.0
            Z[:, 2] = sdd * T**2
            U[:, 0] = np.diff(sdd) / h * T**3
        self.resample_free(traj, t, h, T, Z, U)
        return tr.pack(Z, U), T

    def back_off(self, transition, start: Start, weight: float, max_iter: int, detail: Callable[[float], str], *,
                 time_weight: float = 1.0, extra: tuple = (), bounds_at: Callable[[float], tuple] | None = None,
                 infeasible_at: Callable[[float], Callable[[], Exception]] | None = None):
        """Solve from ``start`` and back off until the device's verifier accepts the plan.

        Parameters
        ----------
        weight, time_weight : float — the smoothing and time weights of the cost (:data:`~tsa_topp.ocp.transcription.PARAMETERS`)
        extra : tuple — the values of the stage's own parameters
        detail : callable ``(margin) -> str`` — the case in a message (", w_x = …, margin = …")
        bounds_at : callable ``(margin) -> (lbx, ubx, lbg, ubg)``, optional — the bounds of a round
            (default :meth:`Transcription.bounds` (margin))
        infeasible_at : callable ``(margin) -> (() -> Exception)``, optional — the error of a round
            the solver reports infeasible

        Returns
        -------
        trajectory, margin : the accepted plan and its margin
        rounds : int — plans made
        st : dict — the last solution (``x0``, ``lam_x``, ``lam_g``, ``p``, ``status``, ``n_iter``,
            ``iterations`` over every round)
        """
        pb, tr = self.problem, self.transcription
        st: dict[str, Any] = {"x0": start.x0, "lam_x": start.lam_x, "lam_g": start.lam_g, "iterations": 0}
        bounds_at = bounds_at or tr.bounds

        def plan_at(margin: float):
            # each back-off round re-solves from the previous round's primal-dual solution
            p = [transition.start, transition.delta, transition.direction, start.t_ref, weight, margin, time_weight,
                 *extra]
            solve_round(tr, st, p, bounds_at(margin), max_iter, f"{self.name} (N = {pb.intervals}",
                        detail(margin), None if infeasible_at is None else infeasible_at(margin))
            return self.trajectory(transition, st["x0"], start.t_ref)

        traj, margin, rounds = plan_with_backoff(plan_at, self.name, margin=start.margin,
                                                 max_rounds=MAX_MARGIN_ROUNDS, judge=self.JUDGE)
        return traj, margin, rounds, st

    def finish(self, traj, t0: float, start: Start, case: tuple, margin: float, rounds: int, st: dict[str, Any],
               **details):
        """``traj`` (the accepted plan of :meth:`back_off`) with its ``info`` and ``warm_start``.

        ``info``: the variant, the plan time since ``t0`` [s, ``time.perf_counter``], the rounds and
        the margin; its details the device's ``details``, then iterations (over every round),
        last_iterations, solver, solver_status, intervals and warm_start (what the solve started
        from). ``warm_start``: the :class:`OCPSolution` a later solve of ``case`` starts from.
        """
        pb = self.problem
        traj.info = PlanInfo(pb.variant, time.perf_counter() - t0, rounds, margin, details=dict(
            details, iterations=st["iterations"], last_iterations=st["n_iter"], solver=pb.solver,
            solver_status=st["status"], intervals=pb.intervals, warm_start=start.source))
        traj.warm_start = OCPSolution(pb, st["x0"], st["lam_x"], st["lam_g"], start.t_ref, margin, case)
        return traj

    def trajectory(self, transition, x: np.ndarray, T: float):
        """The solution's own polynomial pieces: s(t) of degree 2 or 3 per interval, the device's channels."""
        N, order = self.problem.intervals, self.problem.order
        Z, U = self.transcription.unpack(x)
        h = float(np.mean(Z[:, -1])) * T / N
        breaks = h * np.arange(N + 1)
        s, sd = Z[:N, 0], Z[:N, 1] / T
        if order == 2:
            s_coeffs = np.vstack([0.5 * U[:, 0] / T**2, sd, s])
        else:
            s_coeffs = np.vstack([U[:, 0] / T**3 / 6.0, 0.5 * Z[:N, 2] / T**2, sd, s])
        return self.pieces(transition, breaks, s_coeffs, Z, U, h, T)
