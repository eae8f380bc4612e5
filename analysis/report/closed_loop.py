"""The closed-loop parts of the experiment: the sequence tracked on the simulated testbed (one
chained run per planner and controller), the summary ratios E18–E19, and the linearized stability sweep.

Thin glue over :mod:`tsa_topp.analysis.testbed.simulate`, :mod:`tsa_topp.analysis.testbed.metrics` and :mod:`tsa_topp.analysis.testbed.stability`,
called directly: every definition (settling, overshoot, κ_t, κ_P, the loop's modes) is theirs, this
module only decides what is run and turns the results into JSON-ready dicts (SI, unit in the key).

Records of plans compared with each other have the same length: every planner's run of move i lasts
max_p t_f,p(i) + :data:`tsa_topp.analysis.testbed.simulate.DEFAULT_HOLD`, so RMS power and ∫|τ θ̇| dt are over the
same window.
"""
from __future__ import annotations

from dataclasses import asdict, replace
from typing import Any, Callable, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, TSAParams

from ..testbed.metrics import kappa_p, kappa_t
from ..testbed.plant import PlantConfig
from ..testbed.chains import record_holds, track_plans
from ..testbed.simulate import TrackingResult
from ..testbed.facts import Rig
from ..testbed.stability import StabilitySweep, closed_loop_matrix, least_damped, lqr_schedule, stability_sweep

__all__ = ["track_plans", "record_holds", "move_metrics", "tracking_setup", "kappas", "stability_record",
           "controller_gains", "CONTROLLERS", "SENSITIVITY_FACTORS", "REST_WINDOW_S", "REST_SPEED_M_S"]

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
    """The metrics of :mod:`tsa_topp.analysis.testbed.metrics` as a dict, plus how the record ends.

    Adds ``abs_energy_J`` (= ``energy_J``, the E19 integrand's name in plan records),
    ``end_error_m`` = |X − X_f| at the end of the record, ``end_speed_m_s`` = max |V| over its
    last :data:`REST_WINDOW_S`, and ``stuck`` (not settled while at rest: see :data:`REST_SPEED_M_S`).
    """
    m = res.metrics.as_dict()
    m["abs_energy_J"] = m["energy_J"]
    tail = res.t >= res.t[-1] - REST_WINDOW_S
    m["end_error_m"] = float(abs(res.X[-1] - res.trajectory.transition.goal))
    m["end_speed_m_s"] = float(np.max(np.abs(res.V[tail])))
    m["stuck"] = bool(not m["settled"] and m["end_speed_m_s"] < REST_SPEED_M_S)
    return m


def tracking_setup(res: TrackingResult) -> dict[str, Any]:
    """The simulated set-up of a run: gains, plant (without the TSA parameters), sensors."""
    plant = {k: v for k, v in asdict(res.plant).items() if k != "params"}
    return {"gains": res.gains, "plant": plant, "sensors": asdict(res.sensors)}


def kappas(bang: Sequence[TrackingResult | None], smooth: Sequence[TrackingResult | None]) -> dict[str, Any]:
    """E18 and E19 of ``smooth`` against ``bang`` over the moves both tracked.

    Returns
    -------
    dict — ``tracked_transitions``; ``kappa_t_tracked`` (None unless every one of those records
    settled: E18 needs all settling times), ``kappa_t_tracked_settled`` (E18 over the pairs where
    both settled, None if none) and ``settled_pairs``; ``kappa_P_tracked``; ``settled_reference``
    and ``settled`` (settled records of each side).
    """
    pairs = [(b, s) for b, s in zip(bang, smooth) if b is not None and s is not None]
    out: dict[str, Any] = {"tracked_transitions": len(pairs), "kappa_t_tracked": None,
                           "kappa_t_tracked_settled": None, "kappa_P_tracked": None,
                           "settled_pairs": sum(b.metrics.settled and s.metrics.settled for b, s in pairs),
                           "settled_reference": sum(b.metrics.settled for b, _ in pairs),
                           "settled": sum(s.metrics.settled for _, s in pairs)}
    if not pairs:
        return out
    bs, ss = [b for b, _ in pairs], [s for _, s in pairs]
    finite = lambda v: v if np.isfinite(v) else None  # noqa: E731 (NaN: undefined, JSON null)
    out["kappa_t_tracked"] = finite(kappa_t(bs, ss))
    out["kappa_t_tracked_settled"] = finite(kappa_t(bs, ss, settled_only=True))
    out["kappa_P_tracked"] = finite(kappa_p(bs, ss))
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
