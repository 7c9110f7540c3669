"""A virtual coil controller: the firmware and its chips, served like a port.

:class:`VirtualBoard` wires :class:`~coilbot.hardware.firmware_model.FirmwareCore`
to register models of every PCA9685, SX1509 and the TCA9548A of a board
map, and reads the coil currents back from the chip registers, so what it
reports is what the electronics would drive.  :class:`VirtualBoardServer`
serves it on a pseudo-terminal (pyserial opens the slave path like a USB
port) or on TCP at 127.0.0.1 (``socket://127.0.0.1:PORT``), and runs the
watchdog in real time.

Coupling to a simulator is one injected callable, ``on_change(currents)``,
called with the (n, n) array of coil currents (A) whenever they change.
"""

from __future__ import annotations

import os
import select
import socket
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput, HardwareError
from coilbot.files import check_writable
from coilbot.hardware.board_map import BoardMap
from coilbot.hardware.chips import PCA9685, SX1509, TCA9548A, I2CBus
from coilbot.hardware.firmware_model import FirmwareCore


def build_bus(board: BoardMap, *, record: bool = False) -> tuple[I2CBus, dict[int, tuple[PCA9685, SX1509]]]:
    """Chip models for every unit of ``board`` on a bus (with the mux if any); ``record`` keeps an I2C log."""
    root, channels, chips = [], {}, {}
    for u in board.units:
        pair = (PCA9685(u.pca9685), SX1509(u.sx1509))
        chips[u.id] = pair
        (root if u.mux_channel is None else channels.setdefault(u.mux_channel, [])).extend(pair)
    mux = TCA9548A(board.mux_address) if board.mux_address is not None else None
    return I2CBus(root, mux, channels, record=record), chips


class VirtualBoard:
    """Firmware + chips of one board map, driven by bytes and a clock.

    Parameters
    ----------
    board : BoardMap
    on_change : callable, optional
        ``on_change(currents)`` with currents shape (rows, cols), amperes, row
        ``i-1`` and column ``j-1`` for coil ``(i, j)``; called after any
        change of the driven currents.
    """

    def __init__(self, board: BoardMap, on_change: Callable[[np.ndarray], None] | None = None):
        self.board = board
        self.bus, self.chips = build_bus(board)
        self.core = FirmwareCore(self.bus)
        self.on_change = on_change
        self._lock = threading.RLock()
        # Per unit: PCA channels, SX pins and flat (rows*cols, row-major) indices of its coils.
        self._wiring = []
        for u in board.units:
            ch = np.arange(len(u.coils))
            flat = np.array([(r - 1) * board.cols + (c - 1) for r, c in u.coils])
            self._wiring.append((u.id, ch, np.asarray(u.sx_pins)[ch], flat))
        self._last = self.currents()

    def currents(self) -> np.ndarray:
        """Coil currents read from the chip registers, shape (rows, cols), amperes."""
        with self._lock:
            out = np.zeros(self.board.rows * self.board.cols)
            for uid, ch, pins, flat in self._wiring:
                pca, sx = self.chips[uid]
                sign = np.where(sx.levels()[pins], 1.0, -1.0)
                out[flat] = sign * pca.duties()[ch] * self.board.full_scale_current
            return out.reshape(self.board.rows, self.board.cols)

    def _changed(self) -> None:
        now = self.currents()
        if not np.array_equal(now, self._last):
            self._last = now
            if self.on_change is not None:
                self.on_change(now.copy())

    def receive(self, data: bytes, now_ms: int | None = None) -> bytes:
        """Feed host bytes at time ``now_ms`` (default: the clock, read under the lock); return the reply."""
        with self._lock:
            out = self.core.receive(data, _clock_ms() if now_ms is None else now_ms)
            self._changed()
            return out

    def tick(self, now_ms: int | None = None) -> None:
        """Advance the firmware clock (watchdog); default: the clock, read under the lock."""
        with self._lock:
            # A tick changes the currents only when the watchdog switches them off; reading every chip's registers
            # on each 5 ms tick otherwise cost the lab about a tenth of a core.
            if self.core.tick(_clock_ms() if now_ms is None else now_ms):
                self._changed()


def _clock_ms() -> int:
    """The firmware's millisecond clock (wraps at 2**32 like ``millis()``).

    Read it under the board's lock: with a pty and a TCP thread serving one
    board, a time read before another thread's frame but applied after it
    would look 49 days late to the watchdog and switch every coil off.
    """
    return int(time.monotonic() * 1000) & 0xFFFFFFFF


def check_link(link: str | os.PathLike) -> Path:
    """The path for the ``--link`` symlink: it must not exist, and its directory must accept new files."""
    link = Path(link)
    if link.exists() or link.is_symlink():
        kind = "a symlink" if link.is_symlink() else "a directory" if link.is_dir() else "a file"
        raise BadInput(f"--link {link} already exists ({kind}); remove it or choose another path")
    return check_writable(link, "--link")


def check_port(port, name: str = "--port") -> int:
    """A TCP port (option ``name`` in messages): 0 (any free port) to 65535."""
    return _checks.integer(port, name, minimum=0, maximum=65535, fix="0 picks any free port")


class VirtualBoardServer:
    """Serve a :class:`VirtualBoard` on a pty or TCP in a background thread.

    The firmware clock is ``time.monotonic()`` in milliseconds; the watchdog
    is checked every ``poll_s`` seconds.  Use as a context manager or call
    :meth:`stop`.
    """

    def __init__(self, board: VirtualBoard, *, poll_s: float = 0.005):
        self.board = board
        self.poll_s = poll_s
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._fds: list[int] = []
        self._sockets: list[socket.socket] = []
        self._link: tuple[Path, str] | None = None  # (the --link symlink, the pty it points to)
        self.last_rx: float | None = None  # monotonic time of the last bytes received

    # -- pseudo-terminal ----------------------------------------------------------

    def serve_pty(self, link: str | os.PathLike | None = None) -> str:
        """Open a pty; return the slave path (and symlink ``link`` to it).

        ``link`` must not exist (a symlink there is refused like anything else: it may be
        another server's); :meth:`stop` removes it only while it is still the symlink made here.
        """
        if link is not None:
            link = check_link(link)
        master, slave = os.openpty()
        tty.setraw(slave)  # no echo, no line editing: bytes pass through untouched
        path = os.ttyname(slave)
        # Keep the slave open so the master never sees a hang-up between clients.
        self._fds += [master, slave]
        if link is not None:
            try:
                os.symlink(path, link)
            except OSError as exc:
                raise BadInput(f"--link {link}: cannot create the symlink ({exc.strerror}); choose another "
                               f"path") from None
            self._link = (link, path)
        self._spawn(self._pty_loop, master)
        return path

    def _pty_loop(self, master: int) -> None:
        while not self._stop.is_set():
            ready, _, _ = select.select([master], [], [], self.poll_s)
            if ready:
                try:
                    data = os.read(master, 4096)
                except OSError:
                    data = b""
                if data:
                    self.last_rx = time.monotonic()
                    reply = self.board.receive(data)
                    if reply:
                        os.write(master, reply)
            self._tick()

    # -- TCP --------------------------------------------------------------------------

    def serve_tcp(self, port: int = 0) -> int:
        """Listen on 127.0.0.1:``port`` (0: any free port); return the port."""
        port = check_port(port)
        srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            srv.bind(("127.0.0.1", port))
        except OSError as exc:
            srv.close()
            raise HardwareError(f"cannot listen on 127.0.0.1:{port}: {exc.strerror}; pick another --port") from None
        srv.listen(1)
        srv.setblocking(False)
        self._sockets.append(srv)
        self._spawn(self._tcp_loop, srv)
        return srv.getsockname()[1]

    def _tcp_loop(self, srv: socket.socket) -> None:
        client: socket.socket | None = None
        while not self._stop.is_set():
            watch = [srv] + ([client] if client else [])
            ready, _, _ = select.select(watch, [], [], self.poll_s)
            if srv in ready:
                conn, _ = srv.accept()
                if client is not None:
                    client.close()  # one host at a time: the newest wins
                client = conn
                client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            elif client is not None and client in ready:
                try:
                    data = client.recv(4096)
                except OSError:
                    data = b""
                if not data:
                    client.close()
                    client = None
                else:
                    self.last_rx = time.monotonic()
                    reply = self.board.receive(data)
                    if reply:
                        try:
                            client.sendall(reply)
                        except OSError:
                            client.close()
                            client = None
            self._tick()
        if client is not None:
            client.close()

    # -- common -------------------------------------------------------------------------

    def _tick(self) -> None:
        self.board.tick()

    def _spawn(self, target, arg) -> None:
        t = threading.Thread(target=target, args=(arg,), daemon=True, name="coilbot-virtual-board")
        t.start()
        self._threads.append(t)

    def stop(self) -> None:
        """Stop the board's threads and close its file descriptors."""
        self._stop.set()
        for t in self._threads:
            t.join(timeout=2)
        for fd in self._fds:
            try:
                os.close(fd)
            except OSError:
                pass
        for s in self._sockets:
            s.close()
        if self._link is not None:
            link, path = self._link
            self._link = None
            try:
                ours = os.readlink(link) == path
            except OSError:  # removed or replaced by someone else meanwhile: leave it
                ours = False
            if ours:
                link.unlink()
        self._threads, self._fds, self._sockets = [], [], []

    def __enter__(self) -> VirtualBoardServer:
        return self

    def __exit__(self, *exc) -> None:
        self.stop()
