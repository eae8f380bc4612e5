"""Parameters, limits and their TOML files (bad values and files: tests/analysis/test_bad_inputs.py)."""
from dataclasses import fields

import pytest

from tsa_topp import Limits, TSAParams, load_toml, save_toml
from tsa_topp.params import LIMIT_KEYS, TSA_KEYS


def test_defaults_are_the_spec_table_in_si():
    p = TSAParams()
    assert (p.length, p.radius, p.mass) == (0.169, 0.78e-3, 2.05)
    assert p.inertia == pytest.approx(15.68e-3 * 1e-4)  # g·cm² -> kg·m²
    assert p.motor_viscous == pytest.approx(2.31e-6)
    assert Limits() == Limits(35e-3, 1000.0, 5.0)


def test_every_field_has_a_toml_key():
    assert {f.name for f in fields(TSAParams)} == set(TSA_KEYS)
    assert {f.name for f in fields(Limits)} == set(LIMIT_KEYS)


def test_toml_round_trip(tmp_path):
    p, lim = TSAParams(mass=1.5, length=0.2), Limits(max_torque=0.03)
    save_toml(tmp_path / "p.toml", p, lim)
    assert load_toml(tmp_path / "p.toml") == (p, lim)
    save_toml(tmp_path / "q.toml", p)
    assert load_toml(tmp_path / "q.toml") == (p, None)
