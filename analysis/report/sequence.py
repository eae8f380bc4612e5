"""The reference sequence of rest-to-rest transitions (docs/model.md §5.2), read from one data file.

``analysis/data/reference_sequence.toml`` lists the moves in millimetres (unit in the key names);
the report, the notebooks and the tests all load it through :func:`reference_sequence`, so the
experiment is defined in exactly one place. Each move starts where the previous one ended, so the
list is one continuous run of the payload (the tracking figure concatenates it).
"""
from __future__ import annotations

import math
from pathlib import Path

from tsa_topp import InvalidParameterError, Limits, TSAParams, Transition
from tsa_topp.params import read_toml

__all__ = ["SEQUENCE_FILE", "load_sequence_mm", "reference_sequence", "longest_index"]

#: The packaged reference sequence.
SEQUENCE_FILE = Path(__file__).resolve().parent / "data" / "reference_sequence.toml"

MM = 1e-3  # m per mm
_KEYS = {"from_mm", "to_mm", "quick"}


def load_sequence_mm(path: str | Path | None = None, quick: bool = False) -> list[tuple[float, float]]:
    """The (from, to) pairs of a sequence file, in millimetres.

    Parameters
    ----------
    path : str or Path, optional — sequence file; defaults to :data:`SEQUENCE_FILE`
    quick : bool — only the moves marked ``quick = true`` (the reduced run of ``--quick``)

    Returns
    -------
    list of (from_mm, to_mm) — in file order, chained (each starts where the previous ended)

    Raises
    ------
    InvalidParameterError
        Unreadable file, unknown or missing key, a non-number, an empty list, or a break in the chain.
    """
    src = str(path or SEQUENCE_FILE)
    data = read_toml(src, "sequence file")
    rows = data.get("transition")
    if not isinstance(rows, list) or not rows:
        raise InvalidParameterError(f"{src}: needs at least one [[transition]] table")
    out: list[tuple[float, float]] = []
    for i, row in enumerate(rows, 1):
        unknown = sorted(set(row) - _KEYS)
        if unknown:
            raise InvalidParameterError(f"{src}: transition {i}: unknown key(s) {', '.join(unknown)}")
        for key in ("from_mm", "to_mm"):
            v = row.get(key)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise InvalidParameterError(f"{src}: transition {i}: {key} = {v!r} must be a finite number [mm]")
        if quick and not row.get("quick", False):
            continue
        out.append((float(row["from_mm"]), float(row["to_mm"])))
    if not out:
        raise InvalidParameterError(f"{src}: no transition marked quick = true")
    for i in range(1, len(out)):
        if out[i][0] != out[i - 1][1]:
            raise InvalidParameterError(
                f"{src}: move {i + 1} starts at {out[i][0]:g} mm but move {i} ended at {out[i - 1][1]:g} mm"
            )
    return out


def reference_sequence(
    params: TSAParams | None = None,
    limits: Limits | None = None,
    quick: bool = False,
    path: str | Path | None = None,
) -> list[Transition]:
    """The sequence as validated :class:`~tsa_topp.Transition` objects (SI).

    Parameters
    ----------
    params, limits : optional — defaults are the reference testbed and limits
    quick : bool — the reduced sequence
    path : optional — another sequence file

    Raises
    ------
    InvalidParameterError, InfeasibleTransitionError — from the file or from :class:`Transition`.
    """
    p = params or TSAParams()
    lim = limits or Limits()
    return [Transition(a * MM, b * MM, p, lim) for a, b in load_sequence_mm(path, quick)]


def longest_index(transitions: list[Transition]) -> int:
    """Index of the longest move (the first one on ties): 5 mm → 30 mm in the reference sequence."""
    strokes = [abs(t.delta) for t in transitions]
    return strokes.index(max(strokes))
