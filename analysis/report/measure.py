"""The experiment's measurements of plans (nothing tracked): the sequence planned by every planner,
plan times, and the Pareto sweeps of smoothness against time, each a typed result of :mod:`.parts`.

A planner that fails on a move with the project's own error (:class:`tsa_topp.TSAToppError`) is a
result, recorded with its message; any other exception is a bug and propagates.
"""
from __future__ import annotations

import inspect
import statistics
import time
from typing import Any, Iterable

import numpy as np

from tsa_topp import TSAToppError, Trajectory, Transition, verify
from tsa_topp.ocp.pareto import jerk_metrics

from .. import registry
from .parts import Knee, Pareto, ParetoSweep, PlanTimes, SequencePlans

__all__ = ["REFERENCE_PLANNER", "N_OPTIONS", "SWEEP_OPTIONS", "KNEE_TOLERANCE", "plan_metrics", "call",
           "plan_sequence", "plan_times", "pareto"]

#: The bang-bang plan every ratio is taken against (exact time-optimal, docs/model.md §2.3).
REFERENCE_PLANNER = "phase-plane"
#: Option that sets a planner's discretization size N, by preference.
N_OPTIONS = ("intervals", "gridpoints")
#: Option swept for the Pareto front, by preference, with the fallback centre of the sweep when the
#: planner's signature gives no positive default (``ocp`` defaults to w_x = 0): payload-space weight
#: (1e-4 lengthens the 5 -> 30 mm ``ocp`` plan by ~0.5 %), jerk in m/s³.
SWEEP_OPTIONS = {"smoothing_weight": 1e-4, "max_jerk": 500.0}
#: The knee of a Pareto sweep: the smoothest plan with t_f ≤ (1 + this) t_f* (issue 4's definition).
KNEE_TOLERANCE = 0.05
_TIMED_KEYS = ("median_s", "min_s", "max_s", "first_call_s", "tf_s")
_SWEPT_KEYS = ("tf_s", "jerk_peak_m_s3", "jerk_peak_1khz_m_s3", "jerk_sq_m2_s5", "feasible")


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
    m = jerk_metrics(traj)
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
        "jerk_peak_m_s3": m["jerk_peak"], "jerk_sq_m2_s5": m["jerk_sq"],
        "jerk_peak_1khz_m_s3": m["jerk_peak_1khz"], "jerk_sq_1khz_m2_s5": m["jerk_sq_1khz"],
    }


def call(name: str, tr: Transition, **options) -> tuple[Trajectory | None, float, str | None]:
    """Plan with the registry: (trajectory, wall time [s], error text of a TSAToppError)."""
    t0 = time.perf_counter()
    try:
        traj = registry.plan(tr, name, **options)
    except TSAToppError as exc:  # the planner's own verdict on this move: a result (anything else: a bug)
        return None, time.perf_counter() - t0, f"{type(exc).__name__}: {exc}"
    return traj, time.perf_counter() - t0, None


def plan_sequence(transitions: list[Transition], names: list[str], jobs: Iterable[tuple[str, int]],
                  problems: list[str]) -> SequencePlans:
    """Every planner of ``names`` on every move; ``jobs`` is the (planner, move) order to run them in
    (a progress display may wrap it). A plan that fails verify, or a planner's error, is a problem."""
    plans: dict[str, list[Trajectory | None]] = {n: [None] * len(transitions) for n in names}
    records: dict[str, list[dict[str, Any]]] = {n: [{}] * len(transitions) for n in names}
    for name, i in jobs:
        tr = transitions[i]
        traj, wall, err = call(name, tr)
        rec: dict[str, Any] = {"from_mm": tr.start * 1e3, "to_mm": tr.goal * 1e3, "wall_time_s": wall}
        if err is None:
            rec.update(plan_metrics(traj))
            if not rec["feasible"]:
                problems.append(f"{name} {rec['from_mm']:g}->{rec['to_mm']:g} mm: plan fails verify "
                                f"(max violation {rec['max_violation']:.3g})")
            plans[name][i] = traj
        else:
            rec["error"] = err
            problems.append(f"{name} {rec['from_mm']:g}->{rec['to_mm']:g} mm: {err}")
        records[name][i] = rec
    return SequencePlans({n: tuple(p) for n, p in plans.items()}, {n: tuple(r) for n, r in records.items()})


def _timed(name: str, tr: Transition, repeats: int, **options) -> dict[str, Any]:
    """First call (may build and cache a solver) timed apart from ``repeats`` further calls."""
    traj, first, err = call(name, tr, **options)
    if err is not None:
        return {"error": err}
    times = []
    for _ in range(repeats):
        traj, wall, err = call(name, tr, **options)
        if err is not None:
            return {"error": err}
        times.append(wall)
    return {"median_s": statistics.median(times), "min_s": min(times), "max_s": max(times),
            "repeats": repeats, "first_call_s": first, "tf_s": traj.duration}


def time_jobs(names: Iterable[str], n_values: tuple[int, ...]) -> list[tuple[str, str | None, int | None]]:
    """The plan-time runs: each planner at its defaults, then at every N where it has an N option."""
    jobs: list[tuple[str, str | None, int | None]] = []
    for name in names:
        jobs.append((name, None, None))
        opt = next((o for o in N_OPTIONS if o in registry.PLANNERS[name].options), None)
        if opt is not None:
            jobs += [(name, opt, n) for n in n_values]
    return jobs


def plan_times(tr: Transition, jobs: Iterable[tuple[str, str | None, int | None]], repeats: int,
               problems: list[str]) -> PlanTimes:
    """Wall times of :func:`time_jobs` on the move ``tr``."""
    default: dict[str, Any] = {}
    vs_n: dict[str, Any] = {}
    for name, opt, n in jobs:
        if opt is None:
            default[name] = _timed(name, tr, repeats)
            continue
        entry = vs_n.setdefault(name, {"option": opt, "n": [], **{k: [] for k in _TIMED_KEYS}})
        rec = _timed(name, tr, repeats, **{opt: n})
        if "error" in rec:
            problems.append(f"{name} with {opt}={n}: {rec['error']}")
            continue
        entry["n"].append(n)
        for k in _TIMED_KEYS:
            entry[k].append(rec[k])
    return PlanTimes(default, vs_n)


def _option_default(spec: registry.PlannerSpec, option: str) -> float | None:
    par = inspect.signature(spec.function).parameters.get(option)
    if par is None or not isinstance(par.default, (int, float)) or isinstance(par.default, bool):
        return None
    return float(par.default) if par.default > 0 else None


def sweep_jobs(names: Iterable[str], factors: tuple[float, ...]) -> list[tuple[str, str, float, float]]:
    """The Pareto runs: (planner, option, centre, value) for every planner with a swept option."""
    jobs = []
    for name in names:
        spec = registry.PLANNERS[name]
        opt = next((o for o in SWEEP_OPTIONS if o in spec.options), None)
        if opt is None:
            continue
        centre = _option_default(spec, opt) or SWEEP_OPTIONS[opt]
        jobs += [(name, opt, centre, centre * f) for f in factors]
    return jobs


def _knee(sweep: dict[str, list], tf_star: float) -> Knee | None:
    """The smoothest swept plan with t_f ≤ (1 + KNEE_TOLERANCE) t_f*."""
    pts = [i for i, t in enumerate(sweep["tf_s"]) if t <= (1 + KNEE_TOLERANCE) * tf_star
           and sweep["jerk_peak_1khz_m_s3"][i] is not None]
    if not pts:
        return None
    i = min(pts, key=lambda i: sweep["jerk_peak_1khz_m_s3"][i])
    return Knee(sweep["values"][i], sweep["tf_s"][i], sweep["jerk_peak_1khz_m_s3"][i])


def pareto(tr: Transition, tf_star: float, jobs: Iterable[tuple[str, str, float, float]],
           problems: list[str]) -> Pareto:
    """The Pareto sweeps of :func:`sweep_jobs` on the move ``tr`` (t_f* ``tf_star`` [s])."""
    found: dict[str, tuple[str, float, dict[str, list]]] = {}
    for name, opt, centre, value in jobs:
        _, _, cols = found.setdefault(name, (opt, centre, {"values": [], **{k: [] for k in _SWEPT_KEYS}}))
        traj, _, err = call(name, tr, **{opt: value})
        if err is not None:
            problems.append(f"Pareto {name} {opt}={value:.4g}: {err}")
            continue
        m = plan_metrics(traj)
        cols["values"].append(value)
        for k in _SWEPT_KEYS:
            cols[k].append(m[k])
    sweeps = {name: ParetoSweep(opt, centre, **{k: tuple(v) for k, v in cols.items()}, knee=_knee(cols, tf_star))
              for name, (opt, centre, cols) in found.items()}
    return Pareto(tf_star, sweeps)
