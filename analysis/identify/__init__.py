"""Identify your own actuator: from a rig's logs to a parameter file the planners can trust
(docs/identification.md).

- :mod:`.logs` — the rig log (columns with units, a user's column names through a map), read,
  written and validated
- :mod:`.experiments` — the excitation plans a user runs on the rig: quasi-static sweeps and fast
  moves under the limits, each verified, as one 1 kHz CSV
- :mod:`.fit` — the grey-box fit of the planning model (scipy ``least_squares``), its covariance,
  intervals, identifiability and fit quality
- :mod:`.simulated` — logs of the simulated rig with hidden parameters (the testbed's sensors)
- :mod:`.planning` — what the identified uncertainty means for planning (verify over sampled devices)
"""
from __future__ import annotations
