"""Optional parts of the experiment, found at run time: the simulated testbed and the stability sweep.

The report runs with whatever the project holds. Each part is wrapped in a small adapter with
``available`` and a ``status()`` the report prints; a missing module or function gives an adapter
that says so (with the import error), never made-up numbers. This module also gathers the
run's metadata (parameters, limits, sequence, package and solver versions).
"""
from __future__ import annotations

import importlib
import platform
from dataclasses import asdict, dataclass
from importlib import metadata as importlib_metadata
from typing import Any, Callable

from tsa_topp import Limits, TSAParams, Transition

from . import registry

__all__ = ["Part", "tracking", "stability", "versions", "metadata", "VERSIONED_PACKAGES"]

VERSIONED_PACKAGES = ("tsa-topp", "numpy", "scipy", "casadi", "toppra", "ruckig", "control", "matplotlib")


@dataclass
class Part:
    """An optional part: a callable when available, the reason when not."""

    name: str
    available: bool
    reason: str
    call: Callable[..., Any] | None = None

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
    """The closed-loop tracking part (spec §3–4.1): plant + 1 kHz controller + metrics."""
    mod, err = _import("analysis.simulate")
    if mod is None:
        return Part("tracking", False, err)
    return Part("tracking", False, "analysis.simulate has no adapter yet")


def stability() -> Part:
    """The linearized stability sweep over the stroke (python-control)."""
    mod, err = _import("analysis.stability")
    if mod is None:
        return Part("stability", False, err)
    return Part("stability", False, "analysis.stability has no adapter yet")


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
