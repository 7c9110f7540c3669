"""``coilbot plan``: the paper's deterministic shortest path on the waypoint board, or a joint plan.

One robot (``--start/--goal`` or a single ``--robot S:G``): the paper's
backward recursion, as before.  Several ``--robot S:G``: a joint plan by
:func:`coilbot.planning.mapf.plan` under the rule derived from the physics
(:class:`~coilbot.planning.mapf.physics.PhysicsRule`: coil sharing and
simulated disturbance, per move type), or with ``--separation K`` under a
fixed separation of ``K`` lattice units (2.52 mm each on the paper's board).
"""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks, limits
from coilbot.cli import _options, app
from coilbot.errors import BadInput

Cost = _options.choices(
    "Cost", "Edge costs of ``coilbot plan``: one per move, or the centre-to-centre distance.",
    "steps", "distance",
)
Objective = _options.choices(
    "Objective", "What a multi-robot plan minimises: the sum of the robots' costs, or the last arrival.",
    "sum", "makespan",
)
Planner = _options.choices(
    "Planner", "The multi-robot planners; ``auto`` picks exact, CBS or prioritized by problem size.",
    "auto", "exact", "cbs", "prioritized",
)


def parse_robot(spec: str) -> tuple[int, int]:
    """``"S:G"`` -> (start, goal) paper state numbers."""
    try:
        s, g = spec.split(":")
        return int(s), int(g)
    except ValueError:
        raise BadInput(f"--robot takes START:GOAL in paper state numbers, e.g. 138:85; got {spec!r}") from None


def joint_plan(board, robots: list[tuple[int, int]], objective: str, planner: str, separation: float | None,
               obstacles: list[int], time_limit: float):
    """Joint plan of several robots on the waypoint graph of a square board's Lattice; (JointPlan, Graph).

    ``separation`` None: the physics-derived rule (the paper's coil pitch); else a fixed separation in lattice
    units.
    """
    from coilbot.planning.mapf import PhysicsRule, Problem, SeparationRule, board_graph, plan

    if board.rows != board.cols:
        raise BadInput(f"joint plans of several robots need a square board for now, this one is {board.dims}")
    graph = board_graph(board.n, obstacles, pitch=board.pitch)
    rule = PhysicsRule(graph, board.n) if separation is None else SeparationRule(graph, separation)
    if separation is None:
        rule.check_robots([s for s, _ in robots], [g for _, g in robots])
    problem = Problem.from_labels(rule, [s for s, _ in robots], [g for _, g in robots])
    return plan(problem, objective=objective, planner=planner, time_limit=time_limit), graph


def joint_json(result, graph) -> dict:
    """The CLI's JSON object of a joint plan."""
    from coilbot.planning.mapf.validate import min_separation

    sep = min_separation(graph, result.paths) * graph.unit_m * 1e3
    return {
        "paths": result.labels.tolist(),
        "makespan": result.makespan,
        "sum_of_costs": result.sum_of_costs,
        "planner": result.planner,
        "optimal": bool(result.optimal),
        "min_separation_mm": round(float(sep), 6),
    }


def plan_path(lat, start: int | None, goal: int | None, cost: str, obstacles: list[int]):
    """Run the planner on the board of Lattice ``lat`` with the paper's default start/goal filled in; a PathResult."""
    from coilbot.mdp.builders import paper_goal, paper_start
    from coilbot.planning.shortest_path import shortest_path

    start = lat.waypoint_number(*paper_start(lat)) if start is None else start
    goal = lat.waypoint_number(*paper_goal(lat)) if goal is None else goal
    return shortest_path(lat, start, goal, cost=cost, obstacles=obstacles)


@app.command()
def plan(
    board: int = typer.Option(None, "--board", help=_options.BOARD_HELP),
    board_file: Path = _options.board_file_option(),
    start: int = typer.Option(None, "--start", help="Start state, paper numbering (default: centre of the last coil)."),
    goal: int = typer.Option(None, "--goal", help="Goal state, paper numbering (default: centre of coil (1, 1))."),
    cost: Cost = typer.Option(
        Cost.distance, "--cost",
        help="Running cost: 'distance' from the predicted state to the goal (the paper's, lattice units) or 'steps'.",
    ),
    obstacle: list[int] = typer.Option(None, "--obstacle", help="Blocked states, paper numbering: --obstacle 100 101 "
                                                                "..."),
    robot: list[str] = typer.Option(
        None, "--robot", help="START:GOAL of one robot (paper numbering); repeat for a joint plan of several robots.",
    ),
    objective: Objective = typer.Option(Objective.sum, "--objective", help="Joint plans: sum of costs or makespan."),
    planner: Planner = typer.Option(
        Planner.auto, "--planner",
        help="Joint plans: auto (CBS up to 8 robots, else prioritized), exact, cbs or prioritized.",
    ),
    separation: float = typer.Option(
        None, "--separation",
        help="Joint plans: robots stay this many lattice units (2.52 mm each) apart at every instant, instead of "
        "the default rule derived from the physics (coil sharing and simulated disturbance, per move type).",
    ),
    time_limit: float = typer.Option(10.0, "--time-limit", help="Joint plans: planning time limit, seconds."),
    as_json: bool = typer.Option(
        False, "--json",
        help='Print {"path", "actions", "moves", "cost"} (one robot) or {"paths", "makespan", "sum_of_costs", '
        '"planner", "optimal", "min_separation_mm"} (several) as one JSON object.',
    ),
) -> None:
    """Optimal waypoint path by backward recursion, or a joint plan for several robots (--robot S:G repeated)."""
    if board is not None:
        limits.board_size(board)
    lat = _options.resolve_board(board, board_file).lattice
    robots = [parse_robot(r) for r in robot or []]
    if robots and (start is not None or goal is not None):
        raise BadInput("give robots either with --start/--goal (one robot) or with --robot START:GOAL, not both")
    if len(robots) > 1:
        _checks.positive_float(time_limit, "--time-limit", unit="s")
        _plan_joint(lat, robots, objective.value, planner.value, separation, list(obstacle or []), time_limit,
                    as_json)
        return
    if robots:
        start, goal = robots[0]
    res = plan_path(lat, start, goal, cost.value, list(obstacle or []))
    if as_json:
        typer.echo(json.dumps(res.to_json(), allow_nan=False))
        return
    from rich.console import Console
    from rich.table import Table

    typer.echo(
        f"{res.path[0]} -> {res.path[-1]} on the {lat.dims} board: {res.moves} move(s), "
        f"{cost.value} cost {res.cost:.6g}" + (f", obstacles {', '.join(map(str, obstacle))}" if obstacle else "")
    )
    table = Table()
    for col in ("step", "state", "(r, c)", "action"):
        table.add_column(col, justify="right" if col != "action" else "left")
    for k, (state, point) in enumerate(zip(res.path, res.points)):
        action = res.actions[k] if k < res.moves else "(goal)"
        table.add_row(str(k), str(state), f"({point[0]}, {point[1]})", action)
    Console().print(table)


def _plan_joint(board, robots, objective, planner, separation, obstacles, time_limit, as_json) -> None:
    result, graph = joint_plan(board, robots, objective, planner, separation, obstacles, time_limit)
    out = joint_json(result, graph)
    if as_json:
        typer.echo(json.dumps(out, allow_nan=False))
        return
    from rich.console import Console
    from rich.table import Table

    typer.echo(
        f"{len(robots)} robots on the {board.dims} board ({out['planner']}, "
        f"{'optimal' if out['optimal'] else 'not proved optimal'} for the {objective}): makespan {out['makespan']}, "
        f"sum of costs {out['sum_of_costs']}, closest approach {out['min_separation_mm']:.2f} mm"
    )
    table = Table()
    table.add_column("step", justify="right")
    for i in range(len(robots)):
        table.add_column(f"robot {i}", justify="right")
    for t in range(out["makespan"] + 1):
        table.add_row(str(t), *(str(p[t]) for p in out["paths"]))
    Console().print(table)
