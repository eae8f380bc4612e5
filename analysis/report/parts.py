"""The typed results of the experiment's parts (:func:`~tsa_topp.analysis.report.experiment.run_experiment`).

Each part returns one frozen result; :meth:`to_json` gives its block of ``results.json`` (SI, the
unit in every key name), and :func:`~tsa_topp.analysis.report.experiment.results_of` puts the
blocks together in one place. Per-move and per-configuration records inside a block are the
JSON-ready mappings their producers document (:func:`~.experiment.plan_metrics`,
:func:`~.closed_loop.move_record`, :func:`~.claims.comparison_of`); nothing here changes a number.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

from tsa_topp import Trajectory

from ..testbed.simulate import TrackingResult

__all__ = ["Reference", "SequencePlans", "FactsResult", "TrackedSequence", "PlanTimes", "ParetoSweep", "Knee",
           "Pareto", "Comparison"]


@dataclass(frozen=True)
class Reference:
    """The exact bang-bang durations every ratio is taken against.

    Attributes
    ----------
    gridpoints : int — phase-plane grid K of t_f*
    tf_star_s : tuple[float, ...] — t_f* of every move [s]
    longest_index : int — index of the longest move
    """

    gridpoints: int
    tf_star_s: tuple[float, ...]
    longest_index: int

    def to_json(self) -> dict[str, Any]:
        return {"gridpoints": self.gridpoints, "tf_star_s": list(self.tf_star_s), "longest_index": self.longest_index}


@dataclass(frozen=True)
class SequencePlans:
    """Every planner's plan of every move.

    Attributes
    ----------
    trajectories : planner -> one Trajectory per move (None: the planner failed on it)
    records : planner -> one record per move: ``from_mm``, ``to_mm``, ``wall_time_s`` and either
        :func:`~.experiment.plan_metrics` or ``error`` (the planner's own error text)
    """

    trajectories: Mapping[str, tuple[Trajectory | None, ...]]
    records: Mapping[str, tuple[dict[str, Any], ...]]

    def to_json(self) -> dict[str, Any]:
        return {n: list(r) for n, r in self.records.items()}


@dataclass(frozen=True)
class FactsResult:
    """F1–F4 of the default rig judged by this run (``results["facts"]``).

    Attributes
    ----------
    admissible : bool — every fact holds; fails : str or None — the first fact that fails
    draws, seed : the realizations judged over
    verdicts : fact -> {pass, margin, text}; required_margin : the room each fact must leave
    planners : the planners F4 ran; records : the check's own record
    """

    admissible: bool
    fails: Any
    draws: int
    seed: int
    verdicts: Mapping[str, Any]
    required_margin: Mapping[str, float]
    planners: tuple[str, ...]
    records: Mapping[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {"admissible": self.admissible, "fails": self.fails, "draws": self.draws, "seed": self.seed,
                "verdicts": dict(self.verdicts), "required_margin": dict(self.required_margin),
                "planners": list(self.planners), "records": self.records}


@dataclass(frozen=True)
class TrackedSequence:
    """The sequence tracked under one controller over the draws.

    Attributes
    ----------
    controller : str — key of :data:`~.closed_loop.CONTROLLERS`
    moves : planner -> one :func:`~.closed_loop.move_record` per move (None: not tracked)
    kappa : planner -> κ_t / κ_P against the bang-bang reference (planned and tracked)
    table_longest : planner -> the row of the longest-move table
    setup : the simulated set-up of draw 0 (:func:`~.closed_loop.tracking_setup`), None if nothing tracked
    tracks : planner -> draw 0's run of every move (what the figures draw; not in results.json)
    """

    controller: str
    moves: Mapping[str, list[Any]]
    kappa: Mapping[str, Any]
    table_longest: Mapping[str, Any]
    setup: Mapping[str, Any] | None
    tracks: Mapping[str, list[TrackingResult | None]] = field(default_factory=dict, repr=False)

    def to_json(self, description: str | None = None) -> dict[str, Any]:
        """The ``lqr_schedule`` layout; ``description`` is the controller's text."""
        return {"controller": description or self.controller, "tracking_setup": self.setup,
                "tracking": dict(self.moves), "kappa": dict(self.kappa), "table_longest": dict(self.table_longest)}


@dataclass(frozen=True)
class PlanTimes:
    """Wall times of the planners on the longest move.

    Attributes
    ----------
    default : planner -> {median_s, min_s, max_s, repeats, first_call_s, tf_s} at default options, or {error}
    vs_n : planner -> {option, n, median_s, min_s, max_s, first_call_s, tf_s} over discretization sizes N
    """

    default: Mapping[str, Any]
    vs_n: Mapping[str, Any]

    def to_json(self) -> dict[str, Any]:
        return {"plan_times": dict(self.default), "plan_time_vs_n": dict(self.vs_n)}


@dataclass(frozen=True)
class Knee:
    """The smoothest swept plan with t_f ≤ (1 + tolerance) t_f*: option value, t_f [s], peak jerk [m/s³]."""

    value: float
    tf_s: float
    jerk_peak_1khz_m_s3: float

    def to_json(self) -> dict[str, float]:
        return {"value": self.value, "tf_s": self.tf_s, "jerk_peak_1khz_m_s3": self.jerk_peak_1khz_m_s3}


@dataclass(frozen=True)
class ParetoSweep:
    """One planner's smoothing option swept on the longest move (one entry per plan that succeeded).

    Attributes
    ----------
    option : str — the swept option; default : float — the centre of the sweep
    values : option values; tf_s [s], jerk_peak_m_s3 / jerk_peak_1khz_m_s3 [m/s³], jerk_sq_m2_s5 [m²/s⁵],
        feasible : per plan (:func:`~.experiment.plan_metrics`)
    knee : Knee or None
    """

    option: str
    default: float
    values: tuple[float, ...] = ()
    tf_s: tuple[float, ...] = ()
    jerk_peak_m_s3: tuple[float, ...] = ()
    jerk_peak_1khz_m_s3: tuple[float, ...] = ()
    jerk_sq_m2_s5: tuple[float, ...] = ()
    feasible: tuple[bool, ...] = ()
    knee: Knee | None = None

    def to_json(self) -> dict[str, Any]:
        return {"option": self.option, "default": self.default, "values": list(self.values), "tf_s": list(self.tf_s),
                "jerk_peak_m_s3": list(self.jerk_peak_m_s3), "jerk_peak_1khz_m_s3": list(self.jerk_peak_1khz_m_s3),
                "jerk_sq_m2_s5": list(self.jerk_sq_m2_s5), "feasible": list(self.feasible),
                "knee": None if self.knee is None else self.knee.to_json()}


@dataclass(frozen=True)
class Pareto:
    """The Pareto sweeps: t_f* of the longest move [s] and each planner's sweep."""

    tf_star_s: float
    planners: Mapping[str, ParetoSweep]

    def to_json(self) -> dict[str, Any]:
        return {"tf_star_s": self.tf_star_s, "planners": {n: s.to_json() for n, s in self.planners.items()}}


@dataclass(frozen=True)
class Comparison:
    """The comparison beyond the default rig's table (:mod:`.claims`).

    Attributes
    ----------
    rig : the default rig's unknowns; default_comparison : its comparison record (None: not tracked)
    claims_default, claims_default_draws : per smooth planner, the claims held on its medians and per draw
    ablation_focus : the planner the slack finding is told for; ablation_source : what the source tracked
    admissible, model_error, ablation : the three blocks of :mod:`.claims` (empty when not run)
    """

    rig: Mapping[str, Any]
    default_comparison: Mapping[str, Any] | None = None
    claims_default: Mapping[str, Any] = field(default_factory=dict)
    claims_default_draws: Mapping[str, Any] = field(default_factory=dict)
    ablation_focus: str | None = None
    ablation_source: Mapping[str, float] = field(default_factory=dict)
    admissible: Mapping[str, Any] = field(default_factory=dict)
    model_error: Mapping[str, Any] = field(default_factory=dict)
    ablation: Mapping[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"default_comparison": self.default_comparison, "claims_default": dict(self.claims_default),
                "claims_default_draws": dict(self.claims_default_draws), "ablation_focus": self.ablation_focus,
                "ablation_source": dict(self.ablation_source), "admissible": dict(self.admissible),
                "model_error": dict(self.model_error), "ablation": dict(self.ablation)}
