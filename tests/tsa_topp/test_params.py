"""Parameter and limit validation, TOML files."""
import math
from dataclasses import fields

import pytest

from tsa_topp import InvalidParameterError, Limits, TSAParams, load_toml, save_toml
from tsa_topp.params import _LIMIT_KEYS, _TSA_KEYS


def test_defaults_are_the_spec_table_in_si():
    p = TSAParams()
    assert (p.length, p.radius, p.mass) == (0.169, 0.78e-3, 2.05)
    assert p.inertia == pytest.approx(15.68e-3 * 1e-4)  # g·cm² -> kg·m²
    assert p.motor_viscous == pytest.approx(2.31e-6)
    assert Limits() == Limits(35e-3, 1000.0, 5.0)


def test_every_field_has_a_toml_key():
    assert {f.name for f in fields(TSAParams)} == set(_TSA_KEYS)
    assert {f.name for f in fields(Limits)} == set(_LIMIT_KEYS)


@pytest.mark.parametrize("kw, match", [
    ({"mass": math.nan}, "mass = nan is not finite"),
    ({"mass": -1.0}, r"mass = -1.0 must be > 0"),
    ({"payload_viscous": -0.1}, "must be >= 0"),
    ({"radius": 0.2}, "below the string length"),
    ({"length": "169"}, "must be a number"),
])
def test_bad_params_are_typed_errors(kw, match):
    with pytest.raises(InvalidParameterError, match=match):
        TSAParams(**kw)


def test_bad_limits():
    with pytest.raises(InvalidParameterError, match="min_tension = 0"):
        Limits(min_tension=0.0)
    with pytest.raises(InvalidParameterError, match="max_torque = inf"):
        Limits(max_torque=math.inf)


def test_toml_round_trip(tmp_path):
    p, lim = TSAParams(mass=1.5, length=0.2), Limits(max_torque=0.03)
    save_toml(tmp_path / "p.toml", p, lim)
    assert load_toml(tmp_path / "p.toml") == (p, lim)
    save_toml(tmp_path / "q.toml", p)
    assert load_toml(tmp_path / "q.toml") == (p, None)


@pytest.mark.parametrize("edit, match", [
    (lambda s: s.replace("mass_kg = 2.05\n", ""), "missing key.*mass_kg"),
    (lambda s: s.replace("mass_kg = 2.05", 'mass_kg = "2 kg"'), "mass must be a number"),
    (lambda s: s.replace("mass_kg = 2.05", "mass_kg = -2.05"), "mass = -2.05 must be > 0"),
    (lambda s: s.replace("mass_kg", "mass_g"), "unknown key.*mass_g"),
    (lambda s: s + "[extra]\n", "unknown table"),
    (lambda s: s.replace("[tsa]", "[tsa"), "not valid TOML"),
])
def test_bad_toml_files(tmp_path, edit, match):
    f = tmp_path / "p.toml"
    save_toml(f, TSAParams())
    f.write_text(edit(f.read_text()))
    with pytest.raises(InvalidParameterError, match=match):
        load_toml(f)


def test_missing_file_is_typed(tmp_path):
    with pytest.raises(InvalidParameterError, match="cannot read"):
        load_toml(tmp_path / "nope.toml")
