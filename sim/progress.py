"""A small hand-written progress bar on stderr (no dependency)."""
from __future__ import annotations

import sys
import time


class ProgressBar:
    """``update(done)`` redraws at most every ``interval`` seconds; ``close()`` ends the line."""

    def __init__(self, total: int, label: str = "simulate", stream=None, interval: float = 0.2,
                 width: int = 30, delay: float = 0.5):
        self.total = max(1, int(total))
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.interval = interval
        self.width = width
        self.start = time.perf_counter()
        self.last = self.start + delay - interval  # nothing drawn for short runs
        self.shown = False

    def update(self, done: int) -> None:
        now = time.perf_counter()
        if now - self.last < self.interval and (done < self.total or not self.shown):
            return
        self.last = now
        frac = min(1.0, done / self.total)
        filled = int(round(frac * self.width))
        elapsed = now - self.start
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        bar = "#" * filled + "-" * (self.width - filled)
        self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}% {elapsed:6.1f}s eta {eta:6.1f}s")
        self.stream.flush()
        self.shown = True

    def close(self) -> None:
        if self.shown:
            self.last = 0.0
            self.update(self.total)
            self.stream.write("\n")
            self.stream.flush()
