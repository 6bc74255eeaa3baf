"""The proof's claims for every law of beta (bcast.kernel.rules_claims_laws): each failure the search
witnesses is certified by the kernel, and tampered certificates are rejected."""
import copy

import pytest

import bcast
from bcast.kernel import Rejected, check_bundle
from bcast.proofs_checks import claim_certificates

#: The issue's command: eq. (13) under segmented-uniform beta (defined for |beta_ij| = 1 only).
PAPER_GAINS = "a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16"


def _proofs(task, law, **keywords):
    return bcast.proofs(task, perturbation=law, **{"runs": 2, "iters": 400, **keywords})


@pytest.fixture(scope="module")
def uniform():
    return _proofs("consensus", "uniform").to_dict()["claims"]


@pytest.fixture(scope="module")
def segmented():
    return bcast.proofs("consensus", gains=PAPER_GAINS, e=1, perturbation="segmented-uniform").to_dict()["claims"]


def test_eq13_under_segmented_uniform_fails_again_with_a_certificate(segmented):
    verdict = segmented["eq13"]
    assert verdict["verdict"] == "fails"
    assert verdict["method"].startswith("kernel: claim.eq13-element")
    assert {(c.part, c.verdict) for c in check_bundle(verdict["certificate"])} == {("eq13", "fails")}
    for name in ("eq15", "eq16", "ahat_bounds"):
        assert segmented[name]["verdict"] == "fails", name
    assert all(f.ok for f in bcast.verify({"claims": segmented}))


LAWS = ("bernoulli", "segmented-uniform", "uniform", "normal")
TASKS = ("consensus", "formation", "role-assignment", "role-assignment-as-printed")


@pytest.mark.parametrize("law", LAWS)
@pytest.mark.parametrize("task", TASKS)
def test_every_failure_the_search_witnesses_is_certified(task, law, monkeypatch):
    searched = {}
    certify = claim_certificates.certify

    def recording(verdict, evidence):
        searched[verdict.name] = verdict
        return certify(verdict, evidence)

    monkeypatch.setattr(claim_certificates, "certify", recording)
    report = _proofs(task, law)
    for name, found in searched.items():
        final = report[name]
        assert final.verdict == found.verdict, (task, law, name, final.detail[:300])
        for check in found.checks:
            if check.verdict in ("holds", "fails"):
                assert final.sub(check.name).verdict == check.verdict, (task, law, name, check.name)
    assert all(f.ok for f in bcast.verify(report.to_dict()))


def _tampered(verdict, change):
    bundle = copy.deepcopy(verdict["certificate"])
    change(bundle["proofs"][0]["data"], bundle)
    return bundle


def _unit_beta(data, bundle):
    data["beta"] = ["1" if not v.startswith("-") else "-1" for v in data["beta"]]


@pytest.mark.parametrize("name", ["eq13", "eq15", "eq16"])
def test_a_pointwise_failure_needs_beta_away_from_one(uniform, name):
    """With |beta_ij| = 1 the printed identities hold (the case proofs): the element no longer differs."""
    assert check_bundle(uniform[name]["certificate"])
    with pytest.raises(Rejected):
        check_bundle(_tampered(uniform[name], _unit_beta))
    with pytest.raises(Rejected, match="element"):
        check_bundle(_tampered(uniform[name], lambda data, bundle: data.update(element="x_9_1")))


def test_the_otherwise_branch_needs_a_small_delta_j(uniform):
    def far(data, bundle):
        data["x"] = [str(10 * int(float(v)) + 1000) for v in data["x"]]

    assert check_bundle(uniform["ahat_bounds"]["certificate"])
    with pytest.raises(Rejected, match="c e / a"):
        check_bundle(_tampered(uniform["ahat_bounds"], far))


@pytest.mark.parametrize("change, match", [
    (lambda data, bundle: bundle.update(perturbation={"law": "segmented-uniform", "a": "0.5", "b": "1.5"}),
     "density"),
    (lambda data, bundle: data["centre"].__setitem__(0, "1/2"), "hold 0"),
    (lambda data, bundle: data.update(half="2"), "support"),
    (lambda data, bundle: data.update(c0="0"), "> 0"),
])
def test_a_mean_that_does_not_exist_needs_a_density_at_zero_and_a_box_around_it(uniform, change, match):
    assert uniform["eq3A"]["verdict"] == "fails"
    assert check_bundle(uniform["eq3A"]["certificate"])
    with pytest.raises(Rejected, match=match):
        check_bundle(_tampered(uniform["eq3A"], change))
