"""The rig facts and the headline are properties of the rig, not of a BLAS kernel's last bits:
``tsa-topp facts --json`` of the default rig under several OpenBLAS kernels (OPENBLAS_CORETYPE)
gives the same admissibility, and every headline median of one kernel lies within the p5–p95
interval of every other."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

pytestmark = pytest.mark.slow

#: None: OPENBLAS_CORETYPE unset (the machine's own kernel)
KERNELS = (None, "Haswell", "SandyBridge", "Prescott")


def _facts(kernel: str | None) -> dict:
    env = dict(os.environ)
    env.pop("OPENBLAS_CORETYPE", None)
    if kernel is not None:
        env["OPENBLAS_CORETYPE"] = kernel
    proc = subprocess.run([sys.executable, "-m", "tsa_topp.analysis.cli", "facts", "--json"], env=env,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode in (0, 3), proc.stderr
    return json.loads(proc.stdout)


def test_facts_and_headline_agree_between_blas_kernels():
    first = _facts(KERNELS[0])          # alone: it fills the session's atlas cache the others read
    with ThreadPoolExecutor(2) as pool:
        results = [first, *pool.map(_facts, KERNELS[1:])]
    assert all(r["admissible"] for r in results), [(r["fails"], r["facts"]) for r in results]
    assert {json.dumps(r["rig"], sort_keys=True) for r in results} == {json.dumps(first["rig"], sort_keys=True)}
    planners = set(first["headline"])
    assert {"ocp-jerk", "online"} <= planners
    for a in results:
        assert set(a["headline"]) == planners
        for b in results:
            for name in planners:
                for key in ("kappa_t", "kappa_P"):
                    lo, hi = b["headline"][name][key]["interval"]
                    assert lo - 1e-9 <= a["headline"][name][key]["median"] <= hi + 1e-9, (name, key)


def test_facts_exit_code_is_the_verdict(capsys):
    from tsa_topp.analysis.cli.main import main

    # the previous default rig (ζ_s 0.4) ends its 20 -> 5 mm moves at the edge of the band: not admissible
    assert main(["facts", "--damping", "0.4", "--realizations", "4", "--json"]) == 3
    rec = json.loads(capsys.readouterr().out)
    assert rec["admissible"] is False and rec["fails"] == "F4" and rec["facts"]["F4"]["pass"] is False
    assert rec["facts"]["F4"]["margin"] < 0.2 and rec["realizations"] == 4
    # twice the identified friction is refused by the dead-band bound before any simulation
    assert main(["facts", "--coulomb-scale", "2", "--realizations", "2"]) == 3
    out = capsys.readouterr().out
    assert "F4-bound FAILS" in out and "F2       not judged" in out and out.rstrip().endswith("F4 fails")
