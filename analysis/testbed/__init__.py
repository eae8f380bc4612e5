"""The simulated testbed (docs/testbed.md): what the planning model leaves out, in closed loop.

- :mod:`.plant` — payload, series-elastic tension-only string, motor, friction, saturation
- :mod:`.estimators` — velocity estimators as the firmware runs them (linear state-space form)
- :mod:`.controller` — the E17 tracking controller, its gain readings, the sensors
- :mod:`.simulate` — the 1 kHz loop (ZOH, one sample of delay), single moves and chained sequences
- :mod:`.result` — :class:`~.result.TrackingResult`, the record of one tracked plan
- :mod:`.metrics` — settling, overshoot, tension, torque, power, κ_t and κ_P
- :mod:`.stability` — the linearized loop over the stroke (python-control), the LQR schedule
- :mod:`.calibration` — the unknowns of the rig settled against the rig facts

Importing a module here imports python-control (and with it matplotlib) only where it is used:
:mod:`.stability` and :mod:`.calibration`.
"""
