"""The simulated testbed (docs/testbed.md): what the planning model leaves out, in closed loop.

- :mod:`.plant` — payload, series-elastic tension-only string, motor, friction, saturation
- :mod:`.estimators` — model-free velocity filters as a firmware runs them (linear state-space form)
- :mod:`.kalman` — the disturbance-augmented steady-state Kalman filter (the default estimate)
- :mod:`.controller` — the E17 tracking controller, its gain readings, the sensors
- :mod:`.simulate` — the 1 kHz loop (ZOH, one sample of delay) for any device (:class:`~.simulate.Device`), lanes side by side
- :mod:`.pair_plant`, :mod:`.pair_kalman`, :mod:`.pair_simulate` — the antagonistic pair: two sides on the joint, its Kalman
  design, how the loop reads it (the loop, chaining, draws, record and metrics are the single device's)
- :mod:`.chains` — the record lengths that make planners' runs of a sequence comparable
- :mod:`.result` — :class:`~.result.TrackingResult` (and the pair's), the record of one tracked plan
- :mod:`.metrics` — settling, overshoot, tension, torque, power, κ_t and κ_P
- :mod:`.linear` — the plant linearized at rest and sampled (python-control)
- :mod:`.stability` — the linearized loop over the stroke with its estimator, the LQR schedule
- :mod:`.physics` — the plants' arithmetic, compiled (numba): one motor-and-string side, the load, one period of integration
- :mod:`.loop` — the 1 kHz closed loop, compiled, over many runs (lanes) side by side, N sides each
- :mod:`.draws` — realizations (sensor noise, start offset, last-bit jitter), chained runs and spreads of tracked numbers
- :mod:`.facts` — the four rig facts F1–F4 of one configuration of the rig's unknowns, over its draws
- :mod:`.calibration` — the sweep over the unknowns, the admissible set, the default and its rule

Importing :mod:`.controller` or :mod:`.simulate` does not import python-control (they need numba, which
compiles the loop on first use and caches it); designing the
Kalman filter (the default estimator, on first use), :mod:`.linear`, :mod:`.stability`,
:mod:`.facts` and :mod:`.calibration` do.
"""
from __future__ import annotations

__all__ = ["DEFAULT_DRAWS", "MODULES"]

#: Realizations per tracked number unless told otherwise (the report, ``track``, ``facts``):
#: here, where importing it costs nothing, so the CLI can say it without loading the simulator.
DEFAULT_DRAWS = 16
#: The packages the testbed needs (its extra ``tsa-topp[testbed]``).
MODULES = ("control", "numba")
