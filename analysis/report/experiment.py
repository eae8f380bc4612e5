"""The reference experiment of docs/model.md §5.2, run with every planner the registry knows.

:func:`run_experiment` plans the reference sequence (:mod:`tsa_topp.analysis.report.sequence`) with each planner of
:data:`tsa_topp.analysis.registry.PLANNERS`, judges each plan with :func:`tsa_topp.verify`, tracks it in the
simulated testbed under each controller of :data:`tsa_topp.analysis.report.closed_loop.CONTROLLERS` (the reference
gains: the headline keys ``tracking``, ``kappa``, ``table_longest``; the LQR gain schedule: the same
keys inside ``lqr_schedule``) over R realizations (:class:`~tsa_topp.analysis.testbed.draws.Draws`,
``ExperimentConfig.draws``: every tracked number is the median over the draws with its p5–p95
interval), judges the default rig's facts F1–F4 on this machine (``facts``), sweeps the linearized
loop over the stroke (:mod:`tsa_topp.analysis.report.closed_loop`), and measures plan times and the
smoothness/time trade-off. It returns an :class:`Experiment`: ``results`` is a JSON-ready dict (SI,
unit in every key name) holding every number the report prints, the other fields keep the
trajectories and simulation outputs the figures draw (draw 0 of the R).

A planner that fails on a move with the project's own error (:class:`tsa_topp.TSAToppError`:
infeasible, solver failure) is a result and is recorded with its message; any other exception is a
bug and propagates.
"""
from __future__ import annotations

import dataclasses
import inspect
import statistics
import sys
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tsa_topp import (InvalidParameterError, Limits, TSAParams, TSAToppError, Trajectory, Transition,
                      phase_plane_profile, verify)
from tsa_topp.ocp.pareto import jerk_metrics
from tsa_topp.phase_plane import PhasePlaneProfile

from .. import registry
from ..testbed import DEFAULT_DRAWS, facts
from ..testbed.chains import record_holds
from ..testbed.draws import Draws, track_chains
from ..testbed.facts import Rig
from ..testbed.simulate import DEFAULT_HOLD, TrackingResult
from ..testbed.stability import StabilitySweep
from . import claims, closed_loop, provenance
from .sequence import longest_index, reference_sequence

__all__ = ["ExperimentConfig", "Experiment", "run_experiment", "plan_metrics", "REFERENCE_PLANNER",
           "N_OPTIONS", "SWEEP_OPTIONS", "PARTS", "TABLE_KEYS", "TRACKED_KEYS", "KNEE_TOLERANCE", "LQR_KEY",
           "fact_problems"]

#: The bang-bang plan every ratio is taken against (exact time-optimal, docs/model.md §2.3).
REFERENCE_PLANNER = "phase-plane"
#: Option that sets a planner's discretization size N, by preference.
N_OPTIONS = ("intervals", "gridpoints")
#: Option swept for the Pareto front, by preference, with the fallback centre of the sweep when the
#: planner's signature gives no positive default (``ocp`` defaults to w_x = 0): payload-space weight
#: (1e-4 lengthens the 5 -> 30 mm ``ocp`` plan by ~0.5 %), jerk in m/s³.
SWEEP_OPTIONS = {"smoothing_weight": 1e-4, "max_jerk": 500.0}
_TF_STAR_GRIDPOINTS = 2000
#: The knee of a Pareto sweep: the smoothest plan with t_f ≤ (1 + this) t_f* (issue 4's definition).
KNEE_TOLERANCE = 0.05
#: The parts of the experiment after planning the sequence.
PARTS = ("facts", "tracking", "tracking_lqr", "plan_times", "pareto", "stability", "admissible", "model_error", "ablation",
         "pair")
#: results.json key of the block tracked under the LQR gain schedule (part ``tracking_lqr``).
LQR_KEY = "lqr_schedule"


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

    @property
    def longest(self) -> int:
        return longest_index(self.transitions)

    def smooth_planners(self) -> list[str]:
        """Smooth planners that produced a plan for the longest move, preferred order first."""
        order = ["ocp-jerk", "ocp", "ruckig"]
        names = [n for n in self.plans if registry.PLANNERS[n].smooth]
        names.sort(key=lambda n: order.index(n) if n in order else len(order))
        return [n for n in names if self.plans[n][self.longest] is not None]


def plan_metrics(traj: Trajectory) -> dict[str, Any]:
    """Model quantities of a plan (not tracked): extremes, RMS power, energy, jerk.

    Returns
    -------
    dict — ``tf_s``, ``feasible``, ``max_violation``, ``tension_min_N``, ``tension_max_N``,
    ``torque_min_Nm``, ``torque_max_Nm``, ``rms_power_W`` (sqrt of the time mean of (τ θ̇)² over
    [0, t_f]), ``abs_energy_J`` (∫|τ θ̇| dt, the integrand of E19), ``accel_jump_max_m_s2``, and the
    jerk measures of :func:`tsa_topp.ocp.pareto.jerk_metrics` (one definition for the project):
    ``jerk_peak_m_s3`` / ``jerk_sq_m2_s5`` in continuous time (inf where Ẍ jumps) and
    ``jerk_peak_1khz_m_s3`` / ``jerk_sq_1khz_m2_s5`` from 1 kHz samples (finite for every plan).
    """
    rep = verify(traj)
    smp = traj.dense(4000)
    t = smp.t
    P = smp.power
    tf = traj.duration
    return {
        "tf_s": tf,
        "feasible": rep.feasible,
        "max_violation": rep.max_violation,
        "tension_min_N": float(np.min(smp.tension)),
        "tension_max_N": float(np.max(smp.tension)),
        "torque_min_Nm": float(np.min(smp.torque)),
        "torque_max_Nm": float(np.max(smp.torque)),
        "rms_power_W": float(np.sqrt(np.trapezoid(P * P, t) / tf)),
        "abs_energy_J": float(np.trapezoid(np.abs(P), t)),
        "accel_jump_max_m_s2": rep.accel_jump_max,
        **_jerk(traj),
    }


def _jerk(traj: Trajectory) -> dict[str, float]:
    m = jerk_metrics(traj)
    return {"jerk_peak_m_s3": m["jerk_peak"], "jerk_sq_m2_s5": m["jerk_sq"],
            "jerk_peak_1khz_m_s3": m["jerk_peak_1khz"], "jerk_sq_1khz_m2_s5": m["jerk_sq_1khz"]}


def _call(name: str, tr: Transition, **options) -> tuple[Trajectory | None, float, str | None]:
    """Plan with the registry; (trajectory, wall time [s], error text of a TSAToppError)."""
    t0 = time.perf_counter()
    try:
        traj = registry.plan(tr, name, **options)
    except TSAToppError as exc:  # the planner's own verdict on this move: a result (anything else: a bug)
        return None, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}"
    return traj, time.perf_counter() - t0, None


def _option_default(spec: registry.PlannerSpec, option: str) -> float | None:
    par = inspect.signature(spec.function).parameters.get(option)
    if par is None or not isinstance(par.default, (int, float)) or isinstance(par.default, bool):
        return None
    return float(par.default) if par.default > 0 else None


def _progress(iterable, desc: str, enabled: bool, total: int | None = None):
    """A tqdm bar on a terminal; without one (CI, a log file) one line per stage, never the
    carriage-return flood of a bar redrawn into a file."""
    if not enabled:
        return iterable
    if not sys.stderr.isatty():
        n = total if total is not None else (len(iterable) if hasattr(iterable, "__len__") else None)
        print(f"tsa-topp report: {desc}" + (f" ({n} runs)" if n is not None else ""), file=sys.stderr, flush=True)
        return iterable
    from tqdm import tqdm

    return tqdm(iterable, desc=desc, total=total, leave=False, unit="run")


def _stage(desc: str, enabled: bool) -> None:
    """One progress line for a stage that runs in worker processes (no per-run bar)."""
    if enabled:
        print(f"tsa-topp report: {desc}", file=sys.stderr, flush=True)


def _plan_sequence(exp: Experiment, names: list[str], show: bool, problems: list[str]) -> None:
    res = exp.results
    res["plans"] = {}
    jobs = [(n, i) for n in names for i in range(len(exp.transitions))]
    for name in names:
        exp.plans[name] = [None] * len(exp.transitions)
        res["plans"][name] = [None] * len(exp.transitions)
    for name, i in _progress(jobs, "planning the sequence", show):
        tr = exp.transitions[i]
        traj, wall, err = _call(name, tr)
        rec: dict[str, Any] = {"from_mm": tr.start * 1e3, "to_mm": tr.goal * 1e3, "wall_time_s": wall}
        if err is None:
            rec.update(plan_metrics(traj))
            if not rec["feasible"]:
                problems.append(f"{name} {rec['from_mm']:g}->{rec['to_mm']:g} mm: plan fails verify "
                                f"(max violation {rec['max_violation']:.3g})")
            exp.plans[name][i] = traj
        else:
            rec["error"] = err
            problems.append(f"{name} {rec['from_mm']:g}->{rec['to_mm']:g} mm: {err}")
        res["plans"][name][i] = rec


def _track_sequence(exp: Experiment, draws: Draws, show: bool, problems: list[str], controller: str = "reference",
                    params: TSAParams | None = None, runs: dict | None = None) -> tuple[dict, dict[str, Any]]:
    """Track every planner's sequence under ``controller`` over ``draws``: (runs, per-move records).

    One :func:`~tsa_topp.analysis.testbed.draws.track_chains` call (every planner's chains and draws
    side by side) on the default rig with the controller's gains; the records are
    :func:`~.closed_loop.move_record` (medians over the draws, intervals, censored settling).
    ``runs``: the same call already made (F4's runs of the default rig, :func:`_facts`)."""
    if runs is None:
        opts = Rig(params=params or TSAParams()).options()
        if controller != "reference":
            opts["gains"] = closed_loop.controller_gains(controller, params or TSAParams())
        _stage(f"tracking at 1 kHz ({controller} gains, {len(exp.plans)} planners x {draws.count} draws)", show)
        runs = track_chains(exp.plans, record_holds(exp.plans, DEFAULT_HOLD), draws, **opts)
    else:
        _stage(f"tracking at 1 kHz ({controller} gains): F4's runs of the default rig", show)
    found = closed_loop.chain_problems(runs)
    problems += found if controller == "reference" else [f"{controller} gains: {p}" for p in found]
    exp.results["meta"]["hold_s"] = DEFAULT_HOLD
    moves = range(len(exp.transitions))
    return runs, {n: [closed_loop.move_record([ch[i] for ch in chains]) for i in moves] for n, chains in runs.items()}


def _draw0(runs: dict[str, list[list]]) -> dict[str, list[TrackingResult | None]]:
    """Draw 0's runs (what the figures draw): None where that draw did not track the move."""
    return {n: [r if isinstance(r, TrackingResult) else None for r in chains[0]] for n, chains in runs.items()}


def _setup(tracks: dict) -> dict[str, Any] | None:
    first = next((r for runs in tracks.values() for r in runs if r is not None), None)
    return None if first is None else closed_loop.tracking_setup(first)


def _kappas(exp: Experiment, runs: dict[str, list[list]]) -> dict[str, Any]:
    """κ_t (E18) and κ_P (E19) of every other planner against the bang-bang reference: planned from
    the plans, tracked per draw from ``runs`` (one controller's) and summarized over the draws."""
    out: dict[str, Any] = {}
    ref = exp.results["plans"].get(REFERENCE_PLANNER)
    if ref is None:
        return out
    for name in exp.plans:
        if name == REFERENCE_PLANNER:
            continue
        rows = exp.results["plans"][name]
        pairs = [(b, s) for b, s in zip(ref, rows) if "error" not in b and "error" not in s]
        entry: dict[str, Any] = {"smooth": registry.PLANNERS[name].smooth, "transitions": len(pairs),
                                 "of": len(rows), "kappa_t_plan": None, "kappa_P_plan": None}
        if pairs:
            entry["kappa_t_plan"] = float(np.mean([b["tf_s"] / s["tf_s"] for b, s in pairs]))
            entry["kappa_P_plan"] = float(sum(b["abs_energy_J"] for b, _ in pairs)
                                          / sum(s["abs_energy_J"] for _, s in pairs))
        entry.update(closed_loop.kappas(runs.get(REFERENCE_PLANNER, []), runs.get(name, [])))
        out[name] = entry
    return out


def _facts(exp: Experiment, params: TSAParams, draws: Draws, show: bool,
           problems: list[str]) -> tuple[dict[str, Any], dict | None]:
    """F1–F4 of the default rig judged on this machine over ``draws`` (:func:`~tsa_topp.analysis.testbed.facts.check`,
    F4 over this report's planners and sequence): (record, F4's runs or None). Every fact that fails
    is a problem of the run: the stored calibration admitted this rig on the machine that wrote it."""
    _stage(f"the default rig's facts F1-F4 over {draws.count} draws", show)
    found: dict[str, Any] = {}
    rec = facts.check(Rig(params=params), exp.plans, draws, exp.transitions, found)
    verdicts = facts.verdicts(rec)
    out = {"admissible": rec["admissible"], "fails": rec["fails"], "draws": draws.count, "seed": draws.seed,
           "verdicts": verdicts, "required_margin": {"F1": facts.RADIUS_LIMIT, "F2-F4": facts.MARGIN},
           "planners": list(exp.plans), "records": rec}
    problems += fact_problems(out)
    return out, found.get("f4")


def fact_problems(record: dict[str, Any]) -> list[str]:
    """One line per fact of a ``results["facts"]`` record that fails (the Problems of a run; the
    report prints them from the record too, so a stored results.json says what it holds)."""
    if not record:
        return []
    verdicts = record["verdicts"]
    unjudged = [n for n, v in verdicts.items() if v["pass"] is None]
    return [f"the default rig fails fact {name} on this machine ({record['draws']} draws): {v['text']}"
            + (f"; not judged after it: {', '.join(unjudged)}" if unjudged else "")
            for name, v in verdicts.items() if v["pass"] is False]


def _timed(name: str, tr: Transition, repeats: int, **options) -> dict[str, Any]:
    """First call (may build and cache a solver) timed apart from ``repeats`` further calls."""
    traj, first, err = _call(name, tr, **options)
    if err is not None:
        return {"error": err}
    times = []
    for _ in range(repeats):
        traj, wall, err = _call(name, tr, **options)
        if err is not None:
            return {"error": err}
        times.append(wall)
    return {"median_s": statistics.median(times), "min_s": min(times), "max_s": max(times),
            "repeats": repeats, "first_call_s": first, "tf_s": traj.duration}


def _plan_times(exp: Experiment, cfg: ExperimentConfig, show: bool, problems: list[str]) -> None:
    tr = exp.transitions[exp.longest]
    res = exp.results
    res["plan_times"], res["plan_time_vs_n"] = {}, {}
    jobs: list[tuple[str, str | None, int | None]] = []
    for name in exp.plans:
        jobs.append((name, None, None))
        opt = next((o for o in N_OPTIONS if o in registry.PLANNERS[name].options), None)
        if opt is not None:
            jobs += [(name, opt, n) for n in cfg.n_values]
    for name, opt, n in _progress(jobs, "timing the planners", show):
        if opt is None:
            res["plan_times"][name] = _timed(name, tr, cfg.repeats)
            continue
        entry = res["plan_time_vs_n"].setdefault(name, {"option": opt, "n": [], "median_s": [], "min_s": [],
                                                       "max_s": [], "first_call_s": [], "tf_s": []})
        rec = _timed(name, tr, cfg.repeats, **{opt: n})
        if "error" in rec:
            problems.append(f"{name} with {opt}={n}: {rec['error']}")
            continue
        entry["n"].append(n)
        for k in ("median_s", "min_s", "max_s", "first_call_s", "tf_s"):
            entry[k].append(rec[k])


def _pareto(exp: Experiment, cfg: ExperimentConfig, show: bool, problems: list[str]) -> None:
    tr = exp.transitions[exp.longest]
    res = exp.results
    res["pareto"] = {"tf_star_s": res["reference"]["tf_star_s"][exp.longest], "planners": {}}
    jobs = []
    for name in exp.plans:
        spec = registry.PLANNERS[name]
        opt = next((o for o in SWEEP_OPTIONS if o in spec.options), None)
        if opt is None:
            continue
        centre = _option_default(spec, opt) or SWEEP_OPTIONS[opt]
        res["pareto"]["planners"][name] = {"option": opt, "default": centre, "values": [], "tf_s": [],
                                           "jerk_peak_m_s3": [], "jerk_peak_1khz_m_s3": [],
                                           "jerk_sq_m2_s5": [], "feasible": []}
        jobs += [(name, opt, centre * f) for f in cfg.sweep_factors]
    for name, opt, value in _progress(jobs, "Pareto sweep", show):
        traj, _, err = _call(name, tr, **{opt: value})
        if err is not None:
            problems.append(f"Pareto {name} {opt}={value:.4g}: {err}")
            continue
        m = plan_metrics(traj)
        entry = res["pareto"]["planners"][name]
        entry["values"].append(value)
        for k in ("tf_s", "jerk_peak_m_s3", "jerk_peak_1khz_m_s3", "jerk_sq_m2_s5", "feasible"):
            entry[k].append(m[k])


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
    progress : bool — tqdm progress bars on stderr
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
    res: dict[str, Any] = {
        "meta": provenance.metadata(params, limits, transitions, names, cfg, parts),
        "problems": problems,
    }
    exp = Experiment(res, transitions)
    exp.profile = phase_plane_profile(transitions[exp.longest], _TF_STAR_GRIDPOINTS)
    tf_star = [phase_plane_profile(tr, _TF_STAR_GRIDPOINTS).duration for tr in transitions]
    res["reference"] = {"gridpoints": _TF_STAR_GRIDPOINTS, "tf_star_s": tf_star, "longest_index": exp.longest}
    _plan_sequence(exp, names, progress, problems)
    res["tracking"], res["plan_times"], res["plan_time_vs_n"], res["stability"] = {}, {}, {}, {}
    res["pareto"] = {"tf_star_s": tf_star[exp.longest], "planners": {}}
    res[LQR_KEY] = {}
    draws = Draws(cfg.draws)
    res["meta"]["draws"] = dataclasses.asdict(draws)
    res["facts"], f4_runs = {}, None
    if "facts" in parts:
        res["facts"], f4_runs = _facts(exp, params, draws, progress, problems)
    if "tracking" in parts:
        # F4's runs are this very call (the default rig, these plans, draws and record lengths)
        exp.runs, res["tracking"] = _track_sequence(exp, draws, progress, problems, "reference", params, f4_runs)
        exp.tracks = _draw0(exp.runs)
        setup = _setup(exp.tracks)
        if setup is not None:
            res["meta"]["tracking_setup"] = setup
    res["kappa"] = _kappas(exp, exp.runs)
    if "tracking_lqr" in parts:
        lqr_runs, tracking = _track_sequence(exp, draws, progress, problems, "lqr", params)
        exp.lqr_tracks = _draw0(lqr_runs)
        res[LQR_KEY] = {"controller": closed_loop.CONTROLLERS["lqr"], "tracking_setup": _setup(exp.lqr_tracks),
                        "tracking": tracking, "kappa": _kappas(exp, lqr_runs)}
        del lqr_runs   # every draw's arrays: only draw 0's are drawn
    if "plan_times" in parts:
        _plan_times(exp, cfg, progress, problems)
    if "pareto" in parts:
        _pareto(exp, cfg, progress, problems)
    if "stability" in parts:
        exp.stability, res["stability"] = closed_loop.stability_record(params, 8 if cfg.quick else 40)
    _claims(exp, cfg, parts, params, limits, progress, problems, draws)
    res["pair"] = {}
    if "pair" in parts:
        from .pair import run_pair

        _stage("the antagonistic pair: plans tracked on the simulated pair", progress)
        res["pair"], exp.pair_plans, exp.pair_tracks = run_pair(cfg.quick, problems)
    res["table_longest"] = _longest_table(exp, res["tracking"])
    if res[LQR_KEY]:
        res[LQR_KEY]["table_longest"] = _longest_table(exp, res[LQR_KEY]["tracking"])
    _knees(exp)
    return exp


#: Columns of the per-planner table on the longest move: (key, source preference).
TABLE_KEYS = ("tf_calc_s", "tf_over_star", "tf_actual_s", "overshoot_pct", "tension_min_N", "tension_max_N",
              "torque_min_Nm", "torque_max_Nm", "rms_power_W", "slack_time_s")


def _claims(exp: Experiment, cfg: ExperimentConfig, parts: tuple[str, ...], params: TSAParams, limits: Limits,
            show: bool, problems: list[str], draws: Draws) -> None:
    """The comparison beyond the default rig (:mod:`.claims`): over the admissible set (stored
    calibration), under model error, ablation, each over ``draws``. ``default_comparison`` is the
    default rig's own (medians over the draws); ``claims_default`` counts a claim held on it when it
    holds on the medians, ``claims_default_draws`` on how many of its draws it holds."""
    res = exp.results
    res["meta"]["rig"] = Rig(params=params).as_dict()
    res["default_comparison"], res["claims_default"], res["claims_default_draws"] = None, {}, {}
    smooth = [n for n in claims.compared_planners(exp.plans, REFERENCE_PLANNER) if n != REFERENCE_PLANNER]
    # the planner the slack finding is told for: the first smooth planner of the figures' order
    res["ablation_focus"] = next((n for n in exp.smooth_planners() if n in smooth), None)
    res["ablation_source"] = dict(claims.SOURCE_TRACKED)
    if exp.runs and REFERENCE_PLANNER in exp.runs:
        rec = claims.comparison_of(exp.runs, REFERENCE_PLANNER, exp.longest)
        res["default_comparison"] = rec
        res["claims_default"] = {n: claims.claim_counts([rec], n, REFERENCE_PLANNER) for n in smooth}
        res["claims_default_draws"] = {n: claims.claim_draws(exp.runs, rec, n, REFERENCE_PLANNER, exp.longest)
                                       for n in smooth}
    res["admissible"], res["model_error"], res["ablation"] = {}, {}, {}
    if "admissible" in parts:
        res["admissible"] = claims.admissible_block(params, limits, list(exp.plans), res["default_comparison"],
                                                    sequence_mm=res["meta"]["sequence_mm"])
        problems += [f"admissible set: {n}" for n in res["admissible"].get("notes", [])]
        if res["admissible"].get("available"):
            recs = res["admissible"]["records"]
            res["admissible"]["claims"] = {n: claims.claim_counts(recs, n, REFERENCE_PLANNER) for n in smooth}
    usable = all(exp.plans.get(n) and all(t is not None for t in exp.plans[n])
                 for n in claims.compared_planners(exp.plans, REFERENCE_PLANNER)) and REFERENCE_PLANNER in exp.plans
    if not usable and ("model_error" in parts or "ablation" in parts):
        problems.append("model error and ablation not run: a compared planner failed on a move of the sequence")
        return
    if "model_error" in parts:
        _stage(f"model error ({cfg.model_error_plants} plants x {draws.count} draws)", show)
        res["model_error"] = claims.model_error(exp.plans, REFERENCE_PLANNER, exp.longest, cfg.model_error_plants,
                                                params, workers=cfg.workers, default=res["default_comparison"],
                                                draws=draws)
        res["model_error"]["claims"] = {n: claims.claim_counts(res["model_error"]["records"], n, REFERENCE_PLANNER)
                                        for n in smooth}
        problems += [f"model error: {p}" for p in res["model_error"]["problems"]]
    if "ablation" in parts:
        _stage(f"ablation ({len(cfg.ablations)} variants x {draws.count} draws)", show)
        res["ablation"] = claims.ablation(exp.plans, REFERENCE_PLANNER, exp.longest, cfg.ablations, params,
                                          workers=cfg.workers, draws=draws)
        problems += [f"ablation {n}: {p}" for n, a in res["ablation"].items() for p in a["problems"]]


def _knees(exp: Experiment) -> None:
    """The knee of each Pareto sweep: the smoothest swept plan with t_f ≤ (1 + KNEE_TOLERANCE) t_f*."""
    tf_star = exp.results["pareto"]["tf_star_s"]
    for e in exp.results["pareto"]["planners"].values():
        pts = [i for i, t in enumerate(e["tf_s"]) if t <= (1 + KNEE_TOLERANCE) * tf_star
               and e["jerk_peak_1khz_m_s3"][i] is not None]
        i = min(pts, key=lambda i: e["jerk_peak_1khz_m_s3"][i]) if pts else None
        e["knee"] = None if i is None else {"value": e["values"][i], "tf_s": e["tf_s"][i],
                                            "jerk_peak_1khz_m_s3": e["jerk_peak_1khz_m_s3"][i]}


#: The tracked columns of the longest-move table: table key -> key of a move record.
TRACKED_KEYS = {"tf_actual_s": "settling_time_s", "overshoot_pct": "overshoot_pct", "slack_time_s": "slack_time_s",
                "tension_min_N": "tension_min_N", "tension_max_N": "tension_max_N", "torque_min_Nm": "torque_min_Nm",
                "torque_max_Nm": "torque_max_Nm", "rms_power_W": "rms_power_W"}


def _longest_table(exp: Experiment, tracking: dict[str, Any]) -> dict[str, Any]:
    """One row per planner on the longest move: tracked values (from ``tracking``, per-move records
    of one controller: medians over the draws, their [p5, p95] under ``spread``) when tracked, else
    planned ones. ``tf_actual_s`` is the median of the censored settling times (``settling_bounds``:
    which of p5, median, p95 are lower bounds); ``settled_draws`` of ``draws`` settled."""
    i = exp.longest
    rows: dict[str, Any] = {}
    for name in exp.plans:
        plan = exp.results["plans"][name][i]
        if "error" in plan:
            rows[name] = {"error": plan["error"], "tf_over_star": None, **{k: None for k in TABLE_KEYS}}
            continue
        trk = (tracking.get(name) or [None] * (i + 1))[i]
        row = {"tf_calc_s": plan["tf_s"], "source": "tracked" if trk else "plan",
               "tf_over_star": plan["tf_s"] / exp.results["reference"]["tf_star_s"][i]}
        for key, mkey in TRACKED_KEYS.items():   # no actual t_f, overshoot or slack from a plan
            row[key] = trk[mkey] if trk else plan.get(mkey) if mkey.startswith(("tension", "torque", "rms")) else None
        if trk:
            row["spread"] = {key: trk["spread"][mkey] for key, mkey in TRACKED_KEYS.items()}
            row.update({k: trk[k] for k in ("settled", "settled_draws", "draws", "settling_bounds", "slack_draws")})
            if not trk["settled"]:  # how the unsettled draws end (medians over all draws)
                row.update(stuck=trk["stuck"], stuck_draws=trk["stuck_draws"], end_error_m=trk["end_error_m"],
                           band_m=trk["band_m"])
        rows[name] = row
    return rows

