"""A small progress bar with an ETA.

A small progress bar with an ETA, on stderr: the bar on a terminal, the one-line summary
always (unless quiet).
"""

from __future__ import annotations

import sys
import time


class Progress:
    """Progress of one stage: ``with Progress("capmap", total) as p: p.update(n)``.

    Prints a bar with the rate and the estimated time left at most every 0.5 s, and a
    one-line summary when the stage ends. Nothing is printed when ``quiet``.
    """

    def __init__(self, stage: str, total: int, *, unit: str = "items", quiet: bool = False, stream=None):
        self.stage, self.total, self.unit, self.quiet = stage, max(int(total), 0), unit, quiet
        # Items done before this run (trials already stored): reported apart, not in the rate.
        self.already = 0
        self.stream = stream or sys.stderr
        self.done = 0
        self.start = time.perf_counter()
        self._last = 0.0
        self.summary = ""
        self._tty = hasattr(self.stream, "isatty") and self.stream.isatty()

    def __enter__(self) -> "Progress":
        return self

    def update(self, n: int = 1) -> None:
        """Counts n more items done; redraws the bar at most every 0.5 s."""
        self.done += n
        now = time.perf_counter()
        if self.quiet or not self._tty or (now - self._last < 0.5 and self.done < self.total):
            return
        self._last = now
        elapsed = now - self.start
        rate = (self.done - self.already) / elapsed if elapsed > 0 else 0.0
        frac = self.done / self.total if self.total else 1.0
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        eta = 0.0 if self.done >= self.total else eta
        bar = "#" * int(30 * frac) + "-" * (30 - int(30 * frac))
        self.stream.write(
            f"\r{self.stage}: [{bar}] {self.done}/{self.total} {self.unit} {rate:,.0f}/s ETA {_fmt(eta)}   "
        )
        self.stream.flush()

    def __exit__(self, exc_type, exc, tb) -> None:
        if self.quiet:
            return
        elapsed = time.perf_counter() - self.start
        end = "interrupted" if exc_type else "done"
        if self.already and self.already == self.done:
            count = f"{self.done} {self.unit}, all already stored"
        elif self.already:
            count = f"{self.done} {self.unit} ({self.already} already stored, {self.done - self.already} new)"
        else:
            count = f"{self.done} {self.unit}"
        line = f"{self.stage}: {end}, {count} in {_fmt(elapsed)}{'; ' + self.summary if self.summary else ''}"
        self.stream.write(("\r" + line + " " * 30 if self._tty else line) + "\n")
        self.stream.flush()


def _fmt(seconds: float) -> str:
    if seconds == float("inf"):
        return "?"
    m, s = divmod(int(seconds + 0.5), 60)
    return f"{m}m{s:02d}s" if m else f"{s}s"
