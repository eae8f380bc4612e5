"""The verifier's compiled pass gives its numpy path's report bit for bit."""
import math
import struct
import sys
from dataclasses import fields, replace

import numpy as np
import pytest

from tsa_topp import (InvalidParameterError, Limits, MissingDependencyError, TSAParams, TSAToppError, Trajectory,
                      compiled, plan_phase_plane, verify)
from tsa_topp.devices import SpringReturnParams, SpringReturnTransition, reference_transitions

from ..support.problems import (LOOSE, N_DRAWS, TIGHT, min_jerk_trajectory, problem_from_unit, reference_transition,
                                spread_transitions)

pytest.importorskip("numba")


def bits(value):
    """A report's value with every float replaced by its 64 bits (NaN equal to NaN, −0 not 0)."""
    if isinstance(value, (float, np.floating)):
        return struct.pack("<d", float(value))
    if isinstance(value, dict):
        return {k: bits(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return type(value)(bits(v) for v in value)
    if hasattr(value, "__dataclass_fields__"):
        return {f.name: bits(getattr(value, f.name)) for f in fields(value)}
    return value


def both(trajectory, transition=None, **kw):
    """The report of each path, and how many scans the kernel ran for the compiled one."""
    with compiled.using("never"), np.errstate(invalid="ignore", divide="ignore"):
        ref = verify(trajectory, transition, **kw)
    before = compiled.status().compiled_scans
    with compiled.using("always"), np.errstate(invalid="ignore", divide="ignore"):
        fast = verify(trajectory, transition, **kw)
    return ref, fast, compiled.status().compiled_scans - before


def random_pieces(tr, rng, n, degree, scale):
    """``n`` pieces of random polynomials of ``degree`` around the move (neither monotone nor at
    rest; large ``scale`` leaves X ≥ 0 and the model there gives NaN)."""
    breaks = np.concatenate([[0.0], np.cumsum(rng.uniform(0.2, 1.0, n))]) * (0.2 / n)
    c = rng.normal(size=(degree + 1, n)) * scale
    c[-1] = np.linspace(tr.start, tr.goal, n) + c[-1] * 1e-3
    return Trajectory(tr, breaks, c)


def cases():
    """≥ 50 (label, trajectory, transition or None, verify options)."""
    rng = np.random.default_rng(23)
    out = []
    # phase-plane plans of varied moves: ends near 0 and near 0.3 L, short strokes, perturbed
    # strings, random limits, both directions
    while len(out) < 60:
        problem = problem_from_unit(rng.uniform(size=N_DRAWS))
        try:
            out.append((f"plan {problem.label}", plan_phase_plane(problem.build()), None, {}))
        except TSAToppError:  # a problem a planner rejects: nothing to judge
            continue
    for tr in spread_transitions(6, TIGHT, seed=5) + spread_transitions(4, LOOSE, seed=6):
        out.append((f"plan {tr.start:.4f}->{tr.goal:.4f}", plan_phase_plane(tr), None, {}))
    # the single device with a load spring
    sprung = TSAParams(load_stiffness=300.0, load_free_contraction=-10e-3)
    for limits in (Limits(), LOOSE):
        tr = reference_transition(limits, sprung)
        out.append(("plan, load spring", plan_phase_plane(tr), None, {}))
    # the spring-return device (verify judges its equivalent single TSA)
    stiff = SpringReturnParams(spring_rate=0.15)
    for leg in reference_transitions() + (SpringReturnTransition(0.3, 1.2, stiff),
                                          SpringReturnTransition(1.2, -0.3, stiff)):
        out.append(("plan, spring return", plan_phase_plane(leg.transition), None, {}))
    # quintics from far too fast (every bound broken) to slow, and a plan judged against another
    # device and other limits than its own
    tr = reference_transition()
    for duration in (0.03, 0.08, 0.2, 1.0):
        for t in (tr, reference_transition(params=sprung)):
            out.append((f"quintic {duration} s", min_jerk_trajectory(t, duration), None, {}))
    plan = plan_phase_plane(tr)
    heavier = replace(TSAParams(), mass=2.5, payload_coulomb=3.0)
    out.append(("judged on another device", plan, reference_transition(TIGHT, heavier), {}))
    # densities: 5 samples a piece, the default, ten times denser (the blocks of 4096 samples
    # then hold 1 to 409 pieces, or part of one)
    for min_samples in (1, 3000, 200000):
        out.append((f"min_samples {min_samples}", plan, None, dict(min_samples=min_samples)))
    # random polynomials of every degree, over one to several blocks, some leaving X > 0 (NaN)
    for degree, n, scale in ((0, 3, 1.0), (1, 600, 0.05), (2, 900, 1.0), (3, 2500, 20.0), (4, 40, 1e3),
                             (5, 7, 1e4), (3, 1, 1e2), (3, 5000, 1e-3)):
        out.append((f"random degree {degree}", random_pieces(tr, rng, n, degree, scale), None, {}))
    # ties (constant speed: every tension sample is equal) and X crossing 0 (NaN from there on)
    n, v = 600, 0.05
    breaks = np.linspace(0.0, 0.4, n + 1)
    out.append(("ties", Trajectory(tr, breaks, np.vstack([np.full(n, v), tr.start + v * breaks[:-1]])), None, {}))
    out.append(("past X = 0", Trajectory(tr, [0.0, 0.1, 0.2], [[-0.1, -0.1], [tr.start, tr.start - 0.01]]), None, {}))
    # the same over blocks of 819 pieces (5 samples a piece) the kernel takes in two passes of
    # its pieces: ties and NaN carried from one pass to the next
    out.append(("ties, 2 passes a block", Trajectory(tr, breaks, np.vstack([np.full(n, v), tr.start + v * breaks[:-1]])),
                None, dict(min_samples=1)))
    n = 1500
    breaks = np.linspace(0.0, 0.2, n + 1)
    out.append(("past X = 0, 2 passes a block", Trajectory(tr, breaks, np.vstack([np.full(n, -0.05),
                                                                                tr.start - 0.05 * breaks[:-1]])),
                None, dict(min_samples=1)))
    return out


CASES = cases()


def test_there_are_enough_varied_cases():
    assert len(CASES) >= 50
    assert sum(label.startswith("plan") for label, *_ in CASES) >= 40


@pytest.mark.parametrize("label, trajectory, transition, kw", CASES, ids=[c[0] for c in CASES])
def test_the_compiled_report_is_the_numpy_report_bit_for_bit(label, trajectory, transition, kw):
    ref, fast, scans = both(trajectory, transition, **kw)
    assert scans == 1  # the kernel did judge it
    assert bits(fast) == bits(ref), (label, fast.summary(), ref.summary())


def test_nan_and_ties_reach_the_report_as_the_numpy_path_has_them():
    # not vacuous: the NaN case does give NaN ratios, the ties a first sample at t = 0
    by_label = {label: (traj, tr, kw) for label, traj, tr, kw in CASES}
    _, fast, _ = both(by_label["past X = 0"][0])
    assert math.isnan(fast.checks["torque"].ratio) and not fast.feasible
    _, fast, _ = both(by_label["ties"][0])
    assert fast.checks["tension"].t_worst == 0.0


def test_the_mode_is_chosen_by_the_environment_or_using(monkeypatch):
    monkeypatch.setenv(compiled.ENV, "sometimes")
    with pytest.raises(InvalidParameterError, match="TSA_TOPP_COMPILED = 'sometimes' must be one of auto"):
        compiled.mode()
    with pytest.raises(InvalidParameterError, match="compiled mode = 'fast'"):
        with compiled.using("fast"):
            pass
    monkeypatch.setenv(compiled.ENV, "Never")
    assert compiled.mode() == "never"
    with compiled.using("always"):
        assert compiled.mode() == "always"
    plan = CASES[0][1]
    before = compiled.status().compiled_scans
    verify(plan)
    assert compiled.status().compiled_scans == before


@pytest.fixture
def fresh():
    """The compiled module's state of a fresh process, for this test only."""
    compiled.reset()
    yield
    compiled.reset()


def test_auto_leaves_the_first_samples_of_a_process_to_numpy(monkeypatch, fresh):
    monkeypatch.delenv(compiled.ENV, raising=False)
    plan = CASES[0][1]
    n = verify(plan).n_samples
    monkeypatch.setattr(compiled, "START_SAMPLES", 2 * n)
    verify(plan)
    assert compiled.status() == compiled.Status("auto", False, 2 * n, 0)
    verify(plan)  # the first two took numpy (the threshold is reached), this one the kernel
    assert compiled.status().compiled_scans == 1 and compiled.status().loaded


def test_always_without_numba_is_a_typed_error(monkeypatch, fresh):
    monkeypatch.setitem(sys.modules, "tsa_topp.kernels", None)  # as if numba were not installed
    monkeypatch.setenv(compiled.ENV, "always")
    with pytest.raises(MissingDependencyError, match="TSA_TOPP_COMPILED = always needs the numba package"):
        verify(CASES[0][1])
    monkeypatch.setenv(compiled.ENV, "auto")
    monkeypatch.setattr(compiled, "START_SAMPLES", 0)
    assert verify(CASES[0][1]).feasible  # auto falls back to numpy
    assert not compiled.status().loaded
