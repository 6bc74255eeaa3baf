"""The suite's hypothesis profiles and opt-in marks.

The profiles are the plugin's (:mod:`bcast.testing.plugin`): ``bcast-dev``
(fast, the local default) and ``bcast-ci`` (derandomized, no deadline, the
reproduction blob printed), which CI selects with ``HYPOTHESIS_PROFILE=bcast-ci``
(``.ci/run``).  ``dev`` and ``ci`` are kept as their aliases.
Heavy sweeps carry ``@pytest.mark.slow`` and run only with ``--run-slow``.
"""
import os

import pytest
from hypothesis import settings

from bcast.testing.plugin import register_profiles

register_profiles()
settings.register_profile("dev", parent=settings.get_profile("bcast-dev"))
settings.register_profile("ci", parent=settings.get_profile("bcast-ci"))
if "HYPOTHESIS_PROFILE" not in os.environ:
    settings.load_profile("bcast-dev")  # otherwise the plugin loads the one named, or refuses an unknown one


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False, help="run heavy sweeps")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    skip_slow = pytest.mark.skip(reason="heavy sweep: opt in with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip_slow)
