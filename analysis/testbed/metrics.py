r"""Tracking metrics of docs/model.md §5.2, one definition each.

For one tracked transition (:class:`~tsa_topp.analysis.testbed.simulate.TrackingResult`), with Δ = X_f − X_i and the
true payload contraction X(t) at the 1 kHz samples:

- ``planned_tf_s`` — calculated t_f: the plan's duration.
- ``settling_time_s`` — actual t_f: the first sample time after which |X − X_f| stays within the
  band until the end of the record, measured from the start of the move (t = 0). Band: ``band`` if
  given, else :func:`settling_band` — 2 % of the step, but not below two counts of the 18 µm linear
  encoder (the smallest band the rig could resolve) nor below the reference loop's friction dead
  band at the goal (the band inside which the identified stiction can hold the payload against the
  E17 feedback: where it stops in there is decided by no planner and by no rig, docs/testbed.md §4). NaN with
  ``settled = False`` if X is outside the band at the end of the record; ``settling_bound_s`` is
  then the record's length (the settling time is at least that: a censored value).
- ``overshoot_pct`` — 100 · max(0, max over the record of (X − X_f) sgn Δ) / |Δ|.
- ``tension_min_N`` / ``tension_max_N`` — extremes of the plant's string tension at integrator
  resolution over the record.
- ``torque_min_Nm`` / ``torque_max_Nm`` — extremes of the torque the motor applied (after delay
  and saturation).
- ``rms_power_W`` — sqrt(mean((τ θ̇)²)) of the motor's mechanical power over the record. Records of
  plans compared with each other must have the same length (:func:`compare` sees to it).
- ``energy_J`` — ∫ |τ θ̇| dt over the record (the integral of E19).
- ``slack_time_s`` — total time with T = 0 (integrator resolution); ``slack_intervals`` lists them.
- ``max_tracking_error_m`` — max |X − X*| over the record.

Over a sequence of (bang-bang, smooth) pairs: κ_t = mean(t_settle,b / t_settle,s) (E18) and
κ_P = Σ∫|τ_b θ̇_b| dt / Σ∫|τ_s θ̇_s| dt (E19). With censored settling times κ_t is a bound
(:func:`kappa_t_bound`): a lower bound where only bang-bang moves did not settle, an upper one
where only smooth moves did not, undefined where both.
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, TSAParams, model

from .result import TrackingResult

__all__ = ["TrackingMetrics", "tracking_metrics", "PairTrackingMetrics", "pair_metrics", "load_metrics", "side_metrics",
           "settling_time", "kappa_t", "kappa_t_bound", "kappa_p", "BAND_FRACTION", "BAND_FLOOR",
           "BAND_READING", "json_ready", "friction_deadband", "settling_band"]

BAND_FRACTION = 0.02   # of the step |Δ|
BAND_FLOOR = 36e-6     # m: two counts of the 18 µm linear encoder
#: The gain reading whose friction dead band floors the settling band: the consistent reading of
#: docs/model.md §5.1 (X in mm, torque in mN·m, J in mm/rad), whatever reading a rig is judged with.
BAND_READING = "mm-mNm"


@dataclass(frozen=True)
class TrackingMetrics:
    """The metrics of one tracked transition (see the module docstring for each definition)."""

    planned_tf_s: float
    settling_time_s: float
    settled: bool
    band_m: float
    overshoot_pct: float
    tension_min_N: float
    tension_max_N: float
    torque_min_Nm: float
    torque_max_Nm: float
    rms_power_W: float
    energy_J: float
    slack_time_s: float
    max_tracking_error_m: float
    record_s: float

    @property
    def settling_bound_s(self) -> float:
        """The settling time, or the record's length where the move did not settle (censored: the
        settling time is at least that) [s]."""
        return self.settling_time_s if self.settled else self.record_s

    def as_dict(self) -> dict:
        """JSON-ready dict; non-finite numbers become None."""
        return {k: (None if isinstance(v, float) and not math.isfinite(v) else v)
                for k, v in asdict(self).items()}


def friction_deadband(X: float, gains=None, params: TSAParams | None = None) -> float:
    """Half-width of the band around the target in which stiction can hold the payload [m].

    At rest with rigid kinematics (θ̃ = X̃ / J) the feedback torque is (k_θ / J + k_X) X̃; the
    motor and payload can both stay stuck while it is below the break-away torque τ_c + J F_c
    (payload friction referred to the motor). Feedforward and gravity balance at the target.

    Parameters
    ----------
    X : float — contraction [m]; gains : callable X -> SI gains (default the reference E17 gains);
    params : TSAParams — whose Coulomb levels (default the identified ones)
    """
    p = params or TSAParams()
    if gains is None:
        from .controller import ReferenceGains
        gains = ReferenceGains(units=BAND_READING, params=p)
    k = gains(X)
    J = float(model.jacobian(p, X))
    return (p.motor_coulomb + J * p.payload_coulomb) / (k[0] / J + k[2])


def settling_band(transition) -> float:
    """The settling band of a move [m]: max(2 % of the step, two linear-encoder counts, the
    friction dead band at the goal of the reference E17 gains read consistently (:data:`BAND_READING`)
    with the identified friction of ``transition.params``). A function of the move alone: the same
    band for every planner, controller and rig judged on it."""
    step = abs(transition.delta)
    return max(BAND_FRACTION * step, BAND_FLOOR, friction_deadband(transition.goal, None, transition.params))


def settling_time(t: np.ndarray, X: np.ndarray, goal: float, band: float) -> float:
    """First t[k] after which |X − goal| ≤ band for good [s]; NaN if outside at the end."""
    outside = np.abs(X - goal) > band
    if outside[-1]:
        return math.nan
    idx = np.flatnonzero(outside)
    return float(t[0]) if idx.size == 0 else float(t[idx[-1] + 1])


def load_metrics(t: np.ndarray, y: np.ndarray, y_ref: np.ndarray, transition: Any, band: float, unit: str
                 ) -> dict[str, Any]:
    """The load's metrics of one record (any device: y = X [m] or q [rad]): settling time [s] and
    whether it settled, the band, overshoot [%] and max |y − y*| (keys of :class:`TrackingMetrics`
    without their unit suffix)."""
    if not band > 0:
        raise InvalidParameterError(f"settling band = {band} {unit} must be > 0")
    ts = settling_time(t, y, transition.goal, band)
    return dict(settling_time_s=ts, settled=math.isfinite(ts), band=float(band),
                overshoot_pct=float(100.0 * max(0.0, np.max((y - transition.goal) * transition.direction))
                                    / abs(transition.delta)),
                max_tracking_error=float(np.max(np.abs(y - y_ref))))


def side_metrics(res: Any, j: int | None = None) -> dict[str, float]:
    """One side's metrics of a record (``j`` its column where the record has several; None: the single
    device's 1-D arrays): tension and torque extremes, RMS power, ∫|τ θ̇| dt, slack time."""
    col = (lambda a: a) if j is None else (lambda a: a[:, j])
    dt = float(res.t[1] - res.t[0])
    p = col(res.torque) * col(res.omega)
    return dict(tension_min_N=float(np.min(col(res.tension_min))), tension_max_N=float(np.max(col(res.tension_max))),
                torque_min_Nm=float(np.min(col(res.torque))), torque_max_Nm=float(np.max(col(res.torque))),
                rms_power_W=float(np.sqrt(np.mean(p**2))), energy_J=float(np.sum(np.abs(p)) * dt),
                slack_time_s=float(np.sum(col(res.slack_time))))


def tracking_metrics(res: "TrackingResult", band: float | None = None) -> TrackingMetrics:
    """Compute every metric of one :class:`~tsa_topp.analysis.testbed.simulate.TrackingResult`."""
    tr = res.trajectory.transition
    if band is None:
        band = res.settling_band if res.settling_band is not None else max(BAND_FRACTION * abs(tr.delta), BAND_FLOOR)
    ld = load_metrics(res.t, res.X, res.X_ref, tr, band, "m")
    return TrackingMetrics(planned_tf_s=res.trajectory.duration, settling_time_s=ld["settling_time_s"],
                           settled=ld["settled"], band_m=ld["band"], overshoot_pct=ld["overshoot_pct"],
                           max_tracking_error_m=ld["max_tracking_error"], record_s=res.duration, **side_metrics(res))


@dataclass(frozen=True)
class PairTrackingMetrics:
    """Metrics of one tracked move of the antagonistic pair; joint quantities from the true q(t), per-side ones suffixed _1/_2.

    The definitions are the single device's (:func:`~.metrics.load_metrics`, :func:`~.metrics.side_metrics`):
    ``settling_time_s`` within ``band_rad`` = max(2 % |Δq|, two joint-encoder counts); ``overshoot_pct``
    in % of |Δq|; per side the tension extremes, slack time, torque extremes, RMS power and
    ``energy_i_J`` = ∫|τ_i θ̇_i| dt, ``energy_J`` their sum (the integral of E19 for the pair);
    ``max_tracking_error_rad`` max |q − q*|.
    """

    planned_tf_s: float
    settling_time_s: float
    settled: bool
    band_rad: float
    overshoot_pct: float
    max_tracking_error_rad: float
    tension_min_1_N: float
    tension_min_2_N: float
    tension_max_1_N: float
    tension_max_2_N: float
    slack_time_1_s: float
    slack_time_2_s: float
    torque_min_1_Nm: float
    torque_max_1_Nm: float
    torque_min_2_Nm: float
    torque_max_2_Nm: float
    rms_power_1_W: float
    rms_power_2_W: float
    energy_1_J: float
    energy_2_J: float
    energy_J: float
    record_s: float

    settling_bound_s = TrackingMetrics.settling_bound_s
    as_dict = TrackingMetrics.as_dict


def pair_metrics(res: Any, band: float | None = None) -> PairTrackingMetrics:
    """Every metric of one :class:`PairTrackingResult` (definitions: :class:`PairTrackingMetrics`)."""
    tr = res.trajectory.transition
    if band is None:
        band = max(BAND_FRACTION * abs(tr.delta), 2.0 * res.sensors.joint_count(tr.params))
    ld = load_metrics(res.t, res.q, res.q_ref, tr, band, "rad")
    sides = [side_metrics(res, j) for j in (0, 1)]
    per = {f"{k[:k.rindex('_')]}_{j + 1}{k[k.rindex('_'):]}": v for j, m in enumerate(sides) for k, v in m.items()}
    return PairTrackingMetrics(planned_tf_s=res.trajectory.duration, settling_time_s=ld["settling_time_s"],
                               settled=ld["settled"], band_rad=ld["band"], overshoot_pct=ld["overshoot_pct"],
                               max_tracking_error_rad=ld["max_tracking_error"],
                               energy_J=sides[0]["energy_J"] + sides[1]["energy_J"], record_s=res.duration, **per)


def _pairs(bang: Sequence["TrackingResult"], smooth: Sequence["TrackingResult"]) -> None:
    if len(bang) != len(smooth) or not bang:
        raise InvalidParameterError(f"need equal, non-empty sequences; got {len(bang)} and {len(smooth)}")


def kappa_t(bang: Sequence["TrackingResult"], smooth: Sequence["TrackingResult"],
            settled_only: bool = False) -> float:
    """E18: mean over the pairs of t_settle(bang-bang) / t_settle(smooth).

    NaN if any record did not settle (a move can end held by stiction outside the band), unless
    ``settled_only``: then the mean is over the pairs where both settled (NaN if there is none).
    """
    _pairs(bang, smooth)
    r = [b.metrics.settling_time_s / s.metrics.settling_time_s for b, s in zip(bang, smooth)
         if not settled_only or (b.metrics.settled and s.metrics.settled)]
    return float(np.mean(r)) if r else math.nan


def kappa_t_bound(bang: Sequence["TrackingResult"], smooth: Sequence["TrackingResult"]) -> tuple[float, str]:
    """E18 with censored settling times: (value, kind), kind "exact" where every move settled,
    "lower" where only bang-bang moves did not (their settling time is at least the record),
    "upper" where only smooth moves did not, and (NaN, "undefined") where both."""
    _pairs(bang, smooth)
    cb = any(not b.metrics.settled for b in bang)
    cs = any(not s.metrics.settled for s in smooth)
    if cb and cs:
        return math.nan, "undefined"
    r = [b.metrics.settling_bound_s / s.metrics.settling_bound_s for b, s in zip(bang, smooth)]
    return float(np.mean(r)), ("lower" if cb else "upper" if cs else "exact")


def kappa_p(bang: Sequence["TrackingResult"], smooth: Sequence["TrackingResult"]) -> float:
    """E19: Σ ∫|τ θ̇| dt of the bang-bang records over that of the smooth ones."""
    _pairs(bang, smooth)
    return float(sum(b.metrics.energy_J for b in bang) / sum(s.metrics.energy_J for s in smooth))


def json_ready(obj: Any) -> Any:
    """A JSON-safe copy of nested dicts/lists of numbers: non-finite floats become None (JSON has no
    NaN or infinity), numpy scalars become Python numbers, tuples lists, keys strings."""
    if isinstance(obj, dict):
        return {str(k): json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, np.generic):
        return json_ready(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    return obj
