"""``python -m tests.soak [--device single|pair|spring-return] ...``: the planner soak of any device
(tests/support/soak.py, where its flags are described; ``make soak``, ``make soak-pair``,
``make soak-spring``)."""
from __future__ import annotations

import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a file: make the project importable
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from tests.support.soak import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
