"""The ``coilbot`` command line.

Each module in this package adds its commands to :data:`app`; they are
imported here in order.  Heavy libraries (torch, magpylib, opencv) are
imported inside the command functions so ``coilbot --help`` stays fast.

Any :class:`~coilbot.errors.CoilbotError` becomes one line on stderr and
exit status 2, never a traceback.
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


def _load_commands() -> None:
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        if not info.name.startswith("_"):
            importlib.import_module(f"{__name__}.{info.name}")


def fail(message: str) -> None:
    """Print one error line on stderr and exit with status 2."""
    typer.echo(f"coilbot: error: {message}", err=True)
    raise SystemExit(2)


def main(argv: list[str] | None = None) -> int:
    """Console-script entry point."""
    _load_commands()
    try:
        app(args=argv, standalone_mode=True)
    except CoilbotError as exc:
        fail(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)
    except SystemExit as exc:
        return int(exc.code or 0) if not isinstance(exc.code, str) else 2
    except KeyboardInterrupt:
        typer.echo("coilbot: interrupted", err=True)
        return 130
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
