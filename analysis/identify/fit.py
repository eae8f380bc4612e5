r"""Grey-box identification of :class:`~tsa_topp.TSAParams` from rig logs (docs/identification.md §3).

The model fitted is the planners' own (:mod:`tsa_topp.model`, E2–E10), evaluated through its
functions, never rewritten. Three algebraic relations of it hold at every sample of a log:

- **position** (kinematics E2 with the string's stretch, E10): X = X_k(θ) − C(θ) (T_e − T_0), the
  rigid contraction less the stretch beyond the resting load T_0 = m g (X is measured from the
  payload hanging still at zero twist, so the string's stretch at rest is in the zero). T_e is the
  elastic part of the tension: a real string also damps its stretch, T = T_e + c_s ė with
  c_s = 2 ζ_s sqrt(m / C(θ)) and ė = (J_k + C′ T_0) θ̇ − Ẋ the stretch rate; ζ_s, the damping
  ratio of the payload on the string, is no planning parameter but is fitted beside them (a
  nuisance, :data:`NUISANCE`): left out, the damper's force reads as stretch and biases K_r*, K_L*
  and L by several percent on fast moves;
- **tension** (E8, only where a load cell logs T): T = m Ẍ + b_X Ẋ + m g + F_c sgn(Ẋ);
- **torque** (E7): τ = I θ̈ + b_θ θ̇ + (J + ½ C′ T) T + τ_c sgn(θ̇) + ρ C′ (T_0 T − ½ T_e² − ½ T²),
  with T the load cell's or E8's. ρ = 1 (``reaction="potential"``, the default) adds the term by
  which a string that stores its stretch as elastic energy differs from E7 away from the resting
  load (docs/testbed.md: the simulated rig's reaction (J_k + C′ T_0) T − ½ C′ T_e²); ρ = 0
  (``"E7"``) fits E7 as the planners write it.

The rates come from the logged positions by a Savitzky–Golay filter (a quintic over
:attr:`FitOptions.window_s`, zero phase), and every channel — torque and tension too — goes through
the same filter, so that the relations compare signals of one bandwidth. Samples where a body is
nearly still anywhere within the filter's window are left out of the relations that carry its
Coulomb friction: stiction makes the friction force anything within its break-away level there, and
a friction force that switches inside the window is smeared by the filter over all of it.

The fit is :func:`scipy.optimize.least_squares` (trust-region reflective, bounds) on the residuals
of the three relations, each divided by its own noise level (estimated from a first pass), over
the parameters not fixed by the user. The covariance is the sandwich over blocks of
:attr:`FitOptions.block_s` (the filtered residuals are correlated in time, so the plain
``(JᵀJ)⁻¹ σ²`` would be far too confident), the intervals normal at :attr:`FitOptions.level`.
Directions the data cannot tell apart (the smallest singular values of the column-normalized
sensitivity, below 1 / :attr:`FitOptions.condition_limit` of the largest) name their parameters;
those are kept at their initial value and the fit is repeated without them.
"""
from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, TSAParams, TSAToppError, model

from .logs import LogError, RigLog

__all__ = ["FIT_FIELDS", "NUISANCE", "UNITS", "FitOptions", "Estimate", "ChannelFit", "IdentificationResult",
           "InsufficientExcitationError", "identify", "channel_fit", "fit_series", "FitSeries", "default_bounds", "REACTIONS"]

#: the TSAParams fields the fit can estimate (g is never fitted: it is where the rig stands)
FIT_FIELDS = ("length", "radius", "mass", "inertia", "motor_coulomb", "motor_viscous", "payload_coulomb",
              "payload_viscous", "k_radial", "k_axial")
#: fitted beside them, not planning parameters: the string's damping ratio ζ_s [-] and the zero
#: of the linear encoder X_0 [m] (set by hand at rest, and a floor-quantizing encoder reads half a
#: count low on average: 9 µm of an 18 µm count, enough to bias L and r by half a percent)
NUISANCE = ("string_damping", "x_offset")
#: the SI unit of each, for messages and the report
UNITS = {"string_damping": "-", "x_offset": "m", "length": "m", "radius": "m", "mass": "kg", "inertia": "kg·m²", "motor_coulomb": "N·m",
         "motor_viscous": "N·m·s/rad", "payload_coulomb": "N", "payload_viscous": "N·s/m", "k_radial": "N",
         "k_axial": "N"}
REACTIONS = ("potential", "E7")
CHANNELS = ("position", "tension", "torque")
#: first-pass noise levels of the channels [m, N, N·m]: an encoder count, a load cell's tenth of a
#: newton, a driver's current ripple; the second pass uses each channel's own residual RMS
_FIRST_SIGMA = {"position": 18e-6, "tension": 0.1, "torque": 3e-4}


class InsufficientExcitationError(TSAToppError):
    """The logs do not excite the model enough to identify anything (too short, too little motion)."""


def default_bounds(initial: TSAParams) -> dict[str, tuple[float, float]]:
    """Bounds of every fitted field around the initial guess [SI]: the geometry within ×/÷ 2, the
    rest within ×/÷ 10 (friction from 0)."""
    out = {}
    for f in FIT_FIELDS:
        v = float(getattr(initial, f))
        if f in ("length", "radius"):
            out[f] = (v / 2.0, v * 2.0)
        elif f in ("motor_coulomb", "motor_viscous", "payload_coulomb", "payload_viscous"):
            out[f] = (0.0, 10.0 * v if v > 0 else 1.0)
        else:
            out[f] = (v / 10.0, v * 10.0)
    out["string_damping"] = (0.0, 5.0)
    out["x_offset"] = (-1e-3, 1e-3)
    return out


@dataclass(frozen=True)
class FitOptions:
    """How :func:`identify` fits.

    Parameters
    ----------
    known : mapping field -> value [SI] — parameters fixed by the user (a field of :data:`FIT_FIELDS`
        or ``string_damping``; ``string_damping=0`` fits a string without damping)
    bounds : mapping field -> (low, high) [SI] — replaces :func:`default_bounds` for that field
    window_s : float — Savitzky–Golay window [s] (rates and filtering; default 0.05 s)
    polyorder : int — its polynomial order (default 5: a cubic bends the fast moves' accelerations)
    rate_hz : float — the rate the filtered samples are fitted at [Hz] (decimation after the
        filter; default 100: the residuals are correlated over the window anyway)
    min_motor_speed : float — |θ̇| below which the torque relation is left out [rad/s]
    min_payload_speed : float — |Ẋ| below which the tension relation is left out [m/s]
    reaction : str — "potential" (default) or "E7", see the module docstring
    level : float — confidence level of the intervals (default 0.95)
    block_s : float — block length of the sandwich covariance [s]
    condition_limit : float — singular values below 1/condition_limit of the largest are
        directions the data cannot tell apart
    torque_hold : bool — the torque logged at t_k is the command held over [t_k, t_k + Δt), as a
        driver's command log is (default): its value at t_k is the mean of the commands either side.
        Taken at t_k instead, the half-sample lead reads as −25 % motor viscous friction.
    filter_check : float — the fit is repeated with the window × this factor and the change of each
        estimate is its systematic error (0 switches the check off). Filtering a nonlinear relation
        biases it by a few tenths of a percent, ten times the statistical error of a minute of data:
        without this term the intervals miss the truth on most draws.
    """

    known: Mapping[str, float] = field(default_factory=dict)
    bounds: Mapping[str, tuple[float, float]] = field(default_factory=dict)
    window_s: float = 0.05
    polyorder: int = 5
    rate_hz: float = 100.0
    min_motor_speed: float = 5.0
    min_payload_speed: float = 2e-3
    reaction: str = "potential"
    level: float = 0.95
    block_s: float = 0.5
    condition_limit: float = 1e3
    torque_hold: bool = True
    filter_check: float = 0.7

    def __post_init__(self) -> None:
        for name in ("window_s", "rate_hz", "min_motor_speed", "min_payload_speed", "block_s", "condition_limit"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v <= 0:
                raise InvalidParameterError(f"FitOptions.{name} = {v!r} must be finite and > 0")
        if not (isinstance(self.polyorder, int) and 2 <= self.polyorder <= 5):
            raise InvalidParameterError(f"FitOptions.polyorder = {self.polyorder!r} must be an integer in [2, 5]")
        if not (isinstance(self.level, float) and 0.5 <= self.level < 1.0):
            raise InvalidParameterError(f"FitOptions.level = {self.level!r} must be in [0.5, 1)")
        if isinstance(self.filter_check, bool) or not isinstance(self.filter_check, (int, float)) \
                or not 0.0 <= self.filter_check < 1.0:
            raise InvalidParameterError(f"FitOptions.filter_check = {self.filter_check!r} must be in [0, 1)")
        if not isinstance(self.torque_hold, bool):
            raise InvalidParameterError(f"FitOptions.torque_hold = {self.torque_hold!r} must be a bool")
        if self.reaction not in REACTIONS:
            raise InvalidParameterError(f"FitOptions.reaction = {self.reaction!r}; valid: {', '.join(REACTIONS)}")
        for name, value in self.known.items():
            _check_field("known", name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value < 0:
                raise InvalidParameterError(f"known {name} = {value!r} {UNITS[name]} must be finite and >= 0")
        for name, b in self.bounds.items():
            _check_field("bounds", name)
            if len(b) != 2 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in b) or not 0 <= b[0] < b[1]:
                raise InvalidParameterError(f"bounds of {name} = {b!r} {UNITS[name]} must be 0 <= low < high, finite")


def _check_field(what: str, name: str) -> None:
    if name not in FIT_FIELDS + NUISANCE:
        raise InvalidParameterError(f"{what}: {name!r} is not a fitted parameter; valid: "
                                    f"{', '.join(FIT_FIELDS + NUISANCE)}")


@dataclass(frozen=True)
class Estimate:
    """One parameter after the fit [SI].

    Attributes
    ----------
    name, unit : str; value : float; std : float — standard error (NaN where not estimated): the
    statistical one and ``systematic`` in quadrature; low, high : float — the interval at the fit's
    level; systematic : float — how far the estimate moves when the derivative filter's window is
    shortened (:attr:`FitOptions.filter_check`), the filter's share of the error; status : "identified", "known" (fixed by
    the user), "not identified" (the data cannot tell it apart: kept at its initial value) or
    "at bound" (the estimate rests on a bound: its interval is not a confidence interval)
    """

    name: str
    unit: str
    value: float
    std: float
    low: float
    high: float
    status: str
    systematic: float = 0.0

    @property
    def relative_std(self) -> float:
        return self.std / abs(self.value) if self.value else math.inf

    def contains(self, value: float) -> bool:
        return self.status in ("identified", "at bound") and self.low <= value <= self.high


@dataclass(frozen=True)
class ChannelFit:
    """Fit quality of one relation on one log: residual RMS [the channel's unit], the RMS of the
    measured channel's variation, the normalized RMS (their ratio) and R² = 1 − NRMSE²."""

    log: str
    channel: str
    unit: str
    samples: int
    rms: float
    spread: float

    @property
    def nrmse(self) -> float:
        return self.rms / self.spread if self.spread > 0 else math.inf

    @property
    def r2(self) -> float:
        return 1.0 - self.nrmse**2

    def as_dict(self) -> dict[str, Any]:
        return {"log": self.log, "channel": self.channel, "unit": self.unit, "samples": self.samples,
                "rms": self.rms, "spread": self.spread, "nrmse": self.nrmse, "r2": self.r2}


@dataclass(frozen=True, eq=False)
class IdentificationResult:
    """What :func:`identify` found.

    Attributes
    ----------
    params : TSAParams — the identified device (fixed and unidentified fields at their given values)
    initial : TSAParams — the initial guess
    estimates : dict field -> Estimate
    free : tuple of str — the fields estimated in the final fit
    covariance : ndarray (k, k) — of the free fields [SI²], in the order of ``free``
    condition : float — condition number of the column-normalized sensitivity of the first fit
    rank : int — its numerical rank (singular values above 1/condition_limit of the largest)
    unidentified : tuple of str — fields the data cannot tell apart (kept at the initial value)
    channels : tuple of ChannelFit — fit quality per log and relation
    warnings : tuple of str
    options : FitOptions; samples : int — residuals in the final fit; fit_time_s : float;
    logs : tuple of str — the sources fitted; reaction : str
    """

    params: TSAParams
    initial: TSAParams
    estimates: dict[str, Estimate]
    free: tuple[str, ...]
    covariance: np.ndarray
    condition: float
    rank: int
    unidentified: tuple[str, ...]
    channels: tuple[ChannelFit, ...]
    warnings: tuple[str, ...]
    options: FitOptions
    samples: int
    fit_time_s: float
    logs: tuple[str, ...]

    @property
    def correlation(self) -> np.ndarray:
        """Correlation matrix of the free fields, shape (k, k)."""
        s = np.sqrt(np.diag(self.covariance))
        return self.covariance / np.outer(s, s)

    def sample(self, count: int, seed: int = 0) -> list[TSAParams]:
        """``count`` devices drawn from the normal law of the estimate (free fields; the others as
        identified), each clipped into the fit's bounds."""
        rng = np.random.default_rng(seed)
        mean = np.array([self.estimates[f].value for f in self.free])
        draws = rng.multivariate_normal(mean, self.covariance, size=count) if self.free else np.zeros((count, 0))
        bounds = _bounds(self.initial, self.options)
        out = []
        for row in draws:
            vals = {f: float(np.clip(v, max(bounds[f][0], 1e-3 * abs(m)), bounds[f][1]))
                    for f, v, m in zip(self.free, row, mean) if f in FIT_FIELDS}
            out.append(dataclasses.replace(self.params, **vals))
        return out

    def to_json(self) -> str:
        """The result as JSON (SI, every number with its unit in the key or beside it)."""
        def num(v: float) -> float | None:
            return float(v) if math.isfinite(v) else None

        return json.dumps({
            "params": {f: getattr(self.params, f) for f in FIT_FIELDS + ("gravity",)},
            "initial": {f: getattr(self.initial, f) for f in FIT_FIELDS},
            "estimates": {k: {"value": e.value, "unit": e.unit, "std": num(e.std), "low": num(e.low),
                              "high": num(e.high), "status": e.status, "relative_std": num(e.relative_std)}
                          for k, e in self.estimates.items()},
            "level": self.options.level, "free": list(self.free), "unidentified": list(self.unidentified),
            "condition": num(self.condition), "rank": self.rank,
            "correlation": [[num(v) for v in row] for row in self.correlation] if self.free else [],
            "channels": [c.as_dict() for c in self.channels], "warnings": list(self.warnings),
            "samples": self.samples, "fit_time_s": self.fit_time_s, "logs": list(self.logs),
            "reaction": self.options.reaction,
        }, indent=2)


# --- the data ---------------------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class _Prepared:
    """A log filtered, differentiated and decimated: every array shape (m,), SI."""

    source: str
    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    theta_ddot: np.ndarray
    X: np.ndarray
    X_dot: np.ndarray
    X_ddot: np.ndarray
    torque: np.ndarray
    tension: np.ndarray | None
    motor_moving: np.ndarray
    payload_moving: np.ndarray


def _prepare(log: RigLog, opt: FitOptions) -> _Prepared:
    from scipy.ndimage import minimum_filter1d
    from scipy.signal import savgol_filter

    t = log.t
    dt = float(np.median(np.diff(t)))
    cols = {"theta": log.theta, "X": log.X, "torque": log.torque}
    if log.tension is not None:
        cols["tension"] = log.tension
    if np.max(np.abs(np.diff(t) - dt)) > 1e-3 * dt:   # the filter needs a uniform grid: interpolate onto one
        grid = t[0] + dt * np.arange(int(math.floor((t[-1] - t[0]) / dt)) + 1)
        cols = {k: np.interp(grid, t, v) for k, v in cols.items()}
        t = grid
    win = int(round(opt.window_s / dt)) | 1
    if win <= opt.polyorder + 1 or win > t.size:
        raise LogError(f"{log.source}: the derivative filter of {opt.window_s:g} s spans {win} samples at "
                       f"{1 / dt:.4g} Hz; it needs more than {opt.polyorder + 1} and at most the log's {t.size}")

    def sg(v: np.ndarray, d: int = 0) -> np.ndarray:
        return savgol_filter(v, win, opt.polyorder, deriv=d, delta=dt, mode="interp")

    step = max(1, int(round(1.0 / (dt * opt.rate_hz))))
    # the filter's first and last half-windows are extrapolations: leave them out
    keep = slice(win // 2, t.size - win // 2, step)
    th, X = cols["theta"], cols["X"]
    if opt.torque_hold:   # the command held over [t_k, t_k+1) is centred half a sample later
        tq = cols["torque"]
        cols["torque"] = np.concatenate([tq[:1], 0.5 * (tq[1:] + tq[:-1])])
    out = dict(t=t, theta=sg(th), theta_dot=sg(th, 1), theta_ddot=sg(th, 2), X=sg(X), X_dot=sg(X, 1),
               X_ddot=sg(X, 2), torque=sg(cols["torque"]))
    out = {k: v[keep] for k, v in out.items()}
    tension = sg(cols["tension"])[keep] if "tension" in cols else None
    # moving over the whole window (on the full-rate rates, before decimation)
    motor = minimum_filter1d(np.abs(sg(th, 1)), win)[keep] >= opt.min_motor_speed
    payload = minimum_filter1d(np.abs(sg(X, 1)), win)[keep] >= opt.min_payload_speed
    return _Prepared(log.source, tension=tension, motor_moving=motor, payload_moving=payload, **out)


def _check_excitation(data: Sequence[_Prepared], gravity: float) -> None:
    for d in data:
        # the string can only pull: a payload falling faster than gravity has a slack string
        fall = np.flatnonzero(d.X_ddot < -gravity)
        if fall.size:
            raise LogError(f"{d.source}: the string went slack: the payload accelerates downward at "
                           f"{-d.X_ddot[fall[0]]:.3g} m/s² > g at t = {d.t[fall[0]]:.6g} s; the model holds only "
                           "while the string pulls")
    moving = sum(int(np.count_nonzero(d.motor_moving)) for d in data)
    span = max(float(np.ptp(d.X)) for d in data)
    if moving < 50 or span < 1e-3:
        raise InsufficientExcitationError(
            f"too little excitation: {moving} filtered samples with the motor moving (at least 50) and a "
            f"contraction span of {span * 1e3:.3g} mm (at least 1 mm); run the excitation of tsa-topp excite")


# --- the model's relations ----------------------------------------------------------------------------

#: the initial string damping ratio ζ_s when the user gives none (the middle of its usual range)
INITIAL_DAMPING = 0.3


def _relations(p: TSAParams, zeta: float, x0: float, d: _Prepared, reaction: str
               ) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Per channel: (measured, model, the samples it holds at) — the three relations of the module
    docstring at the filtered samples of one log, for the device ``p`` with string damping ``zeta``
    and linear-encoder zero ``x0`` [m]."""
    rest = p.mass * p.gravity
    if d.tension is not None:
        T = d.tension
        at_T = np.ones(d.t.size, dtype=bool)
    else:   # E8 from the payload's rates: needs the payload moving (its friction sign)
        T = model.tension(p, d.X, d.X_dot, d.X_ddot, np.sign(d.X_dot))
        at_T = d.payload_moving
    C = model.compliance(p, d.theta)
    dC = model.compliance_dtheta(p, d.theta)
    # the elastic tension: the total less the damper's 2 ζ_s sqrt(m/C) ė, ė the stretch rate
    stretch_rate = (model.jacobian(p, model.x_of_theta(p, d.theta)) + dC * rest) * d.theta_dot - d.X_dot
    T_e = T - 2.0 * zeta * np.sqrt(p.mass / C) * stretch_rate
    out = {"position": (d.X, model.x_of_theta(p, d.theta) - C * (T_e - rest) + x0, at_T)}
    if d.tension is not None:
        out["tension"] = (d.tension, model.tension(p, d.X, d.X_dot, d.X_ddot, np.sign(d.X_dot)), d.payload_moving)
    tau = model.torque_from_motor(p, d.theta, d.theta_dot, d.theta_ddot, T, np.sign(d.theta_dot))
    if reaction == "potential":
        tau = tau + dC * (rest * T - 0.5 * T_e**2 - 0.5 * T**2)
    out["torque"] = (d.torque, tau, d.motor_moving & at_T)
    return out


_CHANNEL_UNIT = {"position": "m", "tension": "N", "torque": "N·m"}


def _quality(data: Sequence[_Prepared], rels: Sequence[dict]) -> list[ChannelFit]:
    out = []
    for d, rel in zip(data, rels):
        for ch, (meas, mod, k) in rel.items():
            if np.count_nonzero(k) >= 2:
                r = (meas - mod)[k]
                out.append(ChannelFit(d.source, ch, _CHANNEL_UNIT[ch], int(r.size), float(np.sqrt(np.mean(r**2))),
                                      float(np.std(meas[k]))))
    return out


@dataclass(frozen=True, eq=False)
class FitSeries:
    """One relation on one log, for figures: filtered samples t [s], the measured channel and the
    model's, and where the relation holds (shape (m,) each; the unit is the channel's)."""

    log: str
    channel: str
    unit: str
    t: np.ndarray
    measured: np.ndarray
    model: np.ndarray
    used: np.ndarray


def fit_series(result: "IdentificationResult", logs: Sequence[RigLog]) -> list[FitSeries]:
    """Measured and model series of every relation on ``logs`` with the identified device."""
    opt = result.options
    zeta, x0 = result.estimates["string_damping"].value, result.estimates["x_offset"].value
    out = []
    for log in logs:
        d = _prepare(log, opt)
        for ch, (meas, mod, k) in _relations(result.params, zeta, x0, d, opt.reaction).items():
            out.append(FitSeries(d.source, ch, _CHANNEL_UNIT[ch], d.t, meas, mod, k))
    return out


def channel_fit(result: "IdentificationResult", logs: Sequence[RigLog]) -> list[ChannelFit]:
    """Fit quality of an identified device on ``logs`` (the validation on logs the fit did not use),
    with the fit's own options."""
    opt = result.options
    data = [_prepare(log, opt) for log in logs]
    zeta, x0 = result.estimates["string_damping"].value, result.estimates["x_offset"].value
    return _quality(data, [_relations(result.params, zeta, x0, d, opt.reaction) for d in data])


# --- the fit ---------------------------------------------------------------------------------------------

def _bounds(initial: TSAParams, opt: FitOptions) -> dict[str, tuple[float, float]]:
    b = default_bounds(initial)
    b.update({k: (float(lo), float(hi)) for k, (lo, hi) in opt.bounds.items()})
    return b


class _Problem:
    """The weighted residual vector over the free fields, each in units of its scale.

    ``start`` holds a value for every field of :data:`FIT_FIELDS` and :data:`NUISANCE`; ``base``
    is the TSAParams the free values are put into (its gravity is the rig's)."""

    def __init__(self, base: TSAParams, start: Mapping[str, float], free: Sequence[str], data: Sequence[_Prepared],
                 opt: FitOptions, sigma: Mapping[str, float], bounds: Mapping[str, tuple[float, float]]):
        self.base, self.start, self.free, self.data, self.opt = base, dict(start), tuple(free), data, opt
        self.sigma = dict(sigma)
        self.scale = np.array([abs(self.start[f]) or bounds[f][1] for f in self.free])
        self.lo = np.array([bounds[f][0] for f in self.free]) / self.scale
        self.hi = np.array([bounds[f][1] for f in self.free]) / self.scale
        # the block of every residual, for the sandwich covariance: one numbering over all logs
        blocks, offset = [], 0
        for d, rel in zip(data, self.split(self.x0())):
            for _, (_, _, k) in rel.items():
                blocks.append(np.floor((d.t[k] - d.t[0]) / opt.block_s).astype(int) + offset)
            offset += int(math.ceil((d.t[-1] - d.t[0]) / opt.block_s)) + 1
        self.blocks = np.concatenate(blocks)

    def x0(self) -> np.ndarray:
        x = np.array([self.start[f] for f in self.free]) / self.scale
        return np.clip(x, self.lo, self.hi)

    def values(self, x: np.ndarray) -> dict[str, float]:
        out = dict(self.start)
        out.update({f: float(v * s) for f, v, s in zip(self.free, x, self.scale)})
        return out

    def device(self, x: np.ndarray) -> TSAParams:
        v = self.values(x)
        return dataclasses.replace(self.base, **{f: v[f] for f in FIT_FIELDS})

    def split(self, x: np.ndarray) -> list[dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]]:
        p, v = self.device(x), self.values(x)
        return [_relations(p, v["string_damping"], v["x_offset"], d, self.opt.reaction) for d in self.data]

    def channel_residuals(self, x: np.ndarray) -> dict[str, np.ndarray]:
        out: dict[str, list[np.ndarray]] = {}
        for rel in self.split(x):
            for ch, (meas, mod, k) in rel.items():
                out.setdefault(ch, []).append((meas - mod)[k])
        return {ch: np.concatenate(v) for ch, v in out.items()}

    def __call__(self, x: np.ndarray) -> np.ndarray:
        try:
            rels = self.split(x)
        except InvalidParameterError:   # a trial step outside the model's domain (radius >= length)
            return np.full(self.blocks.size, 1e6)
        parts = [(meas - mod)[k] / self.sigma[ch] for rel in rels for ch, (meas, mod, k) in rel.items()]
        r = np.concatenate(parts)
        return np.where(np.isfinite(r), r, 1e6)


def _solve(problem: _Problem, x0: np.ndarray):
    from scipy.optimize import least_squares

    return least_squares(problem, x0, bounds=(problem.lo, problem.hi), method="trf", x_scale="jac",
                         xtol=1e-9, ftol=1e-9, gtol=1e-9, max_nfev=100 * (x0.size + 1))


def _sensitivity(jac: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Singular values, right singular vectors (columns) and column norms of the relative sensitivity."""
    S = jac * x[np.newaxis, :]
    norms = np.linalg.norm(S, axis=0)
    Sn = S / np.where(norms > 0, norms, 1.0)
    _, sv, vt = np.linalg.svd(Sn, full_matrices=False)
    return sv, vt.T, norms


def identify(logs: Sequence[RigLog], initial: TSAParams | None = None,
             options: FitOptions | None = None) -> IdentificationResult:
    """Fit the planning model to rig logs.

    Parameters
    ----------
    logs : sequence of RigLog — all fitted together (their parameters are the same device's)
    initial : TSAParams, optional — the initial guess (default the reference rig, docs/model.md §1.3);
        its gravity is the rig's and is never fitted
    options : FitOptions, optional

    Returns
    -------
    IdentificationResult

    Raises
    ------
    LogError — a slack string, a filter longer than a log
    InsufficientExcitationError — nothing moves enough to identify anything, or every parameter
        is fixed or not identifiable
    InvalidParameterError — a known value or bound outside the model's domain
    """
    from scipy.stats import norm

    t_start = time.perf_counter()
    opt = options or FitOptions()
    guess = initial or TSAParams()
    if not isinstance(guess, TSAParams):
        raise InvalidParameterError(f"initial must be a TSAParams, got {type(guess).__name__}")
    if not logs:
        raise InvalidParameterError("identify needs at least one log")
    for log in logs:
        if not isinstance(log, RigLog):
            raise InvalidParameterError(f"logs must be RigLog, got {type(log).__name__}")
    known_tsa = {k: float(v) for k, v in opt.known.items() if k in FIT_FIELDS}
    try:
        base = dataclasses.replace(guess, **known_tsa)
    except InvalidParameterError as exc:
        raise InvalidParameterError(f"known values: {exc}") from None
    start = {f: float(getattr(base, f)) for f in FIT_FIELDS}
    start["string_damping"] = float(opt.known.get("string_damping", INITIAL_DAMPING))
    start["x_offset"] = float(opt.known.get("x_offset", 0.0))
    bounds = _bounds(base, opt)
    for f, v in start.items():
        if f not in opt.known and not bounds[f][0] <= v <= bounds[f][1]:
            raise InvalidParameterError(f"initial {f} = {v:.6g} {UNITS[f]} is outside its bounds "
                                        f"[{bounds[f][0]:.6g}, {bounds[f][1]:.6g}]")
    data = [_prepare(log.check_taut(), opt) for log in logs]
    _check_excitation(data, base.gravity)

    names_all = FIT_FIELDS + NUISANCE
    free = [f for f in names_all if f not in opt.known]
    if not any(f in FIT_FIELDS for f in free):
        raise InsufficientExcitationError("every parameter is known: nothing to identify")
    warnings: list[str] = []
    unidentified: list[str] = []
    condition, rank = math.nan, 0
    for attempt in range(len(names_all)):
        problem = _Problem(base, start, free, data, opt, _FIRST_SIGMA, bounds)
        sol = _solve(problem, problem.x0())
        # second pass: each relation weighted by its own residual level
        sigma = {ch: max(float(np.sqrt(np.mean(r**2))), 1e-12 * _FIRST_SIGMA[ch])
                 for ch, r in problem.channel_residuals(sol.x).items()}
        problem = _Problem(base, problem.values(sol.x), free, data, opt, sigma, bounds)
        sol = _solve(problem, problem.x0())
        sv, V, norms = _sensitivity(sol.jac, sol.x)
        if attempt == 0:
            condition = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
            rank = int(np.count_nonzero(sv > sv[0] / opt.condition_limit))
        weak = [i for i in range(sv.size) if sv[i] < sv[0] / opt.condition_limit]
        names = {free[j] for j in range(len(free)) if norms[j] <= 1e-12 * max(norms.max(), 1e-300)}
        for i in weak:   # the parameters that make up an unresolved direction
            v = np.abs(V[:, i])
            names |= {free[j] for j in range(len(free)) if v[j] >= 0.3 * v.max()}
        if not names:
            break
        group = sorted(names, key=names_all.index)
        warnings.append("the data cannot tell apart " + ", ".join(group)
                        + f" (condition {sv[0] / max(sv[-1], 1e-300):.3g} of the sensitivity, limit "
                          f"{opt.condition_limit:g}): kept at their initial values, not identified")
        unidentified += group
        start = {f: (problem.values(sol.x)[f] if f not in names else start[f]) for f in names_all}
        start.update({f: float(getattr(base, f)) for f in names if f in FIT_FIELDS})
        free = [f for f in free if f not in names]
        if not any(f in FIT_FIELDS for f in free):
            raise InsufficientExcitationError("too little excitation: the data tell no parameter apart ("
                                              + "; ".join(warnings) + ")")
    p_hat = problem.device(sol.x)
    values = problem.values(sol.x)
    # the sandwich covariance over blocks: (JᵀJ)⁻¹ (Σ_b g_b g_bᵀ) (JᵀJ)⁻¹, g_b = J_bᵀ r_b
    J, r = sol.jac, sol.fun
    H_inv = np.linalg.pinv(J.T @ J)
    G = np.zeros((int(problem.blocks.max()) + 1, J.shape[1]))
    np.add.at(G, problem.blocks, J * r[:, np.newaxis])
    used = int(np.count_nonzero(np.any(G != 0, axis=1)))
    cov = H_inv @ (G.T @ G * (used / max(used - 1, 1))) @ H_inv * np.outer(problem.scale, problem.scale)
    systematic = np.zeros(len(free))
    if opt.filter_check > 0:   # the filter's share: the same fit on the data filtered over a shorter window
        short = dataclasses.replace(opt, window_s=opt.window_s * opt.filter_check)
        try:
            data2 = [_prepare(log, short) for log in logs]
        except LogError:
            data2 = None
        if data2 is not None:
            check = _Problem(base, values, free, data2, short, problem.sigma, bounds)
            sol2 = _solve(check, check.x0())
            v2 = check.values(sol2.x)
            # a filter's bias grows as the window squared: the change over the shorter window is
            # (1 − f²) of the whole bias (measured on the simulated rig: about half at f = 0.7)
            systematic = np.array([abs(v2[f] - values[f]) for f in free]) / (1.0 - opt.filter_check**2)
    cov = cov + np.diag(systematic**2)
    z = float(norm.ppf(0.5 + opt.level / 2.0))
    estimates: dict[str, Estimate] = {}
    for f in names_all:
        v = float(values[f])
        if f in opt.known:
            estimates[f] = Estimate(f, UNITS[f], v, 0.0, v, v, "known")
        elif f in unidentified:
            estimates[f] = Estimate(f, UNITS[f], v, math.nan, math.nan, math.nan, "not identified")
        else:
            j = free.index(f)
            s = float(math.sqrt(max(cov[j, j], 0.0)))
            lo, hi = bounds[f]
            on_bound = min(v - lo, hi - v) <= 1e-6 * max(abs(v), hi - lo)
            estimates[f] = Estimate(f, UNITS[f], v, s, v - z * s, v + z * s, "at bound" if on_bound else "identified",
                                    float(systematic[j]))
            if on_bound:
                warnings.append(f"{f} = {v:.6g} {UNITS[f]} rests on its bound [{lo:.6g}, {hi:.6g}]: its interval "
                                "is no confidence interval (widen the bound or fix it as known)")
            elif s > 0.25 * abs(v) and f in FIT_FIELDS:
                warnings.append(f"{f} is poorly determined: {v:.4g} ± {z * s:.2g} {UNITS[f]} ({opt.level:.0%})")
    if not any(d.tension is not None for d in data):
        warnings.append("no load cell (tension_N) in the logs: the tension is E8's from the payload's rates")
    return IdentificationResult(
        params=p_hat, initial=guess, estimates=estimates, free=tuple(free), covariance=cov,
        condition=condition, rank=rank, unidentified=tuple(unidentified),
        channels=tuple(_quality(data, problem.split(sol.x))), warnings=tuple(warnings), options=opt,
        samples=int(r.size), fit_time_s=time.perf_counter() - t_start, logs=tuple(d.source for d in data))
