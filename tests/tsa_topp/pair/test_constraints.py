"""The exact admissible joint acceleration of the pair, checked by brute force over the free tension.

The projection of §6.4 is derived in tsa_topp.pair.constraints; these tests do not use the
derivation: at an acceleration just inside a bound some tension on a fine scan meets every
constraint of the model, just outside none does.
"""
import math

import zlib

import numpy as np
import pytest

from tsa_topp import Limits, TSAParams
from tsa_topp.pair import PairLimits, PairParams
from tsa_topp.pair.constraints import LimitValues, accel_interval, binding, joint_nodes, lowest_tension, speed_ceiling
from tsa_topp.pair.model import motor_torques

PAIRS = {
    "reference": (PairParams(), PairLimits()),
    "T_max": (PairParams(), PairLimits(Limits(), Limits(), 38.0, 30.0)),
    "tight, different strings": (PairParams(tsa_2=TSAParams(length=0.14, radius=0.6e-3, inertia=25e-7),
                                            gravity_torque=0.0),
                                 PairLimits.both(Limits(max_torque=25e-3, max_speed=1500.0, min_tension=8.0))),
}
T_SCAN = np.linspace(0.0, 150.0, 60001)  # 2.5 mN of tension resolution


def _feasible(pp, lim, q, qd, a, d, policy="optimal"):
    """Brute force: is some T₂ on the scan admissible at (q, q̇, q̈ = a)? (policy: only its T₂)."""
    lv = LimitValues.of(lim)
    T2 = T_SCAN
    if policy != "optimal":
        n = joint_nodes(pp, [q], d).at(qd, 0)
        T2 = np.array([float(lowest_tension(n, lv, a, policy))])
    tau1, tau2, T1 = motor_torques(pp, q, qd, a, T2, d)
    up, down = 1.0 + 1e-12, 1.0 - 1e-12  # rounding: the policy puts a tension exactly at T_min
    ok = ((np.abs(tau1) <= lv.max_torque[0] * up) & (np.abs(tau2) <= lv.max_torque[1] * up)
          & (T1 >= lv.min_tension[0] * down) & (T2 >= lv.min_tension[1] * down)
          & (T1 <= lv.max_tension[0] * up) & (T2 <= lv.max_tension[1] * up))
    return bool(ok.any())


def _states(pp, lim, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        d = float(rng.choice([-1.0, 1.0]))
        q = float(rng.uniform(*pp.angle_range))
        nodes = joint_nodes(pp, [q], d)
        yield q, d * float(rng.uniform(0.0, 1.0)) * float(speed_ceiling(nodes, pp, lim)[0]), d, nodes


@pytest.mark.parametrize("policy", ["optimal", "min-tension"])
@pytest.mark.parametrize("name", list(PAIRS))
def test_interval_is_the_exact_projection(name, policy):
    pp, lim = PAIRS[name]
    lv = LimitValues.of(lim)
    checked = 0
    # a seed fixed by the name (hash() of a str differs between processes: PYTHONHASHSEED)
    for q, qd, d, nodes in _states(pp, lim, 25, seed=zlib.crc32(name.encode()) % 1000):
        lo, hi = accel_interval(nodes.at(qd, 0), lv, policy)
        if not lo <= hi:
            continue
        eps = 1e-3 * max(1.0, hi - lo)  # rad/s²; the scan resolves T₂ to 2.5 mN
        assert _feasible(pp, lim, q, qd, hi - eps, d, policy) and _feasible(pp, lim, q, qd, lo + eps, d, policy)
        assert not _feasible(pp, lim, q, qd, hi + eps, d, policy), (q, qd, hi, binding(nodes.at(qd, 0), lv, True))
        assert not _feasible(pp, lim, q, qd, lo - eps, d, policy), (q, qd, lo, binding(nodes.at(qd, 0), lv, False))
        checked += 1
    assert checked >= 20


def test_every_kind_of_corner_binds_somewhere_and_co_contraction_widens_the_interval():
    # the co-contraction corners (both torques at a limit) do bind on the reference pair at speed,
    # and there the interval is wider than with the lower tension held at T_min
    pp, lim = PAIRS["reference"]
    lv = LimitValues.of(lim)
    seen, wider = set(), 0
    for q, qd, d, nodes in _states(pp, lim, 200, seed=1):
        n = nodes.at(qd, 0)
        lo, hi = accel_interval(n, lv)
        plo, phi = accel_interval(n, lv, "min-tension")
        assert lo <= plo + 1e-9 and phi <= hi + 1e-9  # the policy is a restriction
        seen |= {binding(n, lv, True), binding(n, lv, False)}
        wider += (hi - lo) > (phi - plo) * (1 + 1e-6)
    assert any("co-contraction" in s for s in seen) and len(seen) >= 4, seen
    assert wider > 10


def test_lowest_tension_is_admissible_and_lowest():
    pp, lim = PAIRS["T_max"]
    lv = LimitValues.of(lim)
    for q, qd, d, nodes in _states(pp, lim, 15, seed=7):
        n = nodes.at(qd, 0)
        lo, hi = accel_interval(n, lv)
        for a in np.linspace(lo, hi, 5):
            T2 = float(lowest_tension(n, lv, a))
            tau1, tau2, T1 = motor_torques(pp, q, qd, a, T2, d)
            tol = 1e-9
            assert abs(tau1) <= lv.max_torque[0] * (1 + tol) and abs(tau2) <= lv.max_torque[1] * (1 + tol)
            assert T1 >= lv.min_tension[0] * (1 - tol) and T2 >= lv.min_tension[1] * (1 - tol)
            assert T1 <= lv.max_tension[0] * (1 + tol) and T2 <= lv.max_tension[1] * (1 + tol)
            lower = T2 - 0.01
            t1, t2, T1l = motor_torques(pp, q, qd, a, lower, d)
            assert not (abs(t1) <= lv.max_torque[0] and abs(t2) <= lv.max_torque[1] and
                        T1l >= lv.min_tension[0] and lower >= lv.min_tension[1])


def test_coefficients_reproduce_the_model_and_one_node_matches_all():
    pp, lim = PAIRS["tight, different strings"]
    q = np.linspace(*pp.angle_range, 9)
    nodes = joint_nodes(pp, q, -1.0)
    rng = np.random.default_rng(3)
    qd, a, T2 = -3.0, 170.0, 12.0
    n = nodes.at(qd)
    D = n.gam * a + n.dlt
    tau = [n.mu[i] * a + n.c[i] + (n.J[i] + n.k[i] * T) * T for i, T in ((0, T2 + D), (1, T2))]
    ref = motor_torques(pp, q, qd, a, T2, -1.0)
    assert np.allclose(tau[0], ref[0], rtol=1e-10, atol=1e-12) and np.allclose(tau[1], ref[1], rtol=1e-10, atol=1e-12)
    assert np.allclose(T2 + D, ref[2], rtol=1e-12)
    lv = LimitValues.of(lim)
    for qd in rng.uniform(-10, 0, 4):
        lo, hi = accel_interval(nodes.at(qd), lv)
        for k in range(q.size):  # a node alone (as binding() reads it) gives what it gives among all
            one = accel_interval(nodes.at(qd, slice(k, k + 1)), lv)
            assert (float(one[0][0]), float(one[1][0])) == pytest.approx((lo[k], hi[k]), rel=1e-12, abs=1e-9)
