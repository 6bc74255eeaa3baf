"""Registries: the one list of the controllers, tasks, conditions, claims ... (foundation layer).

A registry is an ordered, read-only mapping from a name to an entry that has a
``name`` attribute.  Everything that needs "all of them" (CLI choices, config
validation, reports, tests parametrised over the registry) iterates a registry
instead of writing the names out again, so a new entry is one line where the
registry is built::

    CONTROLLERS = Registry("controller", [standard.SPEC, modified.SPEC, cdrm.SPEC])

Looking up a name that is not registered raises :class:`~bcast.errors.InputError`
naming the choices.
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from typing import Generic, TypeVar

from bcast.errors import InputError

T = TypeVar("T")

__all__ = ["Registry"]


class Registry(Mapping, Generic[T]):
    """Ordered ``{entry.name: entry}``; ``registry[name]`` refuses unknown names with InputError."""

    def __init__(self, kind: str, entries: Iterable[T]):
        self.kind = kind
        self._entries: dict[str, T] = {}
        for entry in entries:
            name = entry.name
            if name in self._entries:
                raise ValueError(f"{kind} {name!r} is registered twice")
            self._entries[name] = entry

    @property
    def names(self) -> tuple[str, ...]:
        """The registered names, in registration order."""
        return tuple(self._entries)

    def __getitem__(self, name: str) -> T:
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            raise InputError(f"unknown {self.kind} {name!r}; choose one of {', '.join(self._entries)}") from None

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name) -> bool:
        return name in self._entries

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self._entries)})"
