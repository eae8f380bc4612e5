"""The benchmark report (``tsa-topp report``).

- :mod:`.sequence` — the reference sequence of moves (``data/reference_sequence.toml``)
- :mod:`.experiment` — plan the sequence with every planner, track it, sweep stability and N
- :mod:`.closed_loop` — the report's chained tracking runs under each controller
- :mod:`.figures` — the figures (the only module that imports matplotlib)
- :mod:`.writer` — report.md, report.html and results.json
- :mod:`.provenance` — package and solver versions, machine facts
"""
