"""Strategies and assertions for property tests of your own tasks and gains (``bcast.testing``).

- :mod:`bcast.testing.assertions`: ``assert_conditions``, ``assert_saturation_bound``,
  ``assert_engines_agree``, ``assert_ahat_sum_tracks``: each raises AssertionError
  with a message that ends in a repro snippet;
- :mod:`bcast.testing.strategies`: hypothesis strategies, valid by construction
  (gain schedules that meet C4, schedules that break each C4 sub-condition,
  perturbations, tasks with known truth, batches of states);
- :mod:`bcast.testing.plugin`: the pytest plugin (entry point ``pytest11``) that
  registers the hypothesis profiles ``bcast-dev`` and ``bcast-ci`` and the
  fixture ``bcast_rng``.

hypothesis is needed only for the strategies and the profiles (``pip install 'bcast[test]'``).
"""
from bcast.testing.assertions import (
    assert_ahat_sum_tracks,
    assert_conditions,
    assert_engines_agree,
    assert_saturation_bound,
)

__all__ = ["assert_conditions", "assert_saturation_bound", "assert_engines_agree", "assert_ahat_sum_tracks"]
