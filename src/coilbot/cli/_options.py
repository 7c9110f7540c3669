"""The CLI's one vocabulary, and the spellings of coilbot 0.1 it still accepts.

Every command spells the same thing the same way:

==============  ================================================================
``--board N``   the board size, coils per side (11 for the paper's PCB)
``--board-file F``  your own board (TOML, ``coilbot board init`` writes the
                paper's): coils rows x cols, magnet, oil, limits, wiring;
                with it ``--board`` may be left out, or must agree
``--port P``    the connection to a coil controller: ``virtual`` (the simulated
                rig, where a command offers it), a serial device such as
                ``/dev/ttyACM0``, a pty path, or ``socket://HOST:PORT``
``--map M``     the board map: a shipped name (``8x8``, ``11x11``) or a ``.toml``
                file; by default the shipped map of ``--board``
``--listen N``  (``hw virtual`` only) the TCP port it serves on, which clients
                then reach as ``--port socket://127.0.0.1:N``
``--out F``     what the command writes; a suffix it cannot write is refused
                before any work
``--json``      one JSON object on stdout instead of tables
==============  ================================================================

Options that take several values (:data:`MULTI_VALUE`: ``--path``,
``--obstacle``) take them after one flag (``--obstacle 100 101``) or
repeated (``--obstacle 100 --obstacle 101``); put positional arguments
before them.

Deprecated spellings (``run --board virtual``, ``run --size``,
``hw check --board MAP``, ``hw virtual --board MAP``, ``hw virtual --port N``)
still work for this release.  Each use notes one line: when the command
ends normally it is printed on stderr as ``coilbot: warning: ...``; when it
fails with bad input the note is appended to the one error line, so an
error stays exactly one line on stderr.
"""

from __future__ import annotations

from enum import Enum
from pathlib import Path

import typer

from coilbot.errors import BadInput
from coilbot.files import check_writable

BOARD_HELP = "Board size: coils per side (11 for the paper's PCB)."
PORT_HELP = "Controller connection: 'virtual' (simulated rig), a serial port or pty path, or socket://HOST:PORT."
MAP_HELP = "Board map: '8x8', '11x11' or a .toml file (default: the shipped map for --board)."
JSON_HELP = "Print one JSON object on stdout instead of tables."
BOARD_FILE_HELP = ("Board file (TOML; `coilbot board init` writes the paper's): coils rows x cols, magnet, oil, "
                   "current limits, wiring. With it --board may be left out, or must agree.")

#: Options that take every following value up to the next option.
MULTI_VALUE = ("--path", "--obstacle")

#: Suffixes of the files coilbot writes: a directory ``--out`` with one of them is a mistake.
FILE_SUFFIXES = (".json", ".npz", ".csv", ".md", ".gif", ".mp4", ".avi", ".png", ".toml", ".pt", ".safetensors")

_notes: list[str] = []


def choices(name: str, doc: str, *values: str) -> type[Enum]:
    """The ``str`` Enum typer needs for an option of fixed values, in one line instead of a class.

    Parameters
    ----------
    name : str
        Name of the Enum class (shown in its reprs).
    doc : str
        Its docstring: what the option chooses.
    *values : str
        The values the option accepts, in the order the help lists them.

    Returns
    -------
    type[Enum]
        A ``(str, Enum)`` class whose members are named after the values, ``-`` written ``_``
        (``choices("Sweep", "...", "in-place").in_place.value == "in-place"``).
    """
    enum = Enum(name, [(value.replace("-", "_"), value) for value in values], type=str)
    enum.__doc__ = doc
    return enum


#: ``--case`` of every command that builds the paper's waypoint MDP.
CASE = choices("Case", "The paper's deterministic or stochastic move model.", "deterministic", "stochastic")


def deprecated(old: str, new: str) -> None:
    """Note that ``old`` (a spelling of 0.1) was used; ``new`` says what to write instead."""
    note = f"{old} is deprecated, write {new} (the old spelling goes in the next release)"
    if note not in _notes:
        _notes.append(note)


def take_notes() -> list[str]:
    """The deprecation notes of this call, emptied."""
    out = list(_notes)
    _notes.clear()
    return out


def expand_multi_values(argv: list[str]) -> list[str]:
    """``--obstacle 1 2 3`` -> ``--obstacle 1 --obstacle 2 --obstacle 3`` for every :data:`MULTI_VALUE` option."""
    out: list[str] = []
    current, fresh = None, False
    for k, tok in enumerate(argv):
        if tok == "--":
            return out + argv[k:]
        if tok in MULTI_VALUE:
            current, fresh = tok, True
        elif current is not None and not tok.startswith("-"):
            if not fresh:
                out.append(current)
            fresh = False
        else:
            current = None
        out.append(tok)
    return out


def board_size(value: str, old: str, new: str) -> int | None:
    """``--board`` as a size; None when ``value`` is a 0.1 spelling (a port or map), noted as deprecated."""
    try:
        n = int(value)
    except (TypeError, ValueError):
        deprecated(old, new)
        return None
    if n < 1:
        raise BadInput(f"--board must be a positive number of coils per side, got {value}")
    return n


def out_file(path: Path, suffixes: tuple[str, ...], option: str = "--out") -> Path:
    """``path`` if its suffix is one the command writes and it can be written; BadInput before any work otherwise."""
    if path.suffix.lower() not in suffixes:
        raise BadInput(f"{option} must name a {' or '.join(suffixes)} file, got {str(path)!r}; "
                       f"change the suffix")
    if path.is_dir():
        raise BadInput(f"{option} {str(path)!r} is a directory; name a {' or '.join(suffixes)} file")
    return check_writable(path, option)


def out_dir(path: Path, option: str = "--out", files: tuple[str, ...] = ()) -> Path:
    """``path`` if it can be the directory the command writes ``files`` into; BadInput before any work otherwise.

    Writability is :func:`coilbot.files.check_writable`'s.
    """
    if path.suffix.lower() in FILE_SUFFIXES:
        raise BadInput(f"{option} {str(path)!r} names a {path.suffix} file, but the command writes a directory; "
                       "drop the suffix")
    return check_writable(path, option, directory=True, files=files)


def board_file_option():
    """The ``--board-file`` option (default None: no file)."""
    return typer.Option(None, "--board-file", help=BOARD_FILE_HELP, dir_okay=False)


def resolve_board(size: int | None, board_file: Path | None, *, default: int = 11, option: str = "--board"):
    """The board of a command: ``--board-file``'s, or the paper's at ``--board`` (default ``default``) coils per side.

    A command resolves its board once here and hands the resulting
    :class:`~coilbot.boardfile.Board`'s objects (coils, simulator, pattern
    numbers, map) to the library; nothing below the CLI reads the file.
    ``--board N`` alone is :func:`~coilbot.boardfile.paper_board` at N × N
    coils, exactly as before board files.

    Parameters
    ----------
    size : int or None
        ``--board N`` as given (None when left out).
    board_file : Path or None
        ``--board-file FILE``.
    default : int
        Coils per side when neither is given.
    option : str
        How the command spells its size option, for the message.

    Returns
    -------
    coilbot.boardfile.Board
    """
    from coilbot.boardfile import load_board, paper_board

    if board_file is None:
        return paper_board(default if size is None else size)
    board = load_board(board_file)
    if size is not None and (board.coils.rows, board.coils.cols) != (size, size):
        raise BadInput(f"{option} {size} disagrees with the board file {board_file}, a {board.lattice.dims} board; "
                       f"leave {option} out")
    return board
