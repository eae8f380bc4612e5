"""The phase-plane reference t_f*: feasible, convergent, monotone in the limits."""
from dataclasses import replace

import numpy as np
import pytest

from tsa_topp import (MIN_CONTRACTION, InfeasibleTransitionError, InvalidParameterError, Limits, Transition,
                      TSAParams, plan_phase_plane, verify)
from tsa_topp.constraints import theta_uniform_grid
from tsa_topp.phase_plane import END_SPLITS, phase_plane_profile

from ..support.problems import LIMIT_SETS, reference_transition, spread_transitions
from .phase_plane_reference import Failure, ReferenceProfile


@pytest.mark.parametrize("limits_name", list(LIMIT_SETS))
def test_plans_are_feasible_over_the_range(limits_name):
    trs = spread_transitions(8, LIMIT_SETS[limits_name], seed=3)
    assert {t.direction for t in trs} == {1.0, -1.0}
    for tr in trs:
        traj = plan_phase_plane(tr)
        r = verify(traj)
        assert r.feasible, (tr, r.summary())
        # time-optimal: some constraint is active (within the back-off margin)
        m = r.margins
        assert max(m["torque"], m["speed"], 2 - m["tension"]) > 1 - 1e-3


def test_refinement_converges_at_first_order():
    tr = reference_transition()
    Ks = [250, 500, 1000, 2000, 4000, 8000]
    tf = np.array([phase_plane_profile(tr, K).duration for K in Ks])
    diffs = -np.diff(tf)
    assert np.all(diffs > 0)  # refinement only shortens: the discrete plan is conservative
    ratios = diffs[:-1] / diffs[1:]
    assert np.all((ratios > 1.6) & (ratios < 2.4)), ratios  # first order
    limit = tf[-1] - diffs[-1]  # Richardson extrapolation
    err_2000 = (tf[3] - limit) / limit
    print(f"t_f(K) = {tf}, limit ≈ {limit:.7f} s, relative error at K=2000: {err_2000:.2e}")
    assert 0 < err_2000 < 2.55e-4  # docs/model.md and README: +0.025 % at K = 2000 on 5 -> 30 mm


def test_refinement_from_near_zero_twist_converges_at_first_order():
    # J ∝ √X near X = 0: on a grid uniform in s the K = 2000 plan from 0.11 mm was 1 % above its
    # limit (found by the soak) and converged below first order; uniform in θ it is first order
    tr = Transition(0.11e-3, 36e-3)
    tf = np.array([phase_plane_profile(tr, K).duration for K in (1000, 2000, 4000, 8000)])
    diffs = -np.diff(tf)
    ratios = diffs[:-1] / diffs[1:]
    assert np.all((ratios > 1.6) & (ratios < 2.4)), ratios
    limit = tf[-1] - diffs[-1]
    err_2000 = (tf[1] - limit) / limit
    print(f"t_f(K) = {tf}, limit ≈ {limit:.7f} s, relative error at K=2000: {err_2000:.2e}")
    assert 0 < err_2000 < 1.25e-3  # docs/model.md and README: +0.12 % from 0.1 mm


@pytest.mark.parametrize("field, factor", [("max_torque", 1.1), ("max_speed", 1.2), ("min_tension", 0.5)])
@pytest.mark.parametrize("up", [True, False])
def test_loosening_a_limit_never_lengthens(field, factor, up):
    tr = reference_transition() if up else Transition(0.03, 0.005)
    loose = tr.with_limits(replace(tr.limits, **{field: getattr(tr.limits, field) * factor}))
    assert phase_plane_profile(loose).duration <= phase_plane_profile(tr).duration
    assert plan_phase_plane(loose).duration <= plan_phase_plane(tr).duration * (1 + 1e-5)


def test_acceleration_is_bang_bang():
    traj = plan_phase_plane(reference_transition())
    r = verify(traj)
    assert r.jerk_peak == 0.0 and r.accel_jump_max > 5.0  # jumps from max to min at the switch


def test_bad_gridpoints():
    with pytest.raises(InvalidParameterError, match="gridpoints = 3"):
        plan_phase_plane(reference_transition(), gridpoints=3)


def test_empty_admissible_set_is_a_typed_error():
    # limits passed past the Transition's own rest check: the planner still refuses, naming where
    with pytest.raises(InfeasibleTransitionError, match=r"stalls before X = [\d.]+ mm.*set by \|torque\| <= max_torque = 15 mN"):
        # 15 mN·m cannot hold the payload beyond ~25 mm: momentum alone does not reach 45 mm
        phase_plane_profile(Transition(0.005, 0.045), limits=Limits(max_torque=15e-3))
    with pytest.raises(InfeasibleTransitionError, match=r"no admissible acceleration at rest at X = 5 mm"):
        phase_plane_profile(reference_transition(), limits=Limits(min_tension=30.0))
    # T_min at the resting tension of a downward move: nothing may accelerate the payload down
    p = TSAParams()
    rest = Transition(0.03, 0.005, p, Limits(min_tension=p.mass * p.gravity - p.payload_coulomb))
    with pytest.raises(InfeasibleTransitionError, match=r"at X = 30 mm \(s = 0\.0000\): tension >= min_tension = 18 N admits no acceleration"):
        phase_plane_profile(rest)


@pytest.mark.parametrize("K", [20, 100, 300])
def test_coarse_grids_stay_consistent(K):
    # the backward fixed point must converge so the forward pass never leaves the controllable set;
    # a coarse grid's t_f lies between the t_f* bounds measured at K0 = 2000 and 4000 and that upper
    # bound plus the first-order error at K, (K0 / K) · 2 |t(K0) − t(2K0)| (measured: at most 0.8 of it)
    from ..support.contract import time_bound
    from ..support.problems import grid_transitions

    for tr in grid_transitions()[::3]:
        b, t = time_bound(tr), phase_plane_profile(tr, K).duration
        assert b.lower <= t <= b.upper + 2000 / K * 2.0 * b.error, (K, tr.start, tr.goal, t, b)


# --- the vectorized passes against the slow scalar reference (tests/tsa_topp/phase_plane_reference.py)
_P0 = TSAParams()
#: the device ±30 % (mass, L, r and the stiffnesses, each the way that keeps the ends holdable)
_HEAVY = replace(_P0, mass=_P0.mass * 1.3, length=_P0.length * 1.3, radius=_P0.radius * 0.7,
                 k_radial=_P0.k_radial * 0.7, k_axial=_P0.k_axial * 0.7)
_LIGHT = replace(_P0, mass=_P0.mass * 0.7, length=_P0.length * 0.7, radius=_P0.radius * 1.3,
                 k_radial=_P0.k_radial * 1.3, k_axial=_P0.k_axial * 1.3)
REFERENCE_MOVES = {
    "5 -> 30 mm": (Transition(5e-3, 30e-3), 2000),
    "30 -> 5 mm": (Transition(30e-3, 5e-3), 2000),
    "0.11 -> 36 mm (near zero twist)": (Transition(0.11e-3, 36e-3), 2000),
    "10 mm -> lowest end": (Transition(10e-3, MIN_CONTRACTION), 2000),
    "1 µm at the lowest end": (Transition(MIN_CONTRACTION, MIN_CONTRACTION + 1e-6), 2000),
    "45 -> 1 mm": (Transition(45e-3, 1e-3), 2000),
    "tight limits 30 -> 2 mm": (Transition(30e-3, 2e-3, limits=LIMIT_SETS["tight"]), 2000),
    "loose limits 1 -> 45 mm": (Transition(1e-3, 45e-3, limits=LIMIT_SETS["loose"]), 2000),
    "device heavier, 3 -> 40 mm": (Transition(3e-3, 40e-3, _HEAVY), 2000),
    "device lighter, 30 -> 3 mm": (Transition(30e-3, 3e-3, _LIGHT), 2000),
    "coarse grid 5 -> 30 mm": (Transition(5e-3, 30e-3), 20),
    "fine grid 30 -> 5 mm": (Transition(30e-3, 5e-3), 8000),
}


@pytest.mark.parametrize("name", list(REFERENCE_MOVES))
def test_profile_is_the_scalar_reference(name):
    tr, K = REFERENCE_MOVES[name]
    ref = ReferenceProfile(tr, K)
    prof = phase_plane_profile(tr, K)
    assert prof.duration == pytest.approx(ref.duration, rel=1e-10)
    np.testing.assert_allclose(prof.sd_ceiling ** 2, ref.x_max, rtol=1e-12)
    np.testing.assert_allclose(prof.sd_backward ** 2, ref.xb, rtol=1e-10, atol=1e-12 * ref.xb.max())
    np.testing.assert_allclose(prof.sd, ref.sd, rtol=1e-10, atol=1e-12 * ref.sd.max())
    np.testing.assert_allclose(prof.sdd, ref.sdd, rtol=1e-7, atol=1e-9 * np.abs(ref.sdd).max())


@pytest.mark.parametrize("tr, limits, kind", [
    # the forward pass stalls where 15 mN·m no longer holds the payload (see the test above)
    (Transition(0.005, 0.045), Limits(max_torque=15e-3), "stall"),
    # T_min above the resting tension: an upward move must keep accelerating, so it cannot stop
    (Transition(0.005, 0.03), Limits(min_tension=_P0.mass * _P0.gravity + _P0.payload_coulomb + 0.3), "backward"),
])
def test_failures_are_where_the_reference_fails(tr, limits, kind):
    with pytest.raises(Failure) as ref:
        ReferenceProfile(tr, 2000, limits)
    assert ref.value.kind == kind
    X = tr.start + theta_uniform_grid(tr, 2000, END_SPLITS)[ref.value.k] * tr.delta
    with pytest.raises(InfeasibleTransitionError, match=f"X = {X * 1e3:.4g} mm"):
        phase_plane_profile(tr, limits=limits)
