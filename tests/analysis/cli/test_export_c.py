"""export-c's progress: the sweep's one display (``sweep.counted``) fed prepare's counts."""
from __future__ import annotations

import io

from tsa_topp.analysis.sweep import counted


def test_in_a_log_the_first_and_the_last_count_always_come():
    log = io.StringIO()
    step = counted("export", unit="plan", stream=log, every_s=3600.0)
    for done in range(0, 6):
        step(done, 5)
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("export: 0/5 ") and lines[-1].startswith("export: 5/5 ")
    assert len(lines) == 2   # nothing in between until every_s has passed; the last one always


def test_a_count_short_of_the_total_is_reported_as_such():
    log = io.StringIO()
    counted("export", stream=log, every_s=0.0)(2, 4)
    (line,) = log.getvalue().splitlines()
    assert line.startswith("export: 2/4 ") and "(50 %)" in line
