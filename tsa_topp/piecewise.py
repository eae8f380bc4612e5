"""Piecewise polynomials in time with named channels: the motion every device's trajectory is.

A :class:`PiecewiseMotion` holds the breaks of a rest-to-rest motion and, per channel, the local
coefficients of one piecewise polynomial on them (scipy's ``PPoly`` convention: on piece i,
y = Σ_k c[k, i] (t − t_i)^(deg−k)). A device's trajectory names its channels and derives its
model quantities from them: :class:`~tsa_topp.trajectory.Trajectory` has the payload contraction
X, :class:`~tsa_topp.pair.trajectory.PairTrajectory` the joint angle q and the free tension T₂.
:class:`PlannedMotion` adds the move it realizes and the planner's report. What is written once
here: the checks of the pieces, evaluation by Horner's rule with one-sided
values at the breaks, the values at the ends of every piece, the dense layout the verifiers
sample, fixed-rate sampling and the CSV export.

Outside [0, t_f] every channel holds its end value and its derivatives are 0 (the device rests).
"""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any, Iterator

import numpy as np

from .checks import require_instance, require_int
from .errors import InvalidParameterError
from .plan_info import PlanInfo

__all__ = ["PiecewiseMotion", "PlannedMotion", "derivative", "horner"]


def derivative(c: np.ndarray, order: int) -> np.ndarray:
    """Coefficients (shape (deg+1−order, n), at least (1, n)) of the ``order``-th time derivative of
    the pieces with coefficients ``c`` (shape (deg+1, n), highest power first)."""
    for _ in range(order):
        deg = c.shape[0] - 1
        if deg == 0:
            return np.zeros((1, c.shape[1]))
        c = c[:-1] * np.arange(deg, 0, -1)[:, None]
    return c


def horner(c: np.ndarray, tau: np.ndarray) -> np.ndarray:
    """Σ_k c[k] tau^(deg−k) by Horner's rule; the rows of c broadcast against tau (a constant
    polynomial keeps the shape of its row: the dense samples of a piecewise-constant Ẍ stay one
    value per piece until the model needs them)."""
    out = c[0]
    for row in c[1:]:
        out = out * tau + row
    return out


class PiecewiseMotion:
    """Channels of piecewise polynomials on the breaks of one motion, t ∈ [0, t_f].

    Parameters
    ----------
    breaks : ndarray, shape (n+1,) — piece boundaries [s], breaks[0] = 0, strictly increasing
    coeffs : ndarray, shape (deg_j+1, n) each — one per name of :attr:`CHANNELS`, in that order;
        stored as the attribute of that name

    A device's trajectory sets :attr:`CHANNELS` and :attr:`CSV_COLUMNS` and implements
    ``_samples(t, piece)`` (its model quantities at times ``t``, shape (M,), pieces ``piece``).
    """

    #: attribute names of the coefficient arrays; the first is the motion itself (:attr:`degree`)
    CHANNELS: tuple[str, ...] = ()
    #: CSV header (a unit in every name) and the samples' field of each column
    CSV_COLUMNS: tuple[tuple[str, str], ...] = ()

    def __init__(self, breaks, *coeffs):
        breaks = np.asarray(breaks, dtype=float)
        if breaks.ndim != 1 or breaks.size < 2:
            raise InvalidParameterError(f"{type(self).__name__} breaks must have shape (n+1,) with n >= 1; "
                                        f"got {breaks.shape}")
        n = breaks.size - 1
        if len(coeffs) != len(self.CHANNELS):
            raise InvalidParameterError(f"{type(self).__name__} takes {len(self.CHANNELS)} coefficient arrays "
                                        f"({', '.join(self.CHANNELS)}), got {len(coeffs)}")
        finite = True
        for name, c in zip(self.CHANNELS, coeffs):
            if type(c) is not np.ndarray or c.ndim != 2 or c.dtype != float:
                c = np.atleast_2d(np.asarray(c, dtype=float))
            if c.ndim != 2 or c.shape[1] != n:
                raise InvalidParameterError(f"{type(self).__name__} {name} must have shape (deg+1, {n}) for breaks "
                                            f"of shape {breaks.shape}; got {c.shape}")
            setattr(self, name, c)
            finite = finite and bool(np.isfinite(c).all())
        # strictly increasing from 0 to a finite end: every break is finite (NaN fails the order),
        # one test for both (the online planner builds a trajectory on every call)
        ordered = breaks[0] == 0.0 and math.isfinite(breaks[-1]) and bool(
            np.logical_and.reduce(np.greater(breaks[1:], breaks[:-1])))
        if not (finite and ordered):  # which refusal: the finite one first
            if not finite or not np.isfinite(breaks).all():
                raise InvalidParameterError(f"{type(self).__name__} breaks and coefficients must be finite")
            raise InvalidParameterError(f"{type(self).__name__} breaks must start at 0 and increase strictly "
                                        f"(first {breaks[0]})")
        self.breaks = breaks

    @property
    def duration(self) -> float:
        """Motion time t_f [s]."""
        return float(self.breaks[-1])

    @property
    def degree(self) -> int:
        """Polynomial degree of the motion's pieces (the first channel)."""
        return getattr(self, self.CHANNELS[0]).shape[0] - 1

    # --- evaluation -------------------------------------------------------------------------
    def locate(self, t, piece=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Times ``t`` as an array (shape (M,)), the piece of each (``piece`` if given: one-sided
        values at breaks) and the local time in it [s] (clipped to [0, t_f])."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        tc = np.clip(t, 0.0, self.duration)
        if piece is None:
            piece = np.clip(np.searchsorted(self.breaks, tc, side="right") - 1, 0, self.breaks.size - 2)
        return t, piece, tc - self.breaks[piece]

    def values(self, channel: str, t, piece=None, orders=(0, 1, 2, 3)) -> tuple[np.ndarray, ...]:
        """The time derivatives ``orders`` of one channel at times ``t`` (shape (M,) each): outside
        [0, t_f] the value is held at the nearer end and every derivative is 0."""
        t, piece, tau = self.locate(t, piece)
        c = getattr(self, channel)
        outside = (t < 0.0) | (t > self.duration)
        out = (horner(derivative(c, k)[:, piece], tau) for k in orders)
        return tuple(v if k == 0 else np.where(outside, 0.0, v) for k, v in zip(orders, out))

    def piece_ends(self, order: int, channel: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The ``order``-th derivative of a channel (default the motion) at the start and at the end
        of every piece, each shape (n,): the one-sided values at the breaks, from the coefficients."""
        c = derivative(getattr(self, channel or self.CHANNELS[0]), order)
        return c[-1].copy(), horner(c, np.diff(self.breaks))

    def dense_layout(self, min_samples: int = 20000, per_piece: int = 5,
                     block: int | None = None) -> Iterator[tuple[slice, np.ndarray, np.ndarray]]:
        """The dense samples' times: every piece from its left to its right end, m ≥ ``per_piece``
        samples each and ≥ ``min_samples`` in all, in consecutive blocks of whole pieces of about
        ``block`` samples (all pieces in one with None). Yields (pieces, t, tau): the block's
        pieces, times [s] and local times [s], shape (pieces, m), one row per piece (kept inside
        its piece, so that every sample is that piece's value)."""
        require_int("min_samples", min_samples, 1)
        require_int("per_piece", per_piece, 2)
        n = self.breaks.size - 1
        m = max(per_piece, 2, int(np.ceil(min_samples / n)))
        rows = n if block is None else max(1, require_int("block", block, 1) // m)
        frac = np.linspace(0.0, 1.0, m)
        for first in range(0, n, rows):
            pieces = slice(first, min(first + rows, n))
            start, end = self.breaks[:-1][pieces, np.newaxis], self.breaks[1:][pieces, np.newaxis]
            t = np.minimum(start + frac * (end - start), end)
            yield pieces, t, t - start

    def path(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Path parameter s = (y − y_i)/Δ of the motion y (the first channel) along its move
        ``self.transition`` (start y_i, stroke Δ), and ṡ, s̈, at times ``t``."""
        y, yd, ydd, _ = self.values(self.CHANNELS[0], t)
        tr = self.transition
        return (y - tr.start) / tr.delta, yd / tr.delta, ydd / tr.delta

    @staticmethod
    def path_coeffs(transition, s_coeffs) -> np.ndarray:
        """The motion's coefficients y = y_i + Δ s from those of the path parameter s(t) (shape
        (deg+1, n)) along ``transition`` (start y_i, stroke Δ)."""
        c = np.asarray(s_coeffs, dtype=float) * transition.delta  # a new array: s_coeffs is not written
        c[-1] += transition.start
        return c

    def _samples(self, t: np.ndarray, piece=None) -> Any:  # pragma: no cover - each device's
        raise NotImplementedError

    def evaluate(self, t):
        """States and model quantities at times ``t`` [s] (array_like, shape (M,)); outside
        [0, t_f] at rest at the nearer end. Non-finite times are refused."""
        who = type(self).__name__
        try:
            t = np.atleast_1d(np.asarray(t, dtype=float))
        except (TypeError, ValueError):
            raise InvalidParameterError(f"{who}.evaluate: times must be numbers [s], got {t!r}") from None
        if not np.all(np.isfinite(t)):
            raise InvalidParameterError(f"{who}.evaluate: times must be finite [s]")
        return self._samples(t)

    def sample(self, rate_hz: float = 1000.0):
        """Samples at a fixed rate from t = 0, with the last sample at or after t_f (at rest).

        Parameters
        ----------
        rate_hz : float — sample rate [Hz]; 1 kHz is the firmware loop rate.
        """
        if isinstance(rate_hz, bool) or not isinstance(rate_hz, (int, float, np.integer, np.floating)) \
                or not (np.isfinite(rate_hz) and rate_hz > 0):
            raise InvalidParameterError(f"sample rate = {rate_hz} Hz must be > 0")
        n = int(np.ceil(self.duration * rate_hz - 1e-9)) + 1
        return self._samples(np.arange(n) / rate_hz)

    # --- export -----------------------------------------------------------------------------
    def to_csv(self, path: str | Path, rate_hz: float = 1000.0) -> int:
        """Write fixed-rate samples (:attr:`CSV_COLUMNS`, a unit in every header).

        Returns
        -------
        int — number of rows written.
        """
        smp = self.sample(rate_hz)
        cols = [getattr(smp, field) for _, field in self.CSV_COLUMNS]
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([header for header, _ in self.CSV_COLUMNS])
            for row in zip(*cols):
                w.writerow([f"{v:.9g}" for v in row])
        return smp.t.size


class PlannedMotion(PiecewiseMotion):
    """A :class:`PiecewiseMotion` that realizes a move, with the planner's report: the base of every
    device's trajectory.

    Parameters
    ----------
    transition : MOVE — the move this motion realizes (start y_i, goal, stroke Δ in the motion's unit)
    breaks, coeffs : as for :class:`PiecewiseMotion`
    info : PlanInfo, optional — the planner's report (None: not planned)
    warm_start : optional — what a later solve of the same planner can start from (an OCP's
        :class:`~tsa_topp.ocp.OCPSolution`); None for the other planners

    A device's trajectory also sets :attr:`MOVE` and :meth:`point_text`.
    """

    #: the type of the move (checked on construction)
    MOVE: type = object

    def __init__(self, transition, breaks, *coeffs, info: PlanInfo | None = None, warm_start: Any = None):
        if not isinstance(transition, self.MOVE):
            require_instance(f"{type(self).__name__}.transition", transition, self.MOVE)
        super().__init__(breaks, *coeffs)
        self.transition = transition
        if info is not None and not isinstance(info, PlanInfo):
            require_instance(f"{type(self).__name__}.info", info, PlanInfo)
        self.info: PlanInfo | None = info
        self.warm_start: Any = warm_start

    @staticmethod
    def point_text(y: float) -> str:
        """A point of the motion (an end of its move) as the repr prints it, in its unit."""
        return f"{y:.4g}"

    def __repr__(self) -> str:
        tr = self.transition
        return (f"{type(self).__name__}({'?' if self.info is None else self.info.method}, "
                f"{self.point_text(tr.start)} -> {self.point_text(tr.goal)}, t_f = {self.duration * 1e3:.4g} ms, "
                f"{self.breaks.size - 1} pieces)")

    @classmethod
    def from_path_pieces(cls, transition, breaks, s_coeffs, *coeffs, info: PlanInfo | None = None):
        """Build from pieces of the path parameter s(t) (the motion y = y_i + Δ s, :meth:`path_coeffs`)
        and the other channels' pieces ``coeffs``."""
        return cls(transition, breaks, cls.path_coeffs(transition, s_coeffs), *coeffs, info=info)
