"""``coilbot reproduce``: the main job, every experiment of the seeds into ``results/``."""

from __future__ import annotations

import importlib
import time
from pathlib import Path

import typer

from coilbot.cli import _options, app


@app.command()
def reproduce(
    out: Path = typer.Option(Path("results"), "--out", help="Folder to write tables and figures to."),
    quick: bool = typer.Option(False, "--quick", help="Fewer seeds and rollouts: a fast look."),
    full: bool = typer.Option(False, "--full", help="Also retrain what is otherwise loaded from shipped files."),
    only: list[str] = typer.Option(None, "--only", help="Run only these steps (repeatable)."),
    as_json: bool = typer.Option(False, "--json", help='Print {"out", "steps": [{"name", "files", "wall_s"}]}.'),
) -> None:
    """Reproduce the lecture's examples and the paper's experiments on the built-in simulator."""
    from coilbot.errors import BadInput
    from coilbot.experiments import REPRODUCE_STEPS

    steps = list(only) if only else list(REPRODUCE_STEPS)
    unknown = [s for s in steps if s not in REPRODUCE_STEPS]
    if unknown:
        raise BadInput(f"unknown reproduce step(s) {', '.join(unknown)}; choose from {', '.join(REPRODUCE_STEPS)}")
    from coilbot.progress import LOGGER, Task

    _options.out_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    done = []
    with Task("reproduce: steps", len(steps)) as task:
        for name in steps:
            t = time.perf_counter()
            LOGGER.info("[%s] ...", name)
            task.update(len(done), note=name)
            module = importlib.import_module(f"coilbot.experiments.{name}")
            paths = module.reproduce(out, quick=quick, full=full)
            written += paths
            done.append({"name": name, "files": [str(p) for p in paths], "wall_s": round(time.perf_counter() - t, 3)})
            task.update(len(done))
            LOGGER.info("[%s] wrote %d file(s) in %.1f s", name, len(paths), time.perf_counter() - t)
    if as_json:
        import json

        typer.echo(json.dumps({"out": str(out), "steps": done}))
        return
    typer.echo(f"{len(written)} file(s) under {out}/:")
    for p in written:
        typer.echo(f"  {p}")
