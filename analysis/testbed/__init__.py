"""The simulated testbed (docs/testbed.md): what the planning model leaves out, in closed loop.

- :mod:`.plant` — payload, series-elastic tension-only string, motor, friction, saturation
- :mod:`.estimators` — model-free velocity filters as a firmware runs them (linear state-space form)
- :mod:`.kalman` — the disturbance-augmented steady-state Kalman filter (the default estimate)
- :mod:`.controller` — the E17 tracking controller, its gain readings, the sensors
- :mod:`.simulate` — the 1 kHz loop (ZOH, one sample of delay), single moves and chained sequences
- :mod:`.pair_plant`, :mod:`.pair_kalman`, :mod:`.pair_simulate` — the antagonistic pair: plant, its Kalman filter, the 1 kHz loop and its metrics
- :mod:`.chains` — every planner's planned sequence tracked as one chained run each
- :mod:`.result` — :class:`~.result.TrackingResult`, the record of one tracked plan
- :mod:`.metrics` — settling, overshoot, tension, torque, power, κ_t and κ_P
- :mod:`.linear` — the plant linearized at rest and sampled (python-control)
- :mod:`.stability` — the linearized loop over the stroke with its estimator, the LQR schedule
- :mod:`.facts` — the four rig facts F1–F4 of one configuration of the rig's unknowns
- :mod:`.calibration` — the sweep over the unknowns, the admissible set, the default and its rule

Importing :mod:`.controller` or :mod:`.simulate` does not import python-control; designing the
Kalman filter (the default estimator, on first use), :mod:`.linear`, :mod:`.stability`,
:mod:`.facts` and :mod:`.calibration` do.
"""
