"""The notebooks run top to bottom on this checkout (nbclient).

The kernel is this test's own interpreter: a kernelspec written into a temporary directory that
``JUPYTER_PATH`` puts first, so neither a user-wide ``python3`` kernel of another Python nor a
missing one on a fresh machine changes what runs. Outputs are produced in memory, never written.
"""
from __future__ import annotations

import json
import sys
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
KERNEL = "tsa-topp-test"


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


def test_six_notebooks_without_outputs():
    assert [p.name for p in NOTEBOOKS] == [
        "01_bang_bang_vs_smooth.ipynb", "02_tracking_comparison.ipynb", "03_stability_over_stroke.ipynb",
        "04_antagonistic_pair.ipynb", "05_identify_your_actuator.ipynb", "06_adding_a_device.ipynb"]
    for path in NOTEBOOKS:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
        for cell in nb.cells:
            if cell.cell_type == "code":
                assert cell.outputs == [] and cell.execution_count is None, f"{path.name} has outputs committed"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_runs(path, kernel_env):
    nb = nbformat.read(path, as_version=4)
    NotebookClient(nb, kernel_name=KERNEL, timeout=300, resources={"metadata": {"path": str(ROOT)}}).execute()
    images = sum(1 for c in nb.cells if c.cell_type == "code" for o in c.outputs
                 if "image/png" in o.get("data", {}))
    errors = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs if o.output_type == "error"]
    assert not errors
    assert images >= 1, f"{path.name} drew no figure"
