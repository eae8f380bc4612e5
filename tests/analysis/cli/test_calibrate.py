"""``tsa-topp calibrate`` on a slice of the grid: --limit/--offset, the journal, a task that raises
(exit 4, named with its inputs, the others kept) and --resume. On local processes; the same command
on a Dask cluster is tests/analysis/test_cluster.py."""
from __future__ import annotations

import itertools
import json

import pytest

from tsa_topp import save_toml, TSAParams
from tsa_topp.analysis.cli.exit_codes import ExitCode
from tsa_topp.analysis.cli.main import main
from tsa_topp.analysis.sweep import journal_for, read_journal
from tsa_topp.analysis.testbed import calibration

pytestmark = pytest.mark.xdist_group("calibration")   # the sequence's plans, planned once per process

#: configurations 16,500 … 16,544: the 'tick' reading (F1 fails at once), three combinations
SLICE = ["--offset", "16500", "--limit", "45", "--no-progress"]
#: the run-dependent keys of a result's meta
RUN_KEYS = ("runtime_s", "generated_utc", "workers", "executor", "command")


def comparable(result: dict) -> dict:
    """A calibration result without what legitimately differs between runs."""
    return {**result, "meta": {k: v for k, v in result["meta"].items() if k not in RUN_KEYS}}


def _calibrate(capsys, out, *extra) -> tuple[int, str, str]:
    code = main(["calibrate", "--workers", "1", *SLICE, "--out", str(out), *extra])
    o, e = capsys.readouterr()
    return code, o, e


def test_limit_and_offset_judge_that_slice_in_grid_order(tmp_path, capsys):
    out = tmp_path / "cal.json"
    code, stdout, _ = _calibrate(capsys, out)
    assert code == ExitCode.OK and "45 configurations" in stdout
    res = calibration.load(out)
    assert calibration.grid_size() == 71280
    assert res["meta"]["slice"] == {"offset": 16500, "limit": 45, "of": 71280}
    rows = calibration.configuration_rows(res)
    expected = list(itertools.product(*calibration.GRID.values()))[16500:16545]
    assert [tuple(r[k] for k in calibration.GRID) for r in rows] == expected
    assert res["fails"] == {"F1": 45, "F2": 0, "F3": 0, "F4": 0} and len(res["f1"]["rows"]) == 3
    assert not journal_for(out).exists()   # complete: the result holds every task
    stored = calibration.load()
    if stored is not None:   # the slice is the whole run's rows at those positions
        assert rows == calibration.configuration_rows(stored)[16500:16545]
    assert main(["calibrate", "--show", "--out", str(out)]) == 0
    assert "Configurations: 45; admissible: 0" in capsys.readouterr().out


def test_a_task_that_raises_exits_4_and_resume_runs_only_it(tmp_path, capsys, monkeypatch):
    out = tmp_path / "cal.json"
    real, calls = calibration.fact_f1, []

    def flaky(rig):
        calls.append(rig.stiffness_scale)
        if rig.stiffness_scale == 1.5:
            raise RuntimeError("a solver fault")
        return real(rig)

    monkeypatch.setattr(calibration, "fact_f1", flaky)
    code, stdout, err = _calibrate(capsys, out)
    assert code == ExitCode.INCOMPLETE and stdout == "" and not out.exists()
    lines = err.strip().splitlines()
    assert lines[0].startswith('task 1 raised RuntimeError: a solver fault (inputs: {"__type__":"ComboTask",'
                               '"combo":{"units":"tick","estimator":"difference","damping_ratio":0.5,'
                               '"stiffness_scale":1.5}')
    assert lines[-1].startswith("tsa-topp: error: calibrate: 1 of 3 tasks raised") and "resume" in lines[-1]
    head, records = read_journal(journal_for(out))
    assert head["label"] == "calibrate" and [("result" in r, r["index"]) for r in records] == [(True, 0), (False, 1), (True, 2)]
    # fixed, resumed: only the failed combination runs again, and the result is an uninterrupted run's
    calls.clear()
    monkeypatch.setattr(calibration, "fact_f1", lambda rig: calls.append(rig.stiffness_scale) or real(rig))
    code, _, _ = _calibrate(capsys, out, "--resume")
    assert code == ExitCode.OK and calls == [1.5] and not journal_for(out).exists()
    whole = tmp_path / "whole.json"
    assert _calibrate(capsys, whole)[0] == ExitCode.OK
    assert comparable(calibration.load(out)) == comparable(calibration.load(whole))


def test_resume_refuses_a_journal_of_other_inputs(tmp_path, capsys, monkeypatch):
    out = tmp_path / "cal.json"
    monkeypatch.setattr(calibration, "fact_f1", lambda rig: 1 / 0)
    assert _calibrate(capsys, out)[0] == ExitCode.INCOMPLETE   # leaves its journal
    monkeypatch.undo()
    params = tmp_path / "other.toml"
    save_toml(params, TSAParams(mass=2.1))
    code, _, err = _calibrate(capsys, out, "--resume", "--params", str(params))
    lines = err.strip().splitlines()
    assert code == ExitCode.BAD_INPUT and len(lines) == 1
    assert lines[0].startswith(f"tsa-topp: error: --resume = '{journal_for(out)}' was written for other inputs or "
                               "other code: params_SI.mass (2.05 there, 2.1 now)")
    assert json.loads(journal_for(out).read_text().splitlines()[0])["header"]["params_SI"]["mass"] == 2.05


def test_progress_without_a_terminal_is_a_line_with_counts(tmp_path, capsys):
    out = tmp_path / "cal.json"
    code = main(["calibrate", "--workers", "1", "--offset", "16500", "--limit", "45", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == ExitCode.OK
    lines = err.strip().splitlines()
    assert lines and lines[-1].startswith("tsa-topp calibrate: 3/3 tasks (100 %), ")  # 45 configurations in 3 tasks, err
    assert "\r" not in err   # no bar rewritten in place in a log


def test_help_does_not_send_the_output_into_the_installed_package(capsys):
    with pytest.raises(SystemExit):
        main(["calibrate", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "default: calibration.json.gz in the current directory" in text and "package's data" not in text
