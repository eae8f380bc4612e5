"""The executor seam of every sweep (tsa_topp.analysis.sweep) on local processes: results in task
order on every executor, the journal and --resume (after a real SIGKILL too), a task that raises,
progress, and the checks of a scheduler address. The same tasks on a real Dask cluster are
tests/analysis/test_cluster.py."""
from __future__ import annotations

import io
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tsa_topp.analysis import sweep
from tsa_topp.analysis.sweep import Progress, ProgressPrinter, run_tasks, task_key
from tsa_topp.errors import IncompleteSweepError, InvalidParameterError, MissingDependencyError

ROOT = Path(__file__).resolve().parents[2]
CALLS: list[int] = []   # the tasks run in this process (in-process executor)


def toy(task: tuple, shared: dict) -> dict:
    """A seeded task: its own generator, an optional pause [s], a failure on request."""
    index, seed, pause = task
    CALLS.append(index)
    if pause:
        time.sleep(pause)
    if seed < 0:
        raise ValueError(f"seed = {seed} must be >= 0")
    rng = np.random.default_rng(seed)
    return {"index": index, "value": float(rng.normal()) * shared["scale"], "draws": rng.integers(0, 9, 3)}


def _tasks(n: int, pause: float = 0.0, bad: tuple[int, ...] = ()) -> list[tuple]:
    return [(i, -1 if i in bad else 100 + i, pause) for i in range(n)]


SHARED = {"scale": 2.5}


def test_results_in_task_order_on_every_local_executor(tmp_path):
    tasks = _tasks(6)
    tasks[0] = (0, 100, 0.3)   # the first task finishes last on two processes
    inline = run_tasks(toy, tasks, shared=SHARED, workers=1)
    assert [r["index"] for r in inline] == list(range(6))
    pooled = run_tasks(toy, tasks, shared=SHARED, workers=2)
    assert [r["index"] for r in pooled] == list(range(6))
    for a, b in zip(inline, pooled):
        assert a["value"] == b["value"] and np.array_equal(a["draws"], b["draws"])
    spawned = run_tasks(toy, tasks, shared=SHARED, workers=2, context="spawn", journal=tmp_path / "j.jsonl")
    # journaled: the records as JSON holds them (arrays as lists), in task order
    assert spawned == [{**r, "draws": r["draws"].tolist()} for r in inline]


def test_journal_holds_one_record_per_task_and_resume_skips_them(tmp_path):
    path = tmp_path / "j.jsonl"
    first = run_tasks(toy, _tasks(5), shared=SHARED, journal=path, header={"grid": [1, 2]}, label="toy")
    lines = path.read_text().splitlines()
    head = json.loads(lines[0])
    assert head["label"] == "toy" and head["header"] == {"grid": [1, 2]} and head["code"] == sweep.code_version()
    records = [json.loads(x) for x in lines[1:]]
    assert [r["index"] for r in records] == list(range(5))
    assert [r["key"] for r in records] == [task_key(t, head["code"]) for t in _tasks(5)]
    CALLS.clear()
    again = run_tasks(toy, _tasks(7), shared=SHARED, journal=path, header={"grid": [1, 2]}, label="toy", resume=True)
    assert CALLS == [5, 6] and again[:5] == first   # only the two new tasks ran
    assert again == run_tasks(toy, _tasks(7), shared=SHARED, journal=tmp_path / "fresh.jsonl", label="toy")


def test_a_task_that_raises_is_named_and_the_others_finish(tmp_path):
    path = tmp_path / "j.jsonl"
    seen: list[Progress] = []
    with pytest.raises(IncompleteSweepError, match=r"toy: 2 of 6 tasks raised \(the first: task 1 raised ValueError: "
                                                  r"seed = -1 must be >= 0 \(inputs: \[1,-1,0.0\]\)\)") as info:
        run_tasks(toy, _tasks(6, bad=(1, 4)), shared=SHARED, journal=path, label="toy", progress=seen.append)
    exc = info.value
    assert [f.index for f in exc.failures] == [1, 4] and exc.failures[1].inputs == "[4,-1,0.0]"
    assert "ValueError" in exc.failures[0].traceback
    assert [r is None for r in exc.results] == [False, True, False, False, True, False]
    assert [p.failure.index for p in seen if p.failure] == [1, 4] and seen[-1].failed == 2
    # a re-run with resume runs the failed tasks only (here: fixed inputs of the same index -> new keys)
    CALLS.clear()
    fixed = run_tasks(toy, _tasks(6), shared=SHARED, journal=path, label="toy", resume=True)
    assert CALLS == [1, 4]
    assert fixed == run_tasks(toy, _tasks(6), shared=SHARED, journal=tmp_path / "fresh.jsonl", label="toy")


_KILLED_RUN = """
import sys
from tsa_topp.analysis.sweep import run_tasks
from tests.analysis.test_sweep import SHARED, _tasks, toy
run_tasks(toy, _tasks(24, pause=0.05), shared=SHARED, journal=sys.argv[1], header={"run": "kill"}, label="toy")
"""


def test_a_killed_sweep_resumes_to_the_same_result(tmp_path):
    path = tmp_path / "j.jsonl"
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_RUN, str(path)], cwd=ROOT, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and proc.poll() is None:
            if path.exists() and path.read_text().count("\n") >= 13:   # the header and about half the tasks
                break
            time.sleep(0.01)
        os.killpg(proc.pid, signal.SIGKILL)
    finally:
        proc.wait(30)
    assert proc.returncode == -signal.SIGKILL   # killed mid-sweep, not finished
    _, records = sweep.read_journal(path)
    assert 12 <= len(records) < 24
    CALLS.clear()
    resumed = run_tasks(toy, _tasks(24, pause=0.05), shared=SHARED, journal=path, header={"run": "kill"}, label="toy",
                        resume=True)
    assert sorted(CALLS) == sorted(set(range(24)) - {r["index"] for r in records})
    whole = run_tasks(toy, _tasks(24), shared=SHARED, journal=tmp_path / "whole.jsonl", label="toy")
    assert resumed == whole


def marked(task: tuple) -> int:
    """A task that leaves a file behind, whichever process runs it."""
    where, index = task
    time.sleep(0.1)
    (Path(where) / str(index)).touch()
    return index


class _Stop(Exception):
    pass


def test_an_interrupted_sweep_drops_the_tasks_not_started(tmp_path):
    def stop(p: Progress) -> None:
        raise _Stop   # as a Ctrl-C in the caller would

    with pytest.raises(_Stop):
        run_tasks(marked, [(str(tmp_path), i) for i in range(40)], workers=2, progress=stop,
                  journal=tmp_path / "j.jsonl")
    ran = len([f for f in tmp_path.iterdir() if f.name.isdigit()])
    assert 1 <= ran < 40   # the two in flight and those queued in the pool's call queue, not all 40
    assert len(sweep.read_journal(tmp_path / "j.jsonl")[1]) == 1


def test_a_record_cut_short_by_a_kill_runs_again(tmp_path):
    path = tmp_path / "j.jsonl"
    run_tasks(toy, _tasks(3), shared=SHARED, journal=path, label="toy")
    text = path.read_text()
    path.write_text(text[: len(text) - 10])   # the last record cut mid-line
    CALLS.clear()
    again = run_tasks(toy, _tasks(3), shared=SHARED, journal=path, label="toy", resume=True)
    assert CALLS == [2] and [r["index"] for r in again] == [0, 1, 2]
    assert len(sweep.read_journal(path)[1]) == 3   # the cut line was dropped before appending


def test_resume_refuses_a_journal_of_other_inputs_or_code(tmp_path):
    path = tmp_path / "j.jsonl"
    run_tasks(toy, _tasks(2), shared=SHARED, journal=path, header={"grid": [1, 2], "seed": 3}, label="toy")
    with pytest.raises(InvalidParameterError, match=r"resume = .* was written for other inputs or other code: "
                                                    r"grid \(\[1,2\] there, \[1,3\] now\)"):
        run_tasks(toy, _tasks(2), shared=SHARED, journal=path, header={"grid": [1, 3], "seed": 3}, label="toy",
                  resume=True)
    with pytest.raises(InvalidParameterError, match=r"code \(\"tsa-topp .*\" there, \"tsa-topp .*\" now\)"):
        run_tasks(toy, _tasks(2), shared=SHARED, journal=path, header={"grid": [1, 2], "seed": 3}, label="toy",
                  resume=True, modules=("tests.analysis.test_sweep",))   # other code: this module's too
    with pytest.raises(InvalidParameterError, match="another sweep, 'toy'"):
        run_tasks(toy, _tasks(2), shared=SHARED, journal=path, header={"grid": [1, 2], "seed": 3}, label="soak",
                  resume=True)
    other = tmp_path / "other.json"
    other.write_text('{"meta": {}}\n')
    with pytest.raises(InvalidParameterError, match="is not a sweep journal"):
        run_tasks(toy, _tasks(2), shared=SHARED, journal=other, resume=True)
    # without resume the journal is started afresh; with resume and no journal too
    assert run_tasks(toy, _tasks(2), shared=SHARED, journal=path, header={"grid": [9]}, label="toy")[1]["index"] == 1
    assert len(run_tasks(toy, _tasks(2), shared=SHARED, journal=tmp_path / "new.jsonl", resume=True)) == 2


def test_task_keys_follow_every_input_bit():
    code = sweep.code_version()
    a = task_key((1, {"x": 0.1, "y": (1, 2)}), code)
    assert a == task_key((1, {"x": 0.1, "y": [1, 2]}), code) == task_key((np.int64(1), {"x": np.float64(0.1), "y": (1, 2)}), code)
    assert a != task_key((1, {"x": 0.1 + 2 ** -56, "y": (1, 2)}), code)   # the last bit of a float
    assert a != task_key((1, {"x": 0.1, "y": (1, 2)}), code + "x")
    from tsa_topp import TSAParams

    assert task_key(TSAParams(), code) != task_key(TSAParams(mass=2.0), code)
    assert sweep.canonical(TSAParams())["__type__"] == "TSAParams"


def test_progress_counts_rate_and_eta():
    p = Progress(done=30, total=100, failed=1, resumed=10, elapsed_s=10.0, workers=2)
    assert p.rate == 2.0 and p.eta_s == 35.0
    assert p.line("cal") == "cal: 30/100 tasks (30 %), 2.00 tasks/s, elapsed 0:10, ETA 0:35, 2 worker(s), 10 resumed, 1 failed"
    assert Progress(10, 100, 0, 10, 5.0, 1).eta_s == float("inf")   # nothing run yet: no rate
    assert Progress(100, 100, 0, 0, 3725.0, 4).line().split(", ")[2] == "elapsed 1:02:05"


class _Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_progress_printer_on_a_log_and_on_a_terminal():
    log = io.StringIO()
    printer = ProgressPrinter("cal", stream=log, every_s=3600.0)
    for done in range(1, 6):
        printer(Progress(done, 5, 0, 0, float(done), 2))
    lines = log.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("cal: 1/5 ") and lines[1].startswith("cal: 5/5 tasks (100 %)")
    tty = _Tty()
    printer = ProgressPrinter("cal", stream=tty)
    printer(Progress(1, 2, 0, 0, 1.0, 2))
    failure = sweep.TaskFailure(1, "[1]", "ValueError: x")
    printer(Progress(2, 2, 1, 0, 2.0, 2, failure))
    text = tty.getvalue()
    assert text.startswith("\r\x1b[2Kcal: 1/2 ") and "\r\x1b[2Ktask 1 raised ValueError: x (inputs: [1])\n" in text
    assert text.endswith("1 failed\n")
    quiet = io.StringIO()
    ProgressPrinter("cal", stream=quiet, failures_only=True)(Progress(2, 2, 1, 0, 2.0, 2, failure))
    assert quiet.getvalue() == "task 1 raised ValueError: x (inputs: [1])\n"


def test_scheduler_from_flag_or_environment(monkeypatch):
    monkeypatch.delenv(sweep.SCHEDULER_ENV, raising=False)
    assert sweep.scheduler_from(None) is None
    monkeypatch.setenv(sweep.SCHEDULER_ENV, " tcp://10.0.0.5:8786 ")
    assert sweep.scheduler_from(None) == "tcp://10.0.0.5:8786"
    assert sweep.scheduler_from("tcp://127.0.0.1:1") == "tcp://127.0.0.1:1"
    monkeypatch.setenv(sweep.SCHEDULER_ENV, "")
    assert sweep.scheduler_from(None) is None


@pytest.mark.parametrize("address, needle", [
    ("nope://127.0.0.1:8786", "unknown address scheme 'nope'"),
    ("tcp://127.0.0.1", "missing port number"),
])
def test_a_bad_scheduler_address_is_refused(address, needle, tmp_path):
    with pytest.raises(InvalidParameterError, match=f"scheduler = '{address}' is not a scheduler address .*{needle}"):
        run_tasks(toy, _tasks(2), shared=SHARED, scheduler=address, journal=tmp_path / "j.jsonl")
    assert not (tmp_path / "j.jsonl").exists()


def test_an_unreachable_scheduler_is_one_typed_error(tmp_path):
    with socket.socket() as s:   # a port of this machine that nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(InvalidParameterError, match=rf"scheduler = 'tcp://127.0.0.1:{port}' did not answer within 1 s"):
        run_tasks(toy, _tasks(2), shared=SHARED, scheduler=f"tcp://127.0.0.1:{port}", connect_timeout=1.0,
                  journal=tmp_path / "j.jsonl")
    assert not (tmp_path / "j.jsonl").exists()   # refused before the journal is touched


def test_a_cluster_run_without_the_extra_names_it(monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "distributed" else real(name, *a))
    with pytest.raises(MissingDependencyError, match=r"needs the distributed package.*pip install 'tsa-topp\[cluster\]'"):
        run_tasks(toy, _tasks(2), shared=SHARED, scheduler="tcp://127.0.0.1:8786")


def test_steps_and_stages_report_their_counts_in_a_log():
    # the report's stages on the sweeps' display: without a terminal, a line with the count at the
    # start and one at the end (a step under 30 s apart gets no line of its own)
    log = io.StringIO()
    assert list(sweep.steps(["a", "b", "c"], "rep: planning", stream=log)) == ["a", "b", "c"]
    lines = log.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("rep: planning: 0/3 tasks (0 %)")
    assert lines[1].startswith("rep: planning: 3/3 tasks (100 %)")
    quiet = io.StringIO()
    assert list(sweep.steps(iter([1, 2]), "rep", enabled=False, stream=quiet)) == [1, 2] and quiet.getvalue() == ""
    log = io.StringIO()
    with sweep.stage("rep: tracking", stream=log):
        pass
    assert log.getvalue().splitlines() == ["rep: tracking ...", "rep: tracking: done in 0:00"]
