"""The only place sympy becomes numerical code.

Every compiled function takes a batch ``X`` with ``X.shape == (..., len(symbols))``
(the symbols in their fixed, robot-major order).  Backends, registered by name in
:data:`BACKENDS` (``backend=`` of :func:`compile_expression` and :func:`compile_vector`):

- ``numpy`` (default): ``sympy.lambdify(symbols, exprs, modules="numpy", cse=True)``.
  Constant entries (which lambdify returns as Python scalars) are broadcast to the
  batch shape, and evaluation runs under ``np.errstate(all="ignore")``: overflow
  gives inf/nan as data, never a RuntimeWarning.
- ``numba``: the same ``sympy.cse`` of the same expressions, printed as a scalar
  Python function of one flat state vector ``x`` (``x_<i>_<d> = x[k]`` in the fixed
  symbol order, then one line per cse subexpression, :func:`numba_source`) and
  compiled by ``numba.njit`` with ``error_model="numpy"`` (division by zero gives
  inf/nan, as numpy).  The compiled scalar function is the evaluator's ``scalar``
  attribute: the simulation kernels call it (:mod:`bcast.sim.compiled`).  numba is
  imported only when this backend is used.

Both backends are tested against the same hand-derived values and ``expr.subs``.

Derivatives (:func:`compile_task`) are not built by ``sympy.diff`` on the whole
expression, whose product rule blows up on eq. (6)'s products of 15 distances.
Instead the expression becomes a straight-line program, one short line per
subexpression (:func:`program_of`), and the chain rule runs line by line
(:func:`differentiate_program`, forward mode, applied twice for the Hessian).  The
program's lines are handed to lambdify as its cse block, so the symbol order stays
fixed and every line is computed once.  :func:`gradient_exprs` and
:func:`hessian_matrix` give the plain sympy derivatives for symbolic use and tests.

The package holds one concern per module (each imports only those listed before it):

- :mod:`.common`: float-safe numbers, lambdify with cse, batches of rows (shared by the others);
- :mod:`.expressions`: whole expressions by backend (:data:`BACKENDS`, :func:`compile_expression`,
  :func:`compile_vector`, :func:`numba_source`) and :func:`bit_identical`;
- :mod:`.derivatives`: straight-line programs and their derivatives, :func:`compile_task`;
- :mod:`.templates`: a structured task's templates (:func:`template_lines`, :func:`compile_template`,
  :func:`structured_cost_source`);
- :mod:`.generated`: the generated modules numba caches by file (:func:`load_generated`).

Every public name is importable from here (``from bcast.theory import codegen``).
"""
from __future__ import annotations

from bcast.theory.codegen.common import Array
from bcast.theory.codegen.derivatives import (
    CompiledTask,
    Program,
    compile_program,
    compile_task,
    differentiate_program,
    gradient_exprs,
    hessian_matrix,
    program_of,
    sparse_hessian,
)
from bcast.theory.codegen.expressions import (
    BACKENDS,
    Backend,
    bit_identical,
    compile_expression,
    compile_vector,
    numba_source,
)
from bcast.theory.codegen.generated import generated_dir, generated_loaded, load_generated
from bcast.theory.codegen.templates import (
    EXACT_FUNCTIONS,
    PRODUCT_POWER_LIMIT,
    CompiledTemplate,
    StructuredCostTerm,
    TemplateLines,
    compile_template,
    structured_cost_source,
    template_lines,
)

__all__ = [
    "Array", "BACKENDS", "Backend", "CompiledTask", "CompiledTemplate", "EXACT_FUNCTIONS", "PRODUCT_POWER_LIMIT",
    "Program", "StructuredCostTerm", "TemplateLines", "bit_identical", "compile_expression", "compile_program",
    "compile_task", "compile_template", "compile_vector", "differentiate_program", "generated_dir",
    "generated_loaded", "gradient_exprs", "hessian_matrix", "load_generated", "numba_source", "program_of",
    "sparse_hessian", "structured_cost_source", "template_lines",
]
