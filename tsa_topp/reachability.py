r"""The reachability fold of the phase plane, solved for all grid nodes at once.

Both passes of :mod:`tsa_topp.phase_plane` are the same sequential fold over the nodes of a grid,
in the (s, x = ṡ²) plane, written in the order the pass walks (forward: from the start; backward:
from the goal, with the rate negated):

    x_0 = m_0,   x_{j+1} = min( m_{j+1},  x_j + 2 Δs_j min(F_j(x_j), F_{j+1}(x_{j+1})) )      (R)

m is a ceiling, F_j the admissible rate at node j (forward: s̈_max; backward: −s̈_min). Every step
is implicit — the rate must be admissible at both ends of the interval — so a Python loop would
solve one small nonlinear equation per node (the phase plane's run time before issue 14).

Instead (R) is solved as one system by Newton's method. Linearizing F around the current iterate
turns every step into ``x_{j+1} = min(m_{j+1}, a_j x_j + b_j)`` with a_j > 0, and a chain of such
steps has a closed form (:func:`min_affine_scan`): dividing step j by P_{j+1} = a_0 ⋯ a_j leaves a
running minimum, so one cumulative product, one cumulative sum and one ``minimum.accumulate`` solve
the whole chain, ceiling contacts included. Where the linearization is poor (|2 Δs ∂F/∂x| > 1/2,
which happens only where ṡ → 0 and ∂F/∂x ∝ 1/ṡ) the node keeps the rate of the current iterate
(a Picard step), so the sweeps contract there too.

A fixed point of the sweeps satisfies (R) exactly — the linearization is exact at its own
iterate — so the sweeps stop when no node would move by more than ``TOLERANCE`` times the largest
x reached so far along the pass (the resolution of the fold's own running sums, which a
sequential loop shares): either measured, or, once the change is below 3e-7, extrapolated from
the last two changes c_n² / c_{n−1} (an upper estimate of the next change while the sweeps
converge at least linearly; Newton's converge quadratically, 1 → 1e-1 → 1e-3 → 1e-9). That
certifies the solution of (R) to that precision; it takes 3–5 sweeps on the moves of the suite.
Nodes past the first failure (a step ending below −floor: the controllable set is empty or the
motion stalls) do not take part in that test: the fold is undefined there, and the caller
reports the failure.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from . import compiled
from .errors import PlannerError

__all__ = ["Fold", "solve_fold", "min_affine_scan", "TOLERANCE", "MAX_SWEEPS"]

#: Relative change of every node between two sweeps at which the fold counts as solved.
TOLERANCE = 1e-13
#: Sweeps before giving up (Newton takes 3–5; a Picard-only fold contracts factorially).
MAX_SWEEPS = 60
#: Largest |2 Δs ∂F/∂x| linearized; beyond it the node takes a Picard step (keeps a_j in [1/2, 2]).
_LINEARIZE_MAX = 0.5
#: Smallest ṡ² scale [1/s²] of the settling test, for a pass that has not left rest yet.
_X_FLOOR = 1e-12
#: Below this change, the next one may be extrapolated (saves the sweep that would only confirm).
_EXTRAPOLATE_BELOW = 3e-7


@dataclass(frozen=True)
class Fold:
    """Solution of (R).

    Attributes
    ----------
    x : ndarray, shape (n+1,) — x_j = ṡ² at the nodes in pass order [1/s²]; past ``failed`` undefined
    rate : ndarray, shape (n,) — min(F_j(x_j), F_{j+1}(x_{j+1})), the rate each step may use, at
        the iterate before ``x`` (the same to the tolerance) [1/s²]
    failed : int or None — first node j ≥ 1 with x_j < −floor_j (see :func:`solve_fold`), or None
    sweeps : int — Newton sweeps taken
    """

    x: np.ndarray
    rate: np.ndarray
    failed: int | None
    sweeps: int


def min_affine_scan(m: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x_0 = m_0, x_{j+1} = min(m_{j+1}, a_j x_j + b_j) for every j at once.

    Parameters
    ----------
    m : ndarray, shape (n+1,) — ceilings (finite)
    a : ndarray, shape (n,) — slopes, > 0
    b : ndarray, shape (n,) — offsets

    Returns
    -------
    x : ndarray, shape (n+1,) — where the ceiling is active, exactly m (no rounding of the sums)

    Notes
    -----
    With P_0 = 1, P_{j+1} = P_j a_j and S_0 = 0, S_{j+1} = S_j + b_j / P_{j+1}, the quantity
    w_j = x_j / P_j − S_j obeys w_{j+1} = min(m_{j+1} / P_{j+1} − S_{j+1}, w_j): a running minimum.
    """
    n = a.size
    # the ufuncs' accumulate directly (np.cumprod and np.cumsum are the same products and sums in
    # the same order, behind a Python wrapper that costs more than the arithmetic at n ~ 2000)
    P = np.empty(n + 1)
    P[0] = 1.0
    np.multiply.accumulate(a, out=P[1:])
    S = np.empty(n + 1)
    S[0] = 0.0
    np.add.accumulate(b / P[1:], out=S[1:])
    c = m / P - S
    w = np.minimum.accumulate(c)
    return np.where(c <= w, m, (w + S) * P)


def solve_fold(rate: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], ceiling: np.ndarray,
               ds: np.ndarray, floor_rel: float = 0.0) -> Fold:
    """Solve (R) by Newton sweeps (see the module docstring).

    Parameters
    ----------
    rate : callable — ``rate(sd) -> (F, dF_dsd)``: the rate at every node for path speeds ``sd``
        (shape (n+1,)) and its derivative along ṡ [1/s²], [1/s]; F may be −inf (nothing admissible)
    ceiling : ndarray, shape (n+1,) — m_j [1/s²]; m_0 is the start value x_0
    ds : ndarray, shape (n,) — Δs_j > 0
    floor_rel : float — a step fails where x_{j+1} < −floor_rel · max(x_j, 1) (0: wherever x < 0)

    Returns
    -------
    Fold

    Raises
    ------
    PlannerError — the sweeps did not settle within ``MAX_SWEEPS`` (never seen; it would be a bug)
    """
    x = np.zeros(ceiling.size)
    x[0] = ceiling[0]
    ds2 = 2.0 * ds
    failed_before, change_before = -1, np.inf
    kernels = compiled.running()
    if kernels is not None:
        ceiling, ds, ds2 = (np.ascontiguousarray(v, dtype=float) for v in (ceiling, ds, ds2))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        for sweep in range(1, MAX_SWEEPS + 1):
            sd = np.sqrt(np.maximum(x, 0.0))
            F, dF = rate(sd)
            if kernels is None:
                x_new, u, failed, change = _sweep(x, sd, F, dF, ds, ds2, ceiling, floor_rel)
            else:  # the same sweep compiled, bit for bit (tests/tsa_topp/test_reachability.py)
                x_new, u = np.empty(x.size), np.empty(ds.size)
                failed, change = kernels.fold_sweep(
                    x, sd, np.ascontiguousarray(F, dtype=float), np.ascontiguousarray(dF, dtype=float), ds, ds2,
                    ceiling, float(floor_rel), _X_FLOOR, _LINEARIZE_MAX, x_new, u)
                failed = None if failed < 0 else int(failed)
            x = x_new
            # the next change, extrapolated at the rate of the last two (an upper estimate while
            # the sweeps converge at least linearly; Newton's converge quadratically)
            settled = change <= TOLERANCE or (
                change <= _EXTRAPOLATE_BELOW and change * change <= TOLERANCE * change_before)
            if settled and failed == failed_before:
                return Fold(x, u, failed, sweep)
            failed_before, change_before = failed, change
    raise PlannerError(
        f"phase-plane reachability did not settle in {MAX_SWEEPS} Newton sweeps "
        f"(largest change of a node {change:.3g} of the largest ṡ² before it, tolerance {TOLERANCE:g})"
    )


def _sweep(x, sd, F, dF, ds, ds2, ceiling, floor_rel):
    """One Newton sweep of :func:`solve_fold` after its rate call: (x_new, the step rates u, the
    first failed node or None, the largest relative change up to it)."""
    later = F[1:] <= F[:-1]  # the step's rate is set at its far end
    u = np.minimum(F[1:], F[:-1])
    dF_dx = dF / sd  # ∂F/∂x · 2 (x = ṡ²), at every node once
    lin = ds * np.where(later, dF_dx[1:], dF_dx[:-1])  # 2 Δs ∂F/∂x
    lin = np.where(np.abs(lin) <= _LINEARIZE_MAX, lin, 0.0)  # NaN, ±inf (at rest): Picard
    # far end:  x_{j+1} (1 − lin) = x_j + 2 Δs F − lin x̂_{j+1}
    # near end: x_{j+1} = (1 + lin) x_j + 2 Δs F − lin x̂_j
    b = ds2 * u - lin * np.where(later, x[1:], x[:-1])
    a = np.where(later, 1.0 / (1.0 - lin), 1.0 + lin)
    x_new = min_affine_scan(ceiling, a, np.where(later, b * a, b))
    failed = None
    if not x_new.min() >= 0.0:  # NaN counts as a failure too
        bad = ~(x_new[1:] >= -floor_rel * np.maximum(x_new[:-1], 1.0))
        failed = int(np.argmax(bad)) + 1 if bad.any() else None
    # nodes up to the first failure (itself excluded: there only the sign of x counts)
    end = x_new.size if failed is None else failed
    scale = np.maximum(np.maximum.accumulate(x_new[:end]), _X_FLOOR)
    change = float(np.max(np.abs(x_new[:end] - x[:end]) / scale))
    return x_new, u, failed, change
