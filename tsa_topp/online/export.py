"""The online planner as C99 for a microcontroller: the prepared atlas as constant tables.

:func:`export_c` writes ``<name>.h`` and ``<name>.c`` (templates in ``c/``): the atlas of one
(device, limits, time budget) as constant tables, the model as C written from the CasADi graph of
:func:`tsa_topp.model.motor_state` with the device's parameters folded in (:mod:`.emit`: the model is
written once, in Python; the C is generated from it), and the query of :func:`~tsa_topp.online.plan_online` —
locate the cell, blend, the duration search with the sampled check — plus the reference at a time
(X, Ẋ, Ẍ, θ, θ̇, τ*, T). No dynamic allocation; ``math.h`` only; ``double`` or ``float``.

The check is also written in two halves, the model's own split: :func:`tsa_topp.model.path_terms`
(X only: once per sample of a plan, kept on the stack) and :func:`~tsa_topp.model.motor_state_from`
(per candidate duration); a small target compiles with ``<NAME>_KEEP_PATH`` 0 and evaluates the
whole :func:`~tsa_topp.model.motor_state` at every check instead (docs/firmware.md).

A node is stored by its moments s̈(k/N), k = 0 … N, only: an ``ocp-jerk`` plan has piecewise-constant
jerk, so s̈ is piecewise linear and s follows from the moments by integrating twice from rest (s,
ṡ, s̈ continuous), and the tables hold N + 1 numbers per node instead of 4 N. The C blends the
moments and integrates; Python blends the pieces. Both are linear, so they agree to rounding.
Moments rather than values of s: rebuilding s̈ from float values of s (a spline through them)
loses four digits (3.8e-4 of s̈, measured), enough to change the float build's decisions.

What the C cannot do is the Python planner's fallback, the exact ``ocp-jerk`` (an NLP solver): where
the Python planner would fall back, the C returns a status saying so (plan that move on the host).
"""
from __future__ import annotations

import json
import logging
import math
import os
import shutil
import string
import subprocess
import tempfile
from dataclasses import asdict, dataclass
from importlib import resources
from pathlib import Path
from typing import Callable

import numpy as np

from .. import __version__, model
from ..checks import require_instance
from ..errors import InvalidParameterError, MissingDependencyError, PlannerError
from ..params import Limits, TSAParams
from ..status import PlanStatus
from ..verify import VELOCITY_TOL
from .atlas import OK, DEFAULT_SPEC, AtlasSpec, get_atlas
from .check import CURVATURE_FACTOR, SAMPLES_PER_PIECE
from .emit import c_literal, emit_c_function
from .planner import BRACKET, MAX_EVALUATIONS, DURATION_TOL, MAX_DILATION, MIN_DILATION, checked_budget

__all__ = ["CExport", "export_c", "compile_c", "REALS", "C_FLAGS", "reference_model_function", "path_model_function",
           "check_model_function", "check_rates_function", "rest_model_function", "RATES_INPUTS",
           "workspace_bytes"]

#: the flags the export is tested with: strict C99, every warning below an error (a float build that
#: promotes to double, converts a float silently or defines a function without a prototype fails);
#: -fno-math-errno: the C reads no errno, so sqrt is one instruction where the target has it
C_FLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-pedantic", "-Wdouble-promotion", "-Wfloat-conversion",
           "-Wmissing-prototypes", "-Werror", "-fno-math-errno")

#: the scalar types the C can be generated for
REALS = ("double", "float")
#: the square root and the terms of the C's own log, exp and asin series, per scalar type (each to
#: below the type's rounding over the arguments the planner gives them: c/online.c.in); fabs and,
#: in float where the FPU has them as one instruction (ARM's VMAXNM/VMINNM), fmaxf/fminf: the C's
#: only <math.h> names besides the square root (elsewhere max and min are compares: an x86 host's
#: fmaxf is a library call)
_MATH = {"double": dict(sqrt_fn="sqrt", fabs_fn="fabs", fmax_fn="fmax", fmin_fn="fmin", hw_maxmin=0,
                        log_terms=11, exp_terms=16, asin_terms=28),
         "float": dict(sqrt_fn="sqrtf", fabs_fn="fabsf", fmax_fn="fmaxf", fmin_fn="fminf", hw_maxmin=1,
                       log_terms=5, exp_terms=9, asin_terms=12)}
_LOG = logging.getLogger("tsa_topp.online")


@dataclass(frozen=True)
class CExport:
    """What :func:`export_c` wrote.

    Attributes
    ----------
    header, source : Path — ``<name>.h`` and ``<name>.c``
    real : str — "double" or "float"
    table_bytes : int — the constant tables (node moments, log t_f, status) [bytes]
    workspace_bytes : int — the check's workspace on the stack of ``<name>_plan_move`` when the C
        keeps the move's path (``<NAME>_KEEP_PATH``, the default; 0 on a small target) [bytes]
    nodes : int — nodes planned by ``ocp-jerk``; refused : int — refused nodes (by ``ocp-jerk``, or a stroke
        below :data:`~tsa_topp.MIN_STROKE`)
    atlas_key : str — the cache key of the atlas exported
    """

    header: Path
    source: Path
    real: str
    table_bytes: int
    nodes: int
    refused: int
    atlas_key: str
    workspace_bytes: int = 0


def _num(x: float, real: str) -> str:
    return c_literal(float(x) if math.isfinite(x) else 0.0, real)


def _nums(values, real: str, per_line: int = 6) -> str:
    items = [_num(v, real) for v in np.ravel(values)]
    return ",\n    ".join(", ".join(items[i:i + per_line]) for i in range(0, len(items), per_line))


def reference_model_function(params: TSAParams):
    """The one description of the C's reference: CasADi ``Function`` (X, Xd, Xdd, direction) ->
    (theta, theta_dot, tension, torque), :func:`tsa_topp.model.motor_state` with these parameters
    (the model written once; :meth:`tsa_topp.Trajectory.evaluate` calls it on arrays)."""
    import casadi as ca

    X, Xd, Xdd, d = (ca.SX.sym(n) for n in ("X", "Xd", "Xdd", "direction"))
    st = model.motor_state(params, X, Xd, Xdd, d)
    return ca.Function("reference_model", [X, Xd, Xdd, d], [st.theta, st.theta_dot, st.tension, st.torque])


def path_model_function(params: TSAParams):
    """CasADi ``Function`` X -> (J, 1/J, dJ/dX, ∂C/∂θ, F_L): the X-only part of the model,
    :func:`tsa_topp.model.path_terms` (its square root and its divisions), and the reciprocal of J
    every later division by J becomes a product with (:func:`check_rates_function`'s ``inv_J``).
    A path run at another duration keeps these: the C computes them once per sample of a plan."""
    import casadi as ca

    X = ca.SX.sym("X")
    t = model.path_terms(params, X)
    return ca.Function("path_model", [X], [t.J, 1.0 / t.J, t.dJ_dX, t.dC_dtheta, ca.SX(t.load)])


def check_model_function(params: TSAParams, limits: Limits):
    """CasADi ``Function`` (X, Xd, Xdd, direction) -> (τ/τ_n, sgn(Δ) θ̇/θ̇_n, T/T_min): the ratios
    :class:`~.check.SampledCheck` judges at a sample (the same :func:`~tsa_topp.model.motor_state`),
    in one function (one shared division): the check that recomputes every sample at every
    candidate duration (``KEEP_PATH`` 0: the Cortex-M7 build, whose stack cannot hold the path)."""
    import casadi as ca

    X, Xd, Xdd, d = (ca.SX.sym(n) for n in ("X", "Xd", "Xdd", "direction"))
    st = model.motor_state(params, X, Xd, Xdd, d)
    return ca.Function("check_model", [X, Xd, Xdd, d], [st.torque / limits.max_torque,
                                                         d * st.theta_dot / limits.max_speed,
                                                         st.tension / limits.min_tension])


#: the inputs of :func:`check_rates_function`: a sample's path terms (as :func:`path_model_function`
#: gives them), its rates Ẋ [m/s], Ẍ [m/s²] and the friction sign
RATES_INPUTS = ("J", "dJ_dX", "dC_dtheta", "load", "Xd", "Xdd", "direction")


def check_rates_function(params: TSAParams, limits: Limits):
    """CasADi ``Function`` (J, dJ/dX, ∂C/∂θ, F_L, Xd, Xdd, direction) -> (τ/τ_n, sgn(Δ) θ̇/θ̇_n,
    T/T_min): the ratios :class:`~.check.SampledCheck` judges, from a sample's path terms
    (:func:`path_model_function`) by :func:`tsa_topp.model.motor_state_from`: what a candidate
    duration changes (no square root; every division by J a product with 1/J, ``inv_J``).

    The speed ratio is linear in Ẋ and free of Ẍ (θ̇ = Ẋ/J), checked here
    (:class:`~tsa_topp.errors.InvalidParameterError` otherwise): at Ẋ = λ v it is λ times its value
    at Ẋ = v, so the C finds the largest speed and its second difference once per plan.
    """
    import casadi as ca

    J, dJ, dC, load, Xd, Xdd, d = (ca.SX.sym(n) for n in RATES_INPUTS)
    st = model.motor_state_from(params, model.PathTerms(ca.SX(0.0), J, dJ, dC, load), Xd, Xdd, d)
    speed = d * st.theta_dot / limits.max_speed
    if not (ca.jacobian(speed, Xdd).is_zero() and ca.simplify(ca.hessian(speed, Xd)[0]).is_zero()
            and ca.simplify(ca.substitute(speed, Xd, 0.0)).is_zero()):
        raise InvalidParameterError("the check's speed ratio is not proportional to Xd: the C's speed bound "
                                    "found once per plan does not hold")
    return ca.Function("check_rates", [J, dJ, dC, load, Xd, Xdd, d],
                       [st.torque / limits.max_torque, speed, st.tension / limits.min_tension])


def rest_model_function(params: TSAParams, limits: Limits):
    """CasADi ``Function`` (X, direction) -> (τ/τ_n, T/T_min) at rest: the static terms the duration
    guess uses (:func:`~.planner._guess`)."""
    import casadi as ca

    X, d = ca.SX.sym("X"), ca.SX.sym("direction")
    st = model.motor_state(params, X, 0.0, 0.0, d)
    return ca.Function("rest_model", [X, d], [st.torque / limits.max_torque, st.tension / limits.min_tension])


def _model_code(params: TSAParams, limits: Limits, real: str) -> dict[str, str]:
    return dict(
        reference_model=emit_c_function(reference_model_function(params), "reference_model", real,
                                        ("X", "Xd", "Xdd", "direction"), ("theta", "theta_dot", "tension", "torque")),
        path_model=emit_c_function(path_model_function(params), "path_model", real, ("X",),
                                   ("J", "inv_J", "dJ_dX", "dC_dtheta", "load")),
        check_rates=emit_c_function(check_rates_function(params, limits), "check_rates", real, RATES_INPUTS,
                                    ("torque", "speed", "tension"), reciprocals={"J": "inv_J"}),
        check_model=emit_c_function(check_model_function(params, limits), "check_model", real,
                                    ("X", "Xd", "Xdd", "direction"), ("torque", "speed", "tension")),
        rest_model=emit_c_function(rest_model_function(params, limits), "rest_model", real, ("X", "direction"),
                                   ("torque", "tension")))


def _padded(n: int) -> int:
    """n rounded up to a multiple of 8 (c/online.c.in's padding of the kept path)."""
    return (n + 7) // 8 * 8


def workspace_bytes(intervals: int, real: str) -> int:
    """The size of the C's kept path (``path_t`` in c/online.c.in) at N = ``intervals`` [bytes]: the
    pieces (4 N_pad), 12 arrays over the samples (N (m − 1) + 1, padded) and 3 numbers."""
    if real not in REALS:
        raise InvalidParameterError(f"real = {real!r} is unknown; valid: {', '.join(REALS)}")
    if not (isinstance(intervals, int) and intervals >= 1):
        raise InvalidParameterError(f"intervals = {intervals!r} must be an integer >= 1")
    m = SAMPLES_PER_PIECE
    slots = _padded((m - 1) * _padded(intervals) + 1)
    return (4 * _padded(intervals) + 12 * slots + 3) * (8 if real == "double" else 4)


def _status_code(prefix: str) -> dict[str, str]:
    """The C enum and status_text cases, written from :class:`~tsa_topp.status.PlanStatus`."""
    P = prefix.upper()
    last = max(PlanStatus)
    enum = "\n".join(f"    {P}_{s.name} = {int(s)}{',' if s != last else ' '}  /* {s.text} */" for s in PlanStatus)
    text = "\n".join(f"    case {P}_{s.name}: return {json.dumps(s.text)};" for s in PlanStatus)
    return dict(status_enum=enum, status_text=text)


def _node_moments(coeffs: np.ndarray) -> np.ndarray:
    """d²s/dτ² at τ = k/N, k = 0 … N, of a node's pieces (shape (4, N), σ-local): each piece's start
    (2 c₁), and the last piece's end (6 c₀/N + 2 c₁)."""
    N = coeffs.shape[1]
    return np.append(2.0 * coeffs[1], 6.0 * coeffs[0, -1] / N + 2.0 * coeffs[1, -1])


def export_c(out_dir: str | Path, params: TSAParams | None = None, limits: Limits | None = None,
             time_budget: float | None = None, atlas: AtlasSpec = DEFAULT_SPEC, real: str = "double",
             name: str = "tsa_online", progress: Callable[[int, int], None] | None = None) -> CExport:
    """Write the online planner of a device as C99 (``<name>.h``, ``<name>.c``) into ``out_dir``.

    The atlas is prepared first (read from the cache, or computed: minutes for the default spec);
    ``progress`` and the ``tsa_topp.online`` logger follow it node by node, then the writing.

    Parameters
    ----------
    out_dir : path — created if missing
    params : TSAParams; limits : Limits — the device (defaults: the reference rig)
    time_budget : float, optional — as for :func:`~tsa_topp.online.plan_online` (default 0.05)
    atlas : AtlasSpec — the resolution
    real : str — "double" or "float": the type of the tables and of every computation
    name : str — the C identifier prefix and file name (letters, digits, underscores)
    progress : callable, optional — ``progress(done, total)`` after each step: every atlas node
        (as :func:`~tsa_topp.online.prepare`), then the model, the tables and each file written

    Returns
    -------
    CExport
    """
    params = TSAParams() if params is None else params
    limits = Limits() if limits is None else limits
    require_instance("params", params, TSAParams)
    require_instance("limits", limits, Limits)
    if real not in REALS:
        raise InvalidParameterError(f"real = {real!r} is unknown; valid: {', '.join(REALS)}")
    if not (isinstance(name, str) and name.isidentifier() and name.isascii()):
        raise InvalidParameterError(f"name = {name!r} must be a C identifier (letters, digits, underscores)")
    budget = checked_budget(time_budget)
    out = Path(out_dir)
    try:  # before the preparation (minutes): a directory that cannot be written fails now
        out.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=out):
            pass
    except OSError as exc:
        raise InvalidParameterError(f"cannot write the C export to {out}: {exc.strerror or exc}") from None
    at = get_atlas(params, limits, budget, atlas)
    steps = 4  # after the atlas: the model, the tables, the header, the source
    nodes_total = [0]

    def atlas_progress(done: int, total: int) -> None:
        nodes_total[0] = total
        if progress is not None:
            progress(done, total + steps)

    at.prepare(progress=atlas_progress)
    total = nodes_total[0] + steps

    def step(done: int, what: str) -> None:
        _LOG.info("export-c %s: %s (%d/%d)", name, what, nodes_total[0] + done, total)
        if progress is not None:
            progress(nodes_total[0] + done, total)
    grid_ok = [g is not None for g in at.twist_grids]
    if not any(grid_ok):
        raise InvalidParameterError("the device holds its payload nowhere in its range: no atlas to export")
    ok = at.status == OK
    values = np.zeros(at.status.shape + (atlas.intervals + 1,))
    log_tf = np.zeros(at.status.shape)
    for idx in zip(*np.nonzero(ok)):
        values[idx] = _node_moments(at.coeffs[idx])
        log_tf[idx] = math.log(at.t_f[idx])

    def pair(f) -> str:
        return ", ".join(_num(f(k) if grid_ok[k] else 0.0, real) for k in range(2))

    size = 8 if real == "double" else 4
    ws = workspace_bytes(atlas.intervals, real)
    code = _model_code(params, limits, real)
    step(1, "the model at a sample, from its CasADi description")
    N, m = atlas.intervals, SAMPLES_PER_PIECE
    fields = dict(
        prefix=name, PREFIX=name.upper(), guard=f"{name.upper()}_H", version=__version__, real=real,
        device=f"TSAParams {asdict(params)}; Limits {asdict(limits)}; time budget {at.time_budget:g}; "
               f"atlas {asdict(atlas)}; cache key {at.key}",
        intervals=N, positions=atlas.positions, strokes=atlas.strokes, samples=m, samples_total=N * (m - 1) + 1,
        workspace_bytes=f"{ws:,}", pieces_bytes=f"{4 * _padded(N) * size:,}",
        min_twist=_num(atlas.min_twist, real),
        excess=_num(CURVATURE_FACTOR / 8.0, real), min_dilation=_num(MIN_DILATION, real),
        max_dilation=_num(MAX_DILATION, real), duration_tol=_num(DURATION_TOL, real),
        max_evaluations=MAX_EVALUATIONS, bracket=_num(BRACKET, real), velocity_tol=_num(VELOCITY_TOL, real),
        u_samples=_nums(np.linspace(0.0, 1.0 / N, m), real),
        grid_ok=", ".join(str(int(g)) for g in grid_ok),
        range_lo=pair(lambda k: at.ranges[k][0]), range_hi=pair(lambda k: at.ranges[k][1]),
        theta_lo=pair(lambda k: at.theta_ranges[k][0]), theta_hi=pair(lambda k: at.theta_ranges[k][1]),
        grid_first=pair(lambda k: at.twist_grids[k][0]),
        grid_step=pair(lambda k: at.twist_grids[k][1] - at.twist_grids[k][0]),
        grid_last=pair(lambda k: at.twist_grids[k][-1]),
        status=", ".join(str(int(s)) for s in np.where(ok, 1, -1).ravel()),
        log_tf=_nums(log_tf, real), moments=_nums(values, real),
        **code, **_MATH[real], **_status_code(name),
    )
    step(2, "the tables")
    templates = resources.files("tsa_topp.online") / "c"
    paths = []
    for suffix in ("h", "c"):
        text = string.Template((templates / f"online.{suffix}.in").read_text(encoding="utf-8")).substitute(fields)
        path = out / f"{name}.{suffix}"
        try:
            path.write_text(text, encoding="utf-8")
        except OSError as exc:
            raise InvalidParameterError(f"cannot write {path}: {exc.strerror or exc}") from None
        paths.append(path)
        step(3 if suffix == "h" else 4, f"wrote {path}")
    n = int(ok.sum())
    refused = int(sum(np.sum(at.status[k] != OK) for k in range(2) if grid_ok[k]))
    return CExport(paths[0], paths[1], real, table_bytes=values.size * size + log_tf.size * size + ok.size,
                   nodes=n, refused=refused, atlas_key=at.key, workspace_bytes=ws)


def compile_c(export: CExport, main_source: str | Path, output: str | Path, compiler: str | None = None,
              flags: tuple[str, ...] = C_FLAGS) -> Path:
    """Compile an export with a program's ``main`` (a test or timing harness) into ``output``.

    Parameters
    ----------
    export : CExport; main_source : path of the C file with ``main``; output : the executable
    compiler : str, optional — the C compiler (default ``$CC``, else ``cc``)
    flags : the compiler flags (default :data:`C_FLAGS`)

    Raises
    ------
    MissingDependencyError — no such compiler; PlannerError — the compiler refused (its messages)
    """
    cc = compiler or os.environ.get("CC") or "cc"
    if shutil.which(cc) is None:
        raise MissingDependencyError(f"C compiler {cc!r} not found (set CC)")
    cmd = [cc, *flags, "-I", str(export.header.parent), "-o", str(output), str(export.source), str(main_source), "-lm"]
    run = subprocess.run(cmd, capture_output=True, text=True)
    if run.returncode != 0:
        raise PlannerError(f"{' '.join(cmd)} failed ({run.returncode}): {run.stderr.strip()[:2000]}")
    return Path(output)
