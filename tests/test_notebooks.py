"""The notebooks: committed executed (outputs and figures visible on a code host), and they still run
top to bottom on this checkout (nbclient).

The kernel of the re-execution is this test's own interpreter: a kernelspec written into a temporary
directory that ``JUPYTER_PATH`` puts first, so neither a user-wide ``python3`` kernel of another Python
nor a missing one on a fresh machine changes what runs. Outputs of the re-execution stay in memory;
the committed files are never rewritten here.
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
KERNEL = "tsa-topp-test"
IDS = [p.stem for p in NOTEBOOKS]
MAX_BYTES = 300_000   # a committed notebook stays small enough to review and to render on a code host


@pytest.fixture(scope="module")
def kernel_env(tmp_path_factory):
    spec_dir = tmp_path_factory.mktemp("jupyter") / "kernels" / KERNEL
    spec_dir.mkdir(parents=True)
    (spec_dir / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "tsa-topp tests", "language": "python",
    }))
    mp = pytest.MonkeyPatch()
    mp.setenv("JUPYTER_PATH", str(spec_dir.parent.parent))
    mp.setenv("PYTHONPATH", str(ROOT))  # the notebooks import the checkout, installed or not
    mp.setenv("MPLBACKEND", "Agg")
    yield
    mp.undo()


def code_cells(nb) -> list:
    return [c for c in nb.cells if c.cell_type == "code"]


def pngs(nb) -> int:
    return sum(1 for c in code_cells(nb) for o in c.outputs if "image/png" in o.get("data", {}))


def errors(nb) -> list:
    return [o for c in code_cells(nb) for o in c.outputs if o.output_type == "error"]


def test_the_notebooks():
    assert [p.name for p in NOTEBOOKS] == [
        "01_plan_and_verify.ipynb", "02_compare_planners.ipynb", "03_track_on_the_testbed.ipynb",
        "04_antagonistic_pair.ipynb", "05_identify_your_actuator.ipynb", "06_adding_a_device.ipynb"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_committed_executed_in_order(path):
    assert path.stat().st_size < MAX_BYTES, f"{path.name} is {path.stat().st_size} bytes"
    nb = nbformat.read(path, as_version=4)
    nbformat.validate(nb)
    counts = [c.execution_count for c in code_cells(nb)]
    assert counts == list(range(1, len(counts) + 1)), f"{path.name}: cells not run once, top to bottom: {counts}"
    assert not errors(nb), f"{path.name} was committed with an error output"
    assert pngs(nb) >= 1, f"{path.name} shows no figure"
    last = nb.cells[-1]
    assert last.cell_type == "markdown" and "change this" in last.source.lower(), f"{path.name} ends without an exercise"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_public_api_only(path):
    nb = nbformat.read(path, as_version=4)
    source = "\n".join(c.source for c in code_cells(nb))
    assert not re.search(r"\._[A-Za-z]|import\s+_[A-Za-z]|import .*\b_[a-z]\w*", source), f"{path.name} reaches a private name"
    assert "analysis.report" not in source, f"{path.name} drives the report's internals"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=IDS)
def test_notebook_runs(path, kernel_env):
    nb = nbformat.read(path, as_version=4)
    for cell in code_cells(nb):
        cell.outputs, cell.execution_count = [], None   # judge this checkout's run, not the committed one
    NotebookClient(nb, kernel_name=KERNEL, timeout=300, resources={"metadata": {"path": str(ROOT)}}).execute()
    assert not errors(nb)
    assert pngs(nb) >= 1, f"{path.name} drew no figure"
