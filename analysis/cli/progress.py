"""Progress of a CLI step that takes more than a couple of seconds, on stderr.

On a terminal: a tqdm bar when tqdm is installed (the report extra), else one line rewritten in
place. Elsewhere (CI, a log file): one line per step with its counts, at most one every
``every_s`` seconds and always the last. A step whose total is unknown (work done inside a call
that reports nothing) shows a spinner on a terminal and a start and an end line elsewhere.
"""
from __future__ import annotations

import importlib.util
import sys
import threading
import time
from typing import TextIO

__all__ = ["StepProgress", "Spinner"]


def _tty(stream: TextIO) -> bool:
    return bool(getattr(stream, "isatty", lambda: False)())


class StepProgress:
    """A ``progress(done, total)`` callback for a counted step (the atlas's nodes, a sweep's tasks).

    Parameters
    ----------
    label : str — what is being done, at the head of each line
    unit : str — what is counted ("plans", "configurations")
    stream : text stream — default ``sys.stderr``
    every_s : float — seconds between lines without a terminal [s]
    """

    def __init__(self, label: str, unit: str = "steps", stream: TextIO | None = None, every_s: float = 5.0):
        self.label, self.unit, self.stream, self.every_s = label, unit, stream, every_s
        self._start = time.monotonic()
        self._last = -float("inf")
        self._bar = None

    def __call__(self, done: int, total: int) -> None:
        stream = self.stream or sys.stderr
        if _tty(stream) and importlib.util.find_spec("tqdm") is not None:
            self._tqdm(stream, done, total)
            return
        now = time.monotonic()
        last = done >= total
        if not last and now - self._last < (0.2 if _tty(stream) else self.every_s):
            return
        self._last = now
        text = f"{self.label}: {done}/{total} {self.unit} ({100.0 * done / max(total, 1):.0f} %), {now - self._start:.0f} s"
        stream.write(("\r\x1b[2K" + text + ("\n" if last else "")) if _tty(stream) else text + "\n")
        stream.flush()

    def _tqdm(self, stream: TextIO, done: int, total: int) -> None:
        from tqdm import tqdm

        if self._bar is None:
            self._bar = tqdm(total=total, desc=self.label, unit=self.unit.rstrip("s") or "step", file=stream, leave=True)
        self._bar.update(done - self._bar.n)
        if done >= total:
            self._bar.close()


class Spinner:
    """A context manager for a step that reports no counts: a spinner with the elapsed time on a
    terminal, a start line and an end line (with the elapsed time) elsewhere."""

    def __init__(self, text: str, stream: TextIO | None = None):
        self.text, self.stream = text, stream
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def __enter__(self) -> "Spinner":
        stream = self.stream or sys.stderr
        self._start = time.monotonic()
        if _tty(stream):
            self._thread = threading.Thread(target=self._spin, args=(stream,), daemon=True)
            self._thread.start()
        else:
            stream.write(f"{self.text} ...\n")
            stream.flush()
        return self

    def _spin(self, stream: TextIO) -> None:
        frames = "|/-\\"
        k = 0
        while not self._stop.wait(0.2):
            stream.write(f"\r\x1b[2K{frames[k % 4]} {self.text} {time.monotonic() - self._start:.0f} s")
            stream.flush()
            k += 1

    def __exit__(self, kind, value, tb) -> None:
        stream = self.stream or sys.stderr
        self._stop.set()
        if self._thread is not None:
            self._thread.join()
            stream.write("\r\x1b[2K")
        stream.write(f"{self.text}: {'done' if kind is None else 'stopped'} in {time.monotonic() - self._start:.1f} s\n")
        stream.flush()
