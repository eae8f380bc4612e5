"""The online planner as C99 for a microcontroller: the prepared atlas as constant tables.

:func:`export_c` writes ``<name>.h`` and ``<name>.c`` (templates in ``c/``): the atlas of one
(device, limits, time budget) as constant tables, the model as C written from the CasADi graph of
:func:`tsa_topp.model.motor_state` with the device's parameters folded in (:mod:`.emit`: the model is
written once, in Python; the C is generated from it), and the query of :func:`~tsa_topp.online.plan_online` —
locate the cell, blend, the duration search with the sampled check — plus the reference at a time
(X, Ẋ, Ẍ, θ, θ̇, τ*, T). No dynamic allocation; ``math.h`` only; ``double`` or ``float``.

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
           "check_model_function", "check_coefficients_function", "rest_model_function",
           "COEFFICIENT_INPUTS", "COEFFICIENT_OUTPUTS", "RATIO_DEGREES"]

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
    every later division by J becomes a product with (:func:`check_coefficients_function`'s ``inv_J``).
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


#: the inputs of :func:`check_coefficients_function`: a sample's path terms (as
#: :func:`path_model_function` gives them), its v = Ẋ T, a = Ẍ T² [m] and the friction sign
COEFFICIENT_INPUTS = ("J", "dJ_dX", "dC_dtheta", "load", "v", "a", "direction")
#: its outputs: τ/τ_n's coefficients of λ⁰ … λ⁴, the speed's of λ, the tension's of λ⁰ … λ²
COEFFICIENT_OUTPUTS = ("tau0", "tau1", "tau2", "tau3", "tau4", "speed1", "ten0", "ten1", "ten2")


#: the degree in 1/T of the check's ratios at a sample of a path run in T: the torque is quartic
#: (θ̈ and T carry 1/T², τ holds T²), the speed linear, the tension quadratic
RATIO_DEGREES = (4, 1, 2)


class _Poly:
    """A polynomial in λ with CasADi ``SX`` coefficients (lowest degree first): the arithmetic
    :func:`tsa_topp.model.motor_state_from` does on Ẋ and Ẍ (sums, products, squares, division by
    a λ-free quantity), done on the coefficients, so the model itself writes its expansion in λ."""

    def __init__(self, coeffs):
        self.c = list(coeffs)

    @staticmethod
    def of(x) -> "_Poly":
        return x if isinstance(x, _Poly) else _Poly([x])

    def __add__(self, other):
        a, b = self.c, _Poly.of(other).c
        return _Poly([a[k] + b[k] if k < len(a) and k < len(b) else (a[k] if k < len(a) else b[k])
                      for k in range(max(len(a), len(b)))])

    __radd__ = __add__

    def __neg__(self):
        return _Poly([-x for x in self.c])

    def __sub__(self, other):
        return self + (-_Poly.of(other))

    def __rsub__(self, other):
        return _Poly.of(other) + (-self)

    def __mul__(self, other):
        a, b = self.c, _Poly.of(other).c
        out = [None] * (len(a) + len(b) - 1)
        for i, x in enumerate(a):
            for j, y in enumerate(b):
                out[i + j] = x * y if out[i + j] is None else out[i + j] + x * y
        return _Poly(out)

    __rmul__ = __mul__

    def __truediv__(self, other):
        if isinstance(other, _Poly):
            if len(other.c) != 1:
                raise InvalidParameterError("the check's model divides by a quantity that depends on 1/T: "
                                            "its ratios are not polynomials in 1/T")
            other = other.c[0]
        return _Poly([x / other for x in self.c])

    def __pow__(self, n):
        if n != 2:
            raise InvalidParameterError(f"the check's model raises a rate to the power {n}: only squares are expanded")
        return self * self


def check_coefficients_function(params: TSAParams, limits: Limits):
    """CasADi ``Function`` (J, dJ/dX, ∂C/∂θ, F_L, v, a, direction) -> the coefficients in λ = 1/T of
    the check's ratios at a sample whose rates are Ẋ = λ v, Ẍ = λ² a (v = Ẋ T, a = Ẍ T² [m]):
    τ/τ_n = Σ_k τ_k λ^k (k = 0 … 4), sgn(Δ) θ̇/θ̇_n = s₁ λ, T/T_min = Σ_k t_k λ^k (k = 0 … 2).

    :func:`tsa_topp.model.motor_state_from` run on polynomials in λ (Ẋ = [0, v], Ẍ = [0, 0, a]):
    the model's own operations on the coefficients, so the expansion is the model's, written once.
    The degrees are checked (:data:`RATIO_DEGREES`; a model that is not polynomial in λ raises
    :class:`~tsa_topp.errors.InvalidParameterError`). A sample's coefficients are computed once per
    plan; a candidate duration is then a few multiply-adds per sample.
    """
    import casadi as ca

    J, dJ, dC, load, v, a, d = (ca.SX.sym(n) for n in COEFFICIENT_INPUTS)
    zero = ca.SX(0.0)
    st = model.motor_state_from(params, model.PathTerms(zero, J, dJ, dC, load), _Poly([zero, v]),
                                _Poly([zero, zero, a]), d)
    ratios = (st.torque / limits.max_torque, _Poly.of(d) * st.theta_dot / limits.max_speed,
              st.tension / limits.min_tension)
    coeffs = []
    for name, ratio, degree in zip(("torque", "speed", "tension"), ratios, RATIO_DEGREES):
        c = [ca.simplify(x) if isinstance(x, ca.SX) else ca.SX(x) for x in _Poly.of(ratio).c]
        if len(c) > degree + 1 and not all(x.is_zero() for x in c[degree + 1:]):
            raise InvalidParameterError(f"the check's {name} ratio is not a polynomial of degree {degree} in 1/T")
        c += [zero] * (degree + 1 - len(c))
        coeffs += c[:degree + 1]
    # the speed's constant term is zero (θ̇ = λ v / J): not an output
    if not coeffs[RATIO_DEGREES[0] + 1].is_zero():
        raise InvalidParameterError("the check's speed ratio does not vanish at rest")
    coeffs.pop(RATIO_DEGREES[0] + 1)
    return ca.Function("check_coefficients", [J, dJ, dC, load, v, a, d], coeffs)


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
        check_coefficients=emit_c_function(check_coefficients_function(params, limits), "check_coefficients", real,
                                           COEFFICIENT_INPUTS, COEFFICIENT_OUTPUTS, reciprocals={"J": "inv_J"}),
        check_model=emit_c_function(check_model_function(params, limits), "check_model", real,
                                    ("X", "Xd", "Xdd", "direction"), ("torque", "speed", "tension")),
        rest_model=emit_c_function(rest_model_function(params, limits), "rest_model", real, ("X", "direction"),
                                   ("torque", "tension")))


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
    code = _model_code(params, limits, real)
    step(1, "the model at a sample, from its CasADi description")
    N, m = atlas.intervals, SAMPLES_PER_PIECE
    fields = dict(
        prefix=name, PREFIX=name.upper(), guard=f"{name.upper()}_H", version=__version__, real=real,
        device=f"TSAParams {asdict(params)}; Limits {asdict(limits)}; time budget {at.time_budget:g}; "
               f"atlas {asdict(atlas)}; cache key {at.key}",
        intervals=N, positions=atlas.positions, strokes=atlas.strokes, samples=m,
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
                   nodes=n, refused=refused, atlas_key=at.key)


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
