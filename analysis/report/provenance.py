"""What a run of the experiment was: parameters, limits, sequence, planners, sizes, versions."""
from __future__ import annotations

import platform
from dataclasses import asdict
from importlib import metadata as importlib_metadata
from typing import Any

from tsa_topp import Limits, TSAParams, Transition

from .. import registry

__all__ = ["versions", "metadata", "VERSIONED_PACKAGES"]

VERSIONED_PACKAGES = ("tsa-topp", "numpy", "scipy", "casadi", "toppra", "ruckig", "control", "matplotlib")


def versions() -> dict[str, str]:
    """Installed versions of the package and its solvers, plus Python's."""
    out = {"python": platform.python_version()}
    for name in VERSIONED_PACKAGES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:  # e.g. run from a checkout never installed
            out[name] = "not installed"
    return out


def metadata(params: TSAParams, limits: Limits, transitions: list[Transition], names: list[str],
             cfg: Any, parts: tuple[str, ...]) -> dict[str, Any]:
    """The ``meta`` block of results.json (SI; ``cfg`` is an ExperimentConfig)."""
    return {
        "quick": cfg.quick,
        "config": {"repeats": cfg.repeats, "n_values": list(cfg.n_values),
                   "sweep_factors": list(cfg.sweep_factors), "model_error_plants": cfg.model_error_plants,
                   "ablations": list(cfg.ablations), "draws": cfg.draws},
        "parts": list(parts),
        "params_SI": asdict(params),
        "limits_SI": asdict(limits),
        "sequence_mm": [[t.start * 1e3, t.goal * 1e3] for t in transitions],
        "planners": {n: {"smooth": registry.PLANNERS[n].smooth,
                         "description": registry.PLANNERS[n].description,
                         "options": list(registry.PLANNERS[n].options)} for n in names},
        "versions": versions(),
    }
