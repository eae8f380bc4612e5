"""How much worse than reported a plan can be between verify's samples (docs/model.md §4).

    python benchmarks/verify_sampling.py [planners, comma-separated] [random problems] [seed]
    (default: phase-plane,toppra,ruckig 60 7)

Plans the reference cases and the random problems of tests/support/problems.py (those a Transition
accepts) with each planner and prints, per planner and constraint, the largest
``VerificationReport.sampling_error`` and the largest ``violation + sampling_error``, in units of
the tolerance (1e-6). Not a timing: a measurement of the verifier's sampling.
"""
from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from tests.support.problems import random_problems, reference_cases  # noqa: E402
from tsa_topp import TSAToppError, verify  # noqa: E402
from tsa_topp.analysis import registry  # noqa: E402


def main(argv: list[str]) -> None:
    names = (argv[0] if argv else "phase-plane,toppra,ruckig").split(",")
    n = int(argv[1]) if len(argv) > 1 else 60
    seed = int(argv[2]) if len(argv) > 2 else 7
    transitions = list(reference_cases().values())
    for problem in random_problems(n, seed):
        try:
            transitions.append(problem.build())
        except TSAToppError:
            pass
    found = {name: {k: [] for k in ("torque", "speed", "tension")} for name in names}
    for tr in transitions:
        for name in names:
            try:
                report = verify(registry.plan(tr, name))
            except TSAToppError:
                continue
            for k, check in report.checks.items():
                found[name][k].append((report.sampling_error[k], check.violation))
    tol = 1e-6
    print(f"{len(transitions)} moves; values in units of tol = {tol:g}")
    for name in names:
        for k, rows in found[name].items():
            v = np.array(rows)
            print(f"{name:12s} {k:8s} plans {len(v):3d}  max sampling_error {v[:, 0].max() / tol:8.3g}  "
                  f"max violation + sampling_error {(v[:, 1] + v[:, 0]).max() / tol:8.3g}")


if __name__ == "__main__":
    main(sys.argv[1:])
