"""Issue 27: tasks and schedules a textbook argument settles, decided with certificates, never wrongly.

The kinds (theory/conditions/decide_bench.py: ADVERSARIAL, each truth argued there) at N = 1, 4 and
10; the schedules (SCHEDULES) for C4.  Every decided verdict's certificate checks with the kernel alone.
"""
import copy

import pytest

import bcast
from bcast.kernel import check_bundle
from bcast.theory.conditions import CONDITIONS
from bcast.theory.conditions.decide_bench import (ADVERSARIAL, AT_SCALE, AT_SCALE_NS, AT_SCALE_UNDECIDED, SCHEDULES,
                                                  kind_task)

#: (kind, condition) pairs bcast is known to leave undecided (none today).
UNDECIDED: set = set()


@pytest.mark.parametrize("N", [1, 4, 10])
@pytest.mark.parametrize("kind", ADVERSARIAL, ids=[k.name for k in ADVERSARIAL])
def test_each_adversarial_kind_is_decided_with_a_certificate(kind, N):
    task = kind_task(kind, N)
    for name, truth in zip(("C1", "C3"), kind.truth):
        verdict = CONDITIONS[name].run({"task": task, "box": None})
        expected = "unknown" if (kind.name, name) in UNDECIDED else truth
        assert verdict.verdict == expected, (kind.name, N, name, verdict.detail[:300])
        if verdict.verdict != "unknown":
            assert check_bundle(copy.deepcopy(verdict.certificate))


@pytest.mark.parametrize("N", AT_SCALE_NS)
@pytest.mark.parametrize("kind", AT_SCALE, ids=[k.name for k in AT_SCALE])
def test_each_kind_at_scale_is_decided_by_one_robots_part(kind, N):
    """C3 at N = 10 and 100 written with sums; an undecided pair must stay exactly that (so a fix shows)."""
    verdict = CONDITIONS["C3"].run({"task": kind_task(kind, N), "box": None})
    expected = "unknown" if (kind.name, N) in AT_SCALE_UNDECIDED else kind.truth[1]
    assert verdict.verdict == expected, (kind.name, N, verdict.detail[:300])
    if verdict.verdict != "unknown":
        assert check_bundle(copy.deepcopy(verdict.certificate))


@pytest.mark.parametrize("a, c, truth", SCHEDULES, ids=[a for a, _, _ in SCHEDULES])
def test_each_schedule_family_is_decided_with_a_certificate(a, c, truth):
    verdict = bcast.check_schedule(a, c)
    assert verdict.verdict == truth, [(x.name, x.verdict, x.detail[:120]) for x in verdict.checks]
    assert check_bundle(copy.deepcopy(verdict.certificate))
