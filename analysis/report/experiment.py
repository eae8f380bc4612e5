"""The reference experiment of docs/model.md §5.2, run with every planner the registry knows.

:func:`run_experiment` plans the reference sequence (:mod:`tsa_topp.analysis.report.sequence`) with each planner of
:data:`tsa_topp.analysis.registry.PLANNERS`, judges each plan with :func:`tsa_topp.verify`, tracks it in the
simulated testbed under each controller of :data:`tsa_topp.analysis.report.closed_loop.CONTROLLERS` (the reference
gains: the headline keys ``tracking``, ``kappa``, ``table_longest``; the LQR gain schedule: the same
keys inside ``lqr_schedule``) over R realizations (:class:`~tsa_topp.analysis.testbed.draws.Draws`,
``ExperimentConfig.draws``: every tracked number is the median over the draws with its p5–p95
interval), judges the default rig's facts F1–F4 on this machine (``facts``), sweeps the linearized
loop over the stroke (:mod:`tsa_topp.analysis.report.closed_loop`), and measures plan times and the
smoothness/time trade-off. Each part returns a typed result (:mod:`.parts`: plans and sweeps by
:mod:`.measure`, tracked runs and facts by :mod:`.tracked`, the comparison beyond the default rig by
:mod:`.claims`); :func:`results_of` puts their ``to_json`` blocks together, once, into
``Experiment.results``: the JSON-ready dict (SI, unit in every key name) of every number the report
prints. The other fields keep the typed parts, the trajectories and the simulation outputs the
figures draw (draw 0 of the R).

A planner that fails on a move with the project's own error (:class:`tsa_topp.TSAToppError`:
infeasible, solver failure) is a result and is recorded with its message; any other exception is a
bug and propagates.
"""
from __future__ import annotations

import dataclasses
import sys
from dataclasses import dataclass, field
from typing import Any

from tsa_topp import InvalidParameterError, Limits, TSAParams, Trajectory, Transition, phase_plane_profile
from tsa_topp.phase_plane import PhasePlaneProfile

from .. import registry
from ..sweep import ProgressPrinter, stage, steps
from ..testbed import DEFAULT_DRAWS
from ..testbed.draws import Draws
from ..testbed.facts import Rig
from ..testbed.simulate import DEFAULT_HOLD, TrackingResult
from ..testbed.stability import StabilitySweep
from . import claims, closed_loop, measure, provenance, tracked
from .measure import KNEE_TOLERANCE, N_OPTIONS, REFERENCE_PLANNER, SWEEP_OPTIONS, plan_metrics
from .parts import Comparison, FactsResult, Pareto, PlanTimes, Reference, SequencePlans, TrackedSequence
from .sequence import longest_index, reference_sequence
from .tracked import TABLE_KEYS, TRACKED_KEYS, fact_problems

__all__ = ["ExperimentConfig", "Experiment", "run_experiment", "results_of", "plan_metrics", "REFERENCE_PLANNER",
           "N_OPTIONS", "SWEEP_OPTIONS", "PARTS", "TABLE_KEYS", "TRACKED_KEYS", "KNEE_TOLERANCE", "LQR_KEY",
           "fact_problems", "LABEL"]

_TF_STAR_GRIDPOINTS = 2000
#: The parts of the experiment after planning the sequence.
PARTS = ("facts", "tracking", "tracking_lqr", "plan_times", "pareto", "stability", "admissible", "model_error", "ablation",
         "pair")
#: results.json key of the block tracked under the LQR gain schedule (part ``tracking_lqr``).
LQR_KEY = "lqr_schedule"
#: The head of every progress line of the report.
LABEL = "tsa-topp report"


@dataclass(frozen=True)
class ExperimentConfig:
    """How much of the experiment to run.

    Attributes
    ----------
    quick : bool — reduced sequence and sweeps (the test-suite run, < 60 s)
    repeats : int — timed repetitions per plan-time measurement
    n_values : tuple[int, ...] — discretization sizes N of the plan-time figure
    sweep_factors : tuple[float, ...] — multiples of a planner's default swept option (Pareto)
    model_error_plants : int — seeded plants of the model-error set (:mod:`.claims`)
    ablations : tuple[str, ...] — names of :data:`.claims.ABLATIONS` to run
    workers : int — processes for the model-error and ablation runs
    draws : int — realizations R of every tracked run (default, model error, ablation, the facts):
        sensor noise, start offset and last-bit jitter drawn from seed 0
    """

    quick: bool = False
    repeats: int = 5
    n_values: tuple[int, ...] = (50, 100, 200, 400, 800)
    sweep_factors: tuple[float, ...] = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0, 30.0, 100.0)
    model_error_plants: int = claims.MODEL_ERROR_PLANTS
    ablations: tuple[str, ...] = tuple(claims.ABLATIONS)
    workers: int = 2
    draws: int = DEFAULT_DRAWS

    @classmethod
    def for_mode(cls, quick: bool) -> "ExperimentConfig":
        if quick:   # 4 draws keep the test suite's report fast; the report states R wherever it prints a spread
            return cls(quick=True, repeats=2, n_values=(50, 200), sweep_factors=(0.1, 1.0, 10.0),
                       model_error_plants=4, ablations=("default", "E7 reaction", "feedback ×0.5"), draws=4)
        return cls()


@dataclass
class Experiment:
    """Results of :func:`run_experiment`.

    Attributes
    ----------
    results : dict — JSON-ready numbers (SI), the single source of every number in the report
    transitions : list[Transition] — the sequence that was run
    plans : dict[str, list[Trajectory | None]] — per planner, one plan per transition (None: failed)
    tracks : dict[str, list[TrackingResult | None]] — per planner, draw 0's tracked run per transition
        under the reference gains (None: no plan, or the plant left its range); empty when not run
    lqr_tracks : dict[str, list[TrackingResult | None]] — the same under the LQR gain schedule
    runs : dict[str, list[list]] — per planner, per draw, per transition: every draw's run under the
        reference gains (as :func:`~tsa_topp.analysis.testbed.draws.track_chains` returns them)
    profile : PhasePlaneProfile — the exact bang-bang profile of the longest move
    stability : StabilitySweep or None — the reference gains' sweep (None when not run)
    pair_plans, pair_tracks : dict[str, list] — the antagonistic pair's plans and tracked runs per
        planner (part ``pair``, :mod:`.pair`; empty when not run)
    reference, sequence, facts, tracking, lqr, plan_times, pareto, comparison : the typed results of
        the parts (:mod:`.parts`; None: not run), whose ``to_json`` blocks make ``results``
    """

    results: dict[str, Any]
    transitions: list[Transition]
    plans: dict[str, list[Trajectory | None]] = field(default_factory=dict)
    tracks: dict[str, list[TrackingResult | None]] = field(default_factory=dict)
    lqr_tracks: dict[str, list[TrackingResult | None]] = field(default_factory=dict)
    runs: dict[str, list[list[Any]]] = field(default_factory=dict)
    profile: PhasePlaneProfile | None = None
    stability: StabilitySweep | None = None
    pair_plans: dict[str, list[Any]] = field(default_factory=dict)
    pair_tracks: dict[str, list[Any]] = field(default_factory=dict)
    reference: Reference | None = None
    sequence: SequencePlans | None = None
    facts: FactsResult | None = None
    tracking: TrackedSequence | None = None
    lqr: TrackedSequence | None = None
    plan_times: PlanTimes | None = None
    pareto: Pareto | None = None
    comparison: Comparison | None = None

    @property
    def longest(self) -> int:
        return longest_index(self.transitions)

    def smooth_planners(self) -> list[str]:
        """Smooth planners that produced a plan for the longest move, preferred order first."""
        order = ["ocp-jerk", "ocp", "ruckig"]
        names = [n for n in self.plans if registry.PLANNERS[n].smooth]
        names.sort(key=lambda n: order.index(n) if n in order else len(order))
        return [n for n in names if self.plans[n][self.longest] is not None]


def _progress(items, desc: str, enabled: bool):
    """The steps of a stage run here, one after the other (:func:`~tsa_topp.analysis.sweep.steps`:
    a bar on a terminal, a line with the count at the start, every 30 s and at the end in a log)."""
    return steps(items, f"{LABEL}: {desc}", enabled)


def _printer(desc: str, enabled: bool) -> ProgressPrinter | None:
    """The display of a stage whose tasks run in worker processes (one line per 30 s in a log)."""
    return ProgressPrinter(f"{LABEL}: {desc}", unit="config") if enabled else None


def _stage(desc: str, enabled: bool):
    """A stage that is one batch call or runs in worker processes: its start and its wall time."""
    return stage(f"{LABEL}: {desc}", enabled)


def _compare(exp: Experiment, cfg: ExperimentConfig, parts: tuple[str, ...], params: TSAParams, limits: Limits,
             show: bool, problems: list[str], draws: Draws) -> Comparison:
    """The comparison beyond the default rig (:mod:`.claims`): over the admissible set (stored
    calibration), under model error, ablation, each over ``draws``. ``default_comparison`` is the
    default rig's own (medians over the draws); ``claims_default`` counts a claim held on it when it
    holds on the medians, ``claims_default_draws`` on how many of its draws it holds."""
    smooth = [n for n in claims.compared_planners(exp.plans, REFERENCE_PLANNER) if n != REFERENCE_PLANNER]
    found: dict[str, Any] = {
        "rig": Rig(params=params).as_dict(),
        # the planner the slack finding is told for: the first smooth planner of the figures' order
        "ablation_focus": next((n for n in exp.smooth_planners() if n in smooth), None),
        "ablation_source": dict(claims.SOURCE_TRACKED)}
    if exp.runs and REFERENCE_PLANNER in exp.runs:
        rec = claims.comparison_of(exp.runs, REFERENCE_PLANNER, exp.longest)
        found["default_comparison"] = rec
        found["claims_default"] = {n: claims.claim_counts([rec], n, REFERENCE_PLANNER) for n in smooth}
        found["claims_default_draws"] = {n: claims.claim_draws(exp.runs, rec, n, REFERENCE_PLANNER, exp.longest)
                                         for n in smooth}
    if "admissible" in parts:
        adm = claims.admissible_block(params, limits, list(exp.plans), found.get("default_comparison"),
                                      sequence_mm=[[t.start * 1e3, t.goal * 1e3] for t in exp.transitions])
        problems += [f"admissible set: {n}" for n in adm.get("notes", [])]
        if adm.get("available"):
            adm["claims"] = {n: claims.claim_counts(adm["records"], n, REFERENCE_PLANNER) for n in smooth}
        found["admissible"] = adm
    usable = all(exp.plans.get(n) and all(t is not None for t in exp.plans[n])
                 for n in claims.compared_planners(exp.plans, REFERENCE_PLANNER)) and REFERENCE_PLANNER in exp.plans
    if not usable and ("model_error" in parts or "ablation" in parts):
        problems.append("model error and ablation not run: a compared planner failed on a move of the sequence")
        return Comparison(**found)
    if "model_error" in parts:
        me = claims.model_error(exp.plans, REFERENCE_PLANNER, exp.longest, cfg.model_error_plants, params,
                                workers=cfg.workers, default=found.get("default_comparison"), draws=draws,
                                progress=_printer(f"model error ({draws.count} draws per plant)", show))
        me["claims"] = {n: claims.claim_counts(me["records"], n, REFERENCE_PLANNER) for n in smooth}
        problems += [f"model error: {p}" for p in me["problems"]]
        found["model_error"] = me
    if "ablation" in parts:
        abl = claims.ablation(exp.plans, REFERENCE_PLANNER, exp.longest, cfg.ablations, params, workers=cfg.workers,
                              draws=draws, progress=_printer(f"ablation ({draws.count} draws per variant)", show))
        problems += [f"ablation {n}: {p}" for n, a in abl.items() for p in a["problems"]]
        found["ablation"] = abl
    return Comparison(**found)


def _tracked(exp: Experiment, controller: str, params: TSAParams, draws: Draws, show: bool, problems: list[str],
             runs: dict | None = None) -> tuple[TrackedSequence, dict]:
    """The sequence tracked under ``controller`` (``runs``: F4's runs of the default rig, the same call)."""
    if runs is None:
        with _stage(f"tracking at 1 kHz ({controller} gains, {len(exp.plans)} planners x {draws.count} draws, "
                    f"{len(exp.transitions)} moves each)", show):
            runs = tracked.track_runs(exp.sequence, draws, controller, params)
    elif show:
        print(f"{LABEL}: tracking at 1 kHz ({controller} gains): F4's runs of the default rig, already run",
              file=sys.stderr, flush=True)
    return tracked.track_sequence(exp.sequence, exp.reference, runs, controller, problems), runs


def results_of(exp: Experiment, meta: dict[str, Any], problems: list[str], stability: dict[str, Any],
               pair: dict[str, Any]) -> dict[str, Any]:
    """``results.json`` (before the writer adds its provenance): the parts' blocks, in one place."""
    ref = exp.tracking
    kappa = ref.kappa if ref is not None else tracked.kappas(exp.sequence, {})
    if ref is not None or exp.lqr is not None:
        meta["hold_s"] = DEFAULT_HOLD
    if ref is not None and ref.setup is not None:
        meta["tracking_setup"] = ref.setup
    comparison = exp.comparison
    meta["rig"] = dict(comparison.rig)
    empty_table = tracked.longest_table(exp.sequence, exp.reference, {})
    res: dict[str, Any] = {"meta": meta, "problems": problems, "reference": exp.reference.to_json(),
                           "plans": exp.sequence.to_json(), "tracking": dict(ref.moves) if ref else {}}
    res.update(exp.plan_times.to_json() if exp.plan_times else {"plan_times": {}, "plan_time_vs_n": {}})
    res["stability"] = stability
    res["pareto"] = exp.pareto.to_json()
    res[LQR_KEY] = exp.lqr.to_json(closed_loop.CONTROLLERS["lqr"]) if exp.lqr else {}
    res["facts"] = exp.facts.to_json() if exp.facts else {}
    res["kappa"] = kappa
    res.update(comparison.to_json())
    res["pair"] = pair
    res["table_longest"] = dict(ref.table_longest) if ref else empty_table
    return res


def run_experiment(
    params: TSAParams | None = None,
    limits: Limits | None = None,
    quick: bool = False,
    progress: bool = True,
    planners: list[str] | None = None,
    config: ExperimentConfig | None = None,
    parts: tuple[str, ...] = PARTS,
) -> Experiment:
    """Run the reference experiment.

    Parameters
    ----------
    params, limits : the TSA and its limits (defaults: the reference testbed, docs/model.md §1.3)
    quick : bool — the reduced sequence and sweeps
    progress : bool — progress on stderr (a bar per stage on a terminal, one line per step in a log)
    planners : list of registry names, optional — default: every registered planner
    config : ExperimentConfig, optional — overrides the sizes chosen by ``quick``
    parts : which parts of :data:`PARTS` to run besides planning the sequence (the notebooks run
        one or two); the results of a part left out are empty, ``meta.parts`` lists those run

    Returns
    -------
    Experiment

    Raises
    ------
    InvalidParameterError, InfeasibleTransitionError — the sequence cannot be built for these
        parameters and limits (e.g. the torque bound cannot hold the payload at 30 mm), or an
        unknown part. A planner's TSAToppError on a move is recorded, not raised.
    """
    unknown = sorted(set(parts) - set(PARTS))
    if unknown:
        raise InvalidParameterError(f"unknown experiment part(s) {', '.join(unknown)}; valid: {', '.join(PARTS)}")
    cfg = config or ExperimentConfig.for_mode(quick)
    params, limits = params or TSAParams(), limits or Limits()
    transitions = reference_sequence(params, limits, quick=cfg.quick)
    names = list(planners or registry.planner_names())
    for n in names:
        registry.get_planner(n)
    problems: list[str] = []
    meta = provenance.metadata(params, limits, transitions, names, cfg, parts)
    exp = Experiment({}, transitions)
    longest = exp.longest
    exp.profile = phase_plane_profile(transitions[longest], _TF_STAR_GRIDPOINTS)
    exp.reference = Reference(_TF_STAR_GRIDPOINTS, tuple(phase_plane_profile(tr, _TF_STAR_GRIDPOINTS).duration
                                                         for tr in transitions), longest)
    jobs = [(n, i) for n in names for i in range(len(transitions))]
    exp.sequence = measure.plan_sequence(transitions, names, _progress(jobs, "planning the sequence", progress),
                                         problems)
    exp.plans = {n: list(p) for n, p in exp.sequence.trajectories.items()}
    draws = Draws(cfg.draws)
    meta["draws"] = dataclasses.asdict(draws)
    f4_runs = None
    if "facts" in parts:
        with _stage(f"the default rig's facts F1-F4 over {draws.count} draws", progress):
            exp.facts, f4_runs = tracked.judge_facts(exp.sequence, transitions, params, draws, problems)
    if "tracking" in parts:
        # F4's runs are this very call (the default rig, these plans, draws and record lengths)
        exp.tracking, exp.runs = _tracked(exp, "reference", params, draws, progress, problems, f4_runs)
        exp.tracks = dict(exp.tracking.tracks)
    if "tracking_lqr" in parts:
        exp.lqr, _ = _tracked(exp, "lqr", params, draws, progress, problems)   # every draw's arrays: dropped
        exp.lqr_tracks = dict(exp.lqr.tracks)
    tr = transitions[longest]
    if "plan_times" in parts:
        exp.plan_times = measure.plan_times(tr, _progress(measure.time_jobs(names, cfg.n_values), "timing the planners",
                                                          progress), cfg.repeats, problems)
    sweeps = measure.sweep_jobs(names, cfg.sweep_factors) if "pareto" in parts else []
    exp.pareto = measure.pareto(tr, exp.reference.tf_star_s[longest], _progress(sweeps, "Pareto sweep", progress),
                                problems)
    stability: dict[str, Any] = {}
    if "stability" in parts:
        with _stage("linearized stability over the stroke", progress):
            exp.stability, stability = closed_loop.stability_record(params, 8 if cfg.quick else 40)
    exp.comparison = _compare(exp, cfg, parts, params, limits, progress, problems, draws)
    pair: dict[str, Any] = {}
    if "pair" in parts:
        from .pair import run_pair

        with _stage("the antagonistic pair: plans tracked on the simulated pair", progress):
            pair, exp.pair_plans, exp.pair_tracks = run_pair(cfg.quick, problems)
    exp.results = results_of(exp, meta, problems, stability, pair)
    return exp
