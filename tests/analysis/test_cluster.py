"""The sweeps on a real Dask cluster: a ``dask scheduler`` and ``dask worker`` processes on 127.0.0.1,
started and stopped here (each in its own process group, under ``timeout``, the scheduler with an
idle timeout and the workers with a death timeout, so none outlives the run).

- ``tsa-topp calibrate --scheduler`` on a small slice of the grid (a configuration that is
  admissible — every planner's F4 runs over 16 draws — and one the dead-band bound refuses) writes
  the same result as ``--workers 1``, bit for bit (run time and executor aside);
- the planner soak (tests/soak.py) and the report's model-error plants (claims, through
  TSA_TOPP_SCHEDULER) give the same records on the cluster as in this process;
- a worker killed (SIGKILL, its nanny too) while it runs a task: the scheduler re-runs its tasks on
  the others and the sweep's result is the local one.
"""
from __future__ import annotations

import json
from pathlib import Path

import pytest

from tsa_topp import Limits, TSAParams
from tsa_topp.analysis.cli.main import main
from tsa_topp.analysis.sweep import SCHEDULER_ENV, run_tasks
from tsa_topp.analysis.testbed import calibration

from .cli.test_calibrate import comparable

pytest.importorskip("distributed")
from tests.support.loopback import LoopbackCluster  # noqa: E402

pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("cluster")]

#: configurations 13,259 and 13,260, two tasks: the dead-band bound refuses one, the other is admissible
CALIBRATION_SLICE = ["--offset", "13259", "--limit", "2", "--no-progress"]
#: the soak's fast planners (a problem is a task of ~0.1-0.5 s)
SOAK = ["--problems", "10", "--seed", "7", "--planners", "phase-plane", "ruckig", "toppra"]


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    with LoopbackCluster(tmp_path_factory.mktemp("dask"), workers=2, lifetime_s=300) as c:
        yield c


def test_calibrate_on_the_cluster_writes_the_local_result(cluster, tmp_path, capsys):
    local, remote = tmp_path / "local.json", tmp_path / "remote.json"
    assert main(["calibrate", "--workers", "1", *CALIBRATION_SLICE, "--out", str(local)]) == 0
    assert main(["calibrate", "--scheduler", cluster.address, *CALIBRATION_SLICE, "--out", str(remote)]) == 0
    capsys.readouterr()
    a, b = calibration.load(local), calibration.load(remote)
    assert a["admissible"]["count"] == 1 and a["fails"]["F4"] == 1   # the F4 runs of every planner ran
    assert b["meta"]["executor"] == f"Dask scheduler {cluster.address}"
    assert json.dumps(comparable(a), sort_keys=True) == json.dumps(comparable(b), sort_keys=True)


def _soak(argv: list[str], capsys) -> list[dict]:
    from tests.support import soak

    assert soak.main(argv) == 0
    capsys.readouterr()
    return json.loads(Path(argv[argv.index("--out") + 1]).read_text())


def _without_times(records: list[dict]) -> list[dict]:
    """Soak records without ``plan_time`` (a wall-clock measurement, not a result)."""
    return [{**r, "planners": {n: {k: v for k, v in x.items() if k != "plan_time"} for n, x in r["planners"].items()}}
            if "planners" in r else r for r in records]


def test_the_soak_on_the_cluster_gives_the_local_records(cluster, tmp_path, capsys):
    local = _soak([*SOAK, "--workers", "1", "--out", str(tmp_path / "local.json")], capsys)
    remote = _soak([*SOAK, "--scheduler", cluster.address, "--out", str(tmp_path / "remote.json")], capsys)
    assert [r["index"] for r in remote] == list(range(10)) and sum("planners" in r for r in local) >= 5
    assert _without_times(remote) == _without_times(local)


def test_the_reports_model_error_plants_on_the_cluster(cluster, monkeypatch):
    from tsa_topp.analysis.report import claims

    plans, _, longest = calibration.sequence_plans(TSAParams(), Limits())
    here = claims.model_error(plans, "phase-plane", longest, 2, workers=1)
    monkeypatch.setenv(SCHEDULER_ENV, cluster.address)   # the report's seam reads it
    there = claims.model_error(plans, "phase-plane", longest, 2, workers=1)
    assert json.dumps(there, sort_keys=True) == json.dumps(here, sort_keys=True)   # NaN == NaN as text


def test_a_killed_worker_has_its_tasks_rerun_elsewhere(cluster, tmp_path):
    from tests.support import soak
    from tests.support.problems import random_problems

    cluster.start_worker()   # a third: two are left for what follows
    cluster.wait_for(3)
    jobs = [(i, p, ["phase-plane", "ruckig", "toppra"]) for i, p in enumerate(random_problems(12, 11))]
    local = run_tasks(soak.run_problem_job, jobs, workers=1)
    killed: dict[str, tuple] = {}
    seen = []

    def kill_one_busy_worker(p) -> None:
        seen.append(p)
        if not killed:
            busy = {w: ks for w, ks in cluster.client.processing().items() if ks}
            victim = sorted(busy)[0]
            killed[victim] = tuple(busy[victim])
            cluster.kill_worker(victim)

    remote = run_tasks(soak.run_problem_job, jobs, scheduler=cluster.address, progress=kill_one_busy_worker,
                       journal=tmp_path / "j.jsonl", modules=soak.SOAK_MODULES, label="soak")
    (victim, tasks), = killed.items()
    assert tasks   # it was running a task when it died
    assert victim not in cluster.client.scheduler_info()["workers"] and seen[-1].workers == 2
    assert _without_times(remote) == _without_times(json.loads(json.dumps(local)))
    assert seen[-1].done == 12 and seen[-1].failed == 0
