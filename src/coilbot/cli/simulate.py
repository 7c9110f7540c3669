"""``coilbot simulate``: animate a robot following a waypoint path through the actuation patterns."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks
from coilbot.cli import _options, app
from coilbot.errors import BadInput


def _parse_path(given: list[str] | None) -> list[int]:
    tokens = []
    for tok in list(given or []):
        tokens.extend(t for t in str(tok).replace(",", " ").split() if t)
    if not tokens:
        raise BadInput("--path needs at least two states in paper numbering, e.g. --path 138 149 160")
    out = []
    for t in tokens:
        if t.startswith("-"):
            raise BadInput(f"unexpected option {t!r} among the --path states; put --path last or check the spelling")
        try:
            out.append(int(t))
        except ValueError:
            raise BadInput(f"--path states must be integers (paper numbering), got {t!r}") from None
    if len(out) < 2:
        raise BadInput(f"--path needs at least two states, got {out}")
    return out


def check_moves(lat, states: list[int]) -> list[tuple[int, int]]:
    """Lattice points of ``states``; BadInput naming the legal next states when a step is not one diagonal move."""
    from coilbot.layout import WAYPOINT_ACTIONS

    points = [lat.waypoint_point(s) for s in states]
    for (a, p), (b, q) in zip(zip(states, points), zip(states[1:], points[1:])):
        reach = {}
        for name in WAYPOINT_ACTIONS:
            t = lat.step(*p, name)
            if name != "STAY" and lat.contains(*t):
                reach[lat.waypoint_number(*t)] = name
        if b not in reach:
            options = ", ".join(f"{s} ({name})" for s, name in sorted(reach.items()))
            raise BadInput(f"--path {a} -> {b} is not one diagonal move; from {a} one move reaches {options}. "
                           f"`coilbot plan --board {lat.n} --start {a} --goal {b}` prints a legal path")
    return points


def render_gif(board: int, run, out: Path, *, fps: int = 10, speed: float = 2.0) -> Path:
    """Write an animated GIF of a :class:`~coilbot.actuation.PathRun` (robot 0) atomically."""
    import numpy as np
    from matplotlib.animation import FuncAnimation
    from matplotlib.patches import Circle

    from coilbot import plots
    from coilbot.layout import Lattice
    from coilbot.progress import Task

    lat = Lattice(board)
    fig, ax = plots.plt.subplots(figsize=(5, 5), dpi=80)
    plots.board_axes(ax, lat)
    ideal = run.ideal * plots.MM
    ax.plot(ideal[:, 0], ideal[:, 1], "r--", lw=1, label="planned")
    plots.mark_start_goal(ax, lat, lat.waypoint_number(*run.points[0]), lat.waypoint_number(*run.points[-1]))
    (trail,) = ax.plot([], [], "b-", lw=1.2, label="simulated")
    robot = Circle((ideal[0, 0], ideal[0, 1]), 3.125 / 2, color="tab:blue", alpha=0.7, zorder=5)
    ax.add_patch(robot)
    title = ax.set_title("")
    ax.legend(loc="upper right", fontsize=7)
    times = run.times
    path = run.path[:, 0] * plots.MM
    frame_t = np.append(np.arange(0.0, times[-1], speed / fps), times[-1])  # always show the end
    idx = np.minimum(np.searchsorted(times, frame_t), len(times) - 1)

    task = Task("simulate: GIF frames", len(idx))

    def draw(k):
        i = idx[k]
        trail.set_data(path[: i + 1, 0], path[: i + 1, 1])
        robot.center = (path[i, 0], path[i, 1])
        title.set_text(f"t = {times[i]:.2f} s")
        task.update(k + 1)
        return trail, robot, title

    anim = FuncAnimation(fig, draw, frames=len(idx), blit=False)
    with task:
        return plots.save_animation(fig, anim, out, fps=fps)


@app.command()
def simulate(
    board: int = typer.Option(11, "--board", help=_options.BOARD_HELP),
    path: list[str] = typer.Option(None, "--path", help="States along the path, paper numbering: --path 138 149 160 ..."),
    out: Path = typer.Option(..., "--out", help="Animated GIF to write."),
    noise: str = typer.Option("nominal", "--noise", help="'nominal' (0.2 mm start, 5 % currents, 5 % moment) or 'none'."),
    seed: int = typer.Option(0, "--seed", help="Random seed of the noise."),
    fps: int = typer.Option(10, "--fps", help="Frames per second of the GIF."),
    speed: float = typer.Option(2.0, "--speed", help="Simulated seconds per second of animation."),
    rig: Path = typer.Option(None, "--rig", help="Rig file (TOML, as `coilbot calibrate` writes) for the physics."),
    as_json: bool = typer.Option(False, "--json", help="Print the deviation summary as one JSON object."),
) -> None:
    """Animate the robot following a waypoint path through the coil actuation patterns."""
    from coilbot.actuation import simulate_path
    from coilbot.layout import CoilArray, Lattice
    from coilbot.physics.simulator import NO_NOISE, NOMINAL_NOISE, Simulator

    states = _parse_path(path)
    _checks.choice(noise, "--noise", ("nominal", "none"))
    _checks.positive_int(fps, "--fps")
    _checks.positive_float(speed, "--speed")
    _options.out_file(out, (".gif",))
    lat = Lattice(board)
    points = check_moves(lat, states)
    if rig is None:
        sim = Simulator(CoilArray(board))
    else:
        from coilbot.cli.calibrate import load_rig_file

        sim = load_rig_file(rig).rig.simulator(CoilArray(board))
    run = simulate_path(sim, points, rollouts=1, noise=NOMINAL_NOISE if noise == "nominal" else NO_NOISE, seed=seed)
    render_gif(board, run, out, fps=fps, speed=speed)
    summary = {
        "path": states,
        "actions": list(run.actions),
        "duration_s": float(run.times[-1]),
        "max_arrival_error_mm": float(run.arrival_error[1:, 0].max() * 1e3),
        "final_error_mm": float(run.arrival_error[-1, 0] * 1e3),
        "max_cross_track_mm": float(run.cross_track[0] * 1e3),
        "pressed_down": bool(run.max_lift[0] < 0),
        "max_tipping_ratio": float(run.max_torque_ratio[0]),
        "out": str(out),
    }
    if as_json:
        typer.echo(json.dumps(summary, allow_nan=False))
    else:
        typer.echo(
            f"{states[0]} -> {states[-1]}: {len(states) - 1} move(s) in {summary['duration_s']:.2f} s, "
            f"arrival error <= {summary['max_arrival_error_mm']:.3f} mm, cross-track <= "
            f"{summary['max_cross_track_mm']:.3f} mm; wrote {out}"
        )
