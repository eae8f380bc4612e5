"""The session's quick report, shared by the report's test modules (one worker: xdist_group "report").

The experiment is run once (:func:`quick_experiment`) and written as a report directory through
:func:`~tsa_topp.analysis.report.writer.write_report` with the CLI's provenance, so the figure
tests draw from the very experiment whose files the other tests read.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from tsa_topp.analysis.report.experiment import Experiment, run_experiment
from tsa_topp.analysis.report.writer import write_report


@pytest.fixture(scope="session")
def quick_experiment() -> Experiment:
    return run_experiment(quick=True, progress=False)


@pytest.fixture(scope="session")
def report_dir(tmp_path_factory, quick_experiment) -> Path:
    out = tmp_path_factory.mktemp("quick") / "report"
    write_report(out, quick=True, progress=False, command="tsa-topp report --quick", experiment=quick_experiment)
    return out


@pytest.fixture(scope="session")
def results(report_dir) -> dict:
    return json.loads((report_dir / "results.json").read_text())
