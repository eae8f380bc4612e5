"""What ``plan`` writes for either device: the planner's scalar report in the JSON record, the CSV."""
from __future__ import annotations

from typing import Any

from tsa_topp import TSAToppError

__all__ = ["add_info", "write_export"]


def add_info(rec: dict[str, Any], info: dict[str, Any]) -> dict[str, Any]:
    """``rec`` with the planner's scalar ``info`` entries it does not have yet (after its stable keys)."""
    for k, v in info.items():
        if k not in rec and (v is None or isinstance(v, (int, float, str, bool))):
            rec[k] = v
    return rec


def write_export(traj, path: str, rec: dict[str, Any]) -> None:
    """Write the 1 kHz CSV of ``traj`` to ``path``; the row count and the path go into ``rec``."""
    try:
        rec["export_rows"] = traj.to_csv(path)
    except OSError as exc:
        raise TSAToppError(f"cannot write {path}: {exc.strerror}") from None
    rec["export"] = path
