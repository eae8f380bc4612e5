""":mod:`tsa_topp.analysis.report.sections`: every number report.md prints is results.json's; the
blocks of a small checked-in results.json (data/) and of made-up changes to it."""
from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from tsa_topp.analysis.report.sections import Section, blocks, figure_files, finding, render_markdown
from tsa_topp.analysis.report.sections.page import Bullets, Heading, Paragraph, Table
from tsa_topp.analysis.report.sections.pareto import lower_beyond

from .reading import (HEADLINE, HEADLINE_KEYS, LONGEST, PAIR, PROVENANCE, QUICK_DRAWS, TIMES, check_kappa, check_longest, check_moves, h2_md,
                      made_up, md_tables, numbers, same, same_spread, section, table_with)

pytestmark = pytest.mark.xdist_group("report")   # one worker builds the session's quick report once


def test_report_numbers_are_those_of_results_json(report_dir, results):
    md = (report_dir / "report.md").read_text()
    check_longest(section(md, "Results on the longest move, reference gains"), results["table_longest"])
    head, body = table_with(md, "median [ms]")
    for row in body:
        for h, cell in zip(head, row):
            if h in TIMES and "error" not in results["plan_times"][row[0]]:
                same(cell, results["plan_times"][row[0]][TIMES[h]], 1e3)
    if results["kappa"]:
        check_kappa(section(md, "Summary ratios over the sequence, reference gains"), results["kappa"])
    head, body = table_with(md, "t_f* [ms]")
    for i, row in enumerate(body):
        same(row[head.index("t_f* [ms]")], results["reference"]["tf_star_s"][i], 1e3)
        for n, name in enumerate(results["plans"]):
            rec = results["plans"][name][i]
            if "error" not in rec:
                same(row[2 + n].split()[0], rec["tf_s"], 1e3)
    head, body = table_with(md, "knee t_f [ms]")
    for row in body:
        knee = results["pareto"]["planners"][row[0]]["knee"]
        same(row[head.index("knee t_f [ms]")], knee and knee["tf_s"], 1e3)
        same(row[head.index("knee peak jerk [m/s³]")], knee and knee["jerk_peak_1khz_m_s3"], 1.0)
    st = results["stability"]
    if st.get("X0_m"):
        head, body = table_with(md, "spectral radius [-]")
        assert len(body) == len(st["X0_m"])
        for i, row in enumerate(body):
            same(row[0], st["X0_m"][i], 1e3)
            same(row[head.index("spectral radius [-]")], st["spectral_radius"][i], 1.0)
            same(row[head.index("least-damped ζ [-]")], st["damping_ratio_least"][i], 1.0)
            same(row[head.index("least-damped ω_n [rad/s]")], st["wn_least_rad_s"][i], 1.0)
            assert row[head.index("stable")] == ("yes" if st["stable"][i] else "no")
        head, body = table_with(md, "max spectral radius [-]")
        assert len(body) == len(st["damping_sensitivity"])
        for row, rec in zip(body, st["damping_sensitivity"]):
            same(row[0], rec["damping_ratio"], 1.0)
            same(row[head.index("max spectral radius [-]")], rec["max_spectral_radius"], 1.0)
    check_moves(md, "phase-plane actual t_f [ms]", results["tracking"], list(results["plans"]))


def test_lqr_tables_are_those_of_results_json(report_dir, results):
    lqr = results["lqr_schedule"]
    assert {"controller", "tracking_setup", "tracking", "kappa", "table_longest"} <= set(lqr)
    assert lqr["tracking_setup"]["gains"].startswith("dlqr")  # the schedule, not the reference gains
    assert results["meta"]["tracking_setup"]["gains"].startswith("reference")
    for name, row in lqr["table_longest"].items():
        assert {k for k, _ in LONGEST.values()} <= set(row) and row["source"] == "tracked", name
    md = (report_dir / "report.md").read_text()
    check_longest(section(md, "Results on the longest move, LQR gain schedule"), lqr["table_longest"])
    check_kappa(section(md, "Summary ratios over the sequence, LQR gain schedule"), lqr["kappa"])
    check_moves(md, "phase-plane actual t_f, LQR [ms]", lqr["tracking"], list(results["plans"]))


def test_summary_numbers_come_from_results_json(report_dir, results):
    md = (report_dir / "report.md").read_text()
    summary = section(md, HEADLINE)
    items = [line for line in summary.splitlines() if line.startswith("- ")]
    assert items  # the reference run has smooth planners
    known = numbers(results)
    for line in items:
        for tok in re.findall(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?", line):
            v = float(tok)
            assert any(abs(v - k * sc) <= 6e-4 * abs(v) + 1e-12 for k in known for sc in (1.0, 1e3)), (tok, line)


def test_headline_table_is_results_json(report_dir, results):
    md = (report_dir / "report.md").read_text()
    sec = section(md, HEADLINE)
    assert f"median [p5–p95] over {QUICK_DRAWS} draws (seed 0)" in sec   # R beside the spreads
    tables = [t for t in md_tables(sec) if "κ_t [-]" in t[0]]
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
                same_spread(cell, k[key], interval, scale)
            elif key == "tf_calc_s":
                same(cell, results["table_longest"][name][key], scale)
            else:
                r = results["table_longest"][name]
                same_spread(cell, r[key], r["spread"][key], scale)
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
            same(lo, d["min"], scale)
            same(hi, d["max"], scale)


def test_report_prints_R_and_the_intervals(report_dir, results):
    md = (report_dir / "report.md").read_text()
    over = f"median [p5–p95] over {QUICK_DRAWS} draws (seed 0)"
    for title in (HEADLINE, "Results on the longest move, reference gains", "Every move of the sequence",
                  "Summary ratios over the sequence, reference gains", "Ablation: one part of the default rig changed at a time"):
        assert over in section(md, title), title
    assert f"{QUICK_DRAWS} draws of every tracked run" in section(md, PROVENANCE)
    # the tracked figures say which draw they show
    for stem in ("fig1_tracking", "fig3_sequence", "fig4_torque_power"):
        assert f"draw 0 of the {QUICK_DRAWS} draws" in results["meta"]["figures"][stem]["caption"], stem
    # the ablation's table prints each variant's median and interval of results.json
    sec = section(md, "Ablation: one part of the default rig changed at a time")
    head, body = table_with(sec, "variant")
    for row in body:
        a = results["ablation"][row[0]]
        lo, sp = a["longest"][row[1]], a["longest_spread"][row[1]]
        same_spread(row[head.index("min tension [N]")], lo["tension_min_N"], sp["tension_min_N"], 1.0)
        same_spread(row[head.index("slack [ms]")], lo["slack_time_s"], sp["slack_time_s"], 1e3)
    # the slack finding: its table and its sentences from the same numbers
    focus = results["ablation_focus"]
    assert focus == "ocp-jerk" and f"What drives the string slack: {focus}" in md
    head, body = table_with(sec, "draws with slack")
    for row in body:
        lp = results["ablation"][row[0]]["loop"][focus]
        assert row[1] == f"{lp['slack_draws']}/{lp['draws']}"
        same_spread(row[head.index("peak feedback v − τ* [mN·m]")], lp["feedback_max_Nm"], lp["spread"]["feedback_max_Nm"], 1e3)
    half = results["ablation"]["feedback ×0.5"]["loop"][focus]
    assert half["slack_draws"] == QUICK_DRAWS       # the quick report's own finding, re-said from the json below
    assert (f"half the feedback (feedback ×0.5): slack on {half['slack_draws']} of {half['draws']} draws"
            in sec.replace("\n", " "))


def test_a_failing_fact_of_results_json_is_under_problems(results):
    res = made_up(results)
    res["facts"]["verdicts"]["F2"] = {"pass": False, "margin": -0.25, "text": "made-up ripple 2.5 mN·m"}
    res["facts"]["verdicts"]["F3"] = {"pass": None, "margin": None, "text": ""}
    res["facts"]["admissible"], res["facts"]["fails"] = False, "F2"
    md = render_markdown(blocks(res))
    problems = section(md, "Problems met while running")
    lines = [line for line in problems.splitlines() if "F2" in line]
    assert len(lines) == 1 and "made-up ripple 2.5 mN·m" in lines[0] and "F3" in lines[0]
    facts = section(md, "The rig: calibrated against the four rig facts")
    head, body = table_with(facts, "verdict")
    assert [r[:2] for r in body if r[0] in ("F2", "F3")] == [["F2", "FAILS"], ["F3", "not judged"]]
    assert "not admissible: F2 fails" in facts
    # a run that listed it already lists it once
    res["problems"].append(lines[0][2:])
    assert render_markdown(blocks(res)).count("made-up ripple") == 2   # the facts table and Problems


def test_censored_numbers_are_printed_as_bounds(results):
    res = made_up(results)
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
    md = render_markdown(blocks(res))
    head, body = table_with(section(md, HEADLINE), "κ_t [-]")
    cells = {r[0]: dict(zip(head, r)) for r in body}
    assert cells["ocp-jerk"]["κ_t [-]"] == "≥2.1 [≥2–≥2.3]"
    assert cells["ocp-jerk"]["actual t_f [ms]"] == "≥1150 [200–≥1150] (3/4 not settled)"
    assert cells["online"]["κ_t [-]"] == "n/a"
    assert "ocp-jerk: not settled on 3 of 4 draws, every one at rest outside the band" in md
    kappa = section(md, "Summary ratios over the sequence, reference gains")
    head, body = table_with(kappa, "κ_t planned [-]")
    jerk = next(r for r in body if r[0] == "ocp-jerk")
    assert jerk[head.index("κ_t draws exact/lower/upper/undefined")] == "1/3/0/0"
    moves = section(md, "Every move of the sequence")
    assert "≥1150 [200–≥1150] (3/4 not settled, 3 stuck)" in moves


def test_pair_section_is_results_json(report_dir, results):
    """The pair section (after the single device's) prints results.json's "pair" numbers, and its κ
    are recomputed here from the per-move rows (E18 mean of ratios, E19 ratio of the sums)."""
    md = (report_dir / "report.md").read_text()
    pair = results["pair"]
    assert set(pair["planners"]) == {"phase-plane", "toppra-min-tension", "ocp-jerk"}
    heads = h2_md(md)
    at = heads.index("The antagonistic pair tracked on the testbed")
    assert at > heads.index("Results on the longest move, reference gains") and heads[at + 1] == "Problems met while running"
    sec = section(md, "The antagonistic pair tracked on the testbed")
    head, body = table_with(sec, "T₂ min [N]")
    n = 0
    for row in body:
        moves = pair["planners"][row[0]]["moves"]
        i = [f"{a:g}° → {b:g}°" for a, b in pair["moves_deg"]].index(row[1])
        for h, cell in zip(head, row):
            if h in PAIR:
                key, scale = PAIR[h]
                same(cell, moves[i][key], scale)
                n += 1
    assert n == len(PAIR) * len(pair["planners"]) * len(pair["moves_deg"])
    head, body = table_with(sec, "κ_P tracked (E19) [-]")
    smooth = pair["planners"][pair["smooth"]]["moves"]
    for row in body:
        bang = pair["planners"][row[0]]["moves"]
        kp = sum(m["energy_J"] for m in bang) / sum(m["energy_J"] for m in smooth)
        kt = sum(b["settling_time_s"] / s["settling_time_s"] for b, s in zip(bang, smooth)) / len(bang)
        assert pair["kappa"][row[0]]["kappa_P_tracked"] == pytest.approx(kp, rel=1e-12)
        assert pair["kappa"][row[0]]["kappa_t_tracked"] == pytest.approx(kt, rel=1e-12)
        same(row[head.index("κ_P tracked (E19) [-]")], kp, 1.0)
        same(row[head.index("κ_t tracked (E18) [-]")], kt, 1.0)
    assert "(fig10_pair.png)" in sec


# --------------------------------------------------------------------------- the blocks of a stored results.json
DATA = Path(__file__).parent / "data" / "quick_results.json"
PROSE_PYTHON = re.compile(r"\{'|\['|': '|': \d|\bNone\b|\bTrue\b|\bFalse\b")   # Python's text of a dict, list or constant


def _stored() -> dict:
    return json.loads(DATA.read_text())


def _page(res: dict) -> list:
    return blocks(res, figure_files(res["meta"]["figures"]))


def _texts(page: list) -> list[str]:
    out = []
    for b in page:
        if isinstance(b, (Paragraph, Heading)):
            out.append(b.text)
        elif isinstance(b, Bullets):
            out += list(b.items)
        elif isinstance(b, Table):
            out += list(b.headers) + [c for row in b.rows for c in row]
    return out


def test_blocks_of_a_stored_results_json_open_with_its_finding():
    res = _stored()
    page = _page(res)
    assert isinstance(page[0], Heading) and page[0].level == 1
    assert isinstance(page[1], Paragraph) and page[1].text.startswith("Finding: ")
    text = page[1].text
    assert len(re.findall(r"[.!?](?:\s|$)", text)) == 3, text   # three sentences
    # the planner it names: the smooth one with the shortest tracked actual t_f, picked here by hand
    table, smooth = res["table_longest"], [n for n, d in res["meta"]["planners"].items() if d["smooth"]]
    best = min((n for n in smooth if table[n].get("tf_actual_s") is not None), key=lambda n: table[n]["tf_actual_s"])
    assert best == "ocp-jerk" and f"soonest, {best}, is planned" in text
    known = numbers(res)
    for tok in re.findall(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?", text):
        v = float(tok)
        assert any(abs(v - k * sc) <= 6e-4 * abs(v) + 1e-12 for k in known for sc in (1.0, 1e3)), tok


def test_the_finding_follows_the_results():
    res = _stored()
    res["table_longest"]["ruckig"]["tf_actual_s"] = 0.05           # made up: ruckig now settles soonest
    assert "soonest, ruckig, is planned" in finding(res) and "50 ms" in finding(res)
    for name, d in res["meta"]["planners"].items():                 # no smooth plan tracked: said, not invented
        if d["smooth"]:
            res["table_longest"][name]["source"] = "plan"
    assert finding(res).startswith("Finding: n/a")


def test_no_python_text_in_the_report():
    res = _stored()
    bad = [t for t in _texts(_page(res)) if PROSE_PYTHON.search(t)]
    assert bad == []
    md = render_markdown(_page(res))
    assert "Default: gain reading mm-mNm, estimator kalman-0.01, string damping ζ_s 0.5" in md


def test_every_na_is_explained_in_its_section():
    md = render_markdown(_page(_stored()))
    for body in md.split("\n## ")[1:]:
        title = body.splitlines()[0]
        cells = [c.strip() for line in body.splitlines() if line.startswith("|") for c in line.split("|")]
        prose = "\n".join(line for line in body.splitlines()[1:] if not line.startswith("|"))
        if "n/a" in cells or "n/a" in prose.replace("n/a:", "").replace("n/a (", ""):
            assert re.search(r"n/a[:,]| n/a\b.*(?:where|when|: )|, n/a:", prose), title


def test_figures_are_placed_by_their_section_never_dropped():
    res = _stored()
    page = _page(res)
    md = render_markdown(page)
    for stem, rec in res["meta"]["figures"].items():   # every figure, inside the section its record names
        assert f"({stem}.png)" in section(md, Section[rec["section"]].title), stem
    res["pair"] = {}                                   # the pair's section is not printed: its figure has no place
    with pytest.raises(ValueError, match="fig10_pair"):
        _page(res)
    rec = dict(_stored()["meta"]["figures"]["fig8_pareto"], section="PARETTO")
    with pytest.raises(KeyError, match="PARETTO"):
        figure_files({"fig8_pareto": rec})


def test_pareto_crossing_is_found_and_said():
    # hand-made sweeps: a is above b at 150 ms (1000 against b's ~431 interpolated in log) and below from 200 ms on
    a = {"option": "max_jerk", "tf_s": [0.15, 0.2, 0.3], "jerk_peak_1khz_m_s3": [1000.0, 100.0, 10.0]}
    b = {"option": "smoothing_weight", "tf_s": [0.14, 0.2, 0.3], "jerk_peak_1khz_m_s3": [500.0, 200.0, 50.0]}
    assert lower_beyond(a, b) == (0.2, True)
    assert lower_beyond(b, a) is None
    md = render_markdown(_page(_stored()))
    text = section(md, Section.PARETO.title)
    assert "ruckig has a lower peak jerk than ocp-jerk for t_f ≥" in text and "max_jerk bounds the peak jerk itself" in text


def test_actual_below_calculated_is_explained_where_it_appears():
    res = _stored()
    md = render_markdown(_page(res))
    rows = [n for n, r in res["table_longest"].items() if r.get("source") == "tracked" and r["tf_actual_s"] < r["tf_calc_s"]]
    assert rows   # the stored run has them (ocp-jerk 118 ms < 136.1 ms)
    for title in (HEADLINE, "Results on the longest move, reference gains"):
        text = section(md, title)
        assert "settling band" in text and "docs/testbed.md §4" in text, title
        for n in rows:
            r = res["table_longest"][n]
            assert f"{n} {r['tf_actual_s'] * 1e3:.4g} ms < {r['tf_calc_s'] * 1e3:.4g} ms" in text, (title, n)
