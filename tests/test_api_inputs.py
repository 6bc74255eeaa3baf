"""Bad input to the facade (``import bcast``) is an InputError with a one-line message, never a
TypeError/AttributeError/ValueError leaking from inside (the CLI's refusals, from Python)."""
import numpy as np
import pytest

import bcast
from bcast.cli import main
from bcast.theory.perturbations import PERTURBATION_NAMES, as_perturbation, make_perturbation

MODIFIED = {"controller": "modified"}

BAD_CALLS = [
    # c2's integers are validated before any use (the recorded-position size was computed from them)
    ("check", dict(c2={**MODIFIED, "runs": "3"}), "c2: runs must be an integer >= 1"),
    ("check", dict(c2={**MODIFIED, "runs": None}), "c2: runs must be an integer >= 1"),
    ("check", dict(c2={**MODIFIED, "runs": 0}), "c2: runs must be an integer >= 1"),
    ("check", dict(c2={**MODIFIED, "iters": "x"}), "c2: iters must be an integer >= 1"),
    ("check", dict(c2={**MODIFIED, "iters": 0}), "c2: iters must be an integer >= 1"),  # as --iters 0
    ("check", dict(c2={**MODIFIED, "iters": 2.5}), "c2: iters must be an integer >= 1"),
    ("check", dict(c2={**MODIFIED, "seed": -1}), "c2: seed must be an integer >= 0"),
    ("check", dict(c2={**MODIFIED, "seed": True}), "c2: seed must be an integer >= 0"),
    # c2 is a controller name or a mapping
    ("check", dict(c2=5), "c2 must be a controller name or a dict"),
    ("check", dict(c2=["modified"]), "c2 must be a controller name or a dict"),
    ("check", dict(c2={1: 2}), "c2: keywords must be strings"),
    ("check", dict(c2="nope"), "unknown controller 'nope'"),
    # the perturbation: a name or a Perturbation
    ("check", dict(perturbation=5), "perturbation must be one of bernoulli"),
    ("check", dict(perturbation="cauchy"), "unknown perturbation 'cauchy'"),
    ("proofs", dict(perturbation=5), "perturbation must be one of bernoulli"),
    # unknown keywords, as bcast.simulate refuses them
    ("check", dict(e=1), "unknown keyword 'e'; check takes N, n, x0, targets, gains, perturbation, box, c2, budget; "
     "simulation keywords go in c2"),
    ("check", dict(fancy=1), "unknown keyword 'fancy'; check takes N, n, x0, targets, gains, perturbation, box, c2"),
    ("proofs", dict(controller="modified"), "unknown keyword 'controller'; proofs takes N, n, x0, targets, gains, e, "
     "perturbation"),
    ("proofs", dict(fancy=1), "unknown keyword 'fancy'; proofs takes"),
    # proofs' integers
    ("proofs", dict(runs="3"), "runs must be an integer >= 1"),
    ("proofs", dict(iters="x"), "iters must be an integer >= 2"),
    ("proofs", dict(iters=1), "iters must be >= 2"),
    ("proofs", dict(seed="x"), "seed must be an integer >= 0"),
]


@pytest.mark.parametrize("function, keywords, message", BAD_CALLS,
                         ids=[f"{f}-{'-'.join(map(str, k))}-{i}" for i, (f, k, _) in enumerate(BAD_CALLS)])
def test_bad_input_is_an_input_error_with_one_line(function, keywords, message):
    with pytest.raises(bcast.InputError) as info:
        getattr(bcast, function)("consensus", **keywords)
    assert type(info.value) is bcast.InputError
    text = str(info.value)
    assert "\n" not in text and text.startswith(message), text


def test_simulate_refuses_unknown_keywords_in_the_same_words():
    with pytest.raises(bcast.InputError, match=r"^unknown keyword 'fancy'; simulate takes "):
        bcast.simulate("consensus", iters=2, fancy=1)


def test_c2_iters_zero_is_refused_by_the_cli_too(capsys):
    assert main(["check", "--task", "consensus", "--c2-controller", "modified", "--iters", "0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--iters" in err


def test_c2_takes_numpy_integers_and_a_name():
    report = bcast.check("consensus", c2={**MODIFIED, "runs": np.int64(1), "iters": np.int32(4), "seed": np.uint8(0)})
    assert report["C2"].verdict in ("holds", "fails", "unknown")
    assert bcast.check("consensus", c2="modified")["C2"].verdict in ("holds", "fails", "unknown")


@pytest.mark.parametrize("name", PERTURBATION_NAMES)
def test_as_perturbation_takes_a_name_or_a_perturbation(name):
    law = make_perturbation(name)
    assert as_perturbation(law) is law
    assert as_perturbation(name).name == name


def test_no_perturbation_is_the_default_one():
    """None means "not given" everywhere: eq. (9)'s Bernoulli, from its one declaration."""
    from bcast.theory.perturbations import DEFAULT_PERTURBATION

    assert as_perturbation(None).name == DEFAULT_PERTURBATION == "bernoulli"
    assert bcast.check("consensus", perturbation=None).perturbation.name == DEFAULT_PERTURBATION


@pytest.mark.parametrize("value", [5, 1.5, object(), ["bernoulli"]])
def test_as_perturbation_refuses_anything_else_naming_the_laws(value):
    with pytest.raises(bcast.InputError) as info:
        as_perturbation(value)
    assert all(name in str(info.value) for name in PERTURBATION_NAMES) and "\n" not in str(info.value)
