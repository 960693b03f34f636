"""Command-line options built from an options dataclass, so that each option is written once.

A field made with :func:`mfi.options.option` carries its help text, its
command-line default and its flag as metadata; :func:`dataclass_parameters` turns the fields
into the keyword parameters typer reads (``Annotated[type, typer.Option(flag, help=...)]``), and
:func:`with_parameters` gives a command function that signature.  An option that several
commands share (``--preset``, ``--controller``, ``--out``, ...) keeps the one definition all
of them use (:mod:`mfi.cli.common`).
"""

from __future__ import annotations

import inspect
import typing
from collections.abc import Callable, Iterable
from dataclasses import fields

import typer

from mfi.options import flag_of

__all__ = ["dataclass_parameters", "option_parameter", "with_parameters", "field_values"]


def option_parameter(name: str, annotation, default) -> inspect.Parameter:
    """A keyword parameter of a command: typer reads its option from ``annotation``."""
    return inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=default,
                             annotation=annotation)


def _cli_fields(cls) -> list:
    return [f for f in fields(cls) if f.metadata.get("cli", True)]


def dataclass_parameters(cls, shared: dict[str, typing.Any] | None = None
                         ) -> dict[str, inspect.Parameter]:
    """The command-line parameters of the options dataclass ``cls``, by field name.

    Each field that is an option of its own (metadata ``cli``) becomes ``--flag`` with the
    field's help text and command-line default; a field named in ``shared`` takes that
    annotation (an option common to several commands) and the same default.
    """
    hints = typing.get_type_hints(cls)
    shared = shared or {}
    out = {}
    for f in _cli_fields(cls):
        annotation = shared.get(f.name) or typing.Annotated[
            hints[f.name], typer.Option(flag_of(f), help=f.metadata["help"])]
        out[f.name] = option_parameter(f.name, annotation, f.metadata["cli_default"])
    return out


def field_values(cls, values: dict, **given) -> dict:
    """The keyword arguments of ``cls`` from the command's ``values``: each command-line field
    from there, ``given`` (fields built from other options) winning."""
    return {f.name: values[f.name] for f in _cli_fields(cls)} | given


def with_parameters(func: Callable, parameters: Iterable[inspect.Parameter]) -> Callable:
    """``func`` (which takes ``**options``) with the signature of ``parameters``, in that
    order, as typer reads it."""
    parameters = list(parameters)
    func.__signature__ = inspect.Signature(parameters, return_annotation=None)
    func.__annotations__ = {p.name: p.annotation for p in parameters} | {"return": None}
    return func
