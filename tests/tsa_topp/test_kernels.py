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
    kernels.samples(*(tuple(c) for c in coeffs), traj.breaks, frac, compiled.model_constants(tr.params, tr.direction), S)
    # the numpy path's arithmetic: one piece per column
    start, end = traj.breaks[:-1], traj.breaks[1:]
    tau = np.minimum(start + frac[:, None] * (end - start), end) - start
    X, Xd, Xdd, Xddd = (np.broadcast_to(horner(c, tau), (m, n)) for c in coeffs)
    state = model.motor_state(tr.params, X, Xd, Xdd, tr.direction)
    for row, expected in enumerate((*state, None, Xd, Xddd)):
        if expected is not None:
            np.testing.assert_array_equal(S[row], np.broadcast_to(expected, (m, n)), err_msg=f"row {row}")
    np.testing.assert_array_equal(S[5], X)
