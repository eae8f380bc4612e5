"""The TSA constraints as ``toppra`` constraint objects.

Kept apart from :mod:`tsa_topp.baselines.toppra_planner` because importing ``toppra`` also imports
matplotlib (``toppra.algorithm`` does so at module level); the planner imports this module only
when it plans, so importing the planner (and the registry) stays cheap and plot-free.

Both classes only carry arrays computed elsewhere: toppra's algorithms call
``compute_constraint_params(path, gridpoints, ...)`` and receive toppra's canonical form

    a_i u + b_i x + c_i = v_i,   F v_i ≤ g,   xbound_i[0] ≤ x ≤ xbound_i[1]

with u = s̈ and x = ṡ² at gridpoint i (shapes (N+1, m), (m, m), (m,), (N+1, 2)).
"""
from __future__ import annotations

import numpy as np
from toppra.constraint import DiscretizationType, LinearConstraint

__all__ = ["PathSpeedCeiling", "LinearizedTSAConstraint"]


def _check_grid(own: np.ndarray, gridpoints: np.ndarray, what: str) -> None:
    # The arrays were computed for one grid; a solver handing another grid is a programming error
    # in the planner, not user input, but it must not pass silently.
    if own.shape != np.shape(gridpoints) or not np.allclose(own, gridpoints, rtol=0.0, atol=1e-12):
        raise ValueError(f"{what} was built for another gridpoint array")


class PathSpeedCeiling(LinearConstraint):
    """E13 as a path-varying bound on x = ṡ²: 0 ≤ x ≤ x_max(s_i).

    The planner passes the range its torque/tension rows are proved on: the motor-speed ceiling
    (J θ̇_n / |Δ|)², lowered to the torque MVC where that is lower, and 0 at the two rest ends.

    Parameters
    ----------
    gridpoints : ndarray, shape (N+1,) — path parameters s_i
    x_max : ndarray, shape (N+1,) — ceiling on ṡ² [1/s²] at each gridpoint
    """

    def __init__(self, gridpoints: np.ndarray, x_max: np.ndarray):
        super().__init__()
        self.gridpoints = np.asarray(gridpoints, dtype=float)
        self.xbound = np.column_stack([np.zeros_like(x_max), np.asarray(x_max, dtype=float)])
        self.discretization_type = DiscretizationType.Collocation
        self._format_string = "    TSA motor-speed ceiling (E13)\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        _check_grid(self.gridpoints, gridpoints, "PathSpeedCeiling")
        return None, None, None, None, None, None, self.xbound


class LinearizedTSAConstraint(LinearConstraint):
    """Torque and tension (E14, E15) as conservative linear rows a u + b x + c ≤ 0 per stage.

    The rows of stage i already contain the interpolation (both ends of the interval, the end at
    s_{i+1} written with x_{i+1} = x_i + 2 Δs_i u_i), so toppra treats them as collocation rows.

    Parameters
    ----------
    gridpoints : ndarray, shape (N+1,)
    a, b, c : ndarray, shape (N+1, m) — row coefficients (rows in units of s̈, 1/s²)
    names : sequence of str, length m — which model constraint each row stands for
    """

    def __init__(self, gridpoints, a, b, c, names):
        super().__init__()
        self.gridpoints = np.asarray(gridpoints, dtype=float)
        self.a, self.b, self.c = (np.ascontiguousarray(v, dtype=float) for v in (a, b, c))
        self.names = tuple(names)
        m = self.a.shape[1]
        self.F = np.eye(m)
        self.g = np.zeros(m)
        self.identical = True
        self.discretization_type = DiscretizationType.Collocation
        self._format_string = f"    TSA torque/tension, {m} linear rows per stage\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        _check_grid(self.gridpoints, gridpoints, "LinearizedTSAConstraint")
        return self.a, self.b, self.c, self.F, self.g, None, None
