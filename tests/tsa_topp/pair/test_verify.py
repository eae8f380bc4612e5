"""verify_pair flags every broken constraint on its own side and passes a motion that keeps them."""
import math
from dataclasses import replace

import numpy as np
import pytest

from tsa_topp import Limits, Trajectory, VerificationReport, verify
from tsa_topp.pair import PairLimits, PairTrajectory, plan_pair_phase_plane, verify_pair
from tsa_topp.pair.verify import CHECKS

from ...support.problems import pair_transition, reference_transition
from .test_trajectory import slow_move

TR = pair_transition(-45.0, 45.0)


@pytest.fixture(scope="module")
def bang():
    return plan_pair_phase_plane(TR)


def test_slow_motion_passes_and_reports_every_side():
    r = verify_pair(slow_move(TR, 1.0))
    assert r.feasible, r.summary()
    assert tuple(r.margins) == CHECKS
    assert all(r.margins[k] < 1 for k in CHECKS if not k.startswith("tension")) and r.margins["tension_2"] > 1
    assert r.accel_jump_max == 0.0 and r.torque_jump_max == 0.0


@pytest.mark.parametrize("side", [1, 2])
@pytest.mark.parametrize("name, change", [
    ("torque", dict(max_torque=34.8e-3)), ("speed", dict(max_speed=995.0)), ("tension", dict(min_tension=5.05)),
])
def test_each_broken_constraint_is_flagged_on_its_side(bang, side, name, change):
    if name == "speed" and side == 1:
        change = dict(max_speed=0.9 * 1000)  # motor 1 peaks at 0.92 of the speed limit on this move
    lim = TR.limits
    sides = [lim.side_1, lim.side_2]
    sides[side - 1] = replace(sides[side - 1], **change)
    r = verify_pair(bang, TR.with_limits(PairLimits(*sides)))
    key = f"{name}_{side}"
    assert not r.feasible and r.checks[key].violation > 1e-4
    assert any(p.startswith(key) for p in r.problems)
    assert all(c.violation <= 1e-6 for k, c in r.checks.items() if k != key)


def test_max_tension_is_judged_only_when_set(bang):
    assert "tension_max_1" not in verify_pair(bang).checks
    t_max = float(np.max(bang.dense().tension_1))
    r = verify_pair(bang, TR.with_limits(PairLimits(max_tension_1=0.99 * t_max)))
    assert not r.feasible and r.checks["tension_max_1"].ratio == pytest.approx(1 / 0.99)
    assert verify_pair(bang, TR.with_limits(PairLimits(max_tension_1=1.01 * t_max))).feasible


def test_wrong_goal_reversal_and_jumps_are_flagged(bang):
    good = slow_move(TR, 0.5)
    c = good.q_coeffs.copy()
    c[:-1] *= 0.99  # stops 1 % short of the goal
    r = verify_pair(PairTrajectory(TR, good.breaks, c, good.tension_coeffs))
    assert not r.feasible and r.boundary["goal_position_m"] == pytest.approx(0.01 * TR.delta * TR.params.pulley_radius)
    back = PairTrajectory(TR, [0.0, 1.0], [[-0.5], [0.5], [TR.start]], [[10.0]])  # q̇ = 0.5 − t
    r = verify_pair(back)
    assert not r.monotone and any("reverses" in p for p in r.problems)
    rb = verify_pair(bang)
    # bang-bang: q̈ jumps by > 100 rad/s² (ρ q̈ by > 1.25 m/s² at the strings), torque ±τ_n jumps
    assert rb.accel_jump_max > 100.0 * TR.params.pulley_radius and rb.torque_jump_max > 30e-3


@pytest.mark.parametrize("min_samples", [60, 600])
def test_the_sampling_error_estimate_covers_what_sparse_samples_miss(bang, min_samples):
    # the pair's verifier estimates per piece, as the single device's does (tsa_topp.verify.piece_reach),
    # how far the true worst ratio can lie beyond the sampled one; judged against a dense run
    sparse, dense = verify_pair(bang, min_samples=min_samples), verify_pair(bang, min_samples=400_000)
    assert set(sparse.sampling_error) == set(sparse.checks)
    missed = 0
    for name, c in sparse.checks.items():
        upper = not name.startswith("tension_") or name.startswith("tension_max")
        gap = (dense.checks[name].ratio - c.ratio) if upper else (c.ratio - dense.checks[name].ratio)
        assert gap <= sparse.sampling_error[name] * (1 + 1e-9) + 1e-12, (name, gap, sparse.sampling_error[name])
        missed += gap > 1e-9
    assert missed > 0                                        # the sparse samples do miss something
    assert max(dense.sampling_error.values()) < 0.1 * dense.tol   # dense sampling: far below the tolerance


def test_the_report_stands_in_for_the_single_devices(bang):
    # the ends under verify's keys and units, at the strings (Y = ρ q), judged by verify's tolerances
    single = verify(Trajectory.min_jerk(reference_transition(), 1.0))
    r = verify_pair(bang)
    assert isinstance(r, VerificationReport) and set(r.boundary) == set(single.boundary)
    rho = TR.params.pulley_radius
    q, qd, qdd, _ = (v[0] for v in bang.derivatives([0.0]))
    assert r.boundary["start_position_m"] == pytest.approx(rho * abs(q - TR.start), abs=1e-15)
    assert r.boundary["start_acceleration_m_s2"] == pytest.approx(rho * abs(qdd), rel=1e-12) and abs(qdd) > 100.0
    slow = slow_move(TR, 0.5)
    c = slow.q_coeffs.copy()
    c[-1] += 2e-7 / rho  # starts 0.2 µm off at the strings: beyond verify's 0.1 µm
    r = verify_pair(PairTrajectory(TR, slow.breaks, c, slow.tension_coeffs))
    assert r.boundary["start_position_m"] == pytest.approx(2e-7, rel=1e-6)
    assert not r.feasible and any(p.startswith("start_position_m error 2e-07 m") for p in r.problems)
