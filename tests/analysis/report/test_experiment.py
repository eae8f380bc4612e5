""":mod:`tsa_topp.analysis.report.experiment`: what results.json holds, against the library and
``tsa-topp track``; a planner's failure is a result, any other exception a bug."""
from __future__ import annotations

import dataclasses
import json
import re
from dataclasses import asdict

import pytest

from tsa_topp import Limits, PlannerError, TSAParams, plan_phase_plane
from tsa_topp.analysis import registry
from tsa_topp.analysis.cli.main import main
from tsa_topp.analysis.report import closed_loop, figures
from tsa_topp.analysis.report.experiment import ExperimentConfig, run_experiment
from tsa_topp.analysis.report.sequence import load_sequence_mm, reference_sequence
from tsa_topp.analysis.testbed import DEFAULT_DRAWS, calibration
from tsa_topp.analysis.testbed.draws import Draws, track_chains
from tests.contract import bounds_without_a_planner
from tests.problems import reference_transition

from .reading import KAPPA, LONGEST, QUICK_DRAWS, TIMES

pytestmark = pytest.mark.xdist_group("report")   # one worker builds the session's quick report once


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


@pytest.mark.skipif(calibration.load() is None, reason="no stored calibration (run tsa-topp calibrate)")
def test_admissible_set_in_results(results):
    adm = results["admissible"]
    assert adm["available"] and adm["count"] == len(adm["configurations"]) == len(adm["records"]) > 0
    assert adm["default"] in adm["configurations"]
    for name, entry in adm["distribution"].items():
        for q in entry.values():
            assert q["n"] <= q["of"] == adm["count"]
    assert set(adm["claims"]) == {n for n, d in results["meta"]["planners"].items() if d["smooth"]}


def test_results_json_is_the_parts_typed_results(quick_experiment):
    exp = quick_experiment
    # each block of results.json is one part's typed result, placed once
    assert exp.results["plans"] == exp.sequence.to_json()
    assert exp.results["reference"] == exp.reference.to_json()
    assert exp.results["pareto"] == exp.pareto.to_json()
    assert exp.results["facts"] == exp.facts.to_json()
    assert exp.results["tracking"] == dict(exp.tracking.moves)
    assert exp.results["table_longest"] == dict(exp.tracking.table_longest)
    assert exp.results["lqr_schedule"]["table_longest"] == dict(exp.lqr.table_longest)
    assert exp.results["default_comparison"] == exp.comparison.default_comparison
    with pytest.raises(dataclasses.FrozenInstanceError):
        exp.pareto.tf_star_s = 0.0
    # the knee of every sweep, picked here by hand: the smallest peak jerk with t_f within 5 % of t_f*
    for name, sweep in exp.pareto.planners.items():
        near = [(j, v) for t, j, v in zip(sweep.tf_s, sweep.jerk_peak_1khz_m_s3, sweep.values)
                if t <= 1.05 * exp.pareto.tf_star_s]
        if near:
            assert (sweep.knee.jerk_peak_1khz_m_s3, sweep.knee.value) == min(near), name
        else:
            assert sweep.knee is None, name
