"""``coilbot calibrate``: fit a rig file to closed-loop logs; and reading rig files for every command."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks
from coilbot.cli import _options, app
from coilbot.errors import BadInput

RIG_HELP = "Rig file (TOML, as `coilbot calibrate` writes): the physics of one rig (default: nominal)."


def load_rig_file(path: Path):
    """The :class:`~coilbot.physics.rig.RigFile` in ``path`` (``--rig``)."""
    from coilbot.physics.rig import read_rig_file

    return read_rig_file(path)


def read_logs(dirs: list[Path]):
    """One :class:`~coilbot.physics.calibrate.RigLog` per ``run --log`` directory."""
    from coilbot.physics.calibrate import parse_log

    logs = []
    for d in dirs:
        texts = []
        for name in ("phases.csv", "frames.csv"):
            f = Path(d) / name
            if not f.is_file():
                raise BadInput(f"log {d}: no {name}; give directories written by `coilbot run --log DIR`")
            texts.append(f.read_text(encoding="utf-8"))
        logs.append(parse_log(*texts, name=str(d)))
    return logs


@app.command()
def calibrate(
    logs: list[Path] = typer.Argument(..., help="Log directories of `coilbot run --log DIR --frame-interval S`."),
    out: Path = typer.Option(..., "--out", help="Rig file to write (.toml)."),
    board: int = typer.Option(11, "--board", help=_options.BOARD_HELP),
    gap_span: float = typer.Option(0.3, "--gap-span", help="Search the gap within nominal +- this, mm."),
    moment_scale: float = typer.Option(1.0, "--moment-scale", help="Magnet moment relative to the datasheet, held "
                                       "fixed (a single-robot log measures only moment x current)."),
    as_json: bool = typer.Option(False, "--json", help=_options.JSON_HELP),
) -> None:
    """Fit gap, drag, friction and current scale (with uncertainties) to closed-loop logs; write a rig file."""
    from coilbot.files import write_text
    from coilbot.layout import CoilArray
    from coilbot.physics.calibrate import calibrate as fit_rig
    from coilbot.physics.rig import Rig, RigFile, to_toml

    _options.out_file(out, (".toml",))
    _checks.positive_float(gap_span, "--gap-span", unit="mm")
    base = Rig(moment_scale=_checks.positive_float(moment_scale, "--moment-scale"))
    sim = base.simulator(CoilArray(board), gap_span=gap_span * 1e-3)
    res = fit_rig(read_logs(logs), sim, base=base)
    doc = RigFile(rig=res.rig, uncertainty=res.uncertainty).as_dict()
    doc["fit"] = {"logs": [str(d) for d in logs], "frames": res.frames, "rms_residual_mm": res.rms_residual * 1e3,
                  "fixed": "moment_scale, static_friction = kinetic_friction, latency_s, tracking_sigma_mm"}
    write_text(out, to_toml(doc))
    if as_json:
        typer.echo(json.dumps({"out": str(out), **doc}, allow_nan=False))
        return
    r, u = doc["rig"], doc["uncertainty"]
    for key in u:
        typer.echo(f"{key:18s} {r[key]:.5g} +- {u[key]:.2g}")
    typer.echo(f"rms residual {res.rms_residual * 1e3:.4f} mm over {res.frames} frames; wrote {out}")
