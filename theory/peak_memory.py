"""A command's own peak resident memory, measured in a fresh process.

Linux's ``ru_maxrss`` of a forked child starts at its parent's resident size at the fork and
survives ``exec``, so a command started from a large process (``bcast bench`` after its
simulations, a pytest session) reports at least that process's size.  :func:`run_own_peak` starts
the command from a small launcher (a fresh interpreter without ``site``, about 10 MiB), whose
child's peak is then the command's own, above the launcher's size at most.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile

__all__ = ["run_own_peak"]

#: The launcher: forks, execs the command, waits for it and writes its ru_maxrss (KiB) to argv[1].
_LAUNCHER = """import os, sys
pid = os.fork()
if pid == 0:
    os.execvp(sys.argv[2], sys.argv[2:])
_, status, usage = os.wait4(pid, 0)
with open(sys.argv[1], "w") as out:
    out.write(str(usage.ru_maxrss))
sys.exit(os.waitstatus_to_exitcode(status))
"""


def run_own_peak(command: list, **popen) -> tuple[int, float]:
    """Run ``command`` (``subprocess.run``'s keywords in ``popen``) and return its exit code and its own
    peak resident memory in MiB (the launcher's, about 10 MiB, is a floor)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "maxrss")
        done = subprocess.run([sys.executable, "-S", "-c", _LAUNCHER, path, *command], **popen)
        with open(path) as handle:
            return done.returncode, int(handle.read()) / 1024
