"""The pair model (E20–E22) is the single device's model per string plus the joint: checked against
tsa_topp.model and on CasADi symbols."""
import casadi as ca
import numpy as np
import pytest

from tsa_topp import TSAParams, model
from tsa_topp.pair import PairParams
from tsa_topp.pair.model import motor_torques, string_motion, string_torque, tension_difference

RNG = np.random.default_rng(4)


def test_geometry_e20():
    pp = PairParams()
    q = RNG.uniform(-1, 1, 50)
    X1, X2 = (string_motion(pp, i, q, 0.0, 0.0)[0] for i in (1, 2))
    assert np.allclose(X1 + X2, 2 * pp.rest_contraction) and np.allclose(X1 - X2, 2 * pp.pulley_radius * q)
    X, Xd, Xdd = string_motion(pp, 2, q, 3.0, -40.0)
    assert np.allclose(X, X2) and Xd == pytest.approx(-3.0 * pp.pulley_radius) and Xdd == pytest.approx(40.0 * 12.5e-3)


def test_string_torque_is_e7_with_the_strings_own_tension():
    # with the tension E8 would give, E21 is the single device's inverse dynamics E7–E8
    p = TSAParams()
    X, Xd, Xdd = RNG.uniform(1e-3, 45e-3, 40), RNG.uniform(-0.3, 0.3, 40), RNG.uniform(-20, 20, 40)
    for d in (1.0, -1.0):
        T = model.tension(p, X, Xd, Xdd, d)
        assert np.allclose(string_torque(p, X, Xd, Xdd, T, d), model.motor_torque(p, X, Xd, Xdd, d), rtol=1e-12)


def test_joint_equation_e22_balances_the_tensions():
    pp = PairParams(gravity_torque=0.3)
    q, qd, qdd = 0.4, 2.0, -150.0
    dT = tension_difference(pp, q, qd, qdd, 1.0)
    lhs = pp.joint_inertia * qdd + pp.joint_viscous * qd + 0.3 * np.sin(q) + pp.joint_coulomb
    assert pp.pulley_radius * dT == pytest.approx(lhs, rel=1e-14)
    tau1, tau2, T1 = motor_torques(pp, q, qd, qdd, 7.0, 1.0)
    assert T1 == pytest.approx(7.0 + dT)
    # friction signs of §6.1: motor 1 twists (θ̇₁ > 0), motor 2 untwists (θ̇₂ < 0) when q grows
    X1, X1d, X1dd = string_motion(pp, 1, q, qd, qdd)
    assert tau1 == pytest.approx(string_torque(pp.tsa_1, X1, X1d, X1dd, T1, 1.0))
    X2, X2d, X2dd = string_motion(pp, 2, q, qd, qdd)
    assert tau2 == pytest.approx(string_torque(pp.tsa_2, X2, X2d, X2dd, 7.0, -1.0))


def test_the_same_functions_evaluate_on_casadi_symbols():
    pp = PairParams(tsa_2=TSAParams(length=0.15))
    x = ca.SX.sym("x", 4)
    f = ca.Function("f", [x], list(motor_torques(pp, x[0], x[1], x[2], x[3], -1.0)))
    for q, qd, qdd, T2 in RNG.uniform([-1, -5, -300, 5], [1, 0, 300, 40], (10, 4)):
        num = motor_torques(pp, q, qd, qdd, T2, -1.0)
        assert np.allclose([float(v) for v in f([q, qd, qdd, T2])], num, rtol=1e-12)
