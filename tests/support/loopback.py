"""A Dask cluster on 127.0.0.1 for the tests and the benchmark: ``dask scheduler`` and ``dask worker``
processes, each in its own process group, under ``timeout`` (when coreutils has it), the scheduler
with an idle timeout and every worker with a death timeout, so none outlives its user.

    with LoopbackCluster(tmp_dir, workers=2) as c:
        run_tasks(fn, tasks, scheduler=c.address)
"""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: nothing started here lives longer [s]
LIFETIME_S = 600


class LoopbackCluster:
    """A scheduler on 127.0.0.1 and ``workers`` workers (one thread each), in ``where`` (logs, scheduler file)."""

    def __init__(self, where: Path, workers: int = 0, lifetime_s: float = LIFETIME_S):
        import distributed

        self.lifetime_s = lifetime_s
        self.where = where
        self.env = {**os.environ, "PYTHONPATH": str(ROOT)}   # the soaks' tasks are the repository's
        self.env.pop("TSA_TOPP_SCHEDULER", None)
        self.procs: list[subprocess.Popen] = []
        self.client = None
        try:
            info = where / "scheduler.json"
            self._start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard", "--scheduler-file",
                         str(info), "--idle-timeout", f"{lifetime_s:g}s"], "scheduler")
            deadline = time.monotonic() + 60
            while not (info.exists() and info.read_text().strip()) and time.monotonic() < deadline:
                time.sleep(0.1)
            self.address = json.loads(info.read_text())["address"]
            self.client = distributed.Client(self.address, timeout=60, set_as_default=False)
            for _ in range(workers):
                self.start_worker()
            if workers:
                self.wait_for(workers)
        except BaseException:
            self.stop()
            raise

    def _start(self, argv: list[str], name: str) -> subprocess.Popen:
        bound = ["timeout", "-s", "KILL", f"{self.lifetime_s:g}"] if shutil.which("timeout") else []
        log = open(self.where / f"{name}-{len(self.procs)}.log", "w")
        proc = subprocess.Popen(bound + [sys.executable, "-m", "dask", *argv], cwd=self.where, env=self.env,
                                stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
        log.close()
        self.procs.append(proc)
        return proc

    def start_worker(self) -> subprocess.Popen:
        n = len(self.procs)
        return self._start(["worker", self.address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                            "--name", f"w{n}", "--death-timeout", "60", "--local-directory",
                            str(self.where / f"w{n}")], f"worker-{n}")

    def workers(self) -> int:
        return len(self.client.scheduler_info()["workers"])

    def wait_for(self, n: int) -> None:
        self.client.wait_for_workers(n, timeout=120)

    def kill_worker(self, address: str) -> None:
        """SIGKILL the ``dask worker`` process group (nanny and worker) that runs ``address``."""
        pid = self.client.run(os.getpid, workers=[address])[address]
        os.killpg(os.getpgid(pid), signal.SIGKILL)

    def stop(self) -> None:
        """Close the client, SIGTERM every process group (SIGKILL after 10 s)."""
        if self.client is not None:
            self.client.close()
        for p in reversed(self.procs):
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in self.procs:
            try:
                p.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait(10)

    def __enter__(self) -> "LoopbackCluster":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
