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
  friction).

Each yields, per configuration, the same comparison record
(:func:`tsa_topp.analysis.testbed.calibration.comparison`); :func:`distribution` turns a list of them
into min / median / max with their sizes.
"""
from __future__ import annotations

import dataclasses
import functools
import statistics
from dataclasses import asdict
from typing import Any, Callable, Iterable, Sequence

import numpy as np

from tsa_topp import TSAParams, Trajectory

from .. import registry
from ..testbed import calibration
from ..testbed.chains import record_holds, track_plans
from ..testbed.estimators import VelocityEstimator
from ..testbed.facts import Rig
from ..testbed.kalman import KalmanEstimator

__all__ = ["MODEL_ERROR_PLANTS", "MODEL_ERROR_SEED", "SPREADS", "QUANTITIES", "draw_plants", "model_error",
           "admissible_block", "distribution", "ablation", "ABLATIONS", "compared_planners", "comparison_of",
           "CLAIMS", "claim_counts"]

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


def distribution(records: Sequence[dict[str, Any]], default: dict[str, Any] | None = None) -> dict[str, Any]:
    """Per planner and quantity of :data:`QUANTITIES`: ``default`` (from ``default``, a comparison
    record, if given), ``min``, ``median``, ``max`` over the defined values of ``records`` and ``n``
    (how many were defined: κ_t is undefined when a move did not settle)."""
    out: dict[str, Any] = {}
    names = list(dict.fromkeys(n for r in records for part in ("longest", "kappa") for n in r.get(part, {})))
    for name in names:
        entry = {}
        for key, part, _, _ in QUANTITIES:
            vals = [r[part][name][key] for r in records if name in r.get(part, {})]
            vals = [float(v) for v in vals if v is not None and np.isfinite(v)]
            if not vals and not (default and name in default.get(part, {})):
                continue
            d = (default or {}).get(part, {}).get(name, {}).get(key)
            entry[key] = {"default": d, "n": len(vals), "of": sum(name in r.get(part, {}) for r in records),
                          "min": min(vals) if vals else None, "median": statistics.median(vals) if vals else None,
                          "max": max(vals) if vals else None}
        out[name] = entry
    return out


def comparison_of(tracks: dict[str, list], reference: str, longest: int) -> dict[str, Any]:
    """:func:`calibration.comparison` where every run exists; κ_t left undefined (None) when a move
    of either side did not settle (E18 needs every settling time)."""
    ok = {n: runs for n, runs in tracks.items() if runs and all(r is not None for r in runs)}
    if reference not in ok:
        return {"longest": {}, "kappa": {}}
    out = calibration.comparison(ok, reference, longest)
    settled = {n: all(r.metrics.settled for r in runs) for n, runs in ok.items()}
    for name, k in out["kappa"].items():
        if not (settled[name] and settled[reference]):
            k["kappa_t"] = None
    out["settled_all"] = settled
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
    problems: list[str] = []
    tracks = track_plans(j["plans"], problems, holds=j["holds"], **j["rig"].options(plant))
    rec = comparison_of(tracks, j["reference"], j["longest"])
    rec["problems"] = problems
    return rec


def _with_job(func: Callable, item: Any, state: dict[str, Any]) -> Any:
    _JOB.clear()
    _JOB.update(state)
    return func(item)


def _map(func: Callable, items: list, workers: int, state: dict[str, Any]) -> list:
    """``func`` over ``items`` sharing ``state`` (the plans), by :func:`~tsa_topp.analysis.sweep.run_tasks`:
    ``workers`` forked processes, or the Dask scheduler of ``TSA_TOPP_SCHEDULER`` when it is set."""
    from ..sweep import run_tasks, scheduler_from

    return run_tasks(functools.partial(_with_job, func), items, shared=state, workers=max(1, workers),
                     scheduler=scheduler_from(None), label="report")


def model_error(plans: dict[str, list[Trajectory | None]], reference: str, longest: int, n: int,
                params: TSAParams | None = None, seed: int = MODEL_ERROR_SEED, workers: int = 2,
                rig: Rig | None = None, default: dict[str, Any] | None = None) -> dict[str, Any]:
    """The comparison on ``n`` drawn plants (:func:`draw_plants`), the default rig's firmware.

    Parameters
    ----------
    plans : every planner's plans of the sequence (record lengths are set by all of them, as in the
        report); only the reference and the smooth planners are tracked
    reference : the bang-bang planner; longest : index of the 5 → 30 mm move
    n, seed : plants and seed; params : the identified parameters; workers : processes
    rig : the rig whose plant is perturbed (default: the default rig)
    default : the default rig's own comparison record (the ``default`` of the distribution)

    Returns
    -------
    dict — ``plants`` (n), ``seed``, ``spreads``, ``draws`` (the drawn fields per plant, SI),
    ``records`` (one comparison per plant), ``distribution`` (:func:`distribution`), ``settled_all``
    (plants on which every move of every compared planner settled), ``problems``.
    """
    params = params or TSAParams()
    rig = rig or Rig(params=params)
    draws = draw_plants(n, seed, params)
    names = compared_planners(plans, reference)
    state = {"plans": {k: plans[k] for k in names}, "holds": {k: v for k, v in record_holds(plans).items() if k in names},
             "rig": rig, "reference": reference, "longest": longest}
    records = _map(_plant_job, draws, workers, state)
    return {"plants": n, "seed": seed, "spreads": dict(SPREADS), "base_rig": rig.as_dict(),
            "draws": [{f: getattr(p, f) for f in SPREADS} for p in draws],
            "records": [{k: r[k] for k in ("longest", "kappa")} for r in records],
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
    ``distribution``, ``source`` (when and how the data was made, how long it ran), ``same_sequence``
    (the report ran the calibration's sequence; ``sequence_mm``: the report's, default: assumed the
    same) and ``notes`` (where the data is older than the code or not comparable).
    """
    data = calibration.load() if data is None else data
    if data is None:
        return {"available": False, "reason": "no calibration data: run tsa-topp calibrate"}
    meta = data["meta"]
    if meta["params_SI"] != asdict(params) or meta["limits_SI"] != asdict(limits):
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
    return {"available": True, "same_sequence": same, "count": data["admissible"]["count"],
            "configurations": [{k: c[k] for k in calibration.GRID} for c in confs],
            "total": len(calibration.configuration_rows(data)), "fails": data["fails"],
            "default": data["default"]["configuration"], "rule": data["default"]["rule"],
            "grid": meta["grid"],
            "source": {k: meta.get(k) for k in ("generated_utc", "command", "runtime_s", "workers")},
            "distribution": distribution([c["comparison"] for c in confs], default_record),
            "notes": notes, "records": [c["comparison"] for c in confs]}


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


#: The default rig with one thing changed: name -> (what changed, rig -> (changed rig, track options)).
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
}


def _ablation_job(name: str) -> dict[str, Any]:
    j = _JOB
    rig, options = ABLATIONS[name][1](j["rig"])
    problems: list[str] = []
    tracks = track_plans(j["plans"], problems, holds=j["holds"], **rig.options(), **options)
    rec = comparison_of(tracks, j["reference"], j["longest"])
    rec["problems"] = problems
    rec["settled"] = {n: sum(r is not None and r.metrics.settled for r in runs) for n, runs in tracks.items()}
    rec["moves"] = len(next(iter(j["plans"].values())))
    rec["rig"] = rig.as_dict()
    return rec


def ablation(plans: dict[str, list[Trajectory | None]], reference: str, longest: int,
             names: Sequence[str] | None = None, params: TSAParams | None = None, workers: int = 2) -> dict[str, Any]:
    """The comparison with one part of the default rig changed at a time (:data:`ABLATIONS`).

    Returns name -> {``change`` (text), ``rig``, ``longest``, ``kappa`` (κ_t None where a move did not
    settle), ``settled`` (moves settled per planner), ``moves``, ``problems``}.
    """
    names = list(names or ABLATIONS)
    compared = compared_planners(plans, reference)
    state = {"plans": {k: plans[k] for k in compared},
             "holds": {k: v for k, v in record_holds(plans).items() if k in compared},
             "rig": Rig(params=params or TSAParams()), "reference": reference, "longest": longest}
    recs = _map(_ablation_job, names, workers, state)
    return {n: {"change": ABLATIONS[n][0], **{k: r[k] for k in ("rig", "longest", "kappa", "settled", "moves", "problems")}}
            for n, r in zip(names, recs)}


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


def claim_counts(records: Sequence[dict[str, Any]], planner: str, reference: str) -> dict[str, list[int]]:
    """Per claim of :data:`CLAIMS`: [configurations where ``planner`` holds it, where it is defined]."""
    out = {}
    for name, key, part, test, _ in CLAIMS:
        k = n = 0
        for r in records:
            v = r.get(part, {}).get(planner, {}).get(key)
            b = r.get("longest", {}).get(reference, {}).get(key) if part == "longest" else None
            if v is None or (part == "longest" and b is None):
                continue
            n += 1
            k += bool(test(v, b))
        out[name] = [k, n]
    return out
