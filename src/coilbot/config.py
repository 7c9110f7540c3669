"""Configs read from files (JSON, TOML): one way to turn a parsed table into a frozen dataclass.

A config is a frozen dataclass that checks its own values in
``__post_init__``.  What a file adds is a table of keys, and this module
checks that table once for every config: it is a table, each key names a
field (a misspelt key is refused, with the nearest field name, instead of
being silently ignored), every field without a default is given, and each
value has the type its field is annotated with (``int``, ``float``,
``bool``, ``str``, ``list``, ``tuple``, ``dict`` and ``X | None``; an
integer is accepted for a ``float`` field, a JSON list for a ``tuple``).
"""

from __future__ import annotations

import dataclasses
import difflib
import types
import typing
from collections.abc import Collection, Mapping

from coilbot.errors import BadInput

_TYPE_NAMES = {int: "an integer", float: "a number", bool: "true or false", str: "a string", list: "a list",
               tuple: "a list", dict: "a table"}


def check_keys(data, allowed: Collection[str], *, where: str, required: Collection[str] = ()) -> Mapping:
    """``data`` if it is a mapping whose keys are all in ``allowed`` and include ``required``, else BadInput.

    Parameters
    ----------
    data : object
        The parsed table.
    allowed, required : collection of str
        Keys it may and must have.
    where : str
        What the table is, for the message (e.g. ``"DQN config runs/a/config.json"``).
    """
    if not isinstance(data, Mapping):
        raise BadInput(f"{where} must be a table of keys, got {type(data).__name__}")
    unknown = [k for k in data if k not in allowed]
    if unknown:
        near = difflib.get_close_matches(str(unknown[0]), [str(a) for a in allowed], n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise BadInput(f"{where}: unknown key {unknown[0]!r}{hint} (the keys are {', '.join(sorted(allowed))})")
    missing = [k for k in required if k not in data]
    if missing:
        raise BadInput(f"{where}: missing key(s) {', '.join(repr(k) for k in missing)}")
    return data


def _coerce(value, annotation, key: str, where: str):
    """``value`` as the annotated type, or BadInput; annotations it does not know pass through."""
    union = typing.get_origin(annotation) in (typing.Union, types.UnionType)
    options = typing.get_args(annotation) if union else (annotation,)
    if value is None and type(None) in options:
        return None
    kinds = [typing.get_origin(t) or t for t in options if t is not type(None)]
    if not all(k in _TYPE_NAMES for k in kinds):
        return value
    for kind in kinds:
        if kind is bool and isinstance(value, bool):
            return value
        if kind is int and isinstance(value, int) and not isinstance(value, bool):
            return value
        if kind is float and isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        if kind in (str, dict) and isinstance(value, kind):
            return value
        if kind in (list, tuple) and isinstance(value, (list, tuple)):
            return kind(value)
    expected = " or ".join(_TYPE_NAMES[k] for k in kinds) + (" or null" if type(None) in options else "")
    raise BadInput(f"{where}: {key} must be {expected}, got {value!r}")


def from_mapping(cls: type, data, *, where: str):
    """An instance of the dataclass ``cls`` from a parsed table, checked as the module docstring says.

    The values are then checked by ``cls`` itself (its ``__post_init__``).
    """
    fields = [f for f in dataclasses.fields(cls) if f.init]
    required = [f.name for f in fields if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    check_keys(data, [f.name for f in fields], where=where, required=required)
    hints = typing.get_type_hints(cls)
    return cls(**{key: _coerce(value, hints.get(key), key, where) for key, value in data.items()})
