"""The analysis layer: the planner registry, the simulated testbed, the report and the CLI.

- :mod:`.registry` — every planner by name (the one place the CLI, the report and the tests look)
- :mod:`.sweep` — the executor seam of every sweep: local processes or a Dask cluster, the same
  results in task order, a journal to resume from (docs/cluster.md)
- :mod:`.testbed` — the simulated rig: plant, sensors and estimators, controller, closed-loop
  simulation, tracking metrics, linearized stability, calibration against the rig facts
- :mod:`.report` — the benchmark experiment, its figures and the report writer
- :mod:`.cli` — the ``tsa-topp`` command line

Installed as ``tsa_topp.analysis``. It imports the core (:mod:`tsa_topp`) and the baselines
(:mod:`tsa_topp.baselines`); neither imports it.
"""
