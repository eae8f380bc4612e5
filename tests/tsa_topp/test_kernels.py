"""The compiled samples are numpy's samples and the model's values there, bit for bit, at every
sample (not only at the worst ones a report shows: tests/tsa_topp/test_compiled.py)."""
import numpy as np
import pytest

from tsa_topp import TSAParams, TSAToppError, compiled, model, plan_phase_plane
from tsa_topp.devices import reference_transitions
from tsa_topp.piecewise import derivative, horner

from ..support.problems import N_DRAWS, min_jerk_trajectory, problem_from_unit, reference_transition

kernels = pytest.importorskip("tsa_topp.kernels")


def trajectories():
    rng = np.random.default_rng(8)
    out = [plan_phase_plane(reference_transition()),
           plan_phase_plane(reference_transition(params=TSAParams(load_stiffness=300.0, load_free_contraction=-0.01))),
           plan_phase_plane(reference_transitions()[1].transition),
           min_jerk_trajectory(reference_transition(), 0.05)]
    while len(out) < 10:
        try:
            out.append(plan_phase_plane(problem_from_unit(rng.uniform(size=N_DRAWS)).build()))
        except TSAToppError:  # a problem the planner rejects: nothing to sample
            continue
    return out


@pytest.mark.parametrize("traj", trajectories(), ids=str)
def test_every_sample_and_model_value_is_numpys(traj):
    tr, n = traj.transition, traj.breaks.size - 1
    m = max(5, int(np.ceil(20000 / n)))
    frac = np.linspace(0.0, 1.0, m)
    coeffs = [np.ascontiguousarray(derivative(traj.coeffs, k), dtype=float) for k in range(4)]
    S = np.full((8, m, n), np.nan)
    kernels.samples(tuple(coeffs[0]), traj.breaks, frac, compiled.model_constants(tr.params, tr.direction), S)
    # the numpy path's arithmetic: one piece per column
    start, end = traj.breaks[:-1], traj.breaks[1:]
    tau = np.minimum(start + frac[:, None] * (end - start), end) - start
    X, Xd, Xdd, Xddd = (np.broadcast_to(horner(c, tau), (m, n)) for c in coeffs)
    state = model.motor_state(tr.params, X, Xd, Xdd, tr.direction)
    for row, expected in enumerate((*state, None, Xd, Xddd)):
        if expected is not None:
            np.testing.assert_array_equal(S[row], np.broadcast_to(expected, (m, n)), err_msg=f"row {row}")
    np.testing.assert_array_equal(S[5], X)


def folds():
    """Rows of per-piece values with what makes a fold's order matter: NaN (first or later, either
    sign), −0 against +0, ties, infinities."""
    rng = np.random.default_rng(4)
    out = [rng.normal(size=50), np.zeros(7), -np.zeros(7), np.array([0.0, -0.0, 0.0, -0.0, 1.0, -1.0])]
    for _ in range(40):
        x = rng.choice([-1.0, 0.0, -0.0, 1.0, 2.0, np.inf, -np.inf, np.nan, -np.nan], size=int(rng.integers(1, 12)))
        out.append(np.where(rng.uniform(size=x.size) < 0.5, x, rng.normal(size=x.size)))
    for _ in range(40):  # no NaN, longer than the kernel's eight running extremes: ties and zeros
        out.append(rng.choice([-2.0, -1.0, 0.0, -0.0, 1.0, 2.0, np.inf], size=int(rng.integers(1, 40))))
    return out


@pytest.mark.parametrize("up", [True, False])
def test_the_folds_over_pieces_are_numpys_in_order(up):
    # kernels.chain against numpy's maximum / minimum applied piece after piece, and
    # kernels.first_worst against numpy's argmax / argmin (the first NaN, else the first worst)
    op = np.maximum if up else np.minimum
    for x in folds():
        for k0 in range(min(2, x.size)):
            for r in (x[0], -np.inf, np.inf, np.nan, 0.0, -0.0):
                expected = r
                for v in x[k0:]:
                    expected = op(expected, v)
                got = kernels.chain(x, k0, r, up)
                assert np.float64(got).tobytes() == np.float64(expected).tobytes(), (x, k0, r)
                # the running worst r, then the pieces from k0: numpy's argmax / argmin of them all
                worst, at = kernels.first_worst(x, k0, r, up)
                seq = np.concatenate([[r], x[k0:]])
                j = int(np.argmax(seq) if up else np.argmin(seq))
                assert at == (-1 if j == 0 else k0 + j - 1), (x, k0, r)
                assert np.float64(worst).tobytes() == np.float64(seq[j]).tobytes(), (x, k0, r)


@pytest.mark.parametrize("n", [1, 2, 7, 600])
def test_the_motion_ends_and_the_largest_jump_are_numpys(n):
    # the first piece's start and the last piece's end values and max |Ẍ| jump across the breaks,
    # for every degree, with NaN and inf among the coefficients of some draws (np.max propagates
    # the NaN)
    rng = np.random.default_rng(n)
    for draw in range(12):
        breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.1, 1.0, n))])
        c = rng.normal(size=(1 + draw % 6, n))
        if draw >= 6 and n > 1:
            c[rng.integers(0, c.shape[0]), rng.integers(0, n)] = (np.nan, np.inf, -np.inf)[draw % 3]
        c1, c2 = derivative(c, 1), derivative(c, 2)
        h = np.diff(breaks)
        Xdd_end = np.broadcast_to(horner(c2, h), (n,))
        jump = float(np.max(np.abs(c2[-1][1:] - Xdd_end[:-1]))) if n > 1 else 0.0
        expected = (c[-1, 0], c1[-1, 0], c2[-1, 0], horner(c[:, -1], h[-1]), horner(c1[:, -1], h[-1]), Xdd_end[-1],
                    jump)
        got = kernels.motion_end(tuple(c), breaks)
        assert np.array(got).tobytes() == np.array(expected, dtype=float).tobytes(), (draw, got, expected)
