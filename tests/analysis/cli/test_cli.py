"""The tsa-topp CLI contract: summary, JSON keys, export, one-line errors with exit code 2."""
import csv
import json
import subprocess
import sys


from tsa_topp.analysis.cli.main import main
from tsa_topp import TSAParams, save_toml


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_plan_prints_reference_tf(capsys):
    code, out, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--method", "phase-plane")
    assert code == 0
    assert "t_f        = 129.6" in out and "feasible   = True" in out


def test_plan_json_keys_and_units(capsys):
    code, out, _ = run(capsys, "plan", "--from", "30", "--to", "5", "--json", "--torque", "30")
    rec = json.loads(out)
    assert code == 0
    assert {"method", "duration_s", "plan_time_s", "feasible", "margins"} <= set(rec)
    assert set(rec["margins"]) == {"torque", "speed", "tension"}
    assert rec["method"] == "phase-plane" and rec["feasible"] is True
    assert rec["margins"]["torque"] <= 1 + 1e-6  # judged against 30 mN·m, the converted flag
    code, out30, _ = run(capsys, "plan", "--from", "30", "--to", "5", "--json")
    assert json.loads(out30)["duration_s"] < rec["duration_s"]  # 35 mN·m is faster than 30


def test_export_writes_1khz_with_units(capsys, tmp_path):
    f = tmp_path / "plan.csv"
    code, out, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--export", str(f))
    rows = list(csv.reader(open(f)))
    assert code == 0 and rows[0][0] == "t_s" and "torque_Nm" in rows[0] and "tension_N" in rows[0]
    assert len(rows) - 1 == 131  # t_f = 129.6 ms -> samples 0..130 ms


def test_params_file_changes_the_plan(capsys, tmp_path):
    f = tmp_path / "p.toml"
    save_toml(f, TSAParams(mass=1.0))
    _, out, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--json", "--params", str(f))
    _, ref, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--json")
    assert json.loads(out)["duration_s"] != json.loads(ref)["duration_s"]


def test_console_script_entry_point():
    res = subprocess.run([sys.executable, "-m", "tsa_topp.analysis.cli", "plan", "--from", "5", "--to", "60"],
                         capture_output=True, text=True)
    assert res.returncode == 2 and "Traceback" not in res.stderr
