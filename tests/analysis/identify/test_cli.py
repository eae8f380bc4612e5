"""tsa-topp excite -> track --plan --true-params --log -> identify: the loop from the command line,
and its bad input as one line on stderr with the exit code of the table."""
from __future__ import annotations

import pytest

from tsa_topp import TSAParams, load_toml, save_toml
from tsa_topp.analysis.cli.main import main

HIDDEN = TSAParams(length=0.18, radius=0.85e-3, mass=2.4, inertia=1.4e-6, motor_coulomb=2.2e-3,
                   motor_viscous=2.0e-6, payload_coulomb=1.8, payload_viscous=8.0, k_radial=10e3, k_axial=12e3)


def test_excite_track_identify_plan(tmp_path, capsys):
    plan, hidden, log, out = (str(tmp_path / n) for n in ("plan.csv", "hidden.toml", "log.csv", "id.toml"))
    save_toml(hidden, HIDDEN)
    assert main(["excite", "--out", plan, "--duration", "12"]) == 0
    assert main(["track", "--plan", plan, "--true-params", hidden, "--log", log, "--feedback", "motor"]) == 0
    assert main(["identify", log, "--out", out, "--samples", "8"]) == 0
    text = capsys.readouterr().out
    assert "every move verified: True" in text and "planning:" in text
    params, limits = load_toml(out)
    assert abs(params.length / HIDDEN.length - 1) < 0.01 and abs(params.mass / HIDDEN.mass - 1) < 0.05
    assert limits is not None and limits.max_torque < 35e-3   # backed off
    assert main(["plan", "--from", "5", "--to", "30", "--params", out]) == 0


@pytest.mark.parametrize("argv, words", [
    (["identify", "missing.csv", "--out", "x.toml"], "missing.csv: cannot read the log"),
    (["identify", "LOG", "--out", "x.toml", "--known", "mass"], "--known 'mass': expected NAME=VALUE"),
    (["identify", "LOG", "--out", "x.toml", "--known", "colour=3"], "--known colour: not a fitted parameter"),
    (["identify", "LOG", "--out", "x.toml", "--column", "angle=enc"], "unknown column 'angle'"),
    (["track", "--plan", "PLAN"], "missing --true-params, --log"),
    (["excite", "--out", "p.csv", "--duration", "-1"], "--duration = -1 s must be finite and > 0"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, argv, words):
    log = tmp_path / "log.csv"
    log.write_text("t_s,theta_rad,X_m\n0,0,0\n")
    argv = [str(log) if a == "LOG" else str(tmp_path / "p.csv") if a == "PLAN" else a for a in argv]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1
