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
