"""Files: every write is atomic, every read of a user's file fails in one line.

Writing.  Every writer in coilbot goes through :func:`atomic_path`: it hands
out a temporary name next to the target and renames it over the target only
when the block finishes without an exception.  A target that exists and is
not a regular file (a FIFO, a symlink, a device node, a directory) is
refused, never replaced.  Commands call :func:`check_writable` for each
output path before they start the work, so an unwritable ``--out`` or
``--log`` fails in one line before anything runs.  A set of files that must
change together (a training checkpoint) is written into a temporary
directory by :func:`staged_dir` and renamed into place whole.

Reading.  :func:`read_text`, :func:`read_json` and :func:`read_npz` read
only regular files, within the limits of :mod:`coilbot.limits`, and turn
every failure (missing file, a directory, not UTF-8, invalid JSON, nesting
too deep, a corrupt zip, an NPZ that would expand past its limit) into one
:class:`~coilbot.errors.BadInput` line naming the file.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import re
import secrets
import shutil
import stat
import zipfile
import zlib
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from coilbot import limits
from coilbot.errors import BadInput

# -- writing ------------------------------------------------------------------------------------------------------


def _kind(mode: int) -> str:
    """Words for a file type: "a FIFO", "a symlink", ... ("a regular file" too)."""
    for test, name in ((stat.S_ISREG, "a regular file"), (stat.S_ISLNK, "a symlink"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISFIFO, "a FIFO"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return name
    return "not a regular file"


def _refuse_non_regular(target: Path, what: str) -> None:
    """BadInput when ``target`` exists and is not a regular file (a symlink is never followed)."""
    try:
        mode = os.lstat(target).st_mode
    except FileNotFoundError:
        return
    except OSError as exc:
        raise BadInput(f"{what} {target}: cannot check it ({exc.strerror})") from None
    if not stat.S_ISREG(mode):
        raise BadInput(f"{what} {target} exists and is {_kind(mode)}, not a regular file; name another path "
                       "(coilbot never replaces anything but a regular file)")


def _probe_directory(directory: Path, what: str, target: Path) -> None:
    """BadInput unless a file can be created in ``directory`` (create one, remove it)."""
    try:
        probe = _create_temp(directory / ".coilbot-write-test")
    except OSError as exc:
        raise BadInput(f"{what} {target}: cannot create files in {directory} ({exc.strerror})") from None
    probe.unlink(missing_ok=True)


def check_writable(path: str | os.PathLike, what: str = "--out", *, directory: bool = False,
                   files: Iterable[str] = ()) -> Path:
    """Refuse, before any work starts, an output path that could not be written.

    Parameters
    ----------
    path : path-like
        A file to be written (``directory=False``: its parent must exist, be a directory and
        accept new files; the file itself may exist only as a regular file), or a directory
        to write files into (``directory=True``: it may exist as a directory, or its nearest
        existing ancestor must be a directory that accepts new files; it is not created here).
    what : str
        The option or role the user knows the path by, for messages (``"--out"``, ``"--log"``).
    files : iterable of str
        With ``directory``, the names of the files that will be written in it: each may exist
        only as a regular file.

    Returns
    -------
    Path
        ``path`` as a Path.
    """
    target = Path(path)
    if str(path) == "":
        raise BadInput(f"{what} must name a path, got ''")
    if not directory:
        parent = target.parent
        if not parent.is_dir():
            ancestor = parent
            while not (ancestor.exists() or ancestor.is_symlink()) and ancestor != ancestor.parent:
                ancestor = ancestor.parent
            if ancestor.is_dir():
                raise BadInput(f"{what} {target}: directory {parent} does not exist; create it first")
            raise BadInput(f"{what} {target}: {ancestor} is not a directory")
        _refuse_non_regular(target, what)
        _probe_directory(parent, what, target)
        return target
    if target.exists() or target.is_symlink():
        if not target.is_dir():
            kind = _kind(os.lstat(target).st_mode)
            raise BadInput(f"{what} {target} exists and is {kind}, not a directory; name a directory")
        _probe_directory(target, what, target)
        for name in files:
            _refuse_non_regular(target / name, what)
        return target
    ancestor = target.parent
    while not (ancestor.exists() or ancestor.is_symlink()) and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():  # e.g. --log file.txt/run: a component is a regular file
        raise BadInput(f"{what} {target}: {ancestor} is not a directory")
    _probe_directory(ancestor, what, target)
    return target


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike, *, durable: bool = False) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; rename it to ``target`` on success.

    The temporary file keeps the target's suffix, so libraries that choose a
    format by extension (matplotlib, imageio, numpy) still do the right thing.
    A ``target`` that exists as anything but a regular file is refused (BadInput)
    before the block runs and again before the rename.  ``durable`` flushes the
    file to disk (fsync) before the rename and the directory after it.
    """
    target = Path(target)
    _refuse_non_regular(target, "output")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp_path = _create_temp(target)
    except OSError as exc:
        raise BadInput(f"cannot write {target}: {exc.strerror or exc}") from None
    try:
        yield tmp_path
        _refuse_non_regular(target, "output")
        if durable:
            _fsync_file(tmp_path)
        os.replace(tmp_path, target)
        if durable:
            _fsync_dir(target.parent)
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


def remove_stale_temps(directory: str | os.PathLike, names: Iterable[str]) -> list[Path]:
    """Remove the temporary files :func:`atomic_path` left beside ``directory/<name>`` when killed.

    Only names of the form ``.<stem>.XXXXXXXX<suffix>`` (8 hex digits) for the given targets are
    touched, and only regular files.  Returns the paths removed.
    """
    directory = Path(directory)
    if not directory.is_dir():
        return []
    removed = []
    for name in names:
        stem, suffix = Path(name).stem, Path(name).suffix
        pattern = re.compile(re.escape(f".{stem}.") + "[0-9a-f]{8}" + re.escape(suffix) + r"\Z")
        for p in directory.iterdir():
            if pattern.match(p.name) and p.is_file() and not p.is_symlink():
                p.unlink(missing_ok=True)
                removed.append(p)
    return removed


def _fsync_file(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:  # not every platform can open a directory
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def staged_dir(target: str | os.PathLike) -> Iterator[Path]:
    """Yield an empty temporary directory beside ``target``; on success rename it to ``target``, whole.

    Everything written into the yielded directory is flushed to disk, then the directory is
    renamed to ``target`` in one step, so a reader (or a run killed at any moment) sees the
    complete set of files or none of them.  ``target`` must not exist yet.  The temporary
    directory is ``.<name>.tmp-XXXXXXXX``; on an exception it is removed.
    """
    target = Path(target)
    if target.exists() or target.is_symlink():
        raise FileExistsError(errno.EEXIST, "staged directory target exists", str(target))
    tmp = target.parent / f".{target.name}.tmp-{secrets.token_hex(4)}"
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp.mkdir()
    except OSError as exc:
        raise BadInput(f"cannot write {target}: {exc.strerror or exc}") from None
    try:
        yield tmp
        for p in tmp.iterdir():
            if p.is_file():
                _fsync_file(p)
        _fsync_dir(tmp)
        os.rename(tmp, target)
        _fsync_dir(target.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def write_text(target: str | os.PathLike, text: str, *, durable: bool = False) -> Path:
    """Write ``text`` (UTF-8) atomically; return the target path."""
    with atomic_path(target, durable=durable) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)


def write_json(target: str | os.PathLike, obj, *, indent: int | None = 2) -> Path:
    """Write ``obj`` as JSON atomically; return the target path.

    The text is made before the file is touched, so an object JSON cannot hold (NaN, a set)
    leaves nothing behind.
    """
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


# -- reading ------------------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _open_regular(path: Path, what: str, limit: limits.Limit) -> Iterator:
    """Open a regular file for binary reading, within ``limit`` bytes; BadInput otherwise.

    A FIFO is refused before it is opened (opening one for reading blocks until a writer comes).
    """
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise BadInput(f"{what} {path}: no such file (it does not exist)") from None
    except OSError as exc:
        raise BadInput(f"{what} {path}: cannot read it ({exc.strerror})") from None
    if not stat.S_ISREG(st.st_mode):
        raise BadInput(f"{what} {path} is {_kind(st.st_mode)}, not a regular file")
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise BadInput(f"{what} {path}: cannot read it ({exc.strerror})") from None
    with os.fdopen(fd, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise BadInput(f"{what} {path} is not a regular file")
        limit.check(size, f"{what} {path}: its size")
        yield fh


def read_bytes(path: str | os.PathLike, what: str = "file", *, limit: limits.Limit = limits.TEXT_BYTES) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; one-line BadInput otherwise."""
    path = Path(path)
    with _open_regular(path, what, limit) as fh:
        try:
            return fh.read(limit.value() + 1)
        except OSError as exc:
            raise BadInput(f"{what} {path}: cannot read it ({exc.strerror})") from None


def read_text(path: str | os.PathLike, what: str = "file", *, limit: limits.Limit = limits.TEXT_BYTES) -> str:
    """The UTF-8 text of a regular file; one-line BadInput when it is missing, too large or not UTF-8."""
    data = read_bytes(path, what, limit=limit)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise BadInput(f"{what} {path} is not UTF-8 text (byte {exc.start}: {data[exc.start:exc.start + 1]!r}); "
                       "save it as UTF-8") from None


def _parse_int(text: str) -> int:
    digits, limit = len(text.lstrip("-")), limits.JSON_INT_DIGITS.value()
    if digits > limit:
        raise BadInput(f"integer {text[:12]}... has {digits} digits, over the limit of {limit}; "
                       f"{limits.JSON_INT_DIGITS.fix()}")
    return int(text)


def parse_json(text: str, what: str = "JSON"):
    """Parse JSON text; one-line BadInput on invalid JSON, nesting too deep or integers too long."""
    try:
        return json.loads(text, parse_int=_parse_int)
    except json.JSONDecodeError as exc:
        raise BadInput(f"{what}: not valid JSON ({exc.msg} at line {exc.lineno}, column {exc.colno})") from None
    except RecursionError:
        raise BadInput(f"{what}: JSON nested too deeply for the parser (Python's recursion limit, "
                       "about 1000 levels)") from None
    except BadInput as exc:
        raise BadInput(f"{what}: {exc}") from None


def read_json(path: str | os.PathLike, what: str = "JSON file"):
    """Parse a JSON file (UTF-8, at most :data:`~coilbot.limits.JSON_BYTES`); every failure is one BadInput line."""
    text = read_text(path, what, limit=limits.JSON_BYTES)
    return parse_json(text, f"{what} {path}")


def _member_bytes(zf: zipfile.ZipFile, info: zipfile.ZipInfo, where: str) -> int:
    """Bytes an ``.npy`` member will occupy once loaded, from its header; BadInput if it cannot."""
    with zf.open(info) as fh:
        version = np.lib.format.read_magic(fh)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(fh)
        elif version in ((2, 0), (3, 0)):
            shape, _, dtype = np.lib.format.read_array_header_2_0(fh)
        else:
            raise BadInput(f"{where}: unsupported .npy format version {version}")
    if dtype.hasobject:
        raise BadInput(f"{where}: holds Python objects, which would need pickle; coilbot never loads pickle")
    count = 1
    for dim in shape:
        count *= int(dim)
    return count * dtype.itemsize


def read_npz(path: str | os.PathLike, what: str = "NPZ file") -> dict[str, np.ndarray]:
    """The arrays of an ``.npz`` file, checked against :data:`~coilbot.limits.NPZ_BYTES` before any is loaded.

    Both the sizes the zip directory declares and the shapes the ``.npy`` headers declare are
    summed before ``np.load`` expands anything; object arrays (pickle) are refused.
    """
    path = Path(path)
    with _open_regular(path, what, limits.NPZ_BYTES) as fh:
        try:
            with zipfile.ZipFile(fh) as zf:
                members = zf.infolist()
                limits.NPZ_BYTES.check(sum(m.file_size for m in members), f"{what} {path}: the uncompressed size of "
                                                                          f"its members")
                declared = sum(_member_bytes(zf, m, f"{what} {path}, array {m.filename!r}") for m in members)
                limits.NPZ_BYTES.check(declared, f"{what} {path}: the size its array headers declare")
            fh.seek(0)
            with np.load(fh, allow_pickle=False) as z:
                return {k: z[k] for k in z.files}
        except BadInput:
            raise
        except (OSError, ValueError, EOFError, zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error,
                NotImplementedError, RuntimeError) as exc:
            raise BadInput(f"{what} {path}: not a readable NPZ file ({type(exc).__name__}: {exc})") from None
