"""``bcast proofs``: JSON shape, table, exit codes, and witnesses that reproduce."""
import json
import math

import numpy as np
import pytest

from bcast.cli import main
from bcast.proofs_checks.claims import CLAIMS
from bcast.theory.gains import paper_gains
from bcast.theory.tasks import make_task

CONSENSUS = ["--task", "consensus", "--gains", "a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16", "--e", "1"]
TABLE1 = ["--task", "role-assignment", "--gains", "a0=2.1,av=150,ap=1.55,c0=6,cp=0.86", "--e", "0.5"]


def _reject_constant(name):
    raise AssertionError(f"non-standard JSON constant {name}")


def _run_json(capsys, args):
    code = main(["proofs", *args, "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert err == ""
    return json.loads(out, parse_constant=_reject_constant)


def test_json_shape(capsys):
    doc = _run_json(capsys, [*CONSENSUS, "--runs", "1", "--iters", "60"])
    assert list(doc) == ["claims"]
    assert list(doc["claims"]) == list(CLAIMS.names)
    layout = {"name", "verdict", "method", "detail", "statement", "checks", "witness", "corrected", "data", "certificate"}
    for name, claim in doc["claims"].items():
        assert set(claim) == layout, name  # Verdict.to_dict(), the one result type
        assert claim["name"] == name
        assert claim["statement"] == CLAIMS[name].statement
        assert claim["verdict"] in ("holds", "fails", "unknown"), name
        assert isinstance(claim["detail"], str) and claim["detail"], name
        assert claim["witness"] is None or isinstance(claim["witness"], dict), name
        assert claim["corrected"] is None or isinstance(claim["corrected"], dict), name
        if claim["corrected"] is not None:
            assert set(claim["corrected"]) == layout
            assert claim["corrected"]["verdict"] in ("holds", "fails", "unknown")
            assert claim["corrected"]["statement"]
        for sub in claim["checks"]:
            assert set(sub) == layout and sub["verdict"] in ("holds", "fails", "unknown"), name
        if claim["verdict"] == "fails":
            assert claim["witness"] is not None, name


def test_same_seed_same_output(capsys):
    args = [*CONSENSUS, "--runs", "1", "--iters", "40", "--seed", "7"]
    assert _run_json(capsys, args) == _run_json(capsys, args)


def test_table_lists_every_claim(capsys):
    code = main(["proofs", *TABLE1, "--runs", "1", "--iters", "20"])
    out, err = capsys.readouterr()
    assert code == 0 and err == ""
    for name in CLAIMS.names:
        assert f"\n{name} " in out


@pytest.mark.parametrize(
    "args",
    [
        [*CONSENSUS[:-1], "0"],
        [*CONSENSUS[:-1], "nan"],
        [*CONSENSUS[:-1], "-1"],
        ["--task", "consensus", "--gains", "a0=-2.2,av=450,ap=0.95,c0=0.26,cp=0.16", "--e", "1"],
        ["--task", "consensus", "--gains", "a0=2.2,ax=450", "--e", "1"],
        ["--task-expr", "x_1_1**2 + (", "--gains", "a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16", "--e", "1"],
        ["--task-expr", "__import__('os')", "--gains", "a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16", "--e", "1"],
        [*CONSENSUS, "--perturbation", "cauchy"],
        [*CONSENSUS, "--runs", "0"],
        [*CONSENSUS, "--iters", "1"],
        [*CONSENSUS, "--controller", "standard"],
        ["--gains", "a0=2.2,av=450,ap=0.95,c0=0.26,cp=0.16", "--e", "1"],
    ],
)
def test_bad_input_exit_2_one_line(capsys, args):
    code = main(["proofs", *args, "--json"])
    out, err = capsys.readouterr()
    assert code == 2
    assert out == ""
    assert err.startswith("bcast: error: ") and err.count("\n") == 1


def test_consensus_eq18_witness_reproduces(capsys):
    doc = _run_json(capsys, [*CONSENSUS, "--runs", "1", "--iters", "40"])
    claim = doc["claims"]["eq18"]
    if claim["verdict"] != "fails":
        pytest.fail(f"expected a violation of the printed eq. (18) on consensus (N = 6): {claim['detail']}")
    w = claim["witness"]
    task = make_task("consensus")
    gains = paper_gains(2.2, 450, 0.95, 0.26, 0.16)
    x, beta, k = np.array(w["x(2k)"]), np.array(w["beta(2k)"]), w["k"]
    c = float(gains.c(k))
    lhs = abs(float(task.cost(x + c * beta) - task.cost(x)))
    n = 2
    rhs = c * n * w["delta_0"] + 0.5 * c * c * n * n * w["omega_0"] ** 2
    assert w["omega_0"] == pytest.approx(2.0 * math.sqrt(12))  # Frobenius norm of 2I on R^12
    assert lhs == pytest.approx(w["lhs_abs_Delta_J"], rel=1e-12)
    assert lhs > rhs == pytest.approx(w["rhs_printed"], rel=1e-12)
    # delta_0 bounds ||grad J(x(2k))||_inf at the witness step, as eq. (17) requires.
    assert np.abs(2.0 * (x - task.targets)).max() <= w["delta_0"]


@pytest.mark.slow
@pytest.mark.parametrize("args", [TABLE1, CONSENSUS])
def test_paper_setups_full(capsys, args):
    doc = _run_json(capsys, [*args, "--runs", "4", "--iters", "2000"])
    claims = doc["claims"]
    for name in ("eq13", "eq14", "eq15", "eq16", "saturation_bound"):
        assert claims[name]["verdict"] == "holds", name  # Bernoulli: exhaustive proofs
    assert claims["ahat_bounds"]["corrected"]["verdict"] == "holds"
    if args is TABLE1:
        # Existential claim with a divergent Bernoulli realisation re-verified in interval arithmetic.
        assert claims["instability"]["verdict"] == "holds"
    else:
        assert claims["instability"]["verdict"] == "unknown"  # consensus: neither controller diverges
