"""A command's own peak memory, not its parent's (the bench's (g) and (p) rows measure it)."""
import resource
import sys

from bcast.theory.peak_memory import run_own_peak

ALLOCATE = "b = bytearray({mib} * 2**20)\nfor i in range(0, len(b), 4096): b[i] = 1"


def test_a_small_command_of_a_large_parent_reports_its_own_peak():
    parent = bytearray(400 * 2**20)
    for i in range(0, len(parent), 4096):  # resident, not only reserved
        parent[i] = 1
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024 > 400
    code, peak = run_own_peak([sys.executable, "-c", "pass"])
    assert code == 0 and peak < 100, peak  # a plain ru_maxrss of the child would be above 400
    code, peak = run_own_peak([sys.executable, "-c", ALLOCATE.format(mib=150)])
    assert code == 0 and 150 <= peak < 250, peak
    del parent


def test_the_exit_code_is_the_commands():
    assert run_own_peak([sys.executable, "-c", "import sys; sys.exit(3)"])[0] == 3
