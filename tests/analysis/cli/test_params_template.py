"""``tsa-topp params --template`` and the example files: every key with its unit, reference value and
plausible range; each file reads back as the reference device and plans; examples/ is the template."""
from __future__ import annotations

import json
import re
import tomllib
from pathlib import Path

import pytest

from tsa_topp import InvalidParameterError, Limits, TSAParams, load_toml
from tsa_topp.analysis.cli.main import main
from tsa_topp.analysis.cli.params import DEVICES, template
from tsa_topp.devices.spring_return import SpringReturnParams, load_spring_return_toml, save_spring_return_toml
from tsa_topp.pair import PairLimits, PairParams, load_pair_toml

ROOT = Path(__file__).resolve().parents[3]
LOADERS = {"single": (load_toml, TSAParams()), "pair": (load_pair_toml, PairParams()),
           "spring-return": (load_spring_return_toml, SpringReturnParams())}
REFERENCE_LIMITS = {"single": Limits(), "pair": PairLimits(), "spring-return": Limits()}


@pytest.mark.parametrize("device", DEVICES)
def test_the_template_reads_back_as_the_reference_device(tmp_path, device):
    f = tmp_path / "t.toml"
    f.write_text(template(device))
    load, reference = LOADERS[device]
    params, limits = load(f)
    assert params == reference  # written to 10 significant digits: the reference values exactly
    assert limits == REFERENCE_LIMITS[device]


@pytest.mark.parametrize("device", DEVICES)
def test_every_key_has_its_unit_value_and_plausible_range(device):
    text = template(device)
    keys = [k for table in tomllib.loads(text).values() for k in table]
    for key in keys:
        line = next(ln for ln in text.splitlines() if ln.startswith(f"{key} = "))
        assert re.search(r"# .*\[[^\]]+\]; (plausible .* \S+|any value)", line), line
    assert "[limits]" in text and "plausible" in text


@pytest.mark.parametrize("device", DEVICES)
def test_the_shipped_examples_are_the_templates(device):
    assert (ROOT / "examples" / f"{device}.toml").read_text() == template(device)


def test_params_template_prints_or_writes(tmp_path, capsys):
    assert main(["params", "--template"]) == 0
    assert capsys.readouterr().out == template("single")
    out = tmp_path / "mine.toml"
    assert main(["params", "--template", "--device", "spring-return", "--out", str(out)]) == 0
    assert f"then tsa-topp plan --device spring-return --params {out}" in capsys.readouterr().out
    assert out.read_text() == template("spring-return")
    assert main(["params", "--template", "--out", "/nonexistent/dir/x.toml"]) == 2
    assert capsys.readouterr().err.strip() == "tsa-topp: error: cannot write /nonexistent/dir/x.toml: No such file or directory"


def test_a_spring_return_file_plans_and_its_errors_name_table_and_key(tmp_path, capsys):
    f = tmp_path / "sr.toml"
    save_spring_return_toml(f, SpringReturnParams(spring_rate=0.12), Limits(max_torque=0.03))
    assert load_spring_return_toml(f) == (SpringReturnParams(spring_rate=0.12), Limits(max_torque=0.03))
    assert main(["plan", "--device", "spring-return", "--params", str(f), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["params_file"] == str(f) and rec["limits"]["max_torque_Nm"] == 0.03
    f.write_text(f.read_text().replace("pulley_radius_m = 0.0125", "pulley_radius_m = 12.5"))
    with pytest.raises(InvalidParameterError, match=r"sr.toml: \[joint\] pulley_radius_m = 12.5 m is outside the plausible "
                                                    r"range .* did you mean 0.0125 m, i.e. 12.5 mm\?"):
        load_spring_return_toml(f)
    f.write_text(f.read_text().replace("spring_rate_Nm_per_rad", "spring_rat_Nm_per_rad"))
    with pytest.raises(InvalidParameterError, match=r"unknown key\(s\) in \[joint\]: spring_rat_Nm_per_rad \(did you mean "
                                                    r"'spring_rate_Nm_per_rad'\?\)"):
        load_spring_return_toml(f)
    f.write_text("[tsa]\n")
    with pytest.raises(InvalidParameterError, match=r"missing table \[joint\]"):
        load_spring_return_toml(f)
