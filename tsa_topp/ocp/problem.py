r"""The smooth time-optimal OCP as a problem statement (docs/model.md §2.4), independent of its transcription.

Two variants share everything but the order of the integrator chain on the path parameter s(t):

* ``"ocp"`` (the published method): state (s, ṡ), control s̈, piecewise constant on N equal time
  intervals. Cost E16 with w_s = Δ² w_x:

      J = t_f + w_x ∫₀¹ Ẍ² ds                       (Ẍ = Δ s̈; w_x in s⁵/m²)

* ``"ocp-jerk"``: state (s, ṡ, s̈), control s⃛, s̈ = 0 at both ends, so acceleration and torque are
  continuous from rest to rest. The smoothing term penalizes the payload jerk in *time*,

      J = t_f + w_x ∫₀^t_f X⃛² dt                   (X⃛ = Δ s⃛; w_x in s⁶/m²)

  rather than along s: weighting by ds = ṡ dt would leave the jerk unpenalized exactly where the
  payload leaves and reaches rest (ṡ = 0), which is where a smooth plan must spend its jerk.

Smoothness is set one of two ways:

* **time budget** b (default of ``ocp-jerk``, 5 %): the smoothest plan within (1 + b) of the
  move's own limit t_f*,

      min  ∫ X⃛² dt  (ocp-jerk)  or  ∫₀¹ Ẍ² ds  (ocp)     s.t.  t_f ≤ (1 + b) t_f*, E13–E15

  with t_f* the phase-plane time-optimal duration of the move at its default grid (about 0.03 %
  above the continuous limit). The duration bound is a bound on the interval duration h (a
  variable bound, no new row); the time term drops out of the cost (its weight is a parameter).
* **weight** w_x: the costs above, a fixed trade-off in payload-space units.

Constraints E13–E15 are built from :mod:`tsa_topp.model` on CasADi symbols (the verifier's own
functions), each normalized by its bound so that every constraint row is O(1).

Scaling: time is measured in units of a reference duration T_ref (the warm start's t_f, a solve-time
parameter), so the decision variables are s, ṡ T_ref, s̈ T_ref², s⃛ T_ref³ and h N / T_ref (h the
interval duration): all O(1) for any stroke. The integrator chain, written in these variables, does
not depend on T_ref at all.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from ..checks import require_instance, require_int
from ..errors import InvalidParameterError
from ..params import Limits, TSAParams

__all__ = ["OCPProblem", "VARIANTS", "SOLVERS", "DEFAULT_SMOOTHING", "DEFAULT_TIME_BUDGET", "MAX_TIME_BUDGET",
           "MIN_INTERVALS", "check_weight", "check_budget"]

#: integrator order per variant: 2 = control s̈ (double integrator), 3 = control s⃛ (triple)
VARIANTS = {"ocp": 2, "ocp-jerk": 3}
SOLVERS = ("ipopt", "fatrop")
MIN_INTERVALS = 10

#: Default payload-space smoothing weights w_x. ``ocp`` defaults to the pure time-optimal problem
#: (its s̈ is piecewise constant anyway, its torque jumps); ``ocp-jerk`` to the knee of the Pareto
#: sweep on the 5 → 30 mm reference (benchmarks/bench_ocp.py, N = 100, 10 weights per decade): the
#: smoothest plan whose t_f stays within 5 % of the bang-bang t_f* (+4.98 %, peak jerk 1.5e3 m/s³
#: instead of 6.4e3 at w_x → 0). w_x is in payload space, so it carries over to other strokes:
#: measured +2.5 % … +10.4 % over t_f* on 11 strokes of 1 … 36 mm (shorter moves are slowed relatively more,
#: since the jerk needed for a given relative ramp grows as t_f shrinks).
DEFAULT_SMOOTHING = {"ocp": 0.0, "ocp-jerk": 4e-7}

#: Default smoothness as a time budget (a number a user can read): ``ocp-jerk`` plans the smoothest
#: move (least ∫ X⃛² dt) whose t_f ≤ (1 + 0.05) t_f* of that move, whatever its stroke, where a
#: fixed weight gives +2.5 … +10 % on 1 … 36 mm strokes and 2–4 × t_f* on µm strokes. ``ocp``
#: keeps the pure time-optimal default (None: no budget, weight mode).
DEFAULT_TIME_BUDGET = {"ocp": None, "ocp-jerk": 0.05}
#: The largest budget accepted (t_f up to 11 t_f*): beyond that a plan is not "time-optimal" at all.
MAX_TIME_BUDGET = 10.0


@dataclass(frozen=True)
class OCPProblem:
    """What is built once: the device, its limits, the grid and the variant.

    The single TSA's problem; another device's subclass names its own parameter and limit types,
    solvers and label (:data:`PARAMS`, :data:`LIMITS`, :data:`SOLVERS`, :data:`LABEL`) and keeps
    the rest: the variants, the grid, the validation.

    Parameters
    ----------
    params : TSAParams
    limits : Limits — the bounds imposed at the nodes (a back-off margin tightens them at solve time)
    intervals : int — number N of equal shooting intervals (≥ MIN_INTERVALS)
    variant : str — ``"ocp"`` or ``"ocp-jerk"``
    solver : str — ``"ipopt"`` or ``"fatrop"``
    """

    PARAMS: ClassVar[type] = TSAParams
    LIMITS: ClassVar[type] = Limits
    SOLVERS: ClassVar[tuple[str, ...]] = SOLVERS
    LABEL: ClassVar[str] = "OCP"

    params: TSAParams
    limits: Limits
    intervals: int
    variant: str
    solver: str

    def __post_init__(self) -> None:
        require_instance("params", self.params, self.PARAMS)
        require_instance("limits", self.limits, self.LIMITS)
        require_int("intervals", self.intervals, MIN_INTERVALS)
        if self.variant not in VARIANTS:
            raise InvalidParameterError(
                f"{self.LABEL} variant {self.variant!r} unknown; valid: {', '.join(VARIANTS)}"
            )
        if self.solver not in self.SOLVERS:
            raise InvalidParameterError(
                f"{self.LABEL} solver {self.solver!r} unknown; valid: {', '.join(self.SOLVERS)}")

    @property
    def order(self) -> int:
        """Order of the integrator chain (2 or 3)."""
        return VARIANTS[self.variant]


def check_weight(weight: float, name: str = "smoothing_weight") -> float:
    """A cost weight (w_x by default) as float; InvalidParameterError naming ``name`` for NaN, inf,
    negative or non-numbers."""
    if isinstance(weight, bool) or not isinstance(weight, (int, float)):
        raise InvalidParameterError(f"{name} = {weight!r} must be a number")
    if not math.isfinite(weight) or weight < 0:
        raise InvalidParameterError(f"{name} = {weight} must be finite and >= 0")
    return float(weight)


def check_budget(budget: float) -> float:
    """A time budget b as float; InvalidParameterError unless 0 < b ≤ MAX_TIME_BUDGET."""
    if isinstance(budget, bool) or not isinstance(budget, (int, float)):
        raise InvalidParameterError(f"time_budget = {budget!r} must be a number (a fraction of t_f*, 0.05 = 5 %)")
    if not (math.isfinite(budget) and 0.0 < budget <= MAX_TIME_BUDGET):
        raise InvalidParameterError(
            f"time_budget = {budget} must be in (0, {MAX_TIME_BUDGET:g}] (a fraction of t_f*, 0.05 = 5 %)"
        )
    return float(budget)
