"""toppra baseline: feasible for the exact model, within 0.5 % of t_f*, proved linear rows,
bounded re-linearization, typed errors, CLI and registry."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from tsa_topp.analysis import registry
from tsa_topp.analysis.cli.main import main as cli_main
from tsa_topp.baselines import toppra_rows
from tsa_topp.baselines.toppra_planner import MAX_ITERATIONS, PARAMETRIZERS, SOLVERS, plan_toppra, toppra_profile
from tsa_topp.baselines.toppra_rows import node_data, node_rows, theta_gridpoints
from tsa_topp import InfeasibleTransitionError, InvalidParameterError, Limits, PlannerError, Transition, verify
from tsa_topp.constraints import TimeScaling
from tsa_topp.phase_plane import plan_phase_plane

from ..support.problems import LIMIT_SETS, reference_transition, spread_transitions

#: Bound on re-linearization rounds. The rows are exact at the reference x_r, so once the
#: profile stops moving the LP boundary is the exact one where the profile runs: measured 3
#: rounds on every transition (the 3rd only confirms the < 0.1 % change); one spare.
ITERATION_BOUND = 4
REF_GRIDPOINTS = 4000  # t_f* reference, ~0.01 % above its limit on 5 -> 30 mm


@pytest.mark.parametrize("limits_name", list(LIMIT_SETS))
def test_plans_are_feasible_and_within_half_a_percent_of_t_f_star(limits_name):
    trs = spread_transitions(11, LIMIT_SETS[limits_name], seed=1)  # 33 over 3 limit sets, up and down
    assert {tr.direction for tr in trs} == {1.0, -1.0}
    for tr in trs:
        traj = plan_toppra(tr)
        report = verify(traj)
        assert report.feasible, (tr, report.problems)
        t_star = plan_phase_plane(tr, REF_GRIDPOINTS).duration
        rel = traj.duration / t_star - 1.0
        # toppra cannot beat the true optimum, which t*(4000) overestimates by < 0.05 %
        assert -5e-4 <= rel <= 5e-3, (tr, rel)
        assert 1 <= traj.info.details["iterations"] <= ITERATION_BOUND, traj.info
        d = traj.info.details["durations_s"]
        assert abs(d[-1] - d[-2]) < 1e-3 * d[-1]  # stopped because t_f moved < 0.1 %
        assert traj.info.method == "toppra" and traj.info.details["solver"] == "seidel"


@pytest.mark.parametrize("ends", [(5e-3, 30e-3), (45e-3, 1e-3), (40e-3, 44e-3)])
def test_first_iterate_is_feasible(ends):
    tr = Transition(*ends)
    traj = plan_toppra(tr, gridpoints=200, max_iterations=1)
    assert traj.info.details["iterations"] == 1
    assert verify(traj).feasible
    # on one limit set (no back-off, whose margins differ between the two), re-linearizing only
    # makes the plan faster
    first = toppra_profile(tr, gridpoints=200, max_iterations=1).profile.duration
    assert toppra_profile(tr, gridpoints=200).profile.duration <= first * (1 + 1e-9)


@pytest.mark.parametrize(
    "ends, limits_name",
    [
        ((20e-3, 20.1e-3), "reference"),  # 0.1 mm stroke: speed ceiling ~10⁵ 1/s², rows scaled to s̈
        ((20.1e-3, 20e-3), "tight"),
        ((1e-4, 1e-3), "reference"),      # from the smallest admissible contraction
        ((1e-4, 50e-3), "loose"),         # to 0.3 L, where τ ≥ −τ_n holds for every Ẍ
        ((50.7e-3, 1e-4), "loose"),
    ],
)
def test_edge_moves_plan_feasibly_near_t_f_star(ends, limits_name):
    tr = Transition(*ends, limits=LIMIT_SETS[limits_name])
    traj = plan_toppra(tr)
    assert verify(traj).feasible
    # the full 0.1 mm <-> 0.3 L strokes are the coarsest case of the default N = 400: measured
    # +0.58 % / +0.66 % over t_f*(8000), halving with N (0.30 / 0.34 % at 800, 0.15 / 0.16 % at 1600)
    tol = 7e-3 if abs(tr.delta) > 0.045 else 5e-3
    assert abs(traj.duration / plan_phase_plane(tr, REF_GRIDPOINTS).duration - 1.0) <= tol
    assert traj.info.details["iterations"] <= ITERATION_BOUND


def _exact_check_at_gridpoints(tr, prof, limits):
    """Each constant-acceleration interval against the exact s̈ interval at both of its ends."""
    ts = TimeScaling(tr, prof.s, limits)
    lo0, hi0 = ts.accel_bounds(prof.sd[:-1], slice(0, -1))
    lo1, hi1 = ts.accel_bounds(prof.sd[1:], slice(1, None))
    u = prof.sdd
    tol = 1e-9 * np.maximum(1.0, np.abs(u))
    assert np.all(u <= np.minimum(hi0, hi1) + tol)
    assert np.all(u >= np.maximum(lo0, lo1) - tol)
    assert np.all(prof.sd <= ts.sd_max() * (1 + 1e-9))


@pytest.mark.parametrize("iterations", [1, MAX_ITERATIONS])
@pytest.mark.parametrize("ends", [(2e-3, 25e-3), (44e-3, 8e-3)])
def test_every_iterate_keeps_the_exact_bounds_at_the_gridpoints(ends, iterations):
    # the linear rows are an inner approximation of the exact admissible set, for any reference
    tr = Transition(*ends, limits=LIMIT_SETS["tight"])
    tp = toppra_profile(tr, gridpoints=120, max_iterations=iterations)
    _exact_check_at_gridpoints(tr, tp.profile, tr.limits)


def _assert_rows_inside_exact_interval(tr, x_ref_fraction, intervals=60):
    node = node_data(tr, theta_gridpoints(tr, intervals), tr.limits)
    P, Q, sense = node_rows(node, node.x_top * x_ref_fraction)
    x = node.x_top[:, None] * np.linspace(0.0, 1.0, 2001) ** 2  # dense, clustered near 0
    rows = P[:, None, :] + Q[:, None, :] * x[:, :, None]         # (K, M, 6) Ẍ bounds
    upper = np.where(sense > 0, rows, np.inf).min(axis=2)
    lower = np.where(sense < 0, rows, -np.inf).max(axis=2)
    ts = TimeScaling(tr, node.s, tr.limits)
    lo, hi = ts.accel_bounds(np.sqrt(x), np.arange(node.s.size)[:, None])
    x_lo, x_hi = (lo * tr.delta, hi * tr.delta) if tr.delta > 0 else (hi * tr.delta, lo * tr.delta)
    live = upper >= lower  # where the rows admit any Ẍ, it must be exactly admissible
    assert live[:, 0].all()  # rest stays admissible at every node
    tol = 1e-9 * np.maximum(1.0, np.abs(x_hi))
    assert np.all(upper[live] <= x_hi[live] + tol[live])
    assert np.all(lower[live] >= x_lo[live] - tol[live])


def test_rows_are_inside_the_exact_interval_for_arbitrary_references():
    rng = np.random.default_rng(3)
    for tr in (Transition(3e-3, 40e-3), Transition(35e-3, 6e-3, limits=LIMIT_SETS["loose"])):
        _assert_rows_inside_exact_interval(tr, rng.uniform(0.0, 1.0, 60 + 9))


@settings(max_examples=12, deadline=None)
@given(start=st.floats(1e-4, 48e-3), goal=st.floats(1e-4, 48e-3), limits_name=st.sampled_from(list(LIMIT_SETS)),
       fraction=st.floats(0.0, 1.0), seed=st.integers(0, 2**16))
def test_rows_are_inside_the_exact_interval_property(start, goal, limits_name, fraction, seed):
    assume(abs(goal - start) >= 1e-5)
    try:
        tr = Transition(start, goal, limits=LIMIT_SETS[limits_name])
    except InfeasibleTransitionError:  # an end the limits cannot hold at rest
        assume(False)
    # references: one common fraction of the range, jittered per node
    rng = np.random.default_rng(seed)
    _assert_rows_inside_exact_interval(tr, np.clip(fraction + rng.normal(0.0, 0.2, 60 + 9), 0.0, 1.0))


def test_spline_parametrizer_is_verified_too():
    tr = reference_transition()
    traj = plan_toppra(tr, gridpoints=200, parametrizer="ParametrizeSpline")
    assert verify(traj).feasible
    assert traj.degree == 3 and traj.info.details["parametrizer"] == "ParametrizeSpline"
    assert set(PARAMETRIZERS) == {"ParametrizeConstAccel", "ParametrizeSpline"}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"solver": "gurobi"}, "valid: seidel, hotqpoases, qpoases, ecos, cvxpy"),
        ({"parametrizer": "ParametrizeLinear"}, "valid: ParametrizeConstAccel, ParametrizeSpline"),
        ({"gridpoints": 5}, "gridpoints = 5 must be an integer >= 10"),
        ({"gridpoints": True}, "gridpoints"),
        ({"gridpoints": 100.0}, "gridpoints"),
        ({"max_iterations": 0}, "max_iterations"),
    ],
)
def test_bad_options_are_invalid_parameter_errors(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        plan_toppra(reference_transition(), **kwargs)


def test_an_uninstalled_solver_is_refused_with_the_available_ones():
    missing = [name for name in SOLVERS if name != "seidel"]
    with pytest.raises(InvalidParameterError, match="not available in this environment; available: seidel"):
        plan_toppra(reference_transition(), solver=missing[0])


def test_limits_that_cannot_hold_the_payload_name_the_constraint_and_place():
    tr = Transition(30e-3, 44e-3)  # holding torque: 18.8 mN·m at 30 mm, 29.1 mN·m at 44 mm
    # T >= 22 N leaves almost no deceleration, 25 mN·m needs some beyond ~39 mm
    with pytest.raises(InfeasibleTransitionError,
                       match=r"no admissible acceleration at rest at X = 39\.\d+ mm .*torque <= 25 mN·m needs "
                             r"Ẍ <= -0\.1\d+ m/s², tension >= min_tension needs Ẍ >= -0\.1\d+ m/s²"):
        toppra_profile(tr, gridpoints=50, limits=Limits(max_torque=25e-3, min_tension=22.0))


def test_a_move_the_exact_model_cannot_make_says_so():
    tr = Transition(30e-3, 44e-3)  # 20 mN·m holds the payload only up to ~32 mm
    with pytest.raises(InfeasibleTransitionError,
                       match=r"controllable set empty at X = [\d.]+ mm .*the exact model agrees: .*stalls"):
        toppra_profile(tr, gridpoints=50, limits=Limits(max_torque=20e-3))


def test_empty_controllable_set_under_the_rows_is_a_typed_error(monkeypatch):
    # rows stricter than the exact model at one node (as over-conservative bounds would be)
    real = toppra_rows.node_rows

    def too_strict(node, x_ref):
        P, Q, sense = real(node, x_ref)
        P, Q = P.copy(), Q.copy()
        P[20, 4:] += 50.0  # tension rows now demand Ẍ >= ~42 m/s², the torque rows allow ~4
        return P, Q, sense

    monkeypatch.setattr(toppra_rows, "node_rows", too_strict)
    with pytest.raises(InfeasibleTransitionError,
                       match=r"controllable set empty at X = [\d.]+ mm .*although the exact model admits the "
                             r"move .*rows are too strict there.*tension >= min_tension row"):
        plan_toppra(reference_transition(), gridpoints=50)


def test_raw_toppra_failures_become_planner_errors(monkeypatch):
    import toppra

    class Broken:
        def __init__(self, *args, **kwargs):
            raise AssertionError("Solver seidel not found")

    monkeypatch.setattr(toppra.algorithm, "TOPPRA", Broken)
    with pytest.raises(PlannerError, match="toppra .seidel. failed: AssertionError"):
        plan_toppra(reference_transition(), gridpoints=50)


def test_registry_and_cli(capsys):
    tr = reference_transition()
    assert "toppra" in registry.planner_names()
    traj = registry.plan(tr, "toppra", gridpoints=100, solver="seidel", parametrizer="ParametrizeConstAccel")
    assert traj.info.details["gridpoints"] == 100
    with pytest.raises(InvalidParameterError, match="do not apply to method 'toppra'"):
        registry.plan(tr, "toppra", intervals=50)
    assert cli_main(["plan", "--from", "5", "--to", "30", "--method", "toppra", "--gridpoints", "100", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["method"] == "toppra" and rec["feasible"] is True
    for key in ("iterations", "gridpoints", "solver", "parametrizer", "plan_time_s", "duration_s"):
        assert key in rec
    assert cli_main(["plan", "--from", "5", "--to", "30", "--method", "toppra", "--solver", "nope"]) == 2
    assert "unknown toppra solver 'nope'" in capsys.readouterr().err


def test_importing_the_planner_does_not_import_toppra_or_matplotlib():
    root = Path(__file__).resolve().parents[2]
    code = ("import sys; import tsa_topp.baselines.toppra_planner, tsa_topp.baselines.toppra_rows; "
            "print('toppra' in sys.modules, 'matplotlib' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
