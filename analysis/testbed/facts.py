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
  band (:func:`~.metrics.settling_band`) and stays there to the end of its record. Each planner is
  judged alone; planners are never compared here. Necessary before any simulation
  (:func:`deadband_bound`): the plant's friction dead band fits inside every move's band.

Every simulated fact is judged over realizations (:mod:`.draws`: sensor noise, a start offset,
last-bit jitter) and holds only where it holds on every draw with :data:`MARGIN` of its limit to
spare; F1 (the linear loop, which no draw changes) needs a worst |z| ≤ :data:`RADIUS_LIMIT`.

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
from tsa_topp.checks import require_instance

from .chains import record_holds
from .controller import DEFAULT_ESTIMATOR, DEFAULT_UNITS, UNIT_READINGS, Estimator, ReferenceGains, Sensors
from .estimators import VelocityEstimator
from .kalman import KalmanEstimator
from .draws import Draws, track_chains
from .metrics import friction_deadband, settling_band
from .plant import (DEFAULT_COULOMB_SCALE, DEFAULT_DAMPING_RATIO, DEFAULT_STICTION_RATIO, DEFAULT_STIFFNESS_SCALE,
                    REACTIONS, PlantConfig)
from .result import TrackingResult
from .simulate import DEFAULT_HOLD

__all__ = ["Rig", "RIPPLE_LIMIT", "TRACKING_LIMIT", "RADIUS_LIMIT", "MARGIN", "SLOW_PLAN_S", "HOLD_S",
           "HOLD_TARGETS_MM", "chatter", "slow_plans", "fact_f1", "fact_f2_f3", "deadband_bound", "fact_f4", "check",
           "quintic", "verdicts"]

RIPPLE_LIMIT = 2e-3       # N·m: RMS sample-to-sample change of the applied torque (F2)
RADIUS_LIMIT = 0.999      # F1: worst closed-loop |z| over the stroke (a pole there decays within 1 s)
#: F2–F4 hold on every draw with this fraction of their limit to spare (ripple, tracking error, end
#: error against the band): the worst of R = 16 draws is about the 94th percentile of a run, and a
#: fact of the rig must not hinge on the tail beyond it.
MARGIN = 0.2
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
    """The minimum-jerk move of :meth:`tsa_topp.Trajectory.min_jerk` [s]."""
    return Trajectory.min_jerk(transition, duration, "min-jerk (rig facts)")


def slow_plans(params: TSAParams | None = None) -> list[Trajectory]:
    """The slow moves of F2/F3: 5 → 30 mm (the slow plan), then 30 → 15 and 15 → 5 mm, each a
    quintic of :data:`SLOW_PLAN_S`."""
    p = params or TSAParams()
    ends = (5.0,) + HOLD_TARGETS_MM
    return [quintic(Transition(a * 1e-3, b * 1e-3, p), SLOW_PLAN_S) for a, b in zip(ends[:-1], ends[1:])]


def fact_f1(rig: Rig, X_grid: Sequence[float] | None = None) -> dict[str, Any]:
    """F1: worst spectral radius over the stroke (≤ :data:`RADIUS_LIMIT` passes); JSON-ready, SI.

    The linear loop is deterministic (no draw changes it); its margin is that a pole at the limit
    still decays within a record's 1 s hold (1/(1 − 0.999) = 1,000 samples)."""
    from .stability import worst_radius  # python-control only where the linear loop is built

    worst, per_point = worst_radius(rig.gains(), rig.plant(), rig.sensors(), X_grid, rig.params)
    return {"pass": worst <= RADIUS_LIMIT, "worst_radius": worst, "margin": RADIUS_LIMIT - worst,
            "radius": [float(r) for r in per_point]}


def _options(rig: Rig, params: TSAParams | None = None) -> dict[str, Any]:
    o = rig.options(params)
    return {"gains": o["gains"], "plant": o["plant"], "sensors": o["sensors"]}


def fact_f2_f3(rig: Rig, draws: Draws | None = None) -> dict[str, Any]:
    """F2 and F3 from the chained run of :func:`slow_plans` (each followed by :data:`HOLD_S`), per draw.

    JSON-ready dict, SI: ``f2``, ``f3`` (pass: on every draw, with :data:`MARGIN` of the limit to
    spare), ``ripple_max_Nm`` and ``max_error_m`` (the worst draw), ``saturated_samples`` (summed
    over the draws), ``f2_margin``, ``f3_margin`` (1 − worst / limit), ``draws``; per draw
    ``ripple_Nm`` (the worst window) and ``error_m``; ``end_error_m`` (per hold, the worst draw).
    """
    dr = draws or Draws()
    plans = slow_plans(rig.params)
    sat_limit = rig.plant().max_torque
    runs = track_chains({"slow": plans}, {"slow": [HOLD_S] * len(plans)}, dr, **_options(rig))["slow"]
    ripples, errors, ends, saturated, problems = [], [], [[] for _ in plans], 0, []
    for chain in runs:
        worst_ripple, err = 0.0, math.inf
        for i, (plan, res) in enumerate(zip(plans, chain)):
            if not isinstance(res, TrackingResult):   # the plant left its range: chatter of the worst kind
                problems.append(str(res))
                worst_ripple, saturated = math.inf, saturated + 1
                break
            moving = res.t < plan.duration
            windows = [~moving] if i else [moving, ~moving]
            for win in windows:
                sat, ripple = chatter(res.torque[win], sat_limit)
                saturated += sat
                worst_ripple = max(worst_ripple, ripple)
            if i == 0:
                err = float(np.max(np.abs(res.X - res.X_ref)[moving]))
            ends[i].append(float(abs(res.X[-1] - plan.transition.goal)))
        ripples.append(worst_ripple)
        errors.append(err)
    out: dict[str, Any] = {
        "draws": dr.count, "ripple_Nm": ripples, "error_m": errors, "saturated_samples": saturated,
        "ripple_max_Nm": max(ripples), "max_error_m": max(errors),
        "end_error_m": [max(e) if e else math.inf for e in ends],
        "f2_margin": 1.0 - max(ripples) / RIPPLE_LIMIT, "f3_margin": 1.0 - max(errors) / TRACKING_LIMIT,
    }
    if problems:
        out["error"] = problems[0]
    out["f2"] = bool(saturated == 0 and out["f2_margin"] >= MARGIN)
    out["f3"] = bool(out["f3_margin"] >= MARGIN)
    return out


def deadband_bound(rig: Rig, transitions: Sequence[Transition], gains: Any = None) -> dict[str, Any]:
    """F4's physical necessary condition, before any simulation: at every move's goal the plant's
    friction dead band (its true break-away friction: Coulomb scale × stiction ratio × the identified
    levels) fits inside the move's settling band. Where it does not, whether the move settles is
    decided by where stiction catches the payload — by what no rig controls — so F4 is no property of
    that rig. Returns ``pass``, ``ratio`` (the largest dead band / band) and ``move`` (its index)."""
    p = rig.params
    f = rig.coulomb_scale * rig.stiction_ratio
    true = dataclasses.replace(p, motor_coulomb=f * p.motor_coulomb, payload_coulomb=f * p.payload_coulomb)
    law = gains or rig.gains()
    ratios = [friction_deadband(tr.goal, law, true) / settling_band(tr) for tr in transitions]
    worst = int(np.argmax(ratios))
    return {"pass": bool(ratios[worst] <= 1.0), "ratio": float(ratios[worst]), "move": worst}


def fact_f4(rig: Rig, plans: dict[str, list[Trajectory | None]], draws: Draws | None = None,
            params: TSAParams | None = None, hold: float = DEFAULT_HOLD) -> tuple[dict[str, Any], dict[str, list]]:
    """F4: on every draw, every planner's chained run of the sequence settles at every move and
    ends within :data:`MARGIN` of its band to spare.

    Parameters
    ----------
    rig : Rig
    plans : planner name -> one Trajectory per move of the sequence (None: the planner failed on
        that move, which fails F4 for that planner)
    draws : Draws, optional — the realizations (default :class:`~.draws.Draws` ())
    params : TSAParams, optional — the plant's parameters (model error; default the rig's)
    hold : float — time after the slowest plan of each move in every record [s] (record lengths are
        those of the report, :func:`~.chains.record_holds`, so the runs serve its comparison too)

    Returns
    -------
    (record, tracks) — record: ``pass``, ``failures`` (text, one per failing planner: the first
    draw and move that does not settle or ends too near its band's edge), ``worst_end_ratio`` (max
    over draws, moves and planners of the final |X − X_f| over the band), ``margin`` (1 − that),
    ``unsettled`` (draws × moves that did not settle), ``draws``; tracks: planner -> per draw the
    TrackingResults (:func:`~.draws.track_chains`).
    """
    dr = draws or Draws()
    holds = record_holds(plans, hold)
    runs = track_chains(plans, holds, dr, **_options(rig, params))
    failures, worst, unsettled = [], 0.0, 0
    for name in sorted(plans, key=lambda n: n != "phase-plane"):   # bang-bang first
        first = None
        for d, chain in enumerate(runs[name]):
            for i, (traj, res) in enumerate(zip(plans[name], chain)):
                if traj is None:
                    first = first or f"{name} move {i + 1}: no plan"
                    continue
                if not isinstance(res, TrackingResult):
                    first = first or f"{name} draw {d} move {i + 1}: {res or 'not run (the plant left its range before)'}"
                    break
                m = res.metrics
                ratio = abs(res.X[-1] - traj.transition.goal) / m.band_m
                worst = max(worst, ratio)
                if not m.settled or ratio > 1.0 - MARGIN:
                    unsettled += not m.settled
                    first = first or (f"{name} draw {d} move {i + 1} ({traj.transition.start * 1e3:g}→"
                                      f"{traj.transition.goal * 1e3:g} mm): {'not settled' if not m.settled else 'settled'}, "
                                      f"end error {abs(res.X[-1] - traj.transition.goal) * 1e3:.3g} mm, band {m.band_m * 1e3:.3g} mm")
        if first:
            failures.append(first)
    return ({"pass": not failures, "failures": failures, "worst_end_ratio": float(worst), "margin": 1.0 - float(worst),
             "unsettled": unsettled, "draws": dr.count}, runs)


def check(rig: Rig, plans: dict[str, list[Trajectory | None]] | None = None, draws: Draws | None = None,
          transitions: Sequence[Transition] | None = None, runs: dict[str, Any] | None = None) -> dict[str, Any]:
    """F1–F4 of one configuration over the draws, in order, stopping at the first fact that fails.

    F4's dead-band bound (:func:`deadband_bound`, no simulation) is judged right after F1, before
    the simulated facts. ``plans`` are the registered planners' plans of the reference sequence
    (needed for F4; without them F4 is not evaluated); ``transitions`` the sequence's moves (default:
    those of ``plans``); ``runs``, if given, receives F4's tracked runs under ``"f4"``. Returns a
    JSON-ready dict: the rig (:meth:`Rig.as_dict`), ``f1``,
    ``f4_bound``, ``f2_f3``, ``f4`` (each fact's record, absent where not reached), ``admissible``
    and ``fails`` (the first fact that failed, or None).
    """
    out: dict[str, Any] = {"rig": rig.as_dict(), "fails": None, "admissible": False}
    out["f1"] = fact_f1(rig)
    if not out["f1"]["pass"]:
        out["fails"] = "F1"
        return out
    if transitions is None and plans:
        first = next(iter(plans.values()))
        transitions = [t.transition for t in first if t is not None]
    if transitions:
        out["f4_bound"] = deadband_bound(rig, transitions)
        if not out["f4_bound"]["pass"]:
            out["fails"] = "F4"
            return out
    out["f2_f3"] = fact_f2_f3(rig, draws)
    for fact in ("f2", "f3"):
        if not out["f2_f3"][fact]:
            out["fails"] = fact.upper()
            return out
    if plans is None:
        return out
    out["f4"], tracked = fact_f4(rig, plans, draws)
    if runs is not None:
        runs["f4"] = tracked
    if not out["f4"]["pass"]:
        out["fails"] = "F4"
        return out
    out["admissible"] = True
    return out


def verdicts(rec: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Per fact of a :func:`check` record (keys F1, F4-bound, F2, F3, F4): ``pass`` (None where not
    reached: :func:`check` stops at the first fact that fails), ``margin`` (room left: F1 in |z| to
    its limit, F2–F4 as a fraction of the limit) and one line of ``text`` (display units). One
    formatting for ``tsa-topp facts`` and the report."""
    out: dict[str, dict[str, Any]] = {}
    f1 = rec["f1"]
    out["F1"] = {"pass": f1["pass"], "margin": f1["margin"],
                 "text": f"worst closed-loop |z| {f1['worst_radius']:.5f} (limit {RADIUS_LIMIT})"}
    b = rec.get("f4_bound")
    out["F4-bound"] = {"pass": None if b is None else b["pass"], "margin": None if b is None else 1.0 - b["ratio"],
                       "text": "" if b is None else f"largest friction dead band {b['ratio']:.3f} x its move's settling band "
                                                     f"(move {b['move'] + 1}; must be <= 1)"}
    f = rec.get("f2_f3")
    out["F2"] = {"pass": None if f is None else f["f2"], "margin": None if f is None else f["f2_margin"],
                 "text": "" if f is None else f"worst torque ripple {f['ripple_max_Nm'] * 1e3:.3f} mN·m of {RIPPLE_LIMIT * 1e3:g} mN·m, "
                                              f"{f['saturated_samples']} saturated samples (room required {MARGIN:.0%})"}
    out["F3"] = {"pass": None if f is None else f["f3"], "margin": None if f is None else f["f3_margin"],
                 "text": "" if f is None else f"worst slow-plan error {f['max_error_m'] * 1e3:.4f} mm of {TRACKING_LIMIT * 1e3:g} mm "
                                              f"(room required {MARGIN:.0%})"}
    f4 = rec.get("f4")
    out["F4"] = {"pass": None if f4 is None else f4["pass"], "margin": None if f4 is None else f4["margin"],
                 "text": "" if f4 is None else (f"worst end error {f4['worst_end_ratio']:.3f} of the band, "
                                                f"{f4['unsettled']} unsettled (room required {MARGIN:.0%})"
                                                + (f"; first: {f4['failures'][0]}" if f4["failures"] else ""))}
    return out
