r"""The single rig's Kalman filter designed on the pair: one filter on both motors and the joint.

The filter is the one of :mod:`.kalman` — the same settings (:class:`~.kalman.KalmanEstimator`), the
same design (:func:`~.kalman.schedule`: the frictionless plant with the identified parameters and the
rig's string damping, linearized at rest, ZOH, ``ct.dlqe`` in current-estimator form) and the same
compiled run — on the pair's plant: states (θ₁, ω₁, θ₂, ω₂, q, q̇) and three random-walk disturbances
(each motor, the joint; α τ_c,1, α τ_c,2, α τ_cq per sample), readings (θ₁, θ₂, q), linearized by
central differences at rest with the least co-contraction that holds the joint (the lower string at
5 N) at 15 joint angles, interpolated in the predicted q.

Why one filter and not one single-rig filter per side: a side's filter would model its string
carrying the joint alone, but the joint hangs on both strings — its mode is √2 faster than that
model's, the "string stiffer than identified" that makes the single rig's loop unstable
(docs/testbed.md §6); a prototype run that way rang at the torque limit from the first sample (§8).
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from tsa_topp.pair import PairParams

from .kalman import KalmanDesign, KalmanEstimator, schedule
from .linear import central_differences
from .plant import DEFAULT_DAMPING_RATIO
from .pair_plant import PairPlant, PairPlantConfig, PairPlantState

__all__ = ["design_pair_kalman", "DESIGN_ANGLES", "DESIGN_LOWER_TENSION"]

#: joint angles the gains are designed at (this many, evenly over 98 % of the admissible range)
DESIGN_ANGLES = 15
#: the lower string's tension at the design rest states [N] (the reference T_min)
DESIGN_LOWER_TENSION = 5.0


def _linear(plant: PairPlant, q0: float) -> np.ndarray:
    """Continuous A (6, 6) of the frictionless pair at rest at q0, by central differences."""
    pp = plant.config.params
    D = pp.gravity_torque * math.sin(q0) / pp.pulley_radius          # T₁ − T₂ at rest
    T2 = max(DESIGN_LOWER_TENSION, DESIGN_LOWER_TENSION - D)
    s = plant.rest_state(q0, (T2 + D, T2))
    x0 = s.vector()
    _, R1, _, R2 = plant.strings(s)
    u0 = (R1, R2)

    def f(x: np.ndarray) -> np.ndarray:
        a1, a2, aq = plant.accelerations(PairPlantState(*x), u0)
        return np.array([x[1], a1, x[3], a2, x[5], aq])

    return central_differences(f, x0, (1e-6, 1e-4, 1e-6, 1e-4, 1e-8, 1e-6))


@lru_cache(maxsize=16)
def design_pair_kalman(est: KalmanEstimator, pp: PairParams, period: float, joint_step: float) -> KalmanDesign:
    """The pair filter of ``est``'s settings on the identified pair ``pp`` (cached): the single rig's
    :func:`~.kalman.schedule` at :data:`DESIGN_ANGLES` joint angles.

    Parameters
    ----------
    est : KalmanEstimator — α, θ noise, design damping, disturbance states (its X noise is replaced
        by the joint encoder's, ``joint_step``² / 12)
    pp : PairParams; period : float [s]; joint_step : float — the joint's count [rad] (0: ideal)
    """
    zeta = DEFAULT_DAMPING_RATIO if est.damping_ratio is None else est.damping_ratio
    plant = PairPlant(PairPlantConfig(params=pp, damping_ratio=zeta, friction=False, stiffness_scale=1.0))
    lo, hi = pp.angle_range
    mid, half = 0.5 * (lo + hi), 0.49 * (hi - lo)
    ref = PairParams()  # a frictionless design model still needs a disturbance scale: the reference pair's
    p1, p2 = pp.strings
    levels = (p1.motor_coulomb or ref.tsa_1.motor_coulomb, p2.motor_coulomb or ref.tsa_2.motor_coulomb,
              pp.joint_coulomb or ref.joint_coulomb)
    jn = joint_step / math.sqrt(12.0) if joint_step > 0 else est.X_noise / pp.pulley_radius
    B = np.zeros((6, 2))
    B[1, 0], B[3, 1] = 1.0 / p1.inertia, 1.0 / p2.inertia
    return schedule(est, plant, np.linspace(mid - half, mid + half, DESIGN_ANGLES), lambda q: (_linear(plant, q), B),
                    levels, (est.theta_noise, est.theta_noise, jn), float(period))
