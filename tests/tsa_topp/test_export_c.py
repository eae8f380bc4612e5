"""Tests of the C export of the online planner (tsa_topp.online.export), issue 14.

The reference is the Python planner :func:`~tsa_topp.online.plan_online` on the same atlas: the
export is compiled with the system C compiler (strict C99, warnings as errors) together with a
harness (tests/tsa_topp/c/run_moves.c) that plans moves read from stdin and prints their 1 kHz
samples; every number is compared with the Python plan's at the same times. A coarse atlas keeps
the preparation to a few seconds; the C does not depend on the resolution beyond its tables.
"""
from __future__ import annotations

import math
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from tsa_topp import InvalidParameterError, Limits, TSAParams, Transition
from tsa_topp.analysis.cli import main
from tsa_topp.online import AtlasSpec, get_atlas, plan_online
from tsa_topp.online.export import C_FLAGS, compile_c, export_c

from ..problems import spread_transitions

pytestmark = [pytest.mark.xdist_group("export-c"),
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on this machine")]

SPEC = AtlasSpec(positions=3, strokes=5, intervals=60)
HARNESS = Path(__file__).resolve().parent / "c" / "run_moves.c"
FIELDS = ("X", "Xd", "Xdd", "theta", "theta_dot", "torque", "tension")
#: the statuses of the C (tsa_online.h)
OK, BAD_INPUT, NOT_COVERED = 0, 1, 2


@pytest.fixture(scope="module")
def moves() -> list[Transition]:
    return spread_transitions(20, seed=14)


@pytest.fixture(scope="module")
def python_plans(moves):
    return [plan_online(tr, atlas=SPEC) for tr in moves]


@pytest.fixture(scope="module", params=["double", "float"])
def built(request, tmp_path_factory):
    out = tmp_path_factory.mktemp(f"export-{request.param}")
    exp = export_c(out, atlas=SPEC, real=request.param)
    return exp, compile_c(exp, HARNESS, out / "run_moves")


def _run(exe: Path, ends: list[tuple[float, float]]) -> list[tuple[int, float, np.ndarray | None]]:
    text = "".join(f"{a!r} {b!r}\n" for a, b in ends)
    lines = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True).stdout.splitlines()
    out, i = [], 0
    while i < len(lines):
        _, status, duration, _, _ = lines[i].split()
        i += 1
        rows = None
        if int(status) == OK:
            n = int(math.ceil(float(duration) * 1000.0 - 1e-9)) + 1
            rows = np.array([[float(v) for v in line.split()] for line in lines[i:i + n]])
            i += n
        out.append((int(status), float(duration), rows))
    return out


def _errors(moves, plans, results) -> tuple[dict[str, float], int]:
    """Per quantity, the largest |C − Python| over the move's samples relative to the largest |Python|
    value of that quantity in the move; and the number of moves both planned from the atlas."""
    worst = dict.fromkeys(("duration",) + FIELDS, 0.0)
    planned = 0
    for tr, py, (status, duration, rows) in zip(moves, plans, results):
        # the C plans exactly the moves the Python planner answers from the atlas: the others are
        # the exact ocp-jerk's, which the C leaves to the host
        # and both name the same status (PlanStatus: the C's return codes) for every move
        assert status == py.info.status and (status == OK) == (py.info.source == "atlas"), (tr, status,
                                                                                           py.info.reason)
        if status != OK:
            continue
        planned += 1
        worst["duration"] = max(worst["duration"], abs(duration - py.duration) / py.duration)
        s = py.evaluate(rows[:, 0])
        assert rows[-1, 0] >= py.duration - 1e-3 and rows[-1, 1] == pytest.approx(tr.goal, rel=1e-6)
        for col, name in enumerate(FIELDS, 1):
            ref = getattr(s, name)
            worst[name] = max(worst[name], float(np.abs(rows[:, col] - ref).max() / np.abs(ref).max()))
    return worst, planned


def test_the_export_is_strict_c99_with_math_h_only(built):
    exp, _ = built
    src, hdr = exp.source.read_text(), exp.header.read_text()
    assert set(re.findall(r"#include\s*[<\"]([^>\"]+)", src + hdr)) == {"math.h", "tsa_online.h"}
    assert not re.search(r"\b(malloc|calloc|realloc|free|printf|stdio)\b", src + hdr)
    assert {"-std=c99", "-Wall", "-pedantic", "-Werror"} <= set(C_FLAGS)  # what compiled it (the fixture)
    n_nodes = 2 * SPEC.positions * SPEC.strokes
    assert exp.table_bytes == n_nodes * (SPEC.intervals + 1) * (8 if exp.real == "double" else 4) + n_nodes
    assert exp.nodes + exp.refused == n_nodes and exp.nodes > 0


def test_the_c_planner_agrees_with_the_python_planner_at_1khz(built, moves, python_plans):
    exp, exe = built
    worst, planned = _errors(moves, python_plans, _run(exe, [(t.start, t.goal) for t in moves]))
    assert planned >= 10, planned
    if exp.real == "double":
        assert max(worst.values()) <= 1e-6, worst
    else:
        # float32 tables and arithmetic (measured 2026-12 on these moves: torque 2.1e-3, Ẍ 1.8e-3,
        # duration 7.2e-5 of the Python plan's; docs/model.md §7.1 states it): a bound, not a target
        assert max(worst.values()) <= 1e-2, worst


def test_the_c_refuses_what_it_cannot_plan(built):
    _, exe = built
    at = get_atlas(TSAParams(), Limits(), 0.05, SPEC)
    # equal ends, a non-finite end; a stroke below min_twist, an end above the atlas's range, an end
    # below the operating range (where J = 0: the Python Transition refuses it)
    res = _run(exe, [(5e-3, 5e-3), (float("nan"), 5e-3), (20e-3, 20e-3 + 1e-9), (5e-3, at.ranges[0][1] + 1e-4),
                     (0.0, 10e-3), (10e-3, 0.5 * at.ranges[1][0])])
    assert [r[0] for r in res] == [BAD_INPUT, BAD_INPUT, NOT_COVERED, NOT_COVERED, NOT_COVERED, NOT_COVERED]


def test_export_c_from_the_command_line(tmp_path, capsys):
    rc = main(["export-c", "--out", str(tmp_path), "--float", "--atlas-positions", str(SPEC.positions),
               "--atlas-strokes", str(SPEC.strokes), "--intervals", str(SPEC.intervals), "--name", "rig_a"])
    assert rc == 0
    out = capsys.readouterr().out
    assert (tmp_path / "rig_a.h").exists() and (tmp_path / "rig_a.c").exists()
    assert "float" in out and "kB" in out
    assert "typedef float rig_a_real;" in (tmp_path / "rig_a.h").read_text()


@pytest.mark.parametrize("kwargs, match", [
    (dict(real="half"), r"real = 'half' is unknown; valid: double, float"),
    (dict(name="1rig"), r"name = '1rig' must be a C identifier"),
])
def test_bad_export_options_are_typed_errors(tmp_path, kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        export_c(tmp_path, atlas=SPEC, **kwargs)
