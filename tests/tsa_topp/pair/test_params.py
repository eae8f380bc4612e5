"""Pair parameters, limits and their TOML files (bad values and files: tests/analysis/test_bad_inputs.py)."""
import math
from dataclasses import replace

import pytest

from tsa_topp import MIN_CONTRACTION, Limits, TSAParams
from tsa_topp.pair import PairLimits, PairParams, load_pair_toml, save_pair_toml


def test_defaults_are_the_reference_pair_in_si():
    pp, ref = PairParams(), TSAParams()
    assert pp.tsa_1 == pp.tsa_2 == ref
    assert (pp.pulley_radius, pp.rest_contraction) == (12.5e-3, 20e-3)
    # the single testbed's payload reflected through the pulley
    rho = 12.5e-3
    assert pp.joint_inertia == pytest.approx(2.05 * rho**2)
    assert pp.joint_viscous == pytest.approx(7.31 * rho**2)
    assert pp.joint_coulomb == pytest.approx(2.11 * rho)
    assert pp.gravity_torque == pytest.approx(2.05 * 9.81 * rho)
    assert (pp.min_angle, pp.max_angle) == (-1.0, 1.0)
    lim = PairLimits()
    assert lim.sides == (Limits(), Limits()) and lim.max_tensions == (math.inf, math.inf)


def test_angle_range_is_the_joint_range_and_both_strings():
    # X_i in [7.5, 32.5] mm over q in [-1, 1] rad: the joint range binds
    assert PairParams().angle_range == (-1.0, 1.0)
    # X⁰ = 5 mm: string 1 (X₁ = X⁰ + ρ q) reaches 0.1 mm at q = -0.392 rad, string 2 at +0.392 rad
    lo, hi = PairParams(rest_contraction=5e-3).angle_range
    assert lo == pytest.approx((MIN_CONTRACTION - 5e-3) / 12.5e-3) and hi == pytest.approx(-lo)
    # a short string 2 (0.3 L = 30 mm) binds one end by contracting, the other by releasing
    short2 = PairParams(tsa_2=replace(TSAParams(), length=0.1), rest_contraction=25e-3, max_angle=5.0, min_angle=-5.0)
    lo, hi = short2.angle_range
    assert lo == pytest.approx((25e-3 - 0.3 * 0.1) / 12.5e-3)
    assert hi == pytest.approx((25e-3 - MIN_CONTRACTION) / 12.5e-3)


def test_tightened_limits_back_off_both_sides():
    lim = PairLimits(Limits(), Limits(max_torque=30e-3), 50.0, math.inf).tightened(0.01)
    assert lim.side_2.max_torque == pytest.approx(29.7e-3) and lim.side_1.min_tension == pytest.approx(5.05)
    assert lim.max_tension_1 == pytest.approx(49.5) and lim.max_tension_2 == math.inf


@pytest.mark.parametrize("params, limits", [
    (PairParams(), None),
    (PairParams(gravity_torque=0.0, rest_contraction=15e-3), PairLimits.both(Limits(max_torque=30e-3), 60.0)),
    (PairParams(tsa_2=replace(TSAParams(), length=0.15, inertia=2e-6)),
     PairLimits(Limits(), Limits(min_tension=3.0), math.inf, 45.0)),
], ids=["defaults", "one-table-both-sides", "per-side"])
def test_toml_round_trip(tmp_path, params, limits):
    f = tmp_path / "pair.toml"
    save_pair_toml(f, params, limits)
    text = f.read_text()
    assert ("[tsa_1]" in text) == (params.tsa_1 != params.tsa_2)
    got_params, got_limits = load_pair_toml(f)
    assert got_params == params and got_limits == limits
    assert all(line.split(" = ")[0].rsplit("_", 1)[-1] in
               {"m", "kg", "m2", "Nm", "rad", "s", "N", "Nms", "per"} for line in text.splitlines()
               if " = " in line)  # the unit in every key
