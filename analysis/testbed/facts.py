r"""The four facts about the reference rig (docs/testbed.md §6), computed for one configuration.

The source gives four facts about its rig, and they are the only thing a calibration of the
simulated testbed may use (never the planners' comparison):

- **F1** the reference loop is stable over the stroke [1 mm, 0.3 L]: the linearized digital loop
  (plant + ZOH + one-sample delay + the estimator's own dynamics + the E17 gains,
  :func:`tsa_topp.analysis.testbed.stability.worst_radius`) has every pole inside the unit circle at
  every contraction of :data:`~tsa_topp.analysis.testbed.stability.DEFAULT_SWEEP_MM`.
- **F2** it does not chatter: on the slow plan (5 → 30 mm minimum-jerk quintic in
  :data:`SLOW_PLAN_S`) and while holding for :data:`HOLD_S` after a slow move into 30, 15 and 5 mm
  (from exact rest stiction makes any loop quiet, so the holds follow moves), the RMS
  sample-to-sample change of the applied torque is < :data:`RIPPLE_LIMIT` in each window and no
  sample is at the driver saturation.
- **F3** it tracks the slow plan closely: max |X − X*| < :data:`TRACKING_LIMIT` during the plan.
- **F4** it settles: every move of the reference sequence, planned by every registered planner
  under the reference limits and tracked as one chained run per planner, ends inside the settling
  band (:mod:`tsa_topp.analysis.testbed.metrics`) and stays there to the end of its record. Each
  planner is judged alone; planners are never compared here.

A configuration (:class:`Rig`) is a reading of the gain units, an estimator and the plant's
unknowns; the planner, the controller and the estimator's design model keep the identified
parameters. :func:`check` evaluates the facts in order and stops at the first that fails (the
cheaper facts first), so a configuration's record says which fact fails and by how much.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, TSAParams, Trajectory, Transition
from tsa_topp.checks import require_instance, require_number

from .chains import record_holds
from .controller import DEFAULT_ESTIMATOR, DEFAULT_UNITS, UNIT_READINGS, Estimator, ReferenceGains, Sensors
from .estimators import VelocityEstimator
from .kalman import KalmanEstimator
from .plant import (DEFAULT_COULOMB_SCALE, DEFAULT_DAMPING_RATIO, DEFAULT_STICTION_RATIO, DEFAULT_STIFFNESS_SCALE,
                    REACTIONS, PlantConfig, SimulationError)
from .simulate import DEFAULT_HOLD, track

__all__ = ["Rig", "RIPPLE_LIMIT", "TRACKING_LIMIT", "SLOW_PLAN_S", "HOLD_S", "HOLD_TARGETS_MM", "chatter",
           "slow_plans", "fact_f1", "fact_f2_f3", "fact_f4", "check", "quintic"]

RIPPLE_LIMIT = 2e-3       # N·m: RMS sample-to-sample change of the applied torque (F2)
TRACKING_LIMIT = 0.2e-3   # m: max |X − X*| on the slow plan (F3)
SLOW_PLAN_S = 1.0         # s: the slow 5 → 30 mm plan (≈ 8 t_f*)
HOLD_S = 0.5              # s: holding after each slow move (F2)
HOLD_TARGETS_MM = (30.0, 15.0, 5.0)   # the slow plan ends at 30 mm, then slow moves 30 → 15 → 5 mm


@dataclass(frozen=True)
class Rig:
    """One configuration of the rig's unknowns (docs/testbed.md §6); the defaults are the default rig.

    Parameters
    ----------
    units : str — reading of the E17 gain units (:data:`~.controller.UNIT_READINGS`)
    estimator : VelocityEstimator or KalmanEstimator — what the firmware runs; a Kalman filter
        without its own design damping is designed with this rig's ``damping_ratio`` (the rig's
        engineer can measure the ring-down; the stiffness stays the identified one)
    damping_ratio : float — string damping ζ_s of the plant
    stiffness_scale : float — true string stiffness / identified (E10)
    coulomb_scale : float — true Coulomb levels / identified (τ_c, F_c)
    stiction_ratio : float — break-away / sliding friction (≥ 1)
    reaction : str — the plant's reaction torque (:data:`~.plant.REACTIONS`)
    params : TSAParams — the identified parameters (planner, controller, estimator design)
    """

    units: str = DEFAULT_UNITS
    estimator: Estimator = DEFAULT_ESTIMATOR
    damping_ratio: float = DEFAULT_DAMPING_RATIO
    stiffness_scale: float = DEFAULT_STIFFNESS_SCALE
    coulomb_scale: float = DEFAULT_COULOMB_SCALE
    stiction_ratio: float = DEFAULT_STICTION_RATIO
    reaction: str = "potential"
    params: TSAParams = field(default_factory=TSAParams)

    def __post_init__(self) -> None:
        if self.units not in UNIT_READINGS:
            raise InvalidParameterError(f"gain units {self.units!r}; valid: {', '.join(UNIT_READINGS)}")
        if not isinstance(self.estimator, (VelocityEstimator, KalmanEstimator)):
            raise InvalidParameterError(f"Rig.estimator must be a VelocityEstimator or a KalmanEstimator, "
                                        f"got {type(self.estimator).__name__}")
        require_instance("Rig.params", self.params, TSAParams)
        if self.reaction not in REACTIONS:
            raise InvalidParameterError(f"Rig.reaction = {self.reaction!r}; valid: {', '.join(REACTIONS)}")
        self.plant()  # the plant's own checks on the numbers

    def plant(self, params: TSAParams | None = None) -> PlantConfig:
        """The simulated plant; ``params`` replaces the identified parameters of the plant only
        (model error: the planner, controller and estimator keep :attr:`params`)."""
        return PlantConfig(params=params or self.params, stiffness_scale=self.stiffness_scale,
                           damping_ratio=self.damping_ratio, coulomb_scale=self.coulomb_scale,
                           stiction_ratio=self.stiction_ratio, reaction=self.reaction)

    def gains(self) -> ReferenceGains:
        return ReferenceGains(units=self.units, params=self.params)

    def sensors(self) -> Sensors:
        est = self.estimator
        if isinstance(est, KalmanEstimator) and est.damping_ratio is None and self.damping_ratio != DEFAULT_DAMPING_RATIO:
            est = dataclasses.replace(est, damping_ratio=self.damping_ratio)
        return Sensors(estimator=est)

    def options(self, params: TSAParams | None = None) -> dict[str, Any]:
        """Keyword arguments of :func:`~.simulate.track` that run this rig."""
        return {"gains": self.gains(), "plant": self.plant(params), "sensors": self.sensors()}

    def as_dict(self) -> dict[str, Any]:
        """The unknowns (JSON-ready; the estimator by its label)."""
        return {"units": self.units, "estimator": self.estimator.label, "damping_ratio": self.damping_ratio,
                "stiffness_scale": self.stiffness_scale, "coulomb_scale": self.coulomb_scale,
                "stiction_ratio": self.stiction_ratio, "reaction": self.reaction}


def chatter(torque: np.ndarray, saturation: float) -> tuple[int, float]:
    """(samples with |τ| at the saturation, RMS of the sample-to-sample change of τ [N·m])."""
    tau = np.asarray(torque, dtype=float)
    sat = int(np.count_nonzero(np.abs(tau) >= saturation * (1.0 - 1e-9)))
    ripple = float(np.sqrt(np.mean(np.diff(tau) ** 2))) if tau.size > 1 else 0.0
    return sat, ripple


def quintic(transition: Transition, duration: float) -> Trajectory:
    """Minimum-jerk rest-to-rest plan X = X_i + Δ (10τ³ − 15τ⁴ + 6τ⁵), τ = t / duration [s]."""
    require_number("duration", duration, 0.0, strict=True, unit="s")
    d = duration
    c = np.array([6.0 / d**5, -15.0 / d**4, 10.0 / d**3, 0.0, 0.0, 0.0]) * transition.delta
    c[-1] += transition.start
    return Trajectory(transition, [0.0, d], c[:, None], {"method": "min-jerk (rig facts)"})


def slow_plans(params: TSAParams | None = None) -> list[Trajectory]:
    """The slow moves of F2/F3: 5 → 30 mm (the slow plan), then 30 → 15 and 15 → 5 mm, each a
    quintic of :data:`SLOW_PLAN_S`."""
    p = params or TSAParams()
    ends = (5.0,) + HOLD_TARGETS_MM
    return [quintic(Transition(a * 1e-3, b * 1e-3, p), SLOW_PLAN_S) for a, b in zip(ends[:-1], ends[1:])]


def fact_f1(rig: Rig, X_grid: Sequence[float] | None = None) -> dict[str, Any]:
    """F1: worst spectral radius over the stroke (< 1 passes); JSON-ready, SI."""
    from .stability import worst_radius  # python-control only where the linear loop is built

    worst, per_point = worst_radius(rig.gains(), rig.plant(), rig.sensors(), X_grid, rig.params)
    return {"pass": worst < 1.0, "worst_radius": worst, "radius": [float(r) for r in per_point]}


def fact_f2_f3(rig: Rig, stop_early: bool = True) -> dict[str, Any]:
    """F2 and F3 from one chained run of :func:`slow_plans` (each followed by :data:`HOLD_S`).

    The first move is judged first (F3, F2 moving and holding at 30 mm); with ``stop_early`` the
    other two moves are not run when it fails. JSON-ready dict, SI: ``f2``, ``f3`` (pass),
    ``ripple_moving_Nm``, ``ripple_holding_Nm`` (one per hold run), ``saturated_samples``,
    ``max_error_m``, ``end_error_m`` (one per hold), ``holds_run``.
    """
    sat_limit = rig.plant().max_torque
    out: dict[str, Any] = {"ripple_holding_Nm": [], "end_error_m": [], "saturated_samples": 0}
    state = command = estimate = None
    try:
        for i, plan in enumerate(slow_plans(rig.params)):
            res = track(plan, hold=HOLD_S, initial_state=state, initial_command=command,
                        initial_estimate=estimate, **rig.options())
            state, command, estimate = res.final_state, res.final_command, res.final_estimate
            moving = res.t < plan.duration
            if i == 0:
                sat, ripple = chatter(res.torque[moving], sat_limit)
                out["saturated_samples"] += sat
                out["ripple_moving_Nm"] = ripple
                out["max_error_m"] = float(np.max(np.abs(res.X - res.X_ref)[moving]))
            sat, ripple = chatter(res.torque[~moving], sat_limit)
            out["saturated_samples"] += sat
            out["ripple_holding_Nm"].append(ripple)
            out["end_error_m"].append(float(abs(res.X[-1] - plan.transition.goal)))
            if i == 0 and stop_early and not all(_f2_f3_pass(out)):
                break
    except SimulationError as exc:  # the plant left its range on a slow plan: chatter of the worst kind
        out.update(error=str(exc), ripple_moving_Nm=out.get("ripple_moving_Nm", math.inf),
                   max_error_m=out.get("max_error_m", math.inf))
        out["saturated_samples"] = max(out["saturated_samples"], 1)
    out["holds_run"] = len(out["ripple_holding_Nm"])
    out["f2"], out["f3"] = _f2_f3_pass(out)
    return out


def _f2_f3_pass(rec: dict[str, Any]) -> tuple[bool, bool]:
    ripples = [rec.get("ripple_moving_Nm", math.inf)] + rec["ripple_holding_Nm"]
    f2 = rec["saturated_samples"] == 0 and max(ripples) < RIPPLE_LIMIT
    f3 = rec.get("max_error_m", math.inf) < TRACKING_LIMIT
    return bool(f2), bool(f3)


def fact_f4(rig: Rig, plans: dict[str, list[Trajectory | None]], stop_early: bool = True,
            params: TSAParams | None = None, hold: float = DEFAULT_HOLD) -> tuple[dict[str, Any], dict[str, list]]:
    """F4: every planner's chained run of the sequence settles at every move.

    Parameters
    ----------
    rig : Rig
    plans : planner name -> one Trajectory per move of the sequence (None: the planner failed on
        that move, which fails F4 for that planner)
    stop_early : bool — stop at the first move that does not settle (the verdict is already known)
    params : TSAParams, optional — the plant's parameters (model error; default the rig's)
    hold : float — time after the slowest plan of each move in every record [s] (record lengths are
        those of the report, :func:`~.chains.record_holds`, so the runs serve its comparison too)

    Returns
    -------
    (record, tracks) — record: ``pass``, ``failures`` (text, one per failing planner: first move
    that does not settle and by how much), ``worst_end_ratio`` (max over moves and planners of the
    final |X − X_f| over the band); tracks: planner -> the TrackingResults that were run.
    """
    holds = record_holds(plans, hold)
    failures, tracks, worst = [], {}, 0.0
    order = sorted(plans, key=lambda n: n != "phase-plane")   # bang-bang first: it fails first, if any
    for name in order:
        runs: list = []
        tracks[name] = runs
        state = command = estimate = None
        for i, traj in enumerate(plans[name]):
            if traj is None:
                failures.append(f"{name} move {i + 1}: no plan")
                break
            try:
                res = track(traj, hold=holds[name][i], initial_state=state, initial_command=command,
                            initial_estimate=estimate, **rig.options(params))
            except SimulationError as exc:
                failures.append(f"{name} move {i + 1}: the plant left its range ({exc})")
                break
            runs.append(res)
            state, command, estimate = res.final_state, res.final_command, res.final_estimate
            m = res.metrics
            worst = max(worst, abs(res.X[-1] - traj.transition.goal) / m.band_m)
            if not m.settled:
                failures.append(f"{name} move {i + 1} ({traj.transition.start * 1e3:g}→{traj.transition.goal * 1e3:g} mm): "
                                f"not settled, end error {abs(res.X[-1] - traj.transition.goal) * 1e3:.3g} mm, "
                                f"band {m.band_m * 1e3:.3g} mm")
                break
        if failures and stop_early:
            break
    return {"pass": not failures, "failures": failures, "worst_end_ratio": float(worst)}, tracks


def check(rig: Rig, plans: dict[str, list[Trajectory | None]] | None = None, stop_early: bool = True) -> dict[str, Any]:
    """F1–F4 of one configuration, in order, stopping at the first fact that fails.

    ``plans`` are the registered planners' plans of the reference sequence (needed for F4; without
    them F4 is not evaluated). Returns a JSON-ready dict: the rig (:meth:`Rig.as_dict`), ``f1`` …
    ``f4`` (each fact's record, absent where not reached), ``admissible`` (all four hold) and
    ``fails`` (the first fact that failed, or None).
    """
    out: dict[str, Any] = {"rig": rig.as_dict(), "fails": None, "admissible": False}
    out["f1"] = fact_f1(rig)
    if not out["f1"]["pass"]:
        out["fails"] = "F1"
        return out
    out["f2_f3"] = fact_f2_f3(rig, stop_early)
    for fact in ("f2", "f3"):
        if not out["f2_f3"][fact]:
            out["fails"] = fact.upper()
            return out
    if plans is None:
        return out
    out["f4"], _ = fact_f4(rig, plans, stop_early)
    if not out["f4"]["pass"]:
        out["fails"] = "F4"
        return out
    out["admissible"] = True
    return out
