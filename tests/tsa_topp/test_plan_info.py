"""PlanInfo: one frozen report type for every planner; its defaults, its refusals and its JSON."""
from __future__ import annotations

import dataclasses
import json
import math

import pytest

from tsa_topp import InvalidParameterError, PlanInfo, PlanStatus, Trajectory, Transition, plan_phase_plane


def test_the_defaults_of_an_exact_planner():
    info = PlanInfo("phase-plane", 0.01)
    assert (info.rounds, info.margin, info.status, info.source, info.reason) == (1, 0.0, PlanStatus.OK,
                                                                               "phase-plane", "")
    assert dict(info.details) == {}


def test_it_is_frozen_and_its_details_read_only():
    info = PlanInfo("toppra", 0.1, details={"durations_s": [0.2, 0.1], "bounds": {"torque": 0.9}})
    with pytest.raises(dataclasses.FrozenInstanceError):
        info.margin = 1.0  # type: ignore[misc]
    with pytest.raises(TypeError):
        info.details["iterations"] = 3  # type: ignore[index]
    with pytest.raises(TypeError):
        info.details["bounds"]["torque"] = 2.0  # type: ignore[index]
    assert info.details["durations_s"] == (0.2, 0.1)  # a list becomes a tuple


def test_with_details_and_replace_give_new_objects():
    info = PlanInfo("ocp-jerk", 0.5, 2, 1e-4, details={"iterations": 20})
    more = info.with_details(iterations=21, solver="ipopt")
    assert info.details["iterations"] == 20 and dict(more.details) == {"iterations": 21, "solver": "ipopt"}
    online = info.replace(method="online", status=PlanStatus.NO_DURATION, source="ocp-jerk", reason="r")
    assert (online.method, online.source, online.status, online.rounds) == ("online", "ocp-jerk",
                                                                            PlanStatus.NO_DURATION, 2)


@pytest.mark.parametrize("kwargs, match", [
    (dict(method=""), "PlanInfo.method must be a non-empty str"),
    (dict(method="x", plan_time_s=-1.0), r"plan_time_s = -1.0 s must be >= 0"),
    (dict(method="x", plan_time_s=math.nan), "plan_time_s = nan"),
    (dict(method="x", rounds=-1), "rounds = -1 must be an int >= 0"),
    (dict(method="x", rounds=1.5), "rounds = 1.5"),
    (dict(method="x", margin=-1e-3), "margin = -0.001 must be >= 0"),
    (dict(method="x", status=17), r"status = 17 is not a PlanStatus; valid: OK, BAD_INPUT"),
    (dict(method="x", details=[("a", 1)]), "details must be a mapping, got list"),
    (dict(method="x", details={"margin": 0.1}), "details repeats the field"),
])
def test_bad_fields_are_refused(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        PlanInfo(**kwargs)


def test_a_status_given_as_its_code_is_the_enum():
    assert PlanInfo("online", status=4).status is PlanStatus.NO_DURATION


def test_to_json_is_flat_and_keeps_only_scalars():
    info = PlanInfo("online", 2e-4, 3, 0.0, PlanStatus.OK, "atlas", "",
                    details={"dilation": 1.01, "check": "sampled", "bounds": {"torque": 0.99}, "t": (1, 2),
                             "blend_duration_s": None})
    out = info.to_json()
    assert out == {"method": "online", "plan_time_s": 2e-4, "rounds": 3, "margin": 0.0, "status": "OK",
                   "source": "atlas", "reason": "", "dilation": 1.01, "check": "sampled", "blend_duration_s": None}
    assert json.loads(json.dumps(out)) == out


def test_a_trajectory_takes_a_plan_info_only():
    tr = Transition(5e-3, 30e-3)
    with pytest.raises(InvalidParameterError, match="Trajectory.info must be a PlanInfo, got dict"):
        Trajectory(tr, [0.0, 1.0], [[1.0]], {"method": "x"})
    assert Trajectory(tr, [0.0, 1.0], [[1.0]]).info is None
    assert Trajectory.min_jerk(tr, 1.0).info == PlanInfo("min-jerk")


def test_the_phase_plane_reports_in_it():
    traj = plan_phase_plane(Transition(5e-3, 30e-3), gridpoints=200)
    info = traj.info
    assert isinstance(info, PlanInfo) and info.method == info.source == "phase-plane"
    assert info.rounds >= 1 and info.margin > 0.0 and info.plan_time_s > 0.0 and info.status is PlanStatus.OK
    assert dict(info.details) == {"gridpoints": 200} and traj.warm_start is None
    assert "Trajectory(phase-plane, 5 mm -> 30 mm" in repr(traj)
