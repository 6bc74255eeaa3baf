"""Generated modules (content-addressed files numba caches by): :func:`load_generated`."""
from __future__ import annotations

def generated_dir() -> str:
    """Where the generated numba modules live (numba caches a function only when its source is a file):
    ``$NUMBA_CACHE_DIR/bcast-generated`` when that is set (so an empty numba cache is a cold start for
    these too), else ``$XDG_CACHE_HOME/bcast/generated`` (default ``~/.cache``)."""
    import os

    override = os.environ.get("NUMBA_CACHE_DIR", "")
    if override:
        return os.path.join(override, "bcast-generated")
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(root, "bcast", "generated")


_GENERATED: dict = {}


def _generated_name(source: str, stem: str) -> str:
    import hashlib

    return f"{stem}_{hashlib.sha256(source.encode()).hexdigest()[:24]}"


def generated_loaded(source: str, stem: str = "bcast_cost") -> bool:
    """Whether this process has imported the module of ``source`` (:func:`load_generated`)."""
    return _generated_name(source, stem) in _GENERATED


def load_generated(source: str, stem: str = "bcast_cost"):
    """The module of ``source``, written once (content-addressed: ``<stem>_<sha256>.py`` in
    :func:`generated_dir`, else the temporary directory when that is not writable; atomically) and
    imported from that file, so numba caches its functions (``cache=True``); one import per process."""
    import importlib.util
    import os
    import sys
    import tempfile

    name = _generated_name(source, stem)
    if name in _GENERATED:
        return _GENERATED[name]
    for directory in (generated_dir(), os.path.join(tempfile.gettempdir(), f"bcast-generated-{os.getuid()}")):
        path = os.path.join(directory, name + ".py")
        try:
            with open(path, encoding="utf-8") as handle:
                if handle.read() == source:
                    break
        except OSError:
            pass
        try:  # written whole or not at all: another process may be importing it
            os.makedirs(directory, exist_ok=True)
            handle, staging = tempfile.mkstemp(dir=directory, suffix=".tmp")
            with os.fdopen(handle, "w", encoding="utf-8") as stream:
                stream.write(source)
            os.replace(staging, path)
            break
        except OSError:  # not writable here (a read-only home): the next place
            continue
    else:
        raise OSError(f"no writable directory for the generated module {name}")
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # numba's cache rebuilds a function's environment by importing its module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise
    _GENERATED[name] = module
    return module
