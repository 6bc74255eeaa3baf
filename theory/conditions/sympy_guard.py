"""A time limit for sympy calls: a method that raises or runs out of time is inconclusive, never a verdict."""
from __future__ import annotations

import contextlib
import signal
import threading

__all__ = ["SYMPY_TIMEOUT", "Timeout", "time_limit", "guarded"]

#: Seconds any single sympy call may take before its method counts as failed.
SYMPY_TIMEOUT = 10.0


class Timeout(Exception):
    """A sympy call ran past its time limit."""


@contextlib.contextmanager
def time_limit(seconds: float):
    """Raise Timeout after ``seconds`` (SIGALRM; a no-op off the main thread)."""
    usable = hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()
    if not usable:
        yield
        return

    def _expire(signum, frame):
        raise Timeout()

    previous = signal.signal(signal.SIGALRM, _expire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def guarded(function, *args):
    """``(value, None)`` or ``(None, reason)`` if sympy raised or ran out of time."""
    try:
        with time_limit(SYMPY_TIMEOUT):
            return function(*args), None
    except Timeout:
        return None, f"timed out after {SYMPY_TIMEOUT:g} s"
    except Exception as error:  # noqa: BLE001 - any sympy failure makes the method inconclusive
        return None, f"{type(error).__name__}: {' '.join(str(error).split())[:200]}"
