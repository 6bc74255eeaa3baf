"""Progress bars for long jobs, drawn by tqdm, and only on a terminal.

CI logs and pipes never see carriage-return lines: when the stream is not a
TTY the bar is disabled.  One small interface for every job (``simulate``,
``bench``, ``repro``, ``sweep``): ``ProgressBar(total, label)``,
``update(done)`` with the absolute amount done, ``close()``.
"""
from __future__ import annotations

import sys


def on_terminal(stream=None) -> bool:
    """True when ``stream`` (default stderr) is an interactive terminal."""
    stream = sys.stderr if stream is None else stream
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


class ProgressBar:
    """A tqdm bar on ``stream`` (stderr), disabled off a terminal; ``update(done)`` takes the total so far."""

    def __init__(self, total: int, label: str = "simulate", stream=None, delay: float = 0.5):
        from tqdm import tqdm

        stream = sys.stderr if stream is None else stream
        self._done = 0
        self._bar = tqdm(total=max(1, int(total)), desc=label, file=stream, delay=delay, leave=False,
                         disable=not on_terminal(stream), dynamic_ncols=True, unit_scale=True)

    def update(self, done: int) -> None:
        done = min(int(done), self._bar.total)
        if done > self._done:
            self._bar.update(done - self._done)
            self._done = done

    def close(self) -> None:
        self._bar.close()
