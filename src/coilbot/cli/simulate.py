"""``coilbot simulate``: animate a robot following a waypoint path through the actuation patterns."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks, limits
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


def frame_count(duration: float, *, fps: int, speed: float) -> int:
    """Frames of an animation of ``duration`` simulated seconds; BadInput over :data:`coilbot.limits.FRAMES`."""
    frames = int(duration * fps / speed) + 2  # one every speed/fps seconds, and the end
    limit = limits.FRAMES.value()
    if frames > limit:
        raise BadInput(f"--speed {speed:g} at --fps {fps} would render {frames:,} frames for {duration:.3g} s "
                       f"simulated, "
                       f"over the limit of {limit:,}; raise --speed or lower --fps ({limits.FRAMES.fix()})")
    return frames


def check_moves(lat, states: list[int]) -> list[tuple[int, int]]:
    """Lattice points of ``states``; BadInput naming the legal next states when a step is not one diagonal move."""
    from coilbot.layout import WAYPOINT_ACTIONS

    points = [lat.waypoint_point(s) for s in states]
    board = f"--board {lat.rows}" if lat.rows == lat.cols else "--board-file FILE"
    for (a, p), (b, _) in zip(zip(states, points), zip(states[1:], points[1:])):
        reach = {}
        for name in WAYPOINT_ACTIONS:
            t = lat.step(*p, name)
            if name != "STAY" and lat.contains(*t):
                reach[lat.waypoint_number(*t)] = name
        if b not in reach:
            options = ", ".join(f"{s} ({name})" for s, name in sorted(reach.items()))
            raise BadInput(f"--path {a} -> {b} is not one diagonal move; from {a} one move reaches {options}. "
                           f"`coilbot plan {board} --start {a} --goal {b}` prints a legal path")
    return points


def render_gif(sim, run, out: Path, *, params=None, fps: int = 10, speed: float = 2.0) -> Path:
    """Write an animated GIF of a :class:`~coilbot.actuation.PathRun` (robot 0) atomically.

    ``sim`` is the simulator that ran it; each frame shows which coils its
    patterns (``params``) energise at that instant (:func:`coilbot.plots.path_animation`).
    """
    from matplotlib.animation import FuncAnimation

    from coilbot import plots
    from coilbot.actuation import DEFAULT_PARAMS, pattern_for_move
    from coilbot.progress import Task

    params = DEFAULT_PARAMS if params is None else params
    patterns = [pattern_for_move(sim.coils, tuple(p), a, params=params, polarity=sim.robot.polarity)
                for p, a in zip(run.points[:-1], run.actions)]
    fig, draw, frames = plots.path_animation(sim.coils.lattice, run, patterns, max_current=sim.coils.max_current,
                                             fps=fps, speed=speed, radius=sim.robot.magnet.radius)
    task = Task("simulate: GIF frames", len(frames))

    def frame(k):
        task.update(k + 1)
        return draw(k)

    anim = FuncAnimation(fig, frame, frames=len(frames), blit=False)
    with task:
        return plots.save_animation(fig, anim, out, fps=fps)


@app.command()
def simulate(
    board: int = typer.Option(None, "--board", help=_options.BOARD_HELP),
    board_file: Path = _options.board_file_option(),
    path: list[str] = typer.Option(None, "--path",
                                   help="States along the path, paper numbering: --path 138 149 160 ..."),
    out: Path = typer.Option(..., "--out", help="Animated GIF to write."),
    noise: str = typer.Option("nominal", "--noise",
                              help="'nominal' (0.2 mm start, 5 % currents, 5 % moment) or 'none'."),
    seed: int = typer.Option(0, "--seed", help="Random seed of the noise."),
    fps: int = typer.Option(10, "--fps", help="Frames per second of the GIF."),
    speed: float = typer.Option(2.0, "--speed", help="Simulated seconds per second of animation."),
    rig: Path = typer.Option(None, "--rig", help="Rig file (TOML, as `coilbot calibrate` writes) for the physics."),
    as_json: bool = typer.Option(False, "--json", help="Print the deviation summary as one JSON object."),
) -> None:
    """Animate the robot following a waypoint path through the coil actuation patterns."""
    from coilbot.actuation import path_duration, simulate_path
    from coilbot.physics.simulator import NO_NOISE, NOMINAL_NOISE

    if board is not None:
        limits.board_size(board)
    states = _parse_path(path)
    _checks.choice(noise, "--noise", ("nominal", "none"))
    _checks.positive_int(fps, "--fps")
    _checks.positive_float(speed, "--speed")
    _checks.seed(seed, "--seed")
    _options.out_file(out, (".gif",))
    spec = _options.resolve_board(board, board_file)
    lat = spec.lattice
    points = check_moves(lat, states)
    sim = spec.simulator()
    if rig is not None:
        from coilbot.cli.calibrate import load_rig_file

        sim = load_rig_file(rig).rig.simulator(spec.coils, base=sim.robot)
    frame_count(path_duration(sim.coils, points, params=spec.params()), fps=fps, speed=speed)
    run = simulate_path(sim, points, rollouts=1, noise=NOMINAL_NOISE if noise == "nominal" else NO_NOISE, seed=seed,
                        params=spec.params())
    render_gif(sim, run, out, params=spec.params(), fps=fps, speed=speed)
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
