"""Parameters, limits and their TOML files (bad values and files: tests/analysis/test_bad_inputs.py)."""
import warnings
from dataclasses import fields

import pytest

from tsa_topp import (InfeasibleTransitionError, InvalidParameterError, Limits, TSAParams, Transition, load_toml, model,
                      save_toml)
from tsa_topp.errors import PlausibilityWarning
from tsa_topp.params import LIMIT_KEYS, TSA_KEYS, TSA_OPTIONAL_KEYS, beyond_plausible


def test_defaults_are_the_spec_table_in_si():
    p = TSAParams()
    assert (p.length, p.radius, p.mass) == (0.169, 0.78e-3, 2.05)
    assert p.inertia == pytest.approx(15.68e-3 * 1e-4)  # g·cm² -> kg·m²
    assert p.motor_viscous == pytest.approx(2.31e-6)
    assert Limits() == Limits(35e-3, 1000.0, 5.0)


def test_every_field_has_a_toml_key():
    assert {f.name for f in fields(TSAParams)} == set(TSA_KEYS) | set(TSA_OPTIONAL_KEYS)
    assert {f.name for f in fields(Limits)} == set(LIMIT_KEYS)


def test_toml_round_trip(tmp_path):
    p, lim = TSAParams(mass=1.5, length=0.2), Limits(max_torque=0.03)
    save_toml(tmp_path / "p.toml", p, lim)
    assert load_toml(tmp_path / "p.toml") == (p, lim)
    save_toml(tmp_path / "q.toml", p)
    assert load_toml(tmp_path / "q.toml") == (p, None)


def test_load_spring_keys_are_optional_and_written_only_when_set(tmp_path):
    save_toml(tmp_path / "p.toml", TSAParams())
    text = (tmp_path / "p.toml").read_text()
    assert "load_stiffness" not in text and "load_free_contraction" not in text  # a payload's file is unchanged
    spring = TSAParams(gravity=0.0, load_stiffness=640.0, load_free_contraction=-0.0125)
    save_toml(tmp_path / "s.toml", spring)
    text = (tmp_path / "s.toml").read_text()
    assert "load_stiffness_N_per_m = 640.0" in text and "load_free_contraction_m = -0.0125" in text
    assert load_toml(tmp_path / "s.toml") == (spring, None)


def test_load_force_is_weight_plus_spring():
    p = TSAParams(mass=2.0, gravity=9.0, load_stiffness=100.0, load_free_contraction=-0.01)
    assert model.load_force(p, 0.02) == pytest.approx(2.0 * 9.0 + 100.0 * 0.03, rel=1e-15)
    assert model.load_force(TSAParams(), 0.02) == TSAParams().mass * TSAParams().gravity  # exactly m g


@pytest.mark.parametrize("kwargs, match", [
    ({"load_stiffness": -1.0}, "load_stiffness = -1.0 must be >= 0"),
    ({"load_free_contraction": float("nan")}, "load_free_contraction = nan must be a finite number"),
    ({"gravity": 0.0}, "nothing loads the string"),
    ({"gravity": -9.81}, "gravity = -9.81 must be >= 0"),
])
def test_bad_load_spring(kwargs, match):
    with pytest.raises(InvalidParameterError, match=match):
        TSAParams(**kwargs)


# --------------------------------------------------------------------------- plausible ranges (docs/model.md §1.4)
def _no_warning(build):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return build()


def test_the_shipped_defaults_and_the_calibration_lie_in_their_plausible_ranges():
    from tsa_topp.analysis.testbed import calibration
    from tsa_topp.devices import SpringReturnParams
    from tsa_topp.pair import PairLimits, PairParams

    for build in (TSAParams, Limits, PairParams, PairLimits, SpringReturnParams,
                  lambda: PairLimits(max_tension_1=60.0, max_tension_2=60.0)):
        _no_warning(build)
    meta = calibration.load()["meta"]
    _no_warning(lambda: TSAParams(**meta["params_SI"]))
    _no_warning(lambda: Limits(**meta["limits_SI"]))


@pytest.mark.parametrize("corner", [0.0, 1.0])
def test_every_corner_of_the_test_problem_spaces_is_plausible(corner):
    # the random problem spaces of the tests and soaks, at their extremes (each draw 0 or 1)
    from tests.support.problems import (N_DRAWS, N_PAIR_DRAWS, N_SPRING_DRAWS, pair_problem_from_unit, problem_from_unit,
                                        spring_problem_from_unit)

    for u6 in (0.0, 1.0):  # nominal and perturbed parameters
        u = [corner] * N_DRAWS
        u[6] = u6
        _no_warning(lambda: problem_from_unit(u))
    _no_warning(lambda: pair_problem_from_unit([corner] * N_PAIR_DRAWS))
    _no_warning(lambda: spring_problem_from_unit([corner] * N_SPRING_DRAWS))


@pytest.mark.parametrize("build, match", [
    (lambda: TSAParams(k_axial=10.02), r"TSAParams.k_axial = 10.02 N is outside the usual range \[100, 1e\+07\] N .* "
                                       r"\(a real device can be; check its unit, did you mean 1.002e\+04 N, i.e. 10.02 kN\?\)"),
    (lambda: TSAParams(gravity=0.0, load_stiffness=640.0, load_free_contraction=-2.5), "load_free_contraction = -2.5 m"),
])
def test_a_value_a_real_device_can_have_is_a_warning_not_an_error(build, match):
    with pytest.warns(PlausibilityWarning, match=match):
        build()


def test_a_spring_preloaded_by_turns_is_a_warning():
    from tsa_topp.devices import SpringReturnParams

    with pytest.warns(PlausibilityWarning, match=r"spring_free_angle = -20 rad .* i.e. -20°"):
        SpringReturnParams(spring_free_angle=-20.0)


def test_beyond_plausible_lifts_the_plausible_ranges_only():
    with pytest.raises(InvalidParameterError, match="did you mean 0.035 N·m"):
        Limits(max_torque=35.0)
    with beyond_plausible():
        assert Limits(max_torque=35.0).max_torque == 35.0
        with pytest.raises(InvalidParameterError, match="beyond 1000 N·m"):  # the arithmetic's range stays
            Limits(max_torque=2e3)
    with pytest.raises(InvalidParameterError):  # and the block ends with it
        Limits(max_torque=35.0)


def test_a_backoff_of_limits_beyond_plausible_is_not_judged_again():
    with beyond_plausible():
        lim = Limits(max_torque=1e3)
    assert lim.tightened(0.01).max_torque == pytest.approx(990.0)


def test_the_least_torque_the_cli_names_is_the_least_that_holds():
    # tests/analysis/test_bad_inputs.py cli-torque-cannot-hold names 18.83 mN·m for 5 -> 30 mm
    Transition(5e-3, 30e-3, limits=Limits(max_torque=18.83e-3))
    with pytest.raises(InfeasibleTransitionError, match="holding torque at the goal"):
        Transition(5e-3, 30e-3, limits=Limits(max_torque=18.82e-3))


def test_toml_messages_name_the_key_and_suggest_the_closest(tmp_path):
    f = tmp_path / "p.toml"
    save_toml(f, TSAParams(), Limits())
    f.write_text(f.read_text().replace("k_axial_N", "k_axail_N"))
    with pytest.raises(InvalidParameterError, match=r"k_axail_N \(did you mean 'k_axial_N'\?\)"):
        load_toml(f)
