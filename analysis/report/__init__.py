"""The benchmark report (``tsa-topp report``).

- :mod:`.sequence` — the reference sequence of moves (``data/reference_sequence.toml``)
- :mod:`.experiment` — runs the parts and puts their typed results (:mod:`.parts`) into results.json
- :mod:`.measure` — the sequence planned by every planner, plan times, the Pareto sweeps
- :mod:`.tracked` — the sequence tracked under a controller, the κ ratios, the rig facts
- :mod:`.claims` — over the admissible set, under model error, ablation
- :mod:`.closed_loop` — the report's chained tracking runs under each controller, the stability sweep
- :mod:`.sections` — what the report says, in order (typed blocks; figures placed by section)
- :mod:`.figures` — the figures (the only module that imports matplotlib)
- :mod:`.writer` — report.md, report.html and results.json
- :mod:`.provenance` — package and solver versions, machine facts
"""
