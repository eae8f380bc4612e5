"""The ``tsa-topp`` command line: :mod:`.main` (parser, ``plan``) and :mod:`.testbed`
(``track``, ``stability``). Units at this edge only; every error is one line and its exit code
(:mod:`.exit_codes`: the table ``tsa-topp --help`` prints)."""
from __future__ import annotations

from .main import build_parser, main

__all__ = ["main", "build_parser"]
