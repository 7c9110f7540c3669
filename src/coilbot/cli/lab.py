"""``coilbot lab``: the browser dashboard of the rig."""

from __future__ import annotations

import typer

from coilbot import _checks
from coilbot.cli import app
from coilbot.errors import BadInput


def open_rig(*, board: int, port: str, camera: str, board_map: str | None, intrinsics: str | None,
             start: int | None, seed: int):
    """The rig the options name: the virtual rig for ``--port virtual --camera sim``, else the real one."""
    from coilbot.hardware.board_map import load_board_map
    from coilbot.lab.rig import hardware_rig, virtual_rig

    simulated = camera == "sim"
    if simulated != (port == "virtual"):
        raise BadInput("--camera sim shows the simulated robot, which only --port virtual moves: use both or neither")
    bm = load_board_map(board_map) if board_map else None
    if simulated:
        return virtual_rig(board, start, seed=seed, board_map=bm)
    if start is not None:
        raise BadInput("--start places the simulated robot; on the real rig the camera says where it is")
    from coilbot.cli.run import load_intrinsics

    K, dist = load_intrinsics(intrinsics)
    return hardware_rig(port, camera, K, dist, n=board, board_map=bm)


@app.command()
def lab(
    board: int = typer.Option(11, "--board", help="Coils per side (8 or 11 have shipped board maps; else --map)."),
    port: str = typer.Option("virtual", "--port", help="'virtual' or the controller's serial port / socket:// URL."),
    camera: str = typer.Option("sim", "--camera", help="'sim', a camera index, or a video file / URL."),
    host: str = typer.Option("127.0.0.1", "--host", help="Address to serve on (another than 127.0.0.1 exposes it)."),
    http_port: int = typer.Option(8765, "--http-port", help="TCP port of the page (0: any free port)."),
    token: str = typer.Option(None, "--token", help="Access token (default: a random one, printed at start)."),
    board_map: str = typer.Option(None, "--map", help="Board map TOML (default: the shipped map for --board)."),
    intrinsics: str = typer.Option(None, "--intrinsics", help="Camera intrinsics JSON (real camera only)."),
    start: int = typer.Option(None, "--start", help="Where the simulated robot starts (paper state number)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the simulated noise."),
    fps: float = typer.Option(12.0, "--fps", help="Frames read, tracked and sent per second."),
) -> None:
    """Serve a live operator page: camera with robots, goals and paths; coil currents; click to set a goal.

    Every request needs the printed token. Ctrl-C stops the server and switches every coil off.
    """
    import secrets

    import websockets  # noqa: F401 - uvicorn serves WebSockets only with it; missing, the CLI names the extra

    from coilbot.lab.server import bind_socket, check_token, create_app, uvicorn_server
    from coilbot.lab.session import LabSession

    token = check_token(token) if token is not None else secrets.token_urlsafe(24)
    _checks.integer(http_port, "--http-port", minimum=0, maximum=65535, fix="0 picks any free port")
    sock = bind_socket(host, http_port)
    try:
        rig = open_rig(board=board, port=port, camera=camera, board_map=board_map, intrinsics=intrinsics,
                       start=start, seed=seed)
        try:
            session = LabSession(rig, fps=fps)
        except BaseException:
            rig.close()
            raise
        try:
            session.open()
            server_app, _hub = create_app(session, token)
            shown = f"[{host}]" if ":" in host else host
            typer.echo(f"coilbot lab: http://{shown}:{sock.getsockname()[1]}/?token={token}")
            typer.echo(f"token: {token}")
            if host not in ("127.0.0.1", "localhost", "::1"):
                typer.echo(f"warning: serving on {host}: anyone who can reach it and has the token can drive the coils",
                           err=True)
            # uvicorn stops on Ctrl-C or SIGTERM, then re-raises the signal: KeyboardInterrupt or
            # SystemExit unwinds through the `finally` below like any other exit.
            uvicorn_server(server_app).run(sockets=[sock])
        finally:
            session.close()  # raises HardwareError when ALL_OFF could not be confirmed
            typer.echo("coilbot lab: stopped, every coil off", err=True)
    finally:
        sock.close()
