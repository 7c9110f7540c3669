"""Checks of user input shared by every entry point: one rule and one wording each.

Each check takes the value and the name the user knows it by, returns the
value in canonical form (a Python ``int`` or ``float``) and otherwise raises
:class:`~coilbot.errors.BadInput` worded as

    ``<name> must be <what was expected>, got <what was received>[; <fix>]``

so that every function, env and command refuses the same things with the
same words.  The rules:

* an integer is a Python or NumPy integer, never a bool (``True`` is not a
  step count) and never a float (``5.0`` is refused, not truncated);
* a number is a real Python or NumPy number, never a bool or a string, and
  must be finite (NaN and ±inf are refused);
* bounds are inclusive unless a check says open.
"""

from __future__ import annotations

import numbers
from collections.abc import Sequence
from typing import NoReturn

import numpy as np

from coilbot.errors import BadInput


def fail(name: str, expected: str, value, fix: str = "") -> NoReturn:
    """Raise the BadInput every check raises: ``<name> must be <expected>, got <value>[; <fix>]``."""
    raise BadInput(f"{name} must be {expected}, got {_shown(value)}" + (f"; {fix}" if fix else ""))


def _shown(value) -> str:
    """``repr(value)``, cut to 60 characters (a 400-digit integer or a huge list stays one short line)."""
    if isinstance(value, _Shown):
        return value
    try:
        text = repr(value)
    except ValueError:  # int too large for repr
        text = f"an integer of more than {np.log10(2) * value.bit_length():.0f} digits"
    return _Shown(text if len(text) <= 60 else text[:57] + "...")


class _Shown(str):
    """A value already shown by :func:`_shown`."""


def is_integer(value) -> bool:
    """Whether ``value`` is a Python or NumPy integer (bools are not)."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))


def _expected(noun: str, lo=None, hi=None, lo_open: bool = False, hi_open: bool = False) -> str:
    """The words for what a check expects: 'a positive integer', 'an integer in 1..9', 'a number in (0, 4]', ..."""
    article = "an integer" if noun == "integer" else "a number"
    if lo is not None and hi is not None:
        interval = f"{'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}"
        span = f"{lo}..{hi}" if noun == "integer" else interval
        return f"{article} in {span}"
    if noun == "number":  # one bound or none: say that inf does not count
        article, noun = "a finite number", "finite number"
    if lo is not None:
        positive = (noun == "integer" and lo == 1 and not lo_open) or (lo == 0 and lo_open)
        if positive or lo == 0:
            return f"a {'positive' if positive else 'non-negative'} {noun}"
        return f"{article} {'>' if lo_open else '>='} {lo:g}"
    if hi is not None:
        return f"{article} {'<' if hi_open else '<='} {hi:g}"
    return article


def _outside(x, lo, hi, lo_open: bool = False, hi_open: bool = False) -> bool:
    below = lo is not None and (x <= lo if lo_open else x < lo)
    return below or (hi is not None and (x >= hi if hi_open else x > hi))


def integer(value, name: str, *, minimum: int | None = None, maximum: int | None = None, fix: str = "") -> int:
    """An integer within ``minimum..maximum`` (either bound optional), as a Python int."""
    if not is_integer(value) or _outside(value, minimum, maximum):
        fail(name, _expected("integer", minimum, maximum), value, fix)
    return int(value)


def positive_int(value, name: str, fix: str = "") -> int:
    """An integer >= 1."""
    return integer(value, name, minimum=1, fix=fix)


def non_negative_int(value, name: str, fix: str = "") -> int:
    """An integer >= 0."""
    return integer(value, name, minimum=0, fix=fix)


def is_number(value) -> bool:
    """Whether ``value`` is a real Python or NumPy number (bools and strings are not; NaN is)."""
    return isinstance(value, (numbers.Real, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))


def _finite_value(value) -> float | None:
    """``float(value)`` when it is a finite number, else None (NaN, ±inf, and ints too large for a float)."""
    if not is_number(value):
        return None
    try:
        x = float(value)
    except OverflowError:  # e.g. a 400-digit integer
        return None
    return x if np.isfinite(x) else None


def finite_float(value, name: str, fix: str = "") -> float:
    """A finite real number, as a Python float."""
    return in_range(value, name, fix=fix)


def in_range(value, name: str, lo: float | None = None, hi: float | None = None, *, lo_open: bool = False,
             hi_open: bool = False, unit: str = "", fix: str = "") -> float:
    """A finite number between ``lo`` and ``hi`` (either optional; closed unless ``lo_open``/``hi_open``), as a float.

    ``unit`` (e.g. ``"m"``, ``"A"``) is named in the message after the range.
    """
    x = _finite_value(value)
    if x is None or _outside(x, lo, hi, lo_open, hi_open):
        fail(name, _expected("number", lo, hi, lo_open, hi_open) + (f" ({unit})" if unit else ""), value, fix)
    return x


def positive_float(value, name: str, unit: str = "", fix: str = "") -> float:
    """A finite number > 0."""
    return in_range(value, name, 0.0, lo_open=True, unit=unit, fix=fix)


def non_negative_float(value, name: str, unit: str = "", fix: str = "") -> float:
    """A finite number >= 0."""
    return in_range(value, name, 0.0, unit=unit, fix=fix)


def fields(obj, names: Sequence[str], check, what: str) -> None:
    """Check fields of a dataclass in ``__post_init__``: ``check(obj.NAME, f"{what} NAME")`` for each name.

    Parameters
    ----------
    obj : object
        The instance (its fields are read, never written).
    names : sequence of str
        The field names, checked in this order (the first bad one raises).
    check : callable
        A check of this module taking ``(value, name)``, e.g. :func:`positive_float`.
    what : str
        What ``obj`` is, the start of each field's name in the message (``"rig"`` -> ``"rig gap"``).
    """
    for name in names:
        check(getattr(obj, name), f"{what} {name}")


def probability(value, name: str, fix: str = "") -> float:
    """A number in [0, 1]."""
    return in_range(value, name, 0.0, 1.0, fix=fix)


def choice(value, name: str, options: Sequence, fix: str = ""):
    """One of ``options`` (compared with ``==``; a bool never matches an int option), returned as given."""
    for option in options:
        if isinstance(value, (bool, np.bool_)) != isinstance(option, bool):
            continue
        try:
            same = bool(value == option)
        except (TypeError, ValueError):  # e.g. an array compared with a string
            same = False
        if same:
            return value
    fail(name, "one of " + ", ".join(repr(o) for o in options), value, fix)


def seed(value, name: str = "seed") -> int:
    """A seed for ``numpy.random.default_rng``: an integer >= 0 (NumPy refuses negative ones)."""
    return non_negative_int(value, name)


def rng(seed_or_generator, name: str = "seed") -> np.random.Generator:
    """A ``numpy.random.Generator``: the one given, or a fresh one from a seed checked by :func:`seed`.

    A ``SeedSequence`` or ``BitGenerator`` is passed to ``default_rng`` as it is, and so is None
    (fresh entropy: for callers that document an unseeded default).
    """
    if isinstance(seed_or_generator, np.random.Generator):
        return seed_or_generator
    if seed_or_generator is None or isinstance(seed_or_generator, (np.random.SeedSequence, np.random.BitGenerator)):
        return np.random.default_rng(seed_or_generator)
    return np.random.default_rng(seed(seed_or_generator, name))


def int_list(text: str, name: str, *, count: int | None = None, example: str = "3,4") -> tuple[int, ...]:
    """Integers from comma-separated text (``"3,4"``), exactly ``count`` of them when given."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = tuple(int(p) for p in parts)
    except ValueError:
        values = None
    if values is None or (count is not None and len(values) != count):
        what = f"{count} comma-separated integers" if count else "comma-separated integers"
        fail(name, f"{what} (e.g. {example!r})", text)
    return values


def array_scalar(value, name: str):
    """The one element of a 0-d (or size-1) numeric array, as a Python number; for scalars read from files.

    Refuses arrays of several elements, strings, bools and object arrays with the usual wording.
    """
    arr = np.asarray(value)
    if arr.size != 1 or arr.ndim > 1 or arr.dtype.kind not in "iuf":
        shown = f"an array of shape {arr.shape} and dtype {arr.dtype}"
        fail(name, "a single number", _Shown(shown))
    return arr.reshape(()).item()
