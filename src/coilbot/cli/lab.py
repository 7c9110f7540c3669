"""``coilbot lab``: the browser dashboard of the rig."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from coilbot import _checks
from coilbot.cli import _options, app
from coilbot.errors import BadInput, CoilbotError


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


def take_screenshot(out: Path, *, board: int, port: str, camera: str, start: int | None, seed: int) -> Path:
    """``--screenshot``: the page during a run on the virtual rig, as a PNG; CoilbotError without a browser."""
    from coilbot.lab.browser import browser_missing, screenshot

    _options.out_file(out, (".png",), "--screenshot")
    if (port, camera) != ("virtual", "sim"):
        raise BadInput(f"--screenshot shows a run on the virtual rig, got --port {port} --camera {camera}; "
                       "drop them (or give --port virtual --camera sim)")
    reason = browser_missing()
    if reason is not None:
        raise CoilbotError(f"--screenshot needs a browser: {reason}")
    return screenshot(out, n=board, start=start, seed=seed)


@app.command()
def lab(
    board: int = typer.Option(11, "--board", help=_options.BOARD_HELP + " 8 and 11 have shipped maps; else --map."),
    port: str = typer.Option("virtual", "--port", help=_options.PORT_HELP),
    camera: str = typer.Option("sim", "--camera", help="'sim', a camera index, or a video file / URL."),
    host: str = typer.Option("127.0.0.1", "--host", help="Address to serve on (another than 127.0.0.1 exposes it)."),
    http_port: int = typer.Option(8765, "--http-port", help="TCP port of the page (0: any free port)."),
    token: str = typer.Option(None, "--token", help="Access token (default: a random one, printed at start)."),
    board_map: str = typer.Option(None, "--map", help=_options.MAP_HELP),
    intrinsics: str = typer.Option(None, "--intrinsics", help="Camera intrinsics JSON (real camera only)."),
    start: int = typer.Option(None, "--start", help="Where the simulated robot starts (paper state number)."),
    seed: int = typer.Option(0, "--seed", help="Seed of the simulated noise."),
    fps: float = typer.Option(12.0, "--fps", help="Frames read, tracked and sent per second."),
    shot: Path = typer.Option(None, "--screenshot", help="Write a PNG of the page during a run on the virtual rig "
                              "(served on a free port, driven by chromium) and exit; serves nothing else."),
    as_json: bool = typer.Option(False, "--json", help='At start-up print {"url", "token", "host", "http_port", '
                                 '"board", "port", "camera", "fps"} as one JSON line instead of two text lines '
                                 '(with --screenshot: {"screenshot": path}).'),
) -> None:
    """Serve a live operator page: camera with robots, goals and paths; coil currents; click to set a goal.

    Every request needs the printed token. Ctrl-C stops the server and switches every coil off.
    With --json the start-up line is one JSON object (for scripts that open the page or its API).
    """
    import secrets

    import websockets  # noqa: F401 - uvicorn serves WebSockets only with it; missing, the CLI names the extra

    from coilbot.lab.server import bind_socket, check_token, create_app, uvicorn_server
    from coilbot.lab.session import LabSession

    if shot is not None:
        path = take_screenshot(shot, board=board, port=port, camera=camera, start=start, seed=seed)
        typer.echo(json.dumps({"screenshot": str(path)}) if as_json else f"wrote {path}")
        return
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
            shown, bound = (f"[{host}]" if ":" in host else host), sock.getsockname()[1]
            url = f"http://{shown}:{bound}/?token={token}"
            if as_json:
                typer.echo(json.dumps({"url": url, "token": token, "host": host, "http_port": bound, "board": board,
                                       "port": port, "camera": camera, "fps": fps}))
            else:
                typer.echo(f"coilbot lab: {url}")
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
