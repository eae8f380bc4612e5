"""The report's sections: each one's title, written once.

A figure names its section by member (:data:`tsa_topp.analysis.report.figures.FIGURES`), the
section's blocks place the figures of their member (:func:`.page.figure_blocks`): a misspelt member
is an AttributeError at import, not a figure silently left out.
"""
from __future__ import annotations

import enum

__all__ = ["Section"]


class Section(enum.Enum):
    """The report's sections with a figure or a title other modules name; the value is the title."""

    HEADLINE = "Headline: bang-bang against smooth plans on the default rig"
    FACTS = "The rig: calibrated against the four rig facts"
    SPREAD = "Over every admissible rig and under model error"
    ABLATION = "Ablation: one part of the default rig changed at a time"
    LONGEST = "Results on the longest move, reference gains"
    MOVES = "Every move of the sequence"
    PHASE_PLANE = "Phase plane and time scaling"
    PARETO = "Smoothness against time (Pareto sweep on the longest move)"
    PLAN_TIMES = "Plan times on the longest move"
    STABILITY = "Linearized stability over the stroke"
    PAIR = "The antagonistic pair tracked on the testbed"
    PROVENANCE = "Parameters and provenance"

    @property
    def title(self) -> str:
        return self.value
