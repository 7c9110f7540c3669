"""Checkpoints as a set: one directory per checkpoint, switched in atomically by a pointer file.

A training run writes several files that must agree (weights, config, train
state, logs).  Each file alone is atomic, but a run killed between two of
them would leave ``config.json`` at one step and ``train_state.pt`` at
another.  So a checkpoint is one directory, and the run directory names the
current one in a small pointer file::

    RUN/
      checkpoint              one line, "ckpt-000050000": the current checkpoint
      ckpt-000050000/         model.safetensors, config.json, train_state.pt, train.csv, eval.csv
      ckpt-000040000/         the previous one (kept, so a reader that just resolved it can finish)

:func:`save` writes a new checkpoint into a temporary directory
(``.ckpt-000050000.tmp-XXXXXXXX``, :func:`coilbot.files.staged_dir`),
flushes it, renames it to ``ckpt-000050000`` and then replaces the pointer
(write a temporary file, fsync, rename).  A kill at any moment leaves the
pointer naming a complete checkpoint (the old one or the new one); what it
leaves behind besides is removed by :func:`clean` when the next session starts.

A directory without a pointer whose ``config.json`` and ``model.safetensors``
sit directly in it (the shipped checkpoints under
``coilbot/data/checkpoints``, runs of earlier versions) is read as one flat
checkpoint: :func:`resolve` handles both.
"""

from __future__ import annotations

import os
import re
import shutil
from collections.abc import Callable
from pathlib import Path

from coilbot.errors import BadInput
from coilbot.files import check_writable, read_text, remove_stale_temps, staged_dir, write_text

#: Name of the pointer file in a run directory.
POINTER = "checkpoint"
#: Checkpoints kept in a run directory: the current one and the one before it.
KEEP = 2

_NAME = re.compile(r"ckpt-(\d{9,})\Z")
_STAGED = re.compile(r"\.ckpt-\d{9,}\.tmp-[0-9a-f]{8}\Z")


def dir_name(step: int) -> str:
    """Directory name of the checkpoint at ``step``: ``ckpt-`` and the step, 9 digits or more."""
    return f"ckpt-{int(step):09d}"


def _step_of(name: str) -> int | None:
    m = _NAME.match(name)
    return int(m.group(1)) if m else None


def current(run_dir: str | os.PathLike) -> Path | None:
    """The checkpoint directory the pointer of ``run_dir`` names, or None without a pointer.

    BadInput when the pointer is not a checkpoint name or names a directory that is missing.
    """
    run_dir = Path(run_dir)
    pointer = run_dir / POINTER
    if not (pointer.exists() or pointer.is_symlink()):
        return None
    name = read_text(pointer, "checkpoint pointer").strip()
    if _step_of(name) is None:
        raise BadInput(f"checkpoint pointer {pointer} must hold a name like 'ckpt-000050000', got {name[:40]!r}")
    target = run_dir / name
    if not target.is_dir():
        raise BadInput(f"checkpoint pointer {pointer} names {name}, which is not a directory in {run_dir}")
    return target


def resolve(path: str | os.PathLike) -> Path:
    """The directory holding a checkpoint's files: a run directory's current checkpoint, or a flat one.

    ``path`` may be a run directory (with a pointer), a checkpoint directory, or a file in one.
    """
    path = Path(path)
    if path.is_file() and path.name != POINTER:
        path = path.parent
    elif path.name == POINTER:
        path = path.parent
    found = current(path) if path.is_dir() else None
    return found if found is not None else path


def clean(run_dir: str | os.PathLike, names: tuple[str, ...] = ()) -> list[Path]:
    """Remove what a killed session left in ``run_dir``; return the paths removed.

    That is: staged checkpoint directories that were never renamed, checkpoint directories
    the pointer does not name and that are older than the :data:`KEEP` newest (or newer than
    the current one: a checkpoint renamed into place whose pointer switch was cut off), and
    the temporary files of :func:`coilbot.files.atomic_path` beside the pointer and ``names``.
    """
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return []
    removed = remove_stale_temps(run_dir, (POINTER, *names))
    for p in run_dir.iterdir():
        if _STAGED.match(p.name) and p.is_dir() and not p.is_symlink():
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    cur = current(run_dir)
    cur_step = _step_of(cur.name) if cur is not None else None
    ckpts = sorted((s, p) for p in run_dir.iterdir() if (s := _step_of(p.name)) is not None and p.is_dir()
                   and not p.is_symlink())
    older = [(s, p) for s, p in ckpts if cur_step is not None and s < cur_step]
    keep = {p for _, p in older[-(KEEP - 1):]} if KEEP > 1 else set()
    for _, p in ckpts:
        if cur is not None and p == cur:
            continue
        if p in keep:
            continue
        shutil.rmtree(p, ignore_errors=True)
        removed.append(p)
    return removed


def reset(run_dir: str | os.PathLike) -> None:
    """Remove the checkpoint set of ``run_dir`` (pointer first, so a kill midway leaves no checkpoint)."""
    run_dir = Path(run_dir)
    if not run_dir.is_dir():
        return
    (run_dir / POINTER).unlink(missing_ok=True)
    clean(run_dir)


def save(run_dir: str | os.PathLike, write: Callable[[Path], None], *, step: int | None = None) -> Path:
    """Write a checkpoint with ``write(directory)`` and make it the current one; return its path.

    With ``step`` the directory is :func:`dir_name` of it, and nothing is written when the
    current checkpoint is already that step (the state has not changed since).  Without, it
    takes the next number after the newest checkpoint (``best/`` keeps one network under
    whatever step it came from).  Older checkpoints beyond :data:`KEEP` are removed afterwards.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    cur = current(run_dir)
    if step is None:
        numbers = [n for p in run_dir.iterdir() if (n := _step_of(p.name)) is not None]
        step = max(numbers, default=-1) + 1
    target = run_dir / dir_name(step)
    if cur is not None and cur.name == target.name:
        return cur
    if target.exists():  # left by a session killed before its pointer switch
        shutil.rmtree(target)
    with staged_dir(target) as tmp:
        write(tmp)
    write_text(run_dir / POINTER, target.name + "\n", durable=True)
    clean(run_dir)
    return target


def check_run_dir(run_dir: str | os.PathLike, *, resume: bool, logs: tuple[str, ...]) -> Path:
    """Refuse, before training starts, a run directory that could not be written (or resumed from)."""
    run_dir = check_writable(run_dir, "--out", directory=True, files=(POINTER, *logs))
    if resume:
        cur = current(run_dir) if run_dir.is_dir() else None
        if cur is None and not (run_dir / "train_state.pt").is_file():
            raise BadInput(f"--resume needs a checkpoint in {run_dir} (its '{POINTER}' file); train without "
                           "--resume first")
    return run_dir
