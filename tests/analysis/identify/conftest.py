"""Shared fixtures: one short excitation plan and its log on the reference device (module scope)."""
from __future__ import annotations

import pytest

from tsa_topp.analysis.identify.experiments import ExcitationSpec, excitation

#: a short plan: the sweeps and ~6 s of fast moves keep the suite fast; the 60 s study is the benchmark's
SHORT = ExcitationSpec(duration=14.0, sweep_s=3.0, seed=3)


@pytest.fixture(scope="session")
def short_plan():
    return excitation(spec=SHORT)
