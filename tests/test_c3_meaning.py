"""What "C3 holds" promises (stated in bcast check --help, the README and the docs' conditions page), pinned case by case."""
import subprocess
import sys

import pytest

from bcast.kernel import check_bundle
from bcast.theory.conditions import CONDITIONS
from bcast.theory.conditions.c3 import MEANING
from bcast.theory.tasks import task_from_expression


def _c3(text, n=1, targets=None):
    return CONDITIONS["C3"].run({"task": task_from_expression(text, N=1, n=n, targets=targets), "box": None})


def test_the_meaning_is_in_the_help_and_the_readme():
    done = subprocess.run([sys.executable, "-m", "bcast", "check", "--help"], capture_output=True, text=True)
    assert done.returncode == 0
    assert "what 'C3 holds' promises" in done.stdout and "strict local minimiser alone is not enough" in " ".join(
        done.stdout.split())
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    # one source (theory/conditions/c3.py's MEANING): the README states it word for word, the docs' conditions
    # page takes it from the spec (docs/_ext/bcast_docs.py)
    assert " ".join(MEANING.split()) in " ".join((root / "README.md").read_text().split())
    assert "spec.meaning" in (root / "docs" / "_ext" / "bcast_docs.py").read_text()


@pytest.mark.parametrize("text", ["x_1_1**3 - 3*x_1_1", "x_1_1**4 - 8*x_1_1**2 - x_1_1**5 / 100"])
def test_a_strict_local_minimiser_of_a_j_unbounded_below_is_not_enough(text):
    verdict = _c3(text)  # x = 1 (resp. x ~ 2) is a strict local minimiser, but J -> -oo
    assert verdict.verdict == "fails"
    assert ("minimiser_global", "fails") in {(c.part, c.verdict) for c in check_bundle(verdict.certificate)}


def test_an_infimum_not_attained_fails():
    verdict = _c3("exp(-x_1_1**2)")
    assert verdict.verdict == "fails"


def test_several_global_minimisers_each_stable_hold():
    verdict = _c3("x_1_1**4 - 8*x_1_1**2")  # x = -2 and x = 2, J'' = 32 at both
    assert verdict.verdict == "holds"
    parts = {(c.part, c.verdict) for c in check_bundle(verdict.certificate)}
    assert ("each_minimiser_stable", "holds") in parts


def test_a_circle_of_global_minimisers_fails():
    verdict = _c3("(norm2(x_1 - p_1) - 4)**2", n=2, targets=[[1.0, 2.0]])
    assert verdict.verdict == "fails"
    assert ("each_minimiser_stable", "fails") in {(c.part, c.verdict) for c in check_bundle(verdict.certificate)}
