"""The exact admissible s̈ interval: its ends are where the model meets the limits."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from tsa_topp import Limits, Transition, TSAParams, compiled, model
from tsa_topp.constraints import PathGrid, TensionConstraint, TimeScaling, TorqueConstraint

from ..support.problems import reference_transition

S = np.linspace(0.0, 1.0, 41)


@pytest.mark.parametrize("tr", [reference_transition(), Transition(0.03, 0.005), Transition(0.045, 0.002)])
def test_interval_ends_meet_the_limits(tr):
    ts = TimeScaling(tr, S)
    sd = 0.6 * ts.sd_max()
    lo, hi = ts.accel_bounds(sd)
    assert np.all(lo < hi)
    X, Xd, p, d, lim = ts.grid.X, tr.delta * sd, tr.params, tr.direction, tr.limits
    for sdd in (lo, hi):
        tau = model.motor_torque(p, X, Xd, tr.delta * sdd, d)
        T = model.tension(p, X, Xd, tr.delta * sdd, d)
        on_torque = np.isclose(np.abs(tau), lim.max_torque, rtol=1e-9)
        on_tension = np.isclose(T, lim.min_tension, rtol=1e-9)
        assert np.all(on_torque | on_tension)  # each end is active on some constraint
        assert np.all(np.abs(tau) <= lim.max_torque * (1 + 1e-9))
        assert np.all(T >= lim.min_tension * (1 - 1e-9))
    # just outside the interval a constraint breaks
    for sdd in (lo - 1e-3 * np.abs(lo), hi + 1e-3 * np.abs(hi)):
        tau = model.motor_torque(p, X, Xd, tr.delta * sdd, d)
        T = model.tension(p, X, Xd, tr.delta * sdd, d)
        assert np.all((np.abs(tau) > lim.max_torque) | (T < lim.min_tension))


@settings(max_examples=60, deadline=None)
@given(x=st.floats(1e-3, 0.05), v=st.floats(-0.5, 0.5), a=st.floats(-10, 10), up=st.booleans())
def test_quadratic_form_reproduces_the_model(x, v, a, up):
    tr = Transition(0.004, 0.04) if up else Transition(0.04, 0.004)
    grid = PathGrid(tr, np.array([(x - tr.start) / tr.delta]))
    caa, cav, cvv, ca, cv, c0 = grid.quadratic(model.motor_torque)[:, 0]
    q = caa * a * a + cav * a * v + cvv * v * v + ca * a + cv * v + c0
    assert q == pytest.approx(model.motor_torque(tr.params, x, v, a, tr.direction), rel=1e-9, abs=1e-12)


@pytest.mark.parametrize("tr", [reference_transition(), Transition(0.03, 0.005, limits=Limits(max_torque=25e-3))])
def test_one_end_and_its_slope_match_the_interval(tr):
    # the reachability folds use one end at a time, with its slope along ṡ for Newton's method
    ts = TimeScaling(tr, S)
    sd = np.linspace(0.05, 1.0, S.size) * ts.sd_max()
    lo, hi = ts.accel_bounds(sd)
    for upper, ref in ((True, hi), (False, lo)):
        end, slope = ts.sdd_limit(sd, upper, slope=True)
        np.testing.assert_array_equal(end, ref)
        np.testing.assert_array_equal(ts.sdd_end(upper, reverse=True)(sd[::-1])[0], ref[::-1])
        np.testing.assert_array_equal(ts.sdd_limit(sd[5:9], upper, index=slice(5, 9)), ref[5:9])
        h = 1e-6 * sd
        fd = (ts.sdd_limit(sd + h, upper) - ts.sdd_limit(sd - h, upper)) / (2 * h)
        np.testing.assert_allclose(slope, fd, rtol=1e-6, atol=1e-9 * np.max(np.abs(fd)))
    assert np.ptp(ts.sdd_limit(sd, False, slope=True)[1]) > 1.0  # the slopes are not all alike


def test_speed_ceiling_is_j_times_max_speed():
    tr = reference_transition()
    ts = TimeScaling(tr, S)
    np.testing.assert_allclose(ts.sd_max() * tr.delta, model.jacobian(tr.params, ts.grid.X) * 1000.0, rtol=1e-14)


def test_compliance_term_matters_at_the_limits():
    # dropping ½ ∂C/∂θ T² would move the torque bound by more than 1 %: the exact solve is needed
    tr = Transition(0.005, 0.045)
    p, X = tr.params, 0.045
    T = model.tension(p, X, 0.0, 5.0, 1.0)
    term = 0.5 * model.compliance_dtheta(p, model.theta_of_x(p, X)) * T**2
    assert term > 0.01 * tr.limits.max_torque


@pytest.mark.parametrize("tr", [reference_transition(), Transition(0.03, 0.005)])
def test_interval_is_the_tightest_constraint_for_any_speed_shape(tr):
    # TimeScaling solves each end for all its constraints at once; the constraints one by one
    # must give the same interval, for speeds per node, a column of speeds against every node
    # (the ruckig baseline) and a 2-D index (the toppra rows)
    ts = TimeScaling(tr, S)
    grid = PathGrid(tr, S)
    cases = [(np.linspace(0.1, 1.0, S.size) * ts.sd_max(), slice(None)),
             (np.linspace(0.0, 1.5, 7)[:, None] * ts.sd_max().max(), slice(None)),
             (np.linspace(0.0, 1.0, 5)[None, :] * ts.sd_max()[:, None], np.arange(S.size)[:, None])]
    for sd, index in cases:
        lo, hi = -np.inf, np.inf
        for con, c in zip(ts.acceleration_constraints, ts._coeffs):
            sub = PathGrid(tr, grid.s[index])
            c_lo, c_hi = con.accel_bounds(sub, sd, c[:, index])
            lo, hi = np.maximum(lo, c_lo), np.minimum(hi, c_hi)
        got_lo, got_hi = ts.accel_bounds(sd, index)
        assert got_lo.shape == np.broadcast(sd, grid.s[index]).shape
        np.testing.assert_array_equal(got_lo, lo)
        np.testing.assert_array_equal(got_hi, hi)


@pytest.mark.parametrize("tr", [reference_transition(), Transition(0.03, 0.005, limits=Limits(max_torque=25e-3)),
                                reference_transition(params=TSAParams(load_stiffness=300.0, load_free_contraction=-0.01))])
def test_the_compiled_end_is_numpys_bit_for_bit(tr):
    pytest.importorskip("numba")
    ts = TimeScaling(tr, np.linspace(0.0, 1.0, 401))
    rng = np.random.default_rng(3)
    speeds = [0.0, 3.0, rng.uniform(0.0, 40.0, 401), np.r_[0.0, np.full(399, 1e6), np.nan],  # none admissible, NaN
              rng.uniform(0.0, 40.0, 120)]
    for upper in (True, False):
        for index, reverse in ((slice(None), False), (slice(None), True), (slice(30, 150), False)):
            for sd in speeds:
                if np.size(sd) not in (1, np.arange(401)[index].size):
                    continue
                got = []
                for mode in ("never", "always"):
                    with compiled.using(mode), np.errstate(invalid="ignore"):
                        got.append(ts.sdd_end(upper, index, reverse)(sd, slope=True))
                (e0, d0), (e1, d1) = got
                for a, b in ((e0, e1), (d0, d1)):
                    assert a.shape == b.shape
                    assert np.all((np.isnan(a) & np.isnan(b)) | ((a == b) & (np.signbit(a) == np.signbit(b))))


@pytest.mark.parametrize("tr", [reference_transition(), Transition(0.03, 0.005, limits=Limits(max_torque=25e-3)),
                                reference_transition(params=TSAParams(load_stiffness=300.0, load_free_contraction=-0.01))])
def test_the_compiled_coefficients_are_numpys_bit_for_bit(tr):
    pytest.importorskip("numba")
    grid = PathGrid(tr, np.r_[0.0, np.linspace(1e-6, 1.0, 700)])  # X = X_i + Δ s, s = 0 included
    for con in (TorqueConstraint(tr.limits), TensionConstraint(tr.limits)):
        got = []
        for mode in ("never", "always"):
            with compiled.using(mode):
                got.append(con.coefficients(grid))
        a, b = got
        assert a.shape == b.shape == (6, 701)
        assert np.all((np.isnan(a) & np.isnan(b)) | ((a == b) & (np.signbit(a) == np.signbit(b)))), con.name
