"""``coilbot plan``: the paper's deterministic shortest path on the waypoint board."""

from __future__ import annotations

import json
from enum import Enum

import typer

from coilbot import limits
from coilbot.cli import app


class Cost(str, Enum):
    steps = "steps"
    distance = "distance"


def plan_path(board: int, start: int | None, goal: int | None, cost: str, obstacles: list[int]):
    """Run the planner with the paper's default start/goal filled in; return a PathResult."""
    from coilbot.layout import Lattice
    from coilbot.mdp.builders import paper_goal, paper_start
    from coilbot.planning.shortest_path import shortest_path

    lat = Lattice(board)
    start = lat.waypoint_number(*paper_start(board)) if start is None else start
    goal = lat.waypoint_number(*paper_goal(board)) if goal is None else goal
    return shortest_path(board, start, goal, cost=cost, obstacles=obstacles)


@app.command()
def plan(
    board: int = typer.Option(11, "--board", help="Coils per side (11 for the paper's PCB)."),
    start: int = typer.Option(None, "--start", help="Start state, paper numbering (default: centre of coil (n, n))."),
    goal: int = typer.Option(None, "--goal", help="Goal state, paper numbering (default: centre of coil (1, 1))."),
    cost: Cost = typer.Option(
        Cost.distance, "--cost",
        help="Running cost: 'distance' from the predicted state to the goal (the paper's, lattice units) or 'steps'.",
    ),
    obstacle: list[int] = typer.Option(None, "--obstacle", help="Blocked state, paper numbering; repeat for more."),
    as_json: bool = typer.Option(False, "--json", help='Print {"path", "actions", "moves", "cost"} as one JSON object.'),
) -> None:
    """Optimal waypoint path by backward recursion (free final time, obstacles blocked)."""
    limits.board_size(board)
    res = plan_path(board, start, goal, cost.value, list(obstacle or []))
    if as_json:
        typer.echo(json.dumps(res.to_json(), allow_nan=False))
        return
    from rich.console import Console
    from rich.table import Table

    typer.echo(
        f"{res.path[0]} -> {res.path[-1]} on the {board}x{board} board: {res.moves} move(s), "
        f"{cost.value} cost {res.cost:.6g}" + (f", obstacles {', '.join(map(str, obstacle))}" if obstacle else "")
    )
    table = Table()
    for col in ("step", "state", "(r, c)", "action"):
        table.add_column(col, justify="right" if col != "action" else "left")
    for k, (state, point) in enumerate(zip(res.path, res.points)):
        action = res.actions[k] if k < res.moves else "(goal)"
        table.add_row(str(k), str(state), f"({point[0]}, {point[1]})", action)
    Console().print(table)
