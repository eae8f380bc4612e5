"""The closed-loop parts of the experiment: the sequence tracked on the simulated testbed (one
chained run per planner, controller and draw), the summary ratios E18–E19 over the draws, and the
linearized stability sweep.

Thin glue over :mod:`tsa_topp.analysis.testbed.draws`, :mod:`tsa_topp.analysis.testbed.metrics` and
:mod:`tsa_topp.analysis.testbed.stability`, called directly: every definition (settling, overshoot,
κ_t, κ_P, censoring, the loop's modes) is theirs, this module only decides what is run and turns the
results into JSON-ready dicts (SI, unit in the key).

Records of plans compared with each other have the same length: every planner's run of move i lasts
max_p t_f,p(i) + :data:`tsa_topp.analysis.testbed.simulate.DEFAULT_HOLD`, so RMS power and ∫|τ θ̇| dt are over the
same window. Every tracked number is a median over the draws (:mod:`tsa_topp.analysis.testbed.draws`)
with its p5–p95 interval; a settling time of a draw that did not settle is censored at its record
(at least that), never dropped.
"""
from __future__ import annotations

import math
from dataclasses import asdict, replace
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, TSAParams

from ..testbed.calibration import comparison_draws
from ..testbed.draws import spread
from ..testbed.plant import PlantConfig, SimulationError
from ..testbed.chains import record_holds
from ..testbed.simulate import TrackingResult
from ..testbed.facts import Rig
from ..testbed.stability import StabilitySweep, closed_loop_matrix, least_damped, lqr_schedule, stability_sweep

__all__ = ["record_holds", "move_metrics", "move_record", "chain_problems", "quantile_bounds", "kappa_t_kind", "tracking_setup",
           "kappas", "stability_record", "controller_gains", "CONTROLLERS", "SENSITIVITY_FACTORS", "REST_WINDOW_S",
           "REST_SPEED_M_S", "QUANTILES"]

#: The controllers the sequence is tracked with: name -> what it is (the report's labels).
CONTROLLERS = {
    "reference": "reference gains (E17, the testbed's own; docs/testbed.md reading)",
    "lqr": "LQR gain schedule (tsa_topp.analysis.testbed.stability.lqr_schedule: python-control dlqr per contraction)",
}

#: Multiples of the plant's string damping ratio in the stability sensitivity table.
SENSITIVITY_FACTORS = (0.125, 0.25, 0.5, 1.0, 2.0)
#: A move that did not settle is called stuck when |V| stayed below REST_SPEED_M_S over the last
#: REST_WINDOW_S of its record (held by stiction: a longer record would not settle it either).
REST_WINDOW_S = 0.1
REST_SPEED_M_S = 1e-4


def controller_gains(controller: str, params: TSAParams) -> Callable[[float], Sequence[float]] | None:
    """The gain law of one of :data:`CONTROLLERS` for the plant of ``params``.

    ``"reference"``: None (track's default, the E17 reference gains in the calibrated reading);
    ``"lqr"``: :func:`tsa_topp.analysis.testbed.stability.lqr_schedule` on its default contraction grid, designed on
    the plant the simulation runs (as ``tsa-topp track --gains lqr`` does).

    Raises
    ------
    InvalidParameterError — an unknown controller name.
    """
    if controller == "reference":
        return None
    if controller == "lqr":
        return lqr_schedule(config=PlantConfig(params=params))
    raise InvalidParameterError(f"controller {controller!r} unknown; valid: {', '.join(CONTROLLERS)}")


def move_metrics(res: TrackingResult) -> dict[str, Any]:
    """The metrics of :mod:`tsa_topp.analysis.testbed.metrics` as a dict, plus how the record ends and
    what the loop commanded.

    Adds ``abs_energy_J`` (= ``energy_J``, the E19 integrand's name in plan records),
    ``end_error_m`` = |X − X_f| at the end of the record, ``end_speed_m_s`` = max |V| over its
    last :data:`REST_WINDOW_S`, ``stuck`` (not settled while at rest: see :data:`REST_SPEED_M_S`),
    ``feedback_max_Nm`` = max |v − τ*| (the feedback the controller commanded on top of the plan's
    torque, before the driver's saturation), ``saturated_samples`` (samples of applied torque at the
    driver's saturation) and ``slack_after_tf_s`` (slack time from the end of the plan on).
    """
    m = res.metrics.as_dict()
    m["abs_energy_J"] = m["energy_J"]
    tail = res.t >= res.t[-1] - REST_WINDOW_S
    m["end_error_m"] = float(abs(res.X[-1] - res.trajectory.transition.goal))
    m["end_speed_m_s"] = float(np.max(np.abs(res.V[tail])))
    m["stuck"] = bool(not m["settled"] and m["end_speed_m_s"] < REST_SPEED_M_S)
    m["feedback_max_Nm"] = float(np.max(np.abs(res.command - res.torque_ff)))
    # the saturation clips to exactly ±max_torque; the tolerance only absorbs its last bit
    m["saturated_samples"] = int(np.count_nonzero(np.abs(res.torque) >= res.plant.max_torque * (1.0 - 1e-9)))
    m["slack_after_tf_s"] = float(np.sum(res.slack_time[res.t >= res.trajectory.duration]))
    return m


#: The quantiles every tracked number is summarized by [%]: the interval's ends and the median.
QUANTILES = (5.0, 50.0, 95.0)


def quantile_bounds(count: int, censored: int) -> list[bool]:
    """For each of :data:`QUANTILES` of ``count`` values whose ``censored`` largest are censored from
    above (a settling time of at least the record: the record is the largest value a move can have),
    whether the quantile reads a censored value — then it is a lower bound, not a value.

    numpy's linear interpolation reads the sorted values at floor(h) and ceil(h), h = q (count − 1);
    the censored ones are the last ``censored`` of them."""
    if censored <= 0:
        return [False] * len(QUANTILES)
    return [math.ceil(q / 100.0 * (count - 1) - 1e-12) >= count - censored for q in QUANTILES]


def move_record(runs: Sequence[TrackingResult | Exception | None]) -> dict[str, Any] | None:
    """One move tracked over the draws as a JSON-ready record: every number of :func:`move_metrics`
    as its median over the draws that ran, its [p5, p95] interval under ``spread``.

    ``settling_time_s`` is the median of the censored settling times (``settling_bound_s``: the
    record's length where a draw did not settle), ``settling_bounds`` says which of p5, median, p95
    are lower bounds (:func:`quantile_bounds`); ``settled`` is true when every draw settled,
    ``settled_draws``, ``stuck_draws`` and ``slack_draws`` (draws with any slack) count them,
    ``stuck`` is true when every unsettled draw ended at rest; ``draws`` ran of ``of``. None when no
    draw ran the move (no plan, or the plant left its range earlier in every draw's chain)."""
    done = [r for r in runs if isinstance(r, TrackingResult)]
    if not done:
        return None
    per = [move_metrics(r) for r in done]
    out: dict[str, Any] = {}
    band: dict[str, list] = {}
    for key, value in per[0].items():
        if isinstance(value, bool):
            continue
        if key == "settling_time_s":
            vals = [r.metrics.settling_bound_s for r in done]
        else:
            vals = [math.nan if m[key] is None else m[key] for m in per]
        sp = spread(vals, low=QUANTILES[0], high=QUANTILES[2])
        out[key], band[key] = sp.median, [sp.low, sp.high]
    unsettled = sum(not m["settled"] for m in per)
    stuck = sum(m["stuck"] for m in per)
    out.update(settled=unsettled == 0, settled_draws=len(per) - unsettled, stuck_draws=stuck,
               stuck=bool(unsettled) and stuck == unsettled, slack_draws=sum(m["slack_time_s"] > 0 for m in per),
               settling_bounds=quantile_bounds(len(per), unsettled), draws=len(per), of=len(runs), spread=band)
    return out


def chain_problems(runs: Mapping[str, Sequence[Sequence[Any]]], label: str = "") -> list[str]:
    """One line per planner whose chain stopped on some draw (a SimulationError: the plant left its
    valid range, a result of the plans, not an error of the run); ``runs`` as
    :func:`~tsa_topp.analysis.testbed.draws.track_chains` returns them, ``label`` prefixes each line."""
    out = []
    for name, chains in runs.items():
        bad = [(d, i, r) for d, ch in enumerate(chains) for i, r in enumerate(ch) if isinstance(r, SimulationError)]
        if bad:
            d, i, err = bad[0]
            out.append(f"{label}tracking {name}: the plant left its valid range on {len(bad)} of {len(chains)} draws "
                       f"(first: draw {d}, move {i + 1}: {err}); those draws' chains stop there")
    return out


def tracking_setup(res: TrackingResult) -> dict[str, Any]:
    """The simulated set-up of a run: gains, plant (without the TSA parameters), sensors."""
    plant = {k: v for k, v in asdict(res.plant).items() if k != "params"}
    return {"gains": res.gains, "plant": plant, "sensors": asdict(res.sensors)}


def kappa_t_kind(kinds: Mapping[str, int] | None) -> str | None:
    """What the median of per-draw κ_t values (:func:`~tsa_topp.analysis.testbed.metrics.kappa_t_bound`,
    kinds counted per draw) is: "exact" (every draw exact), "lower" (some draws lower bounds, none
    upper or undefined: every true value is at least its draw's, so the median is a lower bound),
    "upper" (likewise), "mixed" (bounds both ways or undefined draws: the median bounds nothing).
    None without kinds."""
    if not kinds:
        return None
    if kinds.get("undefined", 0) or (kinds.get("lower", 0) and kinds.get("upper", 0)):
        return "mixed"
    return "lower" if kinds.get("lower", 0) else "upper" if kinds.get("upper", 0) else "exact"


def kappas(bang: Sequence[Sequence[Any]], smooth: Sequence[Sequence[Any]]) -> dict[str, Any]:
    """E18 and E19 of ``smooth`` against ``bang`` per draw, over the moves both tracked on every draw.

    Parameters
    ----------
    bang, smooth : per draw, per move: a TrackingResult (anything else: the move was not tracked)

    Returns
    -------
    dict — ``tracked_transitions`` (moves both tracked on every draw), ``draws``; ``kappa_t_tracked``
    (median over the draws of κ_t per draw, each :func:`~tsa_topp.analysis.testbed.metrics.kappa_t_bound`
    with censored settling times), ``kappa_t_interval`` ([p5, p95]), ``kappa_t_kinds`` (draws per
    kind) and ``kappa_t_kind`` (:func:`kappa_t_kind`); ``kappa_P_tracked`` and ``kappa_P_interval``;
    ``held`` (fraction of the draws on which κ_t > 1 and κ_P > 1 hold); ``settled_reference``,
    ``settled`` (move-draws settled of each side) of ``move_draws``. None values where nothing was
    tracked.
    """
    draws = len(bang)
    moves = len(bang[0]) if draws else 0
    common = [i for i in range(moves)
              if all(isinstance(b[i], TrackingResult) and isinstance(s[i], TrackingResult) for b, s in zip(bang, smooth))]
    out: dict[str, Any] = {"tracked_transitions": len(common), "draws": draws, "kappa_t_tracked": None,
                           "kappa_t_interval": None, "kappa_t_kinds": None, "kappa_t_kind": None,
                           "kappa_P_tracked": None, "kappa_P_interval": None, "held": None,
                           "settled_reference": sum(b[i].metrics.settled for b in bang for i in common),
                           "settled": sum(s[i].metrics.settled for s in smooth for i in common),
                           "move_draws": len(common) * draws}
    if not common:
        return out
    # the one definition of the comparison over draws (the calibration's), on the common moves
    sub = {"bang": [[b[i] for i in common] for b in bang], "smooth": [[s[i] for i in common] for s in smooth]}
    comp = comparison_draws(sub, reference="bang", longest=0)
    k, sp = comp["kappa"]["smooth"], comp["kappa_spread"]["smooth"]
    finite = lambda v: v if v is not None and np.isfinite(v) else None  # noqa: E731 (NaN: undefined, JSON null)
    out.update(kappa_t_tracked=finite(k["kappa_t"]), kappa_t_interval=[finite(v) for v in sp["kappa_t"]],
               kappa_t_kinds=k["kappa_t_kinds"], kappa_t_kind=kappa_t_kind(k["kappa_t_kinds"]),
               kappa_P_tracked=finite(k["kappa_P"]), kappa_P_interval=[finite(v) for v in sp["kappa_P"]],
               held=comp["held"]["smooth"])
    return out


def _record(sw: StabilitySweep, prefix: str = "") -> dict[str, Any]:
    gm = np.asarray(sw.gain_margin, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        gm_db = np.where(gm > 0, 20.0 * np.log10(gm), np.nan)
    floats = lambda a: [float(v) for v in a]  # noqa: E731
    out = {"X0_m": floats(sw.X0), "stable": [bool(v) for v in sw.stable],
           "spectral_radius": floats(sw.spectral_radius),
           "damping_ratio_least": floats(sw.zeta_least), "wn_least_rad_s": floats(sw.wn_least),
           "damping_ratio_dominant": floats(sw.zeta), "wn_dominant_rad_s": floats(sw.wn),
           "gain_margin": floats(gm), "gain_margin_dB": floats(gm_db),
           "phase_margin_deg": floats(sw.phase_margin), "all_stable": sw.all_stable}
    return {prefix + k: v for k, v in out.items()}


def stability_record(params: TSAParams, points: int) -> tuple[StabilitySweep, dict[str, Any]]:
    """The linearized loop over ``points`` contractions in [1 mm, 0.3 L], as a JSON-ready dict.

    Keys: ``X0_m``, ``stable``, ``spectral_radius``, the least-damped mode (``damping_ratio_least``,
    ``wn_least_rad_s``: the one that rings) and the dominant one (largest |z|, usually real and slow:
    ``damping_ratio_dominant``, ``wn_dominant_rad_s``), ``gain_margin`` (factor), ``gain_margin_dB``,
    ``phase_margin_deg``, ``all_stable``; the same for the LQR schedule prefixed ``lqr_``; and
    ``damping_sensitivity``: the default rig's verdict with its string damping ratio scaled by
    :data:`SENSITIVITY_FACTORS` (plant and the Kalman filter's design model, as in the calibration;
    docs/testbed.md: the unknown damping decides stability).
    """
    cfg = PlantConfig(params=params)
    xs = np.linspace(1e-3, params.max_contraction, points)
    sw = stability_sweep(xs, config=cfg)
    out = _record(sw)
    out.update(_record(stability_sweep(xs, gains=lqr_schedule(xs, cfg), config=cfg), "lqr_"))
    sens = []
    base = Rig(params=params)
    for factor in SENSITIVITY_FACTORS:
        rig = replace(base, damping_ratio=base.damping_ratio * factor)   # the estimator designed with it
        gains, plant, sensors = rig.gains(), rig.plant(), rig.sensors()
        poles = [np.linalg.eigvals(closed_loop_matrix(x, gains, plant, sensors)) for x in xs]
        radius = [float(np.max(np.abs(z))) for z in poles]
        zeta = [least_damped(z)[0] for z in poles]
        bad = [float(x) for x, r in zip(xs, radius) if r >= 1.0]
        sens.append({"damping_ratio": rig.damping_ratio, "all_stable": not bad,
                     "max_spectral_radius": float(np.max(radius)), "min_damping_ratio_least": float(np.min(zeta)),
                     "unstable_points": len(bad), "first_unstable_X0_m": bad[0] if bad else None})
    out["damping_sensitivity"] = sens
    return sw, out
