"""The package layout: one import namespace, layers that import downward only, no import cycle.

The repository keeps three top-level folders — ``tsa_topp/`` (the core), ``baselines/`` and
``analysis/`` — installed as ``tsa_topp``, ``tsa_topp.baselines`` and ``tsa_topp.analysis``
(``pyproject.toml``, ``[tool.setuptools.package-dir]``). These tests read the source with ``ast``
(every import, also those inside functions), so they judge the code, not what happens to be
imported at test time.
"""
from __future__ import annotations

import ast
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = {"tsa_topp": "tsa_topp", "baselines": "tsa_topp.baselines", "analysis": "tsa_topp.analysis"}


def _modules() -> dict[str, Path]:
    """Installed module name -> source file, for every .py file of the three folders."""
    out = {}
    for folder, package in FOLDERS.items():
        for f in sorted((ROOT / folder).rglob("*.py")):
            parts = f.relative_to(ROOT / folder).with_suffix("").parts
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join((package,) + parts)] = f
    return out


MODULES = _modules()


def _imports(name: str, path: Path) -> set[str]:
    """Project modules imported by ``name`` (absolute and relative, anywhere in the file)."""
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        for t in targets:
            while t and t not in MODULES:  # an imported name resolves to the module that defines it
                t = t.rpartition(".")[0]
            if t and t != name:
                found.add(t)
    return found


GRAPH = {name: _imports(name, path) for name, path in MODULES.items()}


def _layer(module: str) -> int:
    if module.startswith("tsa_topp.analysis"):
        return 2
    if module.startswith("tsa_topp.baselines"):
        return 1
    return 0


def test_the_three_folders_are_found():
    assert {"tsa_topp.model", "tsa_topp.baselines.toppra_planner", "tsa_topp.analysis.registry",
            "tsa_topp.analysis.testbed.plant", "tsa_topp.analysis.report.writer"} <= set(MODULES)


def test_layers_import_downward_only():
    upward = sorted(f"{m} imports {t}" for m, ts in GRAPH.items() for t in ts if _layer(t) > _layer(m))
    assert not upward, upward


def test_no_import_cycle():
    # depth-first search for a back edge; an ancestor of an `__init__` is not an edge to follow
    state: dict[str, int] = {}
    cycles: list[list[str]] = []

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(GRAPH[node]):
            if node.startswith(nxt + "."):  # a module reading its own package's __init__
                continue
            if state.get(nxt) == 1:
                cycles.append(stack[stack.index(nxt):] + [nxt])
            elif nxt not in state:
                visit(nxt, stack)
        stack.pop()
        state[node] = 2

    for m in sorted(GRAPH):
        if m not in state:
            visit(m, [])
    assert not cycles, [" -> ".join(c) for c in cycles]


def test_every_package_is_installed():
    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
    packages = {m for m, p in MODULES.items() if p.name == "__init__.py"}
    assert set(cfg["packages"]) == packages
    assert cfg["package-dir"] == {v: k for k, v in FOLDERS.items()}


def _imports_matplotlib(path: Path) -> bool:
    for node in ast.walk(ast.parse(path.read_text())):
        names = [a.name for a in node.names] if isinstance(node, ast.Import) else \
            [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else []
        if any(n.split(".")[0] == "matplotlib" for n in names):
            return True
    return False


def test_matplotlib_only_in_report_figures():
    users = sorted(m for m, p in MODULES.items() if _imports_matplotlib(p))
    assert users == ["tsa_topp.analysis.report.figures"], users


# the workspace's folder outside the repository, spelled in parts so this file does not name it
_OUTSIDE = "shared"


@pytest.mark.parametrize("pattern", ["../" + _OUTSIDE, _OUTSIDE + "/spec", _OUTSIDE + "/notes"])
def test_nothing_points_outside_the_repository(pattern):
    files = [p for p in ROOT.rglob("*") if p.is_file() and p.suffix in {".py", ".md", ".ipynb", ".toml", ".txt"}
             and not any(part.startswith(".") for part in p.relative_to(ROOT).parts)
             and "report" not in p.relative_to(ROOT).parts[:1]]
    hits = [str(p.relative_to(ROOT)) for p in files if pattern in p.read_text(errors="ignore")
            and p != Path(__file__).resolve()]
    assert not hits, hits


# ---- tests mirror the modules --------------------------------------------------------------------
# A module's test lives at the mirror path: ``analysis/report/writer.py`` is tested by
# ``tests/analysis/report/test_writer.py``. A module of a subpackage may instead be tested by its
# package's test (``tsa_topp/ocp/shooting.py`` by ``tests/tsa_topp/test_ocp.py``, the CLI's modules
# by ``tests/analysis/cli/test_cli.py``). A module tested
# elsewhere says where and why in COVERED_BY, so a newcomer who does not find the mirror file finds
# the reason; an entry that is no longer needed fails.
COVERED_BY: dict[str, tuple[str, str]] = {
    "analysis/identify/fit.py": ("tests/analysis/identify/test_roundtrip.py",
                                 "the fit is judged by recovering a hidden device from its simulated logs"),
    "analysis/identify/planning.py": ("tests/analysis/identify/test_roundtrip.py",
                                      "the back-off is judged on the devices the fit admits"),
    "analysis/identify/simulated.py": ("tests/analysis/identify/test_roundtrip.py",
                                       "the simulated rig's logs are the round trip's input"),
    "analysis/report/measure.py": ("tests/analysis/report/test_experiment.py",
                                   "a part of the experiment: its typed result is checked against results.json"),
    "analysis/report/tracked.py": ("tests/analysis/report/test_experiment.py",
                                   "a part of the experiment: its typed result is checked against results.json"),
    "analysis/report/parts.py": ("tests/analysis/report/test_experiment.py",
                                 "the parts' typed results, built and serialized by the experiment"),
    "analysis/report/closed_loop.py": ("tests/analysis/report/test_claims.py",
                                       "the stability and model-error records the claims are made from"),
    "analysis/report/pair.py": ("tests/analysis/report/test_sections.py", "the pair's part, read by its section"),
    "analysis/report/provenance.py": ("tests/analysis/report/test_sections.py",
                                      "the provenance is judged where the report prints it"),
    "baselines/planners.py": ("tests/tsa_topp/test_planners.py",
                              "the baselines' entry point specs, loaded the way a user's are"),
    "baselines/toppra_constraints.py": ("tests/baselines/test_toppra_planner.py",
                                        "the TSA rows are judged by the plans toppra makes with them"),
    "baselines/toppra_rows.py": ("tests/baselines/test_toppra_planner.py",
                                 "the rows of every device, judged by the plans (the pair's in test_toppra_pair.py)"),
    "tsa_topp/checks.py": ("tests/analysis/test_bad_inputs.py", "the validators, one row of bad input each"),
    "tsa_topp/errors.py": ("tests/analysis/test_bad_inputs.py", "every bad input's error type and message"),
    "tsa_topp/plausibility.py": ("tests/tsa_topp/test_params.py",
                                 "the plausible ranges are judged through the parameters and limits they guard"),
    "tsa_topp/status.py": ("tests/tsa_topp/test_export_c.py",
                           "the one status enum, the same on the C side: judged against the exported header"),
    "analysis/testbed/chains.py": ("tests/analysis/testbed/test_simulate.py",
                                   "the record lengths, judged on the chained runs they make comparable"),
    "analysis/testbed/compiled.py": ("tests/analysis/testbed/test_loop.py",
                                     "the compiler switch: the compiled loop against the reference Python plant"),
    "analysis/testbed/controller.py": ("tests/analysis/testbed/test_simulate.py",
                                       "the E17 controller and its gain readings, judged in closed loop"),
    "analysis/testbed/facts.py": ("tests/analysis/testbed/test_calibration.py",
                                  "the rig facts, judged per configuration as the calibration judges them"),
    "analysis/testbed/linear.py": ("tests/analysis/testbed/test_stability.py",
                                   "the linearized plant, judged by the stability it predicts"),
    "analysis/testbed/metrics.py": ("tests/analysis/testbed/test_simulate.py",
                                    "settling, overshoot, slack and kappa, on tracked runs"),
    "analysis/testbed/pair_kalman.py": ("tests/analysis/testbed/test_pair_simulate.py",
                                        "the pair's estimator, judged in the pair's closed loop"),
    "analysis/testbed/physics.py": ("tests/analysis/testbed/test_plant.py",
                                    "the compiled arithmetic behind Plant, judged through the plant"),
    "analysis/testbed/result.py": ("tests/analysis/testbed/test_simulate.py", "the record of a tracked plan"),
}


def _source_files() -> list[Path]:
    return [p for p in MODULES.values() if p.name not in ("__init__.py", "__main__.py")]


def _mirrors(path: Path) -> list[Path]:
    """The module's own test, then (inside a subpackage) its package's test, beside the package's
    folder or inside it (``tests/analysis/test_sweep.py``, ``tests/analysis/cli/test_cli.py``)."""
    rel = path.relative_to(ROOT)
    out = [ROOT / "tests" / rel.parent / f"test_{rel.name}"]
    if len(rel.parts) > 2:   # folder/package/module.py
        out += [ROOT / "tests" / rel.parent.parent / f"test_{rel.parent.name}.py",
                ROOT / "tests" / rel.parent / f"test_{rel.parent.name}.py"]
    return out


def _mirrored(path: Path) -> bool:
    return any(m.is_file() for m in _mirrors(path))


def test_every_module_has_its_mirror_test_or_says_where_it_is_tested():
    missing = sorted(str(p.relative_to(ROOT)) for p in _source_files()
                     if not _mirrored(p) and str(p.relative_to(ROOT)) not in COVERED_BY)
    assert not missing, "no mirror test and no COVERED_BY entry: " + ", ".join(missing)


def test_covered_by_entries_are_true_and_needed():
    sources = {str(p.relative_to(ROOT)): p for p in _source_files()}
    wrong = []
    for module, (test, why) in sorted(COVERED_BY.items()):
        if module not in sources:
            wrong.append(f"{module}: no such module")
        elif _mirrored(sources[module]):
            wrong.append(f"{module}: has its mirror test now; drop the entry")
        elif not (ROOT / test).is_file():
            wrong.append(f"{module}: {test} does not exist")
        elif not why.strip():
            wrong.append(f"{module}: no reason given")
    assert not wrong, wrong


def _private_imports(path: Path) -> list[str]:
    """``from project_module import _name`` anywhere in ``path`` (a module's own privates stay its own)."""
    hits = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "").split(".")[0]
                                                 in ("tsa_topp", "tests", "benchmarks")):
            hits += [f"{path.relative_to(ROOT)}:{node.lineno} imports {a.name} from {node.module or '.'}"
                     for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
    return hits


def test_no_module_imports_another_modules_private_name():
    files = list(MODULES.values()) + sorted((ROOT / "tests").rglob("*.py")) + sorted((ROOT / "benchmarks").rglob("*.py"))
    hits = [h for f in files for h in _private_imports(f)]
    assert not hits, hits
