r"""What the identified uncertainty means for planning (docs/identification.md §4).

A plan made on the identified device keeps its limits on that device; the true device lies
somewhere in the confidence region. :func:`planning_margin` draws devices from the estimate's
normal law, plans each reference move on the identified device, judges every plan with
:func:`tsa_topp.verify` on every drawn device, and backs the limits off (the relative margin of
:meth:`tsa_topp.Limits.tightened`) until the plans pass on all of them. The margin is what a user
gives the planners (``--torque``, ``--speed``, ``--tension-min`` or the ``[limits]`` of the
parameter file) so that a plan stays feasible over the region.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

from tsa_topp import InfeasibleTransitionError, InvalidParameterError, Limits, Transition, TSAToppError, verify
from tsa_topp.checks import require_int

from .fit import IdentificationResult

__all__ = ["PlanningMargin", "planning_margin", "reference_moves"]


@dataclass(frozen=True)
class PlanningMargin:
    """The back-off that keeps plans on the identified device feasible over its confidence region.

    Attributes
    ----------
    margin : float — relative back-off of the limits (:meth:`Limits.tightened`)
    limits : Limits — the backed-off limits
    moves : tuple of (start, goal) [m]; samples : int — devices drawn
    feasible_unbacked : float — fraction of (move, device) pairs a plan at the full limits passes
    feasible_backed : float — the same with the margin
    method : str — the planner
    """

    margin: float
    limits: Limits
    moves: tuple[tuple[float, float], ...]
    samples: int
    feasible_unbacked: float
    feasible_backed: float
    method: str

    def as_dict(self) -> dict[str, Any]:
        lim = self.limits
        return {"margin": self.margin, "limits": {"max_torque_Nm": lim.max_torque, "max_speed_rad_s": lim.max_speed,
                                                  "min_tension_N": lim.min_tension},
                "moves_m": [list(m) for m in self.moves], "samples": self.samples,
                "feasible_unbacked": self.feasible_unbacked, "feasible_backed": self.feasible_backed,
                "method": self.method}


def reference_moves(length: float) -> tuple[tuple[float, float], ...]:
    """The moves judged: the reference 5 → 30 mm and back, scaled to the string length [m]."""
    a, b = 5e-3 * length / 0.169, 30e-3 * length / 0.169
    return ((a, b), (b, a))


def _excess(traj, devices, start: float, goal: float, limits: Limits) -> tuple[float, int]:
    """Largest relative excess of a plan over the devices, and how many it passes."""
    worst, ok = 0.0, 0
    for p in devices:
        try:
            rep = verify(traj, Transition(start, goal, p, limits))
        except InfeasibleTransitionError:   # that device cannot even hold an end: no margin mends it
            continue
        worst = max(worst, rep.max_violation)
        ok += rep.feasible
    return worst, ok


def planning_margin(result: IdentificationResult, limits: Limits | None = None, samples: int = 32, seed: int = 0,
                    moves: Sequence[tuple[float, float]] | None = None, method: str = "phase-plane",
                    max_rounds: int = 6) -> PlanningMargin:
    """The margin to back off ``limits`` so that plans on the identified device pass over the region.

    Parameters
    ----------
    result : IdentificationResult
    limits : Limits, optional — the rig's limits (default the reference ones)
    samples : int — devices drawn from the estimate (:meth:`IdentificationResult.sample`)
    seed : int
    moves : sequence of (start, goal) [m], optional — default :func:`reference_moves`
    method : str — the planner (a name of the registry)
    max_rounds : int — back-off rounds at most

    Raises
    ------
    TSAToppError — no margin up to 50 % keeps the plans feasible on every drawn device
    """
    from .. import registry

    require_int("samples", samples, 1)
    lim = limits or Limits()
    p_hat = result.params
    mv = tuple(moves or reference_moves(p_hat.length))
    devices = result.sample(samples, seed)
    pairs = len(mv) * samples

    def judge(margin: float) -> tuple[float, int]:
        worst, ok = 0.0, 0
        backed = lim.tightened(margin)
        for a, b in mv:
            try:
                traj = registry.plan(Transition(a, b, p_hat, backed), method)
            except InfeasibleTransitionError as exc:
                raise TSAToppError(f"the move {a * 1e3:.3g} -> {b * 1e3:.3g} mm cannot be planned with a "
                                   f"{margin:.1%} back-off: {exc}") from None
            w, n = _excess(traj, devices, a, b, lim)
            worst, ok = max(worst, w), ok + n
        return worst, ok

    worst, ok0 = judge(0.0)
    margin, ok = 0.0, ok0
    for _ in range(max_rounds):
        if ok == pairs:
            break
        margin = min(max(2.0 * margin, margin + 1.5 * worst), 0.5)
        worst, ok = judge(margin)
    if ok < pairs:
        raise TSAToppError(f"no back-off up to {margin:.0%} keeps the plans feasible on all {samples} drawn devices "
                           f"({ok} of {pairs}); identify from a longer or richer log")
    if not isinstance(lim, Limits):
        raise InvalidParameterError("limits must be Limits")
    return PlanningMargin(margin, lim.tightened(margin), mv, samples, ok0 / pairs, ok / pairs, method)
