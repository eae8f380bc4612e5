r"""The identification experiments a user runs on the rig as it is (docs/identification.md §1).

One plan, :func:`excitation`, made of rest-to-rest minimum-jerk moves (E11 with the quintic
s = 10τ³ − 15τ⁴ + 6τ⁵), each monotone and each judged by :func:`tsa_topp.verify` against limits
backed off for the identification:

- **quasi-static sweeps** — the whole range up and back down, slowly (:attr:`ExcitationSpec.sweep_s`
  each): θ ↔ X over the range (L, r), the stretch under the two friction signs (K_r*, K_L* at the
  resting load), the holding torque's friction hysteresis (τ_c, F_c, m);
- **fast moves** — between levels drawn at random (seeded) over the range, each as short as its
  quintic may be under ``torque_fraction`` of the torque bound, the speed bound and a tension
  floor of ``tension_fraction`` × m g (so nothing goes slack, also on a device some tens of percent
  off the guess), followed by a short rest: the inertia, the viscous friction, the string's
  stretch under tension swings at every twist, its damping.

Why moves and not a multisine: every move is monotone, so each body slides one way through it and
its Coulomb friction has one sign (a multisine about an operating point reverses at every period
and spends its time near zero speed, where stiction makes friction unknown); every move is a plan
the project's verifier judges as it judges any plan; the random levels and durations spread the
excitation over the range and over frequencies up to ~1/(shortest move).

The plan is written as one CSV in the project's format (the columns of
:meth:`tsa_topp.Trajectory.to_csv`, 1 kHz, time running on through moves and rests);
:func:`read_plan` reads such a CSV (or a single ``plan --export``) back as the moves and rests to
track.
"""
from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from tsa_topp import (InfeasibleTransitionError, InvalidParameterError, Limits, PlanInfo, Trajectory, TSAParams,
                      TSAToppError, Transition, VerificationReport, model, verify)
from tsa_topp.checks import require_int, require_number

__all__ = ["ExcitationSpec", "Excitation", "excitation", "read_plan", "PLAN_COLUMNS", "RATE_HZ", "quintic"]

#: the columns of the project's plan CSV (:meth:`tsa_topp.Trajectory.to_csv`)
PLAN_COLUMNS = ("t_s", "X_m", "Xd_m_s", "Xdd_m_s2", "theta_rad", "theta_dot_rad_s", "torque_Nm", "tension_N")
RATE_HZ = 1000.0


def quintic(transition: Transition, duration: float) -> Trajectory:
    """The minimum-jerk move of :meth:`tsa_topp.Trajectory.min_jerk` [s]."""
    return Trajectory.min_jerk(transition, duration, "min-jerk (excitation)")


@dataclass(frozen=True)
class ExcitationSpec:
    """What :func:`excitation` plans.

    Parameters
    ----------
    duration : float — total length of the plan [s] (sweeps, moves and rests)
    seed : int — seed of the fast moves' levels
    low, high : float — the range swept, as fractions of the string length L (default 1 %–15 %:
        a device whose radius is 30 % above the guess contracts 1.7× as far for the same twist)
    sweep_s : float — duration of each quasi-static sweep (up, then down) [s]
    torque_fraction : float — fast moves keep |τ| ≤ this × the torque bound (and |θ̇| ≤ this × the
        speed bound) of the guess
    tension_fraction : float — fast moves keep T ≥ this × m g of the guess (and ≥ T_min)
    rest_s : float — rest after each fast move [s]
    min_stroke : float — shortest fast move, as a fraction of L
    """

    duration: float = 60.0
    seed: int = 0
    low: float = 0.01
    high: float = 0.15
    sweep_s: float = 8.0
    torque_fraction: float = 0.6
    tension_fraction: float = 0.6
    rest_s: float = 0.15
    min_stroke: float = 0.02

    def __post_init__(self) -> None:
        require_number("duration", self.duration, 0.0, strict=True, unit="s")
        require_int("seed", self.seed, 0)
        require_number("ExcitationSpec.sweep_s", self.sweep_s, 0.0, strict=True, unit="s")
        require_number("ExcitationSpec.rest_s", self.rest_s, 0.0, unit="s")
        for name in ("low", "high", "torque_fraction", "tension_fraction", "min_stroke"):
            v = require_number(f"ExcitationSpec.{name}", getattr(self, name), 0.0, strict=True)
            if v >= 1.0:
                raise InvalidParameterError(f"ExcitationSpec.{name} = {v:g} must be < 1")
        if not self.low < self.high <= 0.3:
            raise InvalidParameterError(f"ExcitationSpec range [{self.low:g}, {self.high:g}] L must have "
                                        "low < high <= 0.3 (the operating range)")
        if self.min_stroke >= self.high - self.low:
            raise InvalidParameterError(f"ExcitationSpec.min_stroke = {self.min_stroke:g} L must be below the "
                                        f"range {self.high - self.low:g} L")
        if self.duration < 2.0 * self.sweep_s + 1.0:
            raise InvalidParameterError(f"duration = {self.duration:g} s must be at least the two sweeps "
                                        f"(2 x {self.sweep_s:g} s) and 1 s of fast moves")


@dataclass(frozen=True, eq=False)
class Excitation:
    """The excitation plan: moves, each followed by a rest, with their verify reports.

    Attributes
    ----------
    moves : tuple of Trajectory; rests : tuple of float — rest after each move [s]; kinds : tuple
    of str — "sweep" or "fast" per move; reports : tuple of VerificationReport — each move against
    the limits it was planned under; params : TSAParams — the guess it was planned on; limits : Limits
    spec : ExcitationSpec
    """

    moves: tuple[Trajectory, ...]
    rests: tuple[float, ...]
    kinds: tuple[str, ...]
    reports: tuple[VerificationReport, ...]
    params: TSAParams
    limits: Limits
    spec: ExcitationSpec

    @property
    def duration(self) -> float:
        """Moves and rests [s]."""
        return float(sum(m.duration for m in self.moves) + sum(self.rests))

    @property
    def feasible(self) -> bool:
        return all(r.feasible for r in self.reports)

    def worst(self) -> dict[str, float]:
        """Worst ratio of each constraint over the moves (torque, speed: of the bound; tension: of T_min)."""
        return {"torque": max(r.checks["torque"].ratio for r in self.reports),
                "speed": max(r.checks["speed"].ratio for r in self.reports),
                "tension": min(r.checks["tension"].ratio for r in self.reports)}

    def to_csv(self, path: str | Path, rate_hz: float = RATE_HZ) -> int:
        """Write the plan at ``rate_hz`` in the project's CSV format; returns the rows written.

        Moves last whole samples, so that every move starts on a sample at rest and
        :func:`read_plan` finds them again exactly."""
        rows, t0 = [], 0.0
        for move, rest in zip(self.moves, self.rests):
            n = int(round(move.duration * rate_hz)) + int(round(rest * rate_hz))
            t = np.arange(n) / rate_hz
            # rows from the move's end on are at rest exactly: a sample a rounding short of t_f would
            # keep a speed of 1e-18 m/s and lengthen the move by a sample when read back
            t = np.where(t >= move.duration - 0.5 / rate_hz, move.duration + 1.0, t)
            s = move.evaluate(t)
            block = np.column_stack([t0 + np.arange(n) / rate_hz, s.X, s.Xd, s.Xdd, s.theta, s.theta_dot, s.torque,
                                     s.tension])
            rows.append(block)
            t0 += n / rate_hz
        last = self.moves[-1].evaluate(np.array([self.moves[-1].duration + 1.0]))
        rows.append(np.array([[t0, last.X[0], 0.0, 0.0, last.theta[0], 0.0, last.torque[0], last.tension[0]]]))
        data = np.vstack(rows)
        try:
            with open(path, "w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(PLAN_COLUMNS)
                for row in data:
                    w.writerow([f"{v:.12g}" for v in row])
        except OSError as exc:
            raise TSAToppError(f"cannot write {path}: {exc.strerror}") from None
        return int(data.shape[0])


def _identification_limits(params: TSAParams, limits: Limits, spec: ExcitationSpec) -> Limits:
    # the least load over the range (m g for a payload; a load spring's force is linear in X)
    rest = min(model.load_force(params, 0.0), model.load_force(params, params.max_contraction))
    floor = max(limits.min_tension, spec.tension_fraction * rest)
    return Limits(max_torque=spec.torque_fraction * limits.max_torque, max_speed=spec.torque_fraction * limits.max_speed,
                  min_tension=floor)


def _shortest(tr: Transition, judge: Transition, rate_hz: float) -> tuple[Trajectory, VerificationReport]:
    """The shortest quintic of whole samples that ``judge`` accepts (bisection on the duration)."""
    lo, hi = 1e-3, 10.0
    plan = quintic(tr, hi)
    if not verify(plan, judge).feasible:
        raise InfeasibleTransitionError(f"no quintic of {hi:g} s moves {tr.start * 1e3:.3g} -> {tr.goal * 1e3:.3g} mm "
                                        "within the identification limits")
    for _ in range(30):
        mid = math.sqrt(lo * hi)
        if verify(quintic(tr, mid), judge, min_samples=400).feasible:
            hi = mid
        else:
            lo = mid
        if hi - lo < 0.5 / rate_hz:
            break
    d = math.ceil(hi * rate_hz - 1e-9) / rate_hz
    while True:   # whole samples; a coarse check passed, the full one judges
        plan = quintic(tr, d)
        report = verify(plan, judge)
        if report.feasible:
            return plan, report
        d += 1.0 / rate_hz


def excitation(params: TSAParams | None = None, limits: Limits | None = None,
               spec: ExcitationSpec | None = None) -> Excitation:
    """Plan the identification experiment on the guess ``params`` (default the reference rig).

    Parameters
    ----------
    params : TSAParams, optional — the user's guess of the device
    limits : Limits, optional — the rig's limits (default the reference ones); the fast moves keep
        the backed-off limits of :class:`ExcitationSpec`
    spec : ExcitationSpec, optional

    Returns
    -------
    Excitation — every move verified (``feasible``)

    Raises
    ------
    InfeasibleTransitionError — the range cannot be held at rest within the limits
    """
    p, lim, sp = params or TSAParams(), limits or Limits(), spec or ExcitationSpec()
    low, high = sp.low * p.length, sp.high * p.length
    ident = _identification_limits(p, lim, sp)
    moves, rests, kinds, reports = [], [], [], []
    for a, b in ((low, high), (high, low)):
        tr = Transition(a, b, p, lim)
        plan = quintic(tr, sp.sweep_s)
        moves.append(plan)
        rests.append(1.0)
        kinds.append("sweep")
        reports.append(verify(plan, tr))
    rng = np.random.default_rng(np.random.SeedSequence([sp.seed, 24]))
    used = sum(m.duration for m in moves) + sum(rests)
    at = low
    while True:
        goal = at
        while abs(goal - at) < sp.min_stroke * p.length:
            goal = float(rng.uniform(low, high))
        judge = Transition(at, goal, p, ident)
        plan, report = _shortest(Transition(at, goal, p, lim), judge, RATE_HZ)
        if used + plan.duration + sp.rest_s > sp.duration - 1.0:   # keep room for the way back to the start
            break
        moves.append(plan)
        rests.append(sp.rest_s)
        kinds.append("fast")
        reports.append(report)
        used += plan.duration + sp.rest_s
        at = goal
    if at != low:   # end where the plan began: at the bottom of the range
        plan, report = _shortest(Transition(at, low, p, lim), Transition(at, low, p, ident), RATE_HZ)
        moves.append(plan)
        rests.append(sp.rest_s)
        kinds.append("fast")
        reports.append(report)
    return Excitation(tuple(moves), tuple(rests), tuple(kinds), tuple(reports), p, lim, sp)


def read_plan(path: str | Path, params: TSAParams | None = None, limits: Limits | None = None
              ) -> tuple[list[Trajectory], list[float]]:
    """Read a plan CSV (an :class:`Excitation`'s, or ``tsa-topp plan --export``'s) as moves and rests.

    A move is a run of rows with Ẋ ≠ 0 between two rows at rest; it is rebuilt exactly as a
    quintic Hermite piece between consecutive rows (X, Ẋ, Ẍ at both ends: a quintic's own
    samples give it back to rounding). The rest after a move lasts to the start of the next one
    (after the last: to the last row).

    Parameters
    ----------
    path : str or Path
    params, limits : the device and limits the moves are tracked with (their feedforward)

    Raises
    ------
    InvalidParameterError — unreadable file, missing column, a non-number, time not increasing,
        no move, or a move that does not start or end at rest
    """
    from scipy.interpolate import BPoly, PPoly

    p, lim = params or TSAParams(), limits or Limits()
    source = str(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise InvalidParameterError(f"{source}: cannot read the plan ({exc.strerror})") from None
    if not rows:
        raise InvalidParameterError(f"{source}: empty plan file")
    header = [h.strip() for h in rows[0]]
    need = ("t_s", "X_m", "Xd_m_s", "Xdd_m_s2")
    missing = [c for c in need if c not in header]
    if missing:
        raise InvalidParameterError(f"{source}: missing column(s) {', '.join(missing)} (the plan CSV of "
                                    "tsa-topp plan --export or excite)")
    cols = [header.index(c) for c in need]
    try:
        data = np.array([[float(r[c]) for c in cols] for r in rows[1:] if any(x.strip() for x in r)])
    except (ValueError, IndexError):
        raise InvalidParameterError(f"{source}: a cell of {', '.join(need)} is not a number") from None
    if data.shape[0] < 2 or not np.all(np.isfinite(data)):
        raise InvalidParameterError(f"{source}: a plan needs at least two rows of finite numbers")
    t, X, V, A = data.T
    if np.any(np.diff(t) <= 0):
        raise InvalidParameterError(f"{source}: t_s must increase strictly")
    moving = V != 0.0
    edges = np.flatnonzero(np.diff(moving.astype(int)))
    starts = [int(i) for i in edges if not moving[i]]        # last row at rest before a move
    ends = [int(i) + 1 for i in edges if moving[i]]          # first row at rest after it
    if moving[0] or moving[-1] or not starts:
        raise InvalidParameterError(f"{source}: a plan must start and end at rest and contain a move (Xd_m_s != 0)")
    moves, rests = [], []
    for k, (a, b) in enumerate(zip(starts, ends)):
        seg = slice(a, b + 1)
        ts = t[seg] - t[a]
        bp = BPoly.from_derivatives(ts, np.column_stack([X[seg], V[seg], A[seg]]).tolist())
        pp = PPoly.from_bernstein_basis(bp)
        try:
            tr = Transition(float(X[a]), float(X[b]), p, lim)
        except InvalidParameterError as exc:
            raise InvalidParameterError(f"{source}: move {k + 1} (t = {t[a]:.6g} s): {exc}") from None
        moves.append(Trajectory(tr, pp.x, pp.c, PlanInfo(f"plan CSV move {k + 1}")))
        nxt = starts[k + 1] if k + 1 < len(starts) else t.size - 1
        rests.append(float(t[nxt] - t[b]))
    return moves, rests
