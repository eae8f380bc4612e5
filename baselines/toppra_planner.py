r"""Bang-bang baseline through ``toppra`` (TOPP-RA) with the TSA constraints as toppra constraints.

The path is the straight 1-DoF line X(s) = X_i + s Δ, s ∈ [0, 1] (a toppra ``SplineInterpolator``
through the two ends), on toppra gridpoints uniform in the motor angle θ, N intervals with the
two end ones split 4 times more (:func:`~tsa_topp.baselines.toppra_rows.theta_gridpoints`: X ∝ θ² near
zero twist, where a grid uniform in s is far too coarse; ṡ grows like √t leaving rest). The
speed ceiling E13 is a path-varying bound on x = ṡ²; torque and tension are toppra
``LinearConstraint`` rows a u + b x + c ≤ 0 (u = s̈, x = ṡ²) that are proved conservative for
the exact model at every reference profile (:mod:`tsa_topp.baselines.toppra_rows` explains the math).
The plan:

1. first reference x_r = x_top / 2 at every gridpoint (no solve needed); the first iterate is
   already feasible at the gridpoints, because the rows are;
2. solve with ``toppra.algorithm.TOPPRA`` (reachability analysis, seidel by default);
3. re-linearize around the solution (x_r ← ṡ_k², where the rows touch the exact boundary) and
   repeat until t_f moves by less than 0.1 % (3 solves on every move measured);
4. read the profile as constant-acceleration pieces (``profile_to_trajectory``, toppra's
   ``ParametrizeConstAccel`` semantics) or toppra's ``ParametrizeSpline``;
5. :func:`~tsa_topp.verify.verify` judges the continuous plan, since nothing is imposed between
   gridpoints: if a bound is broken there, the limits are backed off by twice the measured
   relative excess and the plan is redone from the last profile, as
   :func:`~tsa_topp.phase_plane.plan_phase_plane` does.

toppra failures become the project's errors: an empty controllable set is checked against the
exact phase-plane profile, so the message says whether the exact model agrees or only the
conservative rows are too strict, and where (X in mm).
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from tsa_topp.errors import (InfeasibleTransitionError, InvalidParameterError, PlannerError, TSAToppError,
                             require_extra)
from tsa_topp.params import Limits
from tsa_topp.plan_info import PlanInfo
from tsa_topp.phase_plane import DEFAULT_GRIDPOINTS as PHASE_PLANE_GRIDPOINTS
from tsa_topp.phase_plane import PhasePlaneProfile, phase_plane_profile, profile_to_trajectory
from tsa_topp.trajectory import Trajectory
from tsa_topp.transition import Transition
from tsa_topp.backoff import plan_with_backoff
from tsa_topp.checks import require_instance, require_int
from tsa_topp.verify import verify

from . import toppra_rows as rows
from .toppra_rows import NodeData, SIDES, theta_gridpoints

__all__ = ["plan_toppra", "toppra_profile", "relinearize", "solve_rows", "theta_gridpoints", "ToppraProfile",
           "SOLVERS", "PARAMETRIZERS", "DEFAULT_GRIDPOINTS", "MAX_ITERATIONS", "RowsTooStrictError",
           "FALLBACK_FACTOR", "MAX_MARGIN_ROUNDS", "import_toppra", "check_solver", "empty_set_error", "on_grid",
           "plan_relinearized", "relinearized_info"]

DEFAULT_GRIDPOINTS = 400
#: Re-linearization rounds allowed; the tests assert far fewer are used (see ``iterations``).
MAX_ITERATIONS = 8
#: grid refinement of the one retry when the rows (not the model) empty the controllable set
FALLBACK_FACTOR = 2
_RTOL = 1e-3              # stop when t_f moves by less than 0.1 %
MAX_MARGIN_ROUNDS = 8

#: toppra solver wrappers by name. All but seidel need optional packages; availability is
#: checked when a solver is asked for, with the names toppra itself reports.
SOLVERS: dict[str, str] = {
    "seidel": "seidel",
    "hotqpoases": "hotqpoases",
    "qpoases": "qpoases",
    "ecos": "ecos",
    "cvxpy": "cvxpy",
}


# --------------------------------------------------------------------------- toppra run
@dataclass(frozen=True)
class ToppraProfile:
    """Result of the re-linearized toppra solve on one limit set.

    Attributes
    ----------
    profile : PhasePlaneProfile — gridpoints, ṡ, s̈ per interval, durations, x_top and K_max roofs
    durations : tuple[float, ...] — t_f of each re-linearization iterate [s]
    linearization_time_s : float — building and proving the linear rows, all iterates [s]
    solve_time_s : float — inside toppra (solver set-up and reachability), all iterates [s]
    """

    profile: PhasePlaneProfile
    durations: tuple[float, ...]
    linearization_time_s: float
    solve_time_s: float

    @property
    def iterations(self) -> int:
        return len(self.durations)


def import_toppra():
    require_extra("toppra", "toppra", "the toppra baseline")
    import toppra  # deferred: toppra imports matplotlib at module level

    from . import toppra_constraints

    return toppra, toppra_constraints


def check_solver(solver: Any) -> str:
    try:
        wrapper = SOLVERS[solver]
    except (KeyError, TypeError):
        raise InvalidParameterError(f"unknown toppra solver {solver!r}; valid: {', '.join(SOLVERS)}") from None
    toppra, _ = import_toppra()
    # toppra's own availability check (it reports ecos unavailable: "currently failing")
    available = [name for name, ok in toppra.solverwrapper.available_solvers(output_msg=False) if ok]
    if wrapper not in available:
        raise InvalidParameterError(
            f"toppra solver {solver!r} is not available in this environment; available: "
            f"{', '.join(n for n in available if n in SOLVERS)}"
        )
    return wrapper


class RowsTooStrictError(InfeasibleTransitionError):
    """toppra's controllable set is empty under the conservative linear rows although the exact
    model admits the move (a grid-specific corner: :func:`plan_toppra` retries on a finer grid)."""


def empty_set_error(node, K: np.ndarray, what: str, exact: Callable[[], Any], model: str = "the exact model",
                    label: str = "phase-plane t_f", detail: Callable[[int], str] | None = None) -> TSAToppError:
    """Typed error of any device's empty controllable set: where it broke (the last node of ``K``
    with a NaN), and whether the exact model agrees (``exact()`` raises) or only the rows fail
    (:class:`RowsTooStrictError`; ``exact().duration`` is its ``label``, ``detail(k)`` more words)."""
    bad = np.flatnonzero(np.isnan(K).any(axis=1))
    k = int(bad[-1]) if bad.size else 0
    where = f"controllable set empty at {node.where(k)}"
    try:
        tf = exact().duration
    except InfeasibleTransitionError as exc:
        return InfeasibleTransitionError(f"{what}: {where}; {model} agrees: {exc}")
    return RowsTooStrictError(f"{what}: {where}, although {model} admits the move ({label} = {tf * 1e3:.4g} ms): the "
                              f"conservative linear rows are too strict there{detail(k) if detail else ''}")


def _diagnose(node: NodeData, P, sense, K: np.ndarray, what: str) -> TSAToppError:
    """The single device's empty controllable set, checked against its exact phase-plane profile
    (on the phase plane's own default grid, not toppra's: its verdict should not depend on N)."""
    def detail(k: int) -> str:
        upper = np.where(sense > 0, P[k], np.inf).min()
        j_lo = int(np.argmax(np.where(sense < 0, P[k], -np.inf)))
        return (f"; at rest the torque row allows Ẍ <= {upper:.4g} m/s², the {SIDES[j_lo // 2][0]} row needs "
                f"Ẍ >= {P[k, j_lo]:.4g} m/s²")

    return empty_set_error(node, K, what, lambda: phase_plane_profile(node.transition, PHASE_PLANE_GRIDPOINTS,
                                                                      node.limits), detail=detail)


def on_grid(state: dict[str, Any], solve: Callable[[int, Any], Any]):
    """``solve(N, x_ref)`` with ``state``'s grid size ``"N"`` and reference ``"x_ref"``; when the rows
    alone empty the controllable set on the requested grid (``state["requested"]``:
    :class:`RowsTooStrictError`), once more on :data:`FALLBACK_FACTOR` times as many intervals from
    no reference, which ``state`` then keeps. Every device's toppra planner retries through it."""
    try:
        return solve(state["N"], state["x_ref"])
    except RowsTooStrictError:
        # measured in the soak (tests/soak.py): 7 of 1,788 feasible moves, all with the empty set
        # at the end splits (s > 0.998), each solved on 2 N; the next refusal is final
        if state["N"] != state["requested"]:
            raise
        state.update(N=FALLBACK_FACTOR * state["requested"], x_ref=None)
        return solve(state["N"], None)


def solve_rows(node, x_ref: np.ndarray, wrapper: str, diagnose: Callable[..., TSAToppError]):
    """One linearize-and-solve of any device's rows (``node``, as :func:`~.toppra_rows.node_rows`
    reads it, with its ``transition``): (ṡ at the gridpoints, controllable sets, row time [s],
    toppra time [s]). An empty controllable set raises ``diagnose(node, P, sense, K, what)``."""
    toppra, tc = import_toppra()
    t0 = time.perf_counter()
    P, Q, sense = rows.node_rows(node, x_ref)
    a, b, c = rows.stage_rows(node, P, Q, sense)
    t1 = time.perf_counter()
    names = [side.name for side in node.sides for _ in range(2)] * 2
    tr = node.transition
    path = toppra.SplineInterpolator([0.0, 1.0], [[tr.start], [tr.goal]], bc_type="natural")
    constraints = [tc.PathSpeedCeiling(node.s, node.x_top), tc.LinearizedTSAConstraint(node.s, a, b, c, names)]
    try:
        algo = toppra.algorithm.TOPPRA(constraints, path, gridpoints=node.s, solver_wrapper=wrapper)
        _, sd, _, K = algo.compute_parameterization(0.0, 0.0, return_data=True)
        code = algo.problem_data.return_code
    except TSAToppError:
        raise
    except Exception as exc:  # toppra raises bare ValueError/AssertionError/solver errors
        raise PlannerError(f"toppra ({wrapper}) failed: {type(exc).__name__}: {exc}") from None
    ok = toppra.algorithm.ParameterizationReturnCode.Ok
    if code != ok:
        if K is None or np.isnan(K).any():
            raise diagnose(node, P, sense, K if K is not None else np.full((node.s.size, 2), np.nan),
                           f"toppra returned {code.name}")
        raise PlannerError(f"toppra returned {code.name} (forward pass) on {node.s.size} gridpoints")
    if sd is None or not np.all(np.isfinite(sd)):
        raise PlannerError(f"toppra returned no finite path-velocity profile ({code.name})")
    return np.asarray(sd, dtype=float), np.asarray(K, dtype=float), t1 - t0, time.perf_counter() - t1


def _profile(node, sd: np.ndarray, K: np.ndarray) -> PhasePlaneProfile:
    s = node.s
    ds = np.diff(s)
    x = sd * sd
    sum_sd = sd[:-1] + sd[1:]
    if np.any(sum_sd <= 0.0):
        k = int(np.flatnonzero(sum_sd <= 0.0)[0])
        raise InfeasibleTransitionError(f"the toppra profile stalls (ṡ = 0) at {node.where(k)}")
    dt = 2.0 * ds / sum_sd
    sdd = (x[1:] - x[:-1]) / (2.0 * ds)
    return PhasePlaneProfile(s, sd, sdd, dt, np.sqrt(node.x_top), np.sqrt(np.maximum(K[:, 1], 0.0)))


def relinearize(node, wrapper: str, max_iterations: int = MAX_ITERATIONS, rtol: float = _RTOL,
                x_ref: np.ndarray | None = None, diagnose: Callable[..., TSAToppError] = _diagnose) -> ToppraProfile:
    """The re-linearized toppra solve of any device's rows (:func:`solve_rows`): from ``x_ref``,
    re-linearized around each solution (x_r ← ṡ_k²) until t_f moves by less than ``rtol``.

    Parameters
    ----------
    node : the device's rows data (:class:`~.toppra_rows.NodeData`, the pair's ``PairRows``)
    wrapper : str — toppra solver wrapper (:func:`check_solver`)
    max_iterations : int — solves allowed (≥ 1); rtol : float — relative change of t_f that stops
    x_ref : ndarray, shape (K,), optional — first reference ṡ² [1/s²]; default x_top / 2
    diagnose : callable — the typed error of an empty controllable set (default: the single
        device's, against its exact phase plane)
    """
    if x_ref is None:
        x_ref = 0.5 * node.x_top
    durations: list[float] = []
    t_lin = t_solve = 0.0
    for _ in range(max_iterations):
        sd, K, dt_lin, dt_solve = solve_rows(node, x_ref, wrapper, diagnose)
        t_lin, t_solve = t_lin + dt_lin, t_solve + dt_solve
        prof = _profile(node, sd, K)
        durations.append(prof.duration)
        if len(durations) > 1 and abs(durations[-1] - durations[-2]) < rtol * durations[-1]:
            break
        x_ref = sd * sd
    return ToppraProfile(prof, tuple(durations), t_lin, t_solve)


def plan_relinearized(transition, N: int, solve: Callable, convert: Callable, what: str,
                      judge: Callable = verify) -> tuple[Any, float, int, dict[str, Any]]:
    """Any device's toppra plan: ``solve(n, x_ref, limits)`` — its re-linearized
    :class:`ToppraProfile` on n intervals from the reference ṡ² ``x_ref`` (``limits`` None: the
    move's own) — retried once on a finer grid (:func:`on_grid`), made a plan by
    ``convert(profile, limits)`` and backed off until ``judge`` accepts it; a back-off round starts
    from the previous round's profile (the limits barely moved).

    Returns
    -------
    (plan, margin, rounds, state) — ``state["N"]``: the grid used; ``state["profiles"]``: the
    ToppraProfile of every round, in order
    """
    state: dict[str, Any] = {"x_ref": None, "N": N, "requested": N, "profiles": []}

    def plan_at(margin: float):
        limits = transition.limits.tightened(margin) if margin else None
        tp = on_grid(state, lambda n, x_ref: solve(n, x_ref, limits))
        state["x_ref"] = tp.profile.sd ** 2
        state["profiles"].append(tp)
        return convert(tp, limits)

    traj, margin, rounds = plan_with_backoff(plan_at, what, max_rounds=MAX_MARGIN_ROUNDS, judge=judge)
    return traj, margin, rounds, state


def relinearized_info(method: str, t0: float, rounds: int, margin: float, state: dict[str, Any], gridpoints: int,
                      solver: str, **details) -> PlanInfo:
    """Any device's toppra :class:`~tsa_topp.PlanInfo` from :func:`plan_relinearized`'s result: the
    plan time since ``t0`` [s, ``time.perf_counter``]; details ``iterations`` (of the accepted
    round), ``gridpoints``, ``gridpoints_used``, ``solver``, the device's ``details``, ``durations_s``."""
    tp = state["profiles"][-1]
    return PlanInfo(method, time.perf_counter() - t0, rounds, margin, details=dict(
        iterations=tp.iterations, gridpoints=int(gridpoints), gridpoints_used=int(state["N"]), solver=solver,
        **details, durations_s=list(tp.durations)))


def toppra_profile(
    transition: Transition,
    gridpoints: int = DEFAULT_GRIDPOINTS,
    solver: str = "seidel",
    limits: Limits | None = None,
    max_iterations: int = MAX_ITERATIONS,
    rtol: float = _RTOL,
    x_ref: np.ndarray | None = None,
) -> ToppraProfile:
    """Re-linearized toppra profile on ``gridpoints`` intervals (no continuous-time check).

    Parameters
    ----------
    transition : Transition
    gridpoints : int — number of path intervals N, ≥ 10 (toppra gets N + 9 gridpoints: the end
        intervals are split further, :func:`~tsa_topp.baselines.toppra_rows.theta_gridpoints`)
    solver : str — toppra solver wrapper, a key of :data:`SOLVERS`
    limits : Limits, optional — overrides ``transition.limits`` (back-off margins)
    max_iterations : int — re-linearization rounds allowed (≥ 1); 1 gives the first iterate
    rtol : float — stop when t_f changes by less than this fraction
    x_ref : ndarray, shape (gridpoints + 9,), optional — first reference ṡ² [1/s²] at toppra's
        gridpoints (e.g. the profile of a previous solve); default x_top / 2 at every gridpoint

    Raises
    ------
    InvalidParameterError, InfeasibleTransitionError, PlannerError
    """
    require_instance("transition", transition, Transition)
    N = require_int("gridpoints", gridpoints, 10)
    its = require_int("max_iterations", max_iterations, 1)
    wrapper = check_solver(solver)
    node = rows.node_data(transition, theta_gridpoints(transition, N), transition.limits if limits is None else limits)
    if x_ref is not None and np.shape(x_ref) != node.s.shape:
        raise InvalidParameterError(f"x_ref has shape {np.shape(x_ref)}, expected {node.s.shape}")
    return relinearize(node, wrapper, its, rtol, x_ref)


# --------------------------------------------------------------------------- trajectory
def _const_accel(transition: Transition, tp: ToppraProfile, toppra) -> Trajectory:
    # s̈ constant per interval: exactly toppra's ParametrizeConstAccel, as exact degree-2 pieces
    return profile_to_trajectory(transition, tp.profile)


def _spline(transition: Transition, tp: ToppraProfile, toppra) -> Trajectory:
    # toppra's default output: a cubic spline through (t_k, X(s_k)); it can overshoot the limits
    prof = tp.profile
    path = toppra.SplineInterpolator([0.0, 1.0], [[transition.start], [transition.goal]], bc_type="natural")
    spl = toppra.parametrizer.ParametrizeSpline(path, prof.s, prof.sd)
    return Trajectory(transition, spl.cspl.x, spl.cspl.c[:, :, 0])


#: toppra parametrizers by their toppra class name: how the solved profile becomes X(t).
PARAMETRIZERS: dict[str, Callable[..., Trajectory]] = {
    "ParametrizeConstAccel": _const_accel,
    "ParametrizeSpline": _spline,
}


def plan_toppra(
    transition: Transition,
    gridpoints: int = DEFAULT_GRIDPOINTS,
    solver: str = "seidel",
    parametrizer: str = "ParametrizeConstAccel",
    max_iterations: int = MAX_ITERATIONS,
) -> Trajectory:
    """Time-optimal bang-bang plan by toppra, feasible for the exact model by :func:`~tsa_topp.verify.verify`.

    Parameters
    ----------
    transition : Transition
    gridpoints : int — number of path intervals N (uniform in motor angle; toppra gets N + 9
        gridpoints, the end intervals split further), ≥ 10
    solver : str — toppra solver wrapper (:data:`SOLVERS`; ``"seidel"`` is always installed)
    parametrizer : str — :data:`PARAMETRIZERS` key: ``"ParametrizeConstAccel"`` (exact
        constant-acceleration pieces, default) or ``"ParametrizeSpline"`` (toppra's cubic spline)
    max_iterations : int — re-linearization rounds allowed per limit set

    Returns
    -------
    Trajectory — ``info`` (:class:`~tsa_topp.PlanInfo`: ``margin`` is the relative back-off that
    made the continuous plan feasible); ``info.details``: ``iterations`` (of the accepted
    round; a back-off round starts from the previous profile), ``gridpoints``, ``gridpoints_used``
    (``FALLBACK_FACTOR`` × gridpoints when the conservative rows emptied the controllable set on
    the requested grid although the exact model admits the move; one retry), ``solver``,
    ``parametrizer``, ``toppra_time_s`` (inside toppra),
    ``linearization_time_s`` (rows), ``first_iterate_duration_s``,
    ``durations_s`` (t_f per iterate).

    Raises
    ------
    InvalidParameterError — bad option (unknown solver or parametrizer names list the valid ones)
    InfeasibleTransitionError — empty controllable set (exact, or only under the conservative rows
        on both grids: :class:`RowsTooStrictError`)
    PlannerError — toppra failed, or the continuous plan could not be made feasible
    """
    t0 = time.perf_counter()
    require_instance("transition", transition, Transition)
    try:
        convert = PARAMETRIZERS[parametrizer]
    except (KeyError, TypeError):
        raise InvalidParameterError(
            f"unknown toppra parametrizer {parametrizer!r}; valid: {', '.join(PARAMETRIZERS)}"
        ) from None
    toppra, _ = import_toppra()
    N = require_int("gridpoints", gridpoints, 10)
    traj, margin, rounds, state = plan_relinearized(
        transition, N, lambda n, x_ref, limits: toppra_profile(transition, n, solver, limits, max_iterations,
                                                               x_ref=x_ref),
        lambda tp, limits: convert(transition, tp, toppra), f"toppra ({parametrizer})")
    tps = state["profiles"]
    traj.info = relinearized_info(
        "toppra", t0, rounds, margin, state, gridpoints, solver, parametrizer=parametrizer,
        toppra_time_s=sum(t.solve_time_s for t in tps), linearization_time_s=sum(t.linearization_time_s for t in tps),
        first_iterate_duration_s=tps[0].durations[0])  # the cold start's first
    return traj
