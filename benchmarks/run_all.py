"""Run every benchmark script in turn (``make bench``); ``--quick`` passes the reduced sizes on.

Each script prints its own table (medians of repeated runs, planners side by side in one process);
run them one at a time on a quiet machine, since the timings share the cores.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SCRIPTS = ("bench_references.py", "bench_toppra.py", "bench_ocp.py", "bench_ruckig.py", "bench_sim.py", "bench_pair.py", "bench_online.py",
           "bench_export_c.py", "bench_identify.py", "bench_sweep.py")
QUICK_OK = {"bench_references.py", "bench_toppra.py", "bench_ocp.py", "bench_ruckig.py", "bench_pair.py", "bench_online.py", "bench_export_c.py",
            "bench_identify.py", "bench_sweep.py"}


def main(argv: list[str]) -> int:
    quick = "--quick" in argv
    worst = 0
    for name in SCRIPTS:
        print(f"\n===== {name} =====", flush=True)
        cmd = [sys.executable, str(HERE / name)] + (["--quick"] if quick and name in QUICK_OK else [])
        worst = max(worst, subprocess.call(cmd))
    return worst


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
