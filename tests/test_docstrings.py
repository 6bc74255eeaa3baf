"""Every public name has a numpydoc docstring (issue 29): numpydoc's own validator decides.

The names: ``bcast.__all__``, ``bcast.testing.__all__``, and the public methods and properties of
the classes among them (the result objects: reports, ``SimulationResult``, ``SweepResult``,
``DesignResult``, ``Verdict``, the gain schedules), inherited ones included, as the API reference
shows them.

The checks are all of numpydoc's (``numpydoc.validate.ERROR_MSGS``) but :data:`NOT_REQUIRED`:
a summary line, parameters documented exactly as the signature has them (names, types,
descriptions), a Returns section where something is returned, the formatting rules. Left out, with
why: an extended summary (ES01; a one-line summary with its parameters is complete for many
names), See Also (SA01) and Examples (EX01), since the examples live in the tutorials, which run in
CI (scripts/readme_examples.py).
"""
import inspect

import pytest

numpydoc_validate = pytest.importorskip("numpydoc.validate")

import bcast  # noqa: E402
import bcast.testing  # noqa: E402

#: numpydoc checks that bcast does not require, with the reason in the module docstring.
NOT_REQUIRED = {"ES01", "SA01", "EX01"}
#: Members that come from Python itself (tuple's count/index, Exception's with_traceback, ...).
BUILTIN_OWNERS = (object, tuple, dict, BaseException)


def _where(obj) -> str:
    """The importable name numpydoc can load ``obj`` by."""
    return f"{obj.__module__}.{obj.__qualname__}"


def public_objects():
    """[(the name users see, the importable name)] of every public name and public member."""
    found = []
    names = [(f"bcast.{name}", getattr(bcast, name)) for name in bcast.__all__ if name != "__version__"]
    names += [(f"bcast.testing.{name}", getattr(bcast.testing, name)) for name in bcast.testing.__all__]
    for shown, obj in names:
        if not (inspect.isclass(obj) or inspect.isfunction(obj)):
            continue  # data (bcast.NEVER): documented in its module, validated by no docstring of its own
        found.append((shown, _where(obj)))
        if inspect.isclass(obj):
            for member in _members(obj):
                found.append((f"{shown}.{member}", f"{_where(obj)}.{member}"))
    return found


def _members(cls):
    """Public methods and properties of ``cls`` defined by bcast (its own or inherited), NamedTuple fields left out."""
    fields = set(getattr(cls, "_fields", ()))
    members = []
    for name in dir(cls):
        if name.startswith("_") or name in fields:
            continue
        owner = next(klass for klass in cls.__mro__ if name in vars(klass))
        if owner in BUILTIN_OWNERS or owner.__module__.startswith(("typing", "collections")):
            continue
        value = vars(owner)[name]
        if isinstance(value, (property, classmethod, staticmethod)) or inspect.isfunction(value):
            members.append(name)
    return members


def problems(importable: str) -> list[str]:
    result = numpydoc_validate.validate(importable)
    return [f"{code}: {message}" for code, message in result["errors"] if code not in NOT_REQUIRED]


def test_the_checked_names_cover_the_public_api():
    shown = {name for name, _ in public_objects()}
    assert {"bcast.check", "bcast.ConditionReport.require", "bcast.SimulationResult.plot", "bcast.SweepResult.plot",
            "bcast.DesignResult.plot", "bcast.Verdict.to_dict", "bcast.testing.assert_conditions"} <= shown
    assert not any(name.endswith((".count", ".index", ".with_traceback")) for name in shown)


@pytest.mark.parametrize("shown, importable", public_objects(), ids=[name for name, _ in public_objects()])
def test_public_name_has_a_numpydoc_docstring(shown, importable):
    found = problems(importable)
    assert not found, f"{shown} ({importable}):\n  " + "\n  ".join(found)


def test_the_validator_fails_a_docstring_that_is_not_numpydoc(tmp_path, monkeypatch):
    """The check can fail: a function whose docstring leaves out a parameter and its return is caught."""
    (tmp_path / "badly_documented.py").write_text(
        'def scaled(a, factor):\n    """scale a"""\n    return a * factor\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    codes = {line.split(":")[0] for line in problems("badly_documented.scaled")}
    assert {"PR01", "RT01", "SS03"} <= codes
