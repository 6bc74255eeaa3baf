"""J read per template: its written top-level sum as templates over index sets, and their instances.

Part of the trusted kernel, for the rules that work per template (:mod:`.rules_templates_c1`,
:mod:`.rules_templates_c3`); it reads the parser's ``Tree.template`` (:mod:`.syntax`), never its
expansion.

**The written sum.**  J = sum_t w_t T_t: nested ``+``, ``-`` and, around a ``sum``, a constant
rational factor (``2*sum(...)``, ``sum(...)/4``) are read off the written tree, and a sum's body
is split the same way (sum_i (A_i + B_i) = sum_i A_i + sum_i B_i: finite sums, defined exactly
where every term is).  Each T_t is

- a **template**: ``sum(i, BODY)`` (BODY summed over the robots i = 1..N) or ``sum(i<j, BODY)``
  (over the pairs i < j), whose BODY names its robots only through the bound indices (no literal
  ``x_1_2`` and no nested ``sum``/``prod``: those are refused, and the expansion's rules apply);
- a **plain** term: a subtree without a binder (its variables are named coordinates).

**Instances.**  A template's instance at an assignment a = (i,) or (i, j) is its BODY with robot
i's coordinates x_i_d (and robot j's) and targets p_i_d filled in.  The *representative* is BODY
written in **local variables**: x_1_d for the robot bound by the first index, x_2_d for the second.

**Translation by the targets.**  A BODY that names no target is, at every assignment, its
representative renamed (y = x).  When every maximal polynomial subtree P of BODY, read with its
targets p_k_d as variables, satisfies P(x, p) = P(x - p, 0) identically (exact, in Q[x, p]), the
template is *translation-invariant*: the instance at a equals h(y), h the representative with every
target 0 and y_{k,d} = x_{a_k,d} - p_{a_k,d}, since both trees apply the same non-polynomial nodes
to equal polynomials (so they are also defined at the same points).  The map x -> y picks the
instance's coordinates (distinct ones: i < j) and translates them, an affine map of R^{nN} onto
R^{local}: every property of h on all of R^{local} (a Hessian bound, a lower bound, being defined and
C^2) holds for every instance on R^{nN}, and its derivatives at x are h's at y, placed at the
instance's coordinates.  Without that identity each instance is its own tree, with the
targets as numbers (:meth:`Written.instances`).
"""
from __future__ import annotations

from fractions import Fraction
from typing import NamedTuple

from flint import fmpq

from bcast.kernel import syntax
from bcast.kernel.algebra import NotPolynomial, context, polynomial
from bcast.kernel.core import Rejected
from bcast.kernel.evaluate import at_point, constant, jets
from bcast.kernel.reals import Iv, NotCertain

__all__ = ["Term", "Instance", "Summand", "Written", "written", "written_sum", "local_name", "local_tree", "substitute", "translation_invariant",
           "MAX_INSTANCES"]

#: Instances of one template a rule may visit (pairs of 4,000 robots: about 8 million); rules that work once
#: per template never visit them.
MAX_INSTANCES = 10_000_000
_BINDERS = ("sum", "prod")


def local_name(slot: int, d: int) -> str:
    """The local variable of coordinate d of the robot bound by index number ``slot`` (1 or 2)."""
    return f"x_{slot}_{d}"


class Term(NamedTuple):
    """One written term w * T: ``index`` the IndexSet of a template (None: a plain term).

    ``node`` is the representative (local variables) for a template, the written subtree itself
    for a plain term; ``body`` the written body (``xref``/``pref`` leaves).  ``invariant``: every
    instance is ``node`` renamed, at y = x - p when ``shifted`` (its targets read as 0), at y = x
    when the body names no target; otherwise ``node`` is None and each instance is its own tree.
    """

    weight: fmpq
    index: object
    body: object
    node: object
    invariant: bool
    shifted: bool = False

    @property
    def slots(self) -> int:
        return 0 if self.index is None else len(self.index.indices)


class Instance(NamedTuple):
    """One instance of a term: its robots, its tree over ``local`` names, and where they sit in J.

    ``coordinates[k]`` is the position (robot-major) of ``local[k]`` in x; ``shift[k]`` the target
    subtracted from it (y = x - shift, nonzero only for a translation-invariant template).
    """

    robots: tuple
    node: object
    local: tuple
    coordinates: tuple
    shift: tuple


def _constant_factor(node):
    """An exact nonzero rational value of a subtree without variables or binders, else None."""
    if node.variables() or any(child.op in _BINDERS + ("xref", "pref") for child in node.walk()):
        return None
    try:
        value = constant(node)
    except (ArithmeticError, ValueError):
        return None
    return value if isinstance(value, fmpq) and value != 0 else None


def _has_binder(node) -> bool:
    return any(child.op in _BINDERS for child in node.walk())


def _split(node, weight: fmpq, out: list) -> None:
    """``(weight, subtree)`` for the written sum under ``node`` (see the module docstring)."""
    stack = [(weight, node)]
    while stack:
        w, current = stack.pop()
        op = current.op
        if op == "add":
            stack.extend((w, child) for child in reversed(current.args))
        elif op == "neg":
            stack.append((-w, current.args[0]))
        elif op in ("mul", "div") and _has_binder(current):
            factors = current.args if op == "mul" else current.args[:1]
            variable = [f for f in factors if _constant_factor(f) is None]
            if len(variable) != 1:
                out.append((w, current))
                continue
            scale = fmpq(1)
            for f in factors:
                if f is not variable[0]:
                    scale *= _constant_factor(f)
            if op == "div":
                divisor = _constant_factor(current.args[1])
                if divisor is None:
                    out.append((w, current))
                    continue
                scale /= divisor
            stack.append((w * scale, variable[0]))
        else:
            out.append((w, current))


def substitute(body, leaf):
    """BODY with each ``xref``/``pref`` leaf replaced by ``leaf(node)`` (a new tree; other nodes kept)."""
    memo: dict = {}
    for node in body.walk():
        if node.op in ("xref", "pref"):
            memo[id(node)] = leaf(node)
        elif not node.args:
            memo[id(node)] = node
        else:
            args = tuple(memo[id(a)] for a in node.args)
            same = all(a is b for a, b in zip(args, node.args))
            memo[id(node)] = node if same else syntax.Node(node.op, args, node.value, node.pos)
    return memo[id(body)]


def _num(value) -> syntax.Node:
    return syntax.Node("num", (), Fraction(value), 0)


def local_tree(body, slots: dict, targets=None):
    """BODY over local variables: x_<slot>_d; a target p_<slot>_d as ``targets(slot, d)`` (a node)."""
    def leaf(node):
        index, d = node.value
        if node.op == "xref":
            return syntax.Node("var", (), local_name(slots[index], d), node.pos)
        return targets(slots[index], d)
    return substitute(body, leaf)


def translation_invariant(body, slots: dict, n: int) -> bool:
    """Whether P(x, p) = P(x - p, 0) for every maximal polynomial subtree P of BODY (exact, in Q[x, p])."""
    from bcast.kernel.rules_c3 import maximal_polynomials

    tree = local_tree(body, slots, lambda k, d: syntax.Node("var", (), f"p_{k}_{d}", 0))
    count = len(set(slots.values()))
    xs = [local_name(k, d) for k in range(1, count + 1) for d in range(1, n + 1)]
    ps = [f"p_{k}_{d}" for k in range(1, count + 1) for d in range(1, n + 1)]
    ring = context(xs + ps)
    gens = ring.gens()
    shifted = [gens[k] - gens[len(xs) + k] for k in range(len(xs))] + [ring.constant(fmpq(0))] * len(ps)
    for P in maximal_polynomials(tree):
        try:
            poly = polynomial(P, ring)
        except NotPolynomial:
            return False
        if poly.compose(*shifted) != poly:
            return False
    return True


class Summand(NamedTuple):
    """One summand of the written sum (:func:`written_sum`): ``weight`` * (``sum(index, body)``, or ``body``
    itself when ``index`` is None)."""

    weight: fmpq
    index: object
    body: object


def written_sum(root) -> list:
    """J's written top-level sum as :class:`Summand` s, in the written order (the module docstring: nested
    ``+``, ``-`` and constant rational factors around a ``sum`` read off; a template's body is not split here).

    The one definition of "J as a sum of templates over index sets and plain terms", which the theory side's
    numerics read too (:mod:`bcast.theory.tasks.structure`).  Raises Rejected, saying why, where J is not
    one: a product over robots, a sum under a function or another non-constant factor, a nested sum.
    """
    pieces: list = []
    _split(root, fmpq(1), pieces)
    out = []
    for w, node in pieces:
        if node.op == "prod":
            raise Rejected("a product over robots is not read per template")
        if node.op == "sum":
            if _has_binder(node.args[0]):
                raise Rejected("a sum nested inside a sum is not read per template")
            out.append(Summand(w, node.value, node.args[0]))
        elif _has_binder(node):
            raise Rejected("a sum inside a term (not at the top level of J) is not read per template")
        else:
            out.append(Summand(w, None, node))
    return out


def _template(weight, index, body, n: int) -> list:
    """The terms of one template ``weight * sum(index, body)``, its body split at + and -."""
    pieces: list = []
    _split(body, weight, pieces)
    slots = {name: k + 1 for k, name in enumerate(index.indices)}
    out = []
    for w, body in pieces:
        for child in body.walk():
            if child.op == "var":
                raise Rejected(f"the body of a sum names the coordinate {child.value} of a fixed robot; it is not "
                               "read per template")
        shifted = any(child.op == "pref" for child in body.walk())
        invariant = not shifted or translation_invariant(body, slots, n)
        rep = local_tree(body, slots, lambda k, d: _num(0)) if invariant else None
        out.append(Term(w, index, body, rep, invariant, shifted and invariant))
    return out


class Written:
    """The written sum of one bundle's task, per template (see the module docstring)."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.N, self.n = ctx.size
        self.names = list(ctx.names)
        self.targets = ctx.tree.targets
        self.terms = []
        for w, index, body in written_sum(ctx.tree.template):
            if index is None:
                self.terms.append(Term(w, None, body, body, True))
            else:
                self.terms += _template(w, index, body, self.n)

    # -- counting
    def count(self, term) -> int:
        """How many instances the term has."""
        return 1 if term.index is None else term.index.size(self.N)

    def appearances(self, term, robot: int, slot: int) -> int:
        """In how many instances of ``term`` robot ``robot`` (1..N) is bound by index number ``slot``."""
        if term.index is None:
            return 0
        if term.index.kind == "robots":
            return 1
        return self.N - robot if slot == 1 else robot - 1

    def local(self, term) -> tuple:
        """The local variables of a template (all of them, slot-major), or a plain term's variables in order."""
        if term.index is None:
            order = self.ctx.order
            return tuple(sorted(term.node.variables(), key=order.__getitem__))
        return tuple(local_name(k, d) for k in range(1, term.slots + 1) for d in range(1, self.n + 1))

    # -- instances
    def instances(self, term):
        """Every instance of ``term``, in the written order (ticking the bundle's clock)."""
        local = self.local(term)
        if self.count(term) > MAX_INSTANCES:
            raise Rejected(f"a template has {self.count(term)} instances, more than the {MAX_INSTANCES} a rule visits")
        if term.index is None:
            order = self.ctx.order
            robots = tuple(sorted({order[v] // self.n + 1 for v in local}))
            yield Instance(robots, term.node, local, tuple(order[v] for v in local), (fmpq(0),) * len(local))
            return
        n, zero = self.n, fmpq(0)
        slots = {name: k + 1 for k, name in enumerate(term.index.indices)}
        for count, robots in enumerate(term.index.assignments(self.N)):
            if count % 256 == 0:
                self.ctx.tick()
            coordinates = tuple((robots[k] - 1) * n + d for k in range(term.slots) for d in range(n))
            if term.invariant:
                shift = tuple(self._target(robots[k], d) for k in range(term.slots) for d in range(1, n + 1)) \
                    if term.shifted else (zero,) * len(local)
                yield Instance(robots, term.node, local, coordinates, shift)
            else:
                node = local_tree(term.body, slots, lambda k, d, r=robots: _num(self.targets[r[k - 1] - 1][d - 1]))
                yield Instance(robots, node, local, coordinates, (zero,) * len(local))

    def _target(self, robot: int, d: int) -> fmpq:
        value = self.targets[robot - 1][d - 1]
        return fmpq(value.numerator, value.denominator)

    # -- evaluation
    def local_box(self, instance, box: list) -> dict:
        """The instance's local variables over the box (``box``: an Iv per coordinate, robot-major)."""
        return {name: box[k] - Iv.point(s) if s != 0 else box[k]
                for name, k, s in zip(instance.local, instance.coordinates, instance.shift)}

    def local_point(self, instance, point: list) -> dict:
        """The instance's local variables at a point (``point``: an fmpq per coordinate)."""
        return {name: point[k] - s for name, k, s in zip(instance.local, instance.coordinates, instance.shift)}

    def value(self, point: list):
        """J at the point: an exact fmpq where every instance is exact, else an arb ball (Undefined, NotCertain)."""
        from flint import arb

        total, exact = fmpq(0), True
        ball = arb(0)
        for term in self.terms:
            for instance in self.instances(term):
                v = at_point(instance.node, self.local_point(instance, point))
                if isinstance(v, fmpq) and exact:
                    total += term.weight * v
                else:
                    if exact:
                        ball, exact = arb(total), False
                    ball += arb(term.weight) * (arb(v) if isinstance(v, fmpq) else v)
        return total if exact else ball

    def jets(self, instance, box: list, order: int):
        """The instance's jet over the box (its local variables); NotCertain becomes Rejected."""
        try:
            return jets(instance.node, self.local_box(instance, box), order)
        except NotCertain as doubt:
            raise Rejected(f"a template's instance at robots {instance.robots} is not enclosed: {doubt}") from None


def written(ctx) -> Written:
    """The per-template reading of the bundle's task (computed once per bundle)."""
    cache = ctx.__dict__
    if "_written" not in cache:
        cache["_written"] = Written(ctx)
    return cache["_written"]
