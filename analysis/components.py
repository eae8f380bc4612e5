"""Optional parts of the experiment, found at run time: the simulated testbed and the stability sweep.

The report runs with whatever the project holds. Each part is wrapped in a small adapter with
``available`` and a ``status()`` the report prints; a missing module or function gives an adapter
that says so (with the import error), never made-up numbers. This module also gathers the
run's metadata (parameters, limits, sequence, package and solver versions).
"""
from __future__ import annotations

import importlib
import platform
from dataclasses import asdict, dataclass, replace
from importlib import metadata as importlib_metadata
from typing import Any, Callable

import numpy as np

from tsa_topp import Limits, TSAParams, Transition

from . import registry

__all__ = ["Part", "tracking", "stability", "versions", "metadata", "VERSIONED_PACKAGES", "SENSITIVITY_FACTORS"]

#: Multiples of the plant's string damping ratio in the stability sensitivity table.
SENSITIVITY_FACTORS = (0.125, 0.25, 0.5, 1.0, 2.0)
VERSIONED_PACKAGES = ("tsa-topp", "numpy", "scipy", "casadi", "toppra", "ruckig", "control", "matplotlib")


@dataclass
class Part:
    """An optional part: a callable when available, the reason when not."""

    name: str
    available: bool
    reason: str
    call: Callable[..., Any] | None = None
    kappas: Callable[..., Any] | None = None
    describe: Callable[..., Any] | None = None

    def status(self) -> dict[str, Any]:
        return {"available": self.available, "detail": self.reason}

    def track(self, traj):
        """(simulation output, metrics dict) for one plan (tracking part only)."""
        return self.call(traj)

    def sweep(self, params: TSAParams, points: int):
        """(sweep object, JSON-ready dict) over the stroke (stability part only)."""
        return self.call(params, points)


def _import(module: str) -> tuple[Any, str | None]:
    try:
        return importlib.import_module(module), None
    except Exception as exc:  # an in-progress module may fail to import for any reason
        return None, f"{module} not importable ({type(exc).__name__}: {exc})"


def tracking() -> Part:
    """The closed-loop tracking part (spec §3–4.1): plant + 1 kHz controller + metrics.

    ``track(traj)`` returns ``(series, metrics)``: series holds the arrays the figures draw
    (``t`` [s] from the start of the move, ``X`` [m], ``tension`` [N], ``torque`` [N·m]) and the
    simulator's own result under ``"result"``; metrics is :class:`analysis.metrics.TrackingMetrics`
    as a dict (its definitions, not the report's), plus ``abs_energy_J`` = ∫|τ θ̇| dt for E19.
    ``kappas(bang, smooth)`` applies :func:`analysis.metrics.kappa_t` / ``kappa_p`` to two lists of
    series.
    """
    sim, err = _import("analysis.simulate")
    met, err2 = _import("analysis.metrics")
    if sim is None or met is None:
        return Part("tracking", False, err or err2)
    missing = [f"{m.__name__}.{f}" for m, f in ((sim, "track"), (met, "kappa_t"), (met, "kappa_p"))
               if not hasattr(m, f)]
    if missing:
        return Part("tracking", False, f"missing {', '.join(missing)}")

    def call(traj):
        res = sim.track(traj)
        m = res.metrics.as_dict()
        m["abs_energy_J"] = m.get("energy_J")
        series = {"t": res.t, "X": res.X, "tension": res.tension, "torque": res.torque, "result": res}
        return series, m

    def describe(series) -> dict[str, Any]:
        """The simulated set-up of one tracked run: plant (without the TSA params), sensors, gains."""
        res = series["result"]
        out: dict[str, Any] = {"gains": str(getattr(res, "gains", ""))}
        for key in ("plant", "sensors"):
            obj = getattr(res, key, None)
            try:
                out[key] = {k: v for k, v in asdict(obj).items() if k != "params"}
            except TypeError:  # not a dataclass
                out[key] = repr(obj)
        return out

    hold = getattr(sim, "DEFAULT_HOLD", None)
    part = Part("tracking", True, "analysis.simulate.track with its defaults (reference gains, 1 kHz, "
                f"hold {hold} s after t_f), metrics of analysis.metrics", call)
    part.describe = describe
    part.kappas = lambda bang, smooth: (met.kappa_t([b["result"] for b in bang], [s["result"] for s in smooth]),
                                        met.kappa_p([b["result"] for b in bang], [s["result"] for s in smooth]))
    return part


def stability() -> Part:
    """The linearized stability sweep over the stroke (python-control, :mod:`analysis.stability`).

    ``sweep(params, points)`` returns ``(StabilitySweep, dict)``; the dict has ``X0_m``,
    ``stable``, ``spectral_radius``, ``damping_ratio``, ``wn_rad_s``, ``gain_margin`` (factor),
    ``gain_margin_dB``, ``phase_margin_deg`` over ``points`` contractions in [1 mm, 0.3 L], with the
    reference gains, and the same for the LQR schedule when :func:`analysis.stability.lqr_schedule`
    exists (keys prefixed ``lqr_``).
    """
    mod, err = _import("analysis.stability")
    plant, err2 = _import("analysis.plant")
    if mod is None or plant is None:
        return Part("stability", False, err or err2)
    if not hasattr(mod, "stability_sweep"):
        return Part("stability", False, "analysis.stability has no stability_sweep")

    def record(sw, prefix: str = "") -> dict[str, Any]:
        gm = np.asarray(sw.gain_margin, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            gm_db = np.where(gm > 0, 20.0 * np.log10(gm), np.nan)
        out = {"X0_m": list(map(float, sw.X0)), "stable": [bool(v) for v in sw.stable],
               "spectral_radius": list(map(float, sw.spectral_radius)), "damping_ratio": list(map(float, sw.zeta)),
               "wn_rad_s": list(map(float, sw.wn)), "gain_margin": list(map(float, gm)),
               "gain_margin_dB": list(map(float, gm_db)), "phase_margin_deg": list(map(float, sw.phase_margin)),
               "all_stable": bool(np.all(sw.stable))}
        return {prefix + k: v for k, v in out.items()} if prefix else out

    def call(params: TSAParams, points: int):
        cfg = plant.PlantConfig(params=params)
        xs = np.linspace(1e-3, params.max_contraction, points)
        sw = mod.stability_sweep(xs, config=cfg)
        out = record(sw)
        if hasattr(mod, "lqr_schedule"):
            out.update(record(mod.stability_sweep(xs, gains=mod.lqr_schedule(xs, cfg), config=cfg), "lqr_"))
        # spec §4.1: the unknown string damping decides stability; show the reference gains' verdict
        # around the chosen value (same grid, everything else as configured)
        sens = []
        base = float(getattr(cfg, "damping_ratio", np.nan))
        for factor in SENSITIVITY_FACTORS:
            try:
                c = replace(cfg, damping_ratio=base * factor)
            except (TypeError, ValueError):
                break
            s = mod.stability_sweep(xs, config=c)
            bad = [float(x) for x, ok in zip(s.X0, s.stable) if not ok]
            sens.append({"damping_ratio": base * factor, "all_stable": bool(np.all(s.stable)),
                         "max_spectral_radius": float(np.max(s.spectral_radius)),
                         "unstable_points": len(bad), "first_unstable_X0_m": bad[0] if bad else None})
        out["damping_sensitivity"] = sens
        return sw, out

    return Part("stability", True, "analysis.stability.stability_sweep (reference gains"
                + (", and the LQR schedule)" if hasattr(mod, "lqr_schedule") else ")"), call)


def versions() -> dict[str, str]:
    """Installed versions of the package and its solvers, plus Python's."""
    out = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def metadata(params: TSAParams, limits: Limits, transitions: list[Transition], names: list[str], cfg) -> dict:
    """What was run: parameters (SI), limits, sequence, planners, sizes, versions."""
    return {
        "quick": cfg.quick,
        "config": {"repeats": cfg.repeats, "n_values": list(cfg.n_values),
                   "sweep_factors": list(cfg.sweep_factors)},
        "params_SI": asdict(params),
        "limits_SI": asdict(limits),
        "sequence_mm": [[t.start * 1e3, t.goal * 1e3] for t in transitions],
        "planners": {n: {"smooth": registry.PLANNERS[n].smooth,
                         "description": registry.PLANNERS[n].description,
                         "options": list(registry.PLANNERS[n].options)} for n in names},
        "versions": versions(),
        "components": {},
    }
