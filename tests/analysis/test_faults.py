"""Faults a demanding user meets (issue 21): one table, the exact outcome of each.

A fault is not bad input (that table is tests/analysis/test_bad_inputs.py): an atlas cache file
damaged on disk, a lazy query racing a ``prepare``, a cache that cannot be written, a writer killed
during its save, a reader that closes the pipe, a full disk, strokes at and below the minimum,
limits and devices at the edge of what the planners represent. Each row below is a test case (its
id is the first column; ``test_the_table_lists_every_case`` keeps the table and the cases in step).
The outcomes:

- *rebuilt*: the file is discarded with exactly one warning naming why, the move is planned from
  the atlas again — bit for bit the plan the intact file gave — verify passes, and the file left
  on disk reads back valid;
- a typed error naming the quantity, its value and its bound; at the CLI one line on stderr and the
  exit code of analysis/cli/exit_codes.py (0 ok, 2 bad input, 3 infeasible or refused, 141 closed
  pipe).

The atlas rows share one prepared small atlas (2 positions x 3 twists: 12 nodes), copied and
damaged per row; a rebuild computes the four corners of one cell.

The atlas cache (a copy of the prepared file, damaged; then 10 -> 20 mm planned from it)
==========================================================================================
=====================================  ========================================  ==========================
id                                     fault                                     outcome
=====================================  ========================================  ==========================
cache-truncated                        the file cut to 1,000 bytes               rebuilt ("BadZipFile")
cache-tail-cut                         its last 10 bytes cut                     rebuilt ("BadZipFile")
cache-empty                            0 bytes                                   rebuilt ("EOFError")
cache-bytes-flipped                    64 bytes inverted mid-file                rebuilt ("Bad CRC-32")
cache-not-an-npz                       text where the zip should be              rebuilt ("ValueError")
cache-stale-checksum                   coefficients x 1.3, checksum kept         rebuilt ("checksum")
cache-missing-array                    no t_f (checksum redone)                  rebuilt ("arrays")
cache-coeffs-perturbed                 coefficients x 1.3 (checksum redone)      rebuilt ("not a monotone rest-to-rest")
cache-tf-tripled                       t_f x 3 (checksum redone)                 rebuilt ("outside [t_f*")
cache-nan-coeffs                       NaN coefficients (checksum redone)        rebuilt ("not finite")
cache-short-coeffs                     50 pieces, not 100 (checksum redone)      rebuilt ("has shape")
cache-bad-status                       a status code 7 (checksum redone)         rebuilt ("status codes")
cache-other-device                     another device's file under this name     rebuilt ("another configuration")
cache-lazy-equals-prepared             moves planned lazily, in reverse order    each the prepared atlas's plan
cache-race                             prepare in another process, meanwhile     the prepared plans; the file
                                       lazy queries in this one                  holds the prepared nodes
cache-unwritable                       TSA_TOPP_CACHE is a file                  planned from memory, 1 warning
cache-killed-save                      SIGKILL inside a save                     the old file intact and read;
                                                                                 the orphan deleted once old
cache-young-temporary                  a temporary file younger than ORPHAN_AGE  kept (a live writer's)
cache-node-checked-on-write            ocp-jerk nodes outside [t_f*, (1+b) t_f*]  refused, 1 warning each, the
                                       (patched)                                 file written reads back valid
online-blend-checked                   a blend whose end is off (patched)        the exact ocp-jerk, the reason
=====================================  ========================================  ==========================

The command line
================
=====================================  ========================================  ==========================
cli-cache-truncated                    plan --method online, its atlas cut       exit 0, 1 line "discarded"
cli-cache-unwritable                   plan --method online, cache a file        exit 0, 1 line "in memory"
cli-plan-of-another-move               a planner answering another move          exit 3, "fails verify"
cli-closed-pipe                        stdout's reader gone                      exit 141, stderr empty
cli-full-disk                          stdout is /dev/full                       exit 2, "cannot write the output"
cli-goal-huge                          --to 1e308                                exit 2, one short line
cli-speed-huge                         --speed 1e308                             exit 2, "beyond 1e+06 rad/s"
cli-torque-huge                        --torque 1e308                            exit 2, "beyond 1e+06 mN·m"
cli-tension-tiny                       --tension-min 1e-300                      exit 2, "below 1e-06 N"
cli-stroke-tiny                        --from 20 --to 20.00000001 (10 pm)        exit 2, "stroke |--to - --from|"
cli-pair-stroke-tiny                   --from-deg 10 --to-deg 10.0001            exit 2, "stroke |--to-deg - --from-deg|"
cli-pair-gravity-huge                  a pair file with G₀ = 1e308 N·m           exit 3, "not finite", no warning
cli-help-exit-codes                    --help                                    lists every exit code
=====================================  ========================================  ==========================

Strokes (MIN_STROKE = 0.1 µm, the verifier's end tolerance) and extreme values
==============================================================================
=====================================  ========================================  ==========================
stroke-10pm                            20 mm -> 20 mm + 10 pm                    Invalid: "must exceed MIN_STROKE"
stroke-1nm                             0.1 mm -> 0.1 mm + 1 nm                   Invalid: "must exceed MIN_STROKE"
stroke-10nm                            0.1 mm -> 0.1 mm + 10 nm                  Invalid: "must exceed MIN_STROKE"
stroke-at-minimum                      20 mm -> 20 mm + 0.999999 MIN_STROKE      Invalid: "must exceed MIN_STROKE"
stroke-above-minimum[<name>]           1.5 MIN_STROKE up from 0.1 mm, down       every planner: within its
                                       from 45 mm                                promise, or a typed refusal
pair-stroke-at-minimum                 0 -> min_stroke (8e-6 rad)                Invalid: "must exceed"
pair-stroke-above-minimum[<name>]      0.2 rad -> 0.2 rad + 1.5 min_stroke       every pair planner: within its
                                                                                 promise, or a typed refusal
limits-speed-huge                      Limits(max_speed=1e308)                   Invalid: "beyond 1e+06 rad/s"
limits-torque-huge                     Limits(max_torque=1e308)                  Invalid: "beyond 1000 N·m"
limits-tension-tiny                    Limits(min_tension=1e-12)                 Invalid: "below 1e-06 N"
limits-at-the-edges[<name>]            5 -> 30 mm at 1e6 rad/s and 1e3 N·m       every planner: within its
                                                                                 promise, or a typed refusal
pair-gravity-huge                      PairParams(gravity_torque=1e308)          Infeasible: "not finite", no warning
pair-gravity-huge-negative             PairParams(gravity_torque=-1e308)         Infeasible: "not finite", no warning
=====================================  ========================================  ==========================
"""
from __future__ import annotations

import logging
import os
import re
import signal
import subprocess
import sys
import time
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from tsa_topp import (MIN_CONTRACTION, MIN_STROKE, InfeasibleTransitionError, InvalidParameterError, Limits,
                      PlanStatus, TSAParams, Transition, verify)
from tsa_topp.params import beyond_plausible
from tsa_topp.analysis import registry
from tsa_topp.analysis.cli.exit_codes import ExitCode
from tsa_topp.analysis.cli.main import main as cli_main
from tsa_topp.online import CACHE_ENV, Atlas, AtlasSpec, plan_online, prepare
from tsa_topp.online import cache
from tsa_topp.online.atlas import Blend
from tsa_topp.pair import PairLimits, PairParams, PairTransition, save_pair_toml

from ..support.contract import run_planner, time_bound

Invalid = InvalidParameterError
SMALL = AtlasSpec(positions=2, strokes=3)
MOVE = Transition(10e-3, 20e-3)
MOVES = (MOVE, Transition(40e-3, 3e-3), Transition(2e-3, 2.5e-3))


def _plan(move: Transition = MOVE):
    return plan_online(move, atlas=SMALL)


@pytest.fixture(scope="module")
def prepared(module_atlas_cache):
    """The small atlas prepared in the module's cache: (its file's bytes, the plans of MOVES)."""
    at = prepare(TSAParams(), Limits(), atlas=SMALL)
    plans = [_plan(m) for m in MOVES]
    assert at.complete and all(p.info.source == "atlas" for p in plans)
    return cache.path_of(at.description).read_bytes(), plans


def _the_file(where: Path) -> Path:
    (f,) = where.glob("atlas-*.npz")
    return f


def _rewrite(edit):
    """A damage that keeps the file a valid npz: edit the arrays, write them back with a checksum
    recomputed over the edited arrays (so that only the structural check can tell)."""
    def damage(f: Path) -> None:
        with np.load(f) as data:
            arrays = {k: data[k] for k in data.files}
        description = arrays.pop("description")
        arrays.pop("checksum")
        arrays = edit(arrays)
        np.savez(f, description=description, checksum=np.array(cache.checksum(arrays)), **arrays)
    return damage


def _stale(edit):
    """A damage that keeps the stored checksum (the arrays edited behind its back)."""
    def damage(f: Path) -> None:
        with np.load(f) as data:
            arrays = {k: data[k] for k in data.files}
        np.savez(f, **{**arrays, **edit(arrays)})
    return damage


def _flip(f: Path) -> None:
    b = bytearray(f.read_bytes())
    mid = len(b) // 2
    b[mid:mid + 64] = bytes(x ^ 0xFF for x in b[mid:mid + 64])
    f.write_bytes(bytes(b))


def _nan_coeffs(a):
    a["coeffs"] = np.where((a["status"] == 1)[..., None, None], np.nan, a["coeffs"])
    return a


def _bad_status(a):
    a["status"] = a["status"].copy()
    a["status"].flat[0] = 7
    return a


def _other_device(f: Path) -> None:
    """Another device's file (a heavier payload) copied under this one's name: whole and checksummed."""
    desc = cache.describe(replace(TSAParams(), mass=3.0), Limits(), 0.05, SMALL)
    with np.load(f) as data:
        arrays = {k: data[k] for k in data.files if k not in ("description", "checksum")}
    np.savez(f, description=np.array(desc), checksum=np.array(cache.checksum(arrays)), **arrays)


#: id -> (damage of the file, what the one warning names)
DAMAGES = {
    "cache-truncated": (lambda f: os.truncate(f, 1000), "BadZipFile"),
    "cache-tail-cut": (lambda f: os.truncate(f, f.stat().st_size - 10), "BadZipFile"),
    "cache-empty": (lambda f: os.truncate(f, 0), "EOFError"),
    "cache-bytes-flipped": (_flip, "Bad CRC-32"),
    "cache-not-an-npz": (lambda f: f.write_text("not an atlas\n"), "ValueError: This file contains pickled"),
    "cache-stale-checksum": (_stale(lambda a: {"coeffs": a["coeffs"] * 1.3}), "its checksum does not match"),
    "cache-missing-array": (_rewrite(lambda a: {k: v for k, v in a.items() if k != "t_f"}), "arrays coeffs, status, t_f_star, not"),
    "cache-coeffs-perturbed": (_rewrite(lambda a: {**a, "coeffs": a["coeffs"] * 1.3}), "not a monotone rest-to-rest move"),
    "cache-tf-tripled": (_rewrite(lambda a: {**a, "t_f": a["t_f"] * 3.0}), r"t_f is outside [t_f*, (1 + b) t_f*]"),
    "cache-nan-coeffs": (_rewrite(_nan_coeffs), "a computed node is not finite"),
    "cache-short-coeffs": (_rewrite(lambda a: {**a, "coeffs": a["coeffs"][..., :50]}), "coeffs has shape (2, 2, 3, 4, 50)"),
    "cache-bad-status": (_rewrite(_bad_status), "status codes other than"),
    "cache-other-device": (_other_device, "it describes another configuration"),
}


@pytest.mark.parametrize("case", list(DAMAGES))
def test_a_damaged_cache_file_is_discarded_rebuilt_and_planned_from(prepared, tmp_path, monkeypatch, caplog, case):
    intact, plans = prepared
    damage, why = DAMAGES[case]
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    f = tmp_path / "atlas.npz"
    f.write_bytes(intact)
    f = f.rename(cache.path_of(cache.describe(TSAParams(), Limits(), 0.05, SMALL)))
    damage(f)
    with caplog.at_level(logging.WARNING):
        traj = _plan()
    warned = [r.getMessage() for r in caplog.records]
    assert len(warned) == 1 and "discarded the atlas cache file" in warned[0] and why in warned[0], warned
    assert traj.info.source == "atlas" and verify(traj).feasible
    assert np.array_equal(traj.coeffs, plans[0].coeffs) and traj.duration == plans[0].duration
    caplog.clear()
    again = Atlas(TSAParams(), Limits(), 0.05, SMALL)  # the file the rebuild left reads back valid
    assert again.origin == "disk" and not caplog.records


def test_lazy_queries_in_any_order_give_the_prepared_plans(prepared, tmp_path, monkeypatch):  # cache-lazy-equals-prepared
    _, plans = prepared
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    for move, ref in reversed(list(zip(MOVES, plans))):
        traj = _plan(move)
        assert np.array_equal(traj.coeffs, ref.coeffs) and traj.duration == ref.duration


_PREPARE = "from tsa_topp import Limits, TSAParams; from tsa_topp.online import AtlasSpec, prepare; " \
           "prepare(TSAParams(), Limits(), atlas=AtlasSpec(positions=2, strokes=3))"


def test_a_lazy_query_racing_prepare_gets_the_prepared_plans(prepared, tmp_path, monkeypatch):  # cache-race
    intact, plans = prepared
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    other = subprocess.Popen([sys.executable, "-c", _PREPARE], cwd=tmp_path, env={**os.environ},
                             stderr=subprocess.PIPE, text=True)
    try:
        got = [_plan(m) for m in MOVES]
    finally:
        _, err = other.communicate(timeout=120)
    assert other.returncode == 0, err
    for traj, ref in zip(got, plans):
        assert np.array_equal(traj.coeffs, ref.coeffs) and traj.duration == ref.duration
    # whichever process saved last, the file holds the prepared atlas's numbers
    at = Atlas(TSAParams(), Limits(), 0.05, SMALL)
    (tmp_path / "ref").mkdir()
    monkeypatch.setenv(CACHE_ENV, str(tmp_path / "ref"))
    cache.path_of(at.description).write_bytes(intact)
    ref = Atlas(TSAParams(), Limits(), 0.05, SMALL)
    assert at.origin == ref.origin == "disk" and at.complete
    for name in ("status", "t_f", "t_f_star", "coeffs"):
        assert np.array_equal(getattr(at, name), getattr(ref, name), equal_nan=True), name


def test_an_unwritable_cache_plans_from_memory_with_one_warning(prepared, tmp_path, monkeypatch, caplog):  # cache-unwritable
    _, plans = prepared
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(CACHE_ENV, str(blocker))
    with caplog.at_level(logging.WARNING):
        traj = _plan()
        second = _plan(MOVES[1])  # more nodes computed and not saved: no second warning
    warned = [r.getMessage() for r in caplog.records]
    assert len(warned) == 1 and "is not writable" in warned[0] and "from the atlas in memory" in warned[0], warned
    assert traj.info.source == second.info.source == "atlas"
    assert np.array_equal(traj.coeffs, plans[0].coeffs) and verify(traj).feasible


_KILLED_SAVE = """
import os, signal
import numpy as np
from tsa_topp import Limits, TSAParams
from tsa_topp.online import Atlas, AtlasSpec
from tsa_topp.online import cache

def dying_savez(fh, **arrays):  # half a file written, then the process is killed
    fh.write(b"PK" + bytes(1000))
    fh.flush()
    os.kill(os.getpid(), signal.SIGKILL)

cache.np.savez = dying_savez
Atlas(TSAParams(), Limits(), 0.05, AtlasSpec(positions=2, strokes=3)).save()
"""


def test_a_writer_killed_in_its_save_leaves_the_old_file_and_an_orphan_later_deleted(prepared, tmp_path, monkeypatch,
                                                                                      caplog):  # cache-killed-save
    intact, plans = prepared
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    f = cache.path_of(cache.describe(TSAParams(), Limits(), 0.05, SMALL))
    f.write_bytes(intact)
    killed = subprocess.run([sys.executable, "-c", _KILLED_SAVE], cwd=tmp_path, env={**os.environ})
    assert killed.returncode == -signal.SIGKILL
    (orphan,) = tmp_path.glob(".atlas-*.npz")
    assert f.read_bytes() == intact
    with caplog.at_level(logging.WARNING):
        traj = _plan()
    assert not caplog.records and np.array_equal(traj.coeffs, plans[0].coeffs)
    assert orphan.exists()  # young: it could be a live writer's
    old = time.time() - cache.ORPHAN_AGE - 1.0
    os.utime(orphan, (old, old))
    Atlas(TSAParams(), Limits(), 0.05, SMALL)
    assert not orphan.exists() and f.read_bytes() == intact


def test_a_young_temporary_file_is_kept(tmp_path, monkeypatch):  # cache-young-temporary
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    young = tmp_path / ".atlas-live.npz"
    young.write_bytes(b"a writer is writing this")
    cache.load(cache.describe(TSAParams(), Limits(), 0.05, SMALL))
    assert young.exists()


def test_a_node_the_read_check_would_reject_is_refused_when_computed(tmp_path, monkeypatch, caplog):
    # cache-node-checked-on-write: were such a node stored, every read would discard the whole file
    import tsa_topp.ocp

    real = tsa_topp.ocp.plan_ocp_jerk

    def wrong_reference(*args, **kwargs):
        traj = real(*args, **kwargs)
        # t_f = 1.05 / 1.2 = 0.875 of it: below t_f*
        traj.info = traj.info.with_details(t_f_star_s=1.2 * traj.info.details["t_f_star_s"])
        return traj

    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    monkeypatch.setattr(tsa_topp.ocp, "plan_ocp_jerk", wrong_reference)
    with caplog.at_level(logging.WARNING):
        traj = _plan()
    warned = [r.getMessage() for r in caplog.records]
    assert len(warned) == 4 and all("refused: a node's t_f is outside [t_f*, (1 + b) t_f*]" in w for w in warned)
    assert traj.info.source == "ocp-jerk" and traj.info.reason == "a corner of its cell was refused"
    assert traj.info.status == PlanStatus.CORNER_REFUSED
    caplog.clear()
    again = Atlas(TSAParams(), Limits(), 0.05, SMALL)
    assert again.origin == "disk" and not caplog.records and np.sum(again.status == -1) == 4


def test_the_online_planner_checks_rest_and_monotony_of_every_blend(prepared, tmp_path, monkeypatch):  # online-blend-checked
    intact, _ = prepared
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    cache.path_of(cache.describe(TSAParams(), Limits(), 0.05, SMALL)).write_bytes(intact)
    real = Atlas.blend

    def off(self, transition):  # the end of s off by 1e-3: X misses the goal by 10 µm
        b = real(self, transition)
        c = b.coeffs.copy()
        c[3, 1:] *= 1.0 + 1e-3
        c[:, -1] *= 1.0 + 1e-3
        return Blend(c, b.duration, b.cell)

    monkeypatch.setattr(Atlas, "blend", off)
    traj = _plan()
    assert traj.info.source == "ocp-jerk" and verify(traj).feasible
    assert "not a monotone rest-to-rest move" in traj.info.reason and "goal_position_m" in traj.info.reason
    assert traj.info.status == PlanStatus.NOT_MONOTONE


# --------------------------------------------------------------------------- the command line
def _cli(capsys, argv) -> tuple[int, str, str]:
    try:
        code = cli_main(argv)
    except SystemExit as exc:  # argparse's own exits (--help)
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err


ONLINE = ["plan", "--from", "5", "--to", "30", "--method", "online"]


def test_cli_a_truncated_atlas_is_one_line_and_a_good_plan(tmp_path, monkeypatch, capsys):  # cli-cache-truncated
    monkeypatch.setenv(CACHE_ENV, str(tmp_path))
    code, first, _ = _cli(capsys, ONLINE)
    assert code == 0
    os.truncate(_the_file(tmp_path), 1000)
    res = _subprocess(ONLINE, tmp_path, stdout=subprocess.PIPE)  # a new process reads the file
    lines = res.stderr.strip().splitlines()
    assert res.returncode == ExitCode.OK and "feasible   = True" in res.stdout
    def t_f(summary):
        return next(line for line in summary.splitlines() if "t_f " in line).split("(")[0]

    assert t_f(res.stdout) == t_f(first)  # the same t_f
    assert len(lines) == 1 and "discarded the atlas cache file" in lines[0] and "BadZipFile" in lines[0], lines


def test_cli_an_unwritable_cache_plans_with_one_warning(tmp_path, monkeypatch, capsys, caplog):  # cli-cache-unwritable
    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv(CACHE_ENV, str(blocker))
    with caplog.at_level(logging.WARNING):
        code, out, err = _cli(capsys, ONLINE)
    assert code == ExitCode.OK and "feasible   = True" in out
    assert len(caplog.records) == 1 and "planning from the atlas in memory" in caplog.records[0].getMessage()


def test_cli_a_plan_of_another_move_exits_3(monkeypatch, capsys):  # cli-plan-of-another-move
    real = registry.plan

    def wrong(tr, method, **options):  # a planner that answers 5 -> 29 mm when asked 5 -> 30 mm
        return real(Transition(tr.start, tr.goal - 1e-3, tr.params, tr.limits), method, **options)

    monkeypatch.setattr(registry, "plan", wrong)
    code, out, err = _cli(capsys, ["plan", "--from", "5", "--to", "30"])
    assert code == ExitCode.INFEASIBLE and "feasible   = False" in out
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "fails verify for the move requested: goal_position_m error 0.001 m" in lines[0]


def _subprocess(argv, tmp_path, **kw):
    return subprocess.run([sys.executable, "-m", "tsa_topp.analysis.cli", *argv], cwd=tmp_path, stderr=subprocess.PIPE,
                          text=True, **kw)


def test_cli_a_closed_pipe_ends_quietly(tmp_path):  # cli-closed-pipe
    read, write = os.pipe()
    os.close(read)  # the reader is gone before the first line (tsa-topp plan | head -0)
    try:
        res = _subprocess(["plan", "--from", "5", "--to", "30"], tmp_path, stdout=write)
    finally:
        os.close(write)
    assert res.returncode == ExitCode.CLOSED_PIPE == 141 and res.stderr == ""


@pytest.mark.skipif(not Path("/dev/full").exists(), reason="needs /dev/full")
def test_cli_a_full_disk_is_one_line(tmp_path):  # cli-full-disk
    with open("/dev/full", "w") as full:
        res = _subprocess(["plan", "--from", "5", "--to", "30"], tmp_path, stdout=full)
    lines = res.stderr.strip().splitlines()
    assert res.returncode == ExitCode.BAD_INPUT and len(lines) == 1
    assert lines[0] == "tsa-topp: error: cannot write the output: No space left on device"


def _pair_file(tmp_path, gravity: float) -> str:
    f = tmp_path / "pair.toml"
    save_pair_toml(f, PairParams(gravity_torque=gravity), PairLimits())
    return str(f)


PAIR = ["plan", "--device", "pair", "--from-deg", "-45", "--to-deg", "45"]
CLI = {
    "cli-goal-huge": (["plan", "--from", "5", "--to", "1e308"], 2, "--to = 1e+308 mm (5.92e+307% contraction) is outside"),
    "cli-speed-huge": (["plan", "--from", "5", "--to", "30", "--speed", "1e308"], 2,
                       "--speed = 1e+308 rad/s is beyond 1e+06 rad/s"),
    "cli-torque-huge": (["plan", "--from", "5", "--to", "30", "--torque", "1e308"], 2,
                        "--torque = 1e+308 mN·m is beyond 1e+06 mN·m"),
    "cli-tension-tiny": (["plan", "--from", "5", "--to", "30", "--tension-min", "1e-300"], 2,
                         "--tension-min = 1e-300 N is below 1e-06 N"),
    "cli-stroke-tiny": (["plan", "--from", "20", "--to", "20.00000001"], 2,
                        "stroke |--to - --from| = 1e-08 mm must exceed MIN_STROKE = 0.0001 mm"),
    "cli-pair-stroke-tiny": (["plan", "--device", "pair", "--from-deg", "10", "--to-deg", "10.0001"], 2,
                             "stroke |--to-deg - --from-deg| = 0.0001° must exceed 0.000458°"),
    "cli-pair-gravity-huge": (PAIR + ["--params", "@gravity"], 3,
                              "holding torque_1 at the start (-0.7854 rad (-45°)) is not finite"),
}


@pytest.mark.parametrize("case", list(CLI))
def test_cli_extremes_are_one_short_line_and_their_code(tmp_path, capsys, case):
    argv, code, needle = CLI[case]
    argv = [_pair_file(tmp_path, 1e308) if a == "@gravity" else a for a in argv]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no RuntimeWarning on the way (overflow, invalid value)
        got, out, err = _cli(capsys, argv)
    lines = err.strip().splitlines()
    assert got == code and out == "" and len(lines) == 1 and needle in lines[0], (got, err)
    assert len(lines[0]) < 300 and not re.search(r"\d{20}", lines[0])  # no 300-digit numbers


def test_cli_help_lists_the_exit_codes(capsys):  # cli-help-exit-codes
    code, out, _ = _cli(capsys, ["--help"])
    assert code == 0
    for c in ExitCode:
        assert re.search(rf"^\s+{int(c)}\s+\S", out, re.M), (c, out)


# --------------------------------------------------------------------------- strokes and extremes
def _refused(call, error, match):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(error, match=match) as info:
            call()
    assert type(info.value) is error and "\n" not in str(info.value)


LIBRARY = {
    "stroke-10pm": (lambda: Transition(20e-3, 20e-3 + 1e-11), Invalid,
                    r"stroke \|goal - start\| = 1e-08 mm must exceed MIN_STROKE = 0.0001 mm"),
    "stroke-1nm": (lambda: Transition(MIN_CONTRACTION, MIN_CONTRACTION + 1e-9), Invalid, "must exceed MIN_STROKE"),
    "stroke-10nm": (lambda: Transition(MIN_CONTRACTION, MIN_CONTRACTION + 1e-8), Invalid, "must exceed MIN_STROKE"),
    "stroke-at-minimum": (lambda: Transition(20e-3, 20e-3 + MIN_STROKE * (1 - 1e-6)), Invalid, "must exceed MIN_STROKE"),
    "pair-stroke-at-minimum": (lambda: PairTransition(0.0, PairTransition.min_stroke(PairParams())), Invalid,
                               r"must exceed MIN_STROKE / pulley_radius = 8e-06 rad \(0.000458°\)"),
    "limits-speed-huge": (lambda: Limits(max_speed=1e308), Invalid, r"max_speed = 1e\+308 rad/s is beyond 1e\+06 rad/s"),
    "limits-torque-huge": (lambda: Limits(max_torque=1e308), Invalid, r"max_torque = 1e\+308 N·m is beyond 1000 N·m"),
    "limits-tension-tiny": (lambda: Limits(min_tension=1e-12), Invalid, "min_tension = 1e-12 N is below 1e-06 N"),
    "pair-gravity-huge": (lambda: PairTransition(-0.5, 0.5, PairParams(gravity_torque=1e308)), InfeasibleTransitionError,
                          r"holding torque_1 at the start .* is not finite .* beyond max_torque_1 = 35 mN·m"),
    "pair-gravity-huge-negative": (lambda: PairTransition(-0.5, 0.5, PairParams(gravity_torque=-1e308)),
                                   InfeasibleTransitionError, r"holding torque_\d at the start .* is not finite"),
}


@pytest.mark.parametrize("case", list(LIBRARY))
def test_strokes_and_extremes_beyond_what_is_planned_are_refused_typed(case):
    _refused(*LIBRARY[case])


def _planned_or_refused_typed(out):
    assert out.kind in ("planned", "refused"), (out.planner, out.kind, out.problems)


EDGE_MOVES = {
    "up from 0.1 mm": Transition(MIN_CONTRACTION, MIN_CONTRACTION + 1.5 * MIN_STROKE),
    "down from 45 mm": Transition(45e-3, 45e-3 - 1.5 * MIN_STROKE),
}
with beyond_plausible():  # far beyond any motor on purpose: the arithmetic's edge, not a device
    EDGE_MOVES.update({"1e6 rad/s": Transition(5e-3, 30e-3, limits=Limits(max_speed=1e6)),
                       "1e3 N·m": Transition(5e-3, 30e-3, limits=Limits(max_torque=1e3))})
_BOUNDS: dict = {}


@pytest.mark.parametrize("name", registry.planner_names())
@pytest.mark.parametrize("edge", list(EDGE_MOVES))
def test_every_planner_plans_the_edges_within_its_promise_or_refuses_typed(edge, name):
    # stroke-above-minimum, limits-at-the-edges: the contract's judgement (the requested move,
    # verify, t_f between t_f* and the planner's promise), and no raw warning on the way
    tr = EDGE_MOVES[edge]
    if edge not in _BOUNDS:
        _BOUNDS[edge] = time_bound(tr)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = run_planner(name, tr, _BOUNDS[edge])
    _planned_or_refused_typed(out)
    assert out.kind == "planned" or name == "toppra", (out.message, out.problems)  # toppra: an empty set of its rows


_PAIR_EDGE = PairTransition(0.2, 0.2 + 1.5 * PairTransition.min_stroke(PairParams()))


@pytest.mark.parametrize("name", registry.planner_names("pair"))
def test_every_pair_planner_plans_just_above_the_minimum_stroke(name):  # pair-stroke-above-minimum
    if "pair" not in _BOUNDS:
        _BOUNDS["pair"] = time_bound(_PAIR_EDGE)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = run_planner(name, _PAIR_EDGE, _BOUNDS["pair"])
    _planned_or_refused_typed(out)


def test_the_table_lists_every_case():
    doc = __doc__
    ids = set(DAMAGES) | set(CLI) | set(LIBRARY) | {
        "cache-lazy-equals-prepared", "cache-race", "cache-unwritable", "cache-killed-save", "cache-young-temporary",
        "cache-node-checked-on-write",
        "online-blend-checked", "cli-cache-truncated", "cli-cache-unwritable", "cli-plan-of-another-move",
        "cli-closed-pipe", "cli-full-disk", "cli-help-exit-codes", "stroke-above-minimum[<name>]",
        "pair-stroke-above-minimum[<name>]", "limits-at-the-edges[<name>]"}
    missing = sorted(i for i in ids if not re.search(rf"^{re.escape(i)}\s", doc, re.M))
    assert not missing, f"cases not in the module docstring: {missing}"
    listed = set(re.findall(r"^([a-z][a-z0-9.\-]+(?:\[<name>\])?)\s{2,}", doc, re.M)) - {"id"}
    extra = sorted(i for i in listed if i not in ids)
    assert not extra, f"docstring rows without a case: {extra}"
