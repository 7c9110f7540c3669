"""``coilbot run``: the closed loop on the virtual rig or on hardware."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks
from coilbot.cli import _options, app
from coilbot.errors import BadInput


def load_policy(spec: str, n: int, goal: int):
    """``"dp"`` (value iteration for ``goal``) or a JSON file with a ``policy`` object ``{state: action}``."""
    from coilbot.control.loop import dp_policy, policy_from_mapping
    from coilbot.layout import Lattice

    if spec == "dp":
        return dp_policy(n, goal)
    path = Path(spec)
    if not path.is_file():
        raise BadInput(f"--policy must be 'dp' or a JSON policy file, got {spec!r} (no such file)")
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise BadInput(f"policy file {spec} is not JSON: {exc}") from None
    mapping = doc.get("policy", doc) if isinstance(doc, dict) else None
    if not isinstance(mapping, dict):
        raise BadInput(f"policy file {spec} must hold {{state: action}} or {{'policy': {{state: action}}}} "
                       "(e.g. `coilbot learn --json` output)")
    return policy_from_mapping(mapping, Lattice(n))


def closed_loop(*, policy: str, port: str, camera: str, start: int | None, goal: int | None, size: int,
                board_map: str | None, max_steps: int, seed: int, intrinsics: str | None, log_dir: Path | None,
                rig=None, frame_interval: float | None = None):
    """Run the loop from the CLI arguments; return ``(LoopResult, written paths)``."""
    from coilbot.experiments.closed_loop import Recorder, log_csv
    from coilbot.layout import Lattice
    from coilbot.mdp.builders import paper_goal, paper_start

    lat = Lattice(size)
    start = lat.waypoint_number(*paper_start(size)) if start is None else start
    goal = lat.waypoint_number(*paper_goal(size)) if goal is None else goal
    for name, s in (("--start", start), ("--goal", goal)):
        lat.waypoint_point(s)  # BadInput when out of range
    pol = load_policy(policy, size, goal)
    simulated = camera == "sim"
    if simulated != (port == "virtual"):
        raise BadInput("--camera sim shows the simulated robot, which only --port virtual moves: use both or neither")
    if simulated:
        from coilbot.control.loop import VirtualRig
        from coilbot.hardware.board_map import load_board_map

        bm = load_board_map(board_map) if board_map else None
        with VirtualRig(size, start, seed=seed, board_map=bm, rig=rig) as vrig:
            rec = Recorder() if log_dir else None
            result = vrig.run(pol, goal, max_steps=max_steps, on_frame=rec, frame_interval=frame_interval)
    else:
        import time

        import numpy as np

        from coilbot.control.loop import HARDWARE_PERIOD, run_loop
        from coilbot.hardware.board import CoilBoard
        from coilbot.hardware.board_map import default_board_map, load_board_map
        from coilbot.hardware.camera import OpenCVCamera
        from coilbot.hardware.tracker import Tracker

        if intrinsics is None:
            raise BadInput("a real camera needs --intrinsics FILE.json with its 'K' (3x3) and 'dist' (OpenCV order)")
        try:
            cal = json.loads(Path(intrinsics).read_text(encoding="utf-8"))
            K, dist = np.asarray(cal["K"], float).reshape(3, 3), np.asarray(cal["dist"], float).ravel()
        except (OSError, KeyError, ValueError) as exc:
            raise BadInput(f"--intrinsics {intrinsics}: need a JSON file with 'K' and 'dist' ({exc})") from None
        bm = load_board_map(board_map) if board_map else default_board_map(size)
        cam = OpenCVCamera(camera)
        try:
            tracker = Tracker(lat, K, dist)
            tracker.calibrate(cam.read())
            rec = Recorder() if log_dir else None
            with CoilBoard.open(port, bm) as dev:
                result = run_loop(dev, cam, tracker, lat, pol, goal, wait=time.sleep, period=HARDWARE_PERIOD,
                                  max_steps=max_steps, on_frame=rec, clock=time.monotonic,
                                  frame_interval=frame_interval)
        finally:
            cam.close()
    paths = []
    if log_dir:
        from coilbot.files import write_text

        from coilbot.physics.calibrate import frames_csv, phases_csv

        paths.append(write_text(log_dir / "run.csv", log_csv(result.log)))
        paths.append(write_text(log_dir / "phases.csv", phases_csv(result.phases)))  # for `coilbot calibrate`
        paths.append(write_text(log_dir / "frames.csv", frames_csv(result.frames)))
        video = rec.write_video(log_dir / "run.avi")
        if video is not None:
            paths.append(video)
    return result, paths


def _connection(ctx: typer.Context, port: str, board: str, size: int | None) -> tuple[str, int]:
    """``(port, board size)`` from the options, accepting 0.1's ``--board PORT`` and ``--size N``."""
    n = _options.board_size(board, "run --board PORT", "--port PORT")
    size_given = n is not None and ctx.get_parameter_source("board").name == "COMMANDLINE"
    if n is None:  # 0.1: --board named the connection
        if ctx.get_parameter_source("port").name == "COMMANDLINE":
            raise BadInput(f"--board is the board size (coils per side), got {board!r} beside --port {port}; "
                           f"drop --board {board}")
        port, n = board, 11
    if size is not None:
        _options.deprecated("run --size N", "--board N")
        if size_given and n != size:
            raise BadInput(f"--size {size} and --board {board} disagree; give only --board N")
        n = size
    return port, n


@app.command()
def run(
    ctx: typer.Context,
    policy: str = typer.Option("dp", "--policy", help="'dp' (value iteration) or a JSON policy file ({state: action})."),
    port: str = typer.Option("virtual", "--port", help=_options.PORT_HELP),
    camera: str = typer.Option("sim", "--camera", help="'sim', a camera index, or a video file / URL."),
    start: int = typer.Option(None, "--start", help="Start state (paper number; default the centre of coil (N, N))."),
    goal: int = typer.Option(None, "--goal", help="Goal state (paper number; default the centre of coil (1, 1))."),
    board: str = typer.Option("11", "--board", help=_options.BOARD_HELP),
    size: int = typer.Option(None, "--size", hidden=True, help="Deprecated spelling of --board N."),
    board_map: str = typer.Option(None, "--map", help=_options.MAP_HELP),
    max_steps: int = typer.Option(60, "--max-steps", help="Moves before giving up."),
    seed: int = typer.Option(0, "--seed", help="Seed of the simulated noise."),
    intrinsics: str = typer.Option(None, "--intrinsics", help="Camera intrinsics JSON (real camera only)."),
    log_dir: Path = typer.Option(None, "--log", help="Write run.csv, phases.csv, frames.csv and run.avi here."),
    rig: Path = typer.Option(None, "--rig", help="Virtual rig: a rig file (TOML) for its physics and camera."),
    frame_interval: float = typer.Option(None, "--frame-interval", help="Also track a frame every S seconds "
                                         "during moves (calibration data for --log)."),
    as_json: bool = typer.Option(False, "--json", help='Print {"reached", "steps", "path", "final_error_mm", ...}.'),
) -> None:
    """Closed loop: camera -> waypoint state -> policy -> coil pattern -> board, until the goal or a stop."""
    port, n = _connection(ctx, port, board, size)
    _checks.positive_int(max_steps, "--max-steps")
    if log_dir is not None:
        _options.out_dir(log_dir, "--log")
    from coilbot.cli.calibrate import load_rig_file

    if rig is not None and port != "virtual":
        raise BadInput(f"--rig sets the simulated rig's physics; it applies to --port virtual only, not {port}")
    if frame_interval is not None:
        _checks.positive_float(frame_interval, "--frame-interval", unit="s")
    result, paths = closed_loop(policy=policy, port=port, camera=camera, start=start, goal=goal, size=n,
                                board_map=board_map, max_steps=max_steps, seed=seed, intrinsics=intrinsics,
                                log_dir=log_dir, rig=None if rig is None else load_rig_file(rig).rig,
                                frame_interval=frame_interval)
    if as_json:
        typer.echo(json.dumps(result.as_json(), allow_nan=False))
    else:
        err = "n/a" if result.final_error_mm is None else f"{result.final_error_mm:.3f} mm"
        typer.echo(f"{'reached' if result.reached else 'stopped: ' + result.stop_reason} after {result.steps} moves, "
                   f"final error {err}")
        typer.echo("path: " + " ".join(map(str, result.path)))
        for p in paths:
            typer.echo(f"wrote {p}")
    if not result.reached:
        raise typer.Exit(code=1)
