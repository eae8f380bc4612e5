r"""Ruckig (jerk-limited, time-optimal under constant limits) made safe for the TSA.

Ruckig plans a rest-to-rest move in payload space X under *constant* limits: |Ẋ| ≤ v̄,
ā⁻ ≤ Ẍ ≤ ā⁺ (asymmetric, ā⁻ < 0 < ā⁺) and |X⃛| ≤ j̄. The TSA's limits vary along the stroke and
with speed (docs/model.md E13–E15). This module derives constant limits that are guaranteed to keep them,
then expands them as far as the exact :func:`~tsa_topp.verify.verify` allows.

Guaranteed limits (derivation)
------------------------------
A 1-DoF rest-to-rest ruckig profile is monotone and stays within its limits, so every state it
passes through lies in the box

    B(v̄) = { (X, Ẋ, Ẍ) : X between X_i and X_f,  sgn(Δ) Ẋ ∈ [0, v̄],  Ẍ ∈ [ā⁻, ā⁺] }.

*Speed (E13).* |Ẋ| ≤ J(X) θ̇_n on all of B iff v̄ ≤ min_X J(X) θ̇_n; J (E3) increases with X, so
the minimum is at the lower end of the stroke (it is taken over the grid below, which contains
both ends, so it is exact).

*Torque and tension (E14, E15).* At fixed (X, Ẋ) the admissible Ẍ is one interval
[Ẍ_lo, Ẍ_hi](X, Ẋ) (τ increases with Ẍ while T > 0, docs/model.md §1.2). It comes from
:meth:`TimeScaling.accel_bounds`, which works in s̈: Ẍ = Δ s̈, and the two ends swap for Δ < 0.
Every Ẍ in [ā⁻, ā⁺] is admissible at every reachable (X, Ẋ) iff

    ā⁺ ≤ A⁺(v̄) = min { Ẍ_hi(X, Ẋ) : X on the stroke, sgn(Δ) Ẋ ∈ [0, v̄] }
    ā⁻ ≥ A⁻(v̄) = max { Ẍ_lo(X, Ẋ) : same set }.

A⁺ is non-increasing and A⁻ non-decreasing in v̄ (the set grows), so a faster speed limit costs
acceleration: ruckig needs A⁻(v̄) < 0 < A⁺(v̄). Among the speeds of the grid that allow it, the
guaranteed box is the one with the shortest ruckig duration (one ruckig call per candidate, a few
µs each). The extrema are taken on a grid of ``_X_NODES`` contractions × ``_V_NODES`` speeds
(both ends of both ranges included, the speed extrema as running min/max along the speed axis);
between the nodes the functions are smooth, so the grid extrema are backed off by the relative
``_GRID_MARGIN`` = 1e-3, twenty times the largest grid error measured against a 16× finer grid
over the test transitions of every limit set (5.7e-5). The tests check the guaranteed box against
that finer grid, and the plan made with it is still judged by ``verify`` like every other.

Expansion
---------
The box is conservative: the profile is never at full speed at both ends of the stroke. Three
scale factors f = (f_v, f_a⁺, f_a⁻) ≥ 1 multiply (v̄, ā⁺, ā⁻). Ruckig is time-optimal under its
limits, so larger limits never lengthen the motion; the search raises one factor at a time
(coordinate sweeps) while the plan passes ``verify``:

1. probe f_i (1 + rtol): if it fails, coordinate i is at its boundary;
2. else bracket [last feasible, first infeasible] starting from the cap (beyond the cap no state
   of the stroke admits that limit, so the factor cannot be binding there) and shrink it by
   false position on the violation of the bounds broken at hi (safeguarded by bisection, see
   ``_expand_one``) until hi/lo − 1 ≤ rtol.

Sweeps repeat until a sweep in which every coordinate's first probe fails: then one step more
(× (1 + rtol)) on any binding factor fails ``verify`` while the returned plan passes, and the
final limits are never below the guaranteed ones (the factors start at 1 and only move to
verified-feasible values). Factors the profile does not reach (a short move that never cruises)
end at their cap and are reported as not binding. The feasible set of factors is not a box, so
coordinate ascent depends on the order: the search runs velocity-first and accelerations-first,
each from the guaranteed box, and keeps the shorter plan (``_ORDERS``).

The search itself is driven by a screening ``verify`` with 10× fewer samples (``_SCREEN_SAMPLES``,
about 6× cheaper); its boundary lies within a step of the judge's. The judge (``verify`` with its
defaults) then has the last word: binding factors step back by (1 + rtol) until it passes, and
the final sweep, which certifies the boundary as above, runs with the judge. On 54 test
transitions this takes a median of 4 full verify calls (beside ~36 screening ones).

The returned :class:`~tsa_topp.trajectory.Trajectory` is exact: ruckig's profile is piecewise
cubic in time; its phase durations, start states (p, v, a) and jerks become the PPoly pieces.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np
import ruckig

from tsa_topp.checks import require_instance, require_int, require_positive
from tsa_topp.constraints import TimeScaling
from tsa_topp.errors import InfeasibleTransitionError, InvalidParameterError, PlannerError
from tsa_topp.plan_info import PlanInfo
from tsa_topp.trajectory import Trajectory
from tsa_topp.transition import Transition
from tsa_topp.verify import DEFAULT_TOL, VerificationReport, verify

__all__ = [
    "DEFAULT_MAX_JERK",
    "EXPANSION_RTOL",
    "JERK_RANGE",
    "RuckigLimits",
    "guaranteed_limits",
    "ruckig_trajectory",
    "plan_ruckig",
]

#: Default payload jerk limit [m/s³], derived from the jerk OCP's default plan of the reference
#: move: ``plan_ocp_jerk`` at its default 5 % time budget (the knee of its 5 → 30 mm Pareto front)
#: peaks at 1.48e3 m/s³ on 5 → 30 mm (measured with ``verify``); rounded to 1.5e3, so ruckig and
#: the jerk OCP are compared at equal peak jerk there. A test re-derives it from the live plan.
DEFAULT_MAX_JERK = 1.5e3
#: Relative resolution of the expansion: "one step more" is a factor (1 + EXPANSION_RTOL).
EXPANSION_RTOL = 1e-3

_X_NODES = 129
_V_NODES = 65
_SLOW_NODES = 12  # geometric speeds 1e-4 … 1 × the first uniform speed node
_GRID_MARGIN = 1e-3  # relative back-off of the grid extrema (module docstring)
_MAX_SWEEPS = 4
_MAX_BRACKET_STEPS = 40
_MAX_BACKOFF = 20
#: Samples of the screening verify that drives the search: 10× fewer than the judge's (about 6× cheaper);
#: its boundary lies within a step of the judge's, which then confirms and certifies it.
_SCREEN_SAMPLES = 2000
_NAMES = ("velocity", "max_acceleration", "min_acceleration")
#: Coordinate orders of the expansion, each started from the guaranteed box; the shorter plan wins.
#: The feasible set is not a box, so the order matters: velocity first is best on 38 of the 42
#: grid transitions, accelerations first gains up to 8 % on the other 4 (near the top of the range).
_ORDERS = ((0, 1, 2), (1, 2, 0))


@dataclass(frozen=True)
class RuckigLimits:
    """Constant limits handed to ruckig, in payload space (X-space, not s), SI.

    Attributes
    ----------
    max_velocity : float — v̄ > 0, |Ẋ| ≤ v̄ [m/s]
    max_acceleration : float — ā⁺ > 0, Ẍ ≤ ā⁺ [m/s²]
    min_acceleration : float — ā⁻ < 0, Ẍ ≥ ā⁻ [m/s²]
    """

    max_velocity: float
    max_acceleration: float
    min_acceleration: float

    def scaled(self, factors: Sequence[float]) -> "RuckigLimits":
        """The limits multiplied by (f_v, f_a⁺, f_a⁻)."""
        fv, fa, fd = factors
        return RuckigLimits(self.max_velocity * fv, self.max_acceleration * fa, self.min_acceleration * fd)


#: Jerk range ruckig is trusted with [m/s³]. Its documentation (docs.ruckig.com, "Numerical
#: Stability") guarantees kinematic limits to 1e-12 absolute and asks for limits below 1e9; a limit
#: it keeps to our 1e-6 relative tolerance must therefore be at least 1e-12 / 1e-6.
JERK_RANGE = (1e-12 / DEFAULT_TOL, 1e9)


def _check_jerk(max_jerk: Any) -> float:
    j = require_positive("max_jerk", max_jerk, "m/s³")
    lo, hi = JERK_RANGE
    if not lo <= j <= hi:
        raise InvalidParameterError(
            f"max_jerk = {j:g} m/s³ is outside [{lo:g}, {hi:g}] m/s³, the range in which ruckig keeps "
            f"its limits to the verifier's relative tolerance {DEFAULT_TOL:g}"
        )
    return j


def _accel_box(ts: TimeScaling, speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ẍ_lo, Ẍ_hi [m/s²] at every (speed, X) node, shape (len(speeds), K); lo > hi where empty."""
    delta = ts.transition.delta
    lo, hi = ts.accel_bounds(np.asarray(speeds, dtype=float)[:, None] / abs(delta))
    if delta > 0:
        return lo * delta, hi * delta
    return hi * delta, lo * delta


def _worst_case_curves(ts: TimeScaling, speeds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A⁻(v), A⁺(v) of the module docstring at the grid speeds (running extrema), shape (len(speeds),)."""
    x_lo, x_hi = _accel_box(ts, speeds)
    # an empty interval has lo > hi; min/max over X then make A⁻ ≥ A⁺, which rejects that speed
    a_hi = np.minimum.accumulate(np.min(x_hi, axis=1))
    a_lo = np.maximum.accumulate(np.max(x_lo, axis=1))
    return a_lo, a_hi


def _ruckig_input(transition: Transition, lim: RuckigLimits, max_jerk: float) -> ruckig.InputParameter:
    inp = ruckig.InputParameter(1)
    inp.current_position = [transition.start]
    inp.target_position = [transition.goal]
    inp.current_velocity, inp.current_acceleration = [0.0], [0.0]
    inp.target_velocity, inp.target_acceleration = [0.0], [0.0]
    inp.max_velocity = [lim.max_velocity]
    inp.min_velocity = [-lim.max_velocity]
    inp.max_acceleration = [lim.max_acceleration]
    inp.min_acceleration = [lim.min_acceleration]
    inp.max_jerk = [max_jerk]
    return inp


def _calculate(inp: ruckig.InputParameter) -> ruckig.Trajectory:
    """Run ruckig; every failure becomes a PlannerError naming ruckig's result code."""
    out = ruckig.Trajectory(1)
    try:
        result = ruckig.Ruckig(1).calculate(inp, out)
    except ruckig.RuckigError as exc:  # the python binding raises where C++ returns ErrorInvalidInput
        code = ruckig.Result.ErrorInvalidInput
        msg = " ".join(str(exc).split())[:300]
        raise PlannerError(f"ruckig result {code.name} ({int(code)}): {msg}") from None
    if int(result) < 0:
        raise PlannerError(
            f"ruckig result {result.name} ({int(result)}) for v_max = {inp.max_velocity[0]:.6g} m/s, "
            f"a in [{inp.min_acceleration[0]:.6g}, {inp.max_acceleration[0]:.6g}] m/s², "
            f"j_max = {inp.max_jerk[0]:.6g} m/s³"
        )
    return out


def _pieces(out: ruckig.Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Breaks and cubic coefficients (highest power first) of ruckig's single-DoF profile."""
    profile = out.profiles[0][0]
    phases = []
    brake = profile.brake
    if brake.duration > 0.0:  # never from rest, but ruckig prepends it when the start is outside limits
        phases += list(zip(brake.t, brake.p, brake.v, brake.a, brake.j))
    phases += list(zip(profile.t, profile.p[:-1], profile.v[:-1], profile.a[:-1], profile.j))
    # drop empty phases (and round-off slivers, which would make the breaks non-increasing)
    phases = [ph for ph in phases if ph[0] > 1e-12 * out.duration]
    dt = np.array([ph[0] for ph in phases])
    coeffs = np.array([[j / 6.0, a / 2.0, v, p] for _, p, v, a, j in phases]).T
    return np.concatenate([[0.0], np.cumsum(dt)]), coeffs


def ruckig_trajectory(transition: Transition, limits: RuckigLimits, max_jerk: float,
                      info: PlanInfo | None = None) -> Trajectory:
    """Ruckig's rest-to-rest profile under the constant ``limits`` as an exact Trajectory.

    No safety logic: the result is whatever ruckig plans under these limits (use
    :func:`plan_ruckig` for a plan that keeps the TSA's constraints).

    Parameters
    ----------
    transition : Transition
    limits : RuckigLimits — payload-space limits [m/s, m/s²]
    max_jerk : float — |X⃛| bound [m/s³]
    info : PlanInfo, optional — the trajectory's ``info``

    Raises
    ------
    InvalidParameterError — bad ``max_jerk``
    PlannerError — ruckig rejected the input or returned an error result (code in the message)
    """
    j = _check_jerk(max_jerk)
    out = _calculate(_ruckig_input(transition, limits, j))
    breaks, coeffs = _pieces(out)
    return Trajectory(transition, breaks, coeffs, info)


def guaranteed_limits(transition: Transition, max_jerk: float = DEFAULT_MAX_JERK,
                      x_nodes: int = _X_NODES, v_nodes: int = _V_NODES) -> RuckigLimits:
    """Constant limits that keep E13–E15 at every state a ruckig profile can reach.

    Parameters
    ----------
    transition : Transition
    max_jerk : float — jerk limit [m/s³]; picks, among admissible speed limits, the box with the
        shortest ruckig duration
    x_nodes, v_nodes : int — grid of contractions along the stroke and of speeds in [0, v_ceiling]
        (≥ 2 each)

    Returns
    -------
    RuckigLimits — the grid extrema with the accelerations backed off by ``_GRID_MARGIN``

    Raises
    ------
    InfeasibleTransitionError — no speed limit v̄ > 0 leaves ā⁻ < 0 < ā⁺ (the payload cannot both
        start and stop everywhere on the stroke under the limits).
    """
    j = _check_jerk(max_jerk)
    require_instance("transition", transition, Transition)
    for name, n in (("x_nodes", x_nodes), ("v_nodes", v_nodes)):
        require_int(name, n, 2)
    ts = TimeScaling(transition, np.linspace(0.0, 1.0, int(x_nodes)))
    v_ceiling = float(np.min(ts.sd_max())) * abs(transition.delta)
    uniform = np.linspace(0.0, v_ceiling, int(v_nodes))
    # slow speeds below the first uniform node: where friction and the holding torque leave only a
    # sliver of acceleration at rest, it can close before v_ceiling / (v_nodes − 1) (extra nodes
    # only refine the grid, so the running extrema stay exact at every node)
    speeds = np.union1d(uniform, uniform[1] * np.geomspace(1e-4, 1.0, _SLOW_NODES, endpoint=False))
    a_lo, a_hi = _worst_case_curves(ts, speeds)
    ok = np.flatnonzero((a_lo < 0.0) & (a_hi > 0.0) & (speeds > 0.0))
    if ok.size == 0:
        closed_at_rest = not (a_lo[0] < 0.0 < a_hi[0])
        k = 0 if closed_at_rest else 1  # else it closes before the slowest speed node
        at = "at rest" if closed_at_rest else f"at {speeds[1]:.3g} m/s (at rest [{a_lo[0]:.4g}, {a_hi[0]:.4g}])"
        raise InfeasibleTransitionError(
            f"no constant limits keep the TSA's bounds from {transition.start * 1e3:.4g} mm to "
            f"{transition.goal * 1e3:.4g} mm: {at} the worst-case admissible acceleration over the "
            f"stroke is [{a_lo[k]:.4g}, {a_hi[k]:.4g}] m/s², which must contain both signs "
            f"(max_torque {transition.limits.max_torque * 1e3:.4g} mN·m, min_tension "
            f"{transition.limits.min_tension:.4g} N)"
        )
    best, best_t, failure = None, math.inf, None
    for k in ok:
        shrink = 1.0 - _GRID_MARGIN
        lim = RuckigLimits(float(speeds[k]), float(a_hi[k]) * shrink, float(a_lo[k]) * shrink)
        try:
            t = _calculate(_ruckig_input(transition, lim, j)).duration
        except PlannerError as exc:  # ruckig rejects this candidate box (seen: step 1 on a 4 µm move); others remain
            failure = exc
            continue
        if t < best_t:
            best, best_t = lim, t
    if best is None:
        raise failure
    return best


def _expansion_caps(transition: Transition, base: RuckigLimits) -> np.ndarray:
    """Factors beyond which no state of the stroke admits the limit (so it can only be non-binding)."""
    ts = TimeScaling(transition, np.linspace(0.0, 1.0, _X_NODES))
    sd = ts.sd_max() * abs(transition.delta)
    v_top = float(np.max(sd))
    x_lo, x_hi = _accel_box(ts, np.linspace(0.0, v_top, _V_NODES))
    fine = x_lo <= x_hi
    a_top = float(np.max(np.where(fine, x_hi, -np.inf)))
    a_bottom = float(np.min(np.where(fine, x_lo, np.inf)))
    caps = np.array([v_top / base.max_velocity, a_top / base.max_acceleration,
                     a_bottom / base.min_acceleration])
    return np.maximum(caps, 1.0)


class _Search:
    """Memoized verify of the ruckig plan at scale factors; counts the evaluations.

    ``min_samples`` None is the judge itself (``verify`` with its defaults); a number gives the
    cheaper screening verify of the search.
    """

    def __init__(self, transition: Transition, base: RuckigLimits, max_jerk: float,
                 min_samples: int | None = None):
        self.transition, self.base, self.max_jerk = transition, base, max_jerk
        self.kwargs = {} if min_samples is None else {"min_samples": min_samples}
        self.evaluations = 0
        self._memo: dict[tuple, tuple[Trajectory, VerificationReport]] = {}

    def __call__(self, factors) -> tuple[Trajectory, VerificationReport]:
        key = tuple(float(f) for f in factors)
        if key not in self._memo:
            self.evaluations += 1
            traj = ruckig_trajectory(self.transition, self.base.scaled(key), self.max_jerk)
            self._memo[key] = (traj, verify(traj, **self.kwargs))
        return self._memo[key]


def _broken(rep: VerificationReport) -> tuple[str, ...] | None:
    """Names of the bounds a report breaks; None when it also fails for another reason."""
    names = tuple(c.name for c in rep.checks.values() if c.violation > rep.tol)
    return names if len(names) == len(rep.problems) else None


def _gap(rep: VerificationReport, names) -> float:
    """Signed distance to the boundary of the bounds ``names`` (> 0 beyond it); NaN if unknown."""
    if not names:
        return math.nan
    return max(rep.checks[n].violation for n in names) - rep.tol


def _expand_one(search: _Search, f: list[float], i: int, cap: float, rtol: float) -> bool:
    """Raise f[i] to the verify boundary; False when one step more already fails (converged).

    Keeps lo verified feasible and hi verified infeasible. Steps are false position on the gap
    of the bounds broken at hi (the max over all bounds is useless: on the feasible side it is
    often set by another bound that does not move with f[i]); a step that does not halve the
    bracket is followed by a geometric bisection, so the bracket shrinks at least as fast as
    bisection every two steps. Once a false-position step has halved the bracket, the next one
    also probes one step (× (1 + rtol)) past its estimate, which closes an accurate bracket.
    On the 42 grid transitions this takes 37 % fewer verify calls than plain bisection.
    """
    def at(x):
        g = list(f)
        g[i] = x
        return search(g)[1]

    step = f[i] * (1.0 + rtol)
    if step > cap or not at(step).feasible:
        return False
    lo, rep_lo = step, at(step)
    rep_hi = at(cap)
    if rep_hi.feasible:
        f[i] = cap
        return True
    hi, use_fp, trusted = cap, True, False
    for _ in range(_MAX_BRACKET_STEPS):
        if hi / lo - 1.0 <= rtol:
            break
        names = _broken(rep_hi)
        g_lo, g_hi = _gap(rep_lo, names), _gap(rep_hi, names)
        width = math.log(hi / lo)
        fp = use_fp and math.isfinite(g_lo) and math.isfinite(g_hi) and g_hi > g_lo
        c = lo + (hi - lo) * (-g_lo) / (g_hi - g_lo) if fp else math.sqrt(lo * hi)
        c = min(max(c, lo * (1.0 + 0.5 * rtol)), hi / (1.0 + 0.5 * rtol))
        rep = at(c)
        if rep.feasible:
            lo, rep_lo = c, rep
        else:
            hi, rep_hi = c, rep
        if fp and trusted:  # the model has been accurate: one step past its estimate closes the bracket
            x = c * (1.0 + rtol) if rep.feasible else c / (1.0 + rtol)
            if lo < x < hi:
                rep = at(x)
                if rep.feasible:
                    lo, rep_lo = x, rep
                else:
                    hi, rep_hi = x, rep
        halved = math.log(hi / lo) <= 0.5 * width
        trusted = fp and halved
        use_fp = halved or not fp
    f[i] = lo
    return True


def _sweeps(search: _Search, f: list[float], order, caps, rtol: float) -> tuple[list[float], int, bool]:
    """Coordinate sweeps from the feasible ``f`` until one in which no factor moves."""
    f = list(f)
    for sweeps in range(1, _MAX_SWEEPS + 1):
        moved = [_expand_one(search, f, i, float(caps[i]), rtol) for i in order]
        if not any(moved):
            return f, sweeps, True
    return f, _MAX_SWEEPS, False


def plan_ruckig(transition: Transition, max_jerk: float = DEFAULT_MAX_JERK, expand: bool = True,
                rtol: float = EXPANSION_RTOL) -> Trajectory:
    """Jerk-limited ruckig plan that keeps the TSA's exact constraints (passes ``verify``).

    Parameters
    ----------
    transition : Transition
    max_jerk : float — payload jerk limit |X⃛| ≤ max_jerk [m/s³], in :data:`JERK_RANGE`
    expand : bool — expand the guaranteed limits up to the verify boundary (module docstring);
        False returns the plan under the guaranteed limits
    rtol : float — relative resolution of the expansion, in (0, 0.1]

    Returns
    -------
    Trajectory — exact piecewise cubic; ``info`` (:class:`~tsa_topp.PlanInfo`; ``rounds``: the
    candidate plans the full verify judged, ``margin`` 0); ``info.details``: ``max_jerk``, ``rtol``,
    the guaranteed and final limits (``*_guaranteed``, ``*_final``, m/s and m/s²),
    ``duration_guaranteed_s`` (t_f under the guaranteed limits),
    the scale factors (``velocity_scale``, ``max_acceleration_scale``, ``min_acceleration_scale``),
    whether each is binding (``*_binding``), ``search_iterations`` (all verify calls, both orders:
    ``screening_verify_calls`` + ``full_verify_calls``), and for the chosen order
    ``search_order``, ``sweeps`` and ``expansion_converged`` (the judge's sweeps; converged: its
    last sweep confirmed the boundary of every factor).

    Raises
    ------
    InvalidParameterError — max_jerk NaN, infinite or outside :data:`JERK_RANGE`; rtol outside (0, 0.1]
    InfeasibleTransitionError — no constant limits keep the constraints on this segment
    PlannerError — ruckig error result (code in the message), or the guaranteed plan fails verify
    """
    t0 = time.perf_counter()
    require_instance("transition", transition, Transition)
    j = _check_jerk(max_jerk)
    if not isinstance(expand, bool):
        raise InvalidParameterError(f"expand = {expand!r} must be True or False")
    if isinstance(rtol, bool) or not isinstance(rtol, (int, float)) or not 0.0 < rtol <= 0.1:
        raise InvalidParameterError(f"rtol = {rtol!r} must be a number in (0, 0.1]")
    base = guaranteed_limits(transition, j)
    judge = _Search(transition, base, j)
    traj, rep = judge([1.0, 1.0, 1.0])
    if not rep.feasible:
        raise PlannerError(
            "ruckig plan under the guaranteed limits fails verify (grid of the worst case too coarse?): "
            + "; ".join(rep.problems)
        )
    f, sweeps, converged, order, screen = [1.0, 1.0, 1.0], 0, False, None, None
    caps = _expansion_caps(transition, base) if expand else np.ones(3)
    if expand:
        screen = _Search(transition, base, j, _SCREEN_SAMPLES)
        found = []
        for o in _ORDERS:
            g = _sweeps(screen, [1.0, 1.0, 1.0], o, caps, rtol)[0]
            found.append((screen(g)[0].duration, g, o))
        _, f, order = min(found, key=lambda c: c[0])
        # the judge has the last word: step the binding factors back until it agrees, then certify
        # the boundary with it (its final sweep probes one step past every factor)
        binding = [x < c for x, c in zip(f, caps)]
        for _ in range(_MAX_BACKOFF):
            if judge(f)[1].feasible:
                break
            f = [max(1.0, x / (1.0 + rtol)) if b else x for x, b in zip(f, binding)]
        if not judge(f)[1].feasible:
            f = [1.0, 1.0, 1.0]
        f, sweeps, converged = _sweeps(judge, f, order, caps, rtol)
    traj, rep = judge(f)
    final = base.scaled(f)
    info: dict[str, Any] = {"max_jerk": j, "rtol": float(rtol),
                            "duration_guaranteed_s": judge([1.0, 1.0, 1.0])[0].duration}
    for tag, lim in (("guaranteed", base), ("final", final)):
        info[f"max_velocity_{tag}"] = lim.max_velocity
        info[f"max_acceleration_{tag}"] = lim.max_acceleration
        info[f"min_acceleration_{tag}"] = lim.min_acceleration
    for name, fac, cap in zip(_NAMES, f, caps):
        info[f"{name}_scale"] = float(fac)
        # at the cap no state of the stroke admits the limit: the profile cannot be riding it
        info[f"{name}_binding"] = bool(expand and fac < cap)
    screened = 0 if screen is None else screen.evaluations
    info.update(search_iterations=screened + judge.evaluations, screening_verify_calls=screened,
                full_verify_calls=judge.evaluations, sweeps=sweeps, expansion_converged=converged,
                search_order="none" if order is None else ",".join(_NAMES[i] for i in order))
    # rounds: the candidate plans the full verify judged (no back-off margin: the limits are scaled)
    traj.info = PlanInfo("ruckig", time.perf_counter() - t0, judge.evaluations, details=info)
    return traj
