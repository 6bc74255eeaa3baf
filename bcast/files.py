"""Output directories: checked before computing, published together (foundation layer).

Every command that writes files (``simulate --out``, ``repro --out``, ``sweep
--out``, ...) goes through this module, so they all refuse the same bad
destinations with the same one-line :class:`~bcast.errors.InputError` and
publish the same way:

1. :func:`check_out_dir` runs before any computation.  It refuses a path that
   exists and is not a directory, a dangling symlink, a parent chain that is not
   made of directories, an unwritable directory, and a directory in which one of
   the files to be written exists as something other than a regular file.  Write
   permission is not taken from ``os.access`` alone (it says yes to root on a
   read-only file system or in ``/proc``): the directory that would receive the
   files is probed by creating and removing an empty private directory in it.
2. :class:`StagedOutput` writes every file into a private staging directory
   beside the destination (same file system), then publishes them: a new
   destination directory is created by one ``os.rename`` of the staging
   directory (all files appear at once); into an existing directory each file
   is moved by ``os.replace``, in the order given (the caller puts its index
   file, e.g. ``report.md``, last), after re-checking every destination.  A
   failure or Ctrl-C before publishing leaves the destination untouched.
3. Staging directories of runs that were killed (their process no longer
   exists) are removed at the next :class:`StagedOutput` for the same place.

Nothing here imports from the packages above the foundation layer.
"""
from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Iterable

from bcast.errors import InputError

__all__ = ["check_out_dir", "StagedOutput", "atomic_write"]

_STAGING = ".{name}.bcast-staging-"
_STAGING_PID = re.compile(r"\.bcast-staging-(\d+)-")


def check_out_dir(path, files: Iterable[str] = (), *, option: str = "--out") -> str:
    """The absolute path of a usable output directory for ``files``; InputError otherwise.

    Nothing is created.  ``files`` are the names the command will write there.
    """
    if not isinstance(path, (str, os.PathLike)) or not str(os.fspath(path)).strip():
        raise InputError(f"{option} must be a directory path, got {path!r}")
    shown = os.fspath(path)
    target = os.path.abspath(shown)
    if os.path.islink(target) and not os.path.exists(target):
        raise InputError(f"{option} {shown!r} is a symlink to a missing place ({os.readlink(target)!r})")
    if os.path.exists(target):
        if not os.path.isdir(target):
            raise InputError(f"{option} {shown!r} exists and is not a directory")
        if not os.access(target, os.W_OK | os.X_OK):
            raise InputError(f"{option} {shown!r} is not writable")
        _probe(target, f"{option} {shown!r} is not writable")
        for name in files:
            inside = os.path.join(target, name)
            if os.path.islink(inside) and not os.path.exists(inside):
                raise InputError(f"{option} {shown!r}: {name} is a dangling symlink; remove it")
            if os.path.lexists(inside) and not os.path.isfile(inside):
                raise InputError(f"{option} {shown!r}: {name} exists and is not a regular file; remove it")
        return target
    probe = os.path.dirname(target)
    while not os.path.lexists(probe):
        probe = os.path.dirname(probe)
    if os.path.islink(probe) and not os.path.exists(probe):
        raise InputError(f"{option} {shown!r}: {probe!r} is a dangling symlink")
    if not os.path.isdir(probe):
        raise InputError(f"cannot create {option} directory {shown!r}: {probe!r} is not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"cannot create {option} directory {shown!r}: {probe!r} is not writable")
    _probe(probe, f"cannot create {option} directory {shown!r}: {probe!r} is not writable")
    return target


def _probe(directory: str, refusal: str) -> None:
    """InputError(``refusal``: the reason) unless an entry can really be created in ``directory``.

    Creates and removes an empty private directory (what :class:`StagedOutput` does first),
    so a read-only file system, ``/proc`` or a full quota is refused before any computing.
    """
    try:
        made = tempfile.mkdtemp(prefix=".bcast-probe-", dir=directory)
    except OSError as exc:
        raise InputError(f"{refusal}: creating an entry there fails ({exc.strerror or exc})") from None
    try:
        os.rmdir(made)
    except OSError:
        pass


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def remove_stale_staging(parent: str, name: str) -> list[str]:
    """Remove staging directories for ``parent/name`` whose process is gone; returns them."""
    prefix = _STAGING.format(name=name)
    removed = []
    try:
        entries = os.listdir(parent)
    except OSError:
        return removed
    for entry in entries:
        if not entry.startswith(prefix):
            continue
        match = _STAGING_PID.search(entry)
        if match and int(match.group(1)) != os.getpid() and not _process_alive(int(match.group(1))):
            shutil.rmtree(os.path.join(parent, entry), ignore_errors=True)
            removed.append(entry)
    return removed


class StagedOutput:
    """``with StagedOutput(out, files) as staging:`` write ``files`` into ``staging``; published on success.

    ``files`` lists every name that will be written, in publishing order (the last
    one is moved last).  Writing a file not listed raises on publish.  On an
    exception inside the block the staging directory is removed and ``out`` is
    left as it was.
    """

    def __init__(self, out, files: Iterable[str], *, option: str = "--out"):
        self.files = list(files)
        self.option = option
        self.target = check_out_dir(out, self.files, option=option)
        self.staging: str | None = None

    def __enter__(self) -> str:
        parent, name = os.path.split(self.target)
        os.makedirs(parent, exist_ok=True)
        remove_stale_staging(parent, name)
        self.staging = tempfile.mkdtemp(prefix=f"{_STAGING.format(name=name)}{os.getpid()}-", dir=parent)
        return self.staging

    def __exit__(self, kind, exc, tb):
        try:
            if kind is None:
                self.publish()
        finally:
            if self.staging is not None and os.path.isdir(self.staging):
                shutil.rmtree(self.staging, ignore_errors=True)
        return False

    def publish(self) -> None:
        written = set(os.listdir(self.staging))
        unexpected = written - set(self.files)
        if unexpected:  # a programming error: the destination check did not cover these
            raise RuntimeError(f"files written but not declared: {sorted(unexpected)}")
        if not os.path.lexists(self.target):
            _fix_permissions(self.staging, directory=True)
            os.rename(self.staging, self.target)  # every file appears at once
            self.staging = None
            return
        check_out_dir(self.target, self.files, option=self.option)  # still usable after the computation
        for name in self.files:
            if name in written:
                os.replace(os.path.join(self.staging, name), os.path.join(self.target, name))


def _fix_permissions(path: str, *, directory: bool) -> None:
    """mkdtemp/mkstemp create 0700/0600; give published outputs the user's usual permissions."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(path, (0o777 if directory else 0o666) & ~umask)


def atomic_write(path: str, write) -> None:
    """Write one file atomically: ``write(binary_handle)`` into a temporary sibling, then ``os.replace``."""
    directory = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=os.path.basename(path))
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
        _fix_permissions(tmp, directory=False)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
