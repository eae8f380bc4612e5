"""The comparison beyond the default rig: over every admissible rig, under model error, and ablations.

- **Admissible set** (:func:`admissible_block`): read from the calibration data
  (:data:`tsa_topp.analysis.testbed.calibration.DATA_FILE`, written by ``tsa-topp calibrate``), which
  holds, for every configuration that meets the four rig facts, the planners' comparison computed from
  its F4 runs (the same chained runs and record lengths as this report). Nothing is re-run here; the
  block says when the data does not apply (other parameters, planners the calibration did not judge,
  a default that is no longer the code's).
- **Model error** (:func:`model_error`): :data:`MODEL_ERROR_PLANTS` seeded plants whose mass, inertia,
  friction levels and string stiffness are drawn uniformly within :data:`SPREADS` around the default
  rig, while the planner, the controller and the estimator keep the nominal model; each plant tracks
  the bang-bang and the smooth planners' sequences.
- **Ablation** (:func:`ablation`): the default rig with one part changed at a time (the reaction
  torque E7's, the estimator, the friction feedforward at rest, the gain reading, the identified
  friction), and the parts of the loop that could drive the string slack on the smooth plan
  (:data:`SLACK_ABLATIONS`: less or no feedback, no computation delay, ideal sensors, less string
  damping), with what the loop did on the longest move (:data:`LOOP_KEYS`).

Every configuration is tracked over the same realizations (:class:`~tsa_topp.analysis.testbed.draws.Draws`:
sensor noise, start offset, last-bit jitter) and yields the same comparison record
(:func:`tsa_topp.analysis.testbed.calibration.comparison_draws`: the medians over the draws, with their
p5–p95 intervals); a claim holds on a configuration when it holds on its medians
(:func:`claim_counts`), and :func:`distribution` turns a list of records into min / median / max with
their sizes.
"""
from __future__ import annotations

import dataclasses
import functools
import math
import statistics
from dataclasses import asdict
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from tsa_topp import TSAParams, Trajectory

from .. import registry
from ..testbed import calibration
from ..testbed.chains import record_holds
from ..testbed.draws import Draws, track_chains
from ..testbed.estimators import VelocityEstimator
from ..testbed.facts import Rig
from ..testbed.kalman import KalmanEstimator
from ..testbed.simulate import TrackingResult
from .closed_loop import chain_problems, kappa_t_kind, move_record, quantile_bounds

__all__ = ["MODEL_ERROR_PLANTS", "MODEL_ERROR_SEED", "SPREADS", "QUANTITIES", "draw_plants", "model_error",
           "admissible_block", "distribution", "ablation", "ABLATIONS", "SLACK_ABLATIONS", "SOURCE_TRACKED", "LOOP_KEYS",
           "compared_planners", "comparison_of", "CLAIMS", "claim_counts", "claim_draws", "kappa_t_holds",
           "RECORD_KEYS", "median_is_bound", "record_differences"]

#: Plants of the model-error set (full report; the quick one runs 4) and the seed of their draws.
MODEL_ERROR_PLANTS = 50
MODEL_ERROR_SEED = 13
#: Relative half-widths of the uniform draws around the default rig's plant, per TSAParams field.
SPREADS = {"mass": 0.10, "inertia": 0.20, "motor_coulomb": 0.30, "payload_coulomb": 0.30,
           "motor_viscous": 0.30, "payload_viscous": 0.30, "k_radial": 0.30, "k_axial": 0.30}
#: Quantities of the distributions: (key, where it is, label with unit, display scale).
QUANTITIES = (
    ("kappa_t", "kappa", "κ_t over the sequence [-]", 1.0),
    ("kappa_P", "kappa", "κ_P over the sequence [-]", 1.0),
    ("settling_time_s", "longest", "actual t_f, 5→30 mm [ms]", 1e3),
    ("overshoot_pct", "longest", "overshoot, 5→30 mm [%]", 1.0),
    ("slack_time_s", "longest", "slack time, 5→30 mm [ms]", 1e3),
    ("tension_min_N", "longest", "min tension, 5→30 mm [N]", 1.0),
    ("rms_power_W", "longest", "RMS power, 5→30 mm [W]", 1.0),
)


def compared_planners(names: Iterable[str], reference: str) -> list[str]:
    """The reference (bang-bang) planner and the registry's smooth ones, in registry order."""
    return [n for n in names if n == reference or registry.PLANNERS[n].smooth]


def median_is_bound(record: dict[str, Any], name: str, key: str) -> bool:
    """Whether a record's median of ``key`` for ``name`` is a bound rather than a value: κ_t unless
    it is exact on every draw (:func:`~.closed_loop.kappa_t_kind`), the settling time where the
    median reads a censored draw (:func:`~.closed_loop.quantile_bounds`). Records without the counts
    (the calibration's: F4 passed, every draw settled) hold values."""
    if key == "kappa_t":
        return kappa_t_kind(record.get("kappa", {}).get(name, {}).get("kappa_t_kinds")) not in (None, "exact")
    if key == "settling_time_s":
        censored = record.get("longest_censored", {}).get(name, 0)
        return quantile_bounds(record.get("draws", 1), censored)[1]
    return False


def distribution(records: Sequence[dict[str, Any]], default: dict[str, Any] | None = None) -> dict[str, Any]:
    """Per planner and quantity of :data:`QUANTITIES`: ``default`` (from ``default``, a comparison
    record, if given), ``min``, ``median``, ``max`` over the defined values of ``records`` (each a
    configuration's median over its draws), ``n`` (how many were defined), ``bounds`` (how many were
    left out because the configuration's median is a bound: κ_t where a draw's moves did not all
    settle, an actual t_f where the median draw did not settle) and ``of`` (records compared)."""
    out: dict[str, Any] = {}
    names = list(dict.fromkeys(n for r in records for part in ("longest", "kappa") for n in r.get(part, {})))
    for name in names:
        entry = {}
        for key, part, _, _ in QUANTITIES:
            vals, bounds = [], 0
            for r in records:
                v = r.get(part, {}).get(name, {}).get(key)
                if v is None or not np.isfinite(v):
                    continue
                if median_is_bound(r, name, key):
                    bounds += 1
                else:
                    vals.append(float(v))
            if not vals and not bounds and not (default and name in default.get(part, {})):
                continue
            d = (default or {}).get(part, {}).get(name, {}).get(key)
            entry[key] = {"default": d, "n": len(vals), "bounds": bounds,
                          "of": sum(name in r.get(part, {}) for r in records),
                          "min": min(vals) if vals else None, "median": statistics.median(vals) if vals else None,
                          "max": max(vals) if vals else None}
        out[name] = entry
    return out


#: The keys of a comparison record that the model-error records keep (JSON-ready, no runs).
RECORD_KEYS = ("longest", "longest_spread", "longest_censored", "kappa", "kappa_spread", "held", "draws")


def comparison_of(runs: dict[str, list[list]], reference: str, longest: int) -> dict[str, Any]:
    """:func:`calibration.comparison_draws` over the planners whose every draw tracked every move
    (``runs``: planner -> per draw -> per move, as :func:`~tsa_topp.analysis.testbed.draws.track_chains`
    returns), with ``settled_all`` (per planner: every move settled on every draw) and
    ``longest_censored`` (per planner: draws on which move ``longest`` did not settle), and per κ
    entry ``kappa_t_kind`` (:func:`~.closed_loop.kappa_t_kind`). Empty
    ``longest`` and ``kappa`` when the reference did not track every move on every draw."""
    ok = {n: chains for n, chains in runs.items()
          if chains and all(isinstance(r, TrackingResult) for ch in chains for r in ch)}
    if reference not in ok:
        return {"longest": {}, "kappa": {}, "draws": len(next(iter(runs.values()), []))}
    out = calibration.comparison_draws(ok, reference, longest)
    for k in out["kappa"].values():
        k["kappa_t_kind"] = kappa_t_kind(k["kappa_t_kinds"])
    out["settled_all"] = {n: all(r.metrics.settled for ch in chains for r in ch) for n, chains in ok.items()}
    out["longest_censored"] = {n: sum(not ch[longest].metrics.settled for ch in chains) for n, chains in ok.items()}
    return out


# --- model error -----------------------------------------------------------------------------------
def draw_plants(n: int, seed: int = MODEL_ERROR_SEED, params: TSAParams | None = None) -> list[TSAParams]:
    """``n`` plants' parameters, each field of :data:`SPREADS` drawn uniformly within ±spread of
    ``params`` (default: the identified ones), seeded."""
    base = params or TSAParams()
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        out.append(dataclasses.replace(base, **{f: getattr(base, f) * (1.0 + rng.uniform(-s, s))
                                                for f, s in SPREADS.items()}))
    return out


_JOB: dict[str, Any] = {}


def _plant_job(plant: TSAParams) -> dict[str, Any]:
    j = _JOB
    runs = track_chains(j["plans"], j["holds"], j["draws"], **j["rig"].options(plant))
    rec = comparison_of(runs, j["reference"], j["longest"])
    rec["problems"] = chain_problems(runs)
    return rec


def _with_job(func: Callable, item: Any, state: dict[str, Any]) -> Any:
    _JOB.clear()
    _JOB.update(state)
    return func(item)


def _map(func: Callable, items: list, workers: int, state: dict[str, Any], progress: Callable | None = None) -> list:
    """``func`` over ``items`` sharing ``state`` (the plans), by :func:`~tsa_topp.analysis.sweep.run_tasks`:
    ``workers`` forked processes, or the Dask scheduler of ``TSA_TOPP_SCHEDULER`` when it is set;
    ``progress`` is called after every item (:class:`~tsa_topp.analysis.sweep.ProgressPrinter`)."""
    from ..sweep import run_tasks, scheduler_from

    return run_tasks(functools.partial(_with_job, func), items, shared=state, workers=max(1, workers),
                     scheduler=scheduler_from(None), label="report", progress=progress)


def model_error(plans: dict[str, list[Trajectory | None]], reference: str, longest: int, n: int,
                params: TSAParams | None = None, seed: int = MODEL_ERROR_SEED, workers: int = 2,
                rig: Rig | None = None, default: dict[str, Any] | None = None,
                draws: Draws | None = None, progress: Callable | None = None) -> dict[str, Any]:
    """The comparison on ``n`` drawn plants (:func:`draw_plants`), the default rig's firmware, each
    plant over the same realizations.

    Parameters
    ----------
    plans : every planner's plans of the sequence (record lengths are set by all of them, as in the
        report); only the reference and the smooth planners are tracked
    reference : the bang-bang planner; longest : index of the 5 → 30 mm move
    n, seed : plants and seed; params : the identified parameters; workers : processes
    rig : the rig whose plant is perturbed (default: the default rig)
    default : the default rig's own comparison record (the ``default`` of the distribution)
    draws : Draws, optional — the realizations every plant is tracked over (default :class:`Draws` ())
    progress : callable, optional — called after every plant (:func:`~tsa_topp.analysis.sweep.run_tasks`)

    Returns
    -------
    dict — ``plants`` (n), ``seed``, ``spreads``, ``draws`` (the drawn fields per plant, SI; the
    name predates realizations), ``realizations`` (R per plant), ``records`` (one comparison per
    plant: :data:`RECORD_KEYS`), ``distribution`` (:func:`distribution`), ``settled_all`` (plants on
    which every move of every compared planner settled on every draw), ``problems``.
    """
    params = params or TSAParams()
    rig = rig or Rig(params=params)
    realizations = draws or Draws()
    plants = draw_plants(n, seed, params)
    names = compared_planners(plans, reference)
    state = {"plans": {k: plans[k] for k in names}, "holds": {k: v for k, v in record_holds(plans).items() if k in names},
             "rig": rig, "reference": reference, "longest": longest, "draws": realizations}
    records = _map(_plant_job, plants, workers, state, progress)
    return {"plants": n, "seed": seed, "spreads": dict(SPREADS), "base_rig": rig.as_dict(),
            "draws": [{f: getattr(p, f) for f in SPREADS} for p in plants], "realizations": realizations.count,
            "records": [{k: r[k] for k in RECORD_KEYS if k in r} for r in records],
            "distribution": distribution(records, default),
            "settled_all": sum(bool(r.get("settled_all")) and all(r["settled_all"].values()) for r in records),
            "problems": [p for r in records for p in r["problems"]]}


# --- admissible set --------------------------------------------------------------------------------
def admissible_block(params: TSAParams, limits, planners: Sequence[str], default_record: dict[str, Any] | None,
                     data: dict[str, Any] | None = None, sequence_mm: Sequence | None = None) -> dict[str, Any]:
    """The admissible set as the report shows it, from the stored calibration (``data``: default the
    package's file). ``default_record`` is this report's own comparison on the default rig.

    Returns a dict with ``available`` (False: no data, or other parameters or limits — with
    ``reason``), ``count``, ``configurations`` (the unknowns of each), ``records`` (the comparison on
    each, same order), ``fails`` (configurations per first failing fact), ``default`` and ``rule``,
    ``distribution``, ``draws`` (the realizations each configuration was judged over), ``source``
    (when and how the data was made, how long it ran), ``same_sequence``
    (the report ran the calibration's sequence; ``sequence_mm``: the report's, default: assumed the
    same) and ``notes`` (where the data is older than the code or not comparable).
    """
    data = calibration.load() if data is None else data
    if data is None:
        return {"available": False, "reason": "no calibration data: run tsa-topp calibrate"}
    meta = data["meta"]
    # fields added since the data was written take their defaults (a file without the load spring's
    # fields is a calibration of a device without a load spring)
    if {**asdict(TSAParams()), **meta["params_SI"]} != asdict(params) or meta["limits_SI"] != asdict(limits):
        return {"available": False, "reason": "the stored calibration is for the reference parameters and limits; "
                                              "run tsa-topp calibrate --params FILE for these"}
    notes = []
    missing = [n for n in planners if n not in meta["planners"]]
    if missing:
        notes.append(f"the calibration did not judge planner(s) {', '.join(missing)} (F4): re-run tsa-topp calibrate")
    code_default = _code_default()
    if data["default"]["configuration"] != code_default:
        notes.append(f"the calibration's default {data['default']['configuration']} is not the code's {code_default}")
    confs = data["admissible"]["configurations"]
    same = sequence_mm is None or [list(map(float, m)) for m in sequence_mm] == meta["sequence_mm"]
    if not same:   # e.g. the quick report: its sequence is not the calibration's, compare like with like
        notes.append("this report's sequence is not the calibration's: the admissible-set numbers are over the "
                     "full reference sequence, and their default is the calibration's own run of the default rig")
        default_record = next((c["comparison"] for c in confs
                               if {k: c[k] for k in calibration.GRID} == data["default"]["configuration"]), None)
    stored = next((c["comparison"] for c in confs if {k: c[k] for k in calibration.GRID} == code_default), None)
    if same and stored is not None and default_record:
        diff = record_differences(stored, default_record)
        if diff:   # the stored data and this run disagree on the same rig: say where, largest first
            notes.append("the stored calibration's run of the default rig is not this run's (other code, another "
                         "machine or other draws wrote it; the admissible-set numbers are the stored ones): "
                         + "; ".join(diff[:4]) + (f"; {len(diff) - 4} more values differ" if len(diff) > 4 else ""))
    return {"available": True, "same_sequence": same, "count": data["admissible"]["count"],
            "configurations": [{k: c[k] for k in calibration.GRID} for c in confs],
            "total": len(calibration.configuration_rows(data)), "fails": data["fails"],
            "default": data["default"]["configuration"], "rule": data["default"]["rule"],
            "grid": meta["grid"], "draws": meta.get("draws"),
            "source": {k: meta.get(k) for k in ("generated_utc", "command", "runtime_s", "workers")},
            "distribution": distribution([c["comparison"] for c in confs], default_record),
            "notes": notes, "records": [c["comparison"] for c in confs]}


def record_differences(stored: dict[str, Any], mine: dict[str, Any], rel: float = 1e-9) -> list[str]:
    """Where two comparison records of one configuration disagree beyond ``rel`` (the last bits a
    JSON round trip keeps exactly): one text per value, the largest relative difference first;
    a different number of draws is said first."""
    out: list[tuple[float, str]] = []
    if stored.get("draws") != mine.get("draws"):
        out.append((math.inf, f"draws {stored.get('draws')} stored, {mine.get('draws')} here"))
    labels = {"kappa_t": "κ_t", "kappa_P": "κ_P", "settling_time_s": "actual t_f [s]", "overshoot_pct": "overshoot [%]",
              "tension_min_N": "min tension [N]", "slack_time_s": "slack [s]", "rms_power_W": "RMS power [W]"}
    for part, keys in (("kappa", ("kappa_t", "kappa_P")), ("longest", calibration.COMPARED_KEYS)):
        for name, rec in stored.get(part, {}).items():
            for key in keys:
                a, b = rec.get(key), mine.get(part, {}).get(name, {}).get(key)
                if a is None or b is None or abs(a - b) <= rel * max(abs(a), abs(b)):
                    continue
                what = labels.get(key, key) + (" of " if part == "kappa" else " on the longest move of ")
                out.append((abs(a - b) / max(abs(a), abs(b)), f"{what}{name} {a:.4g} stored, {b:.4g} here"))
    return [text for _, text in sorted(out, key=lambda x: -x[0])]


def _code_default() -> dict[str, Any]:
    """The default rig of the code, in the calibration's terms (estimator by its grid name)."""
    rig = Rig()
    name = next((n for n, e in calibration.ESTIMATORS.items() if e == rig.estimator), rig.estimator.label)
    return {"units": rig.units, "estimator": name, "damping_ratio": rig.damping_ratio,
            "stiffness_scale": rig.stiffness_scale, "coulomb_scale": rig.coulomb_scale,
            "stiction_ratio": rig.stiction_ratio}


# --- ablation --------------------------------------------------------------------------------------
def _replace(**changes) -> Callable[[Rig], tuple[Rig, dict[str, Any]]]:
    return lambda rig: (dataclasses.replace(rig, **changes), {})


def _no_disturbances(rig: Rig) -> tuple[Rig, dict[str, Any]]:
    est = rig.estimator if isinstance(rig.estimator, KalmanEstimator) else KalmanEstimator()
    return dataclasses.replace(rig, estimator=dataclasses.replace(est, disturbances=False)), {}


def _gain_scale(scale: float) -> Callable[[Rig], tuple[Rig, dict[str, Any]]]:
    # the rig's own E17 law with every feedback gain scaled; τ* is untouched
    return lambda rig: (rig, {"gains": dataclasses.replace(rig.gains(), scale=scale)})


def _ideal_sensors(rig: Rig) -> tuple[Rig, dict[str, Any]]:
    # both encoders without quantization, and no noise drawn on them (the draws' own noise level)
    return rig, {"sensors": rig.sensors().ideal(), "draws": {"encoder_noise": 0.0}}


#: The default rig with one thing changed: name -> (what changed, rig -> (changed rig, track
#: options)). The options are those of :func:`~tsa_topp.analysis.testbed.draws.track_chains` and
#: replace the rig's own (``gains``, ``sensors``); ``draws`` holds changed fields of the draws.
ABLATIONS: dict[str, tuple[str, Callable[[Rig], tuple[Rig, dict[str, Any]]]]] = {
    "default": ("the default rig", _replace()),
    "E7 reaction": ("the plant's reaction torque is E7's (J + ½ C′ T) T at every tension, not its potential's",
                    _replace(reaction="E7")),
    "raw difference": ("velocities by the raw backward difference, positions as read (fails F2)",
                       _replace(estimator=VelocityEstimator())),
    "no disturbance states": ("the Kalman filter without its two disturbance states", _no_disturbances),
    "friction feedforward at rest": ("the plan's friction terms kept in τ* while the reference is at rest "
                                     "(the testbed before issue 13)", lambda rig: (rig, {"rest_friction": True})),
    "identified Coulomb friction": ("Coulomb scale 1: the identified τ_c, F_c", _replace(coulomb_scale=1.0)),
    "gain reading mNm-Jm": ("the E17 gains read with J in m/rad (the previous default reading)",
                            _replace(units="mNm-Jm")),
    "feedback ×0.5": ("every E17 feedback gain halved (the reference gains with scale 0.5), τ* unchanged",
                      _gain_scale(0.5)),
    "feedforward only": ("no feedback at all (gains scale 0): the plan's τ* alone", _gain_scale(0.0)),
    "no computation delay": ("the command acts over the period it was computed in (no sample of delay)",
                             lambda rig: (rig, {"delay": 0})),
    "ideal sensors": ("both encoders ideal: no quantization and no sensor noise", _ideal_sensors),
    "string damping ζ_s 0.4": ("string damping ζ_s 0.4 in the plant and the Kalman filter's design (the "
                               "previous default, which F4 now rejects)", _replace(damping_ratio=0.4)),
}
#: The ablations that look for what drives the string slack on the smooth plan (issue 20): name ->
#: the part of the loop it takes away or weakens (the report's words).
SLACK_ABLATIONS = {
    "feedback ×0.5": "half the feedback",
    "feedforward only": "no feedback",
    "no computation delay": "no computation delay",
    "ideal sensors": "no sensor noise or quantization",
    "string damping ζ_s 0.4": "less string damping",
}
#: What the source reports for its tracked smooth plan (issue 20): the string taut, the torque
#: within the motor's rating — the disagreement the slack ablations explain.
SOURCE_TRACKED = {"tension_min_N": 4.0, "torque_abs_max_Nm": 35e-3}
#: Quantities of the longest move kept per planner and ablation (``loop``): what the loop did.
LOOP_KEYS = ("slack_time_s", "slack_after_tf_s", "tension_min_N", "feedback_max_Nm", "saturated_samples",
             "torque_min_Nm", "torque_max_Nm", "overshoot_pct", "settling_time_s")


def _loop_record(runs: Sequence[Any]) -> dict[str, Any] | None:
    """:data:`LOOP_KEYS` of one move over the draws (medians, ``spread``, the draws' counts)."""
    rec = move_record(runs)
    if rec is None:
        return None
    return {**{k: rec[k] for k in LOOP_KEYS}, "spread": {k: rec["spread"][k] for k in LOOP_KEYS},
            **{k: rec[k] for k in ("slack_draws", "settled_draws", "settling_bounds", "draws")}}


def _ablation_job(name: str) -> dict[str, Any]:
    j = _JOB
    rig, options = ABLATIONS[name][1](j["rig"])
    opts = {**rig.options(), **options}   # an ablation's option replaces the rig's (its gains, its sensors)
    draws = dataclasses.replace(j["draws"], **opts.pop("draws", {}))
    runs = track_chains(j["plans"], j["holds"], draws, **opts)
    rec = comparison_of(runs, j["reference"], j["longest"])
    rec["problems"] = chain_problems(runs)
    rec["settled"] = {n: sum(isinstance(r, TrackingResult) and r.metrics.settled for ch in chains for r in ch)
                      for n, chains in runs.items()}
    rec["moves"] = len(next(iter(j["plans"].values())))
    rec["draws"] = draws.count
    rec["loop"] = {n: _loop_record([ch[j["longest"]] for ch in chains]) for n, chains in runs.items()}
    rec["rig"] = rig.as_dict()
    rec["options"] = sorted(options)
    return rec


def ablation(plans: dict[str, list[Trajectory | None]], reference: str, longest: int,
             names: Sequence[str] | None = None, params: TSAParams | None = None, workers: int = 2,
             draws: Draws | None = None, progress: Callable | None = None) -> dict[str, Any]:
    """The comparison with one part of the default rig changed at a time (:data:`ABLATIONS`), each
    over the same realizations ``draws`` (default :class:`Draws` (); an ablation may change them);
    ``progress`` is called after every variant.

    Returns name -> {``change`` (text), ``rig``, ``options`` (the track options it changed),
    ``longest``, ``longest_spread``, ``longest_censored``, ``kappa`` (medians over the draws, κ_t's
    kinds), ``kappa_spread``, ``held``, ``settled`` (move-draws settled per planner), ``moves``,
    ``draws``, ``loop`` (per planner, :data:`LOOP_KEYS` of the longest move over the draws),
    ``problems``}.
    """
    names = list(names or ABLATIONS)
    compared = compared_planners(plans, reference)
    state = {"plans": {k: plans[k] for k in compared},
             "holds": {k: v for k, v in record_holds(plans).items() if k in compared},
             "rig": Rig(params=params or TSAParams()), "reference": reference, "longest": longest,
             "draws": draws or Draws()}
    recs = _map(_ablation_job, names, workers, state, progress)
    keys = ("rig", "options", "longest", "longest_spread", "longest_censored", "kappa", "kappa_spread", "held",
            "settled", "moves", "draws", "loop", "problems")
    return {n: {"change": ABLATIONS[n][0], **{k: r.get(k, {}) for k in keys}} for n, r in zip(names, recs)}


#: The published claims, checked per configuration: (name, key, part, test against the bang-bang
#: value b or a constant, text). A smooth plan "holds" the claim on a configuration when the test is
#: true there; ties do not count.
CLAIMS = (
    ("settles sooner", "kappa_t", "kappa", lambda v, b: v > 1.0, "κ_t > 1 (settles sooner over the sequence)"),
    ("less energy", "kappa_P", "kappa", lambda v, b: v > 1.0, "κ_P > 1 (less motor energy over the sequence)"),
    ("less overshoot", "overshoot_pct", "longest", lambda v, b: v < b, "less overshoot on 5→30 mm"),
    ("less slack", "slack_time_s", "longest", lambda v, b: v < b, "less slack time on 5→30 mm"),
    ("higher min tension", "tension_min_N", "longest", lambda v, b: v > b, "higher minimum tension on 5→30 mm"),
)


def kappa_t_holds(value: float | None, kinds: dict[str, int] | None) -> bool | None:
    """Whether κ_t > 1 holds for a median over draws that may be a bound (:func:`~.closed_loop.kappa_t_kind`):
    an exact median decides; a lower bound decides only above 1, an upper bound only at or below 1;
    None where the median does not tell (or there is none)."""
    if value is None or not np.isfinite(value):
        return None
    kind = kappa_t_kind(kinds) or "exact"   # a record without kinds holds exact values
    if kind == "exact":
        return value > 1.0
    if kind == "lower":
        return True if value > 1.0 else None
    if kind == "upper":
        return False if value <= 1.0 else None
    return None


def claim_counts(records: Sequence[dict[str, Any]], planner: str, reference: str) -> dict[str, list[int]]:
    """Per claim of :data:`CLAIMS`: [configurations where ``planner`` holds it on the medians over the
    draws, where it is decided there] (κ_t: :func:`kappa_t_holds`)."""
    out = {}
    for name, key, part, test, _ in CLAIMS:
        k = n = 0
        for r in records:
            v = r.get(part, {}).get(planner, {}).get(key)
            b = r.get("longest", {}).get(reference, {}).get(key) if part == "longest" else None
            if key == "kappa_t":
                verdict = kappa_t_holds(v, r.get("kappa", {}).get(planner, {}).get("kappa_t_kinds"))
            else:
                verdict = None if v is None or (part == "longest" and b is None) else bool(test(v, b))
            if verdict is None:
                continue
            n += 1
            k += verdict
        out[name] = [k, n]
    return out


def claim_draws(runs: dict[str, list[list]], record: dict[str, Any], planner: str, reference: str,
                longest: int) -> dict[str, list[int] | None]:
    """Per claim of :data:`CLAIMS`, on one configuration: [draws on which ``planner`` holds it, draws].

    κ claims from the record's ``held`` (:func:`calibration.comparison_draws`: κ_t > 1 counts where
    the draw's κ_t is exact or a lower bound); the claims on move ``longest`` compared draw by draw
    with the reference's same draw (the same noise: common random numbers). None where ``planner``
    has no record (a run of it did not complete)."""
    if planner not in record.get("kappa", {}):
        return {name: None for name, *_ in CLAIMS}
    draws = record["draws"]
    out: dict[str, list[int] | None] = {}
    for name, key, part, test, _ in CLAIMS:
        if part == "kappa":
            out[name] = [int(round(record["held"][planner][key] * draws)), draws]
            continue
        pairs = [(s[longest].metrics, b[longest].metrics) for s, b in zip(runs[planner], runs[reference])]
        out[name] = [sum(bool(test(getattr(s, key), getattr(b, key))) for s, b in pairs), len(pairs)]
    return out
