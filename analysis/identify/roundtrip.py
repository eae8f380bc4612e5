r"""The round trip the testbed can judge (docs/identification.md §6): hidden devices drawn around
the reference, the excitation run on the simulated rig built from each, the fit from the logs
only, and per parameter the error against the hidden truth and whether the stated interval holds it.

The expected values are the hidden parameters themselves, never anything the fit computes.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from tsa_topp import TSAParams
from tsa_topp.checks import require_int, require_number

from .experiments import Excitation
from .fit import FIT_FIELDS, FitOptions, IdentificationResult, identify
from .simulated import LogSensors, rig_log, track_plan

__all__ = ["hidden_devices", "RoundTrip", "round_trip"]


def hidden_devices(count: int, seed: int = 0, spread: float = 0.3, reference: TSAParams | None = None) -> list[TSAParams]:
    """``count`` devices with every fitted parameter drawn uniformly within ±``spread`` of the
    reference's (seeded: device k of seed s uses ``SeedSequence([s, k])``)."""
    require_int("count", count, 1)
    require_number("spread", spread, 0.0)
    p0 = reference or TSAParams()
    out = []
    for k in range(count):
        rng = np.random.default_rng(np.random.SeedSequence([int(seed), k]))
        out.append(dataclasses.replace(p0, **{f: getattr(p0, f) * float(rng.uniform(1 - spread, 1 + spread))
                                              for f in FIT_FIELDS}))
    return out


@dataclass(frozen=True, eq=False)
class RoundTrip:
    """One hidden device identified: the truth, the result, per field the relative error and
    whether the interval holds the truth (None where the field was not identified)."""

    truth: TSAParams
    result: IdentificationResult
    errors: dict[str, float]
    covered: dict[str, bool | None]

    def as_dict(self) -> dict[str, Any]:
        return {"truth": {f: getattr(self.truth, f) for f in FIT_FIELDS},
                "estimate": {f: self.result.estimates[f].value for f in FIT_FIELDS},
                "relative_error": self.errors, "covered": self.covered,
                "unidentified": list(self.result.unidentified), "fit_time_s": self.result.fit_time_s}


def round_trip(truth: TSAParams, plan: Excitation, seed: int = 0, sensors: LogSensors | None = None,
               guess: TSAParams | None = None, options: FitOptions | None = None) -> RoundTrip:
    """Run ``plan`` on the rig built from ``truth`` (motor feedback, draw ``seed``), identify from
    the log only (starting from ``guess``, default the plan's own device), judge against ``truth``."""
    results = track_plan(plan.moves, plan.rests, truth, feedback="motor", seed=seed)
    log = rig_log(results, sensors, seed=seed, source=f"device seed {seed}")
    res = identify([log], guess or plan.params, options)
    errors, covered = {}, {}
    for f in FIT_FIELDS:
        e, true = res.estimates[f], float(getattr(truth, f))
        errors[f] = e.value / true - 1.0
        covered[f] = e.contains(true) if e.status in ("identified", "at bound") else None
    return RoundTrip(truth, res, errors, covered)
