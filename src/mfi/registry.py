"""One way to find a part by name: controllers, compiled laws, kinematics families, sensors,
estimators and disturbances each have a :class:`Registry`.

A registry maps a name to an entry: any value (a builder, a class, a
:class:`~mfi.kinematics.family.Family`) with a one-line summary.  It gives every entry a code,
its position in the order of registration, so that compiled kernels can dispatch on an integer
(:func:`mfi.dispatch.compiled_dispatch`) and no code is picked by hand; a name registered twice
is refused, so two entries cannot share a name or a code.  The command-line help
(:meth:`Registry.help`) and the tables of the docs (:meth:`Registry.table`) are generated from
it, so they list exactly what is registered.

To add a part: write its module and add one line where its registry is filled (the module
docstring of each registry says where)::

    SENSORS = Registry("sensor type", option="type")
    SENSORS.add("gyro", RateGyro, "three-axis rate gyro")

This module imports nothing of the package but :mod:`mfi.errors`, so every floor may use it.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

from mfi.errors import MfiInputError

__all__ = ["Entry", "Registry"]

T = TypeVar("T")


@dataclass(frozen=True)
class Entry(Generic[T]):
    """One registered part.

    Attributes
    ----------
    name : str
        What the user types (``--controller NAME``, a suite file's ``type``).
    value : object
        The part: a builder, a class or a description.
    summary : str
        One line for the help and the docs.
    code : int
        Position in the order of registration (0, 1, ...): the code compiled kernels see.
    """

    name: str
    value: T
    summary: str
    code: int


class Registry(Generic[T]):
    """Name -> :class:`Entry` of one kind of part, in the order of registration.

    Parameters
    ----------
    kind : str
        What the entries are, for messages (``"controller"``, ``"kinematics family"``).
    option : str, optional
        Where the user names one (``"--controller"``), for messages.
    """

    def __init__(self, kind: str, option: str | None = None):
        self.kind = kind
        self.option = option
        self._entries: dict[str, Entry[T]] = {}

    def add(self, name: str, value: T, summary: str = "") -> T:
        """Register ``value`` as ``name`` with the next free code; returns ``value``.

        Raises
        ------
        ValueError
            If ``name`` is registered already (a programming error, not bad input).
        """
        if not isinstance(name, str) or not name:
            raise ValueError(f"a {self.kind} needs a non-empty name, not {name!r}")
        if name in self._entries:
            raise ValueError(f"{self.kind} {name!r} is registered twice (codes "
                             f"{self._entries[name].code} and {len(self._entries)})")
        self._entries[name] = Entry(name, value, " ".join(summary.split()), len(self._entries))
        return value

    def entry(self, name: str) -> Entry[T]:
        """The entry called ``name``; a one-line :class:`MfiInputError` naming the choices."""
        try:
            return self._entries[name]
        except (KeyError, TypeError):
            where = f" for {self.option}" if self.option else ""
            raise MfiInputError(f"unknown {self.kind} {name!r}{where}; use one of "
                                f"{list(self._entries)}") from None

    def __getitem__(self, name: str) -> T:
        return self.entry(name).value

    def get(self, name: str, default=None):
        """The value called ``name``, or ``default``."""
        e = self._entries.get(name)
        return default if e is None else e.value

    def code(self, name: str) -> int:
        """The code of ``name`` (its position in the order of registration)."""
        return self.entry(name).code

    def by_code(self, code: int) -> Entry[T]:
        """The entry with ``code``."""
        for e in self._entries.values():
            if e.code == code:
                return e
        raise KeyError(f"no {self.kind} has code {code}")

    def names(self) -> tuple[str, ...]:
        """The names, in the order of registration."""
        return tuple(self._entries)

    def entries(self) -> tuple[Entry[T], ...]:
        """The entries, in the order of registration (code order)."""
        return tuple(self._entries.values())

    def values(self) -> tuple[T, ...]:
        """The values, in code order."""
        return tuple(e.value for e in self._entries.values())

    def items(self):
        """``(name, value)`` pairs, in code order."""
        return [(e.name, e.value) for e in self._entries.values()]

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __repr__(self) -> str:
        return f"Registry({self.kind!r}, {list(self._entries)})"

    def help(self, default: str | None = None, names: tuple[str, ...] | None = None) -> str:
        """One sentence for ``--help``: ``"a (the default), b, c."``, each with its summary
        where it has one, as ``"a: summary; b: summary."``.

        ``names`` picks and orders a subset (all by default).
        """
        parts = []
        for n in (self.names() if names is None else names):
            e = self.entry(n)
            mark = " (the default)" if n == default else ""
            parts.append(f"{n}{mark}: {e.summary}" if e.summary else f"{n}{mark}")
        sep = "; " if any(self._entries[n].summary for n in
                          (self.names() if names is None else names)) else ", "
        return sep.join(parts) + "."

    def table(self, name_header: str = "name", with_code: bool = False) -> str:
        """A Markdown table of the entries (name, code where asked, summary), for the docs."""
        head = [name_header] + (["code"] if with_code else []) + ["what it is"]
        rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for e in self._entries.values():
            cells = [f"`{e.name}`"] + ([str(e.code)] if with_code else []) + [e.summary]
            rows.append("| " + " | ".join(cells) + " |")
        return "\n".join(rows)
