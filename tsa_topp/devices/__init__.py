"""Devices built on the single-TSA planning core: each module is only its model mapping and its
constraints, and hands the core a :class:`~tsa_topp.Transition` (docs/model.md "Adding a device").

- :mod:`.spring_return` — a TSA pulling a rotary joint against a return spring.
"""
from .spring_return import (REFERENCE_MOVE_DEG, SpringReturnParams, SpringReturnTransition,
                            reference_transitions)

__all__ = ["SpringReturnParams", "SpringReturnTransition", "REFERENCE_MOVE_DEG", "reference_transitions"]
