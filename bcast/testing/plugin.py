"""The pytest plugin of bcast (entry point ``pytest11``): hypothesis profiles and a fixture.

Profiles, registered when hypothesis is installed (select one with
``--hypothesis-profile=bcast-ci`` or ``HYPOTHESIS_PROFILE=bcast-ci``):

- ``bcast-dev``: 25 examples, no deadline (fast, local);
- ``bcast-ci``: 60 examples, derandomized (the same examples on every run), no
  deadline, and the failing example's reproduction blob printed.

An unknown ``HYPOTHESIS_PROFILE`` (not registered by this plugin, hypothesis or the
suite's conftest by the time pytest is configured) stops the run with one line
naming the registered profiles, rather than being ignored.

Fixture ``bcast_rng``: a numpy Generator seeded from the test's node id, so a
test's random draws are the same on every run and differ between tests.

The assertions of :mod:`bcast.testing` hide their own frames (``__tracebackhide__``),
so a failing assertion shows the user's test and the message, not bcast's source.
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


@pytest.hookimpl(trylast=True)  # after every conftest and plugin had the chance to register its profiles
def pytest_sessionstart(session):
    load_profile_from_environment()


def load_profile_from_environment() -> None:
    """Load the profile ``HYPOTHESIS_PROFILE`` names; a name no one registered is a usage error (one line)."""
    wanted = os.environ.get("HYPOTHESIS_PROFILE")
    if wanted is None:
        return
    try:
        from hypothesis import settings
        from hypothesis.errors import InvalidArgument
    except ImportError:
        raise pytest.UsageError(f"HYPOTHESIS_PROFILE={wanted!r} is set, but hypothesis is not installed "
                                "(pip install hypothesis, or unset it)") from None
    try:
        settings.load_profile(wanted)
    except InvalidArgument:
        known = ", ".join(sorted(getattr(settings, "_profiles", {}))) or "none"
        raise pytest.UsageError(f"HYPOTHESIS_PROFILE={wanted!r} is not a registered hypothesis profile; "
                                f"registered: {known}") from None


@pytest.fixture
def bcast_rng(request):
    """A numpy Generator seeded from the test's node id (deterministic per test)."""
    import numpy as np

    digest = hashlib.sha256(request.node.nodeid.encode()).digest()
    return np.random.default_rng(int.from_bytes(digest[:8], "little"))
