"""The installed package: a wheel built from the source (no editable install) adds exactly one
top-level import name, ``tsa_topp``, declares no report-only dependency for the core, and plans a
move from a fresh virtual environment without loading matplotlib.

The fresh environment sees the wheel and, through a ``.pth`` line, only the distributions the core
requires (numpy, scipy, casadi, ruckig and what they require), linked from this interpreter's
site-packages: toppra, python-control, matplotlib and tqdm are absent there, as on a core install.
The wheel is built once per run (the tests share one xdist worker: ``make test`` uses
``--dist loadgroup``).
"""
from __future__ import annotations

import email.parser
import json
import os
import re
import shutil
import subprocess
import sys
import venv
import zipfile
from importlib import metadata
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
pytestmark = [pytest.mark.xdist_group("wheel"), pytest.mark.slow]

REPORT_ONLY = {"matplotlib", "tqdm", "toppra", "control"}
_TOP_IGNORED = {".git", ".venv", "report", "build", ".pytest_cache", ".hypothesis", "soak.json"}


def _ignore(folder: str, names: list[str]) -> set[str]:
    """What a clean clone does not have: the top level's working folders, caches everywhere."""
    top = Path(folder) == ROOT
    return {n for n in names if (top and n in _TOP_IGNORED) or n == "__pycache__" or n.endswith(".egg-info")}


def _name(requirement: str) -> str:
    return re.split(r"[\s;<>=!~\[(]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _core_closure() -> list[metadata.Distribution]:
    """The distributions a core install of tsa-topp pulls in (requirements without extras, recursively)."""
    seen: dict[str, metadata.Distribution] = {}
    todo = [r for r in metadata.requires("tsa-topp") or [] if "extra ==" not in r]
    while todo:
        name = _name(todo.pop())
        if name in seen:
            continue
        dist = metadata.distribution(name)
        seen[name] = dist
        todo += [r for r in dist.requires or [] if "extra ==" not in r]
    return list(seen.values())


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    src = tmp_path_factory.mktemp("src") / "tsa-topp"
    shutil.copytree(ROOT, src, ignore=_ignore)
    out = tmp_path_factory.mktemp("wheel")
    res = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w",
                          str(out), str(src)], capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    (whl,) = out.glob("tsa_topp-*.whl")
    return whl


@pytest.fixture(scope="module")
def fresh(wheel, tmp_path_factory) -> Path:
    """A new virtual environment with the wheel installed and only the core's dependencies visible."""
    env = tmp_path_factory.mktemp("venv") / "env"
    venv.create(env, with_pip=False)
    py = env / "bin" / "python"
    subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "--no-index", "-q",
                    str(wheel)], check=True, capture_output=True, text=True)
    deps = env.parent / "core-deps"
    deps.mkdir()
    for dist in _core_closure():
        tops = {Path(str(f)).parts[0] for f in dist.files or [] if not str(f).startswith("..")}
        for top in tops:
            target = Path(dist.locate_file(top))
            if target.exists() and not (deps / top).exists():
                (deps / top).symlink_to(target)
    site = Path(subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                               check=True, capture_output=True, text=True).stdout.strip())
    (site / "core-deps.pth").write_text(f"{deps}\n")
    return env


def _run(env: Path, *argv: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(env / "bin" / argv[0]), *argv[1:]], capture_output=True, text=True, cwd=cwd, timeout=300)


def test_wheel_adds_only_the_tsa_topp_namespace(wheel):
    with zipfile.ZipFile(wheel) as z:
        names = z.namelist()
        info = next(n for n in names if n.endswith(".dist-info/RECORD")).rpartition("/")[0]
        top_level = z.read(f"{info}/top_level.txt").decode().split()
        meta = email.parser.Parser().parsestr(z.read(f"{info}/METADATA").decode())
    tops = {n.split("/")[0] for n in names if not n.split("/")[0].endswith((".dist-info", ".data"))}
    assert tops == {"tsa_topp"} and top_level == ["tsa_topp"], (tops, top_level)
    for part in ("tsa_topp/baselines/toppra_planner.py", "tsa_topp/analysis/testbed/plant.py",
                 "tsa_topp/analysis/report/data/reference_sequence.toml", "tsa_topp/analysis/cli/__main__.py",
                 "tsa_topp/analysis/testbed/data/calibration.json.gz", "tsa_topp/online/c/online.c.in",
                 "tsa_topp/online/c/online.h.in"):
        assert part in names
    core = {_name(r) for r in meta.get_all("Requires-Dist") if "extra ==" not in r}
    assert core == {"numpy", "scipy", "casadi", "ruckig"}, core
    assert not core & REPORT_ONLY


def test_core_install_lacks_the_report_packages(fresh, tmp_path):
    probe = "import importlib.util as u; print([m for m in %r if u.find_spec(m)])" % sorted(REPORT_ONLY)
    res = _run(fresh, "python", "-c", probe, cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.strip() == "[]", res.stderr


def test_cli_plans_from_the_wheel(fresh, tmp_path):
    res = _run(fresh, "tsa-topp", "plan", "--from", "5", "--to", "30", "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    rec = json.loads(res.stdout)
    assert rec["feasible"] is True and rec["method"] == "phase-plane" and rec["duration_s"] > 0


def test_export_c_from_the_wheel(fresh, tmp_path):
    # the C templates are package data: the installed command finds them (a tiny atlas, own cache)
    env = {**os.environ, "TSA_TOPP_CACHE": str(tmp_path / "cache")}
    res = subprocess.run([str(fresh / "bin" / "tsa-topp"), "export-c", "--out", str(tmp_path / "c"),
                          "--atlas-positions", "2", "--atlas-strokes", "2", "--intervals", "40"],
                         capture_output=True, text=True, cwd=tmp_path, timeout=300, env=env)
    assert res.returncode == 0, res.stderr
    assert "tsa_online_plan_move" in (tmp_path / "c" / "tsa_online.c").read_text()


def test_planning_does_not_load_matplotlib(fresh, tmp_path):
    code = """
import sys
import tsa_topp
from tsa_topp import Transition, plan_phase_plane, verify
from tsa_topp.ocp import plan_ocp_jerk
from tsa_topp.analysis import registry
from tsa_topp.analysis.cli import main
tr = Transition(5e-3, 30e-3)
plans = [plan_phase_plane(tr), plan_ocp_jerk(tr, intervals=40), registry.plan(tr, "ruckig")]
assert all(verify(p).feasible for p in plans)
assert main(["plan", "--from", "30", "--to", "5", "--method", "ocp-jerk", "--intervals", "40", "--json"]) == 0
print(tsa_topp.__file__)
print(sorted(m for m in sys.modules if m.split(".")[0] in ("matplotlib", "toppra", "control", "tqdm")))
"""
    res = _run(fresh, "python", "-c", code, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert lines[-2].startswith(str(fresh)), lines[-2]  # the wheel's copy, not the source tree
    assert lines[-1] == "[]", lines[-1]


def test_the_core_plans_a_baseline_by_name_through_its_entry_point(fresh, tmp_path):
    # no analysis import: the registry finds ruckig through the wheel's entry point, and refuses
    # toppra (not in a core install) naming its extra
    code = """
import sys
import tsa_topp
from tsa_topp import MissingDependencyError, Transition, verify
tr = Transition(5e-3, 30e-3)
traj = tsa_topp.plan(tr, "ruckig")
assert traj.info.method == "ruckig" and verify(traj).feasible
try:
    tsa_topp.plan(tr, "toppra")
except MissingDependencyError as exc:
    print(exc)
print(tsa_topp.planner_names("pair"))
print(sorted(m for m in sys.modules if m.split(".")[0] == "tsa_topp" and ".analysis" in m))
"""
    res = _run(fresh, "python", "-c", code, cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.strip().splitlines()
    assert "pip install 'tsa-topp[toppra]'" in lines[-3], lines
    assert lines[-2] == "['phase-plane', 'toppra-min-tension', 'ocp', 'ocp-jerk']" and lines[-1] == "[]", lines


@pytest.mark.parametrize("argv, extra", [
    (["plan", "--from", "5", "--to", "30", "--method", "toppra"], "toppra"),
    (["track", "--from", "5", "--to", "30"], "testbed"),
    (["stability"], "testbed"),
    (["report", "--quick", "--out", "r"], "report"),
])
def test_missing_extra_is_one_line_naming_it(fresh, tmp_path, argv, extra):
    res = _run(fresh, "tsa-topp", *argv, cwd=tmp_path)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2 and len(lines) == 1, res.stderr
    assert f"pip install 'tsa-topp[{extra}]'" in lines[0]
    assert not (tmp_path / "r").exists()


def test_a_newcomers_journey_from_the_wheel(fresh, tmp_path):
    """From the installed command alone: a template, a mm-for-m slip refused naming the key and the
    unit, the fixed file planned, exported to CSV (with its provenance) and to C; the messages name
    the flags the user typed."""
    env = {**os.environ, "TSA_TOPP_CACHE": str(tmp_path / "cache")}

    def tsa(*argv):
        return subprocess.run([str(fresh / "bin" / "tsa-topp"), *argv], capture_output=True, text=True, cwd=tmp_path,
                              timeout=300, env=env)

    assert tsa("params", "--template", "--out", "mine.toml").returncode == 0
    mine = tmp_path / "mine.toml"
    text = mine.read_text()
    assert "length_m = 0.169 " in text
    mine.write_text(text.replace("length_m = 0.169 ", "length_m = 250 "))   # millimetres typed into a metre key
    res = tsa("plan", "--from", "5", "--to", "30", "--params", "mine.toml")
    assert res.returncode == 2 and res.stdout == "" and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "mine.toml: [tsa] length_m = 250 m is outside the plausible range" in res.stderr
    assert "did you mean 0.25 m, i.e. 250 mm?" in res.stderr

    mine.write_text(text.replace("length_m = 0.169 ", "length_m = 0.25 "))
    for argv, flag_words in ((["--torque", "0.035"], "--torque = 0.035 mN·m is outside the plausible range [0.1, 10000] "
                                                     "mN·m of a TSA motor's torque bound: did you mean 35 mN·m"),
                             (["--jerk", "500"], "--jerk does not apply to --method phase-plane"),
                             (["--torqe", "30"], "(did you mean --torque?)")):
        res = tsa("plan", "--from", "5", "--to", "30", "--params", "mine.toml", *argv)
        assert res.returncode == 2 and flag_words in res.stderr, res.stderr

    res = tsa("plan", "--from", "5", "--to", "30", "--params", "mine.toml", "--method", "ocp-jerk", "--intervals", "40",
              "--export", "plan.csv")
    assert res.returncode == 0, res.stderr
    assert "  device     = mine.toml\n" in res.stdout and "  method     = ocp-jerk (--intervals 40)\n" in res.stdout
    assert "|tau| <= 35 mN·m (--torque)" in res.stdout and "from mine.toml [limits]" in res.stdout
    side = json.loads((tmp_path / "plan.csv.json").read_text())
    assert side["params_SI"]["length"] == 0.25 and side["method"] == "ocp-jerk" and side["feasible"] is True
    assert (tmp_path / "plan.csv").read_text().startswith("t_s,")

    res = tsa("export-c", "--out", "c", "--params", "mine.toml", "--atlas-positions", "2", "--atlas-strokes", "2",
              "--intervals", "40")
    assert res.returncode == 0, res.stderr
    assert "preparing the atlas" in res.stderr and "tsa_online_plan_move" in (tmp_path / "c" / "tsa_online.c").read_text()
