"""``--board-file FILE``: the one option every command with a board takes, beside ``--board N``.

A command resolves its board once with :func:`resolve_board` and hands the
resulting :class:`~coilbot.boardfile.Board`'s objects (coils, simulator,
pattern numbers, map) to the library; nothing below the CLI reads the file.
``--board N`` alone is the paper's board at N × N coils
(:func:`~coilbot.boardfile.paper_board`), exactly as before board files.
"""

from __future__ import annotations

from pathlib import Path

import typer

from coilbot.errors import BadInput

BOARD_FILE_HELP = ("Board file (TOML; `coilbot board init` writes the paper's): coils rows x cols, magnet, oil, "
                   "current limits, wiring. With it --board may be left out, or must agree.")


def board_file_option():
    """The ``--board-file`` option (default None: no file)."""
    return typer.Option(None, "--board-file", help=BOARD_FILE_HELP, dir_okay=False)


def resolve_board(size: int | None, board_file: Path | None, *, default: int = 11, option: str = "--board"):
    """The board of a command: the file's, or the paper's at ``size`` (default ``default``) coils per side.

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
