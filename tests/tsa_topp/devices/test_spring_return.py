"""The spring-return device: its mapping to the single TSA checked by hand, every registered planner
on its reference move and back, the planner contract on random devices, the CLI."""
import json
import math

import numpy as np
import pytest

from tsa_topp import Limits, model, verify
from tsa_topp.analysis import registry
from tsa_topp.analysis.cli.main import main as cli_main
from tsa_topp.devices import SpringReturnParams, SpringReturnTransition, reference_transitions
from tests.support.contract import run_planner, time_bound
from tests.support.problems import random_spring_problems

SP = SpringReturnParams()


def test_the_mapping_is_the_joint_equation_divided_by_rho():
    rng = np.random.default_rng(3)
    sp = SpringReturnParams(pulley_radius=9e-3, joint_inertia=4e-4, joint_viscous=2e-3, joint_coulomb=0.03,
                            spring_rate=0.15, spring_free_angle=-0.7, contraction_at_zero=6e-3)
    p = sp.tsa()
    for _ in range(50):
        q, qd, qdd, d = rng.uniform(0.0, 2.0), rng.uniform(-20, 20), rng.uniform(-300, 300), rng.choice([-1.0, 1.0])
        # the joint equation by hand: ρ T = I_q q̈ + b_q q̇ + τ_cq sgn + k_s (q − q₀)
        rho_T = 4e-4 * qdd + 2e-3 * qd + 0.03 * d + 0.15 * (q + 0.7)
        X, Xd, Xdd = 6e-3 + 9e-3 * q, 9e-3 * qd, 9e-3 * qdd
        assert model.tension(p, X, Xd, Xdd, d) == pytest.approx(rho_T / 9e-3, rel=1e-12)


def test_reference_rest_and_holding_torque():
    up, down = reference_transitions()
    # at rest: ρ T = k_s (q − q₀) + τ_cq sgn, the reference device 0.1 (q + 1) ± 0.02 over ρ = 12.5 mm
    assert up.rest_tensions == pytest.approx(((0.1 + 0.02) / 0.0125, (0.1 * (1 + math.pi / 2) + 0.02) / 0.0125))
    assert down.rest_tensions == pytest.approx(((0.1 * (1 + math.pi / 2) - 0.02) / 0.0125, (0.1 - 0.02) / 0.0125))
    tr = up.transition
    assert abs(model.motor_torque(tr.params, tr.goal, 0.0, 0.0, 1.0)) < 0.8 * Limits().max_torque
    assert (tr.start, tr.goal) == pytest.approx((0.010, 0.010 + 0.0125 * math.pi / 2), rel=1e-15)


def test_angle_range_ends_are_the_operating_range():
    lo, hi = SP.angle_range
    assert SP.contraction(lo) == pytest.approx(1e-4, rel=1e-12)
    assert SP.contraction(hi) == pytest.approx(0.3 * 0.169, rel=1e-12)
    assert SP.angle(SP.contraction(0.4)) == pytest.approx(0.4, rel=1e-14)


@pytest.mark.parametrize("name", registry.planner_names())
@pytest.mark.parametrize("leg", [0, 1], ids=["0-90", "90-0"])
def test_every_planner_plans_the_reference_move_and_back(name, leg):
    tr = reference_transitions()[leg].transition
    traj = registry.plan(tr, name)
    rep = verify(traj, tr)
    assert rep.feasible, rep.problems
    assert 0.09 < traj.duration < 0.25


@pytest.mark.parametrize("k", range(4))
def test_contract_on_random_devices(k):
    problems = [p for p in random_spring_problems(40, seed=11)]
    built = []
    for p in problems:
        try:
            built.append(p.build())
        except Exception:  # noqa: BLE001 - refused at rest: the soak counts those
            continue
    tr = built[k]
    bound = time_bound(tr)
    for name in registry.planner_names():
        out = run_planner(name, tr, bound)
        assert out.kind != "violation", (name, out.problems, out.message)


def test_cli_plans_the_reference_move(capsys):
    assert cli_main(["plan", "--device", "spring-return", "--json", "--method", "ruckig"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert (rec["device"], rec["from_deg"], rec["to_deg"], rec["method"]) == ("spring-return", 0.0, 90.0, "ruckig")
    assert rec["feasible"] and set(rec["margins"]) >= {"torque", "speed", "tension"}
    assert rec["from_mm"] == pytest.approx(10.0)


def test_cli_angles_and_export(capsys, tmp_path):
    out = tmp_path / "p.csv"
    assert cli_main(["plan", "--device", "spring-return", "--from-deg", "60", "--to-deg", "20",
                     "--export", str(out)]) == 0
    text = capsys.readouterr().out
    assert "60° -> 20°" in text and "feasible   = True" in text
    assert out.read_text().count("\n") > 50
