"""Where a sweep is, and the one progress display of every long step (sweeps and the report's stages).

:class:`Progress` is what :func:`~tsa_topp.analysis.sweep.run_tasks` reports after every task;
:class:`ProgressPrinter` writes it to a terminal (one line, rewritten) or to a log (a line every
``every_s`` seconds). :func:`steps` wraps the steps of a stage the same way: a tqdm bar on a
terminal, one line with its count in a log; :func:`stage` is the line of a stage that runs elsewhere
(worker processes) and reports through a printer of its own.
"""
from __future__ import annotations

import contextlib
import math
import os
import sys
import time
from dataclasses import dataclass
from typing import Iterable, Iterator, TextIO, TypeVar

__all__ = ["Progress", "TaskFailure", "ProgressPrinter", "clock", "steps", "stage"]

_T = TypeVar("_T")


# --- progress and failures -------------------------------------------------------------------------
@dataclass(frozen=True)
class Progress:
    """Where a sweep is.

    Attributes
    ----------
    done : int — tasks finished (resumed ones included), failed ones included
    total : int — tasks of the sweep
    failed : int — tasks that raised
    resumed : int — tasks taken from the journal, not run
    elapsed_s : float — wall time since the sweep started [s]
    workers : int — workers running the tasks (local processes, or the Dask workers now connected)
    failure : TaskFailure or None — the failure that was just reported, if any
    """

    done: int
    total: int
    failed: int
    resumed: int
    elapsed_s: float
    workers: int
    failure: "TaskFailure | None" = None

    @property
    def rate(self) -> float:
        """Tasks finished per second by this run (resumed ones do not count) [1/s]."""
        ran = self.done - self.resumed
        return ran / self.elapsed_s if self.elapsed_s > 0 and ran > 0 else 0.0

    @property
    def eta_s(self) -> float:
        """Seconds left at the current rate (inf before the first task finished) [s]."""
        left = self.total - self.done
        return 0.0 if left == 0 else (left / self.rate if self.rate > 0 else math.inf)

    def line(self, label: str = "sweep") -> str:
        """One line: ``label: done/total (pct), rate, ETA, workers, failed``."""
        pct = 100.0 * self.done / self.total if self.total else 100.0
        eta = "-" if not math.isfinite(self.eta_s) else clock(self.eta_s)
        extra = (f", {self.resumed} resumed" if self.resumed else "") + (f", {self.failed} failed" if self.failed else "")
        return (f"{label}: {self.done}/{self.total} tasks ({pct:.0f} %), {self.rate:.2f} tasks/s, "
                f"elapsed {clock(self.elapsed_s)}, ETA {eta}, {self.workers} worker(s){extra}")


def clock(seconds: float) -> str:
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}" if s >= 3600 else f"{s // 60}:{s % 60:02d}"


@dataclass(frozen=True)
class TaskFailure:
    """A task that raised: its index, its inputs (canonical JSON, shortened), the error and its traceback."""

    index: int
    inputs: str
    error: str
    traceback: str = ""

    def line(self) -> str:
        return f"task {self.index} raised {self.error} (inputs: {self.inputs})"


def _real_terminal(stream: TextIO) -> bool:
    """A terminal a bar can redraw (a file descriptor that is a tty), not just a stream saying so."""
    try:
        return os.isatty(stream.fileno())
    except (AttributeError, OSError, ValueError):
        return False


class ProgressPrinter:
    """A ``progress`` for :func:`~tsa_topp.analysis.sweep.run_tasks` (and :func:`steps`): the one
    progress display of every long step.

    On a terminal: a tqdm bar (done/total, rate, ETA, workers and failures beside it) where tqdm is
    installed and ``stream`` is a real terminal, else :meth:`Progress.line` rewritten in place (at
    most every 0.2 s). Elsewhere (a log file, a pipe) a line every ``every_s`` seconds. The last
    state and every failure always get a line of their own.

    Parameters
    ----------
    label : str — the sweep's name at the head of each line
    stream : text stream — default ``sys.stderr``
    every_s : float — seconds between lines when ``stream`` is not a terminal [s]
    failures_only : bool — write the failures only (no progress lines)
    unit : str — what a task is, on the tqdm bar
    """

    def __init__(self, label: str = "sweep", stream: TextIO | None = None, every_s: float = 30.0,
                 failures_only: bool = False, unit: str = "task"):
        self.label, self.stream, self.every_s, self.failures_only = label, stream, every_s, failures_only
        self.unit = unit
        self._last = -math.inf
        self._open = False   # a rewritten terminal line awaits its newline
        self._bar = None

    def __call__(self, p: Progress) -> None:
        stream = self.stream or sys.stderr
        tty = getattr(stream, "isatty", lambda: False)()
        if tty and not self.failures_only and self._draw_bar(stream, p):
            return
        now = time.monotonic()
        if p.failure is not None:
            self._write(stream, p.failure.line(), tty, final=True)
        if self.failures_only:
            return
        last = p.done == p.total
        if last or now - self._last >= (0.2 if tty else self.every_s):
            self._last = now
            self._write(stream, p.line(self.label), tty, final=last)

    def _draw_bar(self, stream: TextIO, p: Progress) -> bool:
        """Draw ``p`` on a tqdm bar; False where there is none to draw (no tqdm, not a real terminal)."""
        if self._bar is None:
            if not _real_terminal(stream):
                return False
            try:
                from tqdm import tqdm
            except ImportError:
                return False
            width = os.get_terminal_size(stream.fileno()).columns   # 0 on a terminal of no size (a bare pty)
            self._bar = tqdm(total=p.total, desc=self.label, file=stream, unit=self.unit, leave=True,
                             initial=p.done, dynamic_ncols=width > 0, ncols=None if width > 0 else 100)
        if p.failure is not None:
            self._bar.write(p.failure.line(), file=stream)
        self._bar.n = p.done
        extra = (f", {p.resumed} resumed" if p.resumed else "") + (f", {p.failed} failed" if p.failed else "")
        self._bar.set_postfix_str(f"{p.workers} worker(s){extra}", refresh=False)
        self._bar.refresh()
        if p.done == p.total:
            self._bar.close()
        return True

    def _write(self, stream: TextIO, text: str, tty: bool, final: bool) -> None:
        if tty:
            stream.write("\r\x1b[2K" + text + ("\n" if final else ""))
            self._open = not final
        else:
            stream.write(text + "\n")
        stream.flush()


def steps(items: Iterable[_T], label: str, enabled: bool = True, total: int | None = None,
          stream: TextIO | None = None, unit: str = "run") -> Iterator[_T]:
    """``items``, reported on a :class:`ProgressPrinter` as each one is done: a bar on a terminal, in
    a log a line at the start with the count, one every 30 s and one at the end.

    Parameters
    ----------
    items : iterable — the steps (run in this process, one after the other)
    label : str — what the steps are, at the head of each line
    enabled : bool — False: no output at all
    total : int, optional — the number of steps when ``items`` has no length
    """
    items = list(items) if total is None and not hasattr(items, "__len__") else items
    n = total if total is not None else len(items)   # type: ignore[arg-type]
    if not enabled:
        yield from items
        return
    printer = ProgressPrinter(label, stream=stream, unit=unit)
    t0 = time.perf_counter()
    printer(Progress(0, n, 0, 0, 0.0, 1))
    for done, item in enumerate(items, 1):
        yield item
        printer(Progress(done, n, 0, 0, time.perf_counter() - t0, 1))


@contextlib.contextmanager
def stage(label: str, enabled: bool = True, stream: TextIO | None = None) -> Iterator[None]:
    """One line when a stage that reports nothing step by step starts (one batch call, or worker
    processes with a printer of their own) and one with its wall time when it ends."""
    out = stream or sys.stderr
    t0 = time.perf_counter()
    if enabled:
        print(f"{label} ...", file=out, flush=True)
    yield
    if enabled:
        print(f"{label}: done in {clock(time.perf_counter() - t0)}", file=out, flush=True)
