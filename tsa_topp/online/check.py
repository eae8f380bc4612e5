"""The online planner's feasibility check of a blended time-scaling, and its time dilation.

Sampled check
-------------
The blend X(t) = X_i + Δ s(t/T) is cubic on each of N pieces. On every piece the check samples m
points including both ends (as :meth:`~tsa_topp.Trajectory.dense` does, with m fixed instead of
≥ 20,000 in all; a piece's first sample is the previous piece's last: N (m − 1) + 1 in all) and
evaluates the full model there (:func:`~tsa_topp.model.motor_state`, the function
:func:`~tsa_topp.verify` uses). Each judged ratio r(t) — τ/τ_n (both signs), sgn(Δ) θ̇/θ̇_n,
T/T_min — is smooth inside a piece, and between two samples δ apart it exceeds the larger of them
by at most δ²/8 · max |r̈| (the error of linear interpolation). The second differences of
consecutive samples are r̈ δ² at some point of each window, so the check bounds the excess by
κ/8 · max |Δ²r| over the windows inside a piece (r̈ jumps at a break, with the jerk),
κ = :data:`CURVATURE_FACTOR`, and passes only where the worst sample *plus that bound* keeps the
limit. The exported C makes the same pass (tsa_topp/online/c/online.c.in, ``check``). The guarantee assumes r̈ does not vary by more than
a factor κ within two sample spacings; it is not proved, it is tested against the dense verify
(tests/tsa_topp/test_online.py: every plan the check passes, the dense verify passes, including
durations at the feasibility edge) and the soak judges every online plan with the dense verify.

Dilation
--------
Running the same path slower, t → t/λ (duration T/λ), scales ṡ by λ and s̈ by λ² at every s. The
judged quantities are, at fixed X, polynomials in (Ẋ, Ẍ) (docs/model.md (Q)): the speed θ̇ = Ẋ/J
scales by λ; the tension T − T_static = λ² m Ẍ₀ + λ b_X Ẋ₀; the torque is a quartic in λ whose
constant term is the static holding torque. As λ → 0 every one of them tends to its static value,
so where the static values keep the limits strictly along the whole path (the resting tension and
a holding torque below τ_n, which grows with X, so the ends decide) a small enough λ restores
feasibility. It is *not* monotone in λ in general (a releasing move's tension: λ² m Ẍ₀ with Ẍ₀ > 0
braking against λ b_X Ẋ₀ < 0 can dip below its λ = 1 value for λ < 1), so each candidate duration
is checked exactly, never inferred from another.

Rest to rest and monotone
-------------------------
A convex combination of monotone rest-to-rest time-scalings is one, but the planner does not take
that on trust (the nodes come from disk): :func:`rest_to_rest_problems` checks the pieces
themselves — s and ṡ at both ends, their continuity across the breaks, ṡ ≥ 0 on every piece (the
exact minimum of a quadratic) — in :func:`~tsa_topp.verify`'s own tolerances, in O(N).
"""
from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from .. import compiled, model
from ..transition import Transition
from ..verify import POSITION_TOL, VELOCITY_TOL

__all__ = ["CURVATURE_FACTOR", "SAMPLES_PER_PIECE", "NUMPY_WORK_PER_SAMPLE", "SampledCheck", "CheckResult",
           "rest_to_rest_problems", "rest_to_rest_errors", "REST_ERRORS"]

#: κ: the bound on the excess between samples is κ/8 times the largest second difference
CURVATURE_FACTOR = 2.0
#: m: samples per piece, both ends included (N (m − 1) + 1 = 301 samples at N = 100). 4, not 8:
#: the check's cost is its samples (a microcontroller's plan is ~all check), and measured 2026-12
#: on 300 random moves of the default atlas (bench_online.py's, seed 14) every plan at m = 4 passes
#: the dense verify, as at m = 8, with t_f 4e-5 longer at the median (5.4e-3 at most)
SAMPLES_PER_PIECE = 4


@functools.lru_cache(maxsize=8)
def _sigma(intervals: int, m: int) -> np.ndarray:
    """The m sample points σ ∈ [0, 1/N] of a cubic piece, both ends included."""
    return np.linspace(0.0, 1.0 / intervals, m)


#: numpy work a check's sample stands for, in verifier samples (:func:`tsa_topp.compiled.kernels_for`):
#: a plan's numpy check costs ~1 µs per sample against ~0.08 µs per sample of a dense verify (its
#: arrays are ~70 times shorter, so numpy's own cost per call dominates)
NUMPY_WORK_PER_SAMPLE = 12

@dataclass(frozen=True)
class CheckResult:
    """One duration judged by the sampled check.

    Attributes
    ----------
    passed : bool
    bounds : dict[str, float] — per constraint, the worst sampled ratio with the between-sample
        bound added ("torque" max |τ|/τ_n, "speed" max |θ̇|/θ̇_n ≤ 1 to pass; "tension" min T/T_min ≥ 1)
    torque_worst : tuple[float, float] — (signed τ/τ_n, X [m]) at the sample of the largest |τ|
    """

    passed: bool
    bounds: dict
    torque_worst: tuple = (0.0, 0.0)


class SampledCheck:
    """The sampled check of one transition's blended time-scaling at any duration.

    The samples' X-only model terms (:func:`~tsa_topp.model.path_terms`: the square root and most
    divisions) are evaluated once, here; each duration then evaluates only
    :func:`~tsa_topp.model.motor_state_from` — the same operations as ``motor_state``, so the
    values are those of the full model bit for bit.

    Parameters
    ----------
    transition : Transition
    coeffs : ndarray, shape (4, N) — the normalized time-scaling (:class:`~tsa_topp.online.atlas.Blend`)
    samples_per_piece : int, optional — m ≥ 3 (default :data:`SAMPLES_PER_PIECE`)
    """

    def __init__(self, transition: Transition, coeffs: np.ndarray, samples_per_piece: int | None = None):
        self._m = m = SAMPLES_PER_PIECE if samples_per_piece is None else samples_per_piece
        self.transition = tr = transition
        self._direction = tr.direction
        N = coeffs.shape[1]
        sig = _sigma(N, m)
        n = N * (m - 1) + 1
        self._kernels = compiled.kernels_for(NUMPY_WORK_PER_SAMPLE * n)
        if self._kernels is not None:
            rows = np.empty((8, n))  # its rows by index: cheaper than unpacking the array's iterator
            self._X, self._v, self._a, theta, J, dJ, dC, load = (rows[0], rows[1], rows[2], rows[3], rows[4],
                                                                 rows[5], rows[6], rows[7])
            self._constants = compiled.model_constants(tr.params, self._direction)
            self._kernels.check_samples(np.ascontiguousarray(coeffs, dtype=float), tr.start, tr.delta, sig,
                                        self._constants, self._X, self._v, self._a, theta, J, dJ, dC, load)
            self._terms, self._load = model.PathTerms(theta, J, dJ, dC, load), load
        else:
            self._numpy_samples(coeffs, sig)
        lim = tr.limits
        self._limits = np.array([lim.max_torque, lim.max_speed, lim.min_tension])
        self._out = np.empty(7)  # the compiled pass's extremes, reused: each call takes them as floats

    @property
    def samples(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(X [m], Ẋ T [m], Ẍ T² [m]) at the samples in time order, shape (N (m − 1) + 1,) each."""
        return self._X, self._v, self._a

    @property
    def path_terms(self) -> model.PathTerms:
        """:func:`~tsa_topp.model.path_terms` of the samples (F_L as an array, one per sample)."""
        t = self._terms
        return model.PathTerms(t.theta, t.J, t.dJ_dX, t.dC_dtheta, self._load)

    def _numpy_samples(self, coeffs: np.ndarray, sig: np.ndarray) -> None:
        """X, Ẋ T, Ẍ T² in time order, N (m − 1) + 1 of them (a piece's first sample is the last of
        the one before: the time-scaling is C2, the same state; taken once, from the earlier piece),
        each piece by Horner's rule (no BLAS: the same bits on every machine), then their path terms."""
        tr, d = self.transition, self.transition.delta
        c3, c2, c1, c0 = (coeffs[r][:, None] for r in range(4))  # (N, 1) each: σ³ … σ⁰

        def flat(values: np.ndarray) -> np.ndarray:
            return np.concatenate([values[:1, 0], values[:, 1:].ravel()])
        self._X = flat(tr.start + d * (((c3 * sig + c2) * sig + c1) * sig + c0))
        self._v = flat(d * ((3.0 * c3 * sig + 2.0 * c2) * sig + c1))
        self._a = flat(d * (6.0 * c3 * sig + 2.0 * c2))
        self._terms = model.path_terms(tr.params, self._X)
        self._load = np.broadcast_to(np.asarray(self._terms.load, dtype=float), self._X.shape)

    def __call__(self, duration: float) -> CheckResult:
        """Judge the time-scaling run in ``duration`` [s]."""
        if self._kernels is None:
            return self._numpy_pass(duration)
        out, terms = self._out, self._terms
        i_hi, i_lo, finite = self._kernels.check_pass(self._v, self._a, terms.J, terms.dJ_dX, terms.dC_dtheta,
                                                      self._load, duration, duration**2, self._direction,
                                                      self._constants, self._limits, self._m, out)
        if not finite:  # numpy's NaN rules, not the loop's
            return self._numpy_pass(duration)
        tau_hi, tau_lo, spd_hi, ten_lo, d2_tau, d2_spd, d2_ten = out.tolist()
        k = CURVATURE_FACTOR / 8.0
        torque, speed, tension = max(tau_hi, -tau_lo) + k * d2_tau, spd_hi + k * d2_spd, ten_lo - k * d2_ten
        i, worst = (i_hi, tau_hi) if tau_hi >= -tau_lo else (i_lo, tau_lo)
        return CheckResult(torque <= 1.0 and speed <= 1.0 and tension >= 1.0,
                           {"torque": torque, "speed": speed, "tension": tension}, (worst, self._X.item(i)))

    def _numpy_pass(self, duration: float) -> CheckResult:
        """The pass in numpy: the reference the compiled pass (:func:`tsa_topp.kernels.check_pass`)
        equals, and its stand-in without the kernels or where a ratio is not finite."""
        tr, m = self.transition, self._m
        st = model.motor_state_from(tr.params, self._terms, self._v / duration, self._a / duration**2, tr.direction)
        r = np.empty((3, self._X.size))  # τ/τ_n, sgn(Δ) θ̇/θ̇_n, T/T_min: one array, one call per reduction
        r[0], r[2] = st.torque, st.tension
        np.multiply(tr.direction, st.theta_dot, out=r[1])
        r /= self._limits[:, None]
        # the samples of each piece, both ends, as a view (3, N, m): a piece's windows are then the
        # inner ones (a window centred on a break is left out: r̈ jumps there with the jerk)
        step = r.strides[1]
        w = np.lib.stride_tricks.as_strided(r, (3, (r.shape[1] - 1) // (m - 1), m), (r.strides[0], (m - 1) * step, step),
                                            writeable=False)
        d2 = w[:, :, 2:] - 2.0 * w[:, :, 1:-1]
        d2 += w[:, :, :-2]
        excess = CURVATURE_FACTOR / 8.0 * np.abs(d2, out=d2).max(axis=(1, 2))
        hi, lo = r.max(axis=1), r.min(axis=1)
        tau_hi, tau_lo = float(hi[0]), float(lo[0])
        bounds = {"torque": max(tau_hi, -tau_lo) + float(excess[0]),
                  "speed": float(hi[1]) + float(excess[1]),
                  "tension": float(lo[2]) - float(excess[2])}
        ok = bounds["torque"] <= 1.0 and bounds["speed"] <= 1.0 and bounds["tension"] >= 1.0
        # the sample of the largest |τ|: the first largest τ unless −τ's smallest exceeds it (as the C)
        i = int(np.argmax(r[0])) if tau_hi >= -tau_lo else int(np.argmin(r[0]))
        finite = math.isfinite(bounds["torque"] + bounds["speed"] + bounds["tension"])
        return CheckResult(ok and finite, bounds, (float(r[0, i]), float(self._X[i])))


#: rest_to_rest_problems' seven errors in order: (key, tolerance, unit)
REST_ERRORS = (("start_position_m", POSITION_TOL, "m"), ("goal_position_m", POSITION_TOL, "m"),
               ("start_velocity_m_s", VELOCITY_TOL, "m/s"), ("goal_velocity_m_s", VELOCITY_TOL, "m/s"),
               ("position_jump_m", POSITION_TOL, "m"), ("velocity_jump_m_s", VELOCITY_TOL, "m/s"),
               ("reverse", VELOCITY_TOL, "m/s"))


_REST_TOLS = tuple(tol for _, tol, _ in REST_ERRORS)


def _is_scalar(x) -> bool:
    """np.ndim(x) == 0, a Python float's case without numpy's call."""
    return type(x) is float or np.ndim(x) == 0


def rest_to_rest_errors(coeffs: np.ndarray, delta, duration) -> tuple[np.ndarray, ...]:
    """The seven errors of :func:`rest_to_rest_problems` (:data:`REST_ERRORS`' order), each an
    array of the leading shape of ``coeffs`` (its parameters): the numpy reference of
    :func:`tsa_topp.kernels.rest_errors`."""
    h = 1.0 / coeffs.shape[-1]
    a, b, c, d = (coeffs[..., r, :] for r in range(4))
    s0, s1 = d, ((a * h + b) * h + c) * h + d
    v0, v1 = c, (3.0 * a * h + 2.0 * b) * h + c
    with np.errstate(divide="ignore", invalid="ignore"):
        vertex = -b / (3.0 * a)
        inner = np.where((a > 0.0) & (vertex > 0.0) & (vertex < h), c - b * b / (3.0 * a), np.inf)
    v_min = np.minimum(np.minimum(v0, v1), inner).min(axis=-1)
    pos = np.abs(np.asarray(delta, dtype=float))
    vel = pos / np.asarray(duration, dtype=float)
    s_jump = np.abs(s1[..., :-1] - s0[..., 1:]).max(axis=-1, initial=0.0)
    v_jump = np.abs(v1[..., :-1] - v0[..., 1:]).max(axis=-1, initial=0.0)
    return (pos * np.abs(s0[..., 0]), pos * np.abs(s1[..., -1] - 1.0), vel * np.abs(v0[..., 0]),
            vel * np.abs(v1[..., -1]), pos * s_jump, vel * v_jump, -vel * v_min)


def rest_to_rest_problems(coeffs: np.ndarray, delta, duration) -> tuple[str, ...]:
    """What keeps normalized time-scalings from being monotone rest-to-rest moves.

    Judged in :func:`~tsa_topp.verify`'s tolerances on the motion X = X_i + Δ s(t/T): the ends'
    position (:data:`~tsa_topp.verify.POSITION_TOL`) and velocity
    (:data:`~tsa_topp.verify.VELOCITY_TOL`), the jumps of X and Ẋ across the breaks (the same
    tolerances) and monotonicity (sgn(Δ) Ẋ ≥ −VELOCITY_TOL, from the exact minimum of each piece's
    quadratic ṡ). NaN fails every test.

    Parameters
    ----------
    coeffs : ndarray, shape (..., 4, N) — s(τ) on N equal pieces of τ = t/T, σ-local (as
        :class:`~tsa_topp.online.atlas.Blend`); leading axes are several time-scalings
    delta : float or ndarray (...) — their strokes Δ [m]
    duration : float or ndarray (...) — their durations T [s]

    Returns
    -------
    tuple[str, ...] — one message per test failed (by the worst time-scaling), empty when all pass
    """
    single = coeffs.ndim == 2 and _is_scalar(delta) and _is_scalar(duration)
    kernels = compiled.running() if single else None
    if kernels is not None:  # the planner's one blend: the same errors, compiled (tests/tsa_topp/online/test_check.py)
        errs = np.empty(7)
        kernels.rest_errors(np.ascontiguousarray(coeffs, dtype=float), float(delta), float(duration), errs)
        if all(e <= tol for e, tol in zip(errs.tolist(), _REST_TOLS)):
            return ()
    errors = tuple((key, err, tol, unit) for (key, tol, unit), err in
                   zip(REST_ERRORS, rest_to_rest_errors(coeffs, delta, duration)))
    if single:
        # one time-scaling (the planner's, on every blend): its errors are scalars, compared as
        # floats (numpy's reductions on each cost more than the whole test); NaN fails as below
        errors = tuple((key, float(err), tol, unit) for key, err, tol, unit in errors)
        if all(err <= tol for _, err, tol, _ in errors):
            return ()
    problems = []
    for key, err, tol, unit in errors:
        err = np.asarray(err, dtype=float)
        if not np.all(err <= tol):  # NaN fails
            worst = np.nan if np.any(np.isnan(err)) else float(err.max())
            problems.append(f"motion reverses: min sgn(Δ)·Ẋ = {-worst:.3g} m/s" if key == "reverse" else
                            f"{key} error {worst:.3g} {unit} exceeds {tol:g} {unit}")
    return tuple(problems)
