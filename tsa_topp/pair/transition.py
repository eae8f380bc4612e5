"""A rest-to-rest move of the pair's joint, checked on construction."""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InfeasibleTransitionError, InvalidParameterError
from ..transition import MIN_STROKE, Move
from .constraints import LimitValues, joint_nodes, lowest_tension
from .model import motor_torques
from .params import PairLimits, PairParams

__all__ = ["PairTransition", "angle_text"]


def angle_text(q: float) -> str:
    """``0.7854 rad (45°)`` — an angle for a message."""
    return f"{q:.4g} rad ({math.degrees(q):.4g}°)"


@dataclass(frozen=True)
class PairTransition(Move):
    """Move the pair's joint from rest at ``start`` to rest at ``goal``.

    Parameters
    ----------
    start, goal : float — joint angles q_i, q_f [rad], inside :attr:`PairParams.angle_range` (the
        joint range and both strings' operating ranges), more than :meth:`min_stroke` apart
    params : PairParams
    limits : PairLimits

    Raises
    ------
    InvalidParameterError
        An end outside the admissible range (the message names the bound: the joint range, or the
        string that would leave its operating range), NaN, start == goal, or a stroke of at most
        :meth:`min_stroke`.
    InfeasibleTransitionError
        The joint cannot be held at rest at an end: even the least co-contraction that keeps both
        tensions ≥ T_min asks a motor for more than its torque bound (or a string beyond T_max);
        the message names the motor, the torque and the bound.
    """

    start: float
    goal: float
    params: PairParams = field(default_factory=PairParams)
    limits: PairLimits = field(default_factory=PairLimits)

    def __post_init__(self) -> None:
        self.check_move(PairParams, PairLimits, "rad", angle_text, self._check_range)
        least = self.min_stroke(self.params)
        if not abs(self.delta) > least:
            stroke = abs(self.delta)
            raise InvalidParameterError(
                f"PairTransition stroke |goal - start| = {stroke:.3g} rad ({math.degrees(stroke):.3g}°) must exceed "
                f"MIN_STROKE / pulley_radius = {least:.3g} rad ({math.degrees(least):.3g}°) (the pair verifier's end "
                f"tolerance: a shorter move cannot be told from standing still)")
        for name in ("start", "goal"):
            self._check_rest(name, getattr(self, name))

    def _check_range(self, name: str, q: float) -> None:
        pp = self.params
        lows = [(pp.min_angle, "the joint range ends (min_angle)")]
        highs = [(pp.max_angle, "the joint range ends (max_angle)")]
        for i in (1, 2):
            lo, hi, lo_s, hi_s = pp.string_limits(i)
            lows.append((lo, lo_s))
            highs.append((hi, hi_s))
        lo, lo_s = max(lows)
        hi, hi_s = min(highs)
        if q < lo or q > hi:
            bound, why = (lo, lo_s) if q < lo else (hi, hi_s)
            raise InvalidParameterError(
                f"PairTransition.{name} = {angle_text(q)} is outside the admissible joint range "
                f"[{lo:.4g}, {hi:.4g}] rad ([{math.degrees(lo):.4g}°, {math.degrees(hi):.4g}°]): "
                f"{'below' if q < lo else 'beyond'} {angle_text(bound)} {why}")

    def _check_rest(self, name: str, q: float) -> None:
        # an extreme device (gravity_torque = 1e308 N·m) overflows here: the non-finite values are
        # refused below as the holding torque they are, without numpy's warnings on the way
        with np.errstate(over="ignore", invalid="ignore"):
            T2 = self._least_holding_tension(q)
            tau1, tau2, T1 = (float(v) for v in motor_torques(self.params, q, 0.0, 0.0, T2, self.direction))
        where = f"the {name} ({angle_text(q)})"
        held = f"(tension_1 = {T1:.4g} N, tension_2 = {T2:.4g} N, the least co-contraction that holds it)"
        for i, (tau, T) in enumerate(((tau1, T1), (tau2, T2)), 1):
            side, t_max = self.limits.sides[i - 1], self.limits.max_tensions[i - 1]
            if not abs(tau) <= side.max_torque:  # NaN fails
                value = f"{tau * 1e3:.4g} mN·m" if math.isfinite(tau) else "not finite (the model overflows)"
                raise InfeasibleTransitionError(
                    f"holding torque_{i} at {where} is {value} {held}, beyond "
                    f"max_torque_{i} = {side.max_torque * 1e3:.4g} mN·m")
            if not T <= t_max:
                raise InfeasibleTransitionError(
                    f"holding tension_{i} at {where} is {T:.4g} N {held}, beyond max_tension_{i} = {t_max:.4g} N")

    @staticmethod
    def min_stroke(params: PairParams) -> float:
        """The joint stroke a move must exceed [rad]: :data:`~tsa_topp.transition.MIN_STROKE` at the
        strings (each string moves ρ Δq to first order, ρ the pulley radius), the pair verifier's
        end tolerance in q (8e-6 rad, 4.6e-4°, on the reference pair)."""
        return MIN_STROKE / params.pulley_radius

    def rest_tension(self, at_goal: bool) -> float:
        """The least co-contraction T₂ [N] holding the joint at rest at an end."""
        return self._least_holding_tension(self.goal if at_goal else self.start)

    def _least_holding_tension(self, q: float) -> float:
        n = joint_nodes(self.params, [q], self.direction).at(0.0, 0)
        return float(lowest_tension(n, LimitValues.of(self.limits), 0.0))
