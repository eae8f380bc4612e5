"""Tests of the C export of the online planner (tsa_topp.online.export), issues 14 and 23.

The reference is the Python planner's atlas path :func:`~tsa_topp.online.plan_from_atlas` (the part
of :func:`~tsa_topp.online.plan_online` the C computes) on the same atlas: the export is compiled with
the system C compiler (strict C99, the warnings of C_FLAGS as errors) together with a harness
(tests/tsa_topp/c/run_moves.c) that plans moves read from stdin and prints their 1 kHz samples;
status, number of checks, duration and every sample are compared with the Python plan's on 300
random moves and the three the float build once got wrong. A coarse atlas keeps the preparation to
a few seconds; the C does not depend on the resolution beyond its tables.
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
from tsa_topp.online import AtlasSpec, get_atlas, plan_from_atlas
from tsa_topp.online.planner import trajectory_of
from tsa_topp.online.export import C_FLAGS, compile_c, export_c
from tsa_topp.status import PlanStatus

from ..support.problems import spread_transitions

pytestmark = [pytest.mark.xdist_group("export-c"),
              pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler (cc) on this machine")]

SPEC = AtlasSpec(positions=3, strokes=5, intervals=60)
HARNESS = Path(__file__).resolve().parent / "c" / "run_moves.c"
FIELDS = ("X", "Xd", "Xdd", "theta", "theta_dot", "torque", "tension")
OK, BAD_INPUT, NOT_COVERED = PlanStatus.OK, PlanStatus.BAD_INPUT, PlanStatus.NOT_COVERED
#: the float build's agreement with the Python (double) planner, stated (docs/firmware.md): every
#: sample's quantity within FLOAT_SAMPLE_TOL of the move's largest |value|, t_f within
#: FLOAT_DURATION_TOL (measured 2026-12 on these 303 moves, 279 planned: torque 2.3e-5, Ẍ 2.6e-5, t_f
#: 1.1e-6 with the path kept and streaming alike)
FLOAT_SAMPLE_TOL, FLOAT_DURATION_TOL = 2e-4, 1e-5
#: the double build's (measured: torque 1.7e-13, t_f 6.1e-15)
DOUBLE_TOL = 1e-9


@pytest.fixture(scope="module")
def moves() -> list[Transition]:
    # 300 spread moves and the three on which an earlier float build disagreed beyond its bound
    return spread_transitions(300, seed=23) + [Transition(20e-3, 21e-3), Transition(40e-3, 49e-3),
                                               Transition(45e-3, 10e-3)]


@pytest.fixture(scope="module")
def python_plans(moves):
    return [plan_from_atlas(tr, atlas=SPEC) for tr in moves]


#: the C flag of the check that recomputes every sample at every candidate duration (the Cortex-M7
#: build's) instead of keeping the move's path on the stack (the default)
STREAM = "-DTSA_ONLINE_KEEP_PATH=0"


@pytest.fixture(scope="module", params=["double", "float", "float-stream"])
def built(request, tmp_path_factory):
    real, _, stream = request.param.partition("-")
    out = tmp_path_factory.mktemp(f"export-{request.param}")
    exp = export_c(out, atlas=SPEC, real=real)
    return exp, compile_c(exp, HARNESS, out / "run_moves", flags=C_FLAGS + ((STREAM,) if stream else ()))


def _run(exe: Path, ends: list[tuple[float, float]]) -> list[tuple[int, float, np.ndarray | None, int]]:
    text = "".join(f"{a!r} {b!r}\n" for a, b in ends)
    lines = subprocess.run([str(exe)], input=text, capture_output=True, text=True, check=True).stdout.splitlines()
    out, i = [], 0
    while i < len(lines):
        _, status, duration, _, evaluations = lines[i].split()
        i += 1
        rows = None
        if int(status) == OK:
            n = int(math.ceil(float(duration) * 1000.0 - 1e-9)) + 1
            rows = np.array([[float(v) for v in line.split()] for line in lines[i:i + n]])
            i += n
        out.append((int(status), float(duration), rows, int(evaluations)))
    return out


def _errors(moves, plans, results) -> tuple[dict[str, float], int]:
    """Per quantity, the largest |C − Python| over the move's samples relative to the largest |Python|
    value of that quantity in the move; and the number of moves both planned from the atlas."""
    worst = dict.fromkeys(("duration",) + FIELDS, 0.0)
    planned = 0
    for tr, py, (status, duration, rows, evaluations) in zip(moves, plans, results):
        # the same decisions: the same status and the same number of checks on every move
        assert (status, evaluations) == (int(py.status), py.evaluations), (tr, status, py.reason)
        if status != OK:
            continue
        planned += 1
        worst["duration"] = max(worst["duration"], abs(duration - py.duration) / py.duration)
        s = trajectory_of(tr, py).evaluate(rows[:, 0])
        assert rows[-1, 0] >= py.duration - 1e-3 and rows[-1, 1] == pytest.approx(tr.goal, rel=1e-6)
        for col, name in enumerate(FIELDS, 1):
            ref = getattr(s, name)
            worst[name] = max(worst[name], float(np.abs(rows[:, col] - ref).max() / np.abs(ref).max()))
    return worst, planned


def test_the_export_is_strict_c99_with_math_h_only(built):
    exp, _ = built
    src, hdr = exp.source.read_text(), exp.header.read_text()
    assert set(re.findall(r"#include\s*[<\"]([^>\"]+)", src + hdr)) == {"math.h", "tsa_online.h"}
    code = re.sub(r"/\*.*?\*/", "", src, flags=re.S)  # the code, not its comments
    assert not re.search(r"\b(malloc|calloc|realloc|free|printf|stdio|errno)\b", code)
    # the flags the fixture compiled with: the warnings, every one an error
    assert {"-std=c99", "-Wall", "-Wextra", "-pedantic", "-Wdouble-promotion", "-Wfloat-conversion",
            "-Wmissing-prototypes", "-Werror"} <= set(C_FLAGS)
    n_nodes = 2 * SPEC.positions * SPEC.strokes
    assert exp.table_bytes == n_nodes * (SPEC.intervals + 2) * (8 if exp.real == "double" else 4) + n_nodes
    assert exp.nodes + exp.refused == n_nodes and exp.nodes > 0


def test_the_workspace_the_header_states_is_the_c_s(built, tmp_path):
    exp, _ = built
    prog = tmp_path / "size.c"
    prog.write_text(f'#include <stdio.h>\n#include "{exp.source}"\n'
                    'int main(void) { printf("%lu\\n", (unsigned long)sizeof(path_t)); return 0; }\n')
    exe = tmp_path / "size"
    subprocess.run(["cc", "-std=c99", "-I", str(exp.header.parent), "-o", str(exe), str(prog), "-lm"], check=True)
    size = int(subprocess.run([str(exe)], capture_output=True, text=True, check=True).stdout)
    assert exp.workspace_bytes == size > 0
    assert f"workspace is {size:,} bytes" in exp.header.read_text()


def test_the_status_enum_is_planstatus(tmp_path):
    # written from the one enum: every code and its words, in the header and in status_text
    exp = export_c(tmp_path, atlas=SPEC, real="float")
    hdr, src = exp.header.read_text(), exp.source.read_text()
    for s in PlanStatus:
        assert re.search(rf"TSA_ONLINE_{s.name} = {int(s)}\b", hdr), s
        assert f'case TSA_ONLINE_{s.name}: return "{s.text}";' in src, s


def test_the_c_planner_makes_the_python_planners_decisions_at_1khz(built, moves, python_plans):
    exp, exe = built
    worst, planned = _errors(moves, python_plans, _run(exe, [(t.start, t.goal) for t in moves]))
    assert planned >= 200, planned
    assert sum(p.status != OK for p in python_plans) >= 10  # the refusals are compared too
    if exp.real == "double":
        assert max(worst.values()) <= DOUBLE_TOL, worst
    else:
        assert worst.pop("duration") <= FLOAT_DURATION_TOL
        assert max(worst.values()) <= FLOAT_SAMPLE_TOL, worst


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


# --- the float export on a Cortex-M7 (tsa_topp.online.firmware) ------------------------------------------
def _m7_tools():
    """The cross-compiler and the emulator, or one line saying which is missing (a failure, not a skip:
    the Makefile's arm-toolchain step and the firmware extra install them)."""
    from tsa_topp import MissingDependencyError
    from tsa_topp.online.firmware import TOOLCHAIN_PACKAGES

    if shutil.which("arm-none-eabi-gcc") is None:
        pytest.fail(f"arm-none-eabi-gcc not found: apt-get install {' '.join(TOOLCHAIN_PACKAGES)} "
                    f"(make arm-toolchain)", pytrace=False)
    try:
        import unicorn  # noqa: F401
    except ImportError:
        pytest.fail("unicorn not installed: pip install -e '.[firmware]'", pytrace=False)
    return MissingDependencyError


@pytest.fixture(scope="module")
def m7(tmp_path_factory):
    from tsa_topp.online.firmware import M7, build_m7

    _m7_tools()
    out = tmp_path_factory.mktemp("m7")
    exp = export_c(out, atlas=SPEC, real="float")
    host = compile_c(exp, HARNESS, out / "run_moves", flags=C_FLAGS + (STREAM,))  # as build_m7 compiles it
    img = build_m7(exp, out / "m7")  # C_FLAGS' warnings are errors here too
    return exp, img, M7(img), host


def test_the_float_export_for_a_cortex_m7_has_no_double_precision_symbol(m7):
    from tsa_topp.online.firmware import undefined_symbols

    exp, img, _, _ = m7
    # what the export's object takes from elsewhere: at most the compiler's block copy (a struct
    # return); no __aeabi_d* helper, no double math function, no errno
    assert set(undefined_symbols(img.elf.parent / f"{exp.source.stem}.o")) <= {"memcpy", "memset"}
    double = re.compile(r"^(__aeabi_d\w*|__aeabi_[fi]2d|__\w*df\d?|sqrt|log|exp|asin|fabs|__errno|errno)$")
    assert not [name for name in img.symbols if double.match(name)], sorted(img.symbols)


def test_the_cortex_m7_build_plans_bit_for_bit_as_the_host_float_build(m7, moves):
    import struct

    _, _, emu, host = m7
    picked = moves[:7] + moves[-3:]
    ref = _run(host, [(t.start, t.goal) for t in picked])
    for tr, (status, duration, rows, checks) in zip(picked, ref):
        c = emu.call("m7_plan", tr.start, tr.goal)
        assert (c.result, int.from_bytes(emu.read("m7_checks"), "little", signed=True)) == (status, checks), tr
        assert c.instructions > 0 and c.stack_bytes > 0
        if status != OK:
            continue
        got = struct.unpack_from("<4f", emu.read("m7_plan_buf"))[3]
        assert got == np.float32(duration), (tr, got, duration)
        for row in rows[:: max(1, len(rows) // 7)]:
            emu.call("m7_sample", float(row[0]))
            sample = np.frombuffer(emu.read("m7_ref"), dtype="<f4")
            # the reference struct: X, Xd, Xdd, theta, theta_dot, torque, tension
            assert np.array_equal(sample, row[1:].astype(np.float32)), (tr, row[0], sample, row[1:])


def test_a_zeroed_plan_gives_a_zero_reference_and_a_failed_plan_leaves_the_plan_alone(m7):
    exp, img, emu, _ = m7
    emu.uc.mem_write(img.symbols["m7_plan_buf"][0], bytes(img.plan_bytes))
    emu.call("m7_sample", 0.01)
    assert not np.any(np.frombuffer(emu.read("m7_ref"), dtype="<f4"))
    assert emu.call("m7_plan", 5e-3, 30e-3).result == OK
    before = emu.read("m7_plan_buf")
    for ends in [(5e-3, 5e-3), (float("nan"), 5e-3), (20e-3, 20e-3 + 1e-9)]:  # bad input, not covered
        assert emu.call("m7_plan", *ends).result != OK
        assert emu.read("m7_plan_buf") == before


def _states_through(main: Path, exe: Path, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """50 random states (X [m], Ẋ, Ẍ, direction) through a C program reading them from stdin
    (compiled with every warning as an error), and its printed rows."""
    subprocess.run(["cc", "-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-o", str(exe), str(main), "-lm"],
                   check=True)
    rng = np.random.default_rng(seed)
    states = np.c_[rng.uniform(1e-4, 0.06, 50), rng.uniform(-0.5, 0.5, 50), rng.uniform(-20, 20, 50),
                   rng.choice([-1.0, 1.0], 50)]
    out = subprocess.run([str(exe)], input="".join(" ".join(repr(float(v)) for v in row) + "\n" for row in states),
                         capture_output=True, text=True, check=True).stdout
    return states, np.array([[float(v) for v in line.split()] for line in out.splitlines()])


def test_the_emitted_c_is_the_model(tmp_path):
    # the C the emitter writes from the CasADi graph (one shared division, constants gathered)
    # against tsa_topp.model.motor_state itself, in double, at states across the range
    from tsa_topp import model
    from tsa_topp.online.emit import emit_c_function
    from tsa_topp.online.export import reference_model_function

    p = TSAParams()
    code = emit_c_function(reference_model_function(p), "ref_model", "double", ("X", "Xd", "Xdd", "d"),
                           ("theta", "theta_dot", "tension", "torque"))
    assert code.count(" / ") == 1 and code.count("sqrt(") == 1  # one division, one square root
    main = tmp_path / "main.c"
    main.write_text("#include <math.h>\n#include <stdio.h>\n" + code + """
int main(void)
{
    double X, Xd, Xdd, d, o[4];
    while (scanf("%lf %lf %lf %lf", &X, &Xd, &Xdd, &d) == 4) {
        ref_model(X, Xd, Xdd, d, &o[0], &o[1], &o[2], &o[3]);
        printf("%.17g %.17g %.17g %.17g\\n", o[0], o[1], o[2], o[3]);
    }
    return 0;
}
""")
    states, got = _states_through(main, tmp_path / "ref_model", seed=23)
    st = model.motor_state(p, states[:, 0], states[:, 1], states[:, 2], states[:, 3])
    want = np.c_[st.theta, st.theta_dot, st.tension, st.torque]
    assert np.all(np.abs(got - want) <= 1e-12 * np.abs(want).max(axis=0)), np.abs(got - want).max(axis=0)


def test_the_check_split_in_path_terms_and_rates_is_the_model(tmp_path):
    # what the host's check computes: path_model once per sample (the square root and the one
    # division), check_rates per candidate duration (neither), against tsa_topp.model.motor_state
    from tsa_topp import model
    from tsa_topp.online.emit import emit_c_function
    from tsa_topp.online.export import RATES_INPUTS, check_rates_function, path_model_function

    p, lim = TSAParams(), Limits()
    path = emit_c_function(path_model_function(p), "path_model", "double", ("X",),
                           ("J", "inv_J", "dJ_dX", "dC_dtheta", "load"))
    rates = emit_c_function(check_rates_function(p, lim), "check_rates", "double", RATES_INPUTS,
                            ("torque", "speed", "tension"), reciprocals={"J": "inv_J"})
    assert path.count(" / ") == 1 and path.count("sqrt(") == 1
    assert " / " not in rates and "sqrt" not in rates and "double inv_J" in rates
    main = tmp_path / "main.c"
    main.write_text("#include <math.h>\n#include <stdio.h>\n" + path + rates + """
int main(void)
{
    double X, Xd, Xdd, d, J, iJ, dJ, dC, load, o[3];
    while (scanf("%lf %lf %lf %lf", &X, &Xd, &Xdd, &d) == 4) {
        path_model(X, &J, &iJ, &dJ, &dC, &load);
        check_rates(J, dJ, dC, load, Xd, Xdd, d, iJ, &o[0], &o[1], &o[2]);
        printf("%.17g %.17g %.17g\\n", o[0], o[1], o[2]);
    }
    return 0;
}
""")
    states, got = _states_through(main, tmp_path / "split", seed=7)
    st = model.motor_state(p, states[:, 0], states[:, 1], states[:, 2], states[:, 3])
    want = np.c_[st.torque / lim.max_torque, states[:, 3] * st.theta_dot / lim.max_speed, st.tension / lim.min_tension]
    assert np.all(np.abs(got - want) <= 1e-12 * np.abs(want).max(axis=0)), np.abs(got - want).max(axis=0)


def test_the_emitter_refuses_a_reciprocal_of_no_input():
    from tsa_topp.online.emit import emit_c_function
    from tsa_topp.online.export import path_model_function

    with pytest.raises(InvalidParameterError, match=r"reciprocals of Y, which are not inputs \(X\)"):
        emit_c_function(path_model_function(TSAParams()), "path_model", "double", ("X",),
                        ("J", "inv_J", "dJ_dX", "dC_dtheta", "load"), reciprocals={"Y": "inv_Y"})


def test_export_c_reports_its_progress(tmp_path):
    seen = []
    export_c(tmp_path, atlas=SPEC, real="float", progress=lambda done, total: seen.append((done, total)))
    total = seen[-1][1]
    assert seen[-1] == (total, total) and total == 2 * SPEC.positions * SPEC.strokes + 4  # nodes, then 4 steps
    assert [d for d, _ in seen] == sorted(d for d, _ in seen) and {t for _, t in seen} == {total}
