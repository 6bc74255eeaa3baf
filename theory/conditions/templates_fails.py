"""Failures of a structured task located in one robot's templates: proposals for the kernel's rules.

A searcher (nothing here decides), for :mod:`bcast.kernel.rules_templates_fails`:

- C1, a kink: a point q where one robot sits on the kink of a template (an argument of abs, min/max,
  floor, a root or a non-integer power that vanishes there: the base point itself -- every robot at
  its target, or at 0 -- or the robot's coordinate solved from an argument affine in it, exactly),
  moved along its coordinate axes (``c1.template-kink``);
- C1, growth: a J whose terms are all polynomials with one of degree > 2: a diagonal Hessian entry of
  robot 1 along its axes (``c1.template-growth``);
- C3, a rotation: robot 1 turned about its target (or 0) in each plane of two coordinates, with the
  search's least-J point as z (``c3.template-rotation``).

Work: a few kernel calls, each visiting the instances that touch one robot.
"""
from __future__ import annotations

from fractions import Fraction

from flint import fmpq

from bcast.kernel import Rejected, algebra
from bcast.kernel.evaluate import exact_exponent
from bcast.kernel.reals import precision

__all__ = ["propose_template_kink", "propose_template_growth", "propose_template_rotation"]

#: Kernel attempts per proposer.
MAX_ATTEMPTS = 12


def _text(q) -> str:
    q = Fraction(int(q.p), int(q.q)) if hasattr(q, "p") else Fraction(q)
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


def _base(w) -> list:
    """Every robot at its target (or at 0): exact rationals, robot-major."""
    if w.targets is None:
        return [fmpq(0)] * len(w.names)
    return [fmpq(v.numerator, v.denominator) for row in w.targets for v in row]


def _kink_arguments(node) -> list:
    """The subtrees whose zeros are kinks or branch points of the tree (as :func:`.certify_c1.written_singular_parts`)."""
    out = []
    for child in node.walk():
        if child.op == "call" and child.value in ("abs", "floor", "sqrt", "log", "log1p"):
            out.append(child.args[0])
        elif child.op == "call" and child.value in ("min", "max"):
            out.append((child.args[0], child.args[1]))
        elif child.op == "pow":
            e = exact_exponent(child.args[1])
            if e is None or e.q != 1:
                out.append(child.args[0])
    return out


def _first(w, term):
    return next(iter(w.instances(term)), None)


def _solved(w, instance, argument, base) -> list:
    """Points q (copies of ``base``) where the argument vanishes, one coordinate of the instance's first robot solved."""
    names = list(instance.local)
    ring = algebra.context(names)
    try:
        if isinstance(argument, tuple):
            u = algebra.polynomial(argument[0], ring) - algebra.polynomial(argument[1], ring)
        else:
            u = algebra.polynomial(argument, ring)
    except algebra.NotPolynomial:
        return []
    y = w.local_point(instance, base)
    out = []
    first = instance.coordinates[0] // w.n
    for k, c in enumerate(instance.coordinates):
        if c // w.n != first:
            continue
        values = [ring.gens()[j] if j == k else ring.constant(y[name]) for j, name in enumerate(names)]
        line = u.compose(*values)
        if line.total_degree() != 1:
            continue
        slope = line.derivative(k)(*[fmpq(0)] * len(names))
        offset = line(*[fmpq(0)] * len(names))
        q = list(base)
        q[c] = -offset / slope + instance.shift[k]
        out.append(q)
    return out


def propose_template_kink(s, w) -> bool:
    """``c1.template-kink`` at a kink of some template (see the module docstring); True once one is proven."""
    base = _base(w)
    attempts = 0
    for term in w.terms:
        instance = _first(w, term)
        if instance is None or not instance.node.variables():
            continue
        arguments = _kink_arguments(instance.node)
        if not arguments:
            continue
        points = [base] + [q for argument in arguments for q in _solved(w, instance, argument, base)]
        robot = instance.coordinates[0] // w.n + 1
        for q in points:
            for d in range(w.n):
                if attempts >= MAX_ATTEMPTS:
                    return False
                attempts += 1
                data = {"robot": robot, "point": [_text(v) for v in q],
                        "direction": ["1" if e == d else "0" for e in range(w.n)]}
                with precision():
                    if s.prove("c1.template-kink", data, aim=("twice_differentiable",)):
                        return True
    return False


def propose_template_growth(s, w) -> bool:
    """``c1.template-growth`` for a polynomial J with a term of degree > 2; True once proven."""
    high = False
    for term in w.terms:
        instance = _first(w, term)
        if instance is None:
            continue
        try:
            p = algebra.polynomial(instance.node, algebra.context(list(instance.local) or ["z"]))
        except algebra.NotPolynomial:
            return False
        high = high or p.total_degree() > 2
    if not high:
        return False
    point = [_text(v) for v in _base(w)]
    for d in range(w.n):
        direction = ["1" if e == d else "0" for e in range(w.n)]
        data = {"robot": 1, "point": point, "direction": direction, "entry": [d + 1, d + 1]}
        if s.prove("c1.template-growth", data, aim=("hessian_bounded",)):
            return True
    return False


def propose_template_rotation(s, w, z) -> bool:
    """``c3.template-rotation`` of robot 1 about its target (or 0), z the search's point (floats); True once proven."""
    if z is None or w.n < 2:
        return False
    base = _base(w)
    centre_of = base[:w.n]
    zs = [repr(float(v)) for v in z]
    for d in range(w.n):
        for e in range(d + 1, w.n):
            data = {"robot": 1, "plane": [d + 1, e + 1], "centre": [_text(centre_of[d]), _text(centre_of[e])],
                    "z": zs}
            try:
                with precision():
                    if s.prove("c3.template-rotation", data, aim=("asymptotically_stable", "rotation")):
                        return True
            except Rejected:  # pragma: no cover - prove keeps rejections
                return False
    return False
