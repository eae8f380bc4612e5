"""``tsa-topp report``: files, figures, results.json against report.md, user parameters, bad input.

Two quick reports are run in all (the reference one, shared by the module, and one with a user's
parameter file); the failure cases stop before any planning or in it; one reduced experiment with a
test planner checks how a planner's failure is reported.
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
from tsa_topp.analysis.report.experiment import ExperimentConfig, run_experiment
from tsa_topp.analysis.report.sections import SECTION_FIGURES
from tsa_topp.analysis.testbed import calibration
from tsa_topp.analysis.report.sequence import load_sequence_mm, reference_sequence
from tsa_topp.analysis.testbed.simulate import track_sequence
from tests.contract import bounds_without_a_planner
from tests.problems import reference_transition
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
KAPPA = {"κ_t tracked (E18) [-]": "kappa_t_tracked", "κ_P tracked (E19) [-]": "kappa_P_tracked",
         "κ_t tracked, settled pairs [-]": "kappa_t_tracked_settled",
         "κ_t planned [-]": "kappa_t_plan", "κ_P planned [-]": "kappa_P_plan"}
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
                _same(cell, rec[key], scale)
                checked += 1
    assert checked >= len(LONGEST)


def _check_kappa(md: str, kappa: dict) -> None:
    head, body = _table_with(md, "κ_t planned [-]")
    assert [r[0] for r in body] == list(kappa)
    for row in body:
        for h, cell in zip(head, row):
            if h in KAPPA:
                _same(cell, kappa[row[0]][KAPPA[h]], 1.0)


def _check_moves(md: str, header: str, tracking: dict, names: list) -> None:
    head, body = _table_with(md, header)
    for i, row in enumerate(body):
        for n, name in enumerate(names):
            m, cell = tracking[name][i], row[1 + n]
            if m["settled"]:
                _same(cell, m["settling_time_s"], 1e3)
            else:
                assert cell == ("not settled (stuck)" if m["stuck"] else "not settled (moving)"), (name, i)


def _same(cell: str, value, scale: float) -> None:
    if value is None:
        assert cell in ("n/a", "not settled")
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
        assert set(KAPPA.values()) <= set(row), name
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


def test_lqr_rows_match_tsa_topp_track(results, capsys):
    # an independent path to the same experiment: `tsa-topp track --gains lqr` on the first move of
    # the chain (it starts from rest, like the CLI run). Its record is shorter (hold after its own
    # plan), so only quantities decided before the end of the shorter record are compared.
    ref, lqr = results["table_longest"]["phase-plane"], results["lqr_schedule"]["table_longest"]["phase-plane"]
    assert main(["track", "--from", "5", "--to", "30", "--method", "phase-plane", "--gains", "lqr", "--json"]) == 0
    cli = json.loads(capsys.readouterr().out)
    assert cli["gains"] == "lqr" and results["reference"]["longest_index"] == 0
    assert lqr["tf_actual_s"] == pytest.approx(cli["settling_time_s"], abs=1e-9)
    for key in ("overshoot_pct", "slack_time_s", "tension_max_N", "torque_min_Nm", "torque_max_Nm"):
        assert lqr[key] == pytest.approx(cli[key], rel=1e-9, abs=1e-12), key
    # and the second controller is not the first one again
    assert lqr["overshoot_pct"] != pytest.approx(ref["overshoot_pct"], rel=1e-3)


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
    md = (report_dir / "report.md").read_text()
    trs = reference_sequence(quick=True)
    stuck = [(n, i) for n in trk for i, m in enumerate(trk[n]) if not m["settled"]]
    for name, i in stuck:
        m = trk[name][i]
        assert m["end_error_m"] > m["band_m"] and m["settling_time_s"] is None
        if i == results["reference"]["longest_index"]:
            assert f"{name}: not settled" in md
    # the report says a longer record would not settle a stuck move: re-run its chain with 3 s on it
    cases = [(n, i) for n, i in stuck if trk[n][i]["stuck"]][:2]
    if cases:
        plans = {n: [registry.plan(tr, n) for tr in trs] for n in trk}
        holds = closed_loop.record_holds(plans, results["meta"]["hold_s"])
    for name, i in cases:
        same = track_sequence(plans[name][:i + 1], holds=holds[name][:i + 1])[-1].metrics
        assert not same.settled and same.record_s == pytest.approx(trk[name][i]["record_s"])  # the report's run
        longer = track_sequence(plans[name][:i + 1], holds=holds[name][:i] + [3.0])[-1].metrics
        assert not longer.settled and longer.record_s > same.record_s + 1.5, (name, i)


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


def _value_range(cell: str) -> tuple[str, tuple[str, str] | None]:
    m = re.fullmatch(r"(\S+(?: settled)?)(?: \[(\S+)–(\S+)\])?", cell)
    assert m, cell
    return m.group(1), (m.group(2), m.group(3)) if m.group(2) else None


def test_headline_table_is_results_json(report_dir, results):
    md = (report_dir / "report.md").read_text()
    head, body = _table_with(_section(md, HEADLINE), "κ_t [-]")
    adm = results["admissible"].get("distribution") or {}
    keys = {"calculated t_f [ms]": ("table", "tf_calc_s", 1e3, None), "actual t_f [ms]": ("table", "tf_actual_s", 1e3, "settling_time_s"),
            "overshoot [%]": ("table", "overshoot_pct", 1.0, "overshoot_pct"),
            "min tension [N]": ("table", "tension_min_N", 1.0, "tension_min_N"),
            "slack [ms]": ("table", "slack_time_s", 1e3, "slack_time_s"), "RMS power [W]": ("table", "rms_power_W", 1.0, "rms_power_W"),
            "κ_t [-]": ("kappa", "kappa_t_tracked", 1.0, "kappa_t"), "κ_P [-]": ("kappa", "kappa_P_tracked", 1.0, "kappa_P")}
    assert [r[0].split()[0] for r in body] == list(results["table_longest"])
    for row in body:
        name = row[0].split()[0]
        for h, cell in zip(head, row):
            if h not in keys:
                continue
            where, key, scale, dkey = keys[h]
            value, rng = _value_range(cell)
            if where == "kappa" and name == "phase-plane":
                assert value == "ref."
                continue
            src = results["kappa"][name] if where == "kappa" else results["table_longest"][name]
            _same(value, src[key], scale)
            if rng is not None:
                d = adm[name][dkey]
                _same(rng[0], d["min"], scale)
                _same(rng[1], d["max"], scale)
            else:   # no range: none exists, or κ of a report whose sequence is not the calibration's
                assert dkey is None or not adm or (where == "kappa" and not results["admissible"]["same_sequence"]), (name, h)


def test_default_rig_settles_every_move_and_the_claims_are_reported(results):
    # F4 on the default rig: κ_t is defined over the sequence for every smooth planner
    for name, d in results["meta"]["planners"].items():
        if d["smooth"]:
            assert results["kappa"][name]["kappa_t_tracked"] is not None, name
    assert all(m["settled"] for runs in results["tracking"].values() for m in runs)
    me = results["model_error"]
    assert me["plants"] == len(me["draws"]) == len(me["records"]) >= 4
    assert ExperimentConfig().model_error_plants >= 50            # the full report's size
    for spread in me["spreads"].values():
        assert 0.1 <= spread <= 0.3
    for name, entry in me["distribution"].items():
        for q in entry.values():
            assert q["of"] == me["plants"] and 0 <= q["n"] <= q["of"]
    assert "E7 reaction" in results["ablation"] and results["ablation"]["E7 reaction"]["rig"]["reaction"] == "E7"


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
