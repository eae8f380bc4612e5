"""The antagonistic pair (docs/model.md §6): two TSAs pulling a revolute joint both ways.

- :mod:`.params` — :class:`PairParams`, :class:`PairLimits`, the pair TOML files
- :mod:`.transition` — :class:`PairTransition` (q_i → q_f, refused when an end cannot be held)
- :mod:`.model` — E20–E22 on top of :mod:`tsa_topp.model` (numpy and CasADi)
- :mod:`.constraints` — the exact admissible joint acceleration: the projection over the free tension
- :mod:`.trajectory` — :class:`PairTrajectory`, the one type every pair planner returns
- :mod:`.verify` — :func:`verify_pair`, the judge of every pair plan
- :mod:`.phase_plane` — the exact time-optimal limit t_f* of the pair
- :mod:`.ocp` — the smooth OCPs with the free tension a decision variable, and the Pareto sweep
"""
from __future__ import annotations

from .params import PairLimits, PairParams, load_pair_toml, save_pair_toml
from .phase_plane import pair_profile, plan_pair_phase_plane
from .trajectory import PairSamples, PairTrajectory
from .transition import PairTransition
from .verify import PairVerificationReport, verify_pair

__all__ = [
    "PairParams", "PairLimits", "load_pair_toml", "save_pair_toml",
    "PairTransition", "PairTrajectory", "PairSamples",
    "verify_pair", "PairVerificationReport",
    "plan_pair_phase_plane", "pair_profile",
]
