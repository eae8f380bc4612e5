"""The Trajectory type: evaluation, sampling, export."""
import csv

import numpy as np
import pytest

from tsa_topp import InvalidParameterError, PlanInfo, Trajectory, model

from ..support.problems import reference_transition


def quintic(tr, tf):
    """Rest-to-rest quintic s(t) = 10τ³ − 15τ⁴ + 6τ⁵ in one piece (an independent test motion)."""
    c = np.array([6 / tf**5, -15 / tf**4, 10 / tf**3, 0.0, 0.0, 0.0])[:, None]
    return Trajectory.from_path_pieces(tr, [0.0, tf], c, PlanInfo("quintic"))


def test_derivatives_match_finite_differences():
    tr = reference_transition()
    tj = quintic(tr, 0.5)
    t, h = np.linspace(0.01, 0.49, 30), 1e-6
    X, Xd, Xdd, Xddd = tj.derivatives(t)
    np.testing.assert_allclose(Xd, (tj.derivatives(t + h)[0] - tj.derivatives(t - h)[0]) / (2 * h), rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(Xddd, (tj.derivatives(t + h)[2] - tj.derivatives(t - h)[2]) / (2 * h), rtol=1e-5, atol=1e-6)
    assert tj.derivatives([0.0])[0][0] == pytest.approx(tr.start)
    assert tj.derivatives([0.5])[0][0] == pytest.approx(tr.goal)


def test_rest_outside_the_motion():
    tj = quintic(reference_transition(), 0.5)
    X, Xd, Xdd, _ = tj.derivatives([-1.0, 2.0])
    np.testing.assert_allclose(X, [5e-3, 30e-3])
    assert np.all(Xd == 0) and np.all(Xdd == 0)


def test_model_quantities_from_the_model():
    tr = reference_transition()
    smp = quintic(tr, 0.5).evaluate(np.linspace(0, 0.5, 11))
    np.testing.assert_allclose(smp.torque, model.motor_torque(tr.params, smp.X, smp.Xd, smp.Xdd, 1.0))
    np.testing.assert_allclose(smp.power, smp.torque * smp.theta_dot)


def test_csv_export_at_1khz(tmp_path):
    tj = quintic(reference_transition(), 0.2503)
    n = tj.to_csv(tmp_path / "x.csv")
    rows = list(csv.reader(open(tmp_path / "x.csv")))
    assert rows[0] == ["t_s", "X_m", "Xd_m_s", "Xdd_m_s2", "theta_rad", "theta_dot_rad_s", "torque_Nm", "tension_N"]
    assert n == len(rows) - 1 == 252  # 0 … 251 ms, last sample past t_f at rest
    t = np.array([float(r[0]) for r in rows[1:]])
    np.testing.assert_allclose(np.diff(t), 1e-3, rtol=1e-6)
    assert float(rows[-1][1]) == pytest.approx(0.03)


def test_malformed_pieces_are_refused():
    tr = reference_transition()
    with pytest.raises(InvalidParameterError):
        Trajectory(tr, [0.0, 1.0, 0.5], np.zeros((3, 2)))
    with pytest.raises(InvalidParameterError):
        Trajectory(tr, [0.0, 1.0], np.zeros((3, 2)))


def _pieces(tr):
    """A motion of 60 cubic pieces with acceleration jumps at the breaks."""
    rng = np.random.default_rng(5)
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(1e-3, 1e-2, 60))])
    c = rng.normal(0.0, 1e-2, (4, 60))
    c[2] = 0.1 + 0.01 * rng.normal(size=60)
    c[3] = tr.start + np.linspace(0.0, 0.02, 60)
    return Trajectory(tr, breaks, c)


@pytest.mark.parametrize("min_samples, per_piece", [(20000, 5), (100, 7)])
def test_dense_samples_every_piece_from_end_to_end(min_samples, per_piece):
    tr = reference_transition()
    tj = _pieces(tr)
    smp = tj.dense(min_samples, per_piece)
    n, m = 60, max(per_piece, int(np.ceil(min_samples / 60)))
    assert smp.t.shape == (n * m,)
    t = smp.t.reshape(n, m)
    np.testing.assert_array_equal(t[:, 0], tj.breaks[:-1])  # left end of every piece ...
    np.testing.assert_allclose(t[:, -1], tj.breaks[1:], rtol=1e-15)  # ... to its right end
    # the polynomial of each piece at its own samples, evaluated piece by piece
    for k, name in enumerate(("X", "Xd", "Xdd", "Xddd")):
        ref = np.array([np.polyval(np.polyder(tj.coeffs[:, i], k), t[i] - tj.breaks[i]) for i in range(n)])
        np.testing.assert_allclose(getattr(smp, name).reshape(n, m), ref, rtol=1e-13, atol=1e-15)
    p = tr.params
    th, thd, thdd = model.motor_kinematics(p, smp.X, smp.Xd, smp.Xdd)
    np.testing.assert_array_equal(smp.theta_dot, thd)
    np.testing.assert_array_equal(smp.tension, model.tension(p, smp.X, smp.Xd, smp.Xdd, 1.0))
    np.testing.assert_allclose(smp.torque, model.torque_from_motor(p, th, thd, thdd, smp.tension, 1.0),
                               rtol=1e-12, atol=1e-15)
    np.testing.assert_array_equal(smp.power, smp.torque * smp.theta_dot)


def test_piece_ends_are_the_one_sided_values():
    tj = _pieces(reference_transition())
    for k in range(4):
        first, last = tj.piece_ends(k)
        np.testing.assert_array_equal(first, tj.derivatives(tj.breaks[:-1], piece=np.arange(60))[k])
        np.testing.assert_array_equal(last, tj.derivatives(tj.breaks[1:], piece=np.arange(60))[k])
    assert np.max(np.abs(tj.piece_ends(2)[0][1:] - tj.piece_ends(2)[1][:-1])) > 1e-3  # Ẍ jumps


@pytest.mark.parametrize("block", [1, 500, 4096, None])
def test_dense_blocks_are_dense_in_pieces(block):
    tj = _pieces(reference_transition())
    full = tj.dense(3000)
    blocks = list(tj.dense_blocks(3000, block=block))
    m = 50  # ceil(3000 / 60) samples per piece
    assert len(blocks) == (1 if block is None else -(-60 // max(1, block // m)))
    assert all(b.t.shape[1] == m for b in blocks)
    fields = {"t": lambda b: b.t, "X": lambda b: b.X, "Xd": lambda b: b.Xd, "Xdd": lambda b: b.Xdd,
              "Xddd": lambda b: b.Xddd, "torque": lambda b: b.state.torque, "tension": lambda b: b.state.tension,
              "theta_dot": lambda b: b.state.theta_dot, "theta_ddot": lambda b: b.state.theta_ddot}
    for name, get in fields.items():
        joined = np.concatenate([np.broadcast_to(get(b), b.t.shape).ravel() for b in blocks])
        np.testing.assert_array_equal(joined, getattr(full, name))
