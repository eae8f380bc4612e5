"""Parameters, limits and their TOML files (bad values and files: tests/analysis/test_bad_inputs.py)."""
from dataclasses import fields

import pytest

from tsa_topp import InvalidParameterError, Limits, TSAParams, load_toml, model, save_toml
from tsa_topp.params import LIMIT_KEYS, TSA_KEYS, TSA_OPTIONAL_KEYS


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
