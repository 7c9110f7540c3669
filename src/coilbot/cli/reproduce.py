"""``coilbot reproduce``: the main job, every experiment of the seeds into ``results/``."""

from __future__ import annotations

import importlib
import time
from pathlib import Path

import typer

from coilbot.cli import app


@app.command()
def reproduce(
    out: Path = typer.Option(Path("results"), "--out", help="Folder to write tables and figures to."),
    quick: bool = typer.Option(False, "--quick", help="Fewer seeds and rollouts: a fast look."),
    full: bool = typer.Option(False, "--full", help="Also retrain what is otherwise loaded from shipped files."),
    only: list[str] = typer.Option(None, "--only", help="Run only these steps (repeatable)."),
) -> None:
    """Reproduce the lecture's examples and the paper's experiments on the built-in simulator."""
    from coilbot.errors import BadInput
    from coilbot.experiments import REPRODUCE_STEPS
    from coilbot.files import check_writable

    steps = list(only) if only else list(REPRODUCE_STEPS)
    unknown = [s for s in steps if s not in REPRODUCE_STEPS]
    if unknown:
        raise BadInput(f"unknown reproduce step(s) {', '.join(unknown)}; choose from {', '.join(REPRODUCE_STEPS)}")
    check_writable(out, "--out", directory=True)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for name in steps:
        t = time.perf_counter()
        typer.echo(f"[{name}] ...", err=True)
        module = importlib.import_module(f"coilbot.experiments.{name}")
        paths = module.reproduce(out, quick=quick, full=full)
        written += paths
        typer.echo(f"[{name}] wrote {len(paths)} file(s) in {time.perf_counter() - t:.1f} s", err=True)
    typer.echo(f"{len(written)} file(s) under {out}/:")
    for p in written:
        typer.echo(f"  {p}")
