r"""The testbed calibration of docs/testbed.md as data: gain-unit readings and velocity estimators.

The rig is known to have been (F1) stable over the stroke with the reference gains, (F2) free of
chatter at the torque limit while tracking a slow plan or holding, and (F3) able to track a slow
plan closely. Each alternative (a reading of the E17 gain units from
:data:`tsa_topp.analysis.testbed.controller.UNIT_READINGS`, with a velocity estimator of :mod:`tsa_topp.analysis.testbed.estimators`)
is scored on those facts only — never on the planners' comparison:

- F1, linearized loop (:mod:`tsa_topp.analysis.testbed.stability`, estimator dynamics included): worst spectral
  radius over X₀ ∈ [1 mm, 0.3 L] at each string damping ratio ζ_s of a grid; the *damping window*
  is the set of grid values where it is < 1; the least-damped mode's ζ (minimum over the stroke) at
  the plant's default ζ_s.
- F2/F3, nonlinear simulation (:func:`tsa_topp.analysis.testbed.simulate.track`, default plant and sensors): the
  5 → 30 mm minimum-jerk quintic in :data:`SLOW_PLAN_S` (≈ 8 t_f*), then :data:`HOLD_S` of holding.
  Chatter metrics: the fraction of samples at the driver saturation and the RMS of the
  sample-to-sample change of the applied torque [N·m] (while moving, while holding); tracking:
  max |X − X*| and |X − X_f| at the end [m].

:func:`friction_deadband` bounds how far from its target stiction can hold the payload with given
gains (the static loop stiffness against the break-away friction referred to the motor).

Run ``python -m tsa_topp.analysis.testbed.calibration --tracking`` for the tables of docs/testbed.md.
"""
from __future__ import annotations

import dataclasses
import sys
from typing import Sequence

import numpy as np

from tsa_topp import TSAParams, Transition, model

from .controller import UNIT_READINGS, ReferenceGains, Sensors
from .estimators import VelocityEstimator
from .plant import PlantConfig
from .simulate import track
from .stability import _radius, analyze_point, sweep_grid

__all__ = ["ALTERNATIVES", "DAMPING_GRID", "SLOW_PLAN_S", "HOLD_S", "score", "alternatives_table",
           "friction_deadband", "chatter", "markdown", "tracking_rows", "tracking_markdown", "main"]

DAMPING_GRID = (0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0, 1.5, 2.0)
SLOW_PLAN_S = 1.0
HOLD_S = 0.5

#: (gain-unit reading, velocity estimator) pairs of the study: every reading with the raw
#: difference, and the filters a microcontroller would use with the consistent reading.
ALTERNATIVES: tuple[tuple[str, VelocityEstimator], ...] = (
    *((u, VelocityEstimator()) for u in UNIT_READINGS),
    ("mm-mNm", VelocityEstimator("average", samples=2)),
    ("mm-mNm", VelocityEstimator("average", samples=4)),
    ("mm-mNm", VelocityEstimator("average", samples=10)),
    ("mm-mNm", VelocityEstimator("lowpass1", 300.0)),
    ("mm-mNm", VelocityEstimator("lowpass1", 150.0)),
    ("mm-mNm", VelocityEstimator("lowpass2", 400.0)),
    ("mm-mNm", VelocityEstimator("lowpass2", 100.0)),
    ("mm-mNm", VelocityEstimator("alpha-beta", 300.0)),
    ("mm-mNm", VelocityEstimator("alpha-beta", 50.0)),
    ("mNm-Jm", VelocityEstimator("average", samples=4)),
)


def friction_deadband(X: float, gains=None, params: TSAParams | None = None) -> float:
    """Half-width of the band around the target in which stiction can hold the payload [m].

    At rest with rigid kinematics (θ̃ = X̃ / J) the feedback torque is (k_θ / J + k_X) X̃; the
    motor and payload can both stay stuck while it is below the break-away torque τ_c + J F_c
    (payload friction referred to the motor). Feedforward and gravity balance at the target.

    Parameters
    ----------
    X : float — contraction [m]; gains : callable X -> SI gains (default :class:`ReferenceGains`);
    params : TSAParams
    """
    p = params or TSAParams()
    g = gains or ReferenceGains(params=p)
    k = g(X)
    J = float(model.jacobian(p, X))
    return (p.motor_coulomb + J * p.payload_coulomb) / (k[0] / J + k[2])


def chatter(torque: np.ndarray, saturation: float) -> tuple[float, float]:
    """(fraction of samples with |τ| at the saturation, RMS of the sample-to-sample change of τ [N·m])."""
    tau = np.asarray(torque, dtype=float)
    sat = float(np.mean(np.abs(tau) >= saturation * (1.0 - 1e-9)))
    ripple = float(np.sqrt(np.mean(np.diff(tau) ** 2))) if tau.size > 1 else 0.0
    return sat, ripple


def score(units: str, estimator: VelocityEstimator, damping_ratios: Sequence[float] = DAMPING_GRID,
          X_grid: Sequence[float] | None = None, params: TSAParams | None = None,
          config: PlantConfig | None = None) -> dict:
    """The F1–F3 scores of one alternative (see the module docstring); a JSON-ready dict (SI)."""
    p = params or TSAParams()
    cfg = config or PlantConfig(params=p)
    xs = sweep_grid(X_grid)
    gains = ReferenceGains(units=units, params=p)
    sens = Sensors(velocity=estimator)
    worst = [max(_radius(x, gains, dataclasses.replace(cfg, damping_ratio=z), sens) for x in xs)
             for z in damping_ratios]
    least = min(analyze_point(x, gains, cfg, sens).zeta_least for x in xs)
    tr = Transition(5e-3, 30e-3, p)
    res = track(_quintic(tr, SLOW_PLAN_S), gains=gains, plant=cfg, sensors=sens, hold=HOLD_S)
    moving = res.t < SLOW_PLAN_S
    sat_m, rip_m = chatter(res.torque[moving], cfg.max_torque)
    sat_h, rip_h = chatter(res.torque[~moving], cfg.max_torque)
    return {
        "units": units, "estimator": estimator.label,
        "damping_ratios": [float(z) for z in damping_ratios],
        "worst_radius": [float(r) for r in worst],
        "damping_window": [float(z) for z, r in zip(damping_ratios, worst) if r < 1.0],
        "zeta_least_min": float(least),
        "saturated_fraction_moving": sat_m, "torque_ripple_moving_Nm": rip_m,
        "saturated_fraction_holding": sat_h, "torque_ripple_holding_Nm": rip_h,
        "max_tracking_error_m": float(np.max(np.abs(res.X - res.X_ref))),
        "end_error_m": float(abs(res.X[-1] - tr.goal)),
        "deadband_30mm_m": friction_deadband(30e-3, gains, p),
    }


def _quintic(transition: Transition, duration: float):
    """Minimum-jerk rest-to-rest plan X = X_i + Δ (10τ³ − 15τ⁴ + 6τ⁵), τ = t / duration."""
    from tsa_topp import Trajectory

    d = duration
    c = np.array([6.0 / d**5, -15.0 / d**4, 10.0 / d**3, 0.0, 0.0, 0.0]) * transition.delta
    c[-1] += transition.start
    return Trajectory(transition, [0.0, d], c[:, None], {"method": "min-jerk (calibration)"})


def alternatives_table(alternatives: Sequence[tuple[str, VelocityEstimator]] = ALTERNATIVES,
                       **kwargs) -> list[dict]:
    """:func:`score` of every alternative (keyword arguments passed on)."""
    return [score(u, e, **kwargs) for u, e in alternatives]


def _window(z: list[float], grid: list[float]) -> str:
    """The stable ζ_s values: a range when they are a contiguous run of the grid, else a list."""
    if not z:
        return "none"
    i = grid.index(z[0])
    if len(z) > 1 and grid[i:i + len(z)] == z:
        return f"{z[0]:g}–{z[-1]:g}"
    return ", ".join(f"{v:g}" for v in z)


def markdown(rows: list[dict]) -> str:
    """The table of docs/testbed.md (mm, mN·m at this edge)."""
    out = ["| reading | velocity | ζ_s window (stable over the stroke) | worst max \\|z\\| at ζ_s = 0.4 | "
           "min ζ least-damped | saturated % (moving) | ripple moving [mN·m] | ripple holding [mN·m] | "
           "max \\|X − X*\\| [mm] | end error [mm] | dead band at 30 mm [mm] |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        z04 = r["worst_radius"][r["damping_ratios"].index(0.4)] if 0.4 in r["damping_ratios"] else float("nan")
        out.append(f"| {r['units']} | {r['estimator']} | {_window(r['damping_window'], r['damping_ratios'])} | {z04:.4f} | "
                   f"{r['zeta_least_min']:.3f} | {100 * r['saturated_fraction_moving']:.1f} | "
                   f"{1e3 * r['torque_ripple_moving_Nm']:.2f} | {1e3 * r['torque_ripple_holding_Nm']:.2f} | "
                   f"{1e3 * r['max_tracking_error_m']:.3f} | {1e3 * r['end_error_m']:.3f} | "
                   f"{1e3 * r['deadband_30mm_m']:.2f} |")
    return "\n".join(out)


def tracking_rows(planners: Sequence[str] = ("phase-plane", "ocp-jerk", "ruckig"),
                  settings: Sequence[tuple[str, dict, dict]] | None = None, hold: float = 1.0) -> list[dict]:
    """5 → 30 mm plans tracked under several testbed settings (the sensitivity of the choice).

    Each setting is (name, ReferenceGains keyword arguments, PlantConfig keyword arguments); every
    record of one setting lasts max t_f + ``hold``. Returns one dict per (setting, planner) with the
    metrics of :mod:`tsa_topp.analysis.testbed.metrics` (SI) and ``end_error_m``.
    """
    from .. import registry

    settings = settings or (("mNm-Jm, ζ_s 0.4 (default)", {}, {}),
                            ("mm-mNm, ζ_s 0.4 (before)", {"units": "mm-mNm"}, {}),
                            ("mNm-Jm, ζ_s 0.1", {}, {"damping_ratio": 0.1}),
                            ("mNm-Jm, ζ_s 1.0", {}, {"damping_ratio": 1.0}),
                            ("mNm-Jm, stiffness ×0.5", {}, {"stiffness_scale": 0.5}),
                            ("mNm-Jm, stiffness ×2", {}, {"stiffness_scale": 2.0}))
    tr = Transition(5e-3, 30e-3)
    plans = {n: registry.plan(tr, n) for n in planners}
    record = max(p.duration for p in plans.values()) + hold
    rows = []
    for name, gkw, pkw in settings:
        for n, traj in plans.items():
            res = track(traj, gains=ReferenceGains(**gkw), plant=PlantConfig(**pkw), hold=record - traj.duration)
            row = {"setting": name, "planner": n, **res.metrics.as_dict(),
                   "end_error_m": float(abs(res.X[-1] - tr.goal))}
            rows.append(row)
    return rows


def tracking_markdown(rows: list[dict]) -> str:
    """Tracking rows as a markdown table (ms, mm, mN·m at this edge)."""
    out = ["| setting | planner | calc t_f [ms] | actual t_f [ms] | overshoot [%] | T min [N] | T max [N] | "
           "τ min [mN·m] | τ max [mN·m] | RMS power [W] | slack [ms] | end error [mm] |",
           "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ts = f"{1e3 * r['settling_time_s']:.0f}" if r["settled"] else "not settled"
        out.append(f"| {r['setting']} | {r['planner']} | {1e3 * r['planned_tf_s']:.1f} | {ts} | "
                   f"{r['overshoot_pct']:.2f} | {r['tension_min_N']:.2f} | {r['tension_max_N']:.2f} | "
                   f"{1e3 * r['torque_min_Nm']:.1f} | {1e3 * r['torque_max_Nm']:.1f} | {r['rms_power_W']:.3f} | "
                   f"{1e3 * r['slack_time_s']:.2f} | {1e3 * r['end_error_m']:.3f} |")
    return "\n".join(out)


def main(argv: Sequence[str] | None = None) -> int:
    """Print the tables of docs/testbed.md (``python -m tsa_topp.analysis.testbed.calibration [--tracking]``)."""
    args = list(sys.argv[1:] if argv is None else argv)
    print(markdown(alternatives_table()))
    if "--tracking" in args:
        print()
        print(tracking_markdown(tracking_rows()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
