"""The pytest plugin of bcast (entry point ``pytest11``): hypothesis profiles and a fixture.

Profiles, registered when hypothesis is installed (select one with
``--hypothesis-profile=bcast-ci`` or ``HYPOTHESIS_PROFILE=bcast-ci``):

- ``bcast-dev``: 25 examples, no deadline (fast, local);
- ``bcast-ci``: 60 examples, derandomized (the same examples on every run), no
  deadline, and the failing example's reproduction blob printed.

Fixture ``bcast_rng``: a numpy Generator seeded from the test's node id, so a
test's random draws are the same on every run and differ between tests.
"""
from __future__ import annotations

import hashlib
import os

import pytest

PROFILES = {
    "bcast-dev": dict(max_examples=25, deadline=None),
    "bcast-ci": dict(max_examples=60, derandomize=True, deadline=None, print_blob=True),
}


def register_profiles() -> None:
    """Register :data:`PROFILES` with hypothesis (a no-op when hypothesis is not installed)."""
    try:
        from hypothesis import HealthCheck, settings
    except ImportError:  # the plugin must never break a suite that does not use hypothesis
        return
    for name, options in PROFILES.items():
        settings.register_profile(name, suppress_health_check=[HealthCheck.too_slow], **options)


def pytest_configure(config):
    register_profiles()
    wanted = os.environ.get("HYPOTHESIS_PROFILE")
    if wanted in PROFILES:
        from hypothesis import settings

        settings.load_profile(wanted)


@pytest.fixture
def bcast_rng(request):
    """A numpy Generator seeded from the test's node id (deterministic per test)."""
    import numpy as np

    digest = hashlib.sha256(request.node.nodeid.encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))
