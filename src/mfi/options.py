"""Options objects described once: each field with its unit, help text, default and limits.

An options dataclass (:class:`mfi.experiments.montecarlo_spec.MonteCarloSpec`) makes its
fields with :func:`option`, which stores, as field metadata, what a user needs to know of the
field: its help text, its unit, its command-line flag and default, and its limits, a
:data:`Check` (:func:`at_least_one`, :func:`seed_value`, :func:`one_of`, :func:`up_to`).  The
object checks itself with :func:`check_fields` (a one-line :class:`~mfi.errors.MfiInputError`
naming the flag); the CLI builds its options from the same metadata
(:func:`mfi.cli.options.dataclass_parameters`).

This module imports nothing of the package but :mod:`mfi.errors`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import MISSING, field, fields
from typing import Any

from mfi.errors import MfiInputError

__all__ = ["Check", "option", "flag_of", "check_fields", "at_least_one", "seed_value", "one_of",
           "up_to"]

#: A check of one option: ``check(flag, value)`` raises :class:`MfiInputError` if it is bad.
Check = Callable[[str, Any], None]


def at_least_one(flag: str, value) -> None:
    """A count: an integer of 1 or more."""
    if value < 1:
        raise MfiInputError(f"{flag} must be at least 1, got {value}")


def seed_value(flag: str, value) -> None:
    """A seed of :func:`numpy.random.default_rng`: an integer of 0 or more."""
    if not (isinstance(value, int) and value >= 0):
        raise MfiInputError(f"{flag} must be an integer >= 0, got {value!r}")


def one_of(choices: tuple[str, ...]) -> Check:
    """One of the names ``choices``."""
    def check(flag: str, value) -> None:
        if value not in choices:
            raise MfiInputError(f"{flag} must be one of {list(choices)}, got {value!r}")
    check.choices = choices
    return check


def up_to(top: float, why: str, strict: bool = False) -> Check:
    """A finite number from 0 up to ``top`` (below it if ``strict``); ``why`` says why."""
    def check(flag: str, value) -> None:
        if not (value >= 0 and math.isfinite(value)):
            raise MfiInputError(f"{flag} must be a finite number >= 0, got {value}")
        if value > top or (strict and value == top):
            bound = "below" if strict else "at most"
            raise MfiInputError(f"{flag} must be {bound} {top:g} ({why}), got {value:g}")
    check.top, check.strict = top, strict
    return check


def option(default=MISSING, *, help: str, unit: str = "", check: Check | None = None,
           cli_default=MISSING, cli: bool = True, flag: str | None = None,
           order: int = 0):
    """A field of an options dataclass, described for its users (:func:`dataclasses.field`).

    Parameters
    ----------
    default
        The field's default (none: the field must be given).
    help : str
        What it sets, as ``--help`` shows it.
    unit : str
        Its unit (``"mm"``, ``"deg"``, ``"1"``, ...; empty for names).
    check : callable, optional
        ``check(flag, value)``: its limits (:func:`at_least_one`, :func:`up_to`, ...).
    cli_default
        The default on the command line where the field itself has none.
    cli : bool
        Whether it is a command-line option of its own (False: built from other options).
    flag : str, optional
        Its option name (default ``--`` and the field name with dashes).
    order : int
        Where its check runs among the others (lowest first, then by field), so that of
        several bad values the same one is always reported.
    """
    meta = {"help": help, "unit": unit, "check": check, "cli": cli, "flag": flag,
            "order": order, "cli_default": default if cli_default is MISSING else cli_default}
    return field(default=default, metadata=meta)


def flag_of(f) -> str:
    """The command-line name of the field ``f`` (``--max-position-mm``)."""
    return f.metadata.get("flag") or "--" + f.name.replace("_", "-")


def check_fields(obj) -> None:
    """Check every field of the options dataclass ``obj`` against its limits, in their
    ``order``."""
    checked = [f for f in fields(obj) if f.metadata.get("check") is not None]
    for f in sorted(checked, key=lambda f: f.metadata["order"]):
        f.metadata["check"](flag_of(f), getattr(obj, f.name))
