"""The pair's reference t_f*: feasible, first order in the grid, reproduced by an independent
formulation (a direct OCP in time with the tensions as controls), never slower than a fixed
co-contraction, and planning or refusing by name near the edges."""
import math
import time
from dataclasses import replace

import numpy as np
import pytest

from tsa_topp import InfeasibleTransitionError, Limits, TSAToppError
from tsa_topp.pair import PairLimits, PairParams, pair_profile, plan_pair_phase_plane, verify_pair

from ...support.problems import pair_edge_cases, pair_reference_cases, pair_transition, reference_pair_transitions
from .direct_ocp import direct_time_ocp


@pytest.mark.parametrize("case", list(pair_reference_cases()))
def test_plans_are_feasible_and_time_optimal(case):
    tr = pair_reference_cases()[case]
    traj = plan_pair_phase_plane(tr)
    r = verify_pair(traj)
    assert r.feasible, r.summary()
    # time-optimal: some motor rides a limit (within the back-off margin)
    assert max(r.margins[k] for k in ("torque_1", "torque_2", "speed_1", "speed_2")) > 1 - 1e-3
    assert traj.info.rounds == 1  # the split, quadratic T₂ keeps the first back-off enough


def test_refinement_converges_at_first_order():
    tr = reference_pair_transitions()[0]
    Ks = [250, 500, 1000, 2000, 4000]
    tf = np.array([pair_profile(tr, K).duration for K in Ks])
    diffs = -np.diff(tf)
    assert np.all(diffs > 0)  # refinement only shortens: the discrete plan is conservative
    ratios = diffs[:-1] / diffs[1:]
    assert np.all((ratios > 1.6) & (ratios < 2.4)), ratios
    limit = tf[-1] - diffs[-1]  # Richardson extrapolation
    err = (tf[2] - limit) / limit
    print(f"t_f(K) = {tf * 1e3} ms, limit ≈ {limit * 1e3:.5f} ms, relative error at K=1000: {err:.2e}")
    assert 0 < err < 1e-3


@pytest.mark.slow
@pytest.mark.parametrize("tr", [
    reference_pair_transitions()[0],
    pair_transition(20.0, -40.0, PairParams(tsa_2=replace(PairParams().tsa_2, length=0.14, inertia=25e-7)),
                    PairLimits(Limits(), Limits(max_torque=30e-3), 45.0, math.inf)),
], ids=["reference", "different strings, T_max, down"])
def test_t_f_star_is_reproduced_by_a_direct_time_ocp_with_tensions_as_controls(tr):
    # both converge at first order (measured here); their Richardson limits must agree within the
    # discretization error of the finer of the two (the phase plane's |t(1000) − t(2000)|)
    pp = [pair_profile(tr, K).duration for K in (1000, 2000)]
    pp_limit, pp_err = 2 * pp[1] - pp[0], pp[0] - pp[1]
    t0 = time.perf_counter()
    ocp, sol = [], None
    for N in (50, 100, 200):
        t_f, sol = direct_time_ocp(tr, N, sol)
        ocp.append(t_f)
    ratio = (ocp[0] - ocp[1]) / (ocp[1] - ocp[2])
    ocp_limit, ocp_err = 2 * ocp[2] - ocp[1], ocp[1] - ocp[2]
    print(f"phase plane {np.array(pp) * 1e3} -> {pp_limit * 1e3:.5f} ms; direct OCP {np.array(ocp) * 1e3} -> "
          f"{ocp_limit * 1e3:.5f} ms (ratio {ratio:.2f}, {time.perf_counter() - t0:.1f} s); "
          f"|difference| {abs(pp_limit - ocp_limit) * 1e6:.2f} µs vs errors {pp_err * 1e6:.1f}, {ocp_err * 1e6:.1f} µs")
    assert 1.6 < ratio < 2.4  # the direct OCP is first order too
    assert ocp[2] > pp_limit  # a feasible discretization is not faster than the limit
    assert abs(pp_limit - ocp_limit) < pp_err


@pytest.mark.parametrize("field, factor", [("max_torque", 1.1), ("max_speed", 1.2), ("min_tension", 0.5)])
def test_loosening_a_limit_never_lengthens(field, factor):
    for tr in reference_pair_transitions():
        loose = tr.with_limits(PairLimits.both(replace(Limits(), **{field: getattr(Limits(), field) * factor})))
        assert pair_profile(loose).duration <= pair_profile(tr).duration


def test_optimal_co_contraction_is_never_slower_than_the_lower_tension_at_t_min():
    for tr in list(pair_reference_cases().values()):
        opt, pol = pair_profile(tr).duration, pair_profile(tr, policy="min-tension").duration
        assert opt <= pol * (1 + 1e-12)


@pytest.mark.parametrize("case", list(pair_edge_cases()))
def test_edge_cases_plan_at_their_binding_limit(case):
    tr = pair_edge_cases()[case]
    traj = plan_pair_phase_plane(tr)
    r = verify_pair(traj)
    assert r.feasible, r.summary()
    if case.startswith("string 2"):  # the released string's motor spins at its speed limit there
        assert r.margins["speed_2"] > 1 - 1e-3
    else:
        assert r.margins["torque_1"] > 1 - 1e-3


def test_what_cannot_move_is_refused_naming_the_binding_corner():
    # limits passed past PairTransition's own rest check: the planner still refuses, naming where
    tr = pair_transition(0.0, 10.0)
    with pytest.raises(InfeasibleTransitionError, match=r"no admissible acceleration at rest at q = .* torque_"):
        pair_profile(tr, limits=PairLimits.both(Limits(min_tension=60.0)))
    # 10 mN·m cannot hold the link against gravity beyond ~37°: momentum alone does not reach 45°
    with pytest.raises(InfeasibleTransitionError,
                       match=r"stalls before q = 0.65\d* rad .*set by torque_1 <= max_torque_1 with string 2 at min_tension_2"):
        pair_profile(pair_transition(0.0, 45.0), limits=PairLimits.both(Limits(max_torque=10e-3)))
