"""Progress of long CLI steps: a bar on a terminal, one line per step with counts in a log."""
from __future__ import annotations

import io

from tsa_topp.analysis.cli.progress import StepProgress


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_in_a_log_each_line_has_the_counts_and_the_last_always_comes():
    log = io.StringIO()
    step = StepProgress("export", "plans", stream=log, every_s=3600.0)
    for done in range(1, 6):
        step(done, 5)
    lines = log.getvalue().splitlines()
    assert lines[0].startswith("export: 1/5 plans (20 %), ") and lines[-1].startswith("export: 5/5 plans (100 %), ")
    assert len(lines) == 2   # the first, then none until every_s passed, but the last one always


def test_on_a_terminal_a_bar_is_drawn_and_closed():
    term = _Terminal()
    step = StepProgress("export", "plans", stream=term)
    for done in range(1, 4):
        step(done, 3)
    text = term.getvalue()
    assert "3/3" in text and "\r" in text and text.endswith("\n")
