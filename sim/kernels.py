"""Which compiled kernel a simulation needs, and whether numba has it cached (numba is not imported).

The compiled backend (:mod:`bcast.sim.compiled`) compiles one kernel per
:class:`KernelSpec`: the task's kernel cost, the law kind and the feedback kind.
The defaults have kernels of their own: Bernoulli signs drawn 64 per word, and
the identity feedback, so that a default run compiles neither another law's
draws nor another feedback (a consensus run never compiles role assignment's
cost or the quantised feedback).  The other laws share one kernel per cost
(``any-law``), as do the other feedbacks (``any-feedback``), which switch among
them at run time: a few lines each, while a kernel of its own costs a compile of
its own (seconds).  The controllers' limits and the records are run-time
switches too.  So there are 4 x 2 x 2 kernels in all, and the 4 default ones.  This module answers, before numba is
imported (start-up: the numpy backend and ``bcast --version`` never pay for it):

- :func:`kernel_spec`: the spec of a configuration, or why it has none;
- :func:`is_cached`: whether numba's cache holds that kernel for this source
  (numba's own index, read without numba: its version and the source's hash);
- :func:`compile_estimate`: how long compiling it is expected to take, from the
  compiles measured on this machine (:func:`record_compile`, a small JSON file
  beside numba's cache), else from the reference machine's figure
  :data:`REFERENCE_COMPILE_SECONDS`;
- :func:`warmup_specs`: the kernels ``bcast warmup`` compiles.

The names here are the lowering tables' keys in :mod:`bcast.sim.compiled`
(a test requires both to cover every registry).
"""
from __future__ import annotations

import glob
import hashlib
import itertools
import json
import os
import sys
from typing import NamedTuple

#: The kernel cost of a user's expression: codegen's numba function, called by pointer.
POINTER = "pointer"
#: Task family -> the kernel cost it runs on (the built-ins are inlined; role assignment's two
#: readings differ by a parameter, so they share a kernel; an expression goes by pointer).
COSTS = {"consensus": "consensus", "role-assignment": "role-assignment",
         "role-assignment-as-printed": "role-assignment", "formation": "formation", "expression": POINTER}
#: The law kind of Bernoulli's own kernels, and of the kernels the other laws share.
BERNOULLI_LAW, ANY_LAW = "bernoulli", "any-law"
#: Perturbation law (``bcast.theory.perturbations`` names) -> the law kind of its kernel.
LAWS = {"bernoulli": BERNOULLI_LAW, "segmented-uniform": ANY_LAW, "uniform": ANY_LAW, "normal": ANY_LAW}
#: The feedback kind of the identity's own kernels, and of the kernels the other feedbacks share.
IDENTITY_FEEDBACK, ANY_FEEDBACK = "identity", "any-feedback"
#: Feedback f (eq. (5)) -> the feedback kind of its kernel.
FEEDBACKS = {"identity": IDENTITY_FEEDBACK, "log": ANY_FEEDBACK, "quantize": ANY_FEEDBACK, "noise": ANY_FEEDBACK}
#: The deterministic step's limit in a kernel: none (standard, CDRM) or the modified controller's.
STEP_LIMITS = ("none", "elementwise", "euclidean")
#: Controller name -> ``options -> (the step's limit, e, c_bar)``; e and c_bar NaN when unused
#: (c_bar given: the random movement has that constant length instead of c(k)).
CONTROLLERS = {
    "standard": lambda options: ("none", float("nan"), float("nan")),
    "modified": lambda options: (options["limit"], float(options["e"]), float("nan")),
    "cdrm": lambda options: ("none", float("nan"), float(options["c_bar"])),
}

#: Seconds the first kernel takes to compile into an empty numba cache on the 2-core reference
#: machine (``bcast warmup --workers 1``: 7.3 s for the first, which also compiles the pieces the
#: kernels share, then about 4.3 s each); the estimate until this machine has measured its own.
REFERENCE_COMPILE_SECONDS = 7.0
#: The file, beside numba's cache of the kernels, that keeps this machine's compile times.
TIMINGS_FILE = "bcast-compile-seconds.json"
_SOURCE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "compiled.py")


class KernelSpec(NamedTuple):
    """One compiled kernel: the task's kernel ``cost``, the ``law`` kind and the ``feedback`` kind
    (values of :data:`COSTS`, :data:`LAWS`, :data:`FEEDBACKS`)."""

    cost: str
    law: str
    feedback: str

    @property
    def name(self) -> str:
        """The kernel's function name (numba names its cache files by it): ``advance__<parts>``."""
        return "advance__" + "__".join(part.replace("-", "_") for part in self)

    @property
    def label(self) -> str:
        """For people: ``consensus, bernoulli, identity``."""
        return ", ".join(self)


def task_family(task) -> str:
    """The name the kernel costs are keyed by: the task's family (its name for the built-ins)."""
    family = getattr(task, "family", None)
    return getattr(family, "name", None) or task.name


def kernel_spec(cfg) -> tuple:
    """``(KernelSpec, None)`` for a configuration with a compiled kernel, else ``(None, why)`` (one line)."""
    family = task_family(cfg.task)
    if family not in COSTS:
        return None, f"task family {family!r} has no compiled kernel cost"
    if cfg.controller not in CONTROLLERS:
        return None, f"controller {cfg.controller!r} has no compiled kernel"
    if cfg.limit is not None and cfg.limit not in STEP_LIMITS[1:]:
        return None, f"limit {cfg.limit!r} has no compiled kernel"
    if cfg.feedback.name not in FEEDBACKS:
        return None, f"feedback {cfg.feedback.name!r} has no compiled kernel"
    law = getattr(cfg.perturbation, "name", None)
    if law not in LAWS or type(cfg.perturbation).__module__ != "bcast.theory.perturbations":
        return None, f"perturbation {law!r} has no compiled kernel"
    return KernelSpec(COSTS[family], LAWS[law], FEEDBACKS[cfg.feedback.name]), None


def warmup_specs(everything: bool = False) -> list:
    """The kernels ``bcast warmup`` compiles: every kernel cost (the built-ins and the expression
    pointer) with the Bernoulli law and the identity feedback, the defaults (every controller and
    limit runs on them; ``bcast repro`` uses nothing else); with ``everything``, the kernels of
    the other laws and feedbacks too (all 16)."""
    def kinds(table):
        return list(dict.fromkeys(table.values()))

    laws, feedbacks = (kinds(LAWS), kinds(FEEDBACKS)) if everything else ([BERNOULLI_LAW], [IDENTITY_FEEDBACK])
    costs = kinds(COSTS)
    return [KernelSpec(*parts) for parts in itertools.product(costs, laws, feedbacks)]


def default_threads() -> int:
    """Threads per kernel launch: ``NUMBA_NUM_THREADS`` when set (numba's own setting), else the cores
    this process may use."""
    given = os.environ.get("NUMBA_NUM_THREADS", "").strip()
    if given.isdigit() and int(given) > 0:
        return int(given)
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


_THREADS = [default_threads()]


def threads() -> int:
    """The threads a kernel launch uses (:func:`set_threads`)."""
    return _THREADS[0]


def set_threads(count: int) -> int:
    """Launch the kernels on ``count`` threads (at least 1) from now on; returns the previous count.
    For a caller that keeps the other cores busy: the kernels split runs evenly over their threads,
    so a shared core slows them all."""
    previous, _THREADS[0] = _THREADS[0], max(1, int(count))
    return previous


# ---------------------------------------------------------------- numba's cache, read without numba


def _cache_subpath(source: str) -> str:
    """numba's ``_CacheLocator.get_suitable_cache_subpath``."""
    directory = os.path.dirname(os.path.abspath(source))
    return "_".join([os.path.split(directory)[-1], hashlib.sha1(directory.encode()).hexdigest()])


def _writable(directory: str) -> bool:
    while not os.path.isdir(directory):  # numba creates it: the nearest existing parent decides
        parent = os.path.dirname(directory)
        if parent == directory:
            return False
        directory = parent
    return os.access(directory, os.W_OK | os.X_OK)


def cache_dir(source: str = _SOURCE) -> str | None:
    """The directory numba caches the kernels of ``source`` in (its locators, in its order:
    ``NUMBA_CACHE_DIR``, the source's ``__pycache__`` when writable, the user-wide cache), or
    None when it cannot be told without numba."""
    override = os.environ.get("NUMBA_CACHE_DIR", "")
    if override:
        return os.path.join(override, _cache_subpath(source))
    in_tree = os.path.join(os.path.dirname(source), "__pycache__")
    if _writable(in_tree):
        return in_tree
    if sys.platform.startswith("linux"):
        root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        return os.path.join(root, "numba", _cache_subpath(source))
    return None


_HASHES: dict = {}


def _source_hash(source: str) -> bytes:
    """SHA-256 of ``source`` (numba's stamp), once per version of the file (its mtime and size)."""
    status = os.stat(source)
    key = (source, status.st_mtime_ns, status.st_size)
    if key not in _HASHES:
        with open(source, "rb") as handle:
            _HASHES[key] = hashlib.sha256(handle.read()).digest()
    return _HASHES[key]


def _numba_version() -> str | None:
    """numba's version (what its cache index records), without importing numba: its dist-info
    directory's name (``importlib.metadata`` costs about 12 ms of start-up), else the metadata."""
    loaded = sys.modules.get("numba")
    if loaded is not None:
        return loaded.__version__
    import importlib.util

    try:
        found = importlib.util.find_spec("numba")
    except (ImportError, ValueError):
        return None
    if found is None or not found.origin:
        return None
    site = os.path.dirname(os.path.dirname(found.origin))
    infos = glob.glob(os.path.join(glob.escape(site), "numba-*.dist-info"))
    if len(infos) == 1:
        return os.path.basename(infos[0])[len("numba-"):-len(".dist-info")]
    from importlib import metadata

    try:
        return metadata.version("numba")
    except metadata.PackageNotFoundError:
        return None


class _Anything:
    """Whatever numba pickled beside the stamp (its types), unpickled without importing numba."""

    def __init__(self, *args, **kwargs):
        pass

    def __setstate__(self, state):
        pass

    def __call__(self, *args, **kwargs):
        return _Anything()


def _index_stamp(path: str):
    """(numba version, source stamp) of a numba index file (``.nbi``), or None when unreadable."""
    import pickle

    class Unpickler(pickle.Unpickler):
        def find_class(self, module, name):
            return _Anything

    try:
        with open(path, "rb") as handle:
            version = pickle.load(handle)
            stamp = Unpickler(handle).load()[0]  # (stamp, overloads), pickled after the version
    except Exception:  # noqa: BLE001 - any unreadable index is no cache
        return None
    return version, stamp


def is_cached(spec: KernelSpec, source: str = _SOURCE) -> bool | None:
    """Whether numba's cache holds ``spec``'s kernel for the current ``source`` and numba (its index
    names this numba version and the source's SHA-256, as numba checks); None when the cache
    directory cannot be told without numba."""
    directory = cache_dir(source)
    if directory is None:
        return None
    stem = f"{os.path.splitext(os.path.basename(source))[0]}.{spec.name}-"
    tag = f".py{sys.version_info[0]}{sys.version_info[1]}{getattr(sys, 'abiflags', '')}.nbi"
    indexes = glob.glob(os.path.join(glob.escape(directory), glob.escape(stem) + "*" + glob.escape(tag)))
    if not indexes:
        return False
    wanted = (_numba_version(), _source_hash(source))
    return any(_index_stamp(path) == wanted for path in indexes)


# ---------------------------------------------------------------- compile times, measured here


def _timings_path() -> str | None:
    directory = cache_dir()
    return None if directory is None else os.path.join(directory, TIMINGS_FILE)


def _read_timings() -> dict:
    path = _timings_path()
    try:
        with open(path, encoding="utf-8") as handle:
            data = json.load(handle)
        return {str(k): float(v) for k, v in data.get("seconds", {}).items()}
    except (TypeError, OSError, ValueError, AttributeError):
        return {}


def record_compile(spec: KernelSpec, seconds: float) -> None:
    """Keep how long ``spec``'s kernel took to compile here (for :func:`compile_estimate`); best effort."""
    path = _timings_path()
    if path is None:
        return
    try:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        with open(f"{path}.lock", "a") as lock:  # warmup's processes record at once: one at a time
            try:
                import fcntl

                fcntl.flock(lock, fcntl.LOCK_EX)
            except ImportError:  # no fcntl (Windows): a lost record only makes an estimate coarser
                pass
            timings = _read_timings()
            timings[spec.name] = round(float(seconds), 3)
            staged = f"{path}.{os.getpid()}.tmp"
            with open(staged, "w", encoding="utf-8") as handle:
                json.dump({"seconds": timings}, handle, indent=1, sort_keys=True)
            os.replace(staged, path)
    except OSError:
        pass


class CompileEstimate(NamedTuple):
    """Expected seconds to compile a kernel, and where the figure comes from (``source``)."""

    seconds: float
    source: str

    def text(self) -> str:
        """``about 4 s on the 2-core reference machine``, ``about 3 s as measured here``, ..."""
        return f"about {self.seconds:.{0 if self.seconds >= 1.5 else 1}f} s {self.source}"


def compile_estimate(spec: KernelSpec) -> CompileEstimate:
    """This spec's last compile here, else the median of this machine's compiles of other kernels,
    else :data:`REFERENCE_COMPILE_SECONDS` (the 2-core reference machine's)."""
    import statistics

    timings = _read_timings()
    if spec.name in timings:
        return CompileEstimate(timings[spec.name], "as its last compile here took")
    if timings:
        return CompileEstimate(statistics.median(timings.values()), "as kernels compiled here took")
    return CompileEstimate(REFERENCE_COMPILE_SECONDS, "as on the 2-core reference machine")
