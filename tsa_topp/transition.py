"""A rest-to-rest point-to-point transition, checked on construction."""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Callable

from . import model
from .checks import require_instance
from .errors import InfeasibleTransitionError, InvalidParameterError
from .params import Limits, TSAParams

__all__ = ["Transition", "Move", "MIN_CONTRACTION", "MIN_STROKE", "POSITION_TOL"]

#: Smallest admissible end point [m]. At X = 0 the string Jacobian J vanishes: the motor speed
#: ceiling J θ̇_n is zero and θ̈ = Ẍ/J is singular, so no finite-torque plan can leave or reach it.
MIN_CONTRACTION = 1e-4
#: The end tolerance of :func:`~tsa_topp.verify` [m]: a plan may end this far from its goal (far
#: below the 18 µm linear encoder and any firmware resolution). Defined here because the minimum
#: stroke is derived from it; :mod:`tsa_topp.verify` uses this one.
POSITION_TOL = 1e-7
#: The shortest stroke a Transition accepts is longer than this [m]: the verifier's end tolerance.
#: A stroke within it cannot be told from standing still (a plan that never moves passes), and
#: far below it the planners' arithmetic breaks down (NaN inside the phase plane and the OCPs at
#: 10 pm, toppra 7.7× over its promise at 1–10 nm, ruckig's profile at 1 nm). From it up every
#: planner plans within its promise or refuses typed: measured on 38 problems of the contract's
#: random space (tests/support/problems.py, seed 7) with strokes log-uniform in 0.1–1 µm, toppra refused
#: 10 (all below 0.21 µm: an empty controllable set of its linear rows), the others planned all;
#: the soaks cover 1 µm and up.
MIN_STROKE = POSITION_TOL


class Move:
    """What every device's rest-to-rest move (a frozen dataclass with ``start``, ``goal`` and
    ``limits``: :class:`Transition`, the pair's and the spring-return joint's) derives from its ends."""

    @property
    def direction(self) -> float:
        """Friction sign of the move, sgn(goal − start): +1 towards larger values (a TSA
        contracting), −1 back."""
        return 1.0 if self.goal > self.start else -1.0

    @property
    def delta(self) -> float:
        """Signed stroke Δ = goal − start, in the ends' unit ([m] for a TSA, [rad] for a joint)."""
        return self.goal - self.start

    def with_limits(self, limits):
        """The same move under other limits."""
        return dataclasses.replace(self, limits=limits)

    def check_move(self, params: type, limits: type, unit: str, text: Callable[[float], str],
                   in_range: Callable[[str, float], None]) -> None:
        """The checks every device's move makes first: ``params`` and ``limits`` of their types, each
        end a finite number [``unit``] that ``in_range(name, value)`` accepts, and two ends apart
        (``text(value)``: an end in the message); else InvalidParameterError naming them."""
        owner = type(self).__name__
        require_instance(f"{owner}.params", self.params, params)
        require_instance(f"{owner}.limits", self.limits, limits)
        for name in ("start", "goal"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise InvalidParameterError(f"{owner}.{name} = {value!r} must be a finite number [{unit}]")
            in_range(name, value)
        if self.start == self.goal:
            raise InvalidParameterError(f"{owner}.start == {owner}.goal = {text(self.start)}: nothing to plan")


@dataclass(frozen=True)
class Transition(Move):
    """Move the payload from rest at ``start`` to rest at ``goal``.

    Parameters
    ----------
    start, goal : float — contractions X_i, X_f [m], in [MIN_CONTRACTION, 0.3 L], more than
        :data:`MIN_STROKE` (0.1 µm) apart.
    params : TSAParams
    limits : Limits

    Raises
    ------
    InvalidParameterError
        An end outside the operating range, NaN, start == goal, or a stroke |goal − start| of
        at most :data:`MIN_STROKE`.
    InfeasibleTransitionError
        The payload cannot be held at rest at an end within the limits (E14, E15 at Ẋ = Ẍ = 0
        with the friction sign of the move).
    """

    start: float
    goal: float
    params: TSAParams = field(default_factory=TSAParams)
    limits: Limits = field(default_factory=Limits)

    def __post_init__(self) -> None:
        self.check_move(TSAParams, Limits, "m", lambda x: f"{x * 1e3:.4g} mm", self._check_range)
        if not abs(self.goal - self.start) > MIN_STROKE:
            raise InvalidParameterError(
                f"Transition stroke |goal - start| = {abs(self.goal - self.start) * 1e3:.3g} mm must exceed "
                f"MIN_STROKE = {MIN_STROKE * 1e3:g} mm (the verifier's end tolerance: a shorter move cannot be "
                f"told from standing still)"
            )
        for name in ("start", "goal"):
            self._check_rest(name, getattr(self, name))

    def _check_range(self, name: str, x: float) -> None:
        lo, hi = MIN_CONTRACTION, self.params.max_contraction
        if not lo <= x <= hi:
            # as many digits as tell the value from the bound it passes (rounding must not print it inside)
            edge = lo if x < lo else hi
            digits = 4 if abs(x - edge) >= 1e-3 * abs(edge) else min(17, 4 + int(-math.log10(abs(x - edge) / abs(edge))))
            raise InvalidParameterError(
                f"Transition.{name} = {x * 1e3:.{digits}g} mm ({100 * x / self.params.length:.3g}% contraction) "
                f"is outside the operating range [{lo * 1e3:.4g} mm, {hi * 1e3:.4g} mm] (0.3 L)"
            )

    def _check_rest(self, name: str, x: float) -> None:
        p, lim, d = self.params, self.limits, self.direction
        T = model.tension(p, x, 0.0, 0.0, d)
        if not T >= lim.min_tension:  # NaN fails
            raise InfeasibleTransitionError(
                f"resting tension at the {name} ({x * 1e3:.4g} mm) is {T:.4g} N, below "
                f"min_tension = {lim.min_tension:.4g} N"
            )
        tau = model.motor_torque(p, x, 0.0, 0.0, d)
        if not abs(tau) <= lim.max_torque:
            raise InfeasibleTransitionError(
                f"holding torque at the {name} ({x * 1e3:.4g} mm) is {tau * 1e3:.4g} mN·m, beyond "
                f"max_torque = {lim.max_torque * 1e3:.4g} mN·m"
            )
