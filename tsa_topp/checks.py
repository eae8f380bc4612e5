"""Input checks shared by every public entry point: each raises InvalidParameterError naming the
argument, its value and what it must be (never ``assert``, never a raw AttributeError later)."""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from .errors import InvalidParameterError

__all__ = ["require_instance", "require_int", "require_number", "require_positive"]


def require_instance(name: str, value: Any, cls: type) -> Any:
    """``value`` if it is a ``cls``; else InvalidParameterError."""
    if not isinstance(value, cls):
        raise InvalidParameterError(f"{name} must be a {cls.__name__}, got {type(value).__name__}")
    return value


def require_number(name: str, value: Any, minimum: float, strict: bool = False, unit: str = "",
                   allow_inf: bool = False) -> float:
    """``value`` as float if it is a finite number (not a bool) ≥ ``minimum`` (> when ``strict``;
    +inf too when ``allow_inf``); else InvalidParameterError naming ``name`` [``unit``]."""
    bound = f"{'>' if strict else '>='} {minimum:g}{' ' + unit if unit else ''}"
    number = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
    ok = number and not math.isnan(value) and (value > minimum if strict else value >= minimum) \
        and (math.isfinite(value) or (allow_inf and value > 0))
    if not ok:
        raise InvalidParameterError(f"{name} = {value!r} must be {'a number ' if allow_inf else 'finite and '}{bound}")
    return float(value)


def require_positive(name: str, value: Any, unit: str) -> float:
    """``value`` as float if it is a finite number > 0 (a limit such as a jerk bound [``unit``])."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise InvalidParameterError(f"{name} = {value!r} must be a number [{unit}]")
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise InvalidParameterError(f"{name} = {v} {unit} must be finite and > 0")
    return v


def require_int(name: str, value: Any, minimum: int) -> int:
    """``value`` as int if it is an integer (not a bool) ≥ ``minimum``; else InvalidParameterError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise InvalidParameterError(f"{name} = {value!r} must be an integer >= {minimum}")
    return int(value)
