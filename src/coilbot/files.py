"""Atomic file writing: a crash never leaves half a file.

Every writer in coilbot goes through :func:`atomic_path`: it hands out a
temporary name next to the target and renames it over the target only when
the block finishes without an exception.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

import numpy as np


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it to ``target`` on success.

    The temporary file keeps the target's suffix, so libraries that choose a
    format by extension (matplotlib, imageio, numpy) still do the right thing.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp_path = _create_temp(target)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        tmp_path.unlink(missing_ok=True)
        raise


def _create_temp(target: Path) -> Path:
    """Create an empty ``.<stem>.XXXXXXXX<suffix>`` beside ``target``; return its path.

    Created with mode 0o666 like a plain ``open()``, so the kernel applies the umask (and a
    directory's default ACL).  Reading the umask instead means setting it (``os.umask``), which
    for a moment gives every other thread's new files the wrong mode.
    """
    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)
    for _ in range(100):
        tmp = target.parent / f".{target.stem}.{secrets.token_hex(4)}{target.suffix}"
        try:
            os.close(os.open(tmp, flags, 0o666))
            return tmp
        except FileExistsError:
            continue
    raise FileExistsError(errno.EEXIST, "no free temporary file name after 100 tries", str(target.parent))


def write_text(target: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) atomically; return the target path."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)


def write_json(target: str | os.PathLike, obj, *, indent: int | None = 2) -> Path:
    """Write ``obj`` as JSON atomically; return the target path."""
    return write_text(target, json.dumps(obj, indent=indent, allow_nan=False) + "\n")


def write_npz(target: str | os.PathLike, **arrays) -> Path:
    """Write arrays to a compressed ``.npz`` atomically (no object arrays)."""
    for name, value in arrays.items():
        if np.asarray(value).dtype == object:
            raise TypeError(f"array {name!r} has dtype object, which would need pickle")
    with atomic_path(target) as tmp:
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, **arrays)
    return Path(target)
