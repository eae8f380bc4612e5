r"""Calibration of the simulated rig against the four rig facts: the admissible set and the default.

The unknowns (:data:`GRID`): the reading of the E17 gain units × the firmware's estimator × the
string damping ζ_s × the string stiffness scale × the Coulomb friction scale × the stiction ratio.
Every configuration is judged on F1–F4 (:mod:`.facts`) — facts about the rig, never the planners'
comparison — and those that meet all four are the **admissible set**. The default configuration is
then chosen from it by :func:`choose_default`, a rule that looks only at admissibility:

1. the (gain reading, estimator) pair with the most admissible configurations — the firmware the
   facts admit over the widest range of plants (ties: grid order);
2. for it, the stiffness and Coulomb scales nearest the identified values (smallest
   |log k| + |log c|; ties: the smaller scale) — they were identified, the facts only bound them;
3. at those, the centre of the admissible string-damping window and then of the admissible
   stiction ratios (the middle value of each admissible list, the lower one of an even count).

The comparison of planners over the admissible configurations is computed from the same F4 runs
(each planner alone, records as in the report) and stored beside them, for the report to read;
nothing in the choice reads it. :func:`sweep` runs everything and returns one JSON-ready dict,
``tsa-topp calibrate`` writes it to :data:`DATA_FILE`, which the report and docs/testbed.md read.

:func:`~.metrics.friction_deadband` bounds how far from its target stiction can hold the payload with given
gains (the static loop stiffness against the break-away friction referred to the motor).
"""
from __future__ import annotations

import dataclasses
import datetime as _dt
import functools
import gzip
import itertools
import json
import math
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any, Callable, Sequence

from tsa_topp import Limits, TSAParams, Trajectory

from .controller import UNIT_READINGS, Estimator
from .estimators import VelocityEstimator
from .draws import Draws
from .facts import MARGIN, RADIUS_LIMIT, RIPPLE_LIMIT, TRACKING_LIMIT, Rig, deadband_bound, fact_f1, fact_f2_f3, fact_f4
from .kalman import KalmanEstimator
from .metrics import json_ready, kappa_p
from .simulate import DEFAULT_HOLD

__all__ = ["GRID", "ESTIMATORS", "DATA_FILE", "estimator_named", "sweep", "ComboTask", "tasks_of", "grid_size",
           "choose_default", "comparison_draws", "sequence_plans", "load", "write", "configuration_rows", "markdown_tables", "RULE", "STAGES",
           "COMPARED_KEYS"]

#: Where ``tsa-topp calibrate`` stores its result (package data, read by the report; gzip-compressed
#: JSON — ``zcat`` shows it — since the table of every configuration is a few MB as text).
DATA_FILE = Path(__file__).resolve().parent / "data" / "calibration.json.gz"

#: The firmware's estimators of the sweep, by name: the raw difference and the model-free filters a
#: microcontroller would use (kept for ablation), and the disturbance-augmented Kalman filter at
#: three process-noise levels α (fraction of the Coulomb levels per sample).
ESTIMATORS: dict[str, Estimator] = {
    "difference": VelocityEstimator(),
    "average-2": VelocityEstimator("average", samples=2),
    "lowpass1-300Hz": VelocityEstimator("lowpass1", 300.0),
    "lowpass2-400Hz": VelocityEstimator("lowpass2", 400.0),
    "alpha-beta-300Hz": VelocityEstimator("alpha-beta", 300.0),
    "kalman-0.01": KalmanEstimator(disturbance_noise=0.01),
    "kalman-0.03": KalmanEstimator(disturbance_noise=0.03),
    "kalman-0.1": KalmanEstimator(disturbance_noise=0.1),
}

#: The unknowns and the values swept (the issue's ranges: stiffness 0.5–3, Coulomb 0.5–2,
#: stiction 1–1.5).
GRID: dict[str, tuple] = {
    "units": tuple(UNIT_READINGS),
    "estimator": tuple(ESTIMATORS),
    "damping_ratio": (0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6, 0.8, 1.0),
    "stiffness_scale": (0.5, 0.75, 1.0, 1.5, 2.0, 3.0),
    "coulomb_scale": (0.5, 0.75, 1.0, 1.5, 2.0),
    "stiction_ratio": (1.0, 1.25, 1.5),
}

#: The rule of :func:`choose_default`, as the report and the docs print it.
RULE = ("(1) the (gain reading, estimator) pair with the most admissible configurations; (2) for it, the "
        "stiffness and Coulomb scales nearest the identified values (smallest |log k| + |log c|, ties to the "
        "smaller); (3) at those, the middle of the admissible string-damping values, then of the admissible "
        "stiction ratios (the lower middle of an even count). The rule reads admissibility only, never the "
        "planners' comparison.")

#: Per-planner quantities of the comparison stored for every admissible configuration (5 → 30 mm).
COMPARED_KEYS = ("settling_time_s", "overshoot_pct", "tension_min_N", "slack_time_s", "rms_power_W")


def estimator_named(name: str) -> Estimator:
    """The estimator of :data:`ESTIMATORS` called ``name`` (InvalidParameterError otherwise)."""
    from tsa_topp import InvalidParameterError

    try:
        return ESTIMATORS[name]
    except KeyError:
        raise InvalidParameterError(f"estimator {name!r}; valid: {', '.join(ESTIMATORS)}") from None


def _rig(cfg: dict[str, Any], params: TSAParams) -> Rig:
    return Rig(units=cfg["units"], estimator=estimator_named(cfg["estimator"]), damping_ratio=cfg["damping_ratio"],
               stiffness_scale=cfg["stiffness_scale"], coulomb_scale=cfg["coulomb_scale"],
               stiction_ratio=cfg["stiction_ratio"], params=params)


def comparison_draws(runs: dict[str, list[list]], reference: str = "phase-plane", longest: int = 0) -> dict[str, Any]:
    """The planners' comparison over realizations: ``runs`` planner -> per draw -> per move (every run
    exists: F4 passed). Each stored number is the median over the draws, with its p5–p95 interval
    beside it (``longest_spread``, ``kappa_spread``); settling times are censored at the record
    (``settling_bound_s``), κ_t per draw by :func:`~.metrics.kappa_t_bound` (its kinds counted in
    ``kappa_t_kinds``); ``held`` gives per planner the fraction of draws on which κ_t > 1 and κ_P > 1
    hold (a lower bound above 1 holds; an upper bound does not tell)."""
    from .draws import spread
    from .metrics import kappa_t_bound

    out: dict[str, Any] = {"longest": {}, "longest_spread": {}, "kappa": {}, "kappa_spread": {}, "held": {},
                           "draws": len(runs[reference])}
    for name, chains in runs.items():
        row, band = {}, {}
        for k in COMPARED_KEYS:
            attr = "settling_bound_s" if k == "settling_time_s" else k
            sp = spread([getattr(ch[longest].metrics, attr) for ch in chains],
                        censored=sum(not ch[longest].metrics.settled for ch in chains) if attr != k else 0)
            row[k], band[k] = sp.median, [sp.low, sp.high]
        out["longest"][name], out["longest_spread"][name] = row, band
        if name == reference:
            continue
        kt = [kappa_t_bound(b, s) for b, s in zip(runs[reference], chains)]
        kp = [kappa_p(b, s) for b, s in zip(runs[reference], chains)]
        st, sp = spread([v for v, _ in kt]), spread(kp)
        out["kappa"][name] = {"kappa_t": st.median, "kappa_P": sp.median}
        out["kappa_spread"][name] = {"kappa_t": [st.low, st.high], "kappa_P": [sp.low, sp.high]}
        out["kappa"][name]["kappa_t_kinds"] = {kind: sum(k == kind for _, k in kt) for kind in ("exact", "lower", "upper", "undefined")}
        out["held"][name] = {"kappa_t": sum(v > 1.0 and k in ("exact", "lower") for v, k in kt) / len(kt),
                             "kappa_P": sum(v > 1.0 for v in kp) / len(kp)}
    return out


# --- the sweep -------------------------------------------------------------------------------------
def _friction_cases(grid: dict[str, tuple]) -> list[tuple[float, float]]:
    return list(itertools.product(grid["coulomb_scale"], grid["stiction_ratio"]))


@dataclasses.dataclass(frozen=True)
class ComboTask:
    """One task of the sweep: a (reading, estimator, ζ_s, stiffness) combination and its friction cases.

    Parameters
    ----------
    combo : dict — ``units``, ``estimator``, ``damping_ratio`` [-], ``stiffness_scale`` [-]
    frictions : tuple of (Coulomb scale [-], stiction ratio [-]) — the friction cases judged (all of
        the grid's, or those of a ``limit``/``offset`` slice)
    params : TSAParams — the identified parameters (SI)
    longest : int — index of the longest move of the sequence (the comparison's 5 → 30 mm)
    draws : Draws — the realizations every simulated fact holds on (each draw seeded by itself)
    """

    combo: dict[str, Any]
    frictions: tuple[tuple[float, float], ...]
    params: TSAParams
    longest: int
    draws: Draws


def _combo_job(task: ComboTask, plans: dict[str, list[Trajectory]]) -> list[dict[str, Any]]:
    """F1 once for (units, estimator, ζ_s, k), then, per friction case, F4's dead-band bound and
    F2–F4 over the draws for every case that reaches them."""
    base, params, draws = task.combo, task.params, task.draws
    rig = _rig({**base, "coulomb_scale": 1.0, "stiction_ratio": 1.0}, params)
    f1 = fact_f1(rig)
    head = {**base, "worst_radius": f1["worst_radius"]}
    if not f1["pass"]:
        return [{**head, "coulomb_scale": c, "stiction_ratio": s, "fails": "F1"} for c, s in task.frictions]
    transitions = [t.transition for t in next(iter(plans.values()))]
    out = []
    for c, s in task.frictions:
        rec: dict[str, Any] = {**head, "coulomb_scale": c, "stiction_ratio": s}
        r = _rig(rec, params)
        bound = deadband_bound(r, transitions)
        rec["deadband_ratio"] = bound["ratio"]
        if not bound["pass"]:
            rec["fails"] = "F4"
            rec["f4_failure"] = f"dead band {bound['ratio']:.3g} x the band of move {bound['move'] + 1}"
            out.append(rec)
            continue
        f23 = fact_f2_f3(r, draws)
        rec.update(ripple_max_Nm=f23["ripple_max_Nm"], saturated_samples=f23["saturated_samples"],
                   max_error_m=f23["max_error_m"])
        if not (f23["f2"] and f23["f3"]):
            rec["fails"] = "F2" if not f23["f2"] else "F3"
            out.append(rec)
            continue
        f4, runs = fact_f4(r, plans, draws)
        rec.update(worst_end_ratio=f4["worst_end_ratio"], f4_failure=(f4["failures"] or [None])[0])
        rec["fails"] = None if f4["pass"] else "F4"
        if f4["pass"]:
            rec["comparison"] = comparison_draws(runs, longest=task.longest)
        out.append(rec)
    return out


@functools.lru_cache(maxsize=2)
def _plans_of(params: TSAParams, limits: Limits, planners: tuple[str, ...]) -> tuple:
    from .. import registry
    from ..report.sequence import longest_index, reference_sequence

    seq = reference_sequence(params, limits)
    plans = {n: [registry.plan(tr, n) for tr in seq] for n in planners}
    return plans, seq, longest_index(seq)


def sequence_plans(params: TSAParams, limits: Limits) -> tuple[dict[str, list[Trajectory]], list, int]:
    """Every registered planner's plans of the reference sequence (F4 needs all of them); planned
    once per process for given parameters, limits and registered planners."""
    from .. import registry

    plans, seq, longest = _plans_of(params, limits, tuple(registry.planner_names()))
    return dict(plans), list(seq), longest


def tasks_of(grid: dict[str, tuple], params: TSAParams, longest: int, draws: Draws, limit: int | None = None,
             offset: int = 0) -> list[ComboTask]:
    """The sweep's tasks in grid order: one per (reading, estimator, ζ_s, stiffness) combination that
    holds a configuration of the slice [``offset``, ``offset + limit``) of the grid's configurations
    (in :data:`GRID` order, friction innermost; the whole grid by default)."""
    frictions = _friction_cases(grid)
    stop = math.inf if limit is None else offset + limit
    tasks = []
    for k, c in enumerate(itertools.product(grid["units"], grid["estimator"], grid["damping_ratio"],
                                            grid["stiffness_scale"])):
        first = k * len(frictions)
        cases = tuple(f for j, f in enumerate(frictions) if offset <= first + j < stop)
        if cases:
            tasks.append(ComboTask(dict(zip(("units", "estimator", "damping_ratio", "stiffness_scale"), c)), cases,
                                   params, longest, draws))
    return tasks


def grid_size(grid: dict[str, tuple] | None = None) -> int:
    """Configurations of ``grid`` (default :data:`GRID`: 71,280)."""
    return math.prod(len(v) for v in (GRID if grid is None else grid).values())


def sweep(grid: dict[str, tuple] | None = None, params: TSAParams | None = None, limits: Limits | None = None,
          workers: int = 2, progress: Callable[[Any], None] | None = None,
          draws: Draws | None = None, *, scheduler: str | None = None, journal: str | Path | None = None,
          resume: bool = False, limit: int | None = None, offset: int = 0) -> dict[str, Any]:
    """Judge every configuration of ``grid`` on F1–F4 and choose the default.

    Parameters
    ----------
    grid : dict — values per unknown (default :data:`GRID`; keys as there)
    params, limits : the identified parameters and the reference limits (defaults: the reference rig)
    workers : int — local processes (1: in this process); ignored with ``scheduler``
    progress : callable, optional — called with a :class:`~tsa_topp.analysis.sweep.Progress` after
        every (reading, estimator, ζ_s, stiffness) combination
    draws : Draws, optional — the realizations every simulated fact holds on (default :class:`~.draws.Draws` ())
    scheduler : str, optional — a Dask scheduler ``tcp://HOST:PORT``: the same tasks on its workers
        (:func:`tsa_topp.analysis.sweep.run_tasks`); the result is the same bit for bit
    journal : path, optional — every finished combination is appended there as it arrives
    resume : bool — skip the combinations the journal holds (refused if it is of other inputs)
    limit, offset : int, optional — judge only the configurations ``offset`` … ``offset + limit - 1``
        of the grid in its fixed order (:func:`tasks_of`; default all); the result holds that slice

    Returns
    -------
    dict — JSON-ready (SI): ``meta`` (grid, limits of the facts, sequence, planners, run time, the
    slice if any), ``f1`` (``columns`` and ``rows``: the worst spectral radius of each (reading,
    estimator, ζ_s, stiffness)), ``configurations`` (one row per configuration that passed F1: the
    fact it fails first or None and its numbers; :func:`configuration_rows` expands both into every
    configuration), ``admissible`` (``count`` and ``configurations``, each with its
    ``comparison``), ``default`` (the configuration and the rule), ``fails`` (counts per fact).
    ``meta.runtime_s``, ``meta.generated_utc``, ``meta.workers`` and ``meta.executor`` describe the
    run; everything else depends on the inputs only.
    """
    from tsa_topp.checks import require_int
    from tsa_topp.errors import InvalidParameterError

    from .. import registry
    from ..sweep import check_resume, check_scheduler, run_tasks

    grid = dict(GRID if grid is None else grid)
    unknown = set(grid) ^ set(GRID)
    if unknown:
        raise InvalidParameterError(f"calibration grid keys {sorted(unknown)} do not match {sorted(GRID)}")
    for name in grid["estimator"]:
        estimator_named(name)
    total = grid_size(grid)
    offset = require_int("offset", offset, 0)
    if offset >= total:
        raise InvalidParameterError(f"offset = {offset} must be below the grid's {total} configurations")
    if limit is not None:
        limit = require_int("limit", limit, 1)
    if scheduler is not None:   # before the plans: a bad address is refused at once
        check_scheduler(scheduler)
    params, limits = params or TSAParams(), limits or Limits()
    draws = draws or Draws()
    header = {"grid": {k: list(v) for k, v in grid.items()}, "params_SI": asdict(params), "limits_SI": asdict(limits),
              "draws": dataclasses.asdict(draws), "planners": registry.planner_names()}
    if resume and journal is not None:   # before the plans: a journal of other inputs is refused at once
        check_resume(journal, header, "calibrate")
    t0 = time.perf_counter()
    plans, seq, longest = sequence_plans(params, limits)
    tasks = tasks_of(grid, params, longest, draws, limit, offset)
    per_task = run_tasks(_combo_job, tasks, shared=plans, workers=workers, scheduler=scheduler, journal=journal,
                         resume=resume, header=header, progress=progress, label="calibrate")
    rows = [r for recs in per_task for r in recs]
    f1_rows = [{**recs[0], "f1_pass": recs[0]["fails"] != "F1"} for recs in per_task]
    admissible = [r for r in rows if r["fails"] is None]
    if scheduler is None:
        executor = "in this process" if workers == 1 else f"{workers} local processes"
    else:
        executor = f"Dask scheduler {scheduler}"
    result = {
        "meta": {"generated_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
                 "runtime_s": time.perf_counter() - t0, "workers": workers if scheduler is None else None,
                 "executor": executor,
                 "grid": {k: list(v) for k, v in grid.items()},
                 "estimators": {n: estimator_named(n).label for n in grid["estimator"]},
                 "limits": {"ripple_Nm": RIPPLE_LIMIT, "tracking_error_m": TRACKING_LIMIT, "hold_s": DEFAULT_HOLD,
                            "radius": RADIUS_LIMIT, "margin": MARGIN},
                 "draws": dataclasses.asdict(draws),
                 "params_SI": asdict(params), "limits_SI": asdict(limits),
                 "sequence_mm": [[t.start * 1e3, t.goal * 1e3] for t in seq], "longest_index": longest,
                 "planners": list(plans)},
        "f1": _table(f1_rows, _F1_COLUMNS),
        "configurations": _table([r for r in rows if r["fails"] != "F1"], _COLUMNS),
        "admissible": {"count": len(admissible),
                       "configurations": [{k: r[k] for k in GRID} | {"comparison": r["comparison"]} for r in admissible]},
        "fails": {f: sum(r["fails"] == f for r in rows) for f in ("F1", "F2", "F3", "F4")},
    }
    if limit is not None or offset:
        result["meta"]["slice"] = {"offset": offset, "limit": len(rows), "of": total}
    result["default"] = {"rule": RULE, "configuration": choose_default(result["admissible"]["configurations"], grid)}
    return result


#: Columns of the stored tables: F1 once per (reading, estimator, ζ_s, stiffness) — friction does not
#: enter the linear loop — and F2–F4 per configuration that passed F1.
_F1_COLUMNS = ("units", "estimator", "damping_ratio", "stiffness_scale", "worst_radius", "f1_pass")
_COLUMNS = ("units", "estimator", "damping_ratio", "stiffness_scale", "coulomb_scale", "stiction_ratio", "fails",
            "deadband_ratio", "ripple_max_Nm", "saturated_samples", "max_error_m", "worst_end_ratio", "f4_failure")


def _table(rows: list[dict[str, Any]], columns: Sequence[str]) -> dict[str, Any]:
    def cell(v):
        return float(f"{v:.4g}") if isinstance(v, float) and math.isfinite(v) else (None if isinstance(v, float) else v)

    return {"columns": list(columns), "rows": [[cell(r.get(c)) for c in columns] for r in rows]}


def choose_default(admissible: Sequence[dict[str, Any]], grid: dict[str, tuple] | None = None) -> dict[str, Any] | None:
    """The default configuration by :data:`RULE` (None when the admissible set is empty).

    ``admissible``: configurations as dicts with the keys of :data:`GRID` (extra keys ignored).
    """
    grid = GRID if grid is None else grid
    if not admissible:
        return None
    order = {k: {v: i for i, v in enumerate(vals)} for k, vals in grid.items()}
    pairs: dict[tuple, list] = {}
    for c in admissible:
        pairs.setdefault((c["units"], c["estimator"]), []).append(c)
    pair = max(pairs, key=lambda p: (len(pairs[p]), -order["units"][p[0]], -order["estimator"][p[1]]))
    cands = pairs[pair]
    k, c = min({(x["stiffness_scale"], x["coulomb_scale"]) for x in cands},
               key=lambda kc: (abs(math.log(kc[0])) + abs(math.log(kc[1])), kc))
    cands = [x for x in cands if (x["stiffness_scale"], x["coulomb_scale"]) == (k, c)]
    zetas = sorted({x["damping_ratio"] for x in cands})
    zeta = zetas[(len(zetas) - 1) // 2]
    cands = [x for x in cands if x["damping_ratio"] == zeta]
    stictions = sorted({x["stiction_ratio"] for x in cands})
    stiction = stictions[(len(stictions) - 1) // 2]
    return {"units": pair[0], "estimator": pair[1], "damping_ratio": zeta, "stiffness_scale": k,
            "coulomb_scale": c, "stiction_ratio": stiction}


def write(result: dict[str, Any], path: str | Path = DATA_FILE) -> Path:
    """Write a :func:`sweep` result as JSON (non-finite numbers as null); returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps(json_ready(result), indent=None, separators=(",", ":"), ensure_ascii=False) + "\n"
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "wt", encoding="utf-8") as f:
        f.write(text)
    return path


def load(path: str | Path = DATA_FILE) -> dict[str, Any] | None:
    """The stored calibration (None if there is none)."""
    path = Path(path)
    if not path.exists():
        return None
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt", encoding="utf-8") as f:
        return json.load(f)


def configuration_rows(result: dict[str, Any]) -> list[dict[str, Any]]:
    """Every configuration of a result as one dict (F1 failures expanded over the friction cases)."""
    grid = result["meta"]["grid"]
    cols, f1cols = result["configurations"]["columns"], result["f1"]["columns"]
    out = [dict(zip(cols, r)) for r in result["configurations"]["rows"]]
    for r in result["f1"]["rows"]:
        rec = dict(zip(f1cols, r))
        if rec["f1_pass"]:
            continue
        out += [{**rec, "coulomb_scale": c, "stiction_ratio": st, "fails": "F1"}
                for c in grid["coulomb_scale"] for st in grid["stiction_ratio"]]
    key = {k: {v: i for i, v in enumerate(vals)} for k, vals in grid.items()}
    out.sort(key=lambda r: tuple(key[k][r[k]] for k in GRID))
    part = result["meta"].get("slice")
    if part:   # a --limit/--offset run: only the configurations of its slice (F1 expanded within it)
        def position(r: dict[str, Any]) -> int:
            pos = 0
            for k in GRID:
                pos = pos * len(grid[k]) + key[k][r[k]]
            return pos

        out = [r for r in out if part["offset"] <= position(r) < part["offset"] + part["limit"]]
    return out


# --- the tables of docs/testbed.md §6 --------------------------------------------------------------
#: The steps of :func:`~.facts.check` in the order they are judged (a row fails at one of them).
STAGES = ("F1", "F4 dead band", "F2", "F3", "F4")


def _stage(r: dict[str, Any]) -> int:
    """Index in :data:`STAGES` of the step a configuration failed at (len(STAGES) if admissible)."""
    if r["fails"] is None:
        return len(STAGES)
    if r["fails"] == "F4" and (r.get("deadband_ratio") or 0.0) > 1.0:
        return 1
    return {"F1": 0, "F2": 2, "F3": 3, "F4": 4}[r["fails"]]


def _cell(recs: list[dict[str, Any]]) -> str:
    """A cell over friction cases: 'A n/m' when n of m are admissible, else the step most of them fail
    at ('–' for none: a --limit run's slice does not reach it)."""
    if not recs:
        return "–"
    n = sum(r["fails"] is None for r in recs)
    if n:
        return f"**A {n}/{len(recs)}**"
    fails = [STAGES[_stage(r)] for r in recs]
    return max(sorted(set(fails)), key=fails.count)


def _where(meta: dict[str, Any]) -> str:
    """Where a result ran: ``N workers`` (local processes), or its executor (a Dask scheduler)."""
    return f"{meta['workers']} workers" if meta.get("workers") else f"the {meta.get('executor', 'cluster')}"


def markdown_tables(result: dict[str, Any]) -> str:
    """The calibration as the Markdown tables of docs/testbed.md §6 (from a :func:`sweep` result)."""
    rows = configuration_rows(result)
    grid = result["meta"]["grid"]
    out = [f"Configurations: {len(rows)}; admissible: {result['admissible']['count']}; first fact failed by the "
           "others: " + ", ".join(f"{f} {c}" for f, c in result["fails"].items())
           + f". Run time {result['meta']['runtime_s']:.0f} s on {_where(result['meta'])} "
           f"({result['meta'].get('command', 'tsa-topp calibrate')}, {result['meta']['generated_utc']}).", ""]
    stages = [sum(_stage(r) == i for r in rows) for i in range(len(STAGES))]
    out += ["In the order judged: " + ", ".join(f"{name} fails {n}" for name, n in zip(STAGES, stages)) + ".", ""]
    # per firmware: how far each gets
    seen = {r["units"] for r in rows}   # every reading, or those of a --limit run's slice
    dead = [u for u in grid["units"] if u in seen and all(r["fails"] == "F1" for r in rows if r["units"] == u)]
    if dead:
        out += [f"F1 fails at every configuration of the readings {', '.join(dead)} (every estimator).", ""]
    out += ["| gain reading | estimator | configurations | pass F1 | and F4's dead-band bound | and F2 | and F3 | "
            "admissible (and F4 on every draw) |", "|---|---|---|---|---|---|---|---|"]
    for u in grid["units"]:
        if u in dead or u not in seen:
            continue
        for e in grid["estimator"]:
            rs = [r for r in rows if r["units"] == u and r["estimator"] == e]
            if not rs:
                continue
            passed = [sum(_stage(r) > i for r in rs) for i in range(len(STAGES))]
            out.append(f"| {u} | {e} | {len(rs)} | " + " | ".join(str(p) for p in passed) + " |")
    out.append("")
    default = result["default"]["configuration"]
    with_admissible = {(r["units"], r["estimator"]) for r in rows if r["fails"] is None}
    pairs = sorted(with_admissible or {(r["units"], r["estimator"]) for r in rows if r["fails"] == "F4"})
    for u, e in pairs:
        rs = [r for r in rows if r["units"] == u and r["estimator"] == e]
        out += [f"{u}, {e}: over string damping ζ_s (columns) and stiffness scale (rows); a cell is **A n/m** "
                f"when n of its m friction cases (Coulomb scale × stiction ratio) are admissible, else the fact "
                f"most of them fail first.", "",
                "| stiffness \\ ζ_s | " + " | ".join(f"{z:g}" for z in grid["damping_ratio"]) + " |",
                "|---|" + "---|" * len(grid["damping_ratio"])]
        for k in grid["stiffness_scale"]:
            cells = [_cell([r for r in rs if r["stiffness_scale"] == k and r["damping_ratio"] == z])
                     for z in grid["damping_ratio"]]
            out.append(f"| ×{k:g} | " + " | ".join(cells) + " |")
        out.append("")
    if default:
        rs = [r for r in rows if all(r[k] == default[k] for k in ("units", "estimator", "stiffness_scale"))]
        out += [f"{default['units']}, {default['estimator']}, stiffness ×{default['stiffness_scale']:g}: over "
                "Coulomb scale (rows) and ζ_s (columns), each cell the stiction ratios admissible (or the fact the "
                "first of them fails), with the worst end error of F4 over its band.", "",
                "| Coulomb \\ ζ_s | " + " | ".join(f"{z:g}" for z in grid["damping_ratio"]) + " |",
                "|---|" + "---|" * len(grid["damping_ratio"])]
        for c in grid["coulomb_scale"]:
            cells = []
            for z in grid["damping_ratio"]:
                sub = [r for r in rs if r["coulomb_scale"] == c and r["damping_ratio"] == z]
                ok = [f"{r['stiction_ratio']:g}" for r in sub if r["fails"] is None]
                worst = [r["worst_end_ratio"] for r in sub if r.get("worst_end_ratio") is not None]
                tail = f" ({min(worst):.2f})" if worst else ""
                first = STAGES[_stage(sub[0])] if sub and not ok else ""
                cells.append(("s " + ", ".join(ok) if ok else first) + tail)
            out.append(f"| ×{c:g} | " + " | ".join(cells) + " |")
        out.append("")
        out.append(f"Default (the rule: {result['default']['rule']}): "
                   + ", ".join(f"{k} {v:g}" if isinstance(v, float) else f"{k} {v}" for k, v in default.items()) + ".")
        out.append("")
    out += ["The admissible configurations:", "",
            "| gain reading | estimator | ζ_s | stiffness | Coulomb | stiction |", "|---|---|---|---|---|---|"]
    for c in result["admissible"]["configurations"]:
        out.append(f"| {c['units']} | {c['estimator']} | {c['damping_ratio']:g} | ×{c['stiffness_scale']:g} | "
                   f"×{c['coulomb_scale']:g} | {c['stiction_ratio']:g} |")
    return "\n".join(out) + "\n"
