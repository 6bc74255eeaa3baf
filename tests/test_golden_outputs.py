"""Fixed-seed JSON outputs do not change unnoticed (scripts/snapshot_outputs.py, tests/golden/).

A change that alters an output on purpose re-records the snapshots
(``python scripts/snapshot_outputs.py record tests/golden``) and says why in its commit.
"""
import importlib.util
import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location("snapshot_outputs", ROOT / "scripts" / "snapshot_outputs.py")
snapshot = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(snapshot)

CHEAP = [name for name, (_, cheap) in snapshot.CASES.items() if cheap]


@pytest.mark.parametrize("name", CHEAP)
def test_output_matches_its_snapshot(name):
    recorded = json.loads((ROOT / "tests" / "golden" / f"{name}.json").read_text())
    now = json.loads(json.dumps(snapshot.run_case(snapshot.CASES[name][0])))
    differences = snapshot.differences(recorded, now)
    assert not differences, f"{name} changed:\n" + "\n".join(differences[:20])
