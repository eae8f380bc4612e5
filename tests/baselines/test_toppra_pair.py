"""The co-contraction baseline (lower tension held at T_min, planned by toppra) against the exact
policy limit and against the pair's optimized t_f*."""
import math

import numpy as np
import pytest

from tsa_topp import InfeasibleTransitionError, Limits
from tsa_topp.baselines.toppra_pair import pair_rows, plan_toppra_pair
from tsa_topp.baselines.toppra_rows import node_rows
from tsa_topp.pair import PairLimits, pair_profile, plan_pair_phase_plane, verify_pair
from tsa_topp.pair.phase_plane import PairTimeScaling, rotation_grid

from ..problems import pair_reference_cases, reference_pair_transitions

CASES = ["reference -45° -> +45°", "reference +45° -> -45°", "no gravity -45° -> +45°", "0.001 rad near 0",
         "different strings -30° -> +50°", "T_max 40 N"]


@pytest.mark.parametrize("case", CASES)
def test_baseline_is_feasible_and_approaches_the_exact_policy_limit(case):
    tr = pair_reference_cases()[case]
    traj = plan_toppra_pair(tr)
    rep = verify_pair(traj)
    assert rep.feasible, rep.summary()
    assert traj.info["method"] == "toppra-min-tension" and traj.info["iterations"] <= 4
    # the exact policy limit (phase plane, min-tension, K and 2K: first order) bounds it from below
    t_k, t_2k = (pair_profile(tr, K, policy="min-tension").duration for K in (1000, 2000))
    assert traj.duration >= t_2k - 2 * abs(t_k - t_2k)
    assert traj.duration <= 1.005 * t_2k, (traj.duration, t_2k)
    # its T₂ is the policy's: the lower tension sits at T_min throughout
    smp = traj.dense(4000)
    low = np.minimum(smp.tension_1 / tr.limits.side_1.min_tension, smp.tension_2 / tr.limits.side_2.min_tension)
    assert np.allclose(low, 1.0 + traj.info["margin"], atol=1e-6)


def test_optimized_co_contraction_is_no_slower_than_the_baseline_on_the_reference_moves():
    for tr in reference_pair_transitions():
        optimal, baseline = plan_pair_phase_plane(tr), plan_toppra_pair(tr)
        exact_policy = plan_pair_phase_plane(tr, policy="min-tension")
        gain = baseline.duration / optimal.duration - 1.0
        print(f"{math.degrees(tr.start):+.0f}° -> {math.degrees(tr.goal):+.0f}°: optimized t_f* = "
              f"{optimal.duration * 1e3:.3f} ms, baseline (toppra, lower tension at T_min) = "
              f"{baseline.duration * 1e3:.3f} ms: the optimized plan is {gain:.2%} faster (the policy's exact "
              f"limit is {exact_policy.duration / optimal.duration - 1.0:.2%} slower; the rest is toppra's rows)")
        assert optimal.duration <= baseline.duration
        assert optimal.duration <= exact_policy.duration


def test_the_rows_are_inside_the_exact_policy_interval():
    tr = pair_reference_cases()["different strings -30° -> +50°"]
    s = rotation_grid(tr, 60, 4)
    data = pair_rows(tr, s, tr.limits)
    P, Q, sense = node_rows(data, 0.5 * data.x_top)
    ts = PairTimeScaling(tr, s, tr.limits, "min-tension")
    w = np.sqrt(data.x_top)[:, None] * np.linspace(0.0, 1.0, 41)
    lo, hi = ts.accel_bounds(w, np.arange(s.size)[:, None])  # exact, in s̈
    x = w * w
    rows = P[:, :, None] + Q[:, :, None] * x[:, None, :]  # Ÿ bounds per row, (K, rows, M)
    up = np.min(np.where(sense[None, :, None] > 0, rows, np.inf), axis=1) / data.delta
    down = np.max(np.where(sense[None, :, None] < 0, rows, -np.inf), axis=1) / data.delta
    if data.delta < 0:
        up, down = down, up
    tol = 1e-9 * np.maximum(1.0, np.abs(hi))
    assert np.all(up <= hi + tol) and np.all(down >= lo - tol)
    assert np.median(hi - up) < 0.01 * np.median(hi - lo)  # and they are not far inside


def test_a_policy_that_cannot_move_is_refused():
    tr = reference_pair_transitions()[0]
    with pytest.raises(InfeasibleTransitionError, match=r"min-tension|torque_|controllable"):
        pair_rows(tr, rotation_grid(tr, 40, 4), PairLimits.both(Limits(min_tension=60.0)))
