"""The compiled kernels of :mod:`tsa_topp.compiled` (imports numba: reach them through that module,
which falls back to the numpy paths without numba), one module per caller: :mod:`.floats`, the
model on floats every kernel evaluates; :mod:`.dense`, the verifier's pass over its dense samples;
:mod:`.grid`, the phase plane's s̈ ends, its reachability sweep and the torque's quadratics;
:mod:`.check`, the online planner's sampled check. Each is held bit for bit to its numpy path by
the tests (``tests/tsa_topp/test_kernels.py``, ``test_compiled.py``, ``online/test_check.py``).

Module-level functions, so that numba's on-disk cache finds them again in the next process (a
closure's cache entry does not match across processes).
"""
from __future__ import annotations

from .check import check_pass, check_samples, rest_errors
from .dense import (CHUNK, any_nan, buffers, chain, coefficient, dense_scan, derive, extreme, extremes, first_worst,
                    horner, horner_at, layout, load_chunk, load_rows, motion_end, sample_row, samples)
from .floats import constants, jit, maximum, minimum, motor, motor_from, path, rates, tension, torque
from .grid import fold_sweep, quadratic_coefficients, sdd_end, torque_quadratic

__all__ = ["jit", "maximum", "minimum", "constants", "path", "rates", "tension", "torque", "motor_from", "motor",
           "CHUNK", "layout", "load_rows", "derive", "load_chunk", "horner", "sample_row", "buffers", "samples",
           "extremes", "any_nan", "extreme", "chain", "first_worst", "coefficient", "horner_at", "motion_end",
           "dense_scan", "sdd_end", "fold_sweep", "quadratic_coefficients", "torque_quadratic", "check_samples",
           "check_pass", "rest_errors"]
