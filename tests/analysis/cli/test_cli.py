"""The tsa-topp CLI contract: summary, JSON keys, export, one-line errors with exit code 2."""
import csv
import math
import json
import re
import subprocess
import sys


from tsa_topp.analysis.cli.main import main
from tsa_topp import TSAParams, plan_phase_plane, save_toml

from ...support.contract import bounds_without_a_planner
from ...support.problems import reference_transition


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _reference_duration() -> float:
    """The library's t_f of 5 -> 30 mm [s], the value the CLI must print."""
    return plan_phase_plane(reference_transition()).duration


def test_plan_prints_the_planners_tf_which_lies_between_independent_bounds(capsys):
    code, out, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--method", "phase-plane")
    assert code == 0 and "feasible   = True" in out
    m = re.search(r"t_f        = ([\d.]+) ms", out)
    assert m, out
    printed = float(m.group(1)) * 1e-3
    tf = _reference_duration()
    assert abs(printed - tf) <= 0.05e-3 + 1e-12  # printed to 0.1 ms
    # and it lies between bounds computed without any planner (the motor's speed limit; the
    # shortest feasible quintic)
    lower, upper = bounds_without_a_planner(reference_transition())
    assert lower < tf < upper, (lower, tf, upper)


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
    # 1 kHz from t = 0 to the first sample at or after t_f
    assert len(rows) - 1 == math.ceil(_reference_duration() * 1e3 - 1e-9) + 1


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


# --------------------------------------------------------------------------- the pair
PAIR = ("plan", "--device", "pair", "--from-deg", "-45", "--to-deg", "45")


def test_pair_plan_prints_both_sides(capsys):
    code, out, _ = run(capsys, *PAIR)
    assert code == 0
    assert "phase-plane (pair): -45° -> 45°" in out and "feasible   = True" in out
    assert "side 1:" in out and "side 2:" in out


def test_pair_plan_json_keys_per_side(capsys):
    code, out, _ = run(capsys, *PAIR, "--method", "ocp-jerk", "--json", "--torque", "30")
    rec = json.loads(out)
    assert code == 0 and rec["device"] == "pair" and rec["method"] == "ocp-jerk"
    assert {"method", "duration_s", "plan_time_s", "feasible", "margins"} <= set(rec)
    assert set(rec["margins"]) == {"torque_1", "torque_2", "speed_1", "speed_2", "tension_1", "tension_2"}
    assert rec["feasible"] is True and max(rec["margins"]["torque_1"], rec["margins"]["torque_2"]) <= 1 + 1e-6
    assert rec["torque_jump_max_Nm"] < 1e-9  # the jerk variant: both torques continuous
    _, ref, _ = run(capsys, *PAIR, "--method", "ocp-jerk", "--json")
    assert json.loads(ref)["duration_s"] < rec["duration_s"]  # 35 mN·m is faster than 30


def test_pair_export_and_params_file(capsys, tmp_path):
    from tsa_topp.pair import PairLimits, PairParams, save_pair_toml

    f = tmp_path / "pair.csv"
    code, out, _ = run(capsys, *PAIR, "--method", "toppra-min-tension", "--export", str(f), "--json")
    rows = list(csv.reader(open(f)))
    rec = json.loads(out)
    assert code == 0 and rows[0][:2] == ["t_s", "q_rad"] and "torque_2_Nm" in rows[0] and "tension_1_N" in rows[0]
    assert len(rows) - 1 == rec["export_rows"] == math.ceil(rec["duration_s"] * 1e3 - 1e-9) + 1  # 1 kHz
    p = tmp_path / "pair.toml"
    save_pair_toml(p, PairParams(gravity_torque=0.0), PairLimits(max_tension_1=60.0, max_tension_2=60.0))
    _, out_p, _ = run(capsys, *PAIR, "--params", str(p), "--json")
    assert json.loads(out_p)["duration_s"] != json.loads(out)["duration_s"]
    assert "tension_max_1" in json.loads(out_p)["margins"]


# --------------------------------------------------------------------------- what a plan was made of
def test_summary_and_json_name_the_device_file_the_limits_and_the_method(capsys, tmp_path):
    f = tmp_path / "mine.toml"
    save_toml(f, TSAParams(mass=1.0))
    code, out, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--params", str(f), "--torque", "30",
                       "--method", "ocp-jerk", "--intervals", "40")
    assert code == 0
    assert f"  device     = {f}\n" in out
    assert "  limits     = |tau| <= 30 mN·m (--torque), |theta_dot| <= 1000 rad/s (--speed), T >= 5 N (--tension-min)" in out
    assert "               from --torque\n" in out and "  method     = ocp-jerk (--intervals 40)\n" in out
    code, out, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--json")
    rec = json.loads(out)
    assert (rec["device"], rec["params_file"], rec["limits_from"], rec["method"]) == ("single", "default", "default",
                                                                                    "phase-plane")
    assert rec["limits"] == {"max_torque_Nm": 0.035, "max_speed_rad_s": 1000.0, "min_tension_N": 5.0}


def test_a_file_with_limits_is_named_as_their_source(capsys, tmp_path):
    from tsa_topp import Limits

    f = tmp_path / "lim.toml"
    save_toml(f, TSAParams(), Limits(max_torque=0.03))
    _, out, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--params", str(f), "--speed", "900", "--json")
    rec = json.loads(out)
    assert rec["limits_from"] == f"{f} [limits], --speed"
    assert rec["limits"] == {"max_torque_Nm": 0.03, "max_speed_rad_s": 900.0, "min_tension_N": 5.0}


def test_pair_and_spring_return_name_their_device_and_limits(capsys):
    _, out, _ = run(capsys, *PAIR, "--json")
    rec = json.loads(out)
    assert rec["device"] == "pair" and rec["params_file"] == "default"
    assert rec["limits"]["side_2"] == {"max_torque_Nm": 0.035, "max_speed_rad_s": 1000.0, "min_tension_N": 5.0,
                                       "max_tension_N": None}
    _, out, _ = run(capsys, "plan", "--device", "spring-return")
    assert "  device     = default (the reference device of tsa_topp.devices.spring_return)" in out
    assert "  method     = phase-plane" in out


def test_the_csv_export_has_its_provenance_beside_it(capsys, tmp_path):
    import tsa_topp

    f = tmp_path / "plan.csv"
    code, out, _ = run(capsys, "plan", "--from", "5", "--to", "30", "--method", "ruckig", "--jerk", "2000",
                       "--export", str(f))
    side = json.loads((tmp_path / "plan.csv.json").read_text())
    assert code == 0 and f"(provenance: {f}.json)" in out
    assert side["tsa_topp"] == tsa_topp.__version__ and side["csv"] == "plan.csv" and side["rate_hz"] == 1000
    assert (side["method"], side["params_file"], side["method_options"]) == ("ruckig", "default", {"--jerk": 2000.0})
    assert side["params_SI"]["length"] == 0.169 and side["limits"]["max_torque_Nm"] == 0.035
    assert side["export_rows"] == len(list(csv.reader(open(f)))) - 1  # the header row first: no comment line


def test_method_choices_follow_the_device(capsys):
    import pytest

    usage = {}
    for device in ("single", "pair"):
        with pytest.raises(SystemExit):
            main(["plan", "--device", device, "--help"])
        usage[device] = capsys.readouterr().out
    assert "--method {phase-plane,toppra,ruckig,ocp,ocp-jerk,online}" in usage["single"]
    assert "--method {phase-plane,toppra-min-tension,ocp,ocp-jerk}" in usage["pair"]
