"""The testbed's compiler: numba's ``njit`` where numba is installed (the ``testbed`` extra).

Without numba the modules still import (the CLI builds its options from them on a core install);
calling a compiled function then raises the one-line MissingDependencyError that names the extra,
never a silent pure-Python loop a thousand times slower.

The planning model's float-level formulas (``tsa_topp.model.*_of``) call :func:`tsa_topp.model.sqrt`,
which dispatches between NumPy and CasADi in Python; :mod:`tsa_topp.kernels` tells numba it is
``math.sqrt`` on floats (and registers the model's other float-level functions), so the testbed
compiles the model's own expressions instead of a copy.
"""
from __future__ import annotations

import functools
from typing import Any, Callable

from tsa_topp.errors import MissingDependencyError

__all__ = ["njit"]

try:
    from numba import njit as _numba_njit

    # registers the model's float-level functions (model.sqrt as math.sqrt, compliance_dtheta_on, …)
    # for compiled callers, once for the core's kernels and this plant
    import tsa_topp.kernels  # noqa: F401
except ImportError:  # a core install
    _numba_njit = None


def njit(**options: Any) -> Callable[[Callable], Callable]:
    """``numba.njit(**options)``, or a stand-in whose functions raise MissingDependencyError."""
    if _numba_njit is not None:
        return _numba_njit(**options)

    def wrap(fn: Callable) -> Callable:
        @functools.wraps(fn)
        def missing(*args: Any, **kwargs: Any) -> Any:
            raise MissingDependencyError("the simulated testbed needs the numba package, which is not installed: "
                                         "pip install 'tsa-topp[testbed]'")
        return missing
    return wrap
