r"""The TSA constraints in time-scaling form (docs/model.md E11–E15).

Canonical form, written once
----------------------------
Along the straight path X(s) = X_i + s Δ, s ∈ [0, 1] (E11), every constraint object turns a grid
of path parameters into arrays:

* a **velocity constraint** gives a ceiling ``sd_max(grid)``: ṡ ≤ ṡ_max(s);
* an **acceleration constraint** gives, at any (s, ṡ), the exact admissible interval
  ``accel_bounds(grid, sd) -> (lo, hi)``: lo ≤ s̈ ≤ hi (an empty interval has lo > hi).

For the acceleration constraints the model quantity g(X, Ẋ, Ẍ) (torque E7 via E2–E8, tension E8)
is, at fixed X, a **quadratic polynomial in (Ẋ, Ẍ)**:

    g = c_aa Ẍ² + c_av Ẍ Ẋ + c_vv Ẋ² + c_a Ẍ + c_v Ẋ + c_0          (Q)

(the Ẍ² and Ẍ Ẋ terms come from ½ ∂C/∂θ T², the Ẋ terms from viscous friction, Ẋ² from the
θ̈ = Ẍ/J − J′Ẋ²/J² kinematics). The six coefficients are read off the model functions themselves
by evaluating them at six (Ẋ, Ẍ) points per node (:meth:`PathGrid.quadratic`), so the model stays
the one source of truth. The bound g ∈ [g_lo, g_hi] is then solved for Ẍ on the branch where g
increases with Ẍ (T > 0, the only branch where the model holds) — exactly, no term dropped:

    α Ẍ² + β Ẍ + γ = v,   α = c_aa, β = c_av Ẋ + c_a, γ = c_vv Ẋ² + c_v Ẋ + c_0
    Ẍ(v) = 2 (v − γ) / (β + sqrt(β² + 4 α (v − γ)))     (no real root: no Ẍ reaches v)

and s̈ = Ẍ / Δ (the interval flips for Δ < 0). Algorithms (phase plane, verifier, baselines) only
see these arrays, never which constraint produced them.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from . import compiled, model
from .params import Limits
from .transition import Transition

if TYPE_CHECKING:
    from .model import MotorState
    from .trajectory import TrajectorySamples

__all__ = [
    "theta_uniform_grid",
    "split_ends",
    "PathGrid",
    "VelocityConstraint",
    "AccelerationConstraint",
    "MotorSpeedConstraint",
    "TorqueConstraint",
    "TensionConstraint",
    "TimeScaling",
    "SddEnd",
]

# Reference magnitudes for reading off the polynomial coefficients: the values are exact for any
# choice, these only keep the differences well conditioned.
_V_REF = 0.1  # m/s
_A_REF = 1.0  # m/s²


def theta_uniform_grid(transition: Transition, intervals: int, end_splits: int) -> np.ndarray:
    """Path parameters s_k uniform in the motor angle θ (E2), the first and last interval halved
    ``end_splits`` times more; shape (intervals + 1 + 2 end_splits,), s_0 = 0, s_end = 1.

    X ∝ θ² near zero twist (J ∝ √X), so a grid uniform in s is coarse exactly where the speed
    ceiling J θ̇_n is small: from 0.1 mm, the phase plane's t_f at K = 2000 is 1 % above its limit
    on a grid uniform in s and 0.15 % on this one. Leaving and reaching rest ṡ grows like √t, and
    a constraint with a term linear in ṡ (viscous friction) can exceed its values at both ends of
    a coarse end interval: the splits make that excess negligible at no cost elsewhere.
    """
    p = transition.params
    theta = np.linspace(model.theta_of_x(p, transition.start), model.theta_of_x(p, transition.goal), intervals + 1)
    s = (model.x_of_theta(p, split_ends(theta, end_splits)) - transition.start) / transition.delta
    s[0], s[-1] = 0.0, 1.0
    return s


def split_ends(nodes: np.ndarray, end_splits: int) -> np.ndarray:
    """``nodes`` (shape (K,), monotone) with the first and the last interval split geometrically,
    halved ``end_splits`` times towards the end; shape (K + 2 end_splits,). Every device's grid
    (:func:`theta_uniform_grid`, the pair's :func:`~tsa_topp.pair.phase_plane.rotation_grid`)."""
    frac = 0.5 ** np.arange(end_splits, 0, -1)
    head = nodes[0] + (nodes[1] - nodes[0]) * frac
    tail = nodes[-1] - (nodes[-1] - nodes[-2]) * frac[::-1]
    return np.concatenate([nodes[:1], head, nodes[1:-1], tail, nodes[-1:]])


@dataclass(frozen=True)
class PathGrid:
    """Path parameters s with the contraction X(s) of a transition.

    Parameters
    ----------
    transition : Transition
    s : ndarray, shape (K,) — path parameters in [0, 1]
    """

    transition: Transition
    s: np.ndarray

    @property
    def X(self) -> np.ndarray:
        """Contraction at the grid points [m], shape (K,)."""
        return self.transition.start + self.s * self.transition.delta

    #: The six (Ẋ [m/s], Ẍ [m/s²]) points :meth:`quadratic` evaluates g at.
    PROBES = (np.array([0.0, 0.0, 0.0, _V_REF, -_V_REF, _V_REF]), np.array([0.0, _A_REF, -_A_REF, 0.0, 0.0, _A_REF]))

    def quadratic(self, fun, at_probes: np.ndarray | None = None) -> np.ndarray:
        """Coefficients of (Q) for ``fun(params, X, Xd, Xdd, direction)``, shape (6,) + s.shape.

        Rows: c_aa, c_av, c_vv, c_a, c_v, c_0 (SI units of g divided by those of Ẍ², ẊẌ, …).
        ``fun`` is called once, on the six (Ẋ, Ẍ) points broadcast against X, so the terms that
        depend on X alone (J, θ, ∂C/∂θ) are computed once per node, not six times;
        ``at_probes`` (shape (6,) + s.shape) are its values there if already computed.
        """
        tr = self.transition
        X, v, a = self.X, _V_REF, _A_REF
        if at_probes is None:
            probe = (6,) + (1,) * X.ndim
            vv, aa = (np.reshape(c, probe) for c in self.PROBES)
            at_probes = fun(tr.params, X[np.newaxis], vv, aa, tr.direction)
        g = np.broadcast_to(np.asarray(at_probes, dtype=float), (6,) + X.shape)
        kernels = compiled.running()
        if kernels is not None and X.ndim == 1:  # the lines below compiled, bit for bit
            out = np.empty((6,) + X.shape)
            kernels.quadratic_coefficients(g, a, v, 2 * a, 2 * a * a, 2 * v, 2 * v * v, a * v, out)
            return out
        g00, g0p, g0m, gp0, gm0, gpp = g
        c0 = g00
        ca = (g0p - g0m) / (2 * a)
        caa = (g0p + g0m - 2 * g00) / (2 * a * a)
        cv = (gp0 - gm0) / (2 * v)
        cvv = (gp0 + gm0 - 2 * g00) / (2 * v * v)
        cav = (gpp - g00 - ca * a - caa * a * a - cv * v - cvv * v * v) / (a * v)
        return np.array([caa, cav, cvv, ca, cv, c0])


def _xdd_end(coeffs, g_end, Xd, slope: bool):
    """The Ẍ where g = ``g_end`` on the branch where g increases with Ẍ, and ∂Ẍ/∂Ẋ along it.

    α Ẍ² + β Ẍ + γ = g_end with α = c_aa, β = c_av Ẋ + c_a, γ = c_vv Ẋ² + c_v Ẋ + c_0 is solved
    as Ẍ = 2 (g_end − γ) / (β + sqrt(D)), D = β² + 4 α (g_end − γ): the form without cancellation
    for α → 0 (the tension constraint has α = 0 up to rounding). sqrt(D) is ∂g/∂Ẍ = 2 α Ẍ + β at
    that root, so the slope is −(∂g/∂Ẋ) / sqrt(D) (implicit differentiation of g(Ẋ, Ẍ(Ẋ)) = g_end).

    Parameters
    ----------
    coeffs : ndarray, shape (6, ...) — (Q) coefficients; several constraints may be stacked
    g_end : float or ndarray — the bound, broadcast against ``coeffs[0]``
    Xd : float or ndarray — Ẋ [m/s]
    slope : bool — also return ∂Ẍ/∂Ẋ [1/s]

    Returns
    -------
    end : ndarray — Ẍ [m/s²]; −inf where no real root exists (g > g_end for every Ẍ)
    d_end : ndarray — only with ``slope``; not finite where ``end`` is not
    """
    return _xdd_end_of(_solve_terms(coeffs), g_end, Xd, slope)


def _solve_terms(coeffs):
    """The (Q) coefficients as :func:`_xdd_end_of` uses them: (c_av, c_a, c_vv, c_v, c_0, 4 c_aa,
    2 c_vv). The doubled and quadrupled ones are the products ``4.0 * caa * rhs`` and
    ``2.0 * cvv * Xd`` evaluate first, so a caller that solves on the same nodes many times (the
    reachability sweeps) prepares them once and gets the same values bit for bit."""
    caa, cav, cvv, ca, cv, c0 = coeffs
    return cav, ca, cvv, cv, c0, 4.0 * caa, 2.0 * cvv


def _xdd_end_of(terms, g_end, Xd, slope: bool):
    """:func:`_xdd_end` on :func:`_solve_terms` of the coefficients."""
    cav, ca, cvv, cv, c0, caa4, cvv2 = terms
    beta = cav * Xd + ca
    rhs = g_end - ((cvv * Xd + cv) * Xd + c0)
    with np.errstate(invalid="ignore", divide="ignore"):
        dg_dxdd = np.sqrt(beta * beta + caa4 * rhs)  # NaN where D < 0
        root = 2.0 * rhs / (beta + dg_dxdd)
        end = np.fmax(root, -np.inf)  # NaN (no root) -> -inf
        if not slope:
            return end
        return end, -(cav * root + cvv2 * Xd + cv) / dg_dxdd


class VelocityConstraint(Protocol):
    name: str

    def sd_max(self, grid: PathGrid) -> np.ndarray: ...

    def ratio(self, samples: TrajectorySamples | MotorState) -> np.ndarray: ...


class AccelerationConstraint(Protocol):
    name: str

    def accel_bounds(self, grid: PathGrid, sd: np.ndarray, coeffs: np.ndarray | None = None): ...

    def ratio(self, samples: TrajectorySamples | MotorState) -> np.ndarray: ...


@dataclass(frozen=True)
class MotorSpeedConstraint:
    """E13: |Δ| ṡ ≤ J(X) θ̇_n, i.e. |θ̇| ≤ θ̇_n without dividing by J."""

    limits: Limits
    name: str = "speed"

    def sd_max(self, grid: PathGrid) -> np.ndarray:
        J = model.jacobian(grid.transition.params, grid.X)
        return J * self.limits.max_speed / abs(grid.transition.delta)

    def ratio(self, samples: TrajectorySamples | MotorState) -> np.ndarray:
        """|θ̇| / θ̇_n at the samples (≤ 1 when kept), the shape of ``samples.theta_dot``."""
        return np.abs(samples.theta_dot) / self.limits.max_speed


class _BoundedQuadratic:
    """Shared solve of g_lo ≤ g(X, Ẋ, Ẍ) ≤ g_hi for a model quantity quadratic as in (Q)."""

    name: str

    def quantity(self, p, X, Xd, Xdd, direction):  # pragma: no cover - abstract
        raise NotImplementedError

    def bounds(self) -> tuple[float, float]:  # pragma: no cover - abstract
        raise NotImplementedError

    def coefficients(self, grid: PathGrid) -> np.ndarray:
        return grid.quadratic(self.quantity)

    def xdd_end(self, coeffs, Xd, upper: bool, slope: bool = False):
        """One end of the admissible Ẍ interval of this constraint at Ẋ = ``Xd``.

        Parameters
        ----------
        coeffs : ndarray, shape (6, ...) — coefficients of (Q) at the nodes
        Xd : float or ndarray — payload speed Ẋ [m/s], broadcast against ``coeffs[0]``
        upper : bool — the largest Ẍ with g ≤ g_hi (True) or the smallest with g ≥ g_lo (False)
        slope : bool — also return the end's slope ∂Ẍ/∂Ẋ

        Returns
        -------
        end : ndarray or None — Ẍ [m/s²]; −inf where g > g_hi for every Ẍ (upper: nothing is
            admissible) or g > g_lo for every Ẍ (lower: no bound); None when that g bound is infinite
        d_end : ndarray or None — ∂end/∂Ẋ [1/s], not finite where ``end`` is not (only with ``slope``)
        """
        g_end = self.bounds()[1 if upper else 0]
        if not np.isfinite(g_end):
            return (None, None) if slope else None
        return _xdd_end(coeffs, g_end, Xd, slope)

    def accel_bounds(self, grid: PathGrid, sd, coeffs=None):
        """Exact admissible (lo, hi) of s̈ at (grid.s, sd); arrays broadcast with ``grid.s``."""
        coeffs = self.coefficients(grid) if coeffs is None else coeffs
        delta = grid.transition.delta
        Xd = delta * np.asarray(sd, dtype=float)
        shape = np.broadcast(coeffs[0], coeffs[1] * Xd).shape
        a_hi = self.xdd_end(coeffs, Xd, upper=True)
        a_lo = self.xdd_end(coeffs, Xd, upper=False)
        a_hi = np.full(shape, np.inf) if a_hi is None else a_hi
        a_lo = np.full(shape, -np.inf) if a_lo is None else a_lo
        if delta > 0:
            return a_lo / delta, a_hi / delta
        return a_hi / delta, a_lo / delta


@dataclass(frozen=True)
class TorqueConstraint(_BoundedQuadratic):
    """E14: −τ_n ≤ τ(X, Ẋ, Ẍ) ≤ τ_n with the full model (quadratic compliance term included)."""

    limits: Limits
    name: str = "torque"

    def quantity(self, p, X, Xd, Xdd, direction):
        return model.motor_torque(p, X, Xd, Xdd, direction)

    def coefficients(self, grid: PathGrid) -> np.ndarray:
        kernels = compiled.running()
        X = grid.X
        if kernels is None or X.ndim != 1:
            return grid.quadratic(self.quantity)
        # the model at the probes compiled, as verify's samples (bit for bit: test_constraints.py)
        tr = grid.transition
        g = np.empty((6, X.size))
        kernels.torque_quadratic(np.ascontiguousarray(X, dtype=float), *grid.PROBES,
                                 compiled.model_constants(tr.params, tr.direction), g)
        return grid.quadratic(self.quantity, g)

    def bounds(self):
        return -self.limits.max_torque, self.limits.max_torque

    def describe(self) -> str:
        return f"|torque| <= max_torque = {self.limits.max_torque * 1e3:.4g} mN·m"

    def ratio(self, samples: TrajectorySamples | MotorState) -> np.ndarray:
        """|τ| / τ_n at the samples (≤ 1 when kept), the shape of ``samples.torque``."""
        return np.abs(samples.torque) / self.limits.max_torque


@dataclass(frozen=True)
class TensionConstraint(_BoundedQuadratic):
    """E15: T = m Ẍ + b_X Ẋ + m g + F_c sgn ≥ T_min (the string never goes slack)."""

    limits: Limits
    name: str = "tension"

    def quantity(self, p, X, Xd, Xdd, direction):
        # without a load spring T does not depend on X (F_L = m g) and keeps the probes' shape,
        # which PathGrid.quadratic broadcasts to the nodes (a product with X only to get their
        # shape is the costliest operation numpy has here: a row broadcast against a column)
        return model.tension(p, X, Xd, Xdd, direction)

    def bounds(self):
        return self.limits.min_tension, np.inf

    def describe(self) -> str:
        return f"tension >= min_tension = {self.limits.min_tension:.4g} N"

    def ratio(self, samples: TrajectorySamples | MotorState) -> np.ndarray:
        """T / T_min at the samples (≥ 1 when kept), the shape of ``samples.tension``."""
        return samples.tension / self.limits.min_tension


class TimeScaling:
    """All constraints of a transition on one grid: the speed ceiling and the s̈ interval.

    Parameters
    ----------
    transition : Transition
    s : ndarray, shape (K,) — grid of path parameters
    limits : Limits, optional — overrides ``transition.limits`` (planners pass tightened limits)
    """

    def __init__(self, transition: Transition, s: np.ndarray, limits: Limits | None = None):
        lim = transition.limits if limits is None else limits
        self.transition = transition
        self.limits = lim
        self.grid = PathGrid(transition, np.asarray(s, dtype=float))
        self.velocity_constraints = (MotorSpeedConstraint(lim),)
        self.acceleration_constraints = (TorqueConstraint(lim), TensionConstraint(lim))
        self._coeffs = [c.coefficients(self.grid) for c in self.acceleration_constraints]
        # per end of the Ẍ interval (upper: True), the constraints that bound it (the torque bounds
        # both), stacked so that one array expression solves them all: coefficients (6, n, K) and
        # their g bounds (n,)
        self._xdd_ends = {}
        for xdd_upper in (True, False):
            cons = [(c.bounds()[xdd_upper], k) for c, k in zip(self.acceleration_constraints, self._coeffs)
                    if np.isfinite(c.bounds()[xdd_upper])]
            self._xdd_ends[xdd_upper] = (np.stack([k for _, k in cons], axis=1), np.array([g for g, _ in cons]))
        self._sdd_ends: dict[tuple[bool, bool], SddEnd] = {}  # made once per end and direction

    @property
    def s(self) -> np.ndarray:
        """The grid of path parameters, shape (K,)."""
        return self.grid.s

    def where(self, k: int) -> str:
        """Grid point ``k`` in the user's words (for error messages)."""
        return f"X = {self.grid.X[k] * 1e3:.4g} mm (s = {self.grid.s[k]:.4f})"

    def sd_max(self) -> np.ndarray:
        """Speed ceiling ṡ_max at the grid points, shape (K,)."""
        return np.min([c.sd_max(self.grid) for c in self.velocity_constraints], axis=0)

    def accel_bounds(self, sd, index=slice(None)):
        """Exact admissible interval of s̈ at (s[index], sd).

        Parameters
        ----------
        sd : float or ndarray — path speed ṡ, broadcast against ``s[index]``
        index : slice, int or int array — which grid points

        Returns
        -------
        lo, hi : ndarray — s̈ bounds; lo > hi where no s̈ is admissible.
        """
        return self.sdd_limit(sd, False, index), self.sdd_limit(sd, True, index)

    def binding(self, k: int, sd: float, upper: bool = True) -> str:
        """Which acceleration constraint sets the upper (or lower) s̈ bound at grid point ``k``
        and path speed ``sd``, described with its limit (for error messages)."""
        sub = PathGrid(self.transition, self.grid.s[k:k + 1])
        ends = [con.accel_bounds(sub, sd, coeffs[:, k:k + 1])
                for con, coeffs in zip(self.acceleration_constraints, self._coeffs)]
        pick = np.argmin if upper else np.argmax
        j = int(pick([float(e[1 if upper else 0][0]) for e in ends]))
        return self.acceleration_constraints[j].describe()

    def sdd_limit(self, sd, upper: bool, index=slice(None), slope: bool = False):
        """One end of :meth:`accel_bounds` (and its slope along ṡ).

        Parameters
        ----------
        sd : float or ndarray — path speed ṡ [1/s], broadcast against ``s[index]``
        upper : bool — s̈_max (True) or s̈_min (False)
        index : slice, int or int array — which grid points
        slope : bool — also return ∂end/∂ṡ [1/s] of the constraint that sets the end

        Returns
        -------
        end : ndarray — ``accel_bounds(sd, index)[1 if upper else 0]`` [1/s²]
        d_end : ndarray — only with ``slope``; not finite where ``end`` is not
        """
        return self.sdd_end(upper, index)(sd, slope)

    def sdd_end(self, upper: bool, index=slice(None), reverse: bool = False) -> "SddEnd":
        """:meth:`sdd_limit` at fixed grid points as a function of ṡ alone, for the folds of
        :mod:`~tsa_topp.reachability`, which evaluate it once per sweep.

        Parameters
        ----------
        upper : bool — s̈_max (True) or s̈_min (False)
        index : slice, int or int array — which grid points
        reverse : bool — order the points from the last to the first (the backward pass walks
            from the goal), with contiguous copies of the coefficients so that no sweep reads
            reversed views

        Returns
        -------
        SddEnd — ``f(sd, slope=True) -> (end, d_end)``, as :meth:`sdd_limit`
        """
        whole = isinstance(index, slice) and index == slice(None)
        if whole and (upper, reverse) in self._sdd_ends:  # the roof and both passes share these
            return self._sdd_ends[upper, reverse]
        xdd_upper = upper == (self.transition.delta > 0)  # Ẍ = Δ s̈ (E11): Δ < 0 flips the ends
        coeffs, g_end = self._xdd_ends[xdd_upper]
        end = SddEnd(coeffs[..., index], g_end, self.transition.delta, xdd_upper, reverse)
        if whole:
            self._sdd_ends[upper, reverse] = end
        return end


class SddEnd:
    """s̈_max or s̈_min of fixed grid points as a function of ṡ (made by :meth:`TimeScaling.sdd_end`).

    Calling it with ṡ (shape (n,), or a float) returns the end [1/s²] and, with ``slope``, its
    derivative ∂end/∂ṡ [1/s] (= ∂Ẍ/∂Ẋ: Ẍ = Δ s̈ and Ẋ = Δ ṡ scale alike) of the constraint that
    sets it; the slope is not finite where the end is not.
    """

    def __init__(self, coeffs: np.ndarray, g_end: np.ndarray, delta: float, xdd_upper: bool, reverse: bool = False):
        # the grid points' coefficients in grid order; ``reverse`` walks them from the last
        self._source, self._reverse = coeffs, reverse
        self._g_end, self._delta, self._upper = g_end, delta, xdd_upper
        self._numpy = None  # the numpy path's coefficients and terms (on its first call)
        self._contiguous = None  # the compiled kernel's (on its first call)

    def _numpy_terms(self):
        """The coefficients in pass order (a contiguous copy when reversed, so that no sweep reads
        reversed views) and, for ṡ of the grid's own shape (every sweep of the folds), each
        constraint's terms apart, so that every operation is between arrays of the grid's shape
        (numpy broadcasts a row against a stack of them several times slower than it multiplies two
        arrays)."""
        if self._numpy is None:
            coeffs = np.ascontiguousarray(self._source[..., ::-1]) if self._reverse else self._source
            self._numpy = coeffs, [(_solve_terms(coeffs[:, j]), float(g)) for j, g in enumerate(self._g_end)]
        return self._numpy

    def __call__(self, sd, slope: bool = True):
        grid = self._source.shape[2:]
        kernels = compiled.running()
        if kernels is not None and len(grid) == 1 and np.ndim(sd) <= 1 and np.size(sd) in (1, grid[0]):
            # the same arithmetic compiled, node by node, reading the coefficients in pass order
            # (bit for bit: tests/tsa_topp/test_constraints.py)
            if self._contiguous is None:
                self._contiguous = (np.ascontiguousarray(self._source, dtype=float),
                                    np.ascontiguousarray(self._g_end, dtype=float))
            sd = np.asarray(sd, dtype=float)
            if sd.shape != grid:
                sd = np.full(grid, sd.item())
            end, d_end = np.empty(grid), np.empty(grid)
            kernels.sdd_end(*self._contiguous, sd, float(self._delta), self._upper, slope, self._reverse, end, d_end)
            return (end, d_end) if slope else end
        coeffs, each = self._numpy_terms()
        Xd = self._delta * np.asarray(sd, dtype=float)
        if Xd.ndim <= len(grid):
            ends = [_xdd_end_of(terms, g_end, Xd, slope) for terms, g_end in each]
            if slope:
                slopes = [e[1] for e in ends]
                ends = [e[0] for e in ends]
        else:  # leading axes of ṡ in front of the grid points: the constraints' axis in front
            lead = (1,) * (Xd.ndim - len(grid))
            coeffs = coeffs.reshape(coeffs.shape[:2] + lead + grid)
            g_end = self._g_end.reshape((-1,) + (1,) * (len(lead) + len(grid)))
            ends = _xdd_end_of(_solve_terms(coeffs), g_end, Xd, slope)
            if slope:
                ends, slopes = ends
        end = ends[0]
        d_end = slopes[0] if slope else None
        for j in range(1, len(ends)):  # the tightest constraint sets the end
            take = ends[j] < end if self._upper else ends[j] > end
            end = np.where(take, ends[j], end)
            if slope:
                d_end = np.where(take, slopes[j], d_end)
        return (end / self._delta, d_end) if slope else end / self._delta
