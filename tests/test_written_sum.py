"""One reading of J's written sum: the kernel's (bcast/kernel/templates.py) and the theory side's numerics
(theory/tasks/structure.py) agree on which texts are sums of templates and on what each summand weighs.

A text is structured on the theory side exactly where the kernel reads it per template; there the
structure's numerics equal the expanded task's (its sympy J compiled whole) at small N, and the kernel's
exact J at a rational point equals the structure's float J there.
"""
from fractions import Fraction

import numpy as np
import pytest
from flint import fmpq
from hypothesis import given, settings

from bcast.kernel import Rejected, Session, syntax
from bcast.kernel.templates import written, written_sum
from bcast.testing import strategies as S
from bcast.theory import codegen
from bcast.theory.tasks import task_from_expression
from tests.tolerances import COMPILED_VS_SYMPY_RTOL

#: Texts both sides read per template: weights around sums, bodies split at + and -.
READ = [
    "0.5*sum(i<j, exp(-norm2(x_i - x_j))) + sum(i, norm2(x_i - p_i))",
    "2*sum(i, norm2(x_i - p_i))",
    "sum(i, norm2(x_i - p_i))/4 - 3*sum(i<j, 1/(1 + norm2(x_i - x_j)))",
    "sum(i, norm2(x_i - p_i) + exp(-x_i_1**2))",
    "-(sum(i, x_i_1**2) - 2*(sum(i<j, x_i_1*x_j_2) + x_1_2))",
    "(1/3)*sum(i<j, norm2(x_i - x_j - (p_i - p_j)) + x_j_1*x_j_2)",
]
#: Bodies that name a fixed robot (x_1, x_2_1): the theory side reads them per template, the kernel
#: refuses them ("names the coordinate x_1_2 of a fixed robot"); issue 26's follow-up item 2, not done.
FIXED_ROBOT = [pytest.param(text, marks=pytest.mark.xfail(strict=True, reason="the kernel refuses bodies that "
                                                          "name a fixed robot (issue 26 follow-up, item 2)"))
               for text in ("sum(i, norm2(x_i - x_1)) + norm2(x_1 - p_1)",
                            "sum(i, norm2(x_i - p_i)) + sum(i, exp(-norm2(x_i - x_1)))",
                            "(1/3)*sum(i<j, norm2(x_i - x_j - (p_i - p_j)) + x_2_1*x_j_2)")]
#: Texts neither side reads per template (each its own expansion on both).
REFUSED = [
    "prod(i, x_i_1)",
    "log(1 + sum(i, x_i_1**2))",
    "sum(i, sum(j, x_i_1*x_j_1))",
    "x_1_1*sum(i, x_i_2**2)",
    "sqrt(2)*sum(i, x_i_1**2)",
    "sum(i, x_i_1)*sum(i, x_i_2)",
]


def _targets(N, n=2):
    return np.round(np.random.default_rng(N).integers(-6, 7, size=(N, n)) / 4, 6)


def _kernel_reads(text, N, targets, n=2):
    rows = [[repr(float(v)) for v in row] for row in targets]
    session = Session({"condition": "C1", "task": {"J": text, "N": N, "n": n, "targets": rows, "box": None}})
    try:
        return written(session.ctx)
    except Rejected:
        return None


def _agree(text, N):
    targets = _targets(N)
    task = task_from_expression(text, N=N, n=2, targets=targets, x0=np.zeros((N, 2)))
    reading = _kernel_reads(text, N, targets)
    assert (reading is None) == (task.structure is None), (text, reading, task.structure)
    if reading is None:
        return
    assert "expr" not in task.__dict__
    x = np.random.default_rng(N + 1).normal(size=(3, N, 2))
    expanded = codegen.compile_task(task.expr, task.symbols, N, 2)
    np.testing.assert_allclose(task.cost(x), expanded.cost(x), rtol=COMPILED_VS_SYMPY_RTOL, atol=1e-12)
    np.testing.assert_allclose(task.gradient(x), expanded.gradient(x), rtol=COMPILED_VS_SYMPY_RTOL, atol=1e-12)
    np.testing.assert_allclose(task.hessian(x), expanded.hessian(x), rtol=COMPILED_VS_SYMPY_RTOL, atol=1e-12)
    # the kernel's exact J at a rational point is the structure's J there
    point = np.round(x[0] * 8) / 8
    value = reading.value([fmpq(int(v * 8), 8) for v in point.ravel()])
    assert float(value) == pytest.approx(float(task.cost(point[None])[0]), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("text", READ + REFUSED + FIXED_ROBOT)
@pytest.mark.parametrize("N", [2, 4])
def test_the_kernel_and_the_numerics_read_the_same_written_sum(text, N):
    _agree(text, N)


@pytest.mark.parametrize("text", REFUSED)
def test_what_is_not_a_sum_of_templates_is_refused_on_both_sides(text):
    task = task_from_expression(text, N=3, n=2)
    assert task.structure is None
    with pytest.raises(Rejected):
        written_sum(syntax.parse(text, robots=(3, 2)).template)


@settings(max_examples=25, deadline=None)
@given(S.written_sums(fixed_robots=False))  # fixed robots: FIXED_ROBOT above
def test_random_written_sums_are_read_alike(case):
    text, N, _ = case
    _agree(text, N)


def test_the_weights_are_the_kernels():
    task = task_from_expression("0.5*sum(i<j, exp(-norm2(x_i - x_j))) - sum(i, norm2(x_i - p_i))/4 + 3*x_1_1",
                                N=3, n=2, targets=_targets(3))
    # a factor around a sum is read off; inside a plain term it stays that term's (3*x_1_1: weight 1)
    assert [t.weight for t in task.structure.terms] == [Fraction(1, 2), Fraction(-1, 4), Fraction(1)]
    assert [t.index_set.kind if t.index_set else None for t in task.structure.terms] == ["pairs", "robots", None]
