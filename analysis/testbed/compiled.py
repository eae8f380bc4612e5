"""The testbed's compiler: numba's ``njit`` where numba is installed (the ``testbed`` extra).

Without numba the modules still import (the CLI builds its options from them on a core install);
calling a compiled function then raises the one-line MissingDependencyError that names the extra,
never a silent pure-Python loop a thousand times slower.

The planning model's float-level formulas (``tsa_topp.model.*_of``) call :func:`tsa_topp.model.sqrt`,
which dispatches between NumPy and CasADi in Python; here numba is told it is ``math.sqrt`` on
floats, so the testbed compiles the model's own expressions instead of a copy.
"""
from __future__ import annotations

import functools
import math
from typing import Any, Callable

from tsa_topp import model
from tsa_topp.errors import MissingDependencyError

__all__ = ["njit"]

try:
    from numba import njit as _numba_njit
    from numba.extending import overload
except ImportError:  # a core install
    _numba_njit = None
else:
    @overload(model.sqrt)
    def _sqrt_on_floats(x):  # noqa: ANN001 - numba compares this signature with the model's: no annotations
        return lambda x: math.sqrt(x)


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
