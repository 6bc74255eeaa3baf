"""J, its gradient and Hessian at a float point, by forward-mode differentiation of the written tree.

A searcher (floats decide nothing): the proposers' Newton steps need derivatives at many points,
and the kernel's interval jets (:func:`bcast.kernel.evaluate.jets`) are rigorous but slow for that,
while sympy's Hessian of a large sum is slow to build.  This walks the same written tree
(:mod:`bcast.kernel.syntax`) with Python floats: each node's jet is (value, {variable: d/dv},
{(v, w): d2/dvdw}) over the variables it depends on, so a pairwise sum costs a few entries per
term.  Any float error or a point outside the domain gives None.
"""
from __future__ import annotations

import math

import numpy as np

__all__ = ["point_jets", "derivatives"]


def _sigmoid(u):
    return 1.0 / (1.0 + math.exp(-u)) if u >= 0 else math.exp(u) / (1.0 + math.exp(u))


def _softplus(u):
    return u + math.log1p(math.exp(-u)) if u > 0 else math.log1p(math.exp(u))


def _derivatives(name, u):
    """(f, f', f'') of the elementary function ``name`` at u."""
    if name == "exp":
        e = math.exp(u)
        return e, e, e
    if name == "log":
        return math.log(u), 1 / u, -1 / (u * u)
    if name == "log1p":
        return math.log1p(u), 1 / (1 + u), -1 / ((1 + u) ** 2)
    if name == "sqrt":
        s = math.sqrt(u)
        return s, 0.5 / s, -0.25 / (s * u)
    if name == "sin":
        return math.sin(u), math.cos(u), -math.sin(u)
    if name == "cos":
        return math.cos(u), -math.sin(u), -math.cos(u)
    if name == "tan":
        t = math.tan(u)
        return t, 1 + t * t, 2 * t * (1 + t * t)
    if name == "atan":
        w = 1 + u * u
        return math.atan(u), 1 / w, -2 * u / (w * w)
    if name == "tanh":
        t = math.tanh(u)
        return t, 1 - t * t, -2 * t * (1 - t * t)
    if name == "sinh":
        return math.sinh(u), math.cosh(u), math.sinh(u)
    if name == "cosh":
        return math.cosh(u), math.sinh(u), math.cosh(u)
    if name == "softplus":
        s = _sigmoid(u)
        return _softplus(u), s, s * (1 - s)
    if name == "abs":
        return abs(u), math.copysign(1.0, u), 0.0
    if name == "floor":
        return float(math.floor(u)), 0.0, 0.0
    raise ValueError(name)


def _constant(node):
    from bcast.kernel.evaluate import constant

    value = constant(node)
    return float(value.p) / float(value.q) if hasattr(value, "p") else float(value.mid())


def _chain(u, f0, f1, f2):
    value, grad, hess = u
    out_g = {k: f1 * v for k, v in grad.items()}
    out_h = {k: f1 * v for k, v in hess.items()}
    items = list(grad.items())
    for i, (a, ga) in enumerate(items):
        for b, gb in items[i:]:
            key = (a, b) if a <= b else (b, a)
            out_h[key] = out_h.get(key, 0.0) + f2 * ga * gb
    return f0, out_g, out_h


def _mul(x, y):
    (u, gu, hu), (v, gv, hv) = x, y
    grad = {k: g * v for k, g in gu.items()}
    for k, g in gv.items():
        grad[k] = grad.get(k, 0.0) + u * g
    hess = {k: h * v for k, h in hu.items()}
    for k, h in hv.items():
        hess[k] = hess.get(k, 0.0) + u * h
    for a, ga in gu.items():
        for b, gb in gv.items():
            key = (a, b) if a <= b else (b, a)
            hess[key] = hess.get(key, 0.0) + (2 if a == b else 1) * ga * gb
    return u * v, grad, hess


def _add(x, y, sign=1.0):
    (u, gu, hu), (v, gv, hv) = x, y
    grad, hess = dict(gu), dict(hu)
    for k, g in gv.items():
        grad[k] = grad.get(k, 0.0) + sign * g
    for k, h in hv.items():
        hess[k] = hess.get(k, 0.0) + sign * h
    return u + sign * v, grad, hess


def _power(x, c):
    u = x[0]
    if c == int(c) and c >= 0:
        k = int(c)
        if k == 0:
            return 1.0, {}, {}
        return _chain(x, u ** k, k * u ** (k - 1), k * (k - 1) * u ** (k - 2) if k >= 2 else 0.0)
    if u <= 0 and c != int(c):
        raise ValueError("a non-integer power of a base <= 0")
    return _chain(x, u ** c, c * u ** (c - 1), c * (c - 1) * u ** (c - 2))


def point_jets(root, point: dict):
    """``(J, {name: dJ}, {(a, b): d2J})`` at ``point`` (name -> float), or None where it fails."""
    from bcast.kernel.evaluate import exact_exponent

    done: dict = {}
    try:
        with np.errstate(all="raise"):
            for node in root.walk():
                op = node.op
                if op in ("num", "const"):
                    jet = (_constant(node), {}, {})
                elif op == "var":
                    jet = (float(point[node.value]), {node.value: 1.0}, {})
                else:
                    args = [done[id(child)] for child in node.args]
                    if op == "add":
                        jet = args[0]
                        for a in args[1:]:
                            jet = _add(jet, a)
                    elif op == "neg":
                        jet = (-args[0][0], {k: -v for k, v in args[0][1].items()},
                               {k: -v for k, v in args[0][2].items()})
                    elif op == "mul":
                        jet = args[0]
                        for a in args[1:]:
                            jet = _mul(jet, a)
                    elif op in ("div", "floordiv"):
                        jet = _mul(args[0], _power(args[1], -1.0))
                        if op == "floordiv":
                            jet = _chain(jet, *_derivatives("floor", jet[0]))
                    elif op == "pow":
                        c = exact_exponent(node.args[1])
                        if c is not None:
                            jet = _power(args[0], float(c.p) / float(c.q))
                        else:
                            logged = _chain(args[0], *_derivatives("log", args[0][0]))
                            product = _mul(args[1], logged)
                            jet = _chain(product, *_derivatives("exp", product[0]))
                    elif node.value in ("min", "max"):
                        pick = min if node.value == "min" else max
                        jet = pick(args, key=lambda j: j[0])
                    else:
                        jet = _chain(args[0], *_derivatives(node.value, args[0][0]))
                if not math.isfinite(jet[0]):
                    return None
                done[id(node)] = jet
    except (ValueError, ZeroDivisionError, OverflowError, FloatingPointError, KeyError):
        return None
    return done[id(root)]


def derivatives(tree, names, x):
    """(J, gradient, Hessian) at the float point ``x`` (robot-major ``names``) as numpy arrays, or None."""
    jet = point_jets(tree.root, dict(zip(names, (float(v) for v in x))))
    if jet is None:
        return None
    J, grad, hess = jet
    index = {n: k for k, n in enumerate(names)}
    m = len(names)
    g, H = np.zeros(m), np.zeros((m, m))
    for n, v in grad.items():
        g[index[n]] = v
    for (a, b), v in hess.items():
        H[index[a], index[b]] = H[index[b], index[a]] = v
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(H))):
        return None
    return J, g, H
