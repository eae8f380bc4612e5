"""The plan atlas: ``ocp-jerk`` plans over (position, stroke) of one device, blended for any move.

A rest-to-rest move of one device has two free numbers. The atlas parametrizes them per direction
of motion (the friction sign) in the motor angle θ (E2), where the speed bound is the same
everywhere (in X it is J θ̇_n, and J ∝ √X near zero: a grid uniform in X would be far too coarse
there): by the twist a = |Δθ| on a grid from ``min_twist`` to the whole holdable range A, uniform
in log a for short twists and spread out towards A (:func:`twist_coordinate`), and by the position
c ∈ [0, 1] of the move's lower end within the room the twist leaves:
θ_lower = θ_lo + c (θ_hi − θ_lo − a), with the nodes of c crowded towards the top of the range (the
holding-torque edge, where t_f changes fastest) and less towards the bottom. Every grid node is a
move inside the range, so the grid is a full rectangle (the few whose stroke is below
``MIN_STROKE``, the smallest twists at the bottom of the range, are refused nodes); the blend
weights are bilinear in the grid's own coordinates (:func:`twist_coordinate` and arcsin c^(3/4)).
A node stores the exact ``ocp-jerk`` plan of its move at the atlas's time budget as a normalized
time-scaling: the path parameter s as cubic pieces in τ = t / t_f on N equal intervals (the OCP's
own pieces), its t_f and the t_f* its budget refers to.

The blend of a move is the bilinear interpolation (in those coordinates) of the four nodes around it:
the coefficients of s(τ) linearly, t_f in log with its stroke weight in log a between the cell's two
twists (exact for t_f ∝ a^p). A convex combination of
rest-to-rest, monotone time-scalings with continuous s̈ and s̈ = 0 at both ends is again one: the
blend is smooth like the nodes. Its feasibility is *not* inherited (the constraints are nonlinear
in the move): :mod:`.check` judges it and dilates it.

Nodes are computed on demand (a query computes the missing corners of its cell) or all at once
(:meth:`Atlas.prepare`), each cold-started so that it is a function of its move alone: the atlas a
query grows and the one ``prepare`` makes hold the same numbers, and every answer is fixed by the
parameters. They are saved in the disk cache (:mod:`.cache`), which checks every file it reads
against :meth:`Atlas.stored_problem` and rebuilds what fails; a cache that cannot be written leaves
the atlas in memory (one warning).
"""
from __future__ import annotations

import functools
import logging
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import model
from ..checks import require_int, require_number
from ..errors import InvalidParameterError, TSAToppError
from ..params import Limits, TSAParams
from ..transition import MIN_CONTRACTION, Transition
from . import cache
from .check import rest_to_rest_problems

__all__ = ["AtlasSpec", "DEFAULT_SPEC", "Atlas", "Blend", "get_atlas", "holdable_range", "twist_coordinate",
           "twist_of_coordinate", "STROKE_BEND"]

UNKNOWN, OK, FAILED = 0, 1, -1
#: directions in the atlas's first axis: index 0 contracting (+1), index 1 releasing (−1)
_DIRECTIONS = (1.0, -1.0)
#: relative margin of the holding torque at the top of the atlas's range (see holdable_range)
_HOLD_MARGIN = 0.02
#: the arrays an atlas stores (cache file members)
_ARRAYS = ("status", "t_f", "t_f_star", "coeffs")
#: how far below its t_f* (the phase plane's, first order in the grid: ≤ 0.12 % measured) a node's
#: t_f may lie and still be read from disk
_T_STAR_SLACK = 0.01
#: the stroke coordinate's bend h (see :func:`twist_coordinate`): in log a − log(1 + h − a/A) the
#: cells near the whole range A are 1 + 1/h = 5 times narrower in log a than the short twists', where
#: the blended shapes (torque-bound accelerating and braking around a cruise) change fastest. Written
#: out in the exported C's locate (c/online.c.in) as the same literal
STROKE_BEND = 0.25
_LOG = logging.getLogger(__name__)
#: one line per step of a preparation (the CLI shows them, or its own progress bar)
_PROGRESS_LOG = logging.getLogger("tsa_topp.online")


@dataclass(frozen=True)
class AtlasSpec:
    """The atlas's resolution.

    Parameters
    ----------
    positions : int — nodes over the position c ∈ [0, 1] (≥ 2)
    strokes : int — nodes over the stroke coordinate (:func:`twist_coordinate`, ≥ 2)
    min_twist : float — the smallest motor-angle stroke |Δθ| the atlas covers [rad]; shorter moves
        are planned by the exact ``ocp-jerk`` (1e-3 rad is 0.8 µm at 0.3 L, 27 nm at 0.1 mm)
    intervals : int — N of the ``ocp-jerk`` plans it stores
    """

    positions: int = 13
    strokes: int = 21
    min_twist: float = 1e-3
    intervals: int = 100

    def __post_init__(self) -> None:
        require_int("AtlasSpec.positions", self.positions, 2)
        require_int("AtlasSpec.strokes", self.strokes, 2)
        require_number("AtlasSpec.min_twist", self.min_twist, 0.0, strict=True, unit="rad")
        require_int("AtlasSpec.intervals", self.intervals, 10)


DEFAULT_SPEC = AtlasSpec()


def holdable_range(params: TSAParams, limits: Limits, direction: float) -> tuple[float, float] | None:
    """[X_lo, X_hi] [m] where the payload can be held at rest with the friction sign ``direction``
    (the checks :class:`~tsa_topp.Transition` makes at its ends), or None where it cannot anywhere.

    The resting tension does not depend on X and the holding torque J T + ½ ∂C/∂θ T² + τ_c sgn
    grows with X (J and ∂C/∂θ do), so the set is an interval from MIN_CONTRACTION up; its top is
    found by bisection with the holding torque kept :data:`_HOLD_MARGIN` (relative) inside τ_n:
    ``ocp-jerk`` backs its bounds off by a margin, so it cannot reach a goal held at τ_n exactly.
    """
    lo, hi = MIN_CONTRACTION, params.max_contraction

    def holds(x: float) -> bool:
        return (model.tension(params, x, 0.0, 0.0, direction) >= limits.min_tension
                and abs(model.motor_torque(params, x, 0.0, 0.0, direction)) <= limits.max_torque * (1 - _HOLD_MARGIN))

    if not holds(lo):
        return None
    if holds(hi):
        return lo, hi
    a, b = lo, hi
    for _ in range(60):
        m = 0.5 * (a + b)
        a, b = (m, b) if holds(m) else (a, m)
    return (lo, a) if a > lo else None


def twist_coordinate(a: float, span: float) -> float:
    """The atlas's stroke coordinate of a twist a ∈ (0, span] [rad] in a range of ``span`` [rad]:
    log a − log(1 + h − a / span), h = :data:`STROKE_BEND`; log a (t_f ∝ a^p) for short twists,
    spread out towards the whole range (its slope in log a grows from 1 to 1 + 1/h)."""
    return math.log(a) - math.log(1.0 + STROKE_BEND - a / span)


def twist_of_coordinate(g: float, span: float) -> float:
    """The twist [rad] whose :func:`twist_coordinate` is g (its inverse)."""
    e = math.exp(g)
    return e * (1.0 + STROKE_BEND) / (1.0 + e / span)


@dataclass(frozen=True)
class Blend:
    """A move's normalized time-scaling from the atlas.

    Attributes
    ----------
    coeffs : ndarray, shape (4, N) — s on piece k as Σ_j coeffs[j, k] σ^(3−j), σ = τ − k/N
    duration : float — the blended t_f [s]
    cell : tuple — (direction index, i0, j0) of the cell's lower corner
    """

    coeffs: np.ndarray
    duration: float
    cell: tuple


class Atlas:
    """The atlas of one (device, limits, time budget, spec); see the module docstring.

    Parameters
    ----------
    params, limits : the device
    time_budget : float — the ``ocp-jerk`` time budget of every node
    spec : AtlasSpec
    """

    def __init__(self, params: TSAParams, limits: Limits, time_budget: float, spec: AtlasSpec = DEFAULT_SPEC):
        self.params, self.limits, self.time_budget, self.spec = params, limits, float(time_budget), spec
        self.description = cache.describe(params, limits, self.time_budget, spec)
        self.key = cache.cache_key(self.description)
        self.ranges = tuple(holdable_range(params, limits, d) for d in _DIRECTIONS)
        # positions crowd towards the top (c = 1, the holding-torque edge), where little torque is
        # left for accelerating and t_f grows quickly, and less so towards the bottom (J ∝ √X: the
        # first cell of θ spans X from 0.1 to ~1 mm): c = sin(π/2 · u)^(4/3), u uniform. Plain
        # sin(π/2 · u) (11 positions) left t_f up to 1.04 × the exact plan's in the bottom cell; sin²
        # widened the top cell and sent 1 % of moves to the exact planner
        self._c = np.sin(0.5 * np.pi * np.linspace(0.0, 1.0, spec.positions)) ** (4.0 / 3.0)
        #: per direction (θ_lo, θ_hi) [rad] and the grid of the stroke coordinate, or None
        self._theta = tuple(None if r is None else tuple(float(model.theta_of_x(params, x)) for x in r)
                            for r in self.ranges)
        self._grids = tuple(None if th is None or th[1] - th[0] <= spec.min_twist else
                            np.linspace(twist_coordinate(spec.min_twist, th[1] - th[0]),
                                        twist_coordinate(th[1] - th[0], th[1] - th[0]), spec.strokes)
                            for th in self._theta)
        #: per direction (first, step, last) of the grid as floats (the query's arithmetic, and the
        #: exported C's GRID_FIRST, GRID_STEP, GRID_LAST), or None
        self._grid_floats = tuple(None if g is None else (float(g[0]), float(g[1] - g[0]), float(g[-1]))
                                  for g in self._grids)
        #: per direction log a of the stroke nodes, from the grid as the exported C has it (first +
        #: j step), or None: the cells' ends of the duration's weight (:meth:`cell`)
        self._log_twists = tuple(None if g is None else
                                 [math.log(twist_of_coordinate(g[0] + j * g[1], th[1] - th[0]))
                                  for j in range(spec.strokes)]
                                 for g, th in zip(self._grid_floats, self._theta))
        self._two_length = 2.0 * params.length  # model.theta_of_x's 2L, for the query's float arithmetic
        self._unsaved = False  # a save failed (warned once): the atlas lives in memory only
        stored = cache.load(self.description, self.stored_problem)
        #: "disk" when read from the cache, "new" when started empty (what the cache tests observe)
        self.origin = "disk" if stored is not None else "new"
        shape = (2, spec.positions, spec.strokes)
        if stored is not None:
            self.status, self.t_f, self.t_f_star, self.coeffs = (stored[k] for k in _ARRAYS)
        else:
            self.status = np.zeros(shape, dtype=np.int8)
            self.t_f = np.full(shape, np.nan)
            self.t_f_star = np.full(shape, np.nan)
            self.coeffs = np.zeros(shape + (4, spec.intervals))
        self.computed = 0  # nodes computed by this instance (not read from disk)
        #: per cell (k, i0, j0) whose four corners are OK, their log t_f (00, 01, 10, 11): a node
        #: never leaves OK, so an entry stays valid; what the hot path of :meth:`blend` reads
        self._cells: dict[tuple, tuple] = {}
        self._flat = self.coeffs.reshape(shape + (4 * spec.intervals,), copy=False)  # a view: nodes as rows
        #: (1/N)^(3, 2, 1, 0): s at the end of the last piece from its coefficients
        self._end_powers = tuple(float(x) for x in (1.0 / spec.intervals) ** np.arange(3, -1, -1))

    # --- nodes ---------------------------------------------------------------------------------
    def node_move(self, k: int, i: int, j: int) -> tuple[float, float]:
        """(start, goal) [m] of node (direction index k, position i, stroke j)."""
        (lo, hi), (th_lo, th_hi) = self.ranges[k], self._theta[k]
        a = min(twist_of_coordinate(float(self._grids[k][j]), th_hi - th_lo), th_hi - th_lo)
        lower = th_lo + self._c[i] * (th_hi - th_lo - a)
        x0, x1 = (min(max(float(model.x_of_theta(self.params, th)), lo), hi) for th in (lower, lower + a))
        return (x0, x1) if _DIRECTIONS[k] > 0 else (x1, x0)

    def _compute(self, k: int, i: int, j: int) -> None:
        from ..ocp import plan_ocp_jerk  # the exact reference (import here: the OCP pulls in CasADi)

        start, goal = self.node_move(k, i, j)
        # a cold start (ocp-jerk's own phase-plane guess) for every node, never a warm start from a
        # neighbour: the node is then a function of its move alone, whatever else this process
        # computed or read, so a lazily grown atlas and a prepared one hold the same numbers (a
        # warm start converged elsewhere, up to 1.7 % in t_f, and was not faster)
        try:
            traj = plan_ocp_jerk(Transition(start, goal, self.params, self.limits), self.spec.intervals,
                                 time_budget=self.time_budget)
        except TSAToppError:  # a stroke below MIN_STROKE, or a move ocp-jerk refuses: a refused node
            self.status[k, i, j] = FAILED
            return
        tf, delta, t_star = traj.duration, goal - start, traj.info.details["t_f_star_s"]
        c = traj.coeffs / delta
        c[-1] = (traj.coeffs[-1] - start) / delta
        c *= tf ** np.arange(3, -1, -1)[:, None]  # local time σ = (t − t_k) / t_f
        # the check every read makes, made on the way in: a node it would reject is refused now,
        # never stored to make the whole file fail on every read
        problem = self._nodes_problem(np.array([tf]), np.array([t_star]), c[None], np.array([[start, goal]]))
        if problem:
            _LOG.warning("tsa-topp: atlas node %s refused: %s", (k, i, j), problem)
            self.status[k, i, j] = FAILED
            return
        self.coeffs[k, i, j], self.t_f[k, i, j], self.t_f_star[k, i, j] = c, tf, t_star
        self.status[k, i, j] = OK
        self.computed += 1

    def _ensure(self, nodes, progress: Callable[[int, int], None] | None = None) -> bool:
        """Compute the missing ``nodes`` ((k, i, j) tuples); save if any was new; True when all are OK.
        ``progress(done, total)`` after each node of ``nodes`` (those already known count as done)."""
        missing = [n for n in nodes if self.status[n] == UNKNOWN]
        total, done = len(nodes), len(nodes) - len(missing)
        if progress is not None:
            progress(done, total)
        for n in missing:
            self._compute(*n)
            done += 1
            _PROGRESS_LOG.info("atlas %s: node %s %s (%d/%d)", self.key[:12], n,
                               "planned" if self.status[n] == OK else "refused", done, total)
            if progress is not None:
                progress(done, total)
        if missing:
            self.save()
        return all(self.status[n] == OK for n in nodes)

    def prepare(self, progress: Callable[[int, int], None] | None = None) -> "Atlas":
        """Compute every missing node (the one-time preparation: minutes) and save; returns self.

        Parameters
        ----------
        progress : callable, optional — ``progress(done, total)`` once at the start and after each
            node computed (nodes read from the cache count as done); each node is also one line on
            the ``tsa_topp.online`` logger (INFO)
        """
        nodes = [(k, i, j) for k in range(2) if self._grids[k] is not None
                 for i in range(self.spec.positions) for j in range(self.spec.strokes)]
        self._ensure(nodes, progress)
        return self

    def save(self) -> None:
        """Write the atlas to the cache, keeping nodes another process computed meanwhile (every
        node is a function of its move alone: whose copy is kept does not matter). Where the cache
        cannot be written the atlas goes on from memory, with one warning."""
        other = cache.load(self.description, self.stored_problem)
        if other is not None:
            take = (self.status == UNKNOWN) & (other["status"] != UNKNOWN)
            for name in _ARRAYS:
                getattr(self, name)[take] = other[name][take]
        try:
            cache.save(self.description, {name: getattr(self, name) for name in _ARRAYS})
        except InvalidParameterError as exc:  # the one error cache.save raises: an unwritable cache
            if not self._unsaved:
                _LOG.warning("tsa-topp: %s; planning from the atlas in memory", exc)
            self._unsaved = True

    def stored_problem(self, arrays: dict) -> str:
        """What is wrong with atlas arrays read from disk ("" when nothing is): the shapes, the
        status codes, and every computed node finite, rest to rest, monotone and continuous
        (:func:`~.check.rest_to_rest_problems`), its t_f* above the motor-speed bound of its move and
        its t_f within [t_f* (1 − 1 %), (1 + b) t_f*] (the 1 %: the phase plane's first-order error).

        Parameters
        ----------
        arrays : dict[str, ndarray] — ``status``, ``t_f``, ``t_f_star``, ``coeffs`` as
            :func:`~.cache.load` read them
        """
        shape = (2, self.spec.positions, self.spec.strokes)
        shapes = {"status": shape, "t_f": shape, "t_f_star": shape, "coeffs": shape + (4, self.spec.intervals)}
        if set(arrays) != set(shapes):
            return f"arrays {', '.join(sorted(arrays))}, not {', '.join(sorted(shapes))}"
        for name, want in shapes.items():
            if arrays[name].shape != want:
                return f"{name} has shape {arrays[name].shape}, not {want}"
        status = arrays["status"]
        if status.dtype != np.int8 or not np.all(np.isin(status, (UNKNOWN, OK, FAILED))):
            return "status codes other than int8 -1, 0, 1"
        if any(g is None and np.any(status[k] != UNKNOWN) for k, g in enumerate(self._grids)):
            return "nodes in a direction the device cannot hold"
        ok = status == OK
        if not ok.any():
            return ""
        moves = np.array([self.node_move(*n) for n in zip(*np.nonzero(ok))])  # (start, goal) per node
        return self._nodes_problem(arrays["t_f"][ok], arrays["t_f_star"][ok], arrays["coeffs"][ok], moves)

    def _nodes_problem(self, t_f: np.ndarray, t_star: np.ndarray, coeffs: np.ndarray, moves: np.ndarray) -> str:
        """What is wrong with computed nodes ("" when nothing is): t_f, t_star shape (n,) [s], coeffs
        (n, 4, N), moves (n, 2) (start, goal) [m]; the node checks of :meth:`stored_problem`."""
        if not (np.all(np.isfinite(t_f)) and np.all(np.isfinite(t_star)) and np.all(np.isfinite(coeffs))):
            return "a computed node is not finite"
        twist = np.abs(model.theta_of_x(self.params, moves[:, 1]) - model.theta_of_x(self.params, moves[:, 0]))
        if not np.all(t_star >= twist / self.limits.max_speed * (1.0 - 1e-9)):  # 1e-9: rounding
            return "a node's t_f* is below the motor-speed bound of its move"
        # the budget is a bound of ocp-jerk's NLP, kept to IPOPT's bound tolerance (1e-6: the contract's)
        lower, upper = (1.0 - _T_STAR_SLACK) * t_star, (1.0 + self.time_budget) * t_star * (1.0 + 1e-6)
        if not np.all((t_f >= lower) & (t_f <= upper)):
            return "a node's t_f is outside [t_f*, (1 + b) t_f*]"
        problems = rest_to_rest_problems(coeffs, moves[:, 1] - moves[:, 0], t_f)
        return f"a node is not a monotone rest-to-rest move: {'; '.join(problems)}" if problems else ""

    @property
    def theta_ranges(self) -> tuple:
        """Per direction (θ_lo, θ_hi) [rad] of the range, or None where it holds nowhere."""
        return self._theta

    @property
    def twist_grids(self) -> tuple:
        """Per direction the grid of the stroke coordinate (:func:`twist_coordinate`; ndarray, shape
        (strokes,), uniform from ``min_twist`` to the whole range), or None."""
        return self._grids

    @property
    def complete(self) -> bool:
        """Every node of every holdable direction computed."""
        return all(g is None or bool(np.all(self.status[k] != UNKNOWN)) for k, g in enumerate(self._grids))

    # --- queries -------------------------------------------------------------------------------
    def locate(self, transition: Transition) -> tuple | None:
        """(k, i0, wi, j0, wj): the cell of a move and its bilinear weights, or None where the
        atlas does not cover it (a twist below ``min_twist``, an end above the atlas's range)."""
        where = self.cell(transition)
        return None if where is None else where[:5]

    def cell(self, transition: Transition) -> tuple | None:
        """(k, i0, wi, j0, wj, wt): :meth:`locate`'s tuple and the stroke weight of the duration wt,
        or None where the atlas does not cover the move. The blend's t_f is interpolated in log a
        between the cell's two twists (exact for t_f ∝ a^p; wt, in [0, 1] inside the cell), its
        shape in the stroke coordinate (wj)."""
        start, goal = transition.start, transition.goal
        k = 0 if goal > start else 1  # transition.direction > 0
        grid = self._grid_floats[k]
        if grid is None or max(start, goal) > self.ranges[k][1]:
            return None
        first, step, last = grid
        th_lo, th_hi = self._theta[k]
        L, two_L, r = self.params.length, self._two_length, self.params.radius
        # model.theta_of_x on Python floats (tests/tsa_topp/test_online.py holds the bits)
        t0 = model.helix_on_floats(L, two_L, start)[0] / r
        t1 = model.helix_on_floats(L, two_L, goal)[0] / r
        lower, a = (t0, t1 - t0) if t0 <= t1 else (t1, t0 - t1)
        if a < self.spec.min_twist:
            return None
        span = th_hi - th_lo
        room = span - a
        c = min(max((lower - th_lo) / room, 0.0), 1.0) if room > 0.0 else 0.0
        u = (min(twist_coordinate(a, span), last) - first) / step
        positions, strokes = self.spec.positions, self.spec.strokes
        v = math.asin(math.sqrt(c) * math.sqrt(math.sqrt(c))) / (0.5 * math.pi) * (positions - 1)  # c^(3/4)
        j0, i0 = min(int(u), strokes - 2), min(int(v), positions - 2)
        l0, l1 = self._log_twists[k][j0:j0 + 2]
        return k, i0, v - i0, j0, u - j0, (math.log(a) - l0) / (l1 - l0)

    def blend(self, transition: Transition) -> Blend | None:
        """The move's blended normalized time-scaling, or None where the atlas cannot give one (not
        covered, or a corner whose ``ocp-jerk`` plan was refused)."""
        where = self.cell(transition)
        if where is None:
            return None
        k, i0, wi, j0, wj, wt = where
        logs = self._cells.get((k, i0, j0))
        if logs is None:
            corners = ((k, i0, j0), (k, i0 + 1, j0), (k, i0, j0 + 1), (k, i0 + 1, j0 + 1))
            if not (bool(np.all(self.status[k, i0:i0 + 2, j0:j0 + 2] == OK)) or self._ensure(corners)):
                return None
            # np.log of the 2 x 2 block, as it was taken on every query (np.log of the whole array
            # need not round alike: another loop)
            logs = tuple(float(x) for x in np.log(self.t_f[k, i0:i0 + 2, j0:j0 + 2]).ravel())
            self._cells[k, i0, j0] = logs
        # the arithmetic of np.tensordot(w, coeffs block) and np.sum(w * log t_f) without their
        # overhead on tiny arrays: the same dot call on the same (1, 4) x (4, 4N) operands, and
        # np.sum's order for four terms, ((a + b) + c) + d; bit for bit (tests/tsa_topp/test_online.py
        # holds the plain-numpy definition)
        w = np.array([[(1 - wi) * (1 - wj), (1 - wi) * wj, wi * (1 - wj), wi * wj]])  # [i, j] raveled
        N = self.spec.intervals
        coeffs = np.dot(w, self._flat[k, i0:i0 + 2, j0:j0 + 2].reshape(4, 4 * N)).reshape(4, N)
        log_tf = ((((1 - wi) * (1 - wt)) * logs[0] + ((1 - wi) * wt) * logs[1])
                  + (wi * (1 - wt)) * logs[2]) + (wi * wt) * logs[3]
        # s(1) = 1 exactly (each node meets it to the solver's tolerance): scale s, which keeps
        # ṡ = s̈ = 0 at both ends and the shape
        e, last = self._end_powers, coeffs[:, -1].tolist()
        end = ((last[0] * e[0] + last[1] * e[1]) + last[2] * e[2]) + last[3] * e[3]
        coeffs /= end  # in place: the dot's own new array
        return Blend(coeffs, math.exp(log_tf), (k, i0, j0))


#: the arguments and the answer of the last :func:`get_atlas` call
_LAST: list = [None]


@functools.lru_cache(maxsize=16)
def _atlas(params: TSAParams, limits: Limits, time_budget: float, spec: AtlasSpec, where: str) -> Atlas:
    return Atlas(params, limits, time_budget, spec)


def get_atlas(params: TSAParams, limits: Limits, time_budget: float, spec: AtlasSpec = DEFAULT_SPEC) -> Atlas:
    """The process's :class:`Atlas` of a configuration (read from the disk cache on first use;
    another cache directory, another atlas)."""
    where = str(cache.cache_dir())  # one environment read where $TSA_TOPP_CACHE is set
    last = _LAST[0]
    # the configuration of the last call (every query of a loop, each move with its own but equal
    # params and limits): compared field by field, cheaper than hashing every field for the cache
    if (last is not None and last[4] == where and last[2] == time_budget and (last[3] is spec or last[3] == spec)
            and (last[0] is params or last[0] == params) and (last[1] is limits or last[1] == limits)):
        return last[5]
    if not isinstance(spec, AtlasSpec):
        raise InvalidParameterError(f"atlas spec must be an AtlasSpec, got {type(spec).__name__}")
    at = _atlas(params, limits, float(time_budget), spec, where)
    _LAST[0] = (params, limits, time_budget, spec, where, at)
    return at
