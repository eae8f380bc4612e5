"""The verifier's dense samples and the model on them, in one compiled pass (numba, optional).

:func:`tsa_topp.verify.verify` evaluates the pieces of a trajectory at ~20,000 samples, the full
model (E2–E10) at each, and reduces the results per piece (worst value, second differences) and
over the motion. With numpy that is ~50 array operations on temporaries of 20,000 elements, whose
cost is memory traffic and numpy's own per call, not arithmetic; here vectorized loops over the
pieces do it a row of samples at a time in buffers that stay in cache (:mod:`tsa_topp.kernels.dense`),
and the pieces' end values too, so that ``verify`` does no numpy work of its own. The phase
plane's reachability follows once the kernels run (:func:`running`):
:class:`~tsa_topp.constraints.SddEnd` (one end of the s̈ interval at every node) and a sweep of
:func:`~tsa_topp.reachability.solve_fold`, each a few dozen numpy operations per call on arrays of
~2,000 nodes, compiled the same way (:mod:`tsa_topp.kernels.grid`).

The arithmetic is the numpy path's, operation for operation and in its order, so the results are
equal **bit for bit** (``tests/tsa_topp/test_compiled.py`` compares every field of the report on
varied moves, ``test_kernels.py`` every sample, ``test_constraints.py`` and
``test_reachability.py`` the interval ends, the folds and the profiles):

- every constant the numpy path computes on Python scalars (``L**2``, ``L**3``, ``r * L**2``,
  ``2.0 * L``, the Coulomb terms times the friction sign, …) is computed here in Python the same
  way (:func:`model_constants`) and handed to the kernel: numba's ``L**3`` is two multiplications,
  Python's a call of libm's ``pow``, and they can differ in the last bit;
- ``x**2`` of an array is ``x * x`` in numpy (its fast path for the exponent 2), written so here;
- no ``fastmath`` (no reassociation, no fused multiply-add), numpy's error model (x/0 is ±inf or
  NaN, not an exception) and numpy's NaN rules for every reduction (NaN propagates through
  ``min``/``max``, ``argmax``/``argmin`` pick the first NaN; ``np.minimum(a, b)`` is ``b`` on a
  tie; accumulations run left to right; the verifier's own comparisons across its blocks of
  pieces are Python's, reproduced with the same block size).

numba is optional (the ``compiled`` extra, part of ``testbed``): without it :func:`scan_dense`
returns None and the verifier runs its numpy path, with the same results. The environment variable
``TSA_TOPP_COMPILED`` (:data:`ENV`) chooses when the kernel runs:

- ``auto`` (the default): once the process has judged :data:`START_SAMPLES` samples with numpy.
  numba costs a process ~0.8 s before its first compiled call, even when the kernels come from
  numba's cache (its import, ~0.5 s, and its initialization, ~0.35 s, on a loaded 2-core machine),
  as much as ~600 verifications save; so a one-off ``tsa-topp plan`` does not pay it,
  and a report, a sweep or a test session pays it once and then runs at the kernel's speed;
- ``always``: from the first call (MissingDependencyError without numba); ``never``: numpy only.

The kernels are compiled on their first use on a machine (~7 s of CPU) and cached on disk by numba
(``cache=True``: in ``__pycache__`` next to its module, or in numba's per-user cache directory when
the install is read-only, as the testbed's compiled loop); where no cache directory is usable the
verifier keeps its numpy path.
"""
from __future__ import annotations

import contextlib
import functools
import importlib
import os
from typing import Any, Iterator, NamedTuple

import numpy as np

from .errors import InvalidParameterError, MissingDependencyError
from .params import TSAParams

__all__ = ["ENV", "MODES", "START_SAMPLES", "QUANTITIES", "DenseScan", "Status", "available", "mode", "using",
           "status", "reset", "kernels_for", "running", "model_constants", "scan_dense"]

#: The environment variable that chooses when the kernel runs (one of :data:`MODES`).
ENV = "TSA_TOPP_COMPILED"
MODES = ("auto", "always", "never")
#: In ``auto`` mode, the samples a process judges with numpy before it starts the kernel: about the
#: numpy time of numba's start-up (500 verifications at the default 20,000 samples, ~1 s).
START_SAMPLES = 10_000_000

#: The model quantities the kernel can judge, in the order of :class:`~tsa_topp.model.MotorState`.
QUANTITIES = ("theta", "theta_dot", "theta_ddot", "tension", "torque")

_state: dict[str, Any] = {"kernel": None, "tried": False, "forced": [], "numpy_samples": 0, "scans": 0,
                          "env": (None, "auto")}


class Status(NamedTuple):
    """This process's use of the kernel (:func:`status`).

    Attributes
    ----------
    mode : str — :func:`mode`; loaded : bool — the kernel is imported (numba's start-up paid)
    numpy_samples : int — samples the ``auto`` mode has left to numpy so far (it stops counting at
        :data:`START_SAMPLES`); compiled_scans : int — :func:`scan_dense` calls the kernel ran
    """

    mode: str
    loaded: bool
    numpy_samples: int
    compiled_scans: int


def status() -> Status:
    """Which path this process's verifications take, and how many took the kernel."""
    return Status(mode(), _state["kernel"] is not None, _state["numpy_samples"], _state["scans"])


def reset() -> None:
    """Start over as a fresh process: no sample counted, the kernel to be imported again on its
    next use (numba itself stays imported), no scan counted."""
    _state.update(kernel=None, tried=False, numpy_samples=0, scans=0)


class DenseScan(NamedTuple):
    """What :func:`tsa_topp.verify.verify` keeps of its dense samples, and of the pieces' ends.

    Attributes
    ----------
    worst : dict[str, tuple[float, float, float, float]] — per check name, (ratio, signed worst
        value, t [s], X [m]) of the first worst sample in time order (NaN is the worst)
    reach : dict[str, float] — per check name, the worst over the pieces of (a piece's sampled worst
        ± its curvature bound max|Δ²| / 8), over the limit
    min_along : float — min sgn(Δ)·Ẋ over the samples [m/s]
    jerk_peak : float — max |X⃛| over the samples [m/s³]
    start, end : tuple of 3 floats — X [m], Ẋ [m/s], Ẍ [m/s²] at the start of the first piece and
        at the end of the last
    accel_jump_max : float — the largest |Ẍ| jump across a break [m/s²] (0 for one piece)
    """

    worst: dict
    reach: dict
    min_along: float
    jerk_peak: float
    start: tuple
    end: tuple
    accel_jump_max: float


def model_constants(p: TSAParams, direction: float) -> np.ndarray:
    """The scalar constants of :func:`tsa_topp.model.motor_state`, each computed with the very
    expression (on Python scalars) the model evaluates when its X, Ẋ, Ẍ are arrays.

    Returns
    -------
    ndarray, shape (17,) — L, r, 2L, r L², L², r², 2 L², L³, K_r*, K_L*, k_L (0: no load spring),
    m g (the whole load F_L without a load spring), X_L, m, b_X, F_c·d, I, b_θ, τ_c·d
    """
    L, r = p.length, p.radius
    load0 = p.mass * p.gravity  # model.load_force: the constant part first, as its sum runs
    return np.array([
        L, r, 2.0 * p.length, p.radius * p.length**2,        # model._helix, model._jacobian_dx
        L**2, r**2, 2.0 * L**2, L**3, p.k_radial, p.k_axial,  # model.compliance_dtheta_of
        p.load_stiffness, load0, p.load_free_contraction,     # model.load_force
        p.mass, p.payload_viscous, p.payload_coulomb * direction,  # model.tension_of
        p.inertia, p.motor_viscous, p.motor_coulomb * direction,   # model.torque_of
    ], dtype=float)


def available() -> bool:
    """Whether the compiled kernel can run in this process (numba importable, a cache usable).
    Imports numba: a second's start-up (module docstring)."""
    return _kernel() is not None


def mode() -> str:
    """The mode in force: the innermost :func:`using`, else :data:`ENV`, else ``auto``."""
    if _state["forced"]:
        return _state["forced"][-1]
    raw = os.environ.get(ENV)
    if raw == _state["env"][0]:  # the last value read, parsed (a plan asks several times)
        return _state["env"][1]
    value = (raw or "auto").strip().lower() or "auto"
    if value not in MODES:
        raise InvalidParameterError(f"{ENV} = {value!r} must be one of {', '.join(MODES)}")
    _state["env"] = (raw, value)
    return value


@contextlib.contextmanager
def using(which: str) -> Iterator[None]:
    """Within this block the mode is ``which`` (one of :data:`MODES`): ``never`` runs the numpy
    paths, ``always`` the kernels (to compare the two, and to time them). Process-wide, not per
    thread."""
    if which not in MODES:
        raise InvalidParameterError(f"compiled mode = {which!r} must be one of {', '.join(MODES)}")
    _state["forced"].append(which)
    try:
        yield
    finally:
        _state["forced"].pop()


def scan_dense(p: TSAParams, direction: float, breaks: np.ndarray, coeffs: np.ndarray, frac: np.ndarray,
               cols: int, judged: list[tuple[str, str, bool, float]]) -> DenseScan | None:
    """The verifier's pass over its dense samples and the pieces' ends, compiled; None where it
    cannot run (numba missing or switched off, a quantity it does not know), and the caller runs
    its numpy path.

    Parameters
    ----------
    p : TSAParams; direction : float — the friction sign ±1 of the move
    breaks : ndarray, shape (n+1,) [s]
    coeffs : ndarray, shape (deg+1, n) — the coefficients of X (highest power first, one column per
        piece); the kernel derives those of Ẋ, Ẍ, X⃛ as the verifier does
    frac : ndarray, shape (m,) — the samples' positions in each piece, 0 … 1
    cols : int — pieces per block of the numpy path (its reductions across blocks are Python's)
    judged : list of (name, quantity, upper, limit) — a check's name, the :data:`QUANTITIES` entry
        it judges, whether its worst is the largest |value| (True) or the smallest value, its limit

    Returns
    -------
    DenseScan or None
    """
    if any(q not in QUANTITIES for _, q, _, _ in judged):
        return None
    kernel = kernels_for((breaks.size - 1) * frac.size)
    if kernel is None:
        return None
    which, upper, limits = _check_arrays(tuple(judged))
    _state["scans"] += 1
    # as a tuple of its rows: the kernel is compiled for their number (the degree), its Horner
    # loops then unroll inside its loop over the pieces
    out, scalars = kernel.dense_scan(
        tuple(np.ascontiguousarray(coeffs, dtype=float)), np.ascontiguousarray(breaks, dtype=float),
        np.array(frac, dtype=float), int(cols), model_constants(p, direction), direction > 0, which, upper, limits)
    rows, (min_along, jerk_peak, *ends, jump) = out.tolist(), scalars.tolist()
    return DenseScan({name: tuple(row[:4]) for (name, *_), row in zip(judged, rows)},
                     {name: row[4] for (name, *_), row in zip(judged, rows)}, min_along, jerk_peak,
                     tuple(ends[:3]), tuple(ends[3:]), jump)


@functools.lru_cache(maxsize=64)
def _check_arrays(judged: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The kernel's arrays of :func:`scan_dense`'s checks: their quantities' numbers, whether each
    is an upper bound, their limits (made once per checks; the kernel only reads them)."""
    return (np.array([QUANTITIES.index(q) for _, q, _, _ in judged], dtype=np.int64),
            np.array([u for _, _, u, _ in judged], dtype=np.bool_), np.array([lim for *_, lim in judged], dtype=float))


def kernels_for(numpy_samples: int):
    """The kernels' module (:mod:`tsa_topp.kernels`) for a pass that would judge ``numpy_samples``
    verifier samples' worth of numpy work, or None where it runs with numpy: in ``never`` mode,
    without numba (MissingDependencyError in ``always`` mode), and in ``auto`` mode until the
    process has left :data:`START_SAMPLES` of that work to numpy (counted here). One rule for
    every compiled pass (the verifier's, the online check's)."""
    how = mode()
    if how == "never":
        return None
    if how == "auto" and _state["kernel"] is None and _state["numpy_samples"] < START_SAMPLES:
        _state["numpy_samples"] += numpy_samples
        return None
    kernel = _kernel()
    if kernel is None and how == "always":
        raise MissingDependencyError(f"{ENV} = always needs the numba package (and a usable cache "
                                     "directory): pip install 'tsa-topp[compiled]'")
    return kernel


def running():
    """The module of compiled kernels (:mod:`tsa_topp.kernels`) when this process runs them now, else
    None: in ``always`` mode (imported on first use), in ``auto`` mode once :func:`scan_dense` has
    started them (the phase plane's :class:`~tsa_topp.constraints.SddEnd` follows the verifier:
    it does not pay numba's start-up on its own)."""
    how = mode()
    if how == "never" or (how == "auto" and _state["kernel"] is None):
        return None
    return _kernel()


def _kernel():
    """The kernels' module, imported on first use; None without numba or a usable cache."""
    if not _state["tried"]:
        _state["tried"] = True
        try:
            kernels = importlib.import_module(".kernels", __package__)
        except ImportError:  # a core install: the numpy path
            return None
        except RuntimeError as exc:  # numba found no cache directory it can write
            if "cannot cache" not in str(exc):
                raise
            return None
        _state["kernel"] = kernels
    return _state["kernel"]
