"""``tsa-topp report``: files, figures, results.json against report.md, user parameters, bad input.

Two quick reports are run in all (the reference one, shared by the module, and one with a user's
parameter file); the failure cases stop before any planning or in it; one reduced experiment with a
test planner checks how a planner's failure is reported. The quick report tracks over 4 draws (the
full one over 16); its tracked cells are 'median [p5–p95]' and are checked against results.json,
and its medians against ``tsa-topp track`` over the same draws.
"""
from __future__ import annotations

import json
import re
import struct
import xml.etree.ElementTree as ET
from dataclasses import asdict
from pathlib import Path

import pytest

from tsa_topp.analysis.report import closed_loop, figures
from tsa_topp.analysis import registry
from tsa_topp.analysis.cli.main import main
from tsa_topp.analysis.report.claims import claim_counts, kappa_t_holds, record_differences
from tsa_topp.analysis.report.experiment import ExperimentConfig, run_experiment
from tsa_topp.analysis.report.sections import SECTION_FIGURES, blocks, render_markdown
from tsa_topp.analysis.testbed import DEFAULT_DRAWS, calibration
from tsa_topp.analysis.report.sequence import load_sequence_mm, reference_sequence
from tsa_topp.analysis.testbed.draws import Draws, track_chains
from tests.support.contract import bounds_without_a_planner
from tests.support.problems import reference_transition
from tsa_topp import InvalidParameterError, Limits, PlannerError, TSAParams, Transition, plan_phase_plane, save_toml

pytestmark = pytest.mark.xdist_group("report")   # one worker builds the module's quick report once

FIGURE_STEMS = ("fig1_tracking", "fig2_distributions", "fig3_sequence", "fig4_torque_power", "fig5_phase_plane",
                "fig6_time_scaling", "fig7_stability", "fig8_pareto", "fig9_plan_time", "fig10_pair")
HEADLINE = "Headline: bang-bang against smooth plans on the default rig"
PROVENANCE = "Parameters and provenance"
PNG_SIZE = (800, 500)  # 8 x 5 in at 100 dpi
# header of report.md -> (key in the json row, factor from SI to the displayed unit); written out
# here, not imported, so the test checks the report against its own statement of units.
LONGEST = {
    "calculated t_f [ms]": ("tf_calc_s", 1e3), "t_f / t_f* [-]": ("tf_over_star", 1.0),
    "actual t_f [ms]": ("tf_actual_s", 1e3), "overshoot [%]": ("overshoot_pct", 1.0),
    "T min [N]": ("tension_min_N", 1.0), "T max [N]": ("tension_max_N", 1.0),
    "τ min [mN·m]": ("torque_min_Nm", 1e3), "τ max [mN·m]": ("torque_max_Nm", 1e3),
    "RMS power [W]": ("rms_power_W", 1.0), "slack time [ms]": ("slack_time_s", 1e3),
}
# header -> (median key, interval key or None)
KAPPA = {"κ_t tracked (E18) [-]": ("kappa_t_tracked", "kappa_t_interval"),
         "κ_P tracked (E19) [-]": ("kappa_P_tracked", "kappa_P_interval"),
         "κ_t planned [-]": ("kappa_t_plan", None), "κ_P planned [-]": ("kappa_P_plan", None)}
QUICK_DRAWS = 4   # the quick report's R (ExperimentConfig.for_mode(True)), written out here
TIMES = {"median [ms]": "median_s", "min [ms]": "min_s", "max [ms]": "max_s", "first call [ms]": "first_call_s"}


def _run(out: Path, *extra: str) -> int:
    return main(["report", "--quick", "--no-progress", "--out", str(out), *extra])


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("quick") / "report"
    assert _run(out) == 0
    return out


@pytest.fixture(scope="module")
def results(report_dir) -> dict:
    return json.loads((report_dir / "results.json").read_text())


def _md_tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """Every Markdown table: (header cells, body rows)."""
    tables, lines = [], text.splitlines()
    for i, line in enumerate(lines):
        if line.startswith("|") and i + 1 < len(lines) and lines[i + 1].startswith("|---"):
            head = [c.strip() for c in line.strip("|").split("|")]
            body = []
            for row in lines[i + 2:]:
                if not row.startswith("|"):
                    break
                body.append([c.strip() for c in row.strip("|").split("|")])
            tables.append((head, body))
    return tables


def _table_with(text: str, header: str):
    matches = [t for t in _md_tables(text) if header in t[0]]
    assert matches, f"no table with column {header!r} in report.md"
    return matches[0]


def _section(text: str, title: str) -> str:
    """The body of the ``## title`` section of report.md."""
    assert f"\n## {title}\n" in text, f"no section {title!r} in report.md"
    return text.split(f"\n## {title}\n", 1)[1].split("\n## ", 1)[0]


def _spread_cell(cell: str) -> tuple[str, tuple[str, str] | None, str, str]:
    """A tracked cell 'median [p5–p95] (k/R not settled…)': (median, (p5, p95) or None, the marks
    before the three, the tail in brackets)."""
    num = r"([≥≤]?)([^\s–\[\]()]+)"
    m = re.fullmatch(num + r"(?: \[" + num + "–" + num + r"\])?(?: \((.*)\))?", cell)
    assert m, cell
    g = m.groups()
    return g[1], ((g[3], g[5]) if g[3] is not None else None), g[0] + (g[2] or "") + (g[4] or ""), g[6] or ""


def _same_spread(cell: str, value, interval, scale: float) -> str:
    """A tracked cell against its median and [p5, p95] in results.json; returns its tail."""
    med, rng, _, tail = _spread_cell(cell)
    _same(med, value, scale)
    if value is not None:
        assert rng is not None, cell
        _same(rng[0], interval[0], scale)
        _same(rng[1], interval[1], scale)
    return tail


def _check_longest(md: str, table: dict) -> None:
    """The longest-move table of ``md`` (one section) against one controller's json rows."""
    head, body = _table_with(md, "calculated t_f [ms]")
    assert [r[0] for r in body] == list(table)
    checked = 0
    for row in body:
        rec = table[row[0]]
        for h, cell in zip(head, row):
            if h in LONGEST:
                key, scale = LONGEST[h]
                if key in (rec.get("spread") or {}):
                    tail = _same_spread(cell, rec[key], rec["spread"][key], scale)
                    if key == "tf_actual_s":   # the draws that did not settle are said, never dropped
                        assert tail == ("" if rec["settled"] else
                                        f"{rec['draws'] - rec['settled_draws']}/{rec['draws']} not settled"), cell
                else:
                    _same(cell, rec[key], scale)
                checked += 1
    assert checked >= len(LONGEST)


def _check_kappa(md: str, kappa: dict) -> None:
    head, body = _table_with(md, "κ_t planned [-]")
    assert [r[0] for r in body] == list(kappa)
    for row in body:
        for h, cell in zip(head, row):
            if h in KAPPA:
                key, interval = KAPPA[h]
                e = kappa[row[0]]
                if interval is None:
                    _same(cell, e[key], 1.0)
                else:
                    _same_spread(cell, e[key], e[interval], 1.0)
        e = kappa[row[0]]
        kinds = e["kappa_t_kinds"]
        assert row[head.index("κ_t draws exact/lower/upper/undefined")] == \
            f"{kinds['exact']}/{kinds['lower']}/{kinds['upper']}/{kinds['undefined']}"
        assert sum(kinds.values()) == e["draws"]


def _check_moves(md: str, header: str, tracking: dict, names: list) -> None:
    head, body = _table_with(md, header)
    for i, row in enumerate(body):
        for n, name in enumerate(names):
            m, cell = tracking[name][i], row[1 + n]
            tail = _same_spread(cell, m["settling_time_s"], m["spread"]["settling_time_s"], 1e3)
            assert tail == ("" if m["settled"] else f"{m['draws'] - m['settled_draws']}/{m['draws']} not settled, "
                                                     f"{m['stuck_draws']} stuck"), (name, i)


def _same(cell: str, value, scale: float) -> None:
    if value is None:
        assert cell in ("n/a", "not settled", "failed")
    else:
        assert float(cell) == pytest.approx(value * scale, rel=6e-4, abs=1e-12), (cell, value)


def _png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def test_every_file_is_written(report_dir):
    for name in ("report.md", "report.html", "results.json"):
        assert (report_dir / name).stat().st_size > 500, name
    for stem in FIGURE_STEMS:
        assert _png_size(report_dir / f"{stem}.png") == PNG_SIZE, stem
        assert (report_dir / f"{stem}.png").stat().st_size > 10_000, stem  # not a blank image
        root = ET.parse(report_dir / f"{stem}.svg").getroot()
        assert root.tag.endswith("svg") and len(list(root.iter())) > 50, stem
    leftovers = [p.name for p in report_dir.parent.iterdir() if p.name.startswith(".report.")]
    assert leftovers == []


def test_html_is_self_contained(report_dir):
    text = (report_dir / "report.html").read_text()
    assert text.count('src="data:image/png;base64,') == len(FIGURE_STEMS)
    assert not re.search(r'src="(?!data:)', text)


def test_results_json_holds_the_table_keys_and_versions(results):
    for name, row in results["table_longest"].items():
        assert {k for k, _ in LONGEST.values()} <= set(row), name
    for name, row in results["kappa"].items():
        assert {k for k, _ in KAPPA.values()} | {i for _, i in KAPPA.values() if i} <= set(row), name
    for name, row in results["plan_times"].items():
        assert set(TIMES.values()) <= set(row) or "error" in row, name
    for pkg in ("tsa-topp", "numpy", "scipy", "casadi", "toppra", "ruckig", "control"):
        assert re.match(r"\d+\.\d+", results["meta"]["versions"][pkg]), pkg
    assert results["meta"]["params_SI"] == asdict(TSAParams())
    assert results["meta"]["limits_SI"] == asdict(Limits())
    assert results["meta"]["sequence_mm"] == [list(p) for p in load_sequence_mm(quick=True)]


def test_report_numbers_are_those_of_results_json(report_dir, results):
    md = (report_dir / "report.md").read_text()
    _check_longest(_section(md, "Results on the longest move, reference gains"), results["table_longest"])
    head, body = _table_with(md, "median [ms]")
    for row in body:
        for h, cell in zip(head, row):
            if h in TIMES and "error" not in results["plan_times"][row[0]]:
                _same(cell, results["plan_times"][row[0]][TIMES[h]], 1e3)
    if results["kappa"]:
        _check_kappa(_section(md, "Summary ratios over the sequence, reference gains"), results["kappa"])
    head, body = _table_with(md, "t_f* [ms]")
    for i, row in enumerate(body):
        _same(row[head.index("t_f* [ms]")], results["reference"]["tf_star_s"][i], 1e3)
        for n, name in enumerate(results["plans"]):
            rec = results["plans"][name][i]
            if "error" not in rec:
                _same(row[2 + n].split()[0], rec["tf_s"], 1e3)
    head, body = _table_with(md, "knee t_f [ms]")
    for row in body:
        knee = results["pareto"]["planners"][row[0]]["knee"]
        _same(row[head.index("knee t_f [ms]")], knee and knee["tf_s"], 1e3)
        _same(row[head.index("knee peak jerk [m/s³]")], knee and knee["jerk_peak_1khz_m_s3"], 1.0)
    st = results["stability"]
    if st.get("X0_m"):
        head, body = _table_with(md, "spectral radius [-]")
        assert len(body) == len(st["X0_m"])
        for i, row in enumerate(body):
            _same(row[0], st["X0_m"][i], 1e3)
            _same(row[head.index("spectral radius [-]")], st["spectral_radius"][i], 1.0)
            _same(row[head.index("least-damped ζ [-]")], st["damping_ratio_least"][i], 1.0)
            _same(row[head.index("least-damped ω_n [rad/s]")], st["wn_least_rad_s"][i], 1.0)
            assert row[head.index("stable")] == ("yes" if st["stable"][i] else "no")
        head, body = _table_with(md, "max spectral radius [-]")
        assert len(body) == len(st["damping_sensitivity"])
        for row, rec in zip(body, st["damping_sensitivity"]):
            _same(row[0], rec["damping_ratio"], 1.0)
            _same(row[head.index("max spectral radius [-]")], rec["max_spectral_radius"], 1.0)
    _check_moves(md, "phase-plane actual t_f [ms]", results["tracking"], list(results["plans"]))


def test_lqr_tables_are_those_of_results_json(report_dir, results):
    lqr = results["lqr_schedule"]
    assert {"controller", "tracking_setup", "tracking", "kappa", "table_longest"} <= set(lqr)
    assert lqr["tracking_setup"]["gains"].startswith("dlqr")  # the schedule, not the reference gains
    assert results["meta"]["tracking_setup"]["gains"].startswith("reference")
    for name, row in lqr["table_longest"].items():
        assert {k for k, _ in LONGEST.values()} <= set(row) and row["source"] == "tracked", name
    md = (report_dir / "report.md").read_text()
    _check_longest(_section(md, "Results on the longest move, LQR gain schedule"), lqr["table_longest"])
    _check_kappa(_section(md, "Summary ratios over the sequence, LQR gain schedule"), lqr["kappa"])
    _check_moves(md, "phase-plane actual t_f, LQR [ms]", lqr["tracking"], list(results["plans"]))


@pytest.mark.parametrize("gains, method", [("lqr", "phase-plane"), ("reference", "ocp-jerk")])
def test_tracked_rows_match_tsa_topp_track(results, capsys, gains, method):
    # an independent path to the same numbers: `tsa-topp track` on the first move of the chain (it
    # starts from rest, like the CLI run) over the report's draws — the same seed gives every draw the
    # same noise streams, start offset and jitter — and with the report's record for this planner's
    # move (the slowest plan of the move plus the hold, so the hold after its own plan is the
    # difference), so each draw's noise arrays have the same length and the runs are the same runs.
    # The report runs these lanes in one batch with the other planners', the CLI alone: the compiled
    # loop computes every lane on its own (no fastmath), so they agree to the last bit (rel 1e-12).
    draws = results["meta"]["draws"]
    assert draws["count"] == QUICK_DRAWS and draws["seed"] == 0 and results["reference"]["longest_index"] == 0
    slowest = max(results["plans"][n][0]["tf_s"] for n in results["plans"])
    hold = slowest + results["meta"]["hold_s"] - results["plans"][method][0]["tf_s"]
    assert main(["track", "--from", "5", "--to", "30", "--method", method, "--gains", gains, "--json",
                 "--realizations", str(QUICK_DRAWS), "--seed", "0", "--hold", repr(hold)]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["gains"] == gains and cli["realizations"] == QUICK_DRAWS
    rec = (results["lqr_schedule"] if gains == "lqr" else results)["tracking"][method][0]
    assert rec["draws"] == QUICK_DRAWS and rec["record_s"] == pytest.approx(cli["record_s"], abs=1e-12)
    keys = [k for k in cli["spread"] if k != "record_s"]
    assert {"settling_time_s", "overshoot_pct", "tension_min_N", "slack_time_s", "rms_power_W", "energy_J"} <= set(keys)
    for key in keys:
        assert rec[key] == pytest.approx(cli[key], rel=1e-12, abs=1e-15), key
        assert rec["spread"][key] == pytest.approx(cli["spread"][key], rel=1e-12, abs=1e-15), key
    assert rec["settled_draws"] == cli["settled_draws"]
    # the table row is that record
    row = (results["lqr_schedule"] if gains == "lqr" else results)["table_longest"][method]
    assert row["tf_actual_s"] == rec["settling_time_s"] and row["spread"]["tf_actual_s"] == rec["spread"]["settling_time_s"]
    if gains == "lqr":   # and the second controller is not the first one again
        assert rec["overshoot_pct"] != pytest.approx(results["tracking"][method][0]["overshoot_pct"], rel=1e-3)


def test_reported_bang_bang_time_is_the_core_planners(results):
    # the number the report prints first is the core planner's (the same computation, called
    # directly: consistency of the report with the library, not an independent check) ...
    expected = plan_phase_plane(reference_transition()).duration
    assert results["table_longest"]["phase-plane"]["tf_calc_s"] == pytest.approx(expected, rel=1e-9)
    # ... and lies between bounds computed without any planner (the motor's speed limit below, the
    # shortest quintic verify accepts above)
    lower, upper = bounds_without_a_planner(reference_transition())
    assert lower < expected < upper, (lower, expected, upper)


def test_user_parameter_file_changes_the_results(tmp_path, results):
    params, limits = TSAParams(mass=1.5), Limits(max_torque=30e-3, max_speed=900.0, min_tension=4.0)
    path = tmp_path / "mine.toml"
    save_toml(path, params, limits)
    out = tmp_path / "mine"
    assert _run(out, "--params", str(path)) == 0
    mine = json.loads((out / "results.json").read_text())
    assert mine["meta"]["params_SI"]["mass"] == 1.5
    assert mine["meta"]["limits_SI"] == asdict(limits)
    expected = plan_phase_plane(Transition(5e-3, 30e-3, params, limits)).duration
    got = mine["table_longest"]["phase-plane"]["tf_calc_s"]
    assert got == pytest.approx(expected, rel=1e-9)
    assert abs(got - results["table_longest"]["phase-plane"]["tf_calc_s"]) > 1e-3  # > 1 ms apart
    assert "mine.toml" in (out / "report.md").read_text()


def _bad_files(tmp_path: Path) -> dict[str, Path]:
    good = tmp_path / "good.toml"
    save_toml(good, TSAParams(), Limits())
    text = good.read_text()
    files = {
        "missing key": re.sub(r"mass_kg = .*\n", "", text),
        "wrong type": re.sub(r"mass_kg = .*\n", 'mass_kg = "2 kg"\n', text),
        "out of range": re.sub(r"max_torque_Nm = .*\n", "max_torque_Nm = -0.035\n", text),
        # loads, but cannot hold the payload at 30 mm: fails inside the run, after the temp dir exists
        "infeasible": re.sub(r"max_torque_Nm = .*\n", "max_torque_Nm = 0.012\n", text),
    }
    out = {}
    for name, body in files.items():
        out[name] = tmp_path / f"{name.replace(' ', '_')}.toml"
        out[name].write_text(body)
    return out


@pytest.mark.parametrize("case, code", [("missing key", 2), ("wrong type", 2), ("out of range", 2),
                                        ("infeasible", 3)])
def test_bad_params_exit_2_and_leave_no_report(tmp_path, capsys, case, code):
    # bad input exits 2; a device whose limits cannot hold the payload is infeasible: 3 (exit_codes)
    path = _bad_files(tmp_path)[case]
    out = tmp_path / "rep"
    assert _run(out, "--params", str(path)) == code
    err = capsys.readouterr().err.strip()
    assert err.startswith("tsa-topp: error:") and "\n" not in err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".rep")] == []


def test_failed_run_keeps_the_previous_report_untouched(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "marker").write_text("old")
    assert _run(out, "--params", str(_bad_files(tmp_path)["infeasible"])) == 3
    assert [p.name for p in out.iterdir()] == ["marker"]


def test_reference_sequence_file():
    seq = load_sequence_mm()
    strokes = [abs(b - a) for a, b in seq]
    assert seq[strokes.index(max(strokes))] == (5.0, 30.0) and strokes.count(max(strokes)) == 1
    assert all(5.0 <= x <= 30.0 for pair in seq for x in pair)
    assert any(b > a for a, b in seq) and any(b < a for a, b in seq)
    assert len({x for pair in seq for x in pair}) >= 4
    assert (5.0, 30.0) in load_sequence_mm(quick=True)
    trs = reference_sequence(quick=True)
    assert trs[0].start == pytest.approx(5e-3) and trs[0].goal == pytest.approx(30e-3)


def test_sequence_file_errors(tmp_path):
    broken = tmp_path / "seq.toml"
    broken.write_text("[[transition]]\nfrom_mm = 5.0\nto_mm = 30.0\n[[transition]]\nfrom_mm = 20.0\nto_mm = 5.0\n")
    with pytest.raises(InvalidParameterError, match="starts at 20 mm but move 1 ended at 30 mm"):
        load_sequence_mm(broken)
    broken.write_text("[[transition]]\nfrom_mm = 5.0\nto_mm = 'far'\n")
    with pytest.raises(InvalidParameterError, match="to_mm"):
        load_sequence_mm(broken)


def _flaky(fail_with: type[Exception]):
    """A smooth planner that is the phase-plane one except on the 30 -> 12 mm move."""
    def plan(tr, **options):
        if tr.goal < tr.start:
            raise fail_with("flaky: refuses downward moves")
        return plan_phase_plane(tr)
    return registry.PlannerSpec("flaky", plan, (), "test planner", smooth=True)


def test_planner_error_is_a_result_other_exceptions_propagate(monkeypatch):
    monkeypatch.setitem(registry.PLANNERS, "flaky", _flaky(PlannerError))
    exp = run_experiment(quick=True, progress=False, planners=["phase-plane", "flaky"],
                         parts=("tracking", "tracking_lqr"))
    down = [i for i, tr in enumerate(exp.transitions) if tr.goal < tr.start]
    assert down and exp.results["plans"]["flaky"][down[0]]["error"].startswith("PlannerError: flaky")
    lqr = exp.results["lqr_schedule"]
    for tracks, metrics, kappa in ((exp.tracks, exp.results["tracking"], exp.results["kappa"]),
                                   (exp.lqr_tracks, lqr["tracking"], lqr["kappa"])):
        assert tracks["flaky"][down[0]] is None and metrics["flaky"][down[0]] is None
        assert tracks["phase-plane"][down[0]] is not None
        assert kappa["flaky"]["tracked_transitions"] == len(exp.transitions) - len(down)
    assert lqr["table_longest"]["flaky"]["source"] == "tracked"
    assert any("flaky" in p for p in exp.results["problems"])
    fig = figures.fig_tracking(exp)  # draws the moves before the failure and says where it stopped
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert f"flaky failed on move {down[0] + 1}: sequence drawn up to it" in texts
    monkeypatch.setitem(registry.PLANNERS, "flaky", _flaky(ZeroDivisionError))
    with pytest.raises(ZeroDivisionError, match="flaky"):
        run_experiment(quick=True, progress=False, planners=["phase-plane", "flaky"], parts=())


def test_records_compare_like_with_like_and_not_settled_is_honest(report_dir, results):
    trk = results["tracking"]
    for i in range(len(results["meta"]["sequence_mm"])):
        lengths = [trk[n][i]["record_s"] for n in trk]
        assert max(lengths) - min(lengths) <= 1.5e-3, (i, lengths)  # within one control period
        slowest = max(results["plans"][n][i]["tf_s"] for n in trk)
        assert min(lengths) >= slowest + results["meta"]["hold_s"] - 1e-3
        for n in trk:   # every draw ran; unsettled ones are counted, censored at the record
            m = trk[n][i]
            assert m["draws"] == m["of"] == QUICK_DRAWS and 0 <= m["settled_draws"] <= m["draws"]
            assert m["settling_time_s"] <= m["record_s"] + 1e-12
            assert m["settled"] == (m["settled_draws"] == m["draws"])
    md = (report_dir / "report.md").read_text()
    trs = reference_sequence(quick=True)
    unsettled = [(n, i) for n in trk for i, m in enumerate(trk[n]) if not m["settled"]]
    for name, i in unsettled:
        m = trk[name][i]
        assert m["settling_bounds"][2]          # the p95 reads a draw at its record: a bound
        if i == results["reference"]["longest_index"]:
            assert f"{name}: not settled on {m['draws'] - m['settled_draws']} of {m['draws']} draws" in md
    # the report says a longer record would not settle a stuck draw: re-run its chain with 3 s on it
    cases = [(n, i) for n, i in unsettled if trk[n][i]["stuck_draws"]][:2]
    if cases:
        plans = {n: [registry.plan(tr, n) for tr in trs] for n in trk}
        holds = closed_loop.record_holds(plans, results["meta"]["hold_s"])
    for name, i in cases:
        same = track_chains({name: plans[name][:i + 1]}, {name: holds[name][:i + 1]}, Draws(QUICK_DRAWS))[name]
        assert sum(not ch[i].metrics.settled for ch in same) == QUICK_DRAWS - trk[name][i]["settled_draws"]
        longer = track_chains({name: plans[name][:i + 1]}, {name: holds[name][:i] + [3.0]}, Draws(QUICK_DRAWS))[name]
        assert any(not ch[i].metrics.settled and ch[i].metrics.record_s > same[0][i].metrics.record_s + 1.5
                   for ch in longer), (name, i)


def _numbers(obj) -> list[float]:
    if isinstance(obj, dict):
        return [v for x in obj.values() for v in _numbers(x)]
    if isinstance(obj, list):
        return [v for x in obj for v in _numbers(x)]
    if isinstance(obj, (int, float)) and not isinstance(obj, bool):
        return [float(obj)]
    return []


def test_summary_numbers_come_from_results_json(report_dir, results):
    md = (report_dir / "report.md").read_text()
    summary = _section(md, HEADLINE)
    items = [line for line in summary.splitlines() if line.startswith("- ")]
    assert items  # the reference run has smooth planners
    known = _numbers(results)
    for line in items:
        for tok in re.findall(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?", line):
            v = float(tok)
            assert any(abs(v - k * sc) <= 6e-4 * abs(v) + 1e-12 for k in known for sc in (1.0, 1e3)), (tok, line)


def test_unwritable_out_is_one_line_exit_2(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    assert _run(blocker / "rep") == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tsa-topp: error: cannot write the report") and "\n" not in err
    assert _run(blocker) == 2  # --out names an existing file
    assert blocker.read_text() == "not a directory"


# --------------------------------------------------------------------------- issue 13: order, headline, claims
def _h2_md(md: str) -> list[str]:
    return [line[3:] for line in md.splitlines() if line.startswith("## ")]


def test_reading_order_in_markdown_and_html(report_dir, results):
    md = (report_dir / "report.md").read_text()
    heads = _h2_md(md)
    assert heads[0] == HEADLINE and heads[-1] == PROVENANCE
    first = md.split("\n## ", 2)[1]                        # the headline section
    assert first.index("| planner | calculated t_f [ms]") < first.index("(fig1_tracking.png)")
    assert md.index("| planner | calculated t_f [ms]") == md.index("|")   # the headline table is the first table
    assert md.index("![") == md.index("![", md.index(f"## {HEADLINE}"))   # and the first figure is its
    # each figure sits in its own section
    for stem, title in SECTION_FIGURES.items():
        assert f"({stem}.png)" in _section(md, title), stem
    # parameters and versions only at the end
    prov = _section(md, PROVENANCE)
    assert "| parameter | value | unit |" in prov and "Versions:" in prov
    assert md.index("| parameter | value | unit |") > md.index("## Problems met while running")
    # the same order in the HTML page: headings, the headline table and figure first, parameters last
    html = (report_dir / "report.html").read_text()
    assert [h.replace("&#x27;", "'") for h in re.findall(r"<h2>(.*?)</h2>", html)] == heads
    head_at = html.index(f"<h2>{HEADLINE}</h2>")
    next_at = html.index("<h2>", head_at + 1)
    assert head_at < html.index("<table>") < html.index('<img alt="Bang-bang against smooth plans') < next_at
    assert html.index("<img") == html.index('<img alt="Bang-bang against smooth plans')
    for stem, title in SECTION_FIGURES.items():           # each figure inside its own section
        at = html.index(f"<h2>{title}</h2>")
        end = html.find("<h2>", at + 1)
        assert f"({stem}.png, {stem}.svg)" in html[at:end if end > 0 else None], stem
    assert html.index(">parameter</th>") > html.index(f"<h2>{PROVENANCE}</h2>")


HEADLINE_KEYS = {"calculated t_f [ms]": ("table", "tf_calc_s", 1e3, None),
                 "actual t_f [ms]": ("table", "tf_actual_s", 1e3, "settling_time_s"),
                 "overshoot [%]": ("table", "overshoot_pct", 1.0, "overshoot_pct"),
                 "min tension [N]": ("table", "tension_min_N", 1.0, "tension_min_N"),
                 "slack [ms]": ("table", "slack_time_s", 1e3, "slack_time_s"),
                 "RMS power [W]": ("table", "rms_power_W", 1.0, "rms_power_W"),
                 "κ_t [-]": ("kappa", "kappa_t_tracked", 1.0, "kappa_t"),
                 "κ_P [-]": ("kappa", "kappa_P_tracked", 1.0, "kappa_P")}


def test_headline_table_is_results_json(report_dir, results):
    md = (report_dir / "report.md").read_text()
    sec = _section(md, HEADLINE)
    assert f"median [p5–p95] over {QUICK_DRAWS} draws (seed 0)" in sec   # R beside the spreads
    tables = [t for t in _md_tables(sec) if "κ_t [-]" in t[0]]
    (head, body), ranges = tables[0], tables[1:]
    assert [r[0].split()[0] for r in body] == list(results["table_longest"])
    for row in body:
        name = row[0].split()[0]
        for h, cell in zip(head, row):
            if h not in HEADLINE_KEYS:
                continue
            where, key, scale, _ = HEADLINE_KEYS[h]
            if where == "kappa" and name == "phase-plane":
                assert cell == "ref."
                continue
            if where == "kappa":
                k = results["kappa"][name]
                interval = k["kappa_t_interval"] if key == "kappa_t_tracked" else k["kappa_P_interval"]
                _same_spread(cell, k[key], interval, scale)
            elif key == "tf_calc_s":
                _same(cell, results["table_longest"][name][key], scale)
            else:
                r = results["table_longest"][name]
                _same_spread(cell, r[key], r["spread"][key], scale)
    adm = results["admissible"].get("distribution") or {}
    if not results["admissible"].get("available"):
        assert not ranges
        return
    head, body = ranges[0]    # min–max over the admissible rigs, each rig's median
    for row in body:
        for h, cell in zip(head, row):
            if h not in HEADLINE_KEYS or cell == "ref.":
                continue
            _, _, scale, dkey = HEADLINE_KEYS[h]
            d = adm.get(row[0], {}).get(dkey)
            if d is None:
                assert cell == "n/a", (row[0], h)
                continue
            lo, hi = cell.split(" (")[0].split("–")
            _same(lo, d["min"], scale)
            _same(hi, d["max"], scale)


def test_default_rig_settles_every_move_and_the_claims_are_reported(results):
    # F4 on the default rig: κ_t is exact on every draw over the sequence for every smooth planner
    for name, d in results["meta"]["planners"].items():
        if d["smooth"]:
            k = results["kappa"][name]
            assert k["kappa_t_tracked"] is not None and k["kappa_t_kind"] == "exact", name
            assert k["kappa_t_kinds"]["exact"] == QUICK_DRAWS, name
    assert all(m["settled"] for runs in results["tracking"].values() for m in runs)
    assert results["facts"]["admissible"] and all(v["pass"] for v in results["facts"]["verdicts"].values())
    assert results["meta"]["draws"]["count"] == QUICK_DRAWS and ExperimentConfig().draws == DEFAULT_DRAWS >= 16
    me = results["model_error"]
    assert me["plants"] == len(me["draws"]) == len(me["records"]) >= 4 and me["realizations"] == QUICK_DRAWS
    assert ExperimentConfig().model_error_plants >= 50            # the full report's size
    for spread in me["spreads"].values():
        assert 0.1 <= spread <= 0.3
    for name, entry in me["distribution"].items():
        for q in entry.values():
            assert q["of"] == me["plants"] and 0 <= q["n"] + q["bounds"] <= q["of"]
    assert "E7 reaction" in results["ablation"] and results["ablation"]["E7 reaction"]["rig"]["reaction"] == "E7"
    # the claims on the default rig: on the medians, and on how many draws
    for name, counts in results["claims_default"].items():
        per = results["claims_default_draws"][name]
        for claim, (k, n) in counts.items():
            assert per[claim][1] == QUICK_DRAWS and 0 <= per[claim][0] <= QUICK_DRAWS
            if n and per[claim][0] in (0, QUICK_DRAWS):   # every draw agrees: so does the median
                assert k == (per[claim][0] == QUICK_DRAWS), (name, claim)


def test_report_prints_R_and_the_intervals(report_dir, results):
    md = (report_dir / "report.md").read_text()
    over = f"median [p5–p95] over {QUICK_DRAWS} draws (seed 0)"
    for title in (HEADLINE, "Results on the longest move, reference gains", "Every move of the sequence",
                  "Summary ratios over the sequence, reference gains", "Ablation: one part of the default rig changed at a time"):
        assert over in _section(md, title), title
    assert f"{QUICK_DRAWS} draws of every tracked run" in _section(md, PROVENANCE)
    # the tracked figures say which draw they show
    for stem in ("fig1_tracking", "fig3_sequence", "fig4_torque_power"):
        assert f"draw 0 of the {QUICK_DRAWS} draws" in results["meta"]["figures"][stem]["caption"], stem
    # the ablation's table prints each variant's median and interval of results.json
    sec = _section(md, "Ablation: one part of the default rig changed at a time")
    head, body = _table_with(sec, "variant")
    for row in body:
        a = results["ablation"][row[0]]
        lo, sp = a["longest"][row[1]], a["longest_spread"][row[1]]
        _same_spread(row[head.index("min tension [N]")], lo["tension_min_N"], sp["tension_min_N"], 1.0)
        _same_spread(row[head.index("slack [ms]")], lo["slack_time_s"], sp["slack_time_s"], 1e3)
    # the slack finding: its table and its sentences from the same numbers
    focus = results["ablation_focus"]
    assert focus == "ocp-jerk" and f"What drives the string slack: {focus}" in md
    head, body = _table_with(sec, "draws with slack")
    for row in body:
        lp = results["ablation"][row[0]]["loop"][focus]
        assert row[1] == f"{lp['slack_draws']}/{lp['draws']}"
        _same_spread(row[head.index("peak feedback v − τ* [mN·m]")], lp["feedback_max_Nm"], lp["spread"]["feedback_max_Nm"], 1e3)
    half = results["ablation"]["feedback ×0.5"]["loop"][focus]
    assert half["slack_draws"] == QUICK_DRAWS       # the quick report's own finding, re-said from the json below
    assert (f"half the feedback (feedback ×0.5): slack on {half['slack_draws']} of {half['draws']} draws"
            in sec.replace("\n", " "))


def _made_up(results: dict) -> dict:
    return json.loads(json.dumps(results))   # a copy to change


def test_a_failing_fact_of_results_json_is_under_problems(results):
    res = _made_up(results)
    res["facts"]["verdicts"]["F2"] = {"pass": False, "margin": -0.25, "text": "made-up ripple 2.5 mN·m"}
    res["facts"]["verdicts"]["F3"] = {"pass": None, "margin": None, "text": ""}
    res["facts"]["admissible"], res["facts"]["fails"] = False, "F2"
    md = render_markdown(blocks(res, {}))
    problems = _section(md, "Problems met while running")
    lines = [line for line in problems.splitlines() if "F2" in line]
    assert len(lines) == 1 and "made-up ripple 2.5 mN·m" in lines[0] and "F3" in lines[0]
    facts = _section(md, "The rig: calibrated against the four rig facts")
    head, body = _table_with(facts, "verdict")
    assert [r[:2] for r in body if r[0] in ("F2", "F3")] == [["F2", "FAILS"], ["F3", "not judged"]]
    assert "not admissible: F2 fails" in facts
    # a run that listed it already lists it once
    res["problems"].append(lines[0][2:])
    assert render_markdown(blocks(res, {})).count("made-up ripple") == 2   # the facts table and Problems


def test_censored_numbers_are_printed_as_bounds(results):
    res = _made_up(results)
    k = res["kappa"]["ocp-jerk"]
    k.update(kappa_t_tracked=2.1, kappa_t_interval=[2.0, 2.3], kappa_t_kind="lower",
             kappa_t_kinds={"exact": 1, "lower": 3, "upper": 0, "undefined": 0})
    row = res["table_longest"]["ocp-jerk"]
    row.update(tf_actual_s=1.15, settled=False, settled_draws=1, settling_bounds=[False, True, True],
               stuck=True, stuck_draws=3, end_error_m=0.6e-3, band_m=0.5e-3)
    row["spread"]["tf_actual_s"] = [0.2, 1.15]
    m = dict(res["tracking"]["ocp-jerk"][0])
    m.update(settled=False, settled_draws=1, stuck_draws=3, settling_bounds=[False, True, True], settling_time_s=1.15,
             spread={**m["spread"], "settling_time_s": [0.2, 1.15]})
    res["tracking"]["ocp-jerk"][0] = m
    res["kappa"]["online"].update(kappa_t_kind="mixed", kappa_t_kinds={"exact": 2, "lower": 1, "upper": 1, "undefined": 0})
    md = render_markdown(blocks(res, {}))
    head, body = _table_with(_section(md, HEADLINE), "κ_t [-]")
    cells = {r[0]: dict(zip(head, r)) for r in body}
    assert cells["ocp-jerk"]["κ_t [-]"] == "≥2.1 [≥2–≥2.3]"
    assert cells["ocp-jerk"]["actual t_f [ms]"] == "≥1150 [200–≥1150] (3/4 not settled)"
    assert cells["online"]["κ_t [-]"] == "n/a"
    assert "ocp-jerk: not settled on 3 of 4 draws, every one at rest outside the band" in md
    kappa = _section(md, "Summary ratios over the sequence, reference gains")
    head, body = _table_with(kappa, "κ_t planned [-]")
    jerk = next(r for r in body if r[0] == "ocp-jerk")
    assert jerk[head.index("κ_t draws exact/lower/upper/undefined")] == "1/3/0/0"
    moves = _section(md, "Every move of the sequence")
    assert "≥1150 [200–≥1150] (3/4 not settled, 3 stuck)" in moves


def test_bounds_and_claims_on_bounds():
    # which quantiles of R = 16 values read a censored one (numpy's linear interpolation reads the
    # sorted values at floor and ceil of q (R - 1)): written out by hand
    assert closed_loop.quantile_bounds(16, 0) == [False, False, False]
    assert closed_loop.quantile_bounds(16, 1) == [False, False, True]     # p95 at 14.25: reads value 15
    assert closed_loop.quantile_bounds(16, 7) == [False, False, True]     # median at 7.5: values 7 and 8
    assert closed_loop.quantile_bounds(16, 8) == [False, True, True]
    assert closed_loop.quantile_bounds(16, 16) == [True, True, True]
    assert closed_loop.kappa_t_kind({"exact": 3, "lower": 1, "upper": 0, "undefined": 0}) == "lower"
    assert closed_loop.kappa_t_kind({"exact": 3, "lower": 0, "upper": 1, "undefined": 0}) == "upper"
    assert closed_loop.kappa_t_kind({"exact": 3, "lower": 0, "upper": 0, "undefined": 1}) == "mixed"
    lower, upper = {"exact": 1, "lower": 1, "upper": 0, "undefined": 0}, {"exact": 1, "lower": 0, "upper": 1, "undefined": 0}
    assert [kappa_t_holds(1.2, lower), kappa_t_holds(0.9, lower), kappa_t_holds(0.9, upper),
            kappa_t_holds(1.2, upper), kappa_t_holds(1.2, None), kappa_t_holds(None, lower)] == \
        [True, None, False, None, True, None]
    recs = [{"kappa": {"s": {"kappa_t": 1.2, "kappa_t_kinds": lower}}},
            {"kappa": {"s": {"kappa_t": 1.2, "kappa_t_kinds": upper}}},     # not decided: left out
            {"kappa": {"s": {"kappa_t": 0.8, "kappa_t_kinds": upper}}}]
    assert claim_counts(recs, "s", "b")["settles sooner"] == [1, 2]


def test_a_stored_default_that_is_not_this_run_is_said():
    stored = {"draws": 16, "kappa": {"s": {"kappa_t": 3.708, "kappa_P": 1.7}},
              "longest": {"s": {"settling_time_s": 0.118, "tension_min_N": 2.0}}}
    mine = json.loads(json.dumps(stored))
    assert record_differences(stored, mine) == []
    mine["kappa"]["s"]["kappa_t"] = 3.768
    mine["longest"]["s"]["tension_min_N"] = 2.0 * (1 + 1e-12)       # the last bits: the same value
    mine["longest"]["s"]["settling_time_s"] = 0.117
    assert record_differences(stored, mine) == ["κ_t of s 3.708 stored, 3.768 here",
                                                "actual t_f [s] on the longest move of s 0.118 stored, 0.117 here"]
    mine["draws"] = 4
    assert record_differences(stored, mine)[0] == "draws 16 stored, 4 here"


@pytest.mark.skipif(calibration.load() is None, reason="no stored calibration (run tsa-topp calibrate)")
def test_admissible_set_in_results(results):
    adm = results["admissible"]
    assert adm["available"] and adm["count"] == len(adm["configurations"]) == len(adm["records"]) > 0
    assert adm["default"] in adm["configurations"]
    for name, entry in adm["distribution"].items():
        for q in entry.values():
            assert q["n"] <= q["of"] == adm["count"]
    assert set(adm["claims"]) == {n for n, d in results["meta"]["planners"].items() if d["smooth"]}


# header of the pair table -> (key in results.json "pair" move rows, SI -> displayed unit), written out here
PAIR = {"calculated t_f [ms]": ("planned_tf_s", 1e3), "actual t_f [ms]": ("settling_time_s", 1e3),
        "overshoot [%]": ("overshoot_pct", 1.0), "max tracking error of q [°]": ("max_tracking_error_rad", 57.29577951308232),
        "T₁ min [N]": ("tension_min_1_N", 1.0), "T₂ min [N]": ("tension_min_2_N", 1.0),
        "slack 1 [ms]": ("slack_time_1_s", 1e3), "slack 2 [ms]": ("slack_time_2_s", 1e3),
        "motor energy, both [J]": ("energy_J", 1.0)}


def test_pair_section_is_results_json(report_dir, results):
    """The pair section (after the single device's) prints results.json's "pair" numbers, and its κ
    are recomputed here from the per-move rows (E18 mean of ratios, E19 ratio of the sums)."""
    md = (report_dir / "report.md").read_text()
    pair = results["pair"]
    assert set(pair["planners"]) == {"phase-plane", "toppra-min-tension", "ocp-jerk"}
    heads = _h2_md(md)
    at = heads.index("The antagonistic pair tracked on the testbed")
    assert at > heads.index("Results on the longest move, reference gains") and heads[at + 1] == "Problems met while running"
    sec = _section(md, "The antagonistic pair tracked on the testbed")
    head, body = _table_with(sec, "T₂ min [N]")
    n = 0
    for row in body:
        moves = pair["planners"][row[0]]["moves"]
        i = [f"{a:g}° → {b:g}°" for a, b in pair["moves_deg"]].index(row[1])
        for h, cell in zip(head, row):
            if h in PAIR:
                key, scale = PAIR[h]
                _same(cell, moves[i][key], scale)
                n += 1
    assert n == len(PAIR) * len(pair["planners"]) * len(pair["moves_deg"])
    head, body = _table_with(sec, "κ_P tracked (E19) [-]")
    smooth = pair["planners"][pair["smooth"]]["moves"]
    for row in body:
        bang = pair["planners"][row[0]]["moves"]
        kp = sum(m["energy_J"] for m in bang) / sum(m["energy_J"] for m in smooth)
        kt = sum(b["settling_time_s"] / s["settling_time_s"] for b, s in zip(bang, smooth)) / len(bang)
        assert pair["kappa"][row[0]]["kappa_P_tracked"] == pytest.approx(kp, rel=1e-12)
        assert pair["kappa"][row[0]]["kappa_t_tracked"] == pytest.approx(kt, rel=1e-12)
        _same(row[head.index("κ_P tracked (E19) [-]")], kp, 1.0)
        _same(row[head.index("κ_t tracked (E18) [-]")], kt, 1.0)
    assert "(fig10_pair.png)" in sec
