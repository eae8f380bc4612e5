"""Tests of the online planner (tsa_topp.online), issue 14.

The references are other code: the exact ``ocp-jerk`` plan of the same move (t_f) and the dense
:func:`~tsa_topp.verify` (feasibility). The atlases are computed lazily into the session's private
cache (tests/conftest.py): a test only pays the ``ocp-jerk`` nodes around the moves it plans, and
the cache tests use a coarse spec so that a rebuild costs a few nodes.
"""
from __future__ import annotations

import math
import os
from dataclasses import replace

import numpy as np
import pytest

from tsa_topp import InvalidParameterError, Limits, PlanStatus, TSAParams, Transition, verify
from tsa_topp.ocp import plan_ocp_jerk
from tsa_topp.online import CACHE_ENV, MAX_DILATION, MIN_DILATION, Atlas, AtlasSpec, SampledCheck, get_atlas, plan_online
from tsa_topp.online import cache
from tsa_topp.online.planner import blend_trajectory

from ..support.problems import reference_transition, spread_transitions

COARSE = AtlasSpec(positions=2, strokes=4)


@pytest.mark.parametrize("ends", [(5e-3, 30e-3), (30e-3, 5e-3), (20e-3, 20.5e-3), (1e-3, 1.002e-3)])
def test_online_plans_are_feasible_smooth_and_close_to_ocp_jerk(ends):
    tr = Transition(*ends)
    traj = plan_online(tr)
    rep = verify(traj)
    assert rep.feasible, rep.problems
    assert traj.info.source == "atlas" and traj.info.status == PlanStatus.OK, traj.info.reason
    assert rep.accel_jump_max < 1e-6 * max(rep.jerk_peak, 1.0)  # Ẍ continuous across the breaks
    assert rep.boundary["start_acceleration_m_s2"] < 1e-9 and rep.boundary["goal_acceleration_m_s2"] < 1e-9
    ratio = traj.duration / plan_ocp_jerk(tr).duration
    assert 0.97 < ratio <= 1.03, ratio


def test_the_sampled_check_never_passes_what_the_dense_verify_rejects():
    # durations across the feasibility edge of coarse blends (their shapes are off, so the edge is
    # where a dilation is needed): every duration the check passes, the dense verify accepts
    moves = [Transition(5e-3, 30e-3), Transition(40e-3, 12e-3), Transition(2e-3, 2.4e-3),
             Transition(30e-3, 29.9e-3)]
    at = get_atlas(TSAParams(), Limits(), 0.05, COARSE)
    passed = 0
    for tr in moves:
        blend = at.blend(tr)
        assert blend is not None
        check = SampledCheck(tr, blend.coeffs)
        edge = []
        for f in np.linspace(0.9, 1.2, 31):
            res = check(blend.duration * f)
            dense = verify(blend_trajectory(tr, blend.coeffs, blend.duration * f)).feasible
            assert dense or not res.passed, (tr, f, res.bounds)
            passed += res.passed
            edge.append((f, res.passed, dense))
        # not uselessly conservative: it passes within 1 % of where the dense verify first does
        first_dense = min(f for f, _, d in edge if d)
        first_check = min(f for f, c, _ in edge if c)
        assert first_check <= first_dense * 1.01 + 1e-9, edge
    assert passed > 0


def test_a_blend_at_a_node_is_the_node():
    at = get_atlas(TSAParams(), Limits(), 0.05, COARSE)
    start, goal = at.node_move(0, 1, 2)
    tr = Transition(start, goal)
    blend = at.blend(tr)
    exact = plan_ocp_jerk(tr)
    assert blend.duration == pytest.approx(exact.duration, rel=1e-6)
    t = np.linspace(0.0, exact.duration, 50)
    X = blend_trajectory(tr, blend.coeffs, blend.duration).derivatives(t)[0]
    assert np.max(np.abs(X - exact.derivatives(t)[0])) < 1e-6 * abs(tr.delta)


def test_dilation_restores_feasibility_where_the_static_values_keep_the_limits():
    # a blend run 20 % too fast breaks a limit; the ladder's slowest rung is not enough, a longer
    # dilation is (every quantity tends to its static value, which the ends keep)
    tr = reference_transition()
    blend = get_atlas(TSAParams(), Limits(), 0.05, COARSE).blend(tr)
    check = SampledCheck(tr, blend.coeffs)
    assert not check(0.8 * blend.duration).passed
    assert check(3.0 * blend.duration).passed
    assert verify(blend_trajectory(tr, blend.coeffs, 3.0 * blend.duration)).feasible


def test_moves_ending_near_the_holding_torque_edge_go_to_the_exact_planner():
    # where the static torque is at its bound no dilation helps (slowing down tends to it, not
    # below it): the atlas's range stops 2 % of the holding torque below τ_n, and a move ending
    # beyond is planned (or refused, typed) by the exact ocp-jerk
    from tsa_topp import TSAToppError

    lim = Limits(max_torque=25e-3)
    at = get_atlas(TSAParams(), lim, 0.05, COARSE)
    top = at.ranges[0][1]
    lo, hi = top, TSAParams().max_contraction
    for _ in range(40):  # the true edge: the last goal a Transition accepts
        mid = 0.5 * (lo + hi)
        try:
            Transition(top - 5e-3, mid, TSAParams(), lim)
            lo = mid
        except TSAToppError:
            hi = mid
    assert lo > top
    tr = Transition(top - 5e-3, 0.5 * (top + lo), TSAParams(), lim)
    assert at.locate(tr) is None
    try:
        traj = plan_online(tr, atlas=COARSE)
    except TSAToppError:
        return
    assert traj.info.source == "ocp-jerk" and verify(traj).feasible


def test_moves_below_the_atlas_twist_fall_back_to_the_exact_planner():
    tr = Transition(30e-3, 30e-3 + 2e-7)  # |Δθ| ≈ 3e-4 rad < min_twist
    traj = plan_online(tr, atlas=COARSE)
    assert traj.info.source == "ocp-jerk" and "outside the atlas" in traj.info.reason
    assert traj.info.status == PlanStatus.NOT_COVERED and traj.info.method == "online"
    assert verify(traj).feasible


def _blend_in_plain_numpy(at, tr):
    """The blend's definition (module docstring of tsa_topp.online.atlas) in plain numpy: the
    coefficients by tensordot, log t_f by np.sum, as the query computed them before it was sped up."""
    k, i0, wi, j0, wj, wt = at.cell(tr)
    if not np.all(at.status[k, i0:i0 + 2, j0:j0 + 2] == 1):
        return None
    w = np.array([[(1 - wi) * (1 - wj), (1 - wi) * wj], [wi * (1 - wj), wi * wj]])
    coeffs = np.tensordot(w, at.coeffs[k, i0:i0 + 2, j0:j0 + 2], axes=([0, 1], [0, 1]))
    w_tf = np.array([[(1 - wi) * (1 - wt), (1 - wi) * wt], [wi * (1 - wt), wi * wt]])
    log_tf = float(np.sum(w_tf * np.log(at.t_f[k, i0:i0 + 2, j0:j0 + 2])))
    end = float(np.sum(coeffs[:, -1] * (1.0 / at.spec.intervals) ** np.arange(3, -1, -1)))
    return coeffs / end, math.exp(log_tf), (k, i0, j0)


@pytest.mark.parametrize("spec", [COARSE, AtlasSpec(positions=3, strokes=5, intervals=60)])
def test_the_blend_is_its_plain_numpy_definition_bit_for_bit(spec):
    at = get_atlas(TSAParams(), Limits(), 0.05, spec)
    moves = spread_transitions(150, seed=5) + [Transition(2e-3, 2.001e-3), Transition(45e-3, 1e-3)]
    compared = 0
    for tr in moves:
        if at.cell(tr) is None:
            continue
        fast = at.blend(tr)  # computes missing corners; the reference then reads the same nodes
        again = at.blend(tr)  # a cell seen before (the query's per-cell memo)
        ref = _blend_in_plain_numpy(at, tr)
        if ref is None:
            assert fast is None and again is None
            continue
        for b in (fast, again):
            assert b.coeffs.tobytes() == ref[0].tobytes() and b.duration == ref[1] and b.cell == ref[2], tr
        compared += 1
    assert compared >= 100


def test_the_cell_takes_theta_as_the_model_does_bit_for_bit(monkeypatch):
    from tsa_topp import model

    at = get_atlas(TSAParams(), Limits(), 0.05)
    moves = spread_transitions(300, seed=8) + [Transition(2e-3, 2.001e-3), Transition(45e-3, 1e-3),
                                               Transition(30e-3, 30e-3 + 2e-7)]
    fast = [at.cell(tr) for tr in moves]
    # the same queries with θ from the numpy model (its sqrt), as they were before θ was taken on floats
    helix = model.helix_on
    monkeypatch.setattr(model, "helix_on_floats", lambda L, two_L, X: tuple(float(v) for v in helix(L, two_L, X)))
    for tr, cell in zip(moves, fast):
        assert cell == at.cell(tr), tr
    assert sum(cell is not None for cell in fast) >= 250


@pytest.mark.parametrize("params", [TSAParams(), replace(TSAParams(), load_stiffness=300.0, mass=0.7),
                                    replace(TSAParams(), length=TSAParams().length * 1.37,
                                            radius=TSAParams().radius * 0.71)])
def test_the_rest_torque_and_tension_of_the_guess_are_the_models_bit_for_bit(params):
    from tsa_topp import model
    from tsa_topp.online.planner import at_rest

    rng = np.random.default_rng(3)
    xs = np.concatenate([rng.uniform(1e-4, 0.9 * params.max_contraction, 3000),
                         np.geomspace(1e-6, 1e-3, 200)]).tolist()
    for d in (1.0, -1.0):
        for x in xs:
            tau, tension = at_rest(params, x, d)
            assert tau == float(model.motor_torque(params, x, 0.0, 0.0, d)), (x, d)
            assert tension == float(model.tension(params, x, 0.0, 0.0, d)), (x, d)


@pytest.mark.parametrize("a, b, f0, f1", [(-0.05, 0.06, 1.0, 1.05), (-0.3, 0.31, 0.9, 0.95), (0.002, 1e-3, 1.0, 1.1)])
def test_the_search_extrapolates_an_excess_a_plus_b_over_f_squared_to_its_target(a, b, f0, f1):
    from tsa_topp.online.planner import excesses, extrapolate

    def failed(f):  # the torque binds: its excess is a + b / f², the speed's and the tension's lower
        e = a + b / f**2
        return f, e, excesses({"torque": 1.0 + e, "speed": 0.5, "tension": 1.0 + e + 0.2})

    target = -1e-3
    expected = math.sqrt(b / (target - a)) if target > a else math.inf  # e(f) = target solved by hand
    assert failed(f1)[2][3] == 0
    assert extrapolate(failed(f0), failed(f1), target) == pytest.approx(expected, rel=1e-12)


def test_the_bound_that_binds_is_the_first_largest_excess():
    from tsa_topp.online.planner import excesses

    assert excesses({"torque": 1.01, "speed": 1.01, "tension": 0.99}) == pytest.approx((0.01, 0.01, 0.01, 0))
    assert excesses({"torque": 1.0, "speed": 1.02, "tension": 0.98})[3] == 1
    assert excesses({"torque": 1.0, "speed": 0.5, "tension": 0.9})[3] == 2


def test_the_atlas_is_found_again_when_the_cache_directory_changes(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "a"))
    first = get_atlas(TSAParams(), Limits(), 0.05, COARSE)
    # equal (not the same) parameters, limits and spec: the same atlas, without another lookup
    assert get_atlas(TSAParams(), Limits(), 0.05, replace(COARSE)) is first
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "b"))
    second = get_atlas(TSAParams(), Limits(), 0.05, COARSE)
    assert second is not first and second.key == first.key
    plan = plan_online(Transition(10e-3, 20e-3), atlas=COARSE)  # the nodes go to b's file
    assert plan.info.source == "atlas" and list((tmp_path / "b").glob("atlas-*.npz"))
    assert not (tmp_path / "a").exists()
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "a"))
    assert get_atlas(TSAParams(), Limits(), 0.05, COARSE) is first
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert get_atlas(TSAParams(), Limits(), 0.05, COARSE) not in (first, second)


def test_the_stroke_coordinate_inverts_and_spreads_the_long_strokes():
    from tsa_topp.online.atlas import twist_coordinate, twist_of_coordinate

    span = 145.0
    for a in (1e-3, 0.5, 30.0, 144.0, span):
        assert twist_of_coordinate(twist_coordinate(a, span), span) == pytest.approx(a, rel=1e-12)
    # slope in log a: 1 for short twists, 1 + 1/h = 5 at the whole range
    d = 1e-6
    slope = [(twist_coordinate(a * math.exp(d), span) - twist_coordinate(a, span)) / d
             for a in (1e-3, span / math.exp(d))]
    assert slope[0] == pytest.approx(1.0, abs=1e-4) and slope[1] == pytest.approx(5.0, rel=1e-3)


def test_the_exported_c_bends_the_stroke_coordinate_as_the_atlas_does():
    import re
    from importlib import resources

    from tsa_topp.online.atlas import STROKE_BEND

    text = (resources.files("tsa_topp.online") / "c" / "online.c.in").read_text(encoding="utf-8")
    assert float(re.search(r"#define STROKE_BEND (\S+)", text).group(1)) == STROKE_BEND


def test_the_cache_directory_follows_the_environment_on_every_call(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "a"))
    assert cache.cache_dir() == tmp_path / "a"
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "b"))
    assert cache.cache_dir() == tmp_path / "b"
    monkeypatch.delenv(CACHE_ENV)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "tsa-topp"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.cache_dir() == tmp_path / "home" / ".cache" / "tsa-topp"


# --- the cache --------------------------------------------------------------------------------
def test_the_cache_lives_where_TSA_TOPP_CACHE_says(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "here"))
    plan_online(Transition(10e-3, 20e-3), atlas=COARSE)
    files = list((tmp_path / "here").glob("atlas-*.npz"))
    assert len(files) == 1
    again = Atlas(TSAParams(), Limits(), 0.05, COARSE)
    assert again.origin == "disk" and np.any(again.status == 1)


@pytest.fixture(scope="module")
def cached_plan(module_atlas_cache):
    """A coarse atlas's plan of 10 -> 20 mm computed into a cache directory of its own."""
    return module_atlas_cache, plan_online(Transition(10e-3, 20e-3), atlas=COARSE)


@pytest.mark.parametrize("change", ["mass", "k_radial", "gravity", "max_torque", "min_tension", "budget", "spec"])
def test_changing_any_parameter_gives_another_atlas(cached_plan, monkeypatch, change):
    where, first = cached_plan
    monkeypatch.setenv(CACHE_ENV, str(where))
    assert Atlas(TSAParams(), Limits(), 0.05, COARSE).origin == "disk"
    params, limits, budget, spec = TSAParams(), Limits(), 0.05, COARSE
    if change in ("mass", "gravity"):
        params = replace(params, **{change: getattr(params, change) * 1.1})
    elif change == "k_radial":
        params = replace(params, k_radial=params.k_radial * (1 + 1e-12))  # the smallest change counts
    elif change in ("max_torque", "min_tension"):
        limits = replace(limits, **{change: getattr(limits, change) * 0.9})
    elif change == "budget":
        budget = 0.1
    else:
        spec = replace(COARSE, strokes=5)
    fresh = Atlas(params, limits, budget, spec)
    assert fresh.origin == "new" and fresh.key != first.info.details["atlas_key"]
    assert not np.any(fresh.status)  # nothing carried over


def test_a_changed_parameter_is_rebuilt_and_planned_with(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    tr = Transition(10e-3, 20e-3)
    first = plan_online(tr, atlas=COARSE)
    heavy = replace(TSAParams(), mass=2.3)
    tr2 = Transition(10e-3, 20e-3, heavy, Limits())
    plan = plan_online(tr2, atlas=COARSE)
    at = get_atlas(heavy, Limits(), 0.05, COARSE)
    assert at.origin == "new" and at.computed > 0 and plan.info.details["atlas_key"] == at.key != first.info.details["atlas_key"]
    assert verify(plan).feasible
    # the heavier payload's plan is its own, not the light one's (measured: 0.56 % slower)
    assert plan.duration > first.duration * (1 + 1e-3)
    assert len(list(tmp_path.glob("atlas-*.npz"))) == 2


def test_a_file_that_does_not_match_its_key_is_never_read(tmp_path, monkeypatch):
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    at = Atlas(TSAParams(), Limits(), 0.05, COARSE)
    # a file under this key that describes another configuration (a collision or a copied file)
    other = cache.describe(replace(TSAParams(), mass=3.0), Limits(), 0.05, COARSE)
    path = cache.save(other, {"status": np.ones_like(at.status), "t_f": np.ones(at.t_f.shape),
                              "coeffs": np.zeros_like(at.coeffs)})
    os.replace(path, tmp_path / f"atlas-{at.key}.npz")
    assert cache.load(at.description) is None
    assert Atlas(TSAParams(), Limits(), 0.05, COARSE).origin == "new"


# --- bad input --------------------------------------------------------------------------------
@pytest.mark.parametrize("kwargs, match", [
    (dict(time_budget=0.0), r"time_budget = 0.0 must be in \(0, 10\]"),
    (dict(time_budget="5%"), "must be a number"),
    (dict(check="fast"), "check = 'fast' is unknown"),
    (dict(atlas=(7, 25)), "must be an AtlasSpec"),
])
def test_bad_options_are_typed_errors(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        plan_online(reference_transition(), **kwargs)


@pytest.mark.parametrize("kwargs, match", [
    (dict(positions=1), "positions = 1 must be an integer >= 2"),
    (dict(strokes=2.5), "strokes = 2.5 must be an integer"),
    (dict(min_twist=0.0), "min_twist = 0.0 must be"),
    (dict(intervals=5), "intervals = 5 must be an integer >= 10"),
])
def test_bad_atlas_specs_are_typed_errors(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        AtlasSpec(**kwargs)


def test_the_dense_check_option_gives_a_dense_verified_plan():
    traj = plan_online(Transition(12e-3, 25e-3), atlas=COARSE, check="dense")
    assert traj.info.details["check"] == "dense" and verify(traj).feasible
    assert traj.info.source == "ocp-jerk" or MIN_DILATION <= traj.info.details["dilation"] <= MAX_DILATION


def test_prepare_reports_its_progress(tmp_path, monkeypatch, caplog):
    import logging

    from tsa_topp.online import prepare

    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    spec = AtlasSpec(positions=2, strokes=2, intervals=40)  # 8 nodes: a few seconds
    seen = []
    with caplog.at_level(logging.INFO, logger="tsa_topp.online"):
        at = prepare(TSAParams(), Limits(), atlas=spec, progress=lambda done, total: seen.append((done, total)))
    nodes = sum(g is not None for g in at.twist_grids) * spec.positions * spec.strokes
    assert seen[0] == (0, nodes) and seen[-1] == (nodes, nodes)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen) and len(seen) == nodes + 1
    lines = [r.getMessage() for r in caplog.records if r.name.startswith("tsa_topp.online")]
    assert sum("node" in m and f"/{nodes})" in m for m in lines) == nodes  # one line per node computed
