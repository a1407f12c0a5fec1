"""A table of names whose values are imported on first use.

The command line, the training variants and the graph featurisers each keep one
:class:`LazyRegistry`: a name maps to the object itself or to a ``"module:attribute"``
string, which :func:`resolve` looks up each time the name is asked for (the module is
imported the first time; later lookups find it in ``sys.modules``, so a patched attribute is
seen). A module can so
name what lives in a module that builds on it (the class-aware variants build on
``train/variants.py``), and ``--help`` imports no more than it shows.

This module imports nothing from the rest of the package.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping
from typing import Any, Generic, TypeVar

T = TypeVar("T")


def resolve(spec: str) -> Any:
    """The object ``spec`` names, ``"package.module:attribute"`` (the module is imported).

    Raises:
        ValueError: when ``spec`` has no ``":"``; ImportError or AttributeError when the
            module or the attribute does not exist.
    """
    module, sep, attr = spec.partition(":")
    if not sep or not module or not attr:
        raise ValueError(f"{spec!r} is not 'module:attribute'")
    return getattr(importlib.import_module(module), attr)


class LazyRegistry(Generic[T]):
    """Names -> values (or ``"module:attribute"`` strings resolved on first use).

    Iteration, :meth:`names` and ``in`` follow the order of registration and never import
    anything; :meth:`get` resolves a string on every call (cheap once imported).

    Args:
        kind: What the values are, for messages (``"training variant"``).
        entries: The built-in entries, in order.
        allow_replace: Whether registering a taken name replaces its value (otherwise it
            raises ``ValueError``).
    """

    def __init__(self, kind: str, entries: Mapping[str, T | str] | None = None,
                 allow_replace: bool = False):
        self.kind = kind
        self.allow_replace = allow_replace
        self._entries: dict[str, T | str] = dict(entries or {})

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(list(self._entries))

    def __len__(self) -> int:
        return len(self._entries)

    def names(self) -> tuple[str, ...]:
        """The registered names, in the order they were registered."""
        return tuple(self._entries)

    def add(self, name: str, value: T | str) -> None:
        """Registers ``value`` (or a ``"module:attribute"`` string) under ``name``.

        Raises:
            ValueError: when ``name`` is taken and the registry does not replace.
        """
        if name in self._entries and not self.allow_replace:
            raise ValueError(f"{self.kind} {name!r} is registered twice")
        self._entries[name] = value

    def register(self, name: str) -> Callable[[T], T]:
        """Decorator form of :meth:`add`; returns the decorated object unchanged."""

        def wrap(value: T) -> T:
            self.add(name, value)
            return value

        return wrap

    def remove(self, name: str) -> None:
        """Forgets ``name`` (nothing happens when it is not registered)."""
        self._entries.pop(name, None)

    def peek(self, name: str) -> T | str:
        """The value of ``name`` as stored: an object or a ``"module:attribute"`` string.

        Raises:
            KeyError: for a name that is not registered.
        """
        return self._entries[name]

    def get(self, name: str) -> T:
        """The value of ``name``, looked up by :func:`resolve` when it is a string.

        Raises:
            KeyError: for a name that is not registered.
        """
        value = self._entries[name]
        return resolve(value) if isinstance(value, str) else value

    def items(self) -> list[tuple[str, T]]:
        """Every ``(name, value)``, resolving them all (imports every module named)."""
        return [(name, self.get(name)) for name in self.names()]


def lazy_exports(package: str, exports: Mapping[str, str]) -> tuple[
        list[str], Callable[[str], Any], Callable[[], list[str]]]:
    """A package's public face, imported on first use (PEP 562 ``__getattr__``).

    A package ``__init__`` names what it offers and the module each name lives in, so that
    ``from cadon_viz.model import DescriptorModel`` works while ``import cadon_viz.model``
    (which importing any of its modules does first) stays free of torch and viser::

        __all__, __getattr__, __dir__ = lazy_exports(__name__, {"DescriptorModel": "infer"})

    Args:
        package: The package's ``__name__``.
        exports: Public name -> the package's module (relative name) that defines it.

    Returns:
        ``(__all__, __getattr__, __dir__)`` for the package's namespace.
    """
    names = sorted(exports)

    def getattr_(name: str) -> Any:
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return resolve(f"{package}.{exports[name]}:{name}")

    def dir_() -> list[str]:
        return names

    return names, getattr_, dir_
