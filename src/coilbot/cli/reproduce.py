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
    """Reproduce the lecture's examples and the paper's experiments on the built-in simulator.

    OUT/run.json records the coilbot version, git commit, command line, seeds and quick/full mode.
    """
    from coilbot.errors import BadInput
    from coilbot.experiments import REPRODUCE_STEPS

    steps = list(only) if only else list(REPRODUCE_STEPS)
    unknown = [s for s in steps if s not in REPRODUCE_STEPS]
    if unknown:
        raise BadInput(f"unknown reproduce step(s) {', '.join(unknown)}; choose from {', '.join(REPRODUCE_STEPS)}")
    from coilbot.cli import ARGV
    from coilbot.files import write_json
    from coilbot.progress import LOGGER, Task
    from coilbot.runinfo import run_record

    _options.out_dir(out)
    out.mkdir(parents=True, exist_ok=True)
    modules = {name: importlib.import_module(f"coilbot.experiments.{name}") for name in steps}
    seeds = {name: m.run_seeds(quick) for name, m in modules.items() if hasattr(m, "run_seeds")}
    record = run_record(ARGV, seeds=sorted({s for v in seeds.values() for s in v}), mode="quick" if quick else "full",
                        full_retrain=full, steps=steps, seeds_by_step=seeds)
    write_json(out / "run.json", {**record, "finished": False})
    written: list[Path] = []
    done = []
    with Task("reproduce: steps", len(steps)) as task:
        for name in steps:
            t = time.perf_counter()
            LOGGER.info("[%s] ...", name)
            task.update(len(done), note=name)
            paths = modules[name].reproduce(out, quick=quick, full=full)
            written += paths
            done.append({"name": name, "files": [str(p) for p in paths], "wall_s": round(time.perf_counter() - t, 3)})
            task.update(len(done))
            LOGGER.info("[%s] wrote %d file(s) in %.1f s", name, len(paths), time.perf_counter() - t)
    written.append(write_json(out / "run.json", {**record, "finished": True, "results": done}))
    if as_json:
        import json

        typer.echo(json.dumps({"out": str(out), "steps": done}))
        return
    typer.echo(f"{len(written)} file(s) under {out}/:")
    for p in written:
        typer.echo(f"  {p}")
