r"""The pair's smooth time-optimal OCPs as a problem statement (docs/model.md §6.5), independent of
their transcription; the variants, the grid and the validation are the single device's
(:class:`tsa_topp.ocp.problem.OCPProblem`). In both variants the free tension T₂ is a decision
variable (E22 then fixes T₁):

* ``"ocp"`` (the published formulation): state (s, ṡ), control s̈ piecewise constant on N equal
  time intervals, and T₂ at both ends of every interval (so a plan can co-contract exactly where
  the phase plane's corners ask for it; T₂ may jump at a break, as s̈ and the torques do). Cost

      J = t_f + w_x ∫₀¹ Ẍ² ds + w_c ∫ T₂ dt           (Ẍ = ρ Δq s̈, the strings' acceleration)

* ``"ocp-jerk"``: state (s, ṡ, s̈, T₂), control (s⃛, Ṫ₂), s̈ = 0 at both ends. T₂ is continuous
  (piecewise linear), so both torques are continuous from rest to rest; its rate is penalized:

      J = t_f + w_x ∫ X⃛² dt + w_T ∫ Ṫ₂² dt + w_c ∫ T₂ dt

w_x acts in string space (X = ρ q: the same units, s⁵/m² or s⁶/m², as the single device's), w_T
in s²/N². w_c [1/N] is a tie-breaker: where the constraints leave T₂ free it picks the least
co-contraction (∫ T₂ dt ≡ ∫ T₁ dt + a constant of the motion); its default 1e-6 1/N moves t_f by
−4e-8 (``ocp``) and +1.0e-6 (``ocp-jerk``) relative on the reference move (measured).
"""
from __future__ import annotations

from dataclasses import dataclass

from ...ocp.problem import OCPProblem
from ..params import PairLimits, PairParams

__all__ = ["PairOCPProblem", "DEFAULT_SMOOTHING", "DEFAULT_TENSION_RATE_WEIGHT", "DEFAULT_COCONTRACTION_WEIGHT"]

#: Default string-space smoothing w_x per variant. ``ocp``: the pure time-optimal problem, as for the
#: single device. ``ocp-jerk``: the knee of the Pareto sweep on the reference moves (−45° ↔ +45°,
#: N = 100, 10 weights per decade; tests/tsa_topp/pair/test_ocp.py checks it): the smoothest plan
#: within 5 % of t_f* (+4.65 %, peak string jerk 2.0e3 m/s³ instead of 6.0e3 at w_x → 0).
DEFAULT_SMOOTHING = {"ocp": 0.0, "ocp-jerk": 2e-7}
#: w_T [s²/N²] of the jerk variant: keeps Ṫ₂ bounded where the constraints leave it free (peak
#: 2.2e3 N/s on the reference move instead of 4.1e3 at w_T = 0, for +0.01 % t_f)
DEFAULT_TENSION_RATE_WEIGHT = 1e-9
#: w_c [1/N]: the least-co-contraction tie-breaker of both variants
DEFAULT_COCONTRACTION_WEIGHT = 1e-6


@dataclass(frozen=True)
class PairOCPProblem(OCPProblem):
    """What is built once: the pair (PairParams), its limits (PairLimits, the bounds imposed at the
    nodes), N equal shooting intervals (≥ 10), the variant (``"ocp"`` or ``"ocp-jerk"``) and the
    solver (``"ipopt"``)."""

    PARAMS, LIMITS, SOLVERS, LABEL = PairParams, PairLimits, ("ipopt",), "pair OCP"

    solver: str = "ipopt"
