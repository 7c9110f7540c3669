"""``coilbot hw``: the virtual coil controller and the hardware self-test."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import typer

from coilbot.cli import _options, app
from coilbot.errors import BadInput, CoilbotError, HardwareError

hw = typer.Typer(help="Coil controller: virtual board and self-test.", no_args_is_help=True)
app.add_typer(hw, name="hw")


def board_map_of(command: str, board: str | None, board_map: str | None, board_file: Path | None = None, *,
                 virtual: bool = False):
    """The :class:`BoardMap` of ``--map`` (or 0.1's ``--board MAP``), ``--board-file``, or ``--board N``'s shipped one.

    A virtual board may run a board file without wiring on its generated map; a real one needs the file's [map].
    """
    from coilbot.hardware.board_map import default_board_map, load_board_map

    n = None if board is None else _options.board_size(board, f"hw {command} --board MAP", "--map MAP")
    if board is not None and n is None:
        if board_map is not None:
            raise BadInput(f"--board is the board size (coils per side), got {board!r} beside --map {board_map}; "
                           f"drop --board {board}")
        board_map = board
    if board_file is not None:
        if board_map is not None:
            raise BadInput(f"give the board map with --map MAP or --board-file FILE, not both (got --map {board_map})")
        spec = _options.resolve_board(n, board_file)
        if virtual:
            return spec.virtual_map()
        if spec.board_map is None:
            raise BadInput(f"the board file {board_file} has no [map]: a real board needs its wiring; "
                           "add a [map] section or give --map FILE.toml")
        return spec.board_map
    if board_map is not None:
        bm = load_board_map(board_map)
        if n is not None and (bm.rows, bm.cols) != (n, n):
            raise BadInput(f"--map {board_map} is a {bm.rows}x{bm.cols} board, but --board says {n}; drop one")
        return bm
    return default_board_map(11 if n is None else n)


@hw.command("virtual")
def virtual(
    board: str = typer.Option(None, "--board", help=_options.BOARD_HELP + " Default 11."),
    board_map: str = typer.Option(None, "--map", help=_options.MAP_HELP),
    board_file: Path = _options.board_file_option(),
    link: Path = typer.Option(None, "--link", help="Symlink this path to the pseudo-terminal (e.g. /tmp/coilbot-tty)."),
    listen: int = typer.Option(
        None, "--listen", help="Also serve on TCP 127.0.0.1:N (0: any free port); clients use --port socket://127.0.0.1:N."),
    port: int = typer.Option(None, "--port", hidden=True, help="Deprecated spelling of --listen N."),
    duration: float = typer.Option(None, "--duration", help="Stop after this many seconds (default: until Ctrl-C)."),
    as_json: bool = typer.Option(False, "--json", help='Print {"map", "pty", "link", "port"} (the --port values '
                                 "that reach it) as one JSON line once serving."),
):
    """Serve a virtual controller (firmware + PCA9685/SX1509 models) on a pty and optionally TCP."""
    from coilbot.hardware.virtual_board import VirtualBoard, VirtualBoardServer

    import signal

    if port is not None:
        _options.deprecated("hw virtual --port N", "--listen N")
        if listen is not None and listen != port:
            raise BadInput(f"--port {port} and --listen {listen} disagree; give only --listen N")
        listen = port
    if listen is not None and not 0 <= listen < 65536:
        raise BadInput(f"--listen must be a TCP port in 0..65535, got {listen}")
    bm = board_map_of("virtual", board, board_map, board_file, virtual=True)
    server = VirtualBoardServer(VirtualBoard(bm))

    def _stop(signum, frame):
        raise KeyboardInterrupt  # unwind to `finally`: close the pty, remove the --link symlink

    signal.signal(signal.SIGTERM, _stop)
    try:
        path = server.serve_pty(link)
        url = None if listen is None else f"socket://127.0.0.1:{server.serve_tcp(listen)}"
        if as_json:
            typer.echo(json.dumps({"map": bm.name, "pty": str(path), "link": None if link is None else str(link),
                                   "port": url}))
        else:
            typer.echo(f"virtual board {bm.name!r} on {path}" + (f" (link {link})" if link else ""))
            if url is not None:
                typer.echo(f"virtual board {bm.name!r} on {url}")
        sys.stdout.flush()
        deadline = None if duration is None else time.monotonic() + duration
        while deadline is None or time.monotonic() < deadline:
            time.sleep(0.05)
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()


def _test_duty(board_map, test_current: float) -> int:
    """Duty counts of the self-test current; BadInput unless it is a current the board may drive, above zero."""
    from coilbot.hardware.protocol import MAX_DUTY

    limit, full_scale = board_map.max_coil_current, board_map.full_scale_current
    if not (math.isfinite(test_current) and 0 < test_current <= limit):
        raise BadInput(f"--current must be a number of amperes in (0, {limit}] (the per-coil limit of board "
                       f"{board_map.name!r}), got {test_current}")
    duty = board_map.duty(test_current)
    if duty == 0:
        raise BadInput(f"--current {test_current} A rounds to duty 0 of {MAX_DUTY} at the {full_scale} A full "
                       f"scale; use more than {full_scale / (2 * MAX_DUTY):.3g} A")
    return duty


def self_test(port: str, board_map, *, test_current: float = 0.2) -> list[dict]:
    """Run the self-test; return one row per step ``{"step", "ok", "detail"}``.

    ``board_map`` is a :class:`~coilbot.hardware.board_map.BoardMap`.  Bad input
    (``test_current``) and a port that cannot be opened raise
    :class:`~coilbot.errors.CoilbotError`; a board that fails a step gives a row with ``ok`` false.
    """
    from coilbot.hardware import protocol as P
    from coilbot.hardware.board import CoilBoard, SerialTransport

    duty = _test_duty(board_map, test_current)
    rows: list[dict] = []

    def row(step: str, ok: bool, detail: str) -> bool:
        rows.append({"step": step, "ok": bool(ok), "detail": detail})
        return ok

    transport = SerialTransport(port)
    row("open", True, port)
    # handle_signals: SIGTERM, SIGHUP or SIGQUIT mid-test unwind through `finally`, which sends ALL_OFF.
    dev = CoilBoard(transport, board_map, keepalive=None)
    try:
        try:
            info = dev.hello()
            row("hello", True, f"protocol {info.protocol}, firmware {'.'.join(map(str, info.firmware))}, "
                f"{info.max_units} units, watchdog {info.watchdog_ms} ms")
        except HardwareError as exc:
            row("hello", False, str(exc))
            return rows
        try:
            dev.configure()
            lim = dev.firmware_limits
            row("configure", True, f"{len(board_map.units)} units; " + (
                f"firmware limits {lim.max_coil_duty} duty counts per coil, {lim.max_total_duty} in total"
                if lim else f"firmware {'.'.join(map(str, info.firmware))} enforces no current limits (host only)"))
        except HardwareError as exc:
            row("configure", False, str(exc))
            return rows
        bad = []
        for (r, c), coil in sorted(board_map.coils.items()):
            sign = 1 if (r + c) % 2 == 0 else -1
            dev.set_currents({(r, c): sign * test_current})
            readback = dev.read_unit(coil.unit)
            want = [(0, 0)] * P.CHANNELS_PER_UNIT
            want[coil.channel] = (1 if sign > 0 else 0, duty)
            if readback != want:
                bad.append((r, c))
        row("each coil", not bad, f"{len(board_map.coils)} coils at {test_current} A, read back"
            + (f"; wrong: {bad[:5]}" if bad else ""))
        dev.all_off()
        st = dev.status()
        row("all off", st.energised_coils == 0, f"{st.energised_coils} coils energised after ALL_OFF")
        first = sorted(board_map.coils)[0]
        dev.set_currents({first: test_current})
        t0 = time.monotonic()
        time.sleep(P.WATCHDOG_MS / 1000 + 0.15)  # no frames at all: the watchdog must act
        st = dev.status()
        row("watchdog", st.watchdog_tripped and st.energised_coils == 0,
            f"{'tripped' if st.watchdog_tripped else 'NOT tripped'}, {st.energised_coils} coils on "
            f"{time.monotonic() - t0:.2f} s after the last frame")
    except CoilbotError as exc:
        row("error", False, str(exc))
    finally:
        try:
            dev.close()
        except HardwareError as exc:
            row("close", False, str(exc))
    return rows


@hw.command("check")
def check(
    port: str = typer.Option(..., "--port", help="The controller: a serial port, pty path or socket://HOST:PORT."),
    board: str = typer.Option(None, "--board", help=_options.BOARD_HELP + " Default 11."),
    board_map: str = typer.Option(None, "--map", help=_options.MAP_HELP),
    board_file: Path = _options.board_file_option(),
    current: float = typer.Option(0.2, "--current", help="Test current per coil, A."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object instead of a table."),
):
    """Self-test a controller: hello, configure, each coil, all-off, watchdog.

    Exit 0 if every step passed, 1 if the board failed one (summary on stderr), 2 on bad input.
    """
    bm = board_map_of("check", board, board_map, board_file)
    rows = self_test(port, bm, test_current=current)
    failed = [r for r in rows if not r["ok"]]
    ok = not failed and any(r["step"] == "watchdog" for r in rows)
    if as_json:
        size = bm.rows if bm.rows == bm.cols else f"{bm.rows}x{bm.cols}"
        typer.echo(json.dumps({"port": port, "map": bm.name, "board": size, "passed": ok, "steps": rows}))
    else:
        width = max(len(r["step"]) for r in rows)
        typer.echo(f"{'step':<{width}}  result  detail")
        for r in rows:
            typer.echo(f"{r['step']:<{width}}  {'PASS' if r['ok'] else 'FAIL':<6}  {r['detail']}")
        typer.echo("self-test passed" if ok else "self-test FAILED")
    if not ok:
        # A board that fails is not bad input: exit 1, the table above, one line here.
        first = f"first {failed[0]['step']!r}: {failed[0]['detail']}" if failed else "the watchdog step never ran"
        summary = f"coilbot: hw check failed on {port}: {len(failed)} of {len(rows)} steps failed, {first}"
        typer.echo(" ".join(summary.split()), err=True)
        raise typer.Exit(code=1)
