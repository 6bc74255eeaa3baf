"""J as written: a sum of templates over index sets and plain terms (issue 26, the structured task).

An expression task whose written J (:attr:`bcast.kernel.syntax.Tree.template`) is a top-level sum
(:func:`bcast.kernel.templates.written_sum`, the kernel's reading) of

- ``sum(i, BODY)`` over the robots i = 1..N, ``sum(i<j, BODY)`` over the pairs i < j (i-major), and
- plain terms (no binder inside),

has a :class:`Structure`: its :class:`Term` s, in the written order, each with its weight, its
:class:`~bcast.kernel.syntax.IndexSet` (None for a plain term), the kernel's body node and its local
variables in a fixed order.  A term's *slots* are the robots it touches: its bound indices (in the
index set's order), then the literal robots its body names (``x_3_1``: robot 3), increasing.  Its
local variables are ``x_<slot>_<d>`` for every slot and d = 1..n, slot-major (``x_i_1, x_i_2, x_j_1,
x_j_2``, ``x_3_1``, ...); its parameters the bound slots' targets ``p_<slot>_<d>``.  At an assignment
(i, j) the slots are robots ``Term.robots(N)[a]`` (0-based), and a slot that names the same robot as
another (``sum(i, norm2(x_i - x_1))`` at i = 1) simply reads the same coordinates.

Numerics, vectorised over the index arrays (gather ``x[:, robots[:, s]]``, one block of assignments
at a time; scatter-add with ``np.add.at``), from one small sympy expression per term differentiated
once (:func:`bcast.theory.codegen.compile_template`); never from the sympy expression of the whole J:

- :meth:`Structure.cost` (batch, N, n) -> (batch,): each term's values summed in order (the first,
  then each next added: a sequential sum, which the numba kernel repeats exactly), then the terms
  in order, each times its weight (``J = w_1 t_1``, then ``J = J + w_k t_k``);
- :meth:`Structure.gradient` -> (batch, N, n);
- :meth:`Structure.hessian_blocks`: per term, its robots (P, k) and blocks (..., P, k n, k n);
  :meth:`Structure.hessian_sparse` at one point (scipy.sparse CSR, (N n, N n)); :meth:`Structure.hessian`
  dense, for small tasks.

Work and memory grow with the task as written: the terms' index sets times their (small) code, never
with an expansion.  The numbers of a template are its literals and the bound robots' targets; the
sympy of a template with targets as symbols is defined where the written body is (the kernel, which
decides every verdict, reads the written tree).
"""
from __future__ import annotations

from fractions import Fraction
from functools import cached_property
from typing import NamedTuple

import numpy as np

from bcast.errors import InputError
from bcast.kernel import syntax

__all__ = ["Term", "Structure", "structure_of", "BLOCK_ELEMENTS", "MAX_STRUCTURED_COORDINATES"]

#: Elements (batch x assignments) of one block of a term's evaluation; each line of its code holds
#: one such array, so a block's working memory is about 8 x this x the lines.
BLOCK_ELEMENTS = 2**16
#: Largest N*n of a structured task (its x0 and targets are (N, n) float arrays, the targets also
#: exact decimals for the kernel: about 2 us per coordinate to read them).
MAX_STRUCTURED_COORDINATES = 10**6


class Term(NamedTuple):
    """One term of the written top-level sum (see the module docstring).

    Attributes
    ----------
    weight : Fraction
        The exact factor of the summand as written (``a - sum(i, ...)``: -1; ``0.5*sum(...)``: 1/2;
        ``sum(...)/4``: 1/4), read by the kernel (:func:`bcast.kernel.templates.written_sum`).
    index_set : IndexSet or None
        The template's index set (robots or pairs); None for a plain term (one assignment).
    body : bcast.kernel.syntax.Node
        The kernel's tree of the term: the template's body (``xref``/``pref`` leaves for the bound
        robots) or the plain term itself.
    slots : tuple
        The bound index names (``("i",)``, ``("i", "j")``), then the literal robots (1-based ints).
    variables : tuple of str
        The local variables, slot-major: ``x_<slot>_<d>``.
    parameters : tuple of str
        The targets ``p_<slot>_<d>`` of the bound slots whose target the body reads, slot-major.
    """

    weight: Fraction
    index_set: syntax.IndexSet | None
    body: syntax.Node
    slots: tuple
    variables: tuple
    parameters: tuple

    @property
    def sign(self) -> int:
        """The sign of :attr:`weight` (+1 or -1; a weight is never 0)."""
        return 1 if self.weight > 0 else -1

    @property
    def factor(self) -> float:
        """The weight as the float the numerics multiply by (1.0 and -1.0 exactly: ``J + (-1.0) * t`` is
        ``J - t`` to the bit)."""
        return float(self.weight)

    @property
    def bound(self) -> tuple:
        """The bound index names (empty for a plain term)."""
        return () if self.index_set is None else tuple(self.index_set.indices)

    @property
    def literal(self) -> tuple:
        """The literal robots (1-based) among the slots."""
        return self.slots[len(self.bound):]

    def target_of(self, parameter: str, robots) -> tuple[int, int]:
        """(robot, d), both 0-based, of the parameter ``p_<index>_<d>`` at an assignment's ``robots`` (k,)."""
        _, index, d = parameter.split("_")
        return int(robots[self.slots.index(index)]), int(d) - 1

    def size(self, N: int) -> int:
        """Assignments (values summed) for N robots: N, N(N-1)/2, or 1."""
        return 1 if self.index_set is None else self.index_set.size(N)

    def robots(self, N: int, start: int = 0, stop: int | None = None) -> np.ndarray:
        """The 0-based robot of each slot at assignments ``start:stop`` (the written order): (P, k) ints."""
        size = self.size(N)
        stop = size if stop is None else min(stop, size)
        count = max(0, stop - start)
        columns = []
        if self.index_set is not None and self.index_set.kind == "robots":
            columns.append(np.arange(start, stop, dtype=np.int64))
        elif self.index_set is not None:
            columns.extend(pair_indices(N, start, stop))
        columns.extend(np.full(count, robot - 1, dtype=np.int64) for robot in self.literal)
        if not columns:
            return np.zeros((count, 0), dtype=np.int64)
        return np.stack(columns, axis=1)


def pair_indices(N: int, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
    """(i, j), 0-based, of the pairs i < j number ``start:stop`` in i-major order, without building the
    others (pair a has i = the largest with i N - i(i+1)/2 <= a)."""
    a = np.arange(start, stop, dtype=np.int64)
    # rows begin at b(i) = i N - i (i + 1) / 2; invert by the quadratic formula, then correct by one
    first = lambda i: i * N - i * (i + 1) // 2  # noqa: E731
    guess = np.floor(((2 * N - 1) - np.sqrt(np.maximum((2 * N - 1) ** 2 - 8.0 * a, 0.0))) / 2).astype(np.int64)
    guess = np.clip(guess, 0, max(N - 2, 0))
    guess -= (first(guess) > a).astype(np.int64)
    guess += (first(guess + 1) <= a).astype(np.int64)
    return guess, a - first(guess) + guess + 1


def _term(weight, index_set, body: syntax.Node, n: int) -> Term:
    """The term of one summand of the written sum (:func:`bcast.kernel.templates.written_sum`)."""
    literal, targeted = set(), set()
    for child in body.walk():
        if child.op == "var" and child.value.startswith("x_"):
            literal.add(int(child.value.split("_")[1]))
        elif child.op == "pref":
            targeted.add(child.value[0])
    bound = () if index_set is None else tuple(index_set.indices)
    slots = bound + tuple(sorted(literal))
    variables = tuple(f"x_{slot}_{d}" for slot in slots for d in range(1, n + 1))
    parameters = tuple(f"p_{slot}_{d}" for slot in bound if slot in targeted for d in range(1, n + 1))
    return Term(Fraction(int(weight.p), int(weight.q)), index_set, body, slots, variables, parameters)


def structure_of(tree: syntax.Tree, targets=None) -> "Structure | None":
    """The :class:`Structure` of a parsed text with robots, or None when its written J is not a sum of
    templates and plain terms or has no template at all (a text without ``sum`` is its own expansion).

    The written sum is the kernel's reading (:func:`bcast.kernel.templates.written_sum`: the same summands,
    weights and refusals), so a text is structured here exactly where the kernel reads it per template;
    a template's body is kept whole here (one code per template), where the kernel splits it at + for its
    rules.  ``targets`` are the task's float targets (N, n) (None: the text names none)."""
    from bcast.kernel import Rejected
    from bcast.kernel.templates import written_sum

    if tree.robots is None or not tree.structured:
        return None
    N, n = tree.robots
    try:
        summands = written_sum(tree.template)
    except Rejected:
        return None
    return Structure(tuple(_term(s.weight, s.index, s.body, n) for s in summands), N, n, targets, tree.text)


class Structure:
    """J as a sum of :class:`Term` s over index sets (see the module docstring); immutable.

    Parameters
    ----------
    terms : tuple of Term
        In the written order.
    N, n : int
        Robots and coordinates per robot.
    targets : array_like (N, n) or None
        The bound robots' targets p (the parameters of the templates).
    text : str
        J as written.
    """

    def __init__(self, terms, N: int, n: int, targets, text: str):
        self.terms, self.N, self.n, self.text = tuple(terms), int(N), int(n), text
        self.targets = None if targets is None else np.array(targets, dtype=float).reshape(N, n)
        if self.targets is not None:
            self.targets.setflags(write=False)

    def __repr__(self) -> str:
        kinds = ", ".join(term.index_set.kind if term.index_set else "plain" for term in self.terms)
        return f"Structure({kinds}; N={self.N}, n={self.n})"

    # -- size --------------------------------------------------------------------------
    @property
    def assignments(self) -> int:
        """Values summed per evaluation of J (every term's index set)."""
        return sum(term.size(self.N) for term in self.terms)

    def work(self) -> int:
        """Elements one evaluation of J touches: each assignment reads its slots' coordinates and
        targets and runs the term's code (its lines), a cost model for the size estimates."""
        total = 0
        for term, code in zip(self.terms, self.codes):
            total += term.size(self.N) * (len(term.variables) + len(term.parameters) + len(code.lines.lines) + 1)
        return total

    def working_bytes(self, batch: int) -> int:
        """Peak bytes of one evaluation of :meth:`cost` over ``batch`` states (arithmetic only): one block
        of assignments of the widest term (its gathered coordinates, parameters and one array per line
        of its code, plus the sequential sum's two), and the index arrays of the block."""
        widest = max([len(term.variables) + len(term.parameters) + len(code.lines.lines) + 4
                      for term, code in zip(self.terms, self.codes)] or [1])
        block = min(max(1, BLOCK_ELEMENTS // max(1, batch)), max([t.size(self.N) for t in self.terms] or [1]))
        return 8 * batch * block * widest + 8 * block * (3 + max([len(t.slots) for t in self.terms] or [0]))

    # -- symbolic, per term ------------------------------------------------------------
    @cached_property
    def symbols(self) -> tuple:
        """Per term: (its variables' sympy Symbols, its parameters' Symbols), real."""
        import sympy

        return tuple((tuple(sympy.Symbol(v, real=True) for v in term.variables),
                      tuple(sympy.Symbol(p, real=True) for p in term.parameters)) for term in self.terms)

    @cached_property
    def expressions(self) -> tuple:
        """Per term: its sympy expression over its local symbols (:func:`bcast.theory.parser.template_to_sympy`),
        within the parser's limits; bad text raises InputError here."""
        from bcast.theory.parser import template_to_sympy

        out = []
        for term, (variables, parameters) in zip(self.terms, self.symbols):
            table = {s.name: s for s in variables + parameters}
            out.append(template_to_sympy(term.body, table))
        return tuple(out)

    @cached_property
    def codes(self) -> tuple:
        """Per term: its :class:`bcast.theory.codegen.CompiledTemplate` (compiled once)."""
        from bcast.theory import codegen

        return tuple(codegen.compile_template(expr, variables, parameters)
                     for expr, (variables, parameters) in zip(self.expressions, self.symbols))

    @property
    def exact(self) -> bool:
        """Whether every term's code is correctly rounded, so the numpy and numba costs agree bit for bit."""
        return all(code.lines.exact for code in self.codes)

    # -- numerics ----------------------------------------------------------------------
    def _batch(self, x) -> tuple[np.ndarray, tuple]:
        x = np.asarray(x, dtype=float)
        if x.ndim < 2 or x.shape[-2:] != (self.N, self.n):
            raise InputError(f"state must have shape (..., {self.N}, {self.n}), got {x.shape}")
        shape = x.shape[:-2]
        return x.reshape((-1, self.N, self.n)), shape

    def _blocks(self, term: Term, batch: int):
        """(start, stop, robots (P, k)) of the term's assignments in blocks of at most BLOCK_ELEMENTS / batch."""
        size = term.size(self.N)
        step = max(1, BLOCK_ELEMENTS // max(1, batch))
        for start in range(0, size, step):
            stop = min(size, start + step)
            yield start, stop, term.robots(self.N, start, stop)

    @staticmethod
    def _coordinate_major(x: np.ndarray) -> np.ndarray:
        """(n, batch, N), contiguous: each coordinate's values, so a gather is one contiguous take."""
        return np.ascontiguousarray(np.moveaxis(x, -1, 0))

    def _columns(self, term: Term, coords: np.ndarray, robots: np.ndarray) -> list:
        """The term's arguments at a block: each variable (batch, P), then each parameter (P,);
        ``coords`` from :meth:`_coordinate_major`."""
        columns = []
        for s in range(len(term.slots)):
            columns.extend(np.take(coords[d], robots[:, s], axis=1) for d in range(self.n))
        for s, slot in enumerate(term.bound):
            if f"p_{slot}_1" in term.parameters:
                columns.extend(self.targets[robots[:, s], d] for d in range(self.n))
        return columns

    def term_totals(self, x) -> np.ndarray:
        """Each term's sum over its index set (weight not applied): (len(terms), batch)."""
        x, _ = self._batch(x)
        batch = x.shape[0]
        coords = self._coordinate_major(x)
        out = np.zeros((len(self.terms), batch))
        with np.errstate(all="ignore"):
            for t, (term, code) in enumerate(zip(self.terms, self.codes)):
                carry = None
                for start, stop, robots in self._blocks(term, batch):
                    values = np.broadcast_to(code.value(*self._columns(term, coords, robots)), (batch, stop - start))
                    if carry is not None:
                        values = np.concatenate([carry[:, None], values], axis=1)
                    carry = np.cumsum(values, axis=1)[:, -1]  # sequential: the kernel's order
                out[t] = 0.0 if carry is None else carry
        return out

    def cost(self, x) -> np.ndarray:
        """J at each state of ``x`` (..., N, n) -> (...): the terms' totals in order, each times its weight."""
        flat, shape = self._batch(x)
        totals = self.term_totals(flat)
        with np.errstate(all="ignore"):
            J = self.terms[0].factor * totals[0]
            for term, total in zip(self.terms[1:], totals[1:]):
                J = J + term.factor * total
        return np.asarray(J, dtype=float).reshape(shape)

    def gradient(self, x) -> np.ndarray:
        """dJ/dx at each state, (..., N, n): each term's gradient scattered to its robots."""
        flat, shape = self._batch(x)
        batch = flat.shape[0]
        G = np.zeros((batch, self.N, self.n))
        coords = self._coordinate_major(flat)
        with np.errstate(all="ignore"):
            for term, code in zip(self.terms, self.codes):
                if not term.variables:
                    continue
                for start, stop, robots in self._blocks(term, batch):
                    entries = code.gradient(*self._columns(term, coords, robots))
                    values = np.empty((batch, stop - start, len(term.variables)))
                    for k, entry in enumerate(entries):
                        values[..., k] = entry
                    if term.weight != 1:
                        values = term.factor * values
                    for s in range(len(term.slots)):
                        np.add.at(G, (slice(None), robots[:, s]), values[..., s * self.n:(s + 1) * self.n])
        return G.reshape(shape + (self.N, self.n))

    def hessian_blocks(self, x) -> list:
        """Per term: ``(robots, blocks)``, robots (P, k) 0-based and blocks (..., P, k n, k n), the term's
        Hessian in its local variables (weight applied) at each assignment; k n = len(term.variables)."""
        flat, shape = self._batch(x)
        batch = flat.shape[0]
        coords = self._coordinate_major(flat)
        out = []
        with np.errstate(all="ignore"):
            for term, code in zip(self.terms, self.codes):
                m = len(term.variables)
                robots = term.robots(self.N)
                blocks = np.zeros((batch, robots.shape[0], m, m))
                if m:
                    for start, stop, part in self._blocks(term, batch):
                        entries = code.hessian(*self._columns(term, coords, part))
                        k = 0
                        for r in range(m):
                            for c in range(r, m):
                                blocks[:, start:stop, r, c] = entries[k]
                                blocks[:, start:stop, c, r] = entries[k]
                                k += 1
                    if term.weight != 1:
                        blocks = term.factor * blocks
                out.append((robots, blocks.reshape(shape + blocks.shape[1:])))
        return out

    def _coordinates(self, term: Term, robots: np.ndarray) -> np.ndarray:
        """(P, k n): the flat robot-major coordinate of each local variable at each assignment."""
        return (robots[:, :, None] * self.n + np.arange(self.n)).reshape(robots.shape[0], len(term.variables))

    def hessian_sparse(self, x):
        """The Hessian at one state x (N, n) as a scipy.sparse CSR matrix (N n, N n), robot-major
        (duplicate entries, where slots share a robot, summed)."""
        from scipy import sparse

        x = np.asarray(x, dtype=float)
        if x.shape != (self.N, self.n):
            raise InputError(f"state must have shape ({self.N}, {self.n}), got {x.shape}")
        rows, cols, data = [], [], []
        for term, (robots, blocks) in zip(self.terms, self.hessian_blocks(x)):
            m = len(term.variables)
            if not m:
                continue
            index = self._coordinates(term, robots)
            rows.append(np.repeat(index, m, axis=1).ravel())
            cols.append(np.tile(index, (1, m)).ravel())
            data.append(blocks.reshape(-1))
        size = self.N * self.n
        if not data:
            return sparse.csr_matrix((size, size))
        matrix = sparse.coo_matrix((np.concatenate(data), (np.concatenate(rows), np.concatenate(cols))),
                                   shape=(size, size))
        return matrix.tocsr()

    def hessian(self, x) -> np.ndarray:
        """The dense Hessian at each state, (..., N n, N n) (from the blocks; for small tasks)."""
        flat, shape = self._batch(x)
        batch, size = flat.shape[0], self.N * self.n
        H = np.zeros((batch, size, size))
        for term, (robots, blocks) in zip(self.terms, self.hessian_blocks(flat)):
            m = len(term.variables)
            if not m:
                continue
            index = self._coordinates(term, robots)
            r = np.repeat(index, m, axis=1).ravel()
            c = np.tile(index, (1, m)).ravel()
            np.add.at(H, (slice(None), r, c), blocks.reshape(batch, -1))
        return H.reshape(shape + (size, size))

    # -- enclosures and exact values, per term -----------------------------------------
    def exact_targets(self) -> list:
        """The targets as the exact decimals they print as (Fractions, (N, n)), as the kernel reads them."""
        from fractions import Fraction

        return [[Fraction(repr(float(v))) for v in row] for row in self.targets] if self.targets is not None else []

    def interval_program(self, gradient: bool = False) -> "TemplateIntervals":
        """Rigorous enclosures of J (or of grad J, robot-major) at interval points, term by term
        (:class:`TemplateIntervals`): for re-verifying witnesses without the sympy of the whole J."""
        return TemplateIntervals(self, gradient)

    def exact_hessian(self) -> dict | None:
        """The Hessian as ``{(r, c): Fraction}`` (every entry, both triangles, nonzero ones) when every term
        is a polynomial of degree <= 2 in its variables with rational coefficients (the targets exact), so
        the Hessian is constant; else None.  Work: the terms' assignments times their entries."""
        import sympy

        targets = self.exact_targets()
        total: dict = {}
        for term, expression, (variables, parameters) in zip(self.terms, self.expressions, self.symbols):
            if not variables:
                continue
            if not expression.is_polynomial(*variables) or sympy.Poly(expression, *variables).total_degree() > 2:
                return None
            m = len(variables)
            entries = {}
            for r in range(m):
                for c in range(m):
                    entry = sympy.diff(expression, variables[r], variables[c])
                    if entry != 0:
                        if entry.free_symbols - set(parameters) or entry.atoms(sympy.Float):
                            return None
                        entries[(r, c)] = entry
            robots = term.robots(self.N)
            index = self._coordinates(term, robots)
            for (r, c), entry in entries.items():
                constant = entry.is_Rational
                for a in range(robots.shape[0]):
                    if constant:
                        value = entry
                    else:
                        value = entry.xreplace({p: sympy.Rational(targets[robot][d]) for p in entry.free_symbols
                                                for robot, d in [term.target_of(p.name, robots[a])]})
                        if not value.is_Rational:
                            return None
                    key = (int(index[a, r]), int(index[a, c]))
                    total[key] = total.get(key, 0) + sympy.Rational(term.weight.numerator, term.weight.denominator) * value
        from fractions import Fraction

        return {key: Fraction(int(v.p), int(v.q)) for key, v in ((k, sympy.Rational(v)) for k, v in total.items())
                if v != 0}

    # -- the simulation kernel's cost ----------------------------------------------------
    @cached_property
    def numba_source(self) -> str:
        """The module source of the kernel's cost (:func:`bcast.theory.codegen.structured_cost_source`)."""
        from bcast.theory.codegen import structured_cost_source

        return structured_cost_source(self.kernel_terms(), self.n)

    def numba_cost(self):
        """The njit ``cost(x, targets, params) -> J`` of the simulation kernel (a fused loop over each
        term's index set, summing in :meth:`cost`'s order), loaded from numba's cache when it is there."""
        from bcast.theory.codegen import load_generated

        return load_generated(self.numba_source).cost

    def has_numba_cost(self) -> bool:
        """Whether this process has loaded the kernel's cost already."""
        from bcast.theory.codegen import generated_loaded

        return generated_loaded(self.numba_source)

    def kernel_terms(self) -> list:
        """The terms as :class:`bcast.theory.codegen.StructuredCostTerm` (for the numba cost)."""
        from bcast.theory.codegen import StructuredCostTerm

        return [StructuredCostTerm(term.factor, None if term.index_set is None else term.index_set.kind,
                                   len(term.bound), term.slots, tuple(r - 1 for r in term.literal), term.variables,
                                   term.parameters, code.lines)
                for term, code in zip(self.terms, self.codes)]


class TemplateIntervals:
    """Enclosures of J (or grad J) of a :class:`Structure` at a point given as intervals (mpmath.iv,
    robot-major, the caller's precision): each term's :class:`bcast.theory.intervals.IntervalProgram`
    at each assignment (its slots' coordinates, the exact targets), summed.  ``evaluate(intervals)``
    returns ``[J]`` or the N n gradient entries; raises ``Unresolved`` as an IntervalProgram does."""

    def __init__(self, structure: Structure, gradient: bool):
        import sympy

        from bcast.theory.intervals import IntervalProgram

        self.structure, self.gradient = structure, gradient
        self.programs = []
        for expression, (variables, parameters) in zip(structure.expressions, structure.symbols):
            outputs = [sympy.diff(expression, v) for v in variables] if gradient else [expression]
            self.programs.append(IntervalProgram(outputs, variables + parameters))
        self.targets = structure.exact_targets()

    def evaluate(self, intervals) -> list:
        from mpmath import iv

        s, n = self.structure, self.structure.n
        intervals = list(intervals)
        if len(intervals) != s.N * n:
            raise ValueError(f"expected {s.N * n} intervals, got {len(intervals)}")
        out = [iv.mpf(0)] * (s.N * n if self.gradient else 1)
        targets = {}
        for term, program in zip(s.terms, self.programs):
            weight = iv.mpf(term.weight.numerator) / iv.mpf(term.weight.denominator)
            robots = term.robots(s.N)
            for a in range(robots.shape[0]):
                args = [intervals[int(robots[a, k]) * n + d] for k in range(len(term.slots)) for d in range(n)]
                for p in term.parameters:
                    key = term.target_of(p, robots[a])
                    if key not in targets:
                        q = self.targets[key[0]][key[1]]
                        targets[key] = iv.mpf(q.numerator) / iv.mpf(q.denominator)
                    args.append(targets[key])
                values = [weight * v for v in program.evaluate(args)]
                if not self.gradient:
                    out[0] = out[0] + values[0]
                    continue
                for k, value in enumerate(values):
                    slot, d = divmod(k, n)
                    where = int(robots[a, slot]) * n + d
                    out[where] = out[where] + value
        return out
