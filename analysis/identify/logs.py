"""The rig log: what a TSA rig measures, as a CSV with unit-naming columns (docs/identification.md §2).

Columns (SI, the names of the project's CSV export, :meth:`tsa_topp.Trajectory.to_csv`):

=============  ======  ==========================================================  =========
column         unit    what                                                        required
=============  ======  ==========================================================  =========
``t_s``        s       sample time, strictly increasing (any rate, uniform or not)  yes
``theta_rad``  rad     motor encoder angle, 0 with the string untwisted             yes
``X_m``        m       payload contraction (linear encoder), 0 at zero twist        yes
                       with the payload hanging still
``torque_Nm``  N·m     motor torque (or ``current_A`` and a torque constant)        yes
``tension_N``  N       string tension (load cell)                                   no
=============  ======  ==========================================================  =========

Other columns are ignored. A user's own column names come in through a :class:`ColumnMap`
(``theta_rad=enc_angle`` or, to convert to SI on the way in, ``theta_rad=enc_counts*0.0015339808``).

Every problem with a log — a missing column, a non-number, NaN, time that does not increase, too
few samples, a string that went slack — is a :class:`LogError` naming the file, the column, the
value and where it is.
"""
from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from tsa_topp import InvalidParameterError, TSAToppError

__all__ = ["LogError", "RigLog", "ColumnMap", "COLUMNS", "REQUIRED", "read_log", "write_log",
           "MIN_SAMPLES", "SLACK_TENSION"]

#: canonical column -> (unit, what)
COLUMNS = {
    "t_s": ("s", "sample time"),
    "theta_rad": ("rad", "motor encoder angle"),
    "X_m": ("m", "payload contraction"),
    "torque_Nm": ("N·m", "motor torque"),
    "current_A": ("A", "motor current (with a torque constant instead of torque_Nm)"),
    "tension_N": ("N", "string tension (load cell; optional)"),
}
REQUIRED = ("t_s", "theta_rad", "X_m", "torque_Nm")
#: fewest samples a log must have: a 0.2 s record at 1 kHz; the derivative filter alone spans 51
MIN_SAMPLES = 200
#: a load-cell reading at or below this is a slack string [N]: the model holds only while T > 0,
#: and a cell's zero drifts by a fraction of a newton
SLACK_TENSION = 0.5


class LogError(InvalidParameterError):
    """A rig log that cannot be used: the message names the file, the column and the value."""


@dataclass(frozen=True)
class ColumnMap:
    """Where each canonical column is in a user's log, and the factor to SI.

    Parameters
    ----------
    names : mapping canonical column -> the log's column name
    factors : mapping canonical column -> factor that turns the log's values into SI (default 1)
    torque_constant : float or None — k_t [N·m/A]: with it the torque is ``current_A`` × k_t
    """

    names: Mapping[str, str] = field(default_factory=dict)
    factors: Mapping[str, float] = field(default_factory=dict)
    torque_constant: float | None = None

    def __post_init__(self) -> None:
        for key in list(self.names) + list(self.factors):
            if key not in COLUMNS:
                raise LogError(f"column map: unknown column {key!r}; valid: {', '.join(COLUMNS)}")
        for key, f in self.factors.items():
            if isinstance(f, bool) or not isinstance(f, (int, float)) or not math.isfinite(f) or f == 0:
                raise LogError(f"column map: factor of {key} = {f!r} must be a finite non-zero number")
        k = self.torque_constant
        if k is not None and (isinstance(k, bool) or not isinstance(k, (int, float)) or not math.isfinite(k) or k <= 0):
            raise LogError(f"torque constant = {k!r} N·m/A must be finite and > 0")

    @classmethod
    def parse(cls, items: Sequence[str], torque_constant: float | None = None) -> "ColumnMap":
        """From ``canonical=name`` or ``canonical=name*factor`` strings (the CLI's ``--column``)."""
        names, factors = {}, {}
        for item in items:
            m = re.fullmatch(r"\s*([A-Za-z_]+)\s*=\s*([^*]+?)\s*(?:\*\s*(\S+))?\s*", item)
            if not m:
                raise LogError(f"--column {item!r}: expected CANONICAL=NAME or CANONICAL=NAME*FACTOR")
            key, name, factor = m.groups()
            if key not in COLUMNS:
                raise LogError(f"--column {item!r}: unknown column {key!r}; valid: {', '.join(COLUMNS)}")
            names[key] = name
            if factor is not None:
                try:
                    factors[key] = float(factor)
                except ValueError:
                    raise LogError(f"--column {item!r}: factor {factor!r} is not a number") from None
        return cls(names, factors, torque_constant)

    def name(self, key: str) -> str:
        return self.names.get(key, key)


@dataclass(frozen=True, eq=False)
class RigLog:
    """One log of a rig, SI; every array has shape (n,), validated on construction.

    Parameters
    ----------
    t : time [s], strictly increasing; theta : motor angle [rad]; X : contraction [m];
    torque : motor torque [N·m]; tension : string tension [N] or None (no load cell)
    source : str — where it came from (file name), for messages
    """

    t: np.ndarray
    theta: np.ndarray
    X: np.ndarray
    torque: np.ndarray
    tension: np.ndarray | None = None
    source: str = "log"

    def __post_init__(self) -> None:
        arrays = {"t_s": self.t, "theta_rad": self.theta, "X_m": self.X, "torque_Nm": self.torque}
        if self.tension is not None:
            arrays["tension_N"] = self.tension
        n = None
        for key, value in arrays.items():
            a = np.asarray(value, dtype=float)
            if a.ndim != 1:
                raise LogError(f"{self.source}: column {key} must be one-dimensional, got shape {a.shape}")
            if n is None:
                n = a.size
            elif a.size != n:
                raise LogError(f"{self.source}: column {key} has {a.size} samples, t_s has {n}")
            bad = np.flatnonzero(~np.isfinite(a))
            if bad.size:
                raise LogError(f"{self.source}: column {key} has {bad.size} non-finite value(s), the first "
                               f"({a[bad[0]]}) at row {bad[0] + 1}")
            object.__setattr__(self, _FIELD[key], a)
        if n < MIN_SAMPLES:
            raise LogError(f"{self.source}: {n} samples; a log needs at least {MIN_SAMPLES}")
        dt = np.diff(self.t)
        back = np.flatnonzero(dt <= 0)
        if back.size:
            i = int(back[0])
            raise LogError(f"{self.source}: t_s must increase strictly; row {i + 2} has t = {self.t[i + 1]:.9g} s "
                           f"after {self.t[i]:.9g} s")

    @property
    def n(self) -> int:
        return int(self.t.size)

    @property
    def duration(self) -> float:
        """t[-1] − t[0] [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def rate(self) -> float:
        """Median sample rate [Hz]."""
        return float(1.0 / np.median(np.diff(self.t)))

    @property
    def has_tension(self) -> bool:
        return self.tension is not None

    def check_taut(self) -> "RigLog":
        """``self`` if the load cell (where there is one) never reads a slack string; else LogError.

        Not part of construction, so that a slack run can still be written and read back as what it is."""
        if self.tension is not None:
            slack = np.flatnonzero(self.tension <= SLACK_TENSION)
            if slack.size:
                i = int(slack[0])
                raise LogError(f"{self.source}: the string went slack: tension_N = {self.tension[i]:.3g} N <= "
                               f"{SLACK_TENSION} N at t = {self.t[i]:.6g} s ({slack.size} samples); the model "
                               "holds only while the string pulls: cut the log or re-run with more tension")
        return self

    def window(self, start: float, stop: float) -> "RigLog":
        """The samples with start ≤ t < stop [s] (same source name with the window appended)."""
        k = (self.t >= start) & (self.t < stop)
        return RigLog(self.t[k], self.theta[k], self.X[k], self.torque[k],
                      None if self.tension is None else self.tension[k], f"{self.source}[{start:g}-{stop:g} s]")


_FIELD = {"t_s": "t", "theta_rad": "theta", "X_m": "X", "torque_Nm": "torque", "tension_N": "tension"}


def read_log(path: str | Path, columns: ColumnMap | None = None) -> RigLog:
    """Read a rig log CSV (header row, then one sample per row).

    Parameters
    ----------
    path : str or Path
    columns : ColumnMap, optional — the log's own column names and factors to SI

    Returns
    -------
    RigLog

    Raises
    ------
    LogError — unreadable file, no header, a missing column, a cell that is not a number, NaN,
        time that does not increase, too few samples, a slack string
    """
    cmap = columns or ColumnMap()
    source = str(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise LogError(f"{source}: cannot read the log ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise LogError(f"{source}: not a text CSV file") from None
    if not rows:
        raise LogError(f"{source}: empty file (a log needs a header row and samples)")
    header = [h.strip() for h in rows[0]]
    index = {h: i for i, h in enumerate(header)}
    wanted = list(REQUIRED)
    if cmap.torque_constant is not None:
        wanted[wanted.index("torque_Nm")] = "current_A"
    if cmap.name("tension_N") in index:
        wanted.append("tension_N")
    missing = [f"{key}" + (f" (as {cmap.name(key)!r})" if cmap.name(key) != key else "")
               for key in wanted if cmap.name(key) not in index]
    if missing:
        hint = " (or current_A with a torque constant)" if "torque_Nm" in missing else ""
        raise LogError(f"{source}: missing column(s) {', '.join(missing)}{hint}; the header has "
                       f"{', '.join(header) or 'nothing'}")
    body = [r for r in rows[1:] if any(c.strip() for c in r)]
    data: dict[str, np.ndarray] = {}
    for key in wanted:
        col = index[cmap.name(key)]
        values = np.empty(len(body))
        for i, r in enumerate(body):
            try:
                values[i] = float(r[col])
            except (ValueError, IndexError):
                cell = r[col] if col < len(r) else "(missing)"
                raise LogError(f"{source}: row {i + 2}, column {cmap.name(key)}: {cell!r} is not a number") from None
        data[key] = values * cmap.factors.get(key, 1.0)
    if "current_A" in data:
        data["torque_Nm"] = data.pop("current_A") * cmap.torque_constant
    return RigLog(data["t_s"], data["theta_rad"], data["X_m"], data["torque_Nm"], data.get("tension_N"),
                  source=source)


def write_log(path: str | Path, log: RigLog) -> int:
    """Write ``log`` with the canonical columns (``tension_N`` where it has one); returns the rows.

    Raises TSAToppError when the file cannot be written."""
    cols = [("t_s", log.t), ("theta_rad", log.theta), ("X_m", log.X), ("torque_Nm", log.torque)]
    if log.tension is not None:
        cols.append(("tension_N", log.tension))
    try:
        with open(path, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow([c for c, _ in cols])
            for row in zip(*(v for _, v in cols)):
                w.writerow([f"{x:.10g}" for x in row])
    except OSError as exc:
        raise TSAToppError(f"cannot write {path}: {exc.strerror}") from None
    return log.n
