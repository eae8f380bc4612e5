"""Problems shared by every test module: build transitions here, nowhere else."""
from __future__ import annotations

import numpy as np

from tsa_topp import InfeasibleTransitionError, Limits, TSAParams, Transition

REFERENCE = Limits()
TIGHT = Limits(max_torque=25e-3, max_speed=600.0, min_tension=8.0)
LOOSE = Limits(max_torque=45e-3, max_speed=1500.0, min_tension=2.0)
LIMIT_SETS = {"reference": REFERENCE, "tight": TIGHT, "loose": LOOSE}

#: The reference transition of the spec (5 mm -> 30 mm).
def reference_transition(limits: Limits = REFERENCE, params: TSAParams | None = None) -> Transition:
    return Transition(5e-3, 30e-3, params or TSAParams(), limits)


def spread_transitions(n: int, limits: Limits = REFERENCE, lo: float = 1e-3, hi: float = 45e-3,
                       seed: int = 0) -> list[Transition]:
    """``n`` transitions over [lo, hi] m, alternating up and down, with strokes from 1 mm up.

    Deterministic (seeded); ends the limits cannot hold at rest are skipped (the reference torque
    holds the payload up to ~49 mm, the tight one up to ~38 mm).
    """
    rng = np.random.default_rng(seed)
    out: list[Transition] = []
    while len(out) < n:
        a, b = np.sort(rng.uniform(lo, hi, 2))
        if b - a < 1e-3:
            continue
        up = len(out) % 2 == 0
        ends = (float(a), float(b)) if up else (float(b), float(a))
        try:
            out.append(Transition(*ends, TSAParams(), limits))
        except InfeasibleTransitionError:  # beyond the holding torque of tight limits
            continue
    return out


def grid_transitions(limits: Limits = REFERENCE) -> list[Transition]:
    """Pairs of the points 1, 5, 12, 20, 30, 40, 45 mm in both directions that are rest-feasible
    under ``limits`` (42 under the reference limits)."""
    pts = [1e-3, 5e-3, 12e-3, 20e-3, 30e-3, 40e-3, 45e-3]
    out = []
    for a in pts:
        for b in pts:
            if a != b:
                try:
                    out.append(Transition(a, b, TSAParams(), limits))
                except InfeasibleTransitionError:
                    pass
    return out


def min_jerk_trajectory(transition: Transition, duration: float):
    """Rest-to-rest quintic X = X_i + Δ (10τ³ − 15τ⁴ + 6τ⁵), τ = t/duration (one piece).

    Feasible when ``duration`` is long (slow-plan tracking); a short one asks for more than the
    limits (e.g. downward faster than gravity: negative tension, the slack test).
    """
    from tsa_topp import Trajectory

    d = duration
    c = np.array([6.0 / d**5, -15.0 / d**4, 10.0 / d**3, 0.0, 0.0, 0.0]) * transition.delta
    c[-1] += transition.start
    return Trajectory(transition, [0.0, d], c[:, None], {"method": "min-jerk (test)"})
