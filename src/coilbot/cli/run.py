"""``coilbot run``: the closed loop on the virtual rig or on hardware."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks, limits
from coilbot.cli import _options, app
from coilbot.errors import BadInput


def load_policy(spec: str, lattice, goal: int):
    """``"dp"`` (value iteration to ``goal``), a DQN checkpoint directory, or a JSON file ``{state: action}``."""
    from coilbot.control.loop import dp_policy, policy_from_mapping
    from coilbot.files import read_json

    if spec == "dp":
        return dp_policy(lattice, goal)
    path = Path(spec)
    if path.is_dir() or path.suffix == ".safetensors":
        from coilbot.control.pixel_policy import CheckpointPolicy

        return CheckpointPolicy(path if path.is_dir() else path.parent, lattice, goal)
    if not path.exists():
        raise BadInput(f"--policy must be 'dp', a DQN checkpoint directory or a JSON policy file, got {spec!r} "
                       "(no such file)")
    doc = read_json(spec, "--policy file")
    mapping = doc.get("policy", doc) if isinstance(doc, dict) else None
    if not isinstance(mapping, dict):
        raise BadInput(f"policy file {spec} must hold {{state: action}} or {{'policy': {{state: action}}}} "
                       "(e.g. `coilbot learn --json` output)")
    return policy_from_mapping(mapping, lattice)


def load_intrinsics(path: str | None):
    """``(K (3, 3), dist)`` of a real camera from its JSON file (``--intrinsics``), finite numbers."""
    import numpy as np

    from coilbot.files import read_json

    if path is None:
        raise BadInput("a real camera needs --intrinsics FILE.json with its 'K' (3x3) and 'dist' (OpenCV order)")
    cal = read_json(path, "--intrinsics file")
    try:
        K, dist = np.asarray(cal["K"], float).reshape(3, 3), np.asarray(cal["dist"], float).ravel()
    except (KeyError, TypeError, ValueError) as exc:
        raise BadInput(f"--intrinsics {path}: need a JSON object with 'K' (3x3) and 'dist' "
                       f"({type(exc).__name__}: {exc})") from None
    if not (np.all(np.isfinite(K)) and np.all(np.isfinite(dist))):
        raise BadInput(f"--intrinsics {path}: 'K' and 'dist' must be finite numbers")
    return K, dist


def _board_map(map_file: str | None, lattice):
    """The board map of ``--map`` (None without one); BadInput unless it is for the board of ``lattice``."""
    from coilbot.hardware.board_map import load_board_map

    if not map_file:
        return None
    bm = load_board_map(map_file)
    if (bm.rows, bm.cols) != (lattice.rows, lattice.cols):
        fix = f"pass --board {bm.rows}" if bm.rows == bm.cols else "pass that board's --board-file"
        raise BadInput(f"--map {map_file} is for a {bm.rows}x{bm.cols} board, but the board is {lattice.dims}; {fix}")
    return bm


def closed_loop(*, policy: str, port: str, camera: str, start: int | None, goal: int | None, spec,
                board_map: str | None, max_steps: int, seed: int, intrinsics: str | None, log_dir: Path | None,
                rig=None, frame_interval: float | None = None):
    """Run the loop from the CLI arguments; return ``(LoopResult, written paths)``.

    ``spec`` is the :class:`~coilbot.boardfile.Board` of ``--board``/``--board-file``
    (:func:`~coilbot.cli._options.resolve_board`); ``rig`` a
    :class:`~coilbot.physics.rig.Rig` for the virtual rig's physics and camera.
    """
    from coilbot.experiments.closed_loop import Recorder, log_csv
    from coilbot.mdp.builders import paper_goal, paper_start

    _checks.seed(seed, "--seed")
    lat = spec.lattice
    start = lat.waypoint_number(*paper_start(lat)) if start is None else start
    goal = lat.waypoint_number(*paper_goal(lat)) if goal is None else goal
    for s in (start, goal):
        lat.waypoint_point(s)  # BadInput when out of range
    pol = load_policy(policy, lat, goal)
    simulated = camera == "sim"
    if simulated != (port == "virtual"):
        raise BadInput("--camera sim shows the simulated robot, which only --port virtual moves: use both or neither")
    if simulated:
        from coilbot.control.loop import VirtualRig

        bm = _board_map(board_map, lat) or spec.virtual_map()
        sim = spec.simulator()
        sim = sim if rig is None else rig.simulator(spec.coils, base=sim.robot)
        with VirtualRig(spec.coils, start, seed=seed, board_map=bm, sim=sim, params=spec.params(),
                        rig=rig) as vrig:
            rec = Recorder() if log_dir else None
            result = vrig.run(pol, goal, max_steps=max_steps, on_frame=rec, frame_interval=frame_interval)
    else:
        import time

        from coilbot.control.loop import HARDWARE_PERIOD, run_loop
        from coilbot.hardware.board import CoilBoard
        from coilbot.hardware.camera import OpenCVCamera
        from coilbot.hardware.tracker import Tracker

        K, dist = load_intrinsics(intrinsics)
        bm = _board_map(board_map, lat) or spec.board_map
        if bm is None:
            raise BadInput(f"a real {lat.dims} board needs its wiring: give --map FILE.toml or a board file with [map]")
        cam = OpenCVCamera(camera)
        try:
            tracker = Tracker(lat, K, dist)
            tracker.calibrate(cam.read())
            rec = Recorder() if log_dir else None
            with CoilBoard.open(port, bm) as dev:
                result = run_loop(dev, cam, tracker, lat, pol, goal, wait=time.sleep, period=HARDWARE_PERIOD,
                                  max_steps=max_steps, on_frame=rec, clock=time.monotonic, params=spec.params(),
                                  polarity=spec.robot.polarity, frame_interval=frame_interval)
        finally:
            cam.close()
    if not log_dir:
        return result, []
    from coilbot.files import write_text
    from coilbot.physics.calibrate import frames_csv, phases_csv

    extra = [write_text(log_dir / "phases.csv", phases_csv(result.phases)),  # for `coilbot calibrate`
             write_text(log_dir / "frames.csv", frames_csv(result.frames))]
    return result, _write_log(log_dir, log_csv(result.log), rec) + extra


def joint_closed_loop(robots: list[str], *, port: str, camera: str, size: int, board_map: str | None,
                      max_steps: int, seed: int, log_dir: Path | None):
    """Several robots (``--robot S:G`` repeated) on the virtual rig; return ``(JointLoopResult, written paths)``."""
    from coilbot.cli.plan import parse_robot
    from coilbot.control.loop import VirtualRig
    from coilbot.experiments.multi_robot import joint_log_csv, joint_recorder
    from coilbot.hardware.board_map import load_board_map

    if port != "virtual" or camera != "sim":
        raise BadInput("several robots run on the virtual rig only (the virtual port and --camera sim) for now")
    from coilbot.control.joint import joint_planner
    from coilbot.planning.mapf import PhysicsRule

    pairs = [parse_robot(r) for r in robots]
    starts, goals = [s for s, _ in pairs], [g for _, g in pairs]
    rule = PhysicsRule.for_board(size)
    for i, (s, g) in enumerate(pairs):
        rule.graph.node(s, f"start of robot {i}"), rule.graph.node(g, f"goal of robot {i}")
    rule.check_robots(starts, goals)
    bm = load_board_map(board_map) if board_map else None
    rec = joint_recorder() if log_dir else None
    with VirtualRig(size, starts, seed=seed, board_map=bm) as rig:
        result = rig.run_joint(goals, joint_planner(size, goals, rule=rule), max_steps=max_steps, on_frame=rec)
    return result, (_write_log(log_dir, joint_log_csv(result.log), rec) if log_dir else [])


def _write_log(log_dir: Path, csv_text: str, recorder) -> list[Path]:
    """``run.csv`` and, when frames were recorded, ``run.avi`` in ``log_dir``; the written paths."""
    from coilbot.files import write_text

    paths = [write_text(log_dir / "run.csv", csv_text)]
    video = recorder.write_video(log_dir / "run.avi")
    return paths + ([video] if video is not None else [])


def _connection(ctx: typer.Context, port: str, board: str | None, size: int | None) -> tuple[str, int | None]:
    """``(port, board size or None)`` from the options, accepting 0.1's ``--board PORT`` and ``--size N``."""
    n = None if board is None else _options.board_size(board, "run --board PORT", "--port PORT")
    if board is not None and n is None:  # 0.1: --board named the connection
        if ctx.get_parameter_source("port").name == "COMMANDLINE":
            raise BadInput(f"--board is the board size (coils per side), got {board!r} beside --port {port}; "
                           f"drop --board {board}")
        port = board
    if size is not None:
        _options.deprecated("run --size N", "--board N")
        if n is not None and n != size:
            raise BadInput(f"--size {size} and --board {board} disagree; give only --board N")
        n = size
    return port, n


@app.command()
def run(
    ctx: typer.Context,
    policy: str = typer.Option("dp", "--policy",
                               help="'dp' (value iteration), a DQN checkpoint directory (train-dqn --out), or a JSON "
                                    "policy file ({state: action})."),
    port: str = typer.Option("virtual", "--port", help=_options.PORT_HELP),
    camera: str = typer.Option("sim", "--camera", help="'sim', a camera index, or a video file / URL."),
    start: int = typer.Option(None, "--start", help="Start state (paper number; default the centre of coil (N, N))."),
    goal: int = typer.Option(None, "--goal", help="Goal state (paper number; default the centre of coil (1, 1))."),
    board: str = typer.Option(None, "--board", help=_options.BOARD_HELP),
    board_file: Path = _options.board_file_option(),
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
    robot: list[str] = typer.Option(None, "--robot", help="START:GOAL of a robot; repeat for several (a joint plan "
                                    "under the physics-derived rule, executed phase by phase)."),
) -> None:
    """Closed loop: camera -> waypoint state -> policy -> coil pattern -> board, until the goal or a stop."""
    port, n = _connection(ctx, port, board, size)
    _checks.positive_int(max_steps, "--max-steps")
    if log_dir is not None:
        _options.out_dir(log_dir, "--log", files=("run.csv", "run.avi", "phases.csv", "frames.csv"))
    if n is not None:
        limits.board_size(n)
    from coilbot.cli.calibrate import load_rig_file

    if rig is not None and port != "virtual":
        raise BadInput(f"--rig sets the simulated rig's physics; it applies to --port virtual only, not {port}")
    if frame_interval is not None:
        _checks.positive_float(frame_interval, "--frame-interval", unit="s")
    spec = _options.resolve_board(n, board_file)
    if robot and len(robot) > 1:
        if board_file is not None:
            raise BadInput("several robots run on the paper's board physics for now: drop --board-file, give --board N")
        if rig is not None or frame_interval is not None:
            raise BadInput("--rig and --frame-interval apply to one robot; drop them for several --robot")
        _run_joint(robot, port, camera, spec.lattice.n, board_map, max_steps, seed, log_dir, as_json)
        return
    if robot:
        from coilbot.cli.plan import parse_robot

        if start is not None or goal is not None:
            raise BadInput("give the robot either with --start/--goal or with --robot START:GOAL, not both")
        start, goal = parse_robot(robot[0])
    result, paths = closed_loop(policy=policy, port=port, camera=camera, start=start, goal=goal, spec=spec,
                                board_map=board_map, max_steps=max_steps, seed=seed, intrinsics=intrinsics,
                                log_dir=log_dir, rig=None if rig is None else load_rig_file(rig).rig,
                                frame_interval=frame_interval)
    _report(result, paths, as_json, result.reached, [
        f"{'reached' if result.reached else 'stopped: ' + result.stop_reason} after {result.steps} moves, "
        f"final error {_mm(result.final_error_mm, 3)}",
        "path: " + " ".join(map(str, result.path)),
    ])


def _run_joint(robots, port, camera, size, board_map, max_steps, seed, log_dir, as_json) -> None:
    result, paths = joint_closed_loop(robots, port=port, camera=camera, size=size, board_map=board_map,
                                      max_steps=max_steps, seed=seed, log_dir=log_dir)
    _report(result, paths, as_json, all(result.reached), [
        f"{sum(result.reached)}/{len(robots)} robots reached their goals in {result.steps} phases "
        f"({result.stop_reason}); closest approach {_mm(result.min_separation_mm, 2)}, contacts {result.contacts}",
        *(f"robot {i}: {' '.join(map(str, p))}  (final error {_mm(e, 3)})"
          for i, (p, e) in enumerate(zip(result.paths, result.final_error_mm))),
    ])


def _mm(value: float | None, digits: int) -> str:
    return "n/a" if value is None else f"{value:.{digits}f} mm"


def _report(result, paths, as_json: bool, reached: bool, lines: list[str]) -> None:
    """Print a closed-loop result: its JSON, or ``lines`` then the files written; exit status 1 unless ``reached``."""
    if as_json:
        typer.echo(json.dumps(result.as_json(), allow_nan=False))
    else:
        for line in [*lines, *(f"wrote {p}" for p in paths)]:
            typer.echo(line)
    if not reached:
        raise typer.Exit(code=1)
