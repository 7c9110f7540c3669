"""The ``coilbot`` command line.

Each module in this package adds its commands to :data:`app`; they are
imported here in order.  Heavy libraries (torch, magpylib, opencv) are
imported inside the command functions so ``coilbot --help`` stays fast.

Any :class:`~coilbot.errors.CoilbotError` becomes one line on stderr and
exit status 2, never a traceback; so does a missing optional dependency,
with the extra that provides it (:data:`EXTRAS`).  The option vocabulary
shared by every command, and the deprecated spellings it still accepts,
are in :mod:`coilbot.cli._options`.
"""

from __future__ import annotations

import importlib
import pkgutil
import sys

import typer

from coilbot.errors import CoilbotError

app = typer.Typer(
    name="coilbot",
    help="Steer magnetic microrobots across a planar coil array: physics, MDPs, planning, learning, hardware.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _print_version(value: bool) -> None:
    if value:
        from coilbot import __version__

        typer.echo(f"coilbot {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", help="Print the version and exit.", is_eager=True, callback=_print_version
    ),
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Also print debug log lines (on stderr)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress or log lines, only warnings and errors."),
) -> None:
    """Steer magnetic microrobots across a planar coil array.

    Long commands show progress on stderr: a bar on a terminal, a log line
    every 10 s otherwise (COILBOT_PROGRESS_INTERVAL sets the seconds).
    """
    from coilbot import progress

    if verbose and quiet:
        from coilbot.errors import BadInput

        raise BadInput("give --verbose or --quiet, not both")
    progress.setup(1 if verbose else -1 if quiet else 0)


#: Optional modules -> (what to call them, the extra of pyproject.toml that installs them).
EXTRAS: dict[str, tuple[str, str]] = {
    "torch": ("PyTorch", "deep"),
    "safetensors": ("safetensors", "deep"),
    "cv2": ("OpenCV", "hardware"),
    "serial": ("pyserial", "hardware"),
    "fastapi": ("FastAPI", "lab"),
    "uvicorn": ("uvicorn", "lab"),
    "websockets": ("websockets", "lab"),
}


def _load_commands() -> None:
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")


def _error_line(message: str) -> int:
    """Print one error line on stderr (with this call's deprecation notes); return exit status 2."""
    from coilbot.cli._options import take_notes

    notes = take_notes()
    first = " ".join(message.split()) + (f" (note: {'; '.join(notes)})" if notes else "")
    typer.echo(f"coilbot: error: {first}", err=True)
    return 2


def _warn_deprecated() -> None:
    from coilbot.cli._options import take_notes

    for note in take_notes():
        typer.echo(f"coilbot: warning: {note}", err=True)


#: The arguments of the running :func:`main` call (recorded in run metadata).
ARGV: list[str] = []


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point."""
    from coilbot.cli._options import expand_multi_values, take_notes

    _load_commands()
    take_notes()
    args = expand_multi_values(list(sys.argv[1:] if argv is None else argv))
    ARGV[:] = ["coilbot", *(sys.argv[1:] if argv is None else argv)]
    try:
        return _run(args)
    finally:
        from coilbot import progress

        progress.teardown()


def _run(args: list[str]) -> int:
    try:
        rc = typer.main.get_command(app).main(args=args, prog_name="coilbot", standalone_mode=False)
    except CoilbotError as exc:
        return _error_line(str(exc) or type(exc).__name__)
    except typer.TyperException as exc:  # usage errors: unknown option, bad value, ...
        if not exc.format_message():  # e.g. bare `coilbot`: the help was printed
            return exc.exit_code
        ctx = getattr(exc, "ctx", None)
        hint = f" (see '{ctx.command_path} --help')" if ctx is not None else ""
        return _error_line(exc.format_message() + hint)
    except ModuleNotFoundError as exc:
        top = (exc.name or "").partition(".")[0]
        if top not in EXTRAS:
            raise
        what, extra = EXTRAS[top]
        return _error_line(f"this command needs {what}, which is not installed: pip install 'coilbot[{extra}]'")
    except (typer.Abort, KeyboardInterrupt):
        _warn_deprecated()
        typer.echo("coilbot: interrupted", err=True)
        return 130
    _warn_deprecated()
    return rc if isinstance(rc, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
