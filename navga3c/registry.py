"""Named parts that a user can add to with one call: simulator backends (:mod:`navga3c.envs.fleets`) and
agent transports (:mod:`navga3c.ga3c.launch`).

An entry is the object itself or a ``"module:attribute"`` reference, imported the first time the entry is
used, so that a part needing heavy imports (rospy, Ray) costs nothing to those who never use it.
"""

from __future__ import annotations

import importlib
from typing import Generic, TypeVar

T = TypeVar("T")


class Registry(Generic[T]):
    """The entries of one kind (``kind`` names it in errors)."""

    def __init__(self, kind: str, entries: dict[str, T | str] | None = None) -> None:
        self.kind = kind
        self._entries: dict[str, T | str] = dict(entries or {})

    def register(self, name: str, entry: T | str) -> None:
        """Make ``name`` an entry: the object, or ``"module:attribute"`` imported when it is first used."""
        if isinstance(entry, str) and ":" not in entry:
            raise ValueError(f"{self.kind} {name!r}: a reference is 'module:attribute', got {entry!r}")
        self._entries[name] = entry

    def unregister(self, name: str) -> None:
        self._entries.pop(name, None)

    def names(self) -> list[str]:
        return list(self._entries)

    def get(self, name: str) -> T:
        """The entry ``name``, imported if it was registered by reference."""
        try:
            entry = self._entries[name]
        except KeyError:
            raise ValueError(f"unknown {self.kind} {name!r}: choose one of {', '.join(self._entries)}") from None
        if isinstance(entry, str):
            module, _, attribute = entry.partition(":")
            loaded: T = getattr(importlib.import_module(module), attribute)
            self._entries[name] = entry = loaded
        return entry
