"""Validated simulation configuration and the per-run random streams.

Both simulators (:mod:`bcast.sim.engine`, batched, and :mod:`bcast.sim.reference`,
the oracle) take the same keywords and go through :func:`make_config`, so they
refuse the same bad input with the same one-line :class:`InputError`, and draw
from the same streams (:func:`run_streams`).

The keywords of the controllers (``e``, ``limit``, ``c_bar``) and of the global
controller's f (``q``, ``sigma``) are not listed here: they come from the specs
in :data:`bcast.sim.controllers.CONTROLLERS` and :data:`bcast.sim.feedback.FEEDBACKS`
(:func:`component_keywords`), with their defaults, validation and help text.
A keyword the chosen controller or feedback does not take is refused.

Defaults are the same from Python and the CLI (:data:`DEFAULTS`; the task's own
gains and e come from its family).

Random streams: run r gets ``SeedSequence(seed, spawn_key=(*stream_key, first_run + r))``
(for the defaults ``stream_key=()``, ``first_run=0`` that is ``SeedSequence(seed).spawn(runs)[r]``,
so run r never depends on ``runs``; a sweep keys cell c's replicates by
``stream_key=(c,)``).  Its perturbations beta(k) come from ``default_rng`` of that
sequence, drawn at even k only; measurement noise (``feedback="noise"``) comes from
its first child, ``spawn_key=(..., r, 0)``, one standard-normal draw per step
k = 0..K-1 (the ``normal`` perturbation's sampler).
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from bcast.errors import InputError, refuse_unknown_keywords, require_finite, require_positive
from bcast.jsonio import to_jsonable
from bcast.sim.controllers import CONTROLLERS, DefaultContext
from bcast.sim.feedback import FEEDBACKS, Feedback, feedback as make_feedback
from bcast.theory.perturbations import DEFAULT_PERTURBATION

#: Divergence bound on max_ij |x_ij(k)| (default); larger is marked diverged.
DEFAULT_BOUND = 1e8
#: Role-assignment success radius (default): a target is taken when exactly
#: one robot is within this distance of it at the final step.
DEFAULT_RADIUS = 2.0
#: Refuse configurations whose recorded histories would exceed this size.
MAX_RECORD_BYTES = 768 * 2**20
#: Refuse configurations whose estimated peak memory (results, records, gain tables, the
#: engine's working arrays, the JSON summary) exceeds this size (:func:`estimate_simulation`).
MAX_SIMULATION_BYTES = 2 * 2**30
#: Refuse configurations whose work -- runs x (iters + 1) x the elements one cost evaluation of
#: one state touches (N*n, or N*N*n for eq. (6)'s pairs) -- exceeds this (about an hour at
#: :data:`WORK_PER_SECOND`).
MAX_SIMULATION_WORK = 2**38
#: Elements per second the batched numpy engine handles on the 2-core reference machine
#: (bench (a): 1526 runs/s x 4001 steps x 12 coordinates ~ 7e7), rounded down: only for the
#: time shown in a refusal.
WORK_PER_SECOND = 5e7

#: The simulation defaults, the same from Python and the CLI.
DEFAULTS = {
    "controller": "modified",
    "feedback": "identity",
    "perturbation": DEFAULT_PERTURBATION,
    "runs": 1,
    "iters": 2000,
    "seed": 0,
    "bound": DEFAULT_BOUND,
    "radius": DEFAULT_RADIUS,
    "backend": "auto",
}

#: The batched engine's backends: ``auto`` picks by cost, ``numpy`` while it is cheaper than the
#: compiled kernel's one-time price (compiling or loading it), else ``numba``
#: (:func:`bcast.sim.engine.choose_backend`).
BACKENDS = ("auto", "numba", "numpy")

EQ13_NOTE = (
    "ahat is eq. (13)'s value; it equals the gain actually applied only when "
    "|beta_ij| = 1 (Bernoulli perturbations)"
)


def component_keywords() -> dict:
    """``{keyword name: (Keyword, [owner names])}`` over every registered controller and feedback."""
    out: dict = {}
    for registry in (CONTROLLERS, FEEDBACKS):
        for spec in registry.values():
            for kw in spec.keywords:
                out.setdefault(kw.name, (kw, []))[1].append(spec.name)
    return out


def _owner_text(name: str) -> str:
    kw, owners = component_keywords()[name]
    kind = "controller" if owners[0] in CONTROLLERS else "feedback"
    return f"the {' / '.join(owners)} {kind}"


def run_streams(seed: int, r: int, stream_key: tuple = ()):
    """(perturbation generator, measurement-noise generator) of run r.

    Equal to ``default_rng(SeedSequence(seed).spawn(runs)[r])`` and
    ``default_rng(that.spawn(1)[0])`` for any ``runs > r`` when ``stream_key`` is empty.
    """
    beta_seq = np.random.SeedSequence(seed, spawn_key=(*stream_key, r))
    noise_seq = np.random.SeedSequence(seed, spawn_key=(*stream_key, r, 0))
    return np.random.default_rng(beta_seq), np.random.default_rng(noise_seq)


@dataclass(frozen=True)
class SimulationConfig:
    """Everything a simulator needs, validated.  ``to_dict()`` is JSON-able.

    ``options`` holds the chosen controller's own keywords (e.g. ``{"e": 1.0,
    "limit": "elementwise"}`` for the modified controller); ``e``, ``limit`` and
    ``c_bar`` read it (None when the controller does not take them).
    """

    task: Any
    controller: str
    gains: Any
    options: dict
    feedback: Feedback
    perturbation: Any
    runs: int
    iters: int
    seed: int
    stream_key: tuple
    first_run: int
    threshold: float | None
    radius: float | None
    bound: float
    position_steps: np.ndarray | None
    record_cost: bool
    record_ahat: bool
    progress: bool
    a_table: np.ndarray = field(repr=False)
    c_table: np.ndarray = field(repr=False)
    noise_sampler: Any = field(repr=False, default=None)
    backend: str = DEFAULTS["backend"]
    #: Which values are defaults, and where they came from: ``{"gains": "default: ..." or None,
    #: keyword: "default: ..."}`` for the chosen controller's keywords the user did not give.
    defaults: dict = field(default_factory=dict)

    @property
    def spec(self):
        """The controller's :class:`~bcast.sim.controllers.ControllerSpec`."""
        return CONTROLLERS[self.controller]

    @property
    def e(self):
        return self.options.get("e")

    @property
    def limit(self):
        return self.options.get("limit")

    @property
    def c_bar(self):
        return self.options.get("c_bar")

    def streams(self, r: int):
        """Run r's (perturbation, noise) generators (:func:`run_streams` with this config's key)."""
        return run_streams(self.seed, self.first_run + r, self.stream_key)

    def to_dict(self, engine: str, backend: str | None = None, backend_note: str | None = None) -> dict:
        """The configuration as JSON; ``engine`` and ``backend`` say what ran (``backend_note``:
        why ``auto`` did not pick the compiled backend)."""
        from bcast.theory.gains import gains_spec

        task = self.task
        small = task.N * task.n <= 200
        targets = getattr(task, "targets", None)
        out = {
            "engine": engine,
            "backend": backend,
            "task": {
                "name": task.name,
                "label": getattr(task, "label", task.name),
                "N": int(task.N),
                "n": int(task.n),
                "params": dict(getattr(task, "params", {}) or {}),
                "reading": getattr(task, "reading", None),
                "sizes_from": getattr(task, "sizes_from", None),
                "x0": np.asarray(task.x0) if small else "omitted (N*n > 200)",
                "targets": (np.asarray(targets) if small else "omitted (N*n > 200)")
                if targets is not None
                else None,
            },
            "controller": self.controller,
            "gains": gains_spec(self.gains),
            **{name: self.options.get(name) for name, (kw, owners) in component_keywords().items()
               if owners[0] in CONTROLLERS},
            "feedback": {"name": self.feedback.name, "q": self.feedback.q, "sigma": self.feedback.sigma},
            "perturbation": {
                "name": getattr(self.perturbation, "name", str(self.perturbation)),
                "params": dict(getattr(self.perturbation, "params", {}) or {}),
            },
            "runs": self.runs,
            "iters": self.iters,
            "seed": self.seed,
            "threshold": self.threshold,
            "radius": self.radius,
            "bound": self.bound,
            "position_steps": self.position_steps,
            "notes": [EQ13_NOTE] + ([self.spec.note] if self.spec.note else []),
            "defaults": dict(self.defaults),
        }
        if backend_note:
            out["backend_note"] = backend_note
        if self.stream_key or self.first_run:
            out["stream_key"] = list(self.stream_key)
            out["first_run"] = self.first_run
        return to_jsonable(out)


class Estimate(NamedTuple):
    """Upfront resources of a simulation: peak ``bytes``, ``work`` (elements touched), and the parts of the bytes."""

    bytes: int
    work: int
    parts: dict

    @property
    def seconds(self) -> float:
        """The work at :data:`WORK_PER_SECOND` (an order of magnitude, not a promise)."""
        return self.work / WORK_PER_SECOND


#: The numpy engine's blocks (:mod:`bcast.sim.engine`), counted by :func:`estimate_simulation`:
#: elements per state array in one block of runs (bounds the temporaries),
BLOCK_ELEMENTS = 2**15
#: bytes of pre-drawn perturbations held per block,
DRAW_BUFFER_BYTES = 64 * 2**20
#: and most even steps drawn at once.
MAX_DRAW_CHUNK = 512


def state_work(task) -> int:
    """Elements one evaluation of J at one state touches: a structured task's templates over their index
    sets (:meth:`bcast.theory.tasks.structure.Structure.work`), the family's ``state_work(N, n)``, else N*n."""
    structure = getattr(task, "structure", None)
    if structure is not None:
        return max(int(task.N * task.n), structure.work())
    rule = getattr(getattr(task, "family", None), "state_work", None)
    return int(rule(task.N, task.n)) if rule is not None else int(task.N * task.n)


def cost_working_bytes(task, block: int) -> int:
    """Bytes of the cost's temporaries for a block of ``block`` states: a structured task's blocks of
    assignments (:meth:`~bcast.theory.tasks.structure.Structure.working_bytes`), else four arrays of
    :func:`state_work` elements per state."""
    structure = getattr(task, "structure", None)
    if structure is not None:
        return structure.working_bytes(block)
    return 8 * block * 4 * state_work(task)


def estimate_simulation(task, *, runs: int, iters: int, position_steps: int = 0, record_cost: bool = True,
                        record_ahat: bool = True) -> Estimate:
    """Peak memory and work of a simulation, before anything is allocated (cheap: arithmetic only).

    Bytes, as allocated by :func:`make_config` and the batched engine:

    - ``results``: final positions (runs, N, n) and five per-run arrays;
    - ``records``: the histories asked for (positions at ``position_steps`` steps, J, ahat);
    - ``gains``: the a(k), c(k) tables of make_config and the engine's lookup lists
      (40 bytes per step each);
    - ``working``: one block of runs (state, memory, update and two perturbation
      buffers, each at most 64 MiB, and the runs' random streams) and the cost's
      temporaries (:func:`cost_working_bytes`: four arrays of ``state_work`` elements per run of
      the block; a structured task's blocks of assignments);
    - ``success``: the role-success distances (blocks of 2**20 robot/target pairs), or
      the k-d tree and its two-neighbour query for large N (measured 59 bytes per robot
      traced, plus the tree's own nodes);
    - ``summary``: the per-run lists of the JSON summary (300 bytes per run);
    - ``margin``: a sixth on top, for temporaries not itemised.

    The peak counts the larger of ``working`` and ``success`` only (the loop's arrays are
    freed before the success count).

    Checked against tracemalloc's peak in tests/test_resource_limits.py (bench (d),
    10,000 runs x 4,000 steps: 656 MiB measured, 700 MiB estimated; consensus at N = 5e6:
    650 MiB measured, 1691 MiB estimated).
    """
    R, K, m = int(runs), int(iters), int(task.N * task.n)
    work_per_state = state_work(task)
    block = max(1, min(R, BLOCK_ELEMENTS // max(1, m)))
    draw_chunk = max(1, min(MAX_DRAW_CHUNK, DRAW_BUFFER_BYTES // (8 * block * m)))
    targets = getattr(task, "targets", None) is not None
    parts = {
        "results": R * (8 * m + 42),
        "records": 8 * R * (position_steps * m + ((K + 1) if record_cost else 0) + ((K // 2) if record_ahat else 0)),
        "gains": 2 * 48 * K,
        "working": 8 * block * 12 * m + cost_working_bytes(task, block) + 2 * 8 * draw_chunk * block * m + 2048 * block,
        "success": (4 * 8 * 2**20 + 128 * task.N + 16 * m) if targets else 0,
        "summary": 300 * R,
    }
    # the loop's working arrays are freed before the success count: the larger of the two is live
    peak = sum(parts.values()) - min(parts["working"], parts["success"])
    parts["margin"] = peak // 6  # temporaries not itemised (measured: within 1/8)
    return Estimate(peak + parts["margin"], R * (K + 1) * work_per_state, parts)


def format_bytes(count: float) -> str:
    """A byte count as MiB, GiB, TiB or PiB (for refusal messages)."""
    for unit, size in (("PiB", 2**50), ("TiB", 2**40), ("GiB", 2**30)):
        if count >= size:
            return f"{count / size:.3g} {unit}"
    return f"{count / 2**20:.0f} MiB"


def _duration(seconds: float) -> str:
    for unit, size in (("years", 365 * 86400), ("days", 86400), ("hours", 3600), ("minutes", 60)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def check_simulation_size(task, *, runs: int, iters: int, position_steps: int = 0, record_cost: bool = True,
                          record_ahat: bool = True, what: str = "the simulation") -> Estimate:
    """:func:`estimate_simulation`, or InputError (one line naming the limit) beyond the limits."""
    estimate = estimate_simulation(task, runs=runs, iters=iters, position_steps=position_steps,
                                   record_cost=record_cost, record_ahat=record_ahat)
    sizes = f"runs={runs}, iters={iters}, N={task.N}, n={task.n}"
    if estimate.bytes > MAX_SIMULATION_BYTES:
        largest = max(estimate.parts, key=estimate.parts.get)
        raise InputError(
            f"{what} would need about {format_bytes(estimate.bytes)} of memory ({sizes}; most for {largest}), "
            f"over the limit {format_bytes(MAX_SIMULATION_BYTES)}; use fewer runs (--runs) or steps (--iters), "
            "or a smaller N (--N)")
    if estimate.work > MAX_SIMULATION_WORK:
        structure = getattr(task, "structure", None)
        if structure is not None:
            formula = (f"runs x (iters+1) x one J's work: its templates over their index sets, "
                       f"{structure.assignments:.3g} terms")
        else:
            formula = "runs x (iters+1) x N x n" + (" x N (eq. (6)'s pairs)" if state_work(task) > task.N * task.n else "")
        raise InputError(
            f"{what} would touch {estimate.work:.3g} state elements ({formula}; {sizes}), "
            f"about {_duration(estimate.seconds)}, over the limit {MAX_SIMULATION_WORK:.3g}; use fewer runs (--runs) "
            "or steps (--iters), or a smaller N (--N)")
    return estimate


def _int_option(name, value, minimum):
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    if value < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _gain_table(name, schedule, iters, positive):
    k = np.arange(iters)
    try:
        with np.errstate(all="ignore"):
            table = np.broadcast_to(np.asarray(schedule(k), dtype=float), (iters,)).copy()
    except InputError:
        raise
    except Exception as exc:  # a user schedule that cannot take an array of k
        raise InputError(f"{name}(k) could not be evaluated: {exc}") from None
    bad = ~np.isfinite(table) | ((table <= 0) if positive else (table < 0))
    if bad.any():
        j = int(np.argmax(bad))
        need = "> 0" if positive else ">= 0"
        raise InputError(f"{name}(k) must be finite and {need}; {name}({j}) = {table[j]!r}")
    return table


def _position_count(record_positions, iters) -> int:
    """How many position steps ``record_positions`` asks for, without building them (an upper bound)."""
    if record_positions is None or record_positions is False:
        return 0
    if record_positions is True or (isinstance(record_positions, str) and record_positions == "all"):
        return iters + 1
    try:
        return min(len(record_positions), iters + 1)
    except TypeError:
        return 0  # not a sized collection: _position_steps refuses or counts it


def _position_steps(record_positions, iters):
    if record_positions is None or record_positions is False:
        return None
    if record_positions is True or (isinstance(record_positions, str) and record_positions == "all"):
        return np.arange(iters + 1)
    if isinstance(record_positions, str):
        raise InputError(f"record_positions must be False, 'all' or a list of steps, got {record_positions!r}")
    try:
        steps = np.asarray(list(record_positions))
    except TypeError:
        raise InputError(f"record_positions must be False, 'all' or a list of steps, got {record_positions!r}") from None
    if steps.size and (steps.dtype.kind not in "iu" or steps.min() < 0 or steps.max() > iters):
        raise InputError(f"record_positions steps must be integers in 0..{iters}")
    return np.unique(steps.astype(int))


def make_config(
    task,
    *,
    controller=DEFAULTS["controller"],
    gains=None,
    feedback=DEFAULTS["feedback"],
    perturbation=DEFAULTS["perturbation"],
    runs=DEFAULTS["runs"],
    iters=DEFAULTS["iters"],
    seed=DEFAULTS["seed"],
    threshold=None,
    radius=None,
    bound=DEFAULT_BOUND,
    record_positions=False,
    record_cost=True,
    record_ahat=True,
    progress=False,
    stream_key=(),
    first_run=0,
    backend=DEFAULTS["backend"],
    **options,
) -> SimulationConfig:
    """Validate the keywords of both simulators into a :class:`SimulationConfig`.

    - ``task``: a task object with ``N, n, x0 (N, n), targets, name, cost(x)``
      (``bcast.theory.tasks.make_task`` / ``task_from_expression``); anything else,
      e.g. the string ``"consensus"``, is an InputError.
    - ``controller``: a name in ``bcast.sim.controllers.CONTROLLERS`` (default
      ``"modified"``, eqs. (7)-(8); ``"standard"`` is eq. (4); ``"cdrm"`` an
      interpretation, docs/readings.md).  Its own keywords are passed flat, e.g.
      ``e=0.5`` and ``limit="euclidean"`` for the modified controller or
      ``c_bar=6`` for CDRM (see "Controller and feedback keywords" below).
    - ``gains``: ``Gains(a, c)`` of bcast schedules (a(k), c(k) of eq. (4)/(8); a
      plain callable is refused), a text ``"a0=..,av=..,ap=..,c0=..,cp=.."`` or a
      dict of those keys, the keys left out keeping the task's values (``"ap=0.9"``);
      default: the task's own (the paper's for its tasks).
    - ``feedback``: f of eq. (5), a name in ``bcast.sim.feedback.FEEDBACKS``
      (``identity`` default, ``log``, ``quantize`` with ``q``, ``noise`` with ``sigma``).
    - ``perturbation``: name or object with ``sample(rng, shape)`` (default, and None: eq. (9)'s
      Bernoulli, ``DEFAULTS["perturbation"]``).
    - ``runs`` (default 1), ``iters`` = K steps (default 2000), ``seed`` (default 0):
      run r draws from ``SeedSequence(seed, spawn_key=(*stream_key, first_run + r))``;
      ``stream_key`` (default ``()``) and ``first_run`` (default 0) let a sweep give
      cell c's replicates their own streams, and split them into chunks.
    - ``threshold``: convergence level for J, >= 0 (default None: no convergence times);
      ``radius``: role-assignment success radius (default ``DEFAULT_RADIUS``;
      only for tasks with targets, refused otherwise); ``bound``: divergence
      bound on max |x| (default ``DEFAULT_BOUND``).
    - ``record_positions``: False, ``"all"`` or a list of steps; ``record_cost`` /
      ``record_ahat``: keep the J and eq. (13) histories; ``progress``: a
      progress bar on stderr.
    - ``backend``: the batched engine's backend, ``"auto"`` (default: by cost,
      :func:`bcast.sim.engine.choose_backend`: ``"numpy"`` while it is cheaper
      than compiling or loading the ``"numba"`` kernel, then the kernel; numpy
      for anything without one), ``"numba"`` (an InputError saying why when it
      cannot run) or ``"numpy"`` (the portable path).  Both follow the same
      stream contract and agree bit for bit (with the log feedback, or a cost
      calling exp, log, ... or an integer power other than 2 and -1, to 1e-12,
      and there auto never picks by cost); the result's config names the one that
      ran and ``backend_note`` why auto chose numpy.  The reference simulator has
      no backends (only ``"auto"``).

    Sizes are checked first, before any table, record or result is allocated: an
    InputError (one line naming the limit) when :func:`estimate_simulation` exceeds
    :data:`MAX_SIMULATION_BYTES` of memory or :data:`MAX_SIMULATION_WORK` state
    elements (:func:`check_simulation_size`).

    A keyword the chosen controller, feedback or task would ignore (``e``
    without ``"modified"``, ``c_bar`` without ``"cdrm"``, ``q`` without
    ``"quantize"``, ``radius`` without targets, ...) is an InputError, not
    silently dropped; an unknown keyword too.
    """
    if not all(hasattr(task, name) for name in ("N", "n", "x0", "cost")):
        raise InputError("task must be a task object, e.g. bcast.theory.tasks.make_task('consensus'); "
                         f"got {type(task).__name__}")
    spec = CONTROLLERS[controller]
    known = component_keywords()
    refuse_unknown_keywords([name for name in options if name not in known], _keyword_names(), "simulate")
    # A keyword that the chosen controller or feedback would silently ignore is bad input:
    # the configuration (and the JSON summary) would claim a setting that was never used.
    own = {kw.name for kw in spec.keywords}
    feedback_name = feedback.name if isinstance(feedback, Feedback) else feedback
    if not isinstance(feedback, Feedback):
        FEEDBACKS[feedback]  # unknown names refused before anything else
        own |= {kw.name for kw in FEEDBACKS[feedback].keywords}
    for name, value in options.items():
        if value is not None and name not in own:
            chosen = controller if name in _controller_keyword_names() else feedback_name
            raise InputError(f"{name} is used only by {_owner_text(name)}, not by {chosen!r}; drop it")
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise InputError(f"backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    runs = _int_option("runs", runs, 1)
    iters = _int_option("iters", iters, 0)
    seed = _int_option("seed", seed, 0)
    first_run = _int_option("first_run", first_run, 0)
    try:
        stream_key = tuple(_int_option("stream_key entry", v, 0) for v in stream_key)
    except TypeError:
        raise InputError(f"stream_key must be a tuple of non-negative integers, got {stream_key!r}") from None
    # Sizes first: refuse before the gain tables, records or results are allocated.
    check_simulation_size(task, runs=runs, iters=iters, position_steps=_position_count(record_positions, iters),
                          record_cost=record_cost, record_ahat=record_ahat)
    from bcast.theory.gains import as_gains, default_note, paper_gains

    family = task.family
    gains = paper_gains(**family.default_gains) if gains is None else as_gains(gains, defaults=family.default_gains)
    defaults = {"gains": default_note(gains, family.default_gains, family.defaults_source)}
    context = DefaultContext(task, gains)
    chosen = {}
    for kw in spec.keywords:
        value = options.get(kw.name)
        if value is None:
            defaults[kw.name] = f"default: {kw.source(context)}"
        chosen[kw.name] = kw.parse(kw.default(context) if value is None else value)
    a_table = _gain_table("a", gains.a, iters, positive=True)
    c_table = _gain_table("c", gains.c, iters, positive=True)
    if isinstance(feedback, Feedback):
        fb = feedback
    else:
        fb = make_feedback(feedback, **{kw.name: options.get(kw.name) for kw in FEEDBACKS[feedback].keywords})
    if perturbation is None or isinstance(perturbation, str):
        from bcast.theory.perturbations import make_perturbation

        perturbation = make_perturbation(DEFAULTS["perturbation"] if perturbation is None else perturbation)
    noise_sampler = None
    if fb.needs_noise:
        from bcast.theory.perturbations import make_perturbation

        noise_sampler = make_perturbation("normal")
    if threshold is not None:
        threshold = require_finite("threshold", threshold)
        if threshold < 0:
            raise InputError(f"threshold must be >= 0 (the convergence time is the first k with J(x(k)) <= "
                             f"threshold), got {threshold:g}; for a J that goes below 0, add a constant to J")
    if getattr(task, "targets", None) is None:
        if radius is not None:
            raise InputError(f"radius is used only by tasks with targets (role-assignment success), "
                             f"not by task {getattr(task, 'name', '?')!r}; drop it")
    else:
        radius = DEFAULT_RADIUS if radius is None else require_positive("radius", radius)
    try:
        bound = float(bound)
    except (TypeError, ValueError):
        raise InputError(f"bound must be a number > 0, got {bound!r}") from None
    if not bound > 0:  # also refuses NaN; inf is allowed (only non-finite values diverge)
        raise InputError(f"bound must be > 0, got {bound!r}")
    x0 = np.asarray(task.x0, dtype=float)
    if x0.shape != (task.N, task.n) or not np.isfinite(x0).all():
        raise InputError(f"task x0 must be a finite array of shape ({task.N}, {task.n})")
    steps = _position_steps(record_positions, iters)
    n_steps = 0 if steps is None else steps.size
    record_bytes = 8 * runs * (
        n_steps * task.N * task.n + (iters + 1 if record_cost else 0) + (iters // 2 if record_ahat else 0)
    )
    if record_bytes > MAX_RECORD_BYTES:
        raise InputError(
            f"recording would need {record_bytes / 2**20:.0f} MiB (> {MAX_RECORD_BYTES / 2**20:.0f} MiB); "
            "record fewer position steps, fewer runs, or turn off the cost/ahat histories"
        )
    return SimulationConfig(
        task=task,
        controller=controller,
        gains=gains,
        options=chosen,
        feedback=fb,
        perturbation=perturbation,
        runs=runs,
        iters=iters,
        seed=seed,
        stream_key=stream_key,
        first_run=first_run,
        threshold=threshold,
        radius=radius,
        bound=bound,
        position_steps=steps,
        record_cost=bool(record_cost),
        record_ahat=bool(record_ahat),
        progress=bool(progress),
        a_table=a_table,
        c_table=c_table,
        noise_sampler=noise_sampler,
        backend=backend,
        defaults=defaults,
    )


def _controller_keyword_names() -> set:
    return {kw.name for spec in CONTROLLERS.values() for kw in spec.keywords}


def _keyword_names() -> list:
    explicit = [p for p in inspect.signature(make_config).parameters if p not in ("task", "options")]
    return explicit + list(component_keywords())


def signature():
    """``make_config``'s signature with every registered controller / feedback keyword spelled out."""
    base = inspect.signature(make_config)
    params = [p for p in base.parameters.values() if p.kind is not inspect.Parameter.VAR_KEYWORD]
    params += [inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=None)
               for name in component_keywords()]
    return base.replace(parameters=params, return_annotation="SimulationResult")


def keywords_doc() -> str:
    """The registered controller and feedback keywords, one line each, for ``help(simulate)``."""
    lines = ["Controller and feedback keywords (from the registered specs):", ""]
    for name, (kw, owners) in component_keywords().items():
        lines.append(f"- ``{name}`` ({' / '.join(owners)} only): {kw.help}; default: {kw.default_help}.")
    return "\n".join(lines)


SIMULATE_INPUTS = """Building the inputs:

- task: ``bcast.theory.tasks.make_task(name, N=, n=, x0=)`` for a built-in task
  (``"consensus"``, ``"role-assignment"``, ``"role-assignment-as-printed"``;
  sizes default to Table 1's N=6, n=2), or
  ``bcast.theory.tasks.task_from_expression(text, N=, n=)`` for your own J over
  ``x_<i>_<d>`` (no targets; x0 defaults to the origin).
- gains: ``bcast.theory.gains.paper_gains(a0, av, ap, c0, cp)`` (Table 1's form,
  a(k) = a0/(k//2+1+av)^ap, c(k) = c0/(k//2+1)^cp; ``bcast.theory.gains.TABLE1_GAINS``
  and ``CONSENSUS_GAINS`` hold the paper's values), or
  ``bcast.theory.gains.Gains(a, c)`` from any two bcast schedules (``PairedPowerLaw``,
  ``Constant``, ``ExpressionSchedule``: callables of k that carry their exact form).

Example::

    from bcast.theory.tasks import make_task
    from bcast.theory.gains import paper_gains
    from bcast.sim.engine import simulate
    result = simulate(make_task("consensus"), controller="modified", e=1.0,
                      gains=paper_gains(2.2, 450, 0.95, 0.26, 0.16),
                      runs=10, iters=4000, threshold=5.0)
    result.stats()["mean"], result.cost.shape   # (runs, iters + 1)"""


def simulator(run_config, doc: str):
    """``simulate(task, **keywords) -> SimulationResult`` for ``run_config(cfg)``.

    Both simulators take exactly :func:`make_config`'s keywords, spelled once
    there; the returned function carries that signature, and a docstring for
    ``help()`` made of ``doc``, how to build the inputs (:data:`SIMULATE_INPUTS`),
    :func:`make_config`'s keyword documentation and :class:`SimulationResult`'s
    fields and axis order -- each written once, in its own place.
    """
    from bcast.sim.result import SimulationResult

    def simulate(task, **keywords):
        return run_config(make_config(task, **keywords))

    simulate.__signature__ = signature()
    simulate.__doc__ = "\n\n".join([
        inspect.cleandoc(doc),
        SIMULATE_INPUTS,
        "Keywords (bcast.sim.config.make_config):\n\n" + inspect.cleandoc(make_config.__doc__),
        keywords_doc(),
        "Returns a SimulationResult (bcast.sim.result):\n\n" + inspect.cleandoc(SimulationResult.__doc__),
    ])
    simulate.__module__ = run_config.__module__
    simulate.__qualname__ = "simulate"
    return simulate
