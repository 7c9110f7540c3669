"""``coilbot sweep``: run a command over settings and seeds; ``coilbot sweep report DIR`` summarises it.

One command with two forms, told apart by the first argument: the word
``report`` means the report form (so a spec file literally named
``report`` is run as ``coilbot sweep ./report``); anything else is the spec
to run: a TOML file, or the name of a spec shipped in
``coilbot/data/sweeps/`` when no such file exists.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Optional

import typer

from coilbot.cli import _options, app
from coilbot.errors import BadInput

REPORT = "report"


def coilbot_group():
    """The coilbot click group with every command loaded: what a sweep spec is checked against."""
    from coilbot.cli import _load_commands

    _load_commands()
    return typer.main.get_command(app)


@app.command()
def sweep(
    target: str = typer.Argument(..., metavar="SPEC.toml|report",
                                 help="Sweep spec (TOML file or shipped spec name), or `report`."),
    report_dir: Optional[Path] = typer.Argument(None, metavar="DIR", help="With `report`: the sweep's --out folder."),
    out: Optional[Path] = typer.Option(None, "--out", help="Sweep folder: trials/<id>/, results.csv, report.md."),
    ray: Optional[str] = typer.Option(None, "--ray", help="Run through Ray Tune: 'auto' (the running cluster) or an "
                                                          "address."),
    max_parallel: Optional[int] = typer.Option(None, "--max-parallel", help="Trials at a time (default: cores / "
                                                                            "threads per trial)."),
    resume: bool = typer.Option(False, "--resume", help="Continue the sweep in --out: skip trials that succeeded."),
    as_json: bool = typer.Option(False, "--json",
                                 help='Print {"trials", "ok", "failed", "skipped", "tables", ...} '
                                      '(report: {"report", "figure"}).'),
) -> None:
    """Run a command over a grid or random search of its options and seeds, locally or on Ray.

    `coilbot sweep SPEC.toml --out DIR` runs the trials (each a subprocess
    with its own run directory) and writes DIR/results.csv;
    `coilbot sweep report DIR` writes DIR/report.md and DIR/report.png.
    The word `report` always means the report (run a spec file named
    `report` as ./report); a SPEC that is not a file names a shipped spec
    (coilbot/data/sweeps/, e.g. paper_sarsa_seeds).
    """
    if target == REPORT:
        _report(report_dir, out=out, ray=ray, max_parallel=max_parallel, resume=resume, as_json=as_json)
        return
    if report_dir is not None:
        raise BadInput(f"unexpected argument {str(report_dir)!r}: `coilbot sweep SPEC.toml --out DIR` takes one spec "
                       "(`coilbot sweep report DIR` summarises a sweep)")
    if out is None:
        raise BadInput("coilbot sweep SPEC.toml needs --out DIR (the sweep folder)")
    from coilbot.sweep import shipped_spec

    _options.out_dir(out)
    from coilbot.sweep.runner import run_sweep
    from coilbot.sweep.spec import load_spec

    path = Path(target)
    spec = load_spec(path if path.exists() or path.suffix else shipped_spec(target), cli=coilbot_group())

    def progress(job, att) -> None:
        state = "ok" if att.ok else f"FAILED ({att.reason})"
        typer.echo(f"{job.trial.id}: {state} after {att.number} attempt(s), {att.seconds:.1f} s", err=True)

    summary = run_sweep(spec, out, ray=ray, max_parallel=max_parallel, resume=resume, on_done=progress)
    if as_json:
        typer.echo(json.dumps(summary.as_json()))
    else:
        typer.echo(f"{summary.trials} trials ({summary.skipped} already done): {summary.ok} ok, "
                   f"{summary.failed} not ok, in {summary.seconds:.1f} s ({summary.backend})")
        for p in summary.tables:
            typer.echo(f"wrote {p}")
    if summary.failed:
        raise typer.Exit(code=1)


def _report(report_dir: Optional[Path], *, out, ray, max_parallel, resume, as_json: bool) -> None:
    if report_dir is None:
        raise BadInput("coilbot sweep report needs the sweep folder: coilbot sweep report DIR")
    given = [flag for flag, v in (("--out", out), ("--ray", ray), ("--max-parallel", max_parallel),
                                  ("--resume", resume or None)) if v is not None]
    if given:
        raise BadInput(f"coilbot sweep report DIR takes no {given[0]} (it reads DIR/results.csv)")
    from coilbot.sweep.report import write_report

    text, paths = write_report(report_dir)
    if as_json:
        typer.echo(json.dumps({"report": str(paths[0]), "figure": str(paths[1])}))
    else:
        typer.echo(text, nl=False)
        for p in paths:
            typer.echo(f"wrote {p}")
