"""bcast.testing: the public assertions and the pytest plugin (issue 11); each assertion can fail."""
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from bcast.sim.controllers import CONTROLLERS
from bcast.testing import (
    assert_ahat_sum_tracks,
    assert_conditions,
    assert_engines_agree,
    assert_saturation_bound,
)
from bcast.testing import plugin


def test_assert_conditions_passes_and_fails_with_a_repro():
    report = assert_conditions("consensus")
    assert report["C4"].verdict == "holds"
    with pytest.raises(AssertionError) as info:
        assert_conditions("consensus", gains="a0=2.1,av=150,ap=1.55,c0=6,cp=0.86")
    assert "C4 fails" in str(info.value) and "repro: import bcast; bcast.check(" in str(info.value)
    assert_conditions("consensus", require=("C2",), allow_unknown=True)


@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("limit", ["elementwise", "euclidean"])
def test_assert_saturation_bound_on_trajectories(limit, backend):
    out = assert_saturation_bound("role-assignment", limit=limit, runs=2, iters=60, backend=backend)
    assert out["checked"] > 0 and 0 < out["largest_margin_used"] <= 1 + 1e-9


def test_assert_saturation_bound_catches_a_missing_limit(monkeypatch):
    from bcast.sim.controllers import base

    monkeypatch.setattr(base, "gamma", lambda d, e: d)  # a planted bug in the numpy backend: gamma does not clip
    with pytest.raises(AssertionError) as info:
        assert_saturation_bound("role-assignment", runs=1, iters=20, backend="numpy")
    assert "exceeds its limit" in str(info.value) and "repro:" in str(info.value)


@settings(max_examples=10)
@given(hnp.arrays(np.float64, (3, 6, 2), elements=st.floats(0, 100)))
def test_assert_saturation_bound_on_drawn_states(states):
    assert_saturation_bound("consensus", states=states)


@pytest.mark.parametrize("controller", CONTROLLERS.names)
def test_assert_engines_agree_for_every_controller(controller):
    assert_engines_agree("role-assignment", controller=controller, runs=2, iters=30, seed=3)


def test_assert_engines_agree_catches_a_planted_difference(monkeypatch):
    from bcast.sim import reference

    real = reference._f
    monkeypatch.setattr(reference, "_f", lambda cfg, J, z: real(cfg, J, z) * (1 + 1e-9))
    with pytest.raises(AssertionError) as info:
        assert_engines_agree("consensus", runs=1, iters=20)
    assert "disagree" in str(info.value) and "repro:" in str(info.value)


def test_assert_ahat_sum_tracks_says_what_follows():
    tracked = assert_ahat_sum_tracks("consensus", runs=2, iters=400)
    assert all(0 < r <= 1 for r in tracked["ratio"])
    assert tracked["sum_a_diverges"] == "holds" and "not a proof" in tracked["conclusion"]
    table1 = assert_ahat_sum_tracks("role-assignment", runs=1, iters=200)
    assert table1["sum_a_diverges"] == "fails" and "C4' fails (a proof)" in table1["conclusion"]


def test_plugin_profiles_and_fixture(bcast_rng):
    from hypothesis import settings as hypothesis_settings

    plugin.register_profiles()
    ci = hypothesis_settings.get_profile("bcast-ci")
    assert ci.derandomize and ci.deadline is None and ci.max_examples == 60
    assert hypothesis_settings.get_profile("bcast-dev").max_examples == 25
    first = bcast_rng.random()
    assert 0 <= first < 1


def test_bcast_rng_is_the_same_on_every_run(bcast_rng, request):
    import hashlib

    digest = hashlib.sha256(request.node.nodeid.encode()).digest()
    expected = np.random.default_rng(int.from_bytes(digest[:8], "little")).random(3)
    np.testing.assert_array_equal(bcast_rng.random(3), expected)


def test_the_plugin_is_installed_as_a_pytest11_entry_point():
    from importlib import metadata

    points = [p for p in metadata.entry_points(group="pytest11") if p.name == "bcast"]
    assert points and points[0].value == "bcast.testing.plugin"


def test_every_c4_sub_check_has_a_breaking_strategy():
    """A new C4 sub-check needs an entry in bcast.testing.strategies.C4_BREAKERS."""
    from bcast.testing.strategies import C4_BREAKERS
    from bcast.theory.conditions import check_c4
    from bcast.theory.gains import CONSENSUS_GAINS, paper_gains

    names = [sub.name for sub in check_c4(paper_gains(**CONSENSUS_GAINS)).checks]
    assert sorted(names) == sorted(C4_BREAKERS)


@pytest.mark.parametrize("sub_check", sorted(__import__("bcast.testing.strategies", fromlist=["C4_BREAKERS"])
                                              .C4_BREAKERS))
@settings(max_examples=8)
@given(data=st.data())
def test_c4_breaking_gains_break_their_sub_check(sub_check, data):
    from bcast.testing.strategies import c4_breaking_gains
    from bcast.theory.conditions import check_c4

    gains = data.draw(c4_breaking_gains(sub_check))
    verdict = check_c4(gains)
    assert verdict.sub(sub_check).verdict == "fails", verdict.sub(sub_check).detail
    assert verdict.verdict == "fails"


@settings(max_examples=10)
@given(data=st.data())
def test_c4_gains_meet_c4(data):
    from bcast.testing.strategies import c4_gains
    from bcast.theory.conditions import check_c4

    assert check_c4(data.draw(c4_gains())).verdict == "holds"


@settings(max_examples=10)
@given(data=st.data())
def test_state_batches_and_perturbations_are_valid(data):
    from bcast.testing.strategies import perturbations, state_batches
    from bcast.theory.tasks import make_task

    task = make_task("consensus")
    x = data.draw(state_batches(task))
    assert x.ndim == 3 and x.shape[1:] == (task.N, task.n) and np.isfinite(x).all()
    law = data.draw(perturbations())
    assert law.sample(np.random.default_rng(0), (2, 3)).shape == (2, 3)


# ---------------------------------------------------------------- the plugin in a user's pytest (issue 20)


def _user_pytest(tmp_path, source: str, **env):
    import os
    import subprocess
    import sys

    (tmp_path / "test_user.py").write_text(source)
    environment = {key: value for key, value in os.environ.items() if key != "HYPOTHESIS_PROFILE"}
    return subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "test_user.py"],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300, env={**environment, **env})


HYPOTHESIS_TEST = """
from hypothesis import given, settings, strategies as st

@given(st.integers())
def test_a(x):
    assert settings().max_examples == 60  # bcast-ci's
"""


def test_an_unknown_hypothesis_profile_stops_the_run(tmp_path):
    done = _user_pytest(tmp_path, HYPOTHESIS_TEST, HYPOTHESIS_PROFILE="bcast-cl")
    assert done.returncode == 4  # pytest's usage error
    message = [line for line in (done.stdout + done.stderr).splitlines() if "HYPOTHESIS_PROFILE" in line]
    assert len(message) == 1 and "'bcast-cl' is not a registered hypothesis profile" in message[0]
    assert "bcast-ci" in message[0] and "bcast-dev" in message[0]
    done = _user_pytest(tmp_path, HYPOTHESIS_TEST, HYPOTHESIS_PROFILE="bcast-ci")
    assert done.returncode == 0, done.stdout


FAILING_USER_TEST = """
from bcast.testing import assert_conditions

def test_my_gains():
    assert_conditions("consensus", "a0=2.1,av=150,ap=1.55,c0=6,cp=0.86")
"""


def test_a_failing_assertion_shows_the_users_test_not_bcasts_source(tmp_path):
    done = _user_pytest(tmp_path, FAILING_USER_TEST)
    assert done.returncode == 1
    out = done.stdout
    assert "assert_conditions(\"consensus\"" in out  # the user's own line
    assert "C4 fails: sum_a_diverges" in out and "repro: import bcast" in out  # the message and its snippet
    assert "bcast/testing/assertions.py" not in out and "def assert_conditions" not in out
    failure = out[out.index("test_my_gains"):out.index("short test summary")]
    assert failure.count("\n") < 20, failure  # was about 40 lines of bcast's source
