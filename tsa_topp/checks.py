"""Input checks shared by every public entry point: each raises InvalidParameterError naming the
argument, its value and what it must be (never ``assert``, never a raw AttributeError later)."""
from __future__ import annotations

from typing import Any

import numpy as np

from .errors import InvalidParameterError

__all__ = ["require_instance", "require_int"]


def require_instance(name: str, value: Any, cls: type) -> Any:
    """``value`` if it is a ``cls``; else InvalidParameterError."""
    if not isinstance(value, cls):
        raise InvalidParameterError(f"{name} must be a {cls.__name__}, got {type(value).__name__}")
    return value


def require_int(name: str, value: Any, minimum: int) -> int:
    """``value`` as int if it is an integer (not a bool) ≥ ``minimum``; else InvalidParameterError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidParameterError(f"{name} = {value!r} must be an integer >= {minimum}")
    return int(value)
