"""JSON Schemas (draft 2020-12) of every ``--json`` output and of ``tables.json``.

``validator(name)`` gives a ``jsonschema`` validator for ``<name>.schema.json``
(``check``, ``simulate``, ``proofs``, ...), with the schemas' cross-references
(``verdict.schema.json``) resolved.  ``jsonschema`` is needed only here
(``pip install 'bcast[test]'``).
"""
from __future__ import annotations

import json
from importlib import resources

__all__ = ["names", "load", "validator"]


def names() -> list[str]:
    """The shipped schemas: ``check``, ``proofs``, ``simulate``, ``verdict``, ..."""
    return sorted(p.name.removesuffix(".schema.json") for p in resources.files(__package__).iterdir()
                  if p.name.endswith(".schema.json"))


def load(name: str) -> dict:
    """The schema ``<name>.schema.json`` as a dict."""
    return json.loads(resources.files(__package__).joinpath(f"{name}.schema.json").read_text(encoding="utf-8"))


def validator(name: str):
    """A Draft 2020-12 validator for ``name``, resolving references to the other shipped schemas."""
    from jsonschema import Draft202012Validator
    from referencing import Registry, Resource

    registry = Registry()
    for other in names():
        schema = load(other)
        resource = Resource.from_contents(schema)
        registry = registry.with_resources([(schema["$id"], resource), (f"{other}.schema.json", resource)])
    return Draft202012Validator(load(name), registry=registry)
