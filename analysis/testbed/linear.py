r"""The plant of :mod:`.plant` linearized at rest and sampled at 1 kHz (python-control).

One place for the linear models that both the stability analysis (:mod:`.stability`) and the
model-based estimator (:mod:`.kalman`) are built on, so the estimator is designed on the same
discrete plant the loop is judged with.

At rest at contraction X₀ (θ₀ = θ(X₀), T = T_ref) the plant is linearized by central differences
of its own equations (friction and saturation left out: Coulomb friction has no linearization,
stiction only helps at rest; quantization is not linear either):

    ẋ = A x + B u,   x = [δθ, δω, δX, δV]

and sampled with a zero-order hold at T_s; :func:`discrete_plant` adds the one sample of delay as
a state w (the command applied now is the one computed at the previous sample).
"""
from __future__ import annotations

import dataclasses
from functools import lru_cache

import control as ct
import numpy as np
from scipy.linalg import expm

from .plant import CONTROL_PERIOD, DEFAULT_COULOMB_SCALE, Plant, PlantConfig, PlantState

__all__ = ["linearize_plant", "linear_AB", "discrete_plant", "discrete_delay_plant", "zoh_pair", "central_differences"]

_STEPS = np.array([1e-5, 1e-3, 1e-8, 1e-6])  # central-difference steps for θ, ω, X, V (SI)


def linearize_plant(X0: float, config: PlantConfig | None = None) -> ct.StateSpace:
    """Continuous linear plant about rest at X₀ [m]: states (θ, ω, X, V), input u [N·m], outputs θ, X."""
    A, B = linear_AB(float(X0), config or PlantConfig())
    C = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0]])
    return ct.ss(A, B, C, np.zeros((2, 1)), states=["theta", "omega", "X", "V"], inputs=["u"],
                 outputs=["theta", "X"])


@lru_cache(maxsize=4096)
def linear_AB(X0: float, config: PlantConfig) -> tuple[np.ndarray, np.ndarray]:
    """(A [4×4], B [4×1]) of :func:`linearize_plant` as arrays (cached: the sweeps reuse them)."""
    cfg = config
    plant = Plant(dataclasses.replace(cfg, friction=False, stiction_ratio=1.0, max_torque=np.inf,
                                      coulomb_scale=DEFAULT_COULOMB_SCALE))
    rest = plant.rest_state(X0)
    u0 = plant.holding_torque(X0)
    x0 = np.array([rest.theta, rest.omega, rest.X, rest.V])

    def f(x: np.ndarray, u: float) -> np.ndarray:
        a_th, a_x, _ = plant.accelerations(PlantState(*x), u)
        return np.array([x[1], a_th, x[3], a_x])

    A = central_differences(lambda x: f(x, u0), x0, _STEPS)
    B = ((f(x0, u0 + 1e-6) - f(x0, u0 - 1e-6)) / 2e-6)[:, None]
    A.flags.writeable = B.flags.writeable = False   # shared by the cache
    return A, B


def central_differences(f, x0: np.ndarray, steps) -> np.ndarray:
    """The Jacobian ∂f/∂x (n, n) of ``f`` at ``x0`` (shape (n,)) by central differences, column j with
    the step ``steps[j]``: every device's plant linearized at rest (:func:`linear_AB`, the pair's
    Kalman design)."""
    A = np.zeros((x0.size, x0.size))
    for j, h in enumerate(steps):
        d = np.zeros(x0.size)
        d[j] = h
        A[:, j] = (f(x0 + d) - f(x0 - d)) / (2 * h)
    return A


def discrete_delay_plant(X0: float, config: PlantConfig, period: float = CONTROL_PERIOD) -> tuple[np.ndarray, np.ndarray]:
    """(A [5×5], B [5×1]) of :func:`discrete_plant` at X₀ [m] as arrays (ZOH by :func:`zoh_pair`),
    states (θ, ω, X, V, w); the outputs θ, X, w are states 0, 2, 4."""
    A4, B4 = linear_AB(float(X0), config)
    Phi, Gam = zoh_pair(A4, period)
    A = np.zeros((5, 5))
    A[:4, :4] = Phi
    A[:4, 4:] = Gam @ B4
    B = np.zeros((5, 1))
    B[4, 0] = 1.0
    return A, B


def discrete_plant(sys_c: ct.StateSpace, period: float = CONTROL_PERIOD) -> ct.StateSpace:
    """ZOH discretization plus one sample of delay: states (θ, ω, X, V, w), input v, outputs θ, X, w."""
    d = ct.c2d(sys_c, period, "zoh")
    A = np.zeros((5, 5))
    A[:4, :4] = d.A
    A[:4, 4:] = d.B
    B = np.zeros((5, 1))
    B[4, 0] = 1.0
    C = np.zeros((3, 5))
    C[0, 0] = C[1, 2] = C[2, 4] = 1.0
    return ct.ss(A, B, C, np.zeros((3, 1)), period, states=["theta", "omega", "X", "V", "w"],
                 inputs=["v"], outputs=["theta", "X", "w"])


def zoh_pair(A: np.ndarray, period: float) -> tuple[np.ndarray, np.ndarray]:
    """(Φ, Γ) = (e^{A T}, ∫₀ᵀ e^{A τ} dτ) of a continuous A [1/s], shape (n, n) each.

    The ZOH sample of ẋ = A x + B u is x⁺ = Φ x + Γ B u (what ``ct.c2d(.., 'zoh')`` computes);
    Γ alone also advances the local affine model ẋ = f(x̂) + A (x − x̂) by one period exactly:
    x⁺ = x̂ + Γ f(x̂) (:mod:`.kalman` predicts with it).
    """
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = A
    M[:n, n:] = np.eye(n)
    E = expm(M * period)
    return E[:n, :n], E[:n, n:]
