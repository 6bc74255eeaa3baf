"""Time and precision budgets for every symbolic step, read from one ambient context.

A :class:`Budget` holds one limit per step kind (:data:`STEPS`): ``parse``,
``simplify``, ``solve``, ``derivative``, ``interval`` (bisection), ``series``,
``sympy`` (any other sympy call) and ``condition`` (one condition of Theorem 1
as a whole), plus ``precision_bits``, the largest working precision any sympy
``evalf`` may use.  The budget in force is ambient: :func:`use_budget` sets it
for a block (a :class:`contextvars.ContextVar`, so threads and asyncio tasks
each see their own), :func:`current_budget` reads it, and every
:func:`time_limit` called without an explicit number of seconds takes its
step's limit from it.  ``--budget SECONDS`` of a command (check, proofs, simulate,
sweep, design) runs it under :func:`command_budget` ``(SECONDS)``: every step's limit
as :func:`budget_for` ``(SECONDS)``, and one deadline SECONDS from the start that no
step extends; the numerical loops (the engines, the sweeps' chunks) read it through
:func:`remaining` and stop at their next whole batch.

:func:`time_limit` raises :class:`Timeout` when its block runs past its
seconds.  It nests: an inner limit never extends an outer one, and a Timeout
names the limit that ran out (``token``), so an inner handler lets an outer
budget's Timeout pass.  Timeout derives from BaseException, so the many
``except Exception`` blocks inside sympy cannot swallow it.

How a runaway step is stopped:

- on the main thread, by SIGALRM (``setitimer``): the handler raises between two
  bytecodes of whatever Python code runs;
- on any other thread (signals reach only the main thread), by a watchdog
  thread that raises the Timeout in the limited thread
  (``PyThreadState_SetAsyncExc``, CPython), also between two bytecodes.

Neither interrupts one long call into C.  Such calls are kept short by bounding
their inputs instead: the parser refuses exact numbers beyond
``MAX_RESULT_BITS`` and constants beyond ``MAX_MAGNITUDE_BITS``
(:mod:`bcast.theory.parser`), and :func:`cap_precision` makes every sympy
``evalf`` beyond ``precision_bits`` raise ``PrecisionExhausted`` (sympy's own
"cannot evaluate" signal) instead of computing, e.g., ``floor(exp(exp(20)))``
to 7e8 bits in one big-integer multiplication.  With those bounds a Timeout
arrived within 5 ms of its deadline in every case measured (conditions of long
products, nested exponentials, degree-64 polynomials); tests/test_budget.py
checks 0.5 s on a loaded machine.

This module imports nothing from the rest of bcast except the foundation, and
sympy only when :func:`cap_precision` is called.
"""
from __future__ import annotations

import contextlib
import contextvars
import math
import signal
import sys
import threading
import time
from typing import NamedTuple

__all__ = [
    "Budget",
    "COMMAND_OVERHEAD_SECONDS",
    "DEFAULT_BUDGET",
    "budget_ended",
    "command_budget",
    "remaining",
    "DEFAULT_STEP_SECONDS",
    "STEPS",
    "Timeout",
    "budget_for",
    "cap_precision",
    "current_budget",
    "step_of_frame",
    "time_limit",
    "use_budget",
]

#: Seconds of one symbolic step by default; ``--budget SECONDS`` scales every limit by SECONDS / this.
DEFAULT_STEP_SECONDS = 10.0
#: What a command with ``--budget SECONDS`` may take beyond SECONDS: the process's start-up and imports
#: before the budget starts, the last step or batch in flight when it ends, and writing the output
#: (measured on the 2-core reference machine, docs/tutorials/swarm.md; stated in every --budget help).
COMMAND_OVERHEAD_SECONDS = 5.0


class Budget(NamedTuple):
    """Per-step limits (seconds) and the precision cap (bits) of the symbolic work.

    Attributes
    ----------
    parse : float
        Parsing one expression, including the exact decisions on its constants.
    simplify, solve, derivative, interval, series : float
        One sympy simplification, equation solve, derivative, interval bisection,
        series/limit test.
    sympy : float
        Any other guarded sympy call (a :func:`time_limit` without a named step).
    condition : float
        One condition of Theorem 1 as a whole (all its steps together).
    precision_bits : int
        The largest working precision of any sympy ``evalf`` (:func:`cap_precision`).
    deadline, command : float or None
        The whole command's end (``time.monotonic()``) and its seconds (:func:`command_budget`): every
        :func:`time_limit` ends by then, and the engines and sweeps stop at their next whole batch.
    """

    parse: float = DEFAULT_STEP_SECONDS / 2
    simplify: float = DEFAULT_STEP_SECONDS
    solve: float = DEFAULT_STEP_SECONDS
    derivative: float = DEFAULT_STEP_SECONDS
    interval: float = DEFAULT_STEP_SECONDS
    series: float = DEFAULT_STEP_SECONDS
    sympy: float = DEFAULT_STEP_SECONDS
    condition: float = 3 * DEFAULT_STEP_SECONDS
    precision_bits: int = 4096
    #: ``time.monotonic()`` at which the whole command's budget ends (:func:`command_budget`), or None.
    deadline: float | None = None
    #: The command's budget in seconds, for messages (None without a deadline).
    command: float | None = None

    def seconds(self, step: str) -> float:
        """The limit of ``step`` (a name of :data:`STEPS`; anything else counts as ``sympy``)."""
        return float(getattr(self, step)) if step in STEPS else float(self.sympy)

    def scaled(self, factor: float) -> "Budget":
        """Every time limit multiplied by ``factor`` (the precision cap unchanged)."""
        return self._replace(**{step: getattr(self, step) * factor for step in STEPS})


#: The step kinds of a :class:`Budget`, each with its own time limit.
STEPS = ("parse", "simplify", "solve", "derivative", "interval", "series", "sympy", "condition")

#: The limits used when no budget is set.
DEFAULT_BUDGET = Budget()

_CURRENT: contextvars.ContextVar[Budget] = contextvars.ContextVar("bcast_budget", default=DEFAULT_BUDGET)


def current_budget() -> Budget:
    """The budget in force (:data:`DEFAULT_BUDGET` unless :func:`use_budget` set one)."""
    return _CURRENT.get()


@contextlib.contextmanager
def use_budget(budget: Budget):
    """Run the block under ``budget`` (restored afterwards, also on errors)."""
    if not isinstance(budget, Budget):
        raise TypeError(f"expected a Budget, got {type(budget).__name__}")
    token = _CURRENT.set(budget)
    try:
        yield budget
    finally:
        _CURRENT.reset(token)


def budget_for(seconds: float) -> Budget:
    """The budget of ``--budget SECONDS``: every step gets SECONDS (parse half, a condition three times).

    Raises ValueError unless ``seconds`` is finite and > 0 (the CLI turns it into one line).
    """
    seconds = float(seconds)
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"a budget must be a finite number of seconds > 0, got {seconds!r}")
    return DEFAULT_BUDGET.scaled(seconds / DEFAULT_STEP_SECONDS)


def command_budget(seconds: float, started: float | None = None) -> Budget:
    """The budget of a whole command given ``--budget SECONDS``: every step's limit as :func:`budget_for`, and a
    deadline SECONDS after ``started`` (``time.monotonic()``; default now: the command line passes its own
    start) that no step extends (nor the deadline of a command budget already in force, which stays the
    outer bound).  Raises ValueError as :func:`budget_for` does."""
    budget = budget_for(seconds)
    deadline, command = (time.monotonic() if started is None else float(started)) + float(seconds), float(seconds)
    outer = current_budget()
    if outer.deadline is not None and outer.deadline <= deadline:
        deadline, command = outer.deadline, outer.command
    return budget._replace(deadline=deadline, command=command)


def remaining() -> float | None:
    """Seconds left of the command's budget in force (may be <= 0), or None without one."""
    deadline = current_budget().deadline
    return None if deadline is None else deadline - time.monotonic()


def budget_ended() -> bool:
    """Whether the command's budget in force has run out (False without one)."""
    left = remaining()
    return left is not None and left <= 0


# ---------------------------------------------------------------- which step ran out

# sympy entry points, by the step kind they belong to (the outermost sympy frame names the step).
_STEP_OF_FUNCTION = {
    "simplify": "simplify", "trigsimp": "simplify", "nsimplify": "simplify", "radsimp": "simplify",
    "factor": "simplify", "cancel": "simplify", "together": "simplify", "expand": "simplify",
    "minimal_polynomial": "simplify",
    "solve": "solve", "linsolve": "solve", "nonlinsolve": "solve", "solveset": "solve", "roots": "solve",
    "real_roots": "solve", "nroots": "solve", "count_roots": "solve", "intervals": "solve",
    "diff": "derivative", "gradient_exprs": "derivative", "sparse_hessian": "derivative",
    "differentiate_program": "derivative", "doit": "derivative",
    "limit": "series", "is_convergent": "series", "summation": "series", "series": "series",
    "interval_bounds": "interval",
    "c3_templates_region": "interval", "c3_templates_sublevel": "interval", "c3_templates_nonnegative": "interval",
    "check_c3_templates": "solve",  # issue 26: the per-template kernel rules and the structured search
    "parse_expression": "parse",
}


def step_of_frame(frame) -> str:
    """The step a frame stack is in: the kind of its outermost sympy entry point (or bcast helper) that
    has one, with the function when it is not the kind's name (``"solve (real_roots)"``).

    Used to name the step in "unknown (budget: solve exhausted 10 s)" when the limit that ran
    out was set around a larger block (a whole condition).
    """
    found = None
    while frame is not None:
        module = frame.f_globals.get("__name__", "")
        name = frame.f_code.co_name
        if (module.startswith("sympy") or module.startswith("bcast")) and name in _STEP_OF_FUNCTION:
            found = name  # keep walking outwards: the outermost entry point is the step
        frame = frame.f_back
    if found is None:
        return "sympy"
    kind = _STEP_OF_FUNCTION[found]
    return kind if kind == found else f"{kind} ({found})"


# ---------------------------------------------------------------- nested time limits


class Timeout(BaseException):
    """A :func:`time_limit` ran out.

    Attributes: ``step`` (the limit's step kind), ``seconds`` (its length), ``label``
    (what the limit was set around, e.g. ``"C3"``, or None), ``token`` (the limit
    itself, so a handler can tell its own Timeout from an outer one's) and ``where``
    (the step the code was in, :func:`step_of_frame`).  ``reason`` and ``str()`` are
    ``"budget: solve exhausted 10 s"`` or, for a labelled limit,
    ``"budget: C3 exhausted 30 s (in solve)"``.
    """

    def __init__(self, limit: "_Limit", where: str):
        super().__init__(limit.step, limit.seconds)
        self.step, self.seconds, self.label, self.token, self.where = (
            limit.step, limit.seconds, limit.label, limit.owner if limit.owner is not None else limit, where)
        self.command = limit.command
        self.limit = limit  # so a Timeout swallowed where Python cannot raise (a weakref callback) is raised again

    @property
    def reason(self) -> str:
        if self.command is not None:  # the command's deadline, not the step's own limit, ended it
            within = f"{self.label}, in {self.where}" if self.label else self.where
            return f"budget: the command's {self.command:g} s ran out (in {within})"
        if self.label:
            return f"budget: {self.label} exhausted {self.seconds:g} s (in {self.where})"
        return f"budget: {self.where} exhausted {self.seconds:g} s"

    def __str__(self) -> str:
        return self.reason


class _Limit:
    """One active limit: its deadline (time.monotonic), step kind, seconds, label and thread."""

    __slots__ = ("deadline", "step", "seconds", "label", "thread", "expired", "active", "command", "owner")

    def __init__(self, deadline: float, step: str, seconds: float, label: str | None, command: float | None = None,
                 owner=None):
        self.deadline, self.step, self.seconds, self.label = deadline, step, seconds, label
        self.command = command  # the command budget's seconds when its deadline, not ``seconds``, sets this one's
        self.owner = owner  # the time_limit whose limit this is (a Timeout's token)
        self.thread = threading.get_ident()
        self.expired = False
        self.active = True


_STATE = threading.local()  # per thread: .limits, the active limits, outermost first


def _limits() -> list:
    limits = getattr(_STATE, "limits", None)
    if limits is None:
        limits = _STATE.limits = []
    return limits


def _where(limit: _Limit, frame) -> str:
    named = limit.step in STEPS and limit.step not in ("sympy", "condition") and not limit.label
    return limit.step if named else step_of_frame(frame)


def _expired_limit(limits, now):
    """The earliest-deadline limit that has passed (outermost on ties), or None."""
    due = [limit for limit in limits if not limit.expired and limit.deadline <= now]
    return min(due, key=lambda limit: limit.deadline) if due else None


# -- main thread: SIGALRM


def _on_alarm(signum, frame):
    limits = _limits()
    limit = _expired_limit(limits, time.monotonic())
    if limit is None:  # an early wake-up: arm again for the rest
        _arm(limits)
        return
    limit.expired = True
    raise Timeout(limit, _where(limit, frame))


def _redeliver(timeout: "Timeout") -> bool:
    """Raise a swallowed Timeout again soon: its limit is made due once more (True if it still stands)."""
    limit = getattr(timeout, "limit", None)
    if limit is None:
        return False
    if _signals_usable() and limit in _limits():
        limit.expired = False
        signal.setitimer(signal.ITIMER_REAL, 1e-3)  # after the callback that dropped it has returned
        return True
    with _WATCH_LOCK:
        if limit.active and limit in _WATCHED:
            limit.expired = False
            _WATCH_LOCK.notify()
            return True
    return False


class _UnraisableHook:
    """sys.unraisablehook while limits are used: a Timeout raised inside a weakref callback or ``__del__``
    is printed and dropped by Python, and the step would run on past its limit; it is raised again instead."""

    def __init__(self, previous):
        self.previous = previous

    def __call__(self, unraisable) -> None:
        if isinstance(unraisable.exc_value, Timeout) and _redeliver(unraisable.exc_value):
            return
        self.previous(unraisable)


def _hook_unraisable() -> None:
    if not isinstance(sys.unraisablehook, _UnraisableHook):
        sys.unraisablehook = _UnraisableHook(sys.unraisablehook)


def _arm(limits) -> None:
    """Point the timer at the earliest pending deadline, or disarm it."""
    pending = [limit.deadline for limit in limits if not limit.expired]
    if not pending:
        signal.setitimer(signal.ITIMER_REAL, 0)
        return
    signal.setitimer(signal.ITIMER_REAL, max(min(pending) - time.monotonic(), 1e-4))


# -- other threads: a watchdog thread raises the Timeout asynchronously in the limited thread

_PENDING: dict = {}  # thread ident -> the limit whose Timeout is being delivered to it
_WATCH_LOCK = threading.Condition()
_WATCHED: list = []  # active limits of non-main threads
_WATCHDOG: list = []  # the watchdog thread, once started


class _AsyncTimeout(Timeout):
    """The Timeout delivered into a non-main thread (PyThreadState_SetAsyncExc instantiates it there)."""

    def __init__(self):
        limit = _PENDING.pop(threading.get_ident(), None)
        if limit is None:  # pragma: no cover - delivered after its limit ended: cleared by time_limit
            limit = _Limit(time.monotonic(), "sympy", 0.0, None)
        super().__init__(limit, _where(limit, sys._getframe(1)))


def _async_raise(thread_ident: int) -> bool:
    try:
        import ctypes

        set_async = ctypes.pythonapi.PyThreadState_SetAsyncExc
    except (ImportError, AttributeError):  # pragma: no cover - not CPython
        return False
    exception = None if thread_ident < 0 else _AsyncTimeout
    ident = abs(thread_ident)
    return set_async(ctypes.c_ulong(ident), None if exception is None else ctypes.py_object(exception)) == 1


def _watch() -> None:
    with _WATCH_LOCK:
        while True:
            now = time.monotonic()
            due = [limit for limit in _WATCHED if limit.active and not limit.expired and limit.deadline <= now]
            for limit in due:
                # the outermost due limit of its thread first (an outer budget ends the inner one too)
                if _PENDING.get(limit.thread) is None:
                    limit.expired = True
                    _PENDING[limit.thread] = limit
                    _async_raise(limit.thread)
            pending = [limit.deadline for limit in _WATCHED if limit.active and not limit.expired]
            _WATCH_LOCK.wait(timeout=None if not pending else max(min(pending) - now, 1e-3))


def _watch_start(limit: _Limit) -> None:
    with _WATCH_LOCK:
        if not _WATCHDOG:
            thread = threading.Thread(target=_watch, name="bcast-budget-watchdog", daemon=True)
            _WATCHDOG.append(thread)
            thread.start()
        _WATCHED.append(limit)
        _WATCH_LOCK.notify()


def _watch_stop(limit: _Limit) -> None:
    with _WATCH_LOCK:
        limit.active = False
        if limit in _WATCHED:
            _WATCHED.remove(limit)
        if _PENDING.get(limit.thread) is limit:  # raised but not yet delivered: cancel it
            _PENDING.pop(limit.thread)
            _async_raise(-limit.thread)


def _signals_usable() -> bool:
    return hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()


class time_limit:  # noqa: N801 - used as a function: ``with time_limit(...)``
    """Raise :class:`Timeout` if the block runs past ``seconds`` (default: the ambient budget's ``step``).

    The limit is the object itself: ``limit = time_limit(...)``, ``with limit: ...``, then
    ``except Timeout as t: if t.token is limit: ...`` tells this limit's Timeout from an outer one's, also
    when it ran out while the block was being entered (a limit the command's deadline has already
    reached).  ``with time_limit(...) as limit`` binds the same object.  ``label`` names what the limit
    is set around (e.g. ``"C3"``) in the Timeout's reason.  Works on any thread (see the module
    docstring); nested limits never extend outer ones, nor the command budget's deadline.
    """

    def __init__(self, seconds: float | None = None, *, step: str = "sympy", label: str | None = None):
        self._seconds, self.step, self.label = seconds, step, label
        self._limit = self._previous = None
        self._signals = self._outermost = False

    def __enter__(self) -> "time_limit":
        budget = current_budget()
        seconds = float(budget.seconds(self.step) if self._seconds is None else self._seconds)
        cap_precision()
        limits = _limits()
        now, command = time.monotonic(), None
        if budget.deadline is not None and budget.deadline - now < seconds:  # the command's end comes first
            seconds, command = max(budget.deadline - now, 0.0), budget.command
        limit = self._limit = _Limit(now + max(seconds, 0.0), self.step, seconds, self.label, command, owner=self)
        _hook_unraisable()
        self._signals = _signals_usable()
        self._outermost = not limits
        if self._signals and self._outermost:
            self._previous = signal.signal(signal.SIGALRM, _on_alarm)
        limits.append(limit)
        try:
            if self._signals:
                _arm(limits)
            else:
                _watch_start(limit)
        except BaseException:  # this limit ran out while being entered: undone as on leaving
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(self, *exc) -> bool:
        limits = _limits()
        limit = self._limit
        if limit in limits:
            limits.remove(limit)
        if self._signals:
            if self._outermost:
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(signal.SIGALRM, self._previous)
            else:
                _arm(limits)
        else:
            _watch_stop(limit)
        return False


# ---------------------------------------------------------------- bounded precision

_CAPPED = False


def cap_precision() -> None:
    """Make sympy's ``evalf`` refuse working precisions above the budget's ``precision_bits``.

    sympy evaluates ``floor``/``ceiling`` of a constant at a precision as large as the
    number's magnitude in bits (``floor(exp(1e10))`` asks for 1.4e10 bits, in single
    big-integer operations no signal can interrupt).  Past the cap, evalf raises
    ``PrecisionExhausted``, which sympy treats as "cannot evaluate" (the floor stays
    unevaluated).  Installed once, when sympy is loaded; a no-op before that.
    """
    global _CAPPED
    if _CAPPED or "sympy" not in sys.modules:
        return
    import sympy.core.evalf as evalf_module

    original = evalf_module.evalf
    exhausted = evalf_module.PrecisionExhausted

    def capped_evalf(x, prec, options):
        if prec > _CURRENT.get().precision_bits:
            raise exhausted(f"precision {prec} bits exceeds the budget's {_CURRENT.get().precision_bits} bits")
        return original(x, prec, options)

    capped_evalf.__wrapped__ = original
    evalf_module.evalf = capped_evalf
    for name in ("sympy.polys.polytools", "sympy.polys.numberfields.galois_resolvents"):
        module = sys.modules.get(name)
        if module is not None and getattr(module, "evalf", None) is original:
            module.evalf = capped_evalf
    _CAPPED = True
