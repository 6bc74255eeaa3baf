"""The cells of a sweep: axes from ``--grid`` text or a gain-set file, and their stable numbering.

Grid text (``bcast sweep --grid``), axes separated by commas::

    ap=0.6:1.0:9,cp=0.05:0.4:8,e=0.5|1|2,controller=modified|standard

- ``KEY=START:STOP:COUNT``: COUNT evenly spaced values from START to STOP, both
  included (COUNT = 1 needs START = STOP; START > STOP is an empty range);
  numeric keys only.  Values are computed exactly (fractions) and kept as
  decimals of at most :data:`SIGNIFICANT_DIGITS` significant digits, so the
  number shown is the number simulated and the one C4 is decided on.
- ``KEY=V1|V2|...``: the listed values, in the order given (no repeats).

Keys: the gain keys ``a0, av, ap, c0, cp`` of Table 1's form
(a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp; a0, c0 > 0 and av, ap,
cp >= 0, the rules of :func:`bcast.theory.gains.parse_gains`), ``controller``
(registered names), ``perturbation`` (registered names), and the controllers'
own keywords (``e``, ``limit``, ``c_bar``; validated by their specs).  A
keyword that a controller of the sweep does not take is refused.

Gain-set file (``--gain-sets FILE``): one axis ``gains`` whose values are
whole or partial gain sets, in file order.

- JSON: a list of objects, or ``{"gain_sets": [...]}``; keys among
  ``a0, av, ap, c0, cp`` and an optional ``name``; values numbers or decimal
  strings (strings are read exactly as typed).
- CSV: a header row naming the columns (the same keys and ``name``), one gain
  set per row; every value a decimal number.

A gain key missing from a cell comes from ``--fixed`` and then from the task's
own gains (the paper's); one key may come from one place only (grid, file
columns or ``--fixed``).

Cell numbering (stable: it does not depend on the order the axes are written
in): row-major over the axes present, taken in the canonical order
:func:`axis_order` -- ``controller, perturbation``, the controller keywords in
registry order, ``gains`` (file), ``a0, av, ap, c0, cp`` -- with the last axis
varying fastest and each axis's values in the order given.  Cell c's run r draws
from ``SeedSequence(seed, spawn_key=(c, r))``.
"""
from __future__ import annotations

import csv
import io
import json
import math
import os
from decimal import Context, Decimal
from fractions import Fraction
from itertools import product
from typing import NamedTuple

from bcast.errors import InputError
from bcast.theory.gains import decimal_text  # noqa: F401 (re-exported: the sweep's cell text)

#: Gain keys of Table 1's form, in their canonical order.
GAIN_KEYS = ("a0", "av", "ap", "c0", "cp")
#: Significant digits kept of a computed range value.
SIGNIFICANT_DIGITS = 12
#: Most values one axis may hold.
MAX_AXIS_VALUES = 10_000
#: Most cells a sweep may have.
MAX_CELLS = 100_000
#: Largest gain-set file read, in bytes.
MAX_FILE_BYTES = 16 * 2**20


def _controller_keywords() -> dict:
    """``{name: Keyword}`` of every registered controller's keywords, in registry order."""
    from bcast.sim.controllers import CONTROLLERS

    out = {}
    for spec in CONTROLLERS.values():
        for kw in spec.keywords:
            out.setdefault(kw.name, kw)
    return out


def axis_order() -> tuple:
    """The canonical axis order (cell numbering): controller, perturbation, controller keywords, gains, gain keys."""
    return ("controller", "perturbation", *_controller_keywords(), "gains", *GAIN_KEYS)


class Axis(NamedTuple):
    """One axis of the sweep: ``name``, its ``values`` (Fractions for gain keys, dicts for
    ``gains``, parsed values otherwise) and ``labels`` (their text, for tables and plots)."""

    name: str
    values: tuple
    labels: tuple

    @property
    def numeric(self) -> bool:
        return self.name in GAIN_KEYS or all(isinstance(v, (int, float, Fraction)) and not isinstance(v, bool)
                                             for v in self.values)


class Cell(NamedTuple):
    """One cell: its ``index`` (see the module docstring), ``coords`` ((axis, label) pairs of
    the swept axes), the five ``gains`` as exact Fractions (GAIN_KEYS order), the
    ``controller`` and the controller keywords it was given (``options``: sorted
    (name, value) pairs), and the ``perturbation`` name."""

    index: int
    coords: tuple
    gains: tuple
    controller: str
    options: tuple
    perturbation: str

    def gain_dict(self) -> dict:
        return dict(zip(GAIN_KEYS, self.gains))


# ---------------------------------------------------------------- numbers


def exact_decimal(option: str, text: str) -> Fraction:
    """A typed decimal as an exact Fraction; InputError naming ``option`` otherwise."""
    from bcast.theory.gains import exact_number

    try:
        return exact_number(option, text)
    except InputError:
        raise InputError(f"{option}: expected a decimal number, got {text!r}") from None


def round_significant(value: Fraction) -> Fraction:
    """``value`` itself when it is a decimal of at most SIGNIFICANT_DIGITS digits, else rounded to one."""
    if value == 0:
        return value
    context = Context(prec=SIGNIFICANT_DIGITS)
    rounded = context.divide(Decimal(value.numerator), Decimal(value.denominator))
    return Fraction(rounded)


# ---------------------------------------------------------------- value checks


def _gain_value(key: str, value: Fraction, where: str) -> Fraction:
    """The rules of parse_gains: a0, c0 > 0; av, ap, cp >= 0."""
    if key in ("a0", "c0") and value <= 0:
        raise InputError(f"{where}: {key} must be > 0, got {decimal_text(value)}")
    if value < 0:
        raise InputError(f"{where}: {key} must be >= 0, got {decimal_text(value)}")
    return value


def _keyword_value(kw, raw, where: str):
    """A controller keyword's value: CLI-typed, then validated by its spec (one-line InputError)."""
    try:
        value = kw.cli_type(raw) if isinstance(raw, str) else raw
    except (TypeError, ValueError):
        raise InputError(f"{where}: {kw.name} must be a {kw.cli_type.__name__}, got {raw!r}") from None
    if isinstance(value, float) and not math.isfinite(value):
        raise InputError(f"{where}: {kw.name} must be finite, got {raw!r}")
    if kw.choices is not None and value not in kw.choices:
        raise InputError(f"{where}: {kw.name} must be one of {', '.join(kw.choices)}, got {raw!r}")
    try:
        return kw.parse(value)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


# ---------------------------------------------------------------- grid text


def _range_values(key: str, spec: str, where: str) -> list[Fraction]:
    parts = spec.split(":")
    if len(parts) != 3:
        raise InputError(f"{where}: {key}={spec!r}: a range is START:STOP:COUNT, e.g. {key}=0.6:1.0:9")
    start = exact_decimal(f"{where}: {key} start", parts[0].strip())
    stop = exact_decimal(f"{where}: {key} stop", parts[1].strip())
    try:
        count = int(parts[2].strip())
    except ValueError:
        raise InputError(f"{where}: {key} count must be a whole number, got {parts[2].strip()!r}") from None
    if count < 1:
        raise InputError(f"{where}: {key}={spec}: empty range (count {count} < 1)")
    if count > MAX_AXIS_VALUES:
        raise InputError(f"{where}: {key} has {count} values (limit {MAX_AXIS_VALUES} per axis)")
    if start > stop:
        raise InputError(f"{where}: {key}={spec}: empty range (start {parts[0].strip()} > stop {parts[1].strip()})")
    if count == 1:
        if start != stop:
            raise InputError(f"{where}: {key}={spec}: a range of 1 value needs START = STOP")
        return [start]
    if start == stop:
        raise InputError(f"{where}: {key}={spec}: START = STOP gives {count} equal values; use {key}={parts[0].strip()}")
    step = (stop - start) / (count - 1)
    return [round_significant(start + i * step) for i in range(count)]


def _numeric_key(key: str) -> bool:
    if key in GAIN_KEYS:
        return True
    kw = _controller_keywords().get(key)
    return kw is not None and kw.cli_type in (float, int)


def _axis_from_text(key: str, spec: str, where: str) -> Axis:
    from bcast.sim.controllers import CONTROLLERS
    from bcast.theory.perturbations import PERTURBATION_NAMES

    keywords = _controller_keywords()
    if key not in axis_order() or key == "gains":
        raise InputError(f"{where}: unknown key {key!r}; use {', '.join(k for k in axis_order() if k != 'gains')}")
    if not spec.strip():
        raise InputError(f"{where}: {key}= has no values")
    if ":" in spec:
        if not _numeric_key(key):
            raise InputError(f"{where}: {key} takes a list V1|V2|..., not a range")
        raw = _range_values(key, spec, where)
    else:
        raw = [part.strip() for part in spec.split("|")]
        if any(not part for part in raw):
            raise InputError(f"{where}: {key}={spec!r} has an empty value")
        if len(raw) > MAX_AXIS_VALUES:
            raise InputError(f"{where}: {key} has {len(raw)} values (limit {MAX_AXIS_VALUES} per axis)")
        if _numeric_key(key):
            raw = [exact_decimal(f"{where}: {key}", part) for part in raw]
    if key in GAIN_KEYS:
        values = [_gain_value(key, v, where) for v in raw]
        labels = [decimal_text(v) for v in values]
    elif key == "controller":
        for name in raw:
            if name not in CONTROLLERS:
                raise InputError(f"{where}: unknown controller {name!r}; choose one of {', '.join(CONTROLLERS.names)}")
        values, labels = raw, raw
    elif key == "perturbation":
        for name in raw:
            if name not in PERTURBATION_NAMES:
                raise InputError(f"{where}: unknown perturbation {name!r}; choose one of {', '.join(PERTURBATION_NAMES)}")
        values, labels = raw, raw
    else:
        kw = keywords[key]
        values = [_keyword_value(kw, float(v) if isinstance(v, Fraction) else v, where) for v in raw]
        labels = [decimal_text(v) if isinstance(v, Fraction) else str(v) for v in raw]
    if len(set(labels)) != len(labels) or len(set(map(str, values))) != len(values):
        raise InputError(f"{where}: {key} lists a value twice")
    return Axis(key, tuple(values), tuple(labels))


def parse_grid(text: str, *, where: str = "--grid") -> list[Axis]:
    """``"ap=0.6:1.0:9,cp=0.05:0.4:8"`` -> axes (in the order written); see the module docstring."""
    if not isinstance(text, str) or not text.strip():
        raise InputError(f"{where}: empty grid; expected KEY=START:STOP:COUNT or KEY=V1|V2, comma-separated")
    axes, seen = [], set()
    for item in text.split(","):
        item = item.strip()
        if "=" not in item:
            raise InputError(f"{where}: expected KEY=START:STOP:COUNT or KEY=V1|V2|..., got {item!r}")
        key, _, spec = (part.strip() for part in item.partition("="))
        if key in seen:
            raise InputError(f"{where}: {key} is given twice")
        seen.add(key)
        axes.append(_axis_from_text(key, spec, where))
    return axes


def parse_fixed(text: str | None, *, where: str = "--fixed") -> dict:
    """``"a0=2.2,av=450,c0=0.26"`` -> ``{key: Fraction}`` (gain keys only)."""
    if text is None:
        return {}
    if not text.strip():
        raise InputError(f"{where}: empty; expected KEY=VALUE pairs like a0=2.2,av=450")
    out = {}
    for item in text.split(","):
        item = item.strip()
        key, eq, raw = (part.strip() for part in item.partition("="))
        if not eq or not raw:
            raise InputError(f"{where}: expected KEY=VALUE, got {item!r}")
        if key not in GAIN_KEYS:
            hint = f" (give {key} with its own option, e.g. --{key.replace('_', '-')})" if key in axis_order() else ""
            raise InputError(f"{where}: unknown key {key!r}; expected one of {', '.join(GAIN_KEYS)}{hint}")
        if key in out:
            raise InputError(f"{where}: {key} is given twice")
        out[key] = _gain_value(key, exact_decimal(f"{where}: {key}", raw), where)
    return out


# ---------------------------------------------------------------- gain-set files


def gain_set_entry(entry: dict, where: str) -> tuple[str | None, dict]:
    """(name or None, {gain key: Fraction}) of one gain set of a file or list; InputError naming ``where``."""
    name, values = None, {}
    for key, raw in entry.items():
        if key == "name":
            if not isinstance(raw, (str, int)) or isinstance(raw, bool) or not str(raw).strip():
                raise InputError(f"{where}: name must be a non-empty text, got {raw!r}")
            name = str(raw).strip()
            continue
        if key not in GAIN_KEYS:
            raise InputError(f"{where}: unknown key {key!r}; expected {', '.join(GAIN_KEYS)} and name")
        if isinstance(raw, bool) or not isinstance(raw, (int, float, str)):
            raise InputError(f"{where}: {key} must be a number, got {raw!r}")
        text = raw.strip() if isinstance(raw, str) else repr(raw)
        if isinstance(raw, float) and not math.isfinite(raw):
            raise InputError(f"{where}: {key} must be finite, got {raw!r}")
        values[key] = _gain_value(key, exact_decimal(f"{where}: {key}", text), where)
    return name, values


def read_gain_sets(path, *, option: str = "--gain-sets") -> Axis:
    """The ``gains`` axis from a JSON or CSV file (format in the module docstring)."""
    shown = os.fspath(path)
    try:
        size = os.path.getsize(shown)
        if size > MAX_FILE_BYTES:
            raise InputError(f"{option} {shown!r} is {size} bytes (limit {MAX_FILE_BYTES})")
        with open(shown, encoding="utf-8") as handle:
            text = handle.read()
    except OSError as exc:
        raise InputError(f"{option}: cannot read {shown!r}: {exc.strerror or exc}") from None
    except UnicodeDecodeError:
        raise InputError(f"{option}: {shown!r} is not UTF-8 text") from None
    stripped = text.lstrip()
    if stripped.startswith(("[", "{")):
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(f"{option}: {shown!r} is not valid JSON ({exc.msg}, line {exc.lineno})") from None
        if isinstance(data, dict):
            if set(data) != {"gain_sets"}:
                raise InputError(f"{option}: a JSON object must have the one key 'gain_sets'")
            data = data["gain_sets"]
        if not isinstance(data, list) or not all(isinstance(entry, dict) for entry in data):
            raise InputError(f"{option}: JSON must be a list of objects like {{\"a0\": 2.2, \"ap\": 0.95}}")
        entries = [(f"{option} {shown} entry {i}", entry) for i, entry in enumerate(data)]
    else:
        rows = list(csv.reader(io.StringIO(text)))
        rows = [row for row in rows if any(cell.strip() for cell in row)]
        if not rows:
            raise InputError(f"{option}: {shown!r} is empty")
        header = [cell.strip() for cell in rows[0]]
        if len(set(header)) != len(header):
            raise InputError(f"{option}: {shown!r} header names a column twice")
        entries = []
        for number, row in enumerate(rows[1:], start=2):
            if len(row) != len(header):
                raise InputError(f"{option} {shown} line {number}: {len(row)} values for {len(header)} columns")
            entries.append((f"{option} {shown} line {number}", dict(zip(header, (cell.strip() for cell in row)))))
    if not entries:
        raise InputError(f"{option}: {shown!r} holds no gain set")
    if len(entries) > MAX_AXIS_VALUES:
        raise InputError(f"{option}: {len(entries)} gain sets (limit {MAX_AXIS_VALUES})")
    values, labels = [], []
    for i, (where, entry) in enumerate(entries):
        name, gains = gain_set_entry(entry, where)
        values.append(gains)
        labels.append(name if name is not None else f"set{i}")
    if len(set(labels)) != len(labels):
        raise InputError(f"{option}: two gain sets share a name")
    return Axis("gains", tuple(values), tuple(labels))


# ---------------------------------------------------------------- cells


def cell_count(axes) -> int:
    return math.prod(len(axis.values) for axis in axes)


def ordered_axes(axes) -> list[Axis]:
    """``axes`` in the canonical order (refuses an axis given twice)."""
    order = axis_order()
    names = [axis.name for axis in axes]
    for name in names:
        if names.count(name) > 1:
            raise InputError(f"axis {name} is given twice")
    return sorted(axes, key=lambda axis: order.index(axis.name))


def check_cell_count(axes) -> int:
    """The number of cells of ``axes``; more than :data:`MAX_CELLS` is an InputError naming the axes' sizes."""
    count = cell_count(axes)
    if count > MAX_CELLS:
        sizes = " x ".join(f"{len(a.values)} {a.name}" for a in axes)
        raise InputError(f"the sweep has {count:,} cells ({sizes}); the limit is {MAX_CELLS:,} cells")
    return count


def build_cells(axes, *, fixed: dict, defaults: dict, controller: str, perturbation: str,
                options: dict) -> list[Cell]:
    """Every cell, numbered in the canonical row-major order (module docstring).

    ``fixed``: gain values from ``--fixed``; ``defaults``: the task's own gains
    (filling what neither an axis nor ``fixed`` gives); ``controller``,
    ``perturbation``, ``options``: the values when they are not axes.
    """
    axes = ordered_axes(axes)
    check_cell_count(axes)
    names = {axis.name for axis in axes}
    file_keys = set()
    for axis in axes:
        if axis.name == "gains":
            file_keys = set().union(*(set(v) for v in axis.values))
    for key in GAIN_KEYS:
        sources = [where for where, present in (("--grid", key in names), ("--fixed", key in fixed),
                                                 ("the gain-set file", key in file_keys)) if present]
        if len(sources) > 1:
            raise InputError(f"{key} is given by both {sources[0]} and {sources[1]}; give it in one place")
    keywords = _controller_keywords()
    for name in options:
        if name in names:
            raise InputError(f"{name} is both a --grid axis and --{name.replace('_', '-')}; drop one")
    cells = []
    for index, combo in enumerate(product(*(range(len(axis.values)) for axis in axes))):
        values = {axis.name: axis.values[i] for axis, i in zip(axes, combo)}
        coords = tuple((axis.name, axis.labels[i]) for axis, i in zip(axes, combo))
        gains = {**{k: Fraction(str(v)) if not isinstance(v, Fraction) else v for k, v in defaults.items()},
                 **fixed, **values.get("gains", {}), **{k: values[k] for k in GAIN_KEYS if k in values}}
        cell_options = {**options, **{k: values[k] for k in keywords if k in values}}
        cells.append(Cell(index, coords, tuple(gains[k] for k in GAIN_KEYS), values.get("controller", controller),
                          tuple(sorted(cell_options.items())), values.get("perturbation", perturbation)))
    return cells


__all__ = ["Axis", "Cell", "GAIN_KEYS", "MAX_AXIS_VALUES", "MAX_CELLS", "axis_order", "build_cells", "cell_count",
           "check_cell_count", "decimal_text", "exact_decimal", "gain_set_entry", "ordered_axes", "parse_fixed", "parse_grid",
           "read_gain_sets", "round_significant"]
