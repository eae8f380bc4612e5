"""Benchmark of the two references every planner leans on (issue 14): the phase-plane t_f* and the
exact verifier, at their defaults.

For each move, the median wall time over ``--repeats`` runs (after one untimed warm-up call) of

* ``profile`` — ``phase_plane_profile(tr)`` (K = ``DEFAULT_GRIDPOINTS`` = 2000 intervals);
* ``plan``    — ``plan_phase_plane(tr)`` (profile, trajectory, verify-driven back-off);
* ``verify``  — ``verify(plan)`` (``min_samples`` = 20000);

with the t_f of the profile and of the plan. ``--breakdown`` adds where verify's time goes on the
reference move: its parts, the model evaluation alone (E2–E10 on every sample, one pass:
``model.motor_state``), a floor for comparison (as many chained numpy multiplications on arrays of
the same size as the model has operations) and the minor page faults per call.
``--baseline REV`` runs the same measurement on the
``tsa_topp`` package of a git revision (extracted with ``git archive`` into a temporary directory,
measured in its own process) and prints both side by side with the relative change of t_f: the
accuracy check of a speed-up. The two sides run one after the other and share the machine with
whatever else runs: read medians, and rerun on a quiet machine before trusting small differences.

``--clock cpu`` times CPU time of the process instead of wall time, for a machine whose cores other
jobs compete for (it still shares caches and memory bandwidth with them).

Both sides are measured with ``TSA_TOPP_COMPILED=always`` (:mod:`tsa_topp.compiled`: verify's
dense pass compiled from the first call, the steady state of a process that verifies many plans;
the default ``auto`` starts it after 10M samples); the ``verify path`` column says which path ran.
``--jit`` times a process's first compiled verification and phase-plane plan, cold (numba compiles
the kernels into an empty cache directory) and warm (it loads them from there), with numba's import
apart.

Run:  .venv/bin/python benchmarks/bench_references.py [--repeats 41] [--quick] [--baseline main]
      [--breakdown] [--jit] [--clock wall|cpu]
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tarfile
import tempfile
import time
from io import BytesIO
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

#: (label, start [m], goal [m], limits overrides) — the spec's reference move first.
MOVES = (
    ("5 -> 30 mm", 5e-3, 30e-3, {}),
    ("30 -> 5 mm", 30e-3, 5e-3, {}),
    ("0.11 -> 36 mm", 0.11e-3, 36e-3, {}),
    ("45 -> 1 mm", 45e-3, 1e-3, {}),
    ("5 -> 30 mm tight", 5e-3, 30e-3, dict(max_torque=25e-3, max_speed=600.0, min_tension=8.0)),
)


CLOCKS = {"wall": time.perf_counter, "cpu": time.process_time}


def measure(repeats: int, clock: str) -> dict:
    """Medians [s] and t_f [s] per move for the ``tsa_topp`` first on ``sys.path``."""
    sys.path.insert(0, str(HERE))
    from timing import timed_median

    tick = CLOCKS[clock]

    from tsa_topp import Limits, Transition, phase_plane_profile, plan_phase_plane, verify

    try:
        from tsa_topp import compiled
    except ImportError:  # a revision before the compiled pass
        compiled = None
    out = {}
    for label, start, goal, lim in MOVES:
        tr = Transition(start, goal, limits=Limits(**lim))
        plan = plan_phase_plane(tr)  # warm-up: imports, caches
        verify(plan)
        t_prof, prof = timed_median(lambda: phase_plane_profile(tr), repeats, tick)
        t_plan, plan = timed_median(lambda: plan_phase_plane(tr), repeats, tick)
        t_ver, report = timed_median(lambda: verify(plan), repeats, tick)
        out[label] = dict(profile=t_prof, plan=t_plan, verify=t_ver, tf_profile=prof.duration,
                          tf_plan=plan.duration, n_samples=report.n_samples, rounds=plan.info.rounds,
                          path="numpy" if compiled is None or compiled.status().compiled_scans == 0 else "compiled")
    return out


def breakdown(repeats: int, clock: str) -> None:
    """Where :func:`verify`'s time goes on the reference move (medians on ``clock``)."""
    import numpy as np

    sys.path.insert(0, str(HERE))
    from timing import median_time

    from tsa_topp import Transition, compiled, model, plan_phase_plane, verify

    tr = Transition(5e-3, 30e-3)
    traj = plan_phase_plane(tr)
    smp = traj.dense(20000)
    X, Xd, Xdd = smp.X.copy(), smp.Xd.copy(), smp.Xdd.copy()
    # operations of model.motor_state on arrays (E2, E3, E5, E6, E7, E8, E9), counted by hand
    model_ops = 49

    def chain():
        y = X
        for _ in range(model_ops):
            y = y * Xd
        return y

    n = traj.breaks.size - 1
    m = max(5, int(np.ceil(20000 / n)))
    frac, lim = np.linspace(0.0, 1.0, m), tr.limits
    judged = [("torque", "torque", True, lim.max_torque), ("speed", "theta_dot", True, lim.max_speed),
              ("tension", "tension", False, lim.min_tension)]

    def numpy_verify():
        with compiled.using("never"):
            return verify(traj)

    def compiled_verify():
        with compiled.using("always"):
            return verify(traj)

    def scan():
        with compiled.using("always"):
            return compiled.scan_dense(tr.params, tr.direction, traj.breaks, traj.coeffs, frac, max(1, 4096 // m), judged)

    parts = {
        "verify, compiled": compiled_verify,
        "compiled.scan_dense alone": scan,
        "verify, numpy path": numpy_verify,
        "Trajectory.dense (samples + model)": lambda: traj.dense(20000),
        "model.motor_state alone": lambda: model.motor_state(tr.params, X, Xd, Xdd, tr.direction),
        f"floor: {model_ops} chained multiplies": chain,
        "piece_ends (boundary, jumps)": lambda: [traj.piece_ends(k) for k in range(3)],
    }
    print(f"\nverify breakdown, 5 -> 30 mm, {smp.t.size} samples, medians of {repeats} runs ({clock} time):")
    for name, fn in parts.items():
        fn()
        before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt
        t = median_time(fn, repeats, CLOCKS[clock])
        faults = (resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before) / repeats
        print(f"  {name:38s} {t * 1e3:7.3f} ms  {faults:6.0f} minor page faults per call")


JIT_PROBE = """
import time
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
from tsa_topp import Transition, compiled, plan_phase_plane, verify
tr = Transition(5e-3, 30e-3)
with compiled.using("never"):
    plan = plan_phase_plane(tr)
out = [t1 - t0]
with compiled.using("always"):
    for step in (lambda: verify(plan), lambda: plan_phase_plane(tr)):
        w, c = time.perf_counter(), time.process_time()
        step()
        out += [time.perf_counter() - w, time.process_time() - c]
print(*out)
"""


def jit_times() -> None:
    """A process's first compiled verify and then its first compiled phase-plane plan (the
    reachability kernels), cold (an empty numba cache) and warm (from the cache)."""
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=f"{ROOT}{os.pathsep}{os.environ.get('PYTHONPATH', '')}")
        print("\na process's first compiled call [s wall / s cpu] (import numba apart):")
        for label in ("cold: compiles into an empty cache", "warm: loads the cache", "warm again"):
            out = subprocess.run([sys.executable, "-c", JIT_PROBE], env=env, capture_output=True, text=True, check=True)
            imp, vw, vc, pw, pc = map(float, out.stdout.split())
            print(f"  {label:36s} verify {vw:5.2f} / {vc:5.2f}, then plan_phase_plane {pw:5.2f} / {pc:5.2f}"
                  f"   (import numba {imp:.2f})")


def run_side(pythonpath: Path, repeats: int, clock: str, **env_extra: str) -> dict:
    """:func:`measure` in a fresh process with ``pythonpath`` first on the path."""
    env = dict(os.environ, PYTHONPATH=f"{pythonpath}{os.pathsep}{os.environ.get('PYTHONPATH', '')}", **env_extra)
    res = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--measure-json", "--repeats", str(repeats),
                          "--clock", clock], env=env, capture_output=True, text=True, check=True)
    return json.loads(res.stdout)


def extract(rev: str, into: Path) -> None:
    """The ``tsa_topp`` package of git revision ``rev`` under ``into``."""
    blob = subprocess.run(["git", "-C", str(ROOT), "archive", rev, "tsa_topp"], capture_output=True, check=True).stdout
    with tarfile.open(fileobj=BytesIO(blob)) as tar:
        tar.extractall(into, filter="data")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=41)
    ap.add_argument("--quick", action="store_true", help="11 repeats")
    ap.add_argument("--baseline", metavar="REV", help="also measure the tsa_topp of this git revision")
    ap.add_argument("--breakdown", action="store_true", help="where verify's time goes (this tree)")
    ap.add_argument("--jit", action="store_true", help="a process's first compiled verify and plan, cold and warm")
    ap.add_argument("--clock", choices=sorted(CLOCKS), default="wall",
                    help="wall time (default) or CPU time of the process (robust to a busy machine)")
    ap.add_argument("--measure-json", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.quick:
        args.repeats = 11
    if args.measure_json:
        print(json.dumps(measure(args.repeats, args.clock)))
        return 0

    sides = {}
    if args.baseline:
        with tempfile.TemporaryDirectory() as tmp:
            extract(args.baseline, Path(tmp))
            # the same mode on both sides (a revision before the compiled pass ignores it)
            sides[args.baseline] = run_side(Path(tmp), args.repeats, args.clock, TSA_TOPP_COMPILED="always")
    sides["this tree"] = run_side(ROOT, args.repeats, args.clock, TSA_TOPP_COMPILED="always")

    ms = 1e3
    print(f"medians of {args.repeats} runs [ms, {args.clock} time, load average {os.getloadavg()[0]:.1f}]; "
          f"targets: profile and plan <= 5 ms, verify <= 0.5 ms")
    head = (f"{'move':18s} {'side':>10s} {'profile':>8s} {'plan':>8s} {'verify':>8s} {'rounds':>6s} {'t_f profile [s]':>17s} "
            f"{'t_f plan [s]':>15s} {'verify path':>11s}")
    print(head)
    print("-" * len(head))
    base = sides.get(args.baseline) if args.baseline else None
    for label, *_ in MOVES:
        for name, res in sides.items():
            r = res[label]
            print(f"{label:18s} {name[:10]:>10s} {r['profile'] * ms:8.2f} {r['plan'] * ms:8.2f} {r['verify'] * ms:8.3f} "
                  f"{r['rounds']:6d} {r['tf_profile']:17.12f} {r['tf_plan']:15.12f} {r.get('path', 'numpy'):>11s}")
        if base is not None:
            b, a = base[label], sides["this tree"][label]
            print(f"{'':18s} {'speed-up':>10s} {b['profile'] / a['profile']:7.1f}x {b['plan'] / a['plan']:7.1f}x "
                  f"{b['verify'] / a['verify']:7.1f}x {'':6s} {a['tf_profile'] / b['tf_profile'] - 1:+17.2e} "
                  f"{a['tf_plan'] / b['tf_plan'] - 1:+15.2e}")
    if args.breakdown:
        breakdown(args.repeats, args.clock)
    if args.jit:
        jit_times()
    return 0


if __name__ == "__main__":
    sys.exit(main())
