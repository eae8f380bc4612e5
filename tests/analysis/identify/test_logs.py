"""The rig log: written and read back, a user's column names, and every bad log a typed one-line error."""
from __future__ import annotations

import numpy as np
import pytest

from tsa_topp.analysis.identify.fit import InsufficientExcitationError, identify
from tsa_topp.analysis.identify.logs import ColumnMap, LogError, RigLog, read_log, write_log


def _log(n=400, tension=True):
    t = np.arange(n) * 1e-3
    theta = 50.0 + 10.0 * np.sin(2 * np.pi * t)
    X = 0.005 + 1e-3 * np.sin(2 * np.pi * t)
    return RigLog(t, theta, X, 0.01 + 0 * t, 20.0 + 0 * t if tension else None, "test")


def test_written_log_reads_back(tmp_path):
    log = _log()
    path = tmp_path / "log.csv"
    assert write_log(path, log) == 400
    back = read_log(path)
    for name in ("t", "theta", "X", "torque", "tension"):
        np.testing.assert_allclose(getattr(back, name), getattr(log, name), rtol=1e-9)
    assert read_log(path).rate == pytest.approx(1000.0)


def test_a_users_columns_through_the_map(tmp_path):
    path = tmp_path / "mine.csv"
    rows = ["time,enc,pos_mm,amps"] + [f"{k * 1e-3},{k},{5 + k * 1e-3},{0.5}" for k in range(300)]
    path.write_text("\n".join(rows) + "\n")
    cmap = ColumnMap.parse(["t_s=time", "theta_rad=enc*0.01", "X_m=pos_mm*0.001", "current_A=amps"], torque_constant=0.02)
    log = read_log(path, cmap)
    assert log.theta[10] == pytest.approx(0.1)
    assert log.X[0] == pytest.approx(0.005)
    assert log.torque[0] == pytest.approx(0.01)
    assert log.tension is None


def _write(tmp_path, header, rows):
    path = tmp_path / "bad.csv"
    path.write_text(header + "\n" + "\n".join(rows) + "\n")
    return path


GOOD = [f"{k * 1e-3},{k * 0.1},{k * 1e-5},0.01,20" for k in range(300)]


@pytest.mark.parametrize("header, rows, words", [
    ("t_s,theta_rad,torque_Nm", [r.rsplit(",", 2)[0] for r in GOOD], "missing column(s) X_m"),
    ("t_s,theta_rad,X_m,torque_Nm,tension_N", GOOD[:5] + ["0.005,nan,0,0,20"] + GOOD[6:], "non-finite value"),
    ("t_s,theta_rad,X_m,torque_Nm,tension_N", GOOD[:5] + ["0.001,0,0,0,20"] + GOOD[6:], "must increase strictly"),
    ("t_s,theta_rad,X_m,torque_Nm,tension_N", GOOD[:5] + ["0.005,abc,0,0,20"] + GOOD[6:], "'abc' is not a number"),
    ("t_s,theta_rad,X_m,torque_Nm,tension_N", GOOD[:50], "50 samples"),
])
def test_bad_log_is_a_typed_error(tmp_path, header, rows, words):
    with pytest.raises(LogError) as exc:
        read_log(_write(tmp_path, header, rows))
    assert words in str(exc.value) and "bad.csv" in str(exc.value)
    assert "\n" not in str(exc.value)


def test_a_slack_string_is_refused_by_the_fit():
    log = _log()
    slack = RigLog(log.t, log.theta, log.X, log.torque, np.where(log.t > 0.2, 0.0, 20.0), "slackrun")
    with pytest.raises(LogError, match="slackrun: the string went slack: tension_N = 0 N .* at t = 0.201 s"):
        identify([slack])


def test_a_log_that_does_not_move_is_too_little_excitation():
    t = np.arange(1000) * 1e-3
    still = RigLog(t, 50.0 + 0 * t, 0.005 + 0 * t, 0.01 + 0 * t, 20.0 + 0 * t, "still")
    with pytest.raises(InsufficientExcitationError, match="too little excitation"):
        identify([still])


def test_column_map_refuses_an_unknown_column():
    with pytest.raises(LogError, match="unknown column 'angle'"):
        ColumnMap.parse(["angle=enc"])
