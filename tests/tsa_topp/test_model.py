"""The model against finite differences, its motor-variable form and its CasADi evaluation."""
import casadi as ca
import numpy as np
import pytest

from tsa_topp import TSAParams, model

P = TSAParams()
X = np.linspace(1e-3, 0.3 * P.length, 25)


def test_e2_round_trip():
    np.testing.assert_allclose(model.x_of_theta(P, model.theta_of_x(P, X)), X, rtol=1e-12)


def test_jacobian_is_dx_dtheta():
    th, h = model.theta_of_x(P, X), 1e-3
    fd = (model.x_of_theta(P, th + h) - model.x_of_theta(P, th - h)) / (2 * h)
    np.testing.assert_allclose(model.jacobian(P, X), fd, rtol=1e-7)


def test_jacobian_dx_is_dj_dx():
    h = 1e-7
    fd = (model.jacobian(P, X + h) - model.jacobian(P, X - h)) / (2 * h)
    np.testing.assert_allclose(model.jacobian_dx(P, X), fd, rtol=1e-6)


def test_compliance_derivative_e9_matches_e10():
    th, h = model.theta_of_x(P, X), 1e-4
    fd = (model.compliance(P, th + h) - model.compliance(P, th - h)) / (2 * h)
    np.testing.assert_allclose(model.compliance_dtheta(P, th), fd, rtol=1e-7)


def test_compliance_of_straight_string_is_axial():
    assert model.compliance(P, 0.0) == pytest.approx(P.length / P.k_axial, rel=1e-14)


def test_inverse_dynamics_equals_e7_in_motor_variables():
    # a smooth motion X(t); θ̇, θ̈ by finite differences of θ(X(t)), independent of E6
    t, h = np.linspace(0.05, 0.95, 19), 1e-5

    def Xt(t):
        return 0.02 + 0.01 * np.sin(3 * t) + 0.004 * t**2

    Xd = (Xt(t + h) - Xt(t - h)) / (2 * h)
    Xdd = (Xt(t + h) - 2 * Xt(t) + Xt(t - h)) / h**2
    th = lambda tt: model.theta_of_x(P, Xt(tt))  # noqa: E731
    thd = (th(t + h) - th(t - h)) / (2 * h)
    thdd = (th(t + h) - 2 * th(t) + th(t - h)) / h**2
    for direction in (1.0, -1.0):
        T = model.tension(P, Xt(t), Xd, Xdd, direction)
        ref = model.torque_from_motor(P, th(t), thd, thdd, T, direction)
        got = model.motor_torque(P, Xt(t), Xd, Xdd, direction)
        np.testing.assert_allclose(got, ref, rtol=1e-4, atol=1e-7)


def test_e6_kinematics_against_finite_differences():
    x0, v, a, h = 0.02, 0.3, 2.0, 1e-5
    Xt = lambda t: x0 + v * t + 0.5 * a * t**2  # noqa: E731
    th = lambda t: model.theta_of_x(P, Xt(t))  # noqa: E731
    _, thd, thdd = model.motor_kinematics(P, x0, v, a)
    assert thd == pytest.approx((th(h) - th(-h)) / (2 * h), rel=1e-8)
    assert thdd == pytest.approx((th(h) - 2 * th(0.0) + th(-h)) / h**2, rel=1e-4)


@pytest.mark.parametrize("name", ["jacobian", "jacobian_dx", "theta_of_x"])
def test_numpy_and_casadi_agree_on_kinematics(name):
    x = ca.SX.sym("x")
    f = ca.Function("f", [x], [getattr(model, name)(P, x)])
    got = np.array([float(f(xi)) for xi in X])
    np.testing.assert_allclose(got, getattr(model, name)(P, X), rtol=1e-12)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_numpy_and_casadi_agree_on_dynamics(direction):
    x, v, a = ca.SX.sym("x"), ca.SX.sym("v"), ca.SX.sym("a")
    f = ca.Function("f", [x, v, a], [model.motor_torque(P, x, v, a, direction),
                                     model.tension(P, x, v, a, direction),
                                     model.motor_power(P, x, v, a, direction)])
    rng = np.random.default_rng(1)
    for _ in range(20):
        xi, vi, ai = rng.uniform(1e-3, 0.05), rng.uniform(-0.4, 0.4), rng.uniform(-8, 8)
        tau, T, pw = (float(o) for o in f(xi, vi, ai))
        assert tau == pytest.approx(model.motor_torque(P, xi, vi, ai, direction), rel=1e-12, abs=1e-15)
        assert T == pytest.approx(model.tension(P, xi, vi, ai, direction), rel=1e-12)
        assert pw == pytest.approx(model.motor_power(P, xi, vi, ai, direction), rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_motor_state_is_e2_e6_e7_e8(direction):
    # the one-pass evaluation the verifier uses, against the quantities one by one (E7 through
    # the motor-variable form, whose J comes from X(θ): an independent path)
    rng = np.random.default_rng(2)
    x, v, a = rng.uniform(1e-3, 0.05, 50), rng.uniform(-0.4, 0.4, 50), rng.uniform(-8, 8, 50)
    st = model.motor_state(P, x, v, a, direction)
    th, thd, thdd = model.motor_kinematics(P, x, v, a)
    np.testing.assert_array_equal(st.theta, model.theta_of_x(P, x))
    np.testing.assert_array_equal(st.theta_dot, thd)
    np.testing.assert_array_equal(st.theta_ddot, thdd)
    np.testing.assert_array_equal(st.tension, model.tension(P, x, v, a, direction))
    np.testing.assert_allclose(st.torque, model.torque_from_motor(P, th, thd, thdd, st.tension, direction),
                               rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("start, goal, tf", [(5e-3, 30e-3, 0.2), (40e-3, 8e-3, 0.25)], ids=["up", "down"])
def test_e7_motor_work_is_the_energy_balance_along_a_moving_trajectory(start, goal, tf):
    # Work of the motor ∫ τ θ̇ dt (τ = model.motor_torque, the verifier's inverse dynamics) against
    # an energy account written here from the physics, at every time of a rest-to-rest quintic:
    #   motor kinetic ½ I θ̇² + payload kinetic ½ m Ẋ² + potential m g X
    #   + dissipation ∫ (b_θ θ̇² + τ_c |θ̇| + b_X Ẋ² + F_c |Ẋ|) dt
    #   + work on the string's compliance ∫ ½ T² dC/dt dt (E7's ½ ∂C/∂θ T² θ̇ term)
    # with θ̇ and dC/dt by finite differences of θ(X(t)) and C(θ(t)) (E2, E10 only) and the tension
    # T = m Ẍ + b_X Ẋ + m g + F_c written out here (Newton on the payload), not model.tension.
    d = 1.0 if goal > start else -1.0
    t, h = np.linspace(0.0, tf, 40001), 1e-6

    def X_of(tt):
        s = np.clip(tt / tf, 0.0, 1.0)
        return start + (goal - start) * (10 * s**3 - 15 * s**4 + 6 * s**5)

    X = X_of(t)
    Xd = (X_of(t + h) - X_of(t - h)) / (2 * h)
    Xdd = (X_of(t + h) - 2 * X + X_of(t - h)) / h**2
    th = lambda tt: model.theta_of_x(P, X_of(tt))  # noqa: E731
    thd = (th(t + h) - th(t - h)) / (2 * h)
    Cd = (model.compliance(P, th(t + h)) - model.compliance(P, th(t - h))) / (2 * h)
    T = P.mass * Xdd + P.payload_viscous * Xd + P.mass * P.gravity + P.payload_coulomb * d
    tau = model.motor_torque(P, X, Xd, Xdd, d)

    def cumulative(f):  # trapezoid from 0 to each t
        return np.concatenate([[0.0], np.cumsum(0.5 * (f[1:] + f[:-1]) * np.diff(t))])

    work = cumulative(tau * thd)
    stored = 0.5 * P.inertia * thd**2 + 0.5 * P.mass * Xd**2 + P.mass * P.gravity * (X - start)
    dissipated = cumulative(P.motor_viscous * thd**2 + P.motor_coulomb * np.abs(thd)
                            + P.payload_viscous * Xd**2 + P.payload_coulomb * np.abs(Xd))
    compliance_work = cumulative(0.5 * T**2 * Cd)
    account = stored + dissipated + compliance_work
    # every term of the account is large against the tolerance (so that dropping or flipping any
    # term of E7 or E8 breaks the balance): smallest is the compliance work
    scale = np.max(np.abs(work))
    assert min(np.max(np.abs(compliance_work)), np.max(0.5 * P.inertia * thd**2),
               np.max(cumulative(P.motor_coulomb * np.abs(thd)))) > 1e-3 * scale
    np.testing.assert_allclose(work, account, rtol=0, atol=1e-6 * scale)


@pytest.mark.parametrize("L", [TSAParams().length, 0.0371, 1.9])
def test_the_helix_on_floats_is_the_models_bit_for_bit(L):
    xs = np.concatenate([np.linspace(0.0, 2.0 * L, 4001), np.geomspace(1e-12, L, 500)]).tolist()
    for x in xs:
        twist, axial = model.helix_on_floats(L, 2.0 * L, x)
        ref = model.helix_on(L, 2.0 * L, x)
        assert type(twist) is float and (twist, axial) == (float(ref[0]), float(ref[1])), x
