"""Budgets for the symbolic steps (theory/budget.py, theory/conditions/sympy_guard.py).

Every limit here is small (tenths of a second) so the suite stays fast; each test
can fail: the runaway work is real (an infinite loop, sympy's slow solve), and the
tests measure that it ends near its deadline with the right reason.
"""
import threading
import time

import pytest
import sympy

from bcast.theory import budget as B
from bcast.theory.conditions import CONDITIONS, check_all
from bcast.theory.conditions.sympy_guard import guarded, within_budget
from bcast.theory.gains import paper_gains
from bcast.theory.perturbations import make_perturbation
from bcast.theory.tasks import task_from_expression
from bcast.theory.verdicts import Verdict

SLACK = 0.5  # seconds a Timeout may arrive after its deadline on a loaded machine


def spin():
    while True:
        sum(range(100))


def test_budget_for_scales_every_step_and_refuses_nonsense():
    small = B.budget_for(1.0)
    factor = 1.0 / B.DEFAULT_STEP_SECONDS
    for step in B.STEPS:
        assert getattr(small, step) == pytest.approx(getattr(B.DEFAULT_BUDGET, step) * factor)
    assert small.parse == pytest.approx(0.5) and small.condition == pytest.approx(3.0)
    assert small.precision_bits == B.DEFAULT_BUDGET.precision_bits
    for bad in (0, -1, float("inf"), float("nan")):
        with pytest.raises(ValueError):
            B.budget_for(bad)


def test_the_ambient_budget_is_scoped_and_restored():
    assert B.current_budget() is B.DEFAULT_BUDGET
    inner = B.budget_for(2.0)
    with B.use_budget(inner):
        assert B.current_budget() is inner
        with pytest.raises(RuntimeError):
            with B.use_budget(B.budget_for(3.0)):
                raise RuntimeError("inside")
        assert B.current_budget() is inner
    assert B.current_budget() is B.DEFAULT_BUDGET


def test_a_step_that_runs_out_is_unknown_naming_step_and_budget():
    with B.use_budget(B.budget_for(0.3)):
        start = time.monotonic()
        value, reason = guarded(spin, step="solve")
        elapsed = time.monotonic() - start
    assert value is None and reason == "budget: solve exhausted 0.3 s"
    assert 0.3 <= elapsed < 0.3 + SLACK


def test_an_unnamed_step_is_named_from_the_sympy_call_that_ran_out():
    x = sympy.Symbol("x")
    # sympy's solve of this degree-19 polynomial takes about 3 s (0.5 s at degree 11, which is
    # too close to the 0.3 s budget on a loaded machine), ten times the budget
    slow = sympy.prod([x - i for i in range(1, 21)]).diff(x)
    with B.use_budget(B.budget_for(0.3)):
        value, reason = guarded(lambda: sympy.solve(slow, x))
    assert value is None and reason == "budget: solve exhausted 0.3 s"


def test_an_outer_limit_is_not_swallowed_by_an_inner_step():
    def condition():
        first = guarded(spin, step="simplify")  # 0.3 s, caught here
        spin()  # then the condition's own 0.9 s run out: not caught by any guarded
        return first

    with B.use_budget(B.budget_for(0.3)):
        start = time.monotonic()
        result = within_budget("C9", condition)
        elapsed = time.monotonic() - start
    assert isinstance(result, Verdict) and result.verdict == "unknown" and result.name == "C9"
    assert result.detail.startswith("unknown (budget: C9 exhausted 0.9 s")
    assert result.data["budget"]["seconds"] == pytest.approx(0.9)
    assert 0.9 <= elapsed < 0.9 + SLACK


def test_an_outer_deadline_inside_an_inner_step_ends_the_outer_block():
    with B.use_budget(B.budget_for(10.0)):
        start = time.monotonic()
        with pytest.raises(B.Timeout) as info:
            with B.time_limit(0.2, step="condition", label="outer") as outer:
                guarded(spin, step="solve")  # its own 10 s would be later: the outer 0.2 s ends it
        assert info.value.token is outer
        assert time.monotonic() - start < 0.2 + SLACK


def test_timeout_is_not_an_exception_so_broad_handlers_cannot_swallow_it():
    assert not issubclass(B.Timeout, Exception)

    def swallowing():
        while True:
            try:
                spin()
            except Exception:  # noqa: BLE001 - what sympy does in places
                pass

    with B.use_budget(B.budget_for(0.2)):
        value, reason = guarded(swallowing, step="series")
    assert value is None and "series exhausted" in reason


def test_limits_hold_off_the_main_thread_too():
    out = {}

    def worker(name):
        with B.use_budget(B.budget_for(0.3)):
            start = time.monotonic()
            out[name] = guarded(spin, step="interval"), time.monotonic() - start
            out[name + "-after"] = guarded(lambda: 1 + 1)

    threads = [threading.Thread(target=worker, args=(f"t{i}",)) for i in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join(10)
    for i in range(3):
        (value, reason), elapsed = out[f"t{i}"]
        assert value is None and reason == "budget: interval exhausted 0.3 s"
        assert 0.3 <= elapsed < 0.3 + 2 * SLACK
        assert out[f"t{i}-after"] == (2, None)  # no stray Timeout after the limit ended


def test_no_timer_is_left_armed():
    import signal

    with B.use_budget(B.budget_for(0.2)):
        guarded(lambda: None)
        guarded(spin)
    assert signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)
    assert signal.getsignal(signal.SIGALRM) in (signal.SIG_DFL, signal.default_int_handler, None) or callable(
        signal.getsignal(signal.SIGALRM))
    time.sleep(0.3)  # nothing fires later


def test_evalf_precision_is_capped_so_huge_floors_stay_unevaluated_quickly():
    k = sympy.Symbol("k", integer=True, nonnegative=True)
    expr = sympy.floor(sympy.exp(sympy.exp(k)))  # at k = 20: 7e8 bits, one uninterruptible multiplication
    B.cap_precision()
    start = time.monotonic()
    value, reason = guarded(lambda: sympy.simplify(expr.subs(k, 20)))
    assert time.monotonic() - start < 5
    assert value is None or value.has(sympy.floor)  # never computed to 7e8 bits
    with B.use_budget(B.DEFAULT_BUDGET._replace(precision_bits=64)):
        assert sympy.floor(sympy.pi * 10**31).is_Integer is False  # needs ~145 bits: refused by the cap
    sympy.core.cache.clear_cache()  # sympy caches the unevaluated floor made under the small cap
    assert sympy.floor(sympy.pi * 10**31) == 31415926535897932384626433832795


def test_every_condition_of_the_registry_is_bounded():
    """Each condition runs within the budget's condition limit, whatever its own steps do."""
    # coupled to a second variable: the kernel's one-variable rules (which decide the product alone at once)
    # do not apply, and the exact solve of the search does not end
    task = task_from_expression("(x_1_1-1)*(x_1_1-2)*(x_1_1-3)*(x_1_1-4)*(x_1_1-5)*(x_1_1-6)*(x_1_1-7)"
                                "*(x_1_1-8)*(x_1_1-9)*(x_1_1-10) + x_1_1*x_1_2**2", N=1, n=2)
    gains = paper_gains(0.5, 10, 0.9, 0.1, 0.2)
    with B.use_budget(B.budget_for(0.5)):
        start = time.monotonic()
        results = check_all(task, gains, make_perturbation("bernoulli"))
        elapsed = time.monotonic() - start
    assert list(results) == list(CONDITIONS)
    c3 = results["C3"]  # the exact solve takes 34-41 s unbounded
    assert c3.verdict == "unknown" and c3.method == "budget" and "C3 exhausted 1.5 s" in c3.detail
    assert elapsed < len(CONDITIONS) * 1.5 + 5 * SLACK


@pytest.mark.parametrize("thread", [False, True], ids=["main-thread", "other-thread"])
def test_a_timeout_python_drops_in_a_weakref_callback_is_raised_again(thread):
    """A limit that runs out inside a weakref callback (sympy's caches run them) still ends the step."""
    import weakref

    outcome = {}

    def step():
        class Node:
            pass

        start = time.monotonic()
        try:
            with B.time_limit(0.2):
                node = Node()
                ref = weakref.ref(node, lambda _: time.sleep(0.5))  # the limit runs out in here
                del node
                while time.monotonic() - start < 3.0:  # without the re-raise: runs on to the end
                    pass
        except B.Timeout:
            outcome["raised"] = time.monotonic() - start
        del ref

    if thread:
        worker = threading.Thread(target=step)
        worker.start()
        worker.join()
    else:
        step()
    assert "raised" in outcome and outcome["raised"] < 1.5, outcome
