"""The registry of Theorem 1's conditions: each spec's ``needs`` is its check's signature; check_all follows it."""
import inspect

import pytest

from bcast.errors import InputError
from bcast.theory.conditions import CONDITIONS, INPUTS, Condition, check_all
from bcast.theory.gains import parse_gains
from bcast.theory.perturbations import make_perturbation
from bcast.theory.tasks import task_from_expression
from bcast.theory.verdicts import Verdict


@pytest.mark.parametrize("name", CONDITIONS.names)
def test_needs_match_the_check_signature(name):
    condition = CONDITIONS[name]
    assert isinstance(condition, Condition) and condition.name == name and condition.title
    parameters = inspect.signature(condition.check).parameters
    assert tuple(parameters) == condition.needs
    assert set(condition.needs) <= set(INPUTS)
    assert all(p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) for p in parameters.values())


@pytest.mark.parametrize("name", CONDITIONS.names)
def test_run_passes_only_what_the_check_needs(name):
    condition = CONDITIONS[name]
    seen = {}

    def spy(**kwargs):
        seen.update(kwargs)
        return Verdict(name, "unknown", "spy", "spy")

    spied = Condition(condition.name, condition.title, condition.needs, spy)
    inputs = {key: object() for key in INPUTS}
    assert spied.run(inputs).name == name
    assert seen == {key: inputs[key] for key in condition.needs}


def test_check_all_keys_are_the_registry_names_in_order():
    task = task_from_expression("(x_1_1 - 1)**2", N=1, n=1)
    results = check_all(task, parse_gains("a0=1,av=0,ap=1,c0=1,cp=0.2"), make_perturbation("bernoulli"))
    assert tuple(results) == CONDITIONS.names
    for name, verdict in results.items():
        assert isinstance(verdict, Verdict) and verdict.name == name


def test_unknown_inputs_and_names_are_refused():
    with pytest.raises(ValueError):
        Condition("C9", "nothing", ("weather",), lambda weather: None)
    with pytest.raises(InputError):
        CONDITIONS["C9"]
