"""bcast: verified-theory toolkit for broadcast control of multi-robot systems.

One global controller sends every robot the same signal, the cost J(x); each
robot alternates a random SPSA perturbation with a deterministic step.  The
paper's modified controller limits that step (eqs. (7)-(8)) and Theorem 1
proves convergence w.p. 1 under conditions C1-C5.

The Python API (the same as the ``bcast`` command, with the same defaults):

- :func:`task` -- a built-in task by name, or your own J as text or as a sympy
  expression over :func:`symbols` (``x_<i>_<d>``);
- :func:`check` -- Theorem 1's C1-C5 -> :class:`ConditionReport` (``.require(...)`` for CI);
- :func:`check_schedule` -- C4 alone for a pair of schedules a(k), c(k) -> a Verdict;
- :func:`simulate` -- the broadcast control system -> :class:`SimulationResult` (``.plot()``);
- :func:`compare` -- two configurations paired run by run until the sign of the mean difference is
  decided, anytime-valid -> :class:`ComparisonResult`;
- :func:`proofs` -- each claim of the proof of Theorem 1 -> :class:`ProofReport`;
- :func:`sweep`, :func:`design` -- gains at scale, and gains with a C4 proof
  (-> :class:`SweepResult`, :class:`DesignResult`);
- :func:`repro` -- the paper's tables and figures, beside the printed numbers;
- :func:`verify` -- re-check every certificate of a ``check`` report with the trusted kernel alone;
- :func:`warmup` -- compile the numba kernels ahead (``bcast warmup``; CI images, containers);
- :func:`bench` -- speed as ratios to a plain Python loop, within one run (``bcast bench``);
- the gains: :class:`Gains` of the schedules :class:`PairedPowerLaw`,
  :class:`Constant`, :class:`ExpressionSchedule` (or :func:`paper_gains`, Table 1's form).

Bad input raises :class:`InputError` (one line); an unmet requirement raises
:class:`ConditionsNotMet` (an AssertionError).  :data:`NEVER` (-1) is the step
recorded for "never" (not converged, not diverged), in arrays and in JSON.
The subpackages are ``bcast.theory``, ``bcast.sim``, ``bcast.proofs_checks``,
``bcast.paper_repro`` and ``bcast.testing`` (strategies and assertions for your
own property tests).
"""
__version__ = "0.2.0"

# Loaded on first use, so ``import bcast`` (and the bcast command's start-up) stays light.
_LAZY = {
    "task": ("bcast.api", "task"),
    "check": ("bcast.api", "check"),
    "simulate": ("bcast.api", "simulate"),
    "compare": ("bcast.api", "compare"),
    "ComparisonResult": ("bcast.sim.compare", "ComparisonResult"),
    "proofs": ("bcast.api", "proofs"),
    "repro": ("bcast.api", "repro"),
    "verify": ("bcast.api", "verify"),
    "symbols": ("bcast.api", "symbols"),
    "check_schedule": ("bcast.api", "check_schedule"),
    "sweep": ("bcast.api", "sweep"),
    "design": ("bcast.api", "design"),
    "Gains": ("bcast.theory.gains", "Gains"),
    "PairedPowerLaw": ("bcast.theory.gains", "PairedPowerLaw"),
    "Constant": ("bcast.theory.gains", "Constant"),
    "ExpressionSchedule": ("bcast.theory.gains", "ExpressionSchedule"),
    "paper_gains": ("bcast.theory.gains", "paper_gains"),
    "warmup": ("bcast.api", "warmup"),
    "bench": ("bcast.api", "bench"),
    "ConditionReport": ("bcast.api", "ConditionReport"),
    "ProofReport": ("bcast.api", "ProofReport"),
    "ConditionsNotMet": ("bcast.api", "ConditionsNotMet"),
    "SimulationResult": ("bcast.sim.result", "SimulationResult"),
    "SweepResult": ("bcast.sim.sweep", "SweepResult"),
    "DesignResult": ("bcast.sim.design", "DesignResult"),
    "Verdict": ("bcast.theory.verdicts", "Verdict"),
    "InputError": ("bcast.errors", "InputError"),
    "NEVER": ("bcast.jsonio", "NEVER"),
}

__all__ = [*_LAZY, "__version__"]


def __getattr__(name):
    try:
        module, attribute = _LAZY[name]
    except KeyError:
        raise AttributeError(f"module 'bcast' has no attribute {name!r}") from None
    import importlib

    value = getattr(importlib.import_module(module), attribute)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(__all__))
