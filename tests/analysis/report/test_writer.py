"""``tsa-topp report`` and :mod:`tsa_topp.analysis.report.writer`: the files, their order, user
parameters and bad input (the quick report of conftest.py, and a second one with a user's file)."""
from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from dataclasses import asdict
from pathlib import Path

import json

import pytest

from tsa_topp import Limits, TSAParams, Transition, plan_phase_plane, save_toml
from tsa_topp.analysis.report.figures import FIGURES

from .reading import FIGURE_STEMS, HEADLINE, PNG_SIZE, PROVENANCE, h2_md, png_size, run, section

pytestmark = pytest.mark.xdist_group("report")   # one worker builds the session's quick report once


def test_every_file_is_written(report_dir):
    for name in ("report.md", "report.html", "results.json"):
        assert (report_dir / name).stat().st_size > 500, name
    for stem in FIGURE_STEMS:
        assert png_size(report_dir / f"{stem}.png") == PNG_SIZE, stem
        assert (report_dir / f"{stem}.png").stat().st_size > 10_000, stem  # not a blank image
        root = ET.parse(report_dir / f"{stem}.svg").getroot()
        assert root.tag.endswith("svg") and len(list(root.iter())) > 50, stem
    leftovers = [p.name for p in report_dir.parent.iterdir() if p.name.startswith(".report.")]
    assert leftovers == []


def test_html_is_self_contained(report_dir):
    text = (report_dir / "report.html").read_text()
    assert text.count('src="data:image/png;base64,') == len(FIGURE_STEMS)
    assert not re.search(r'src="(?!data:)', text)


def test_user_parameter_file_changes_the_results(tmp_path, results):
    params, limits = TSAParams(mass=1.5), Limits(max_torque=30e-3, max_speed=900.0, min_tension=4.0)
    path = tmp_path / "mine.toml"
    save_toml(path, params, limits)
    out = tmp_path / "mine"
    assert run(out, "--params", str(path)) == 0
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
    assert run(out, "--params", str(path)) == code
    err = capsys.readouterr().err.strip()
    assert err.startswith("tsa-topp: error:") and "\n" not in err
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".rep")] == []


def test_failed_run_keeps_the_previous_report_untouched(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "marker").write_text("old")
    assert run(out, "--params", str(_bad_files(tmp_path)["infeasible"])) == 3
    assert [p.name for p in out.iterdir()] == ["marker"]


def test_unwritable_out_is_one_line_exit_2(tmp_path, capsys):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a directory")
    assert run(blocker / "rep") == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("tsa-topp: error: cannot write the report") and "\n" not in err
    assert run(blocker) == 2  # --out names an existing file
    assert blocker.read_text() == "not a directory"


def test_reading_order_in_markdown_and_html(report_dir, results):
    md = (report_dir / "report.md").read_text()
    heads = h2_md(md)
    assert heads[0] == HEADLINE and heads[-1] == PROVENANCE
    first = md.split("\n## ", 2)[1]                        # the headline section
    assert first.index("| planner | calculated t_f [ms]") < first.index("(fig1_tracking.png)")
    assert md.index("| planner | calculated t_f [ms]") == md.index("|")   # the headline table is the first table
    assert md.index("![") == md.index("![", md.index(f"## {HEADLINE}"))   # and the first figure is its
    # each figure sits in its own section
    for stem, title in ((f.stem, f.section.title) for f in FIGURES):
        assert f"({stem}.png)" in section(md, title), stem
    # parameters and versions only at the end
    prov = section(md, PROVENANCE)
    assert "| parameter | value | unit |" in prov and "Versions:" in prov
    assert md.index("| parameter | value | unit |") > md.index("## Problems met while running")
    # the same order in the HTML page: headings, the headline table and figure first, parameters last
    html = (report_dir / "report.html").read_text()
    assert [h.replace("&#x27;", "'") for h in re.findall(r"<h2>(.*?)</h2>", html)] == heads
    head_at = html.index(f"<h2>{HEADLINE}</h2>")
    next_at = html.index("<h2>", head_at + 1)
    assert head_at < html.index("<table>") < html.index('<img alt="Bang-bang against smooth plans') < next_at
    assert html.index("<img") == html.index('<img alt="Bang-bang against smooth plans')
    for stem, title in ((f.stem, f.section.title) for f in FIGURES):           # each figure inside its own section
        at = html.index(f"<h2>{title}</h2>")
        end = html.find("<h2>", at + 1)
        assert f"({stem}.png, {stem}.svg)" in html[at:end if end > 0 else None], stem
    assert html.index(">parameter</th>") > html.index(f"<h2>{PROVENANCE}</h2>")
