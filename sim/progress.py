"""Progress bars for long jobs, drawn by tqdm, and only on a terminal.

CI logs and pipes never see carriage-return lines: when the stream is not a
TTY the bar is disabled.  Two small interfaces: ``ProgressBar(total, label)``, ``update(done)`` with the
absolute amount done, ``close()`` (``simulate``, ``sweep``); and
:class:`StepProgress`, a job of a known number of named steps (``repro``,
``bench``), whose step lines are printed either way, above the bar on a terminal.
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
        stream = sys.stderr if stream is None else stream
        self._done, self._total, self._bar = 0, max(1, int(total)), None
        if on_terminal(stream):  # off a terminal tqdm is not even imported
            from tqdm import tqdm

            self._bar = tqdm(total=self._total, desc=label, file=stream, delay=delay, leave=False,
                             dynamic_ncols=True, unit_scale=True)

    def update(self, done: int) -> None:
        done = min(int(done), self._total)
        if done > self._done:
            if self._bar is not None:
                self._bar.update(done - self._done)
            self._done = done

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class StepProgress:
    """A job of ``total`` named steps: ``progress(message, done)`` prints the step's line and moves
    the bar to ``done`` steps (default: one more than before).

    On a terminal the lines are printed above a tqdm bar (``tqdm.write``), elsewhere as plain
    lines; ``lines=False`` keeps only the bar (e.g. when stdout carries JSON, the lines are
    still not needed).  Use it as a context manager, or call :meth:`close`.
    """

    def __init__(self, total: int, label: str, stream=None, lines: bool = True):
        self._stream = sys.stderr if stream is None else stream
        self._lines, self._done, self._total, self._bar = lines, 0, max(1, int(total)), None
        if on_terminal(self._stream):  # off a terminal tqdm is not even imported
            from tqdm import tqdm

            self._bar = tqdm(total=self._total, desc=label, file=self._stream, leave=False, mininterval=0,
                             dynamic_ncols=True, unit="step")  # few steps: draw each

    def __call__(self, message: str, done: int | None = None) -> None:
        if self._lines:
            if self._bar is None:
                print(message, file=self._stream, flush=True)
            else:
                self._bar.write(message, file=self._stream)
        done = min(self._total, self._done + 1 if done is None else int(done))
        if done > self._done:
            if self._bar is not None:
                self._bar.update(done - self._done)
            self._done = done

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()

    def __enter__(self) -> "StepProgress":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
