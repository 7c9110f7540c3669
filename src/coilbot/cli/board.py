"""``coilbot board``: write the paper's board file, show what a board file holds."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot.cli import _options, app
from coilbot.errors import BadInput

board = typer.Typer(help="Board files (TOML): the paper's PCB, or your own coils, magnet, oil, limits and wiring.",
                    no_args_is_help=True)
app.add_typer(board, name="board")


@board.command("init")
def init(
    out: Path = typer.Option(..., "--out", help="Board file to write (.toml)."),
    rows: int = typer.Option(None, "--rows", help="Coils per column (default 11: the paper's PCB and its wiring)."),
    cols: int = typer.Option(None, "--cols", help="Coils per row (default --rows)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace an existing --out."),
    as_json: bool = typer.Option(False, "--json", help="Print what was written as one JSON object (SI units)."),
) -> None:
    r"""Write the paper's board file: 11x11 coils, N52 discs in oil, its limits and wiring; edit it for your PCB.

    With --rows/--cols the same coils, magnet and oil on another grid, without wiring (a virtual rig
    generates one; a real board needs a \[map]).
    """
    import dataclasses

    from coilbot.boardfile import board_toml, paper_board
    from coilbot.files import write_text
    from coilbot.layout import CoilArray

    _options.out_file(out, (".toml",))
    if out.exists() and not overwrite:
        raise BadInput(f"--out {str(out)!r} exists; pass --overwrite to replace it")
    spec = paper_board()
    if rows is not None or cols is not None:
        r = 11 if rows is None else rows
        c = r if cols is None else cols
        coils = CoilArray(r, c)
        spec = paper_board(r) if r == c else dataclasses.replace(
            spec, name=f"the paper's coils, {coils.lattice.dims}, N52 disc robots in silicone oil", coils=coils,
            board_map=None)
    write_text(out, board_toml(spec))
    if as_json:
        typer.echo(json.dumps({"out": str(out), **spec.as_dict()}, allow_nan=False))
    else:
        typer.echo(f"wrote {out}: {spec.name} ({spec.lattice.dims} coils, {spec.lattice.n_waypoints} waypoints"
                   f"{'' if spec.board_map is None else ', ' + str(len(spec.board_map.units)) + ' control units'})")


@board.command("show")
def show(
    file: Path = typer.Argument(..., help="Board file (.toml)."),
    as_json: bool = typer.Option(False, "--json", help="Print the board as one JSON object (SI units)."),
) -> None:
    """Check a board file and show what it holds (lengths in mm)."""
    from coilbot.boardfile import load_board

    spec = load_board(file)
    d = spec.as_dict()
    if as_json:
        typer.echo(json.dumps(d, allow_nan=False))
        return
    c, m, f, lim = d["coils"], d["magnet"], d["fluid"], d["limits"]
    layers = ("1 layer" if c["layers"] == 1 else
              f"2 layers {c['layer_spacing_m'] * 1e3:g} mm apart, {c['second_layer']} circulation")
    drag = (f"{f['drag_N_s_per_m']:.4g} N s/m" + ("" if f["viscosity_Pa_s"] is None else
            f" (oil {f['viscosity_Pa_s']:g} Pa s on a {f['film_m'] * 1e6:g} um film)"))
    wiring = ("none (a virtual rig generates one)" if d["map"] is None else
              f"{d['map']['name']!r}, {d['map']['units']} units{' behind a mux' if d['map']['mux'] else ''}")
    lines = [
        f"{spec.name} ({file})",
        f"coils    {c['rows']} x {c['cols']} at {c['pitch_m'] * 1e3:g} mm, {c['size_m'] * 1e3:g} mm square, "
        f"{c['turns']} turns of {c['trace_width_m'] * 1e3:g} mm trace, {c['trace_gap_m'] * 1e3:g} mm gap, {layers}",
        f"waypoints {d['waypoints']}",
        f"magnet   {m['grade'] or 'disc'} {m['diameter_m'] * 1e3:g} x {m['thickness_m'] * 1e3:g} mm, "
        f"Br {m['remanence_T']:g} T, moment {m['moment_A_m2']:.3g} A m^2, {m['orientation']}, "
        f"{m['gap_m'] * 1e3:g} mm above the copper, weight in oil {m['weight_in_oil_N'] * 1e3:.3g} mN",
        f"drag     {drag}",
        f"limits   {lim['max_coil_current_A']:g} A a coil, {lim['max_total_current_A']:g} A in all; "
        f"patterns at {lim['pattern_current_A']:g} A",
        f"wiring   {wiring}",
    ]
    typer.echo("\n".join(lines))
