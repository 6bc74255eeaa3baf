"""Hypothesis profiles and opt-in marks.

Profiles: ``dev`` (fast, local default) and ``ci`` (deterministic: derandomize,
no deadline, print the reproduction blob). CI selects ``ci`` through the
environment variable ``HYPOTHESIS_PROFILE=ci`` (set by ``.ci/run``).
Heavy sweeps carry ``@pytest.mark.slow`` and run only with ``--run-slow``.
"""
import os

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "dev",
    max_examples=25,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "ci",
    max_examples=60,
    derandomize=True,
    deadline=None,
    print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "dev"))


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False, help="run heavy sweeps")


def pytest_collection_modifyitems(config, items):
    if config.getoption("--run-slow"):
        return
    skip_slow = pytest.mark.skip(reason="heavy sweep: opt in with --run-slow")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip_slow)
