"""``coilbot bench``: the named multi-robot benchmark suite (:mod:`coilbot.bench`)."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks
from coilbot.cli import _options, app

Controller = _options.choices(
    "Controller", "The controllers ``--controller`` may name (:data:`coilbot.bench.CONTROLLERS`).",
    "exact", "cbs", "prioritized", "iql", "jal", "dqn",
)

Model = _options.choices("Model", "The models ``--model`` may name (:data:`coilbot.bench.MODELS`).", "waypoint", "sim")


@app.command()
def bench(
    task: list[str] = typer.Argument(None, help="Task names (default: every task; see --list)."),
    quick: bool = typer.Option(False, "--quick", help="The quick suite: fewer instances, shorter training."),
    controller: list[Controller] = typer.Option(None, "--controller", help="Run only these controllers (repeat)."),
    model: list[Model] = typer.Option(None, "--model", help="Measure only on these models (repeat)."),
    seed: int = typer.Option(0, "--seed", help="Offset of the random instances' seeds and the learners' seed."),
    out: Path = typer.Option(None, "--out", help="Also write bench.md and bench.json into this folder."),
    list_tasks: bool = typer.Option(False, "--list", help="List the tasks and exit."),
    as_json: bool = typer.Option(False, "--json", help=_options.JSON_HELP
                                 + " The results document (docs/bench_schema.json)."),
) -> None:
    """Joint planners and learned policies on named multi-robot tasks: one metrics record for every controller."""
    from coilbot.bench import MODELS, TASKS, run_suite
    from coilbot.experiments.bench import markdown

    if list_tasks:
        for t in TASKS.values():
            typer.echo(f"{t.name:18s} {t.board}x{t.board}, {t.n_robots} robots: {t.description}")
        return
    _checks.seed(seed, "--seed")
    if out is not None:
        _options.out_dir(out)
    doc = run_suite(task or [], quick=quick, controllers=[c.value for c in controller or []],
                    models=[m.value for m in model] if model else MODELS, seed=seed)
    if out is not None:
        write_results(doc, out)
    if as_json:
        typer.echo(json.dumps(doc, allow_nan=False))
    else:
        typer.echo(markdown(doc))


def write_results(doc: dict, out: Path) -> list[Path]:
    """``bench.json`` and ``bench.md`` of a results document under ``out``."""
    from coilbot.experiments.bench import write_bench

    return write_bench(doc, Path(out))
