"""Host-side driver of the coil controller.

:class:`CoilBoard` speaks the protocol of :mod:`coilbot.hardware.protocol`
over a *transport*: anything with ``write(data)``, ``read(n, timeout)`` and
``close()``.  :class:`SerialTransport` is the real one (pyserial's
``serial_for_url``, so ``/dev/ttyACM0``, a pty path and
``socket://127.0.0.1:PORT`` all work); tests script a fake.

Safety, in order of defence:

1. Current limits (per coil, total) are checked before anything is sent,
   and :meth:`CoilBoard.configure` hands them to the firmware (LIMITS),
   which refuses any frame over them even if the host is wrong.
2. Every exit path sends ALL_OFF: ``with CoilBoard(...)``, an ``atexit``
   hook, and SIGTERM, SIGHUP and SIGQUIT turned into ``SystemExit`` (SIGINT
   already raises ``KeyboardInterrupt``) so all unwind through the same path.
3. A keep-alive thread sends HEARTBEAT while coils are on; if the host dies,
   the firmware watchdog switches every coil off 500 ms after the last frame.
"""

from __future__ import annotations

import atexit
import signal
import threading
import time
import weakref
from collections.abc import Mapping
from typing import Protocol

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput, HardwareError
from coilbot.hardware import protocol as P
from coilbot.hardware.board_map import BoardMap
from coilbot.hardware.protocol import Cmd, Err


class Transport(Protocol):
    """A byte pipe to the controller."""

    name: str

    def write(self, data: bytes) -> None:
        """Send all of ``data``."""

    def read(self, n: int, timeout: float) -> bytes:
        """Up to ``n`` bytes; return as soon as any arrive, ``b""`` after ``timeout`` s."""

    def close(self) -> None:
        """Release the connection."""


class CurrentLimitError(BadInput, HardwareError):
    """A requested current exceeds a coil or supply limit; nothing was sent."""


class SerialTransport:
    """A pyserial port opened with ``serial.serial_for_url``."""

    POLL_S = 0.01

    def __init__(self, url: str, *, baudrate: int = 115200):
        import serial

        self.name = url
        try:
            # A short fixed read timeout, polled up to each request's deadline: changing
            # pyserial's timeout per call would reprogram the tty (tcsetattr) every read.
            self._ser = serial.serial_for_url(url, baudrate=baudrate, timeout=self.POLL_S, write_timeout=1.0)
        except (serial.SerialException, OSError, ValueError) as exc:
            raise HardwareError(f"cannot open serial port {url}: {exc}; check the cable and the --port value") from None
        self._exc = (serial.SerialException, OSError)

    def write(self, data: bytes) -> None:
        """Send all of ``data`` and flush it to the device."""
        try:
            self._ser.write(data)
            self._ser.flush()
        except self._exc as exc:
            raise HardwareError(f"serial port {self.name} failed while writing (unplugged?): {exc}") from None

    def read(self, n: int, timeout: float) -> bytes:
        """Up to ``n`` bytes; return as soon as any arrive, ``b""`` after ``timeout`` s."""
        deadline = time.monotonic() + max(timeout, 0.0)
        try:
            while True:
                waiting = self._ser.in_waiting
                data = self._ser.read(min(n, max(1, waiting)))
                if data or time.monotonic() >= deadline:
                    return data
        except self._exc as exc:
            raise HardwareError(f"serial port {self.name} failed while reading (unplugged?): {exc}") from None
        except TypeError as exc:  # pyserial on a closed socket: 'NoneType' has no attribute ...
            raise HardwareError(f"serial port {self.name} is closed: {exc}") from None

    def close(self) -> None:
        """Close the port; errors while closing are ignored (the port may be gone)."""
        try:
            self._ser.close()
        except self._exc:
            pass


_OPEN_BOARDS: weakref.WeakSet = weakref.WeakSet()


def _all_off_at_exit() -> None:
    for board in list(_OPEN_BOARDS):
        board.close()


atexit.register(_all_off_at_exit)


#: Signals whose default action would end the process without unwinding (SIGINT raises
#: KeyboardInterrupt already); while a board is open they raise SystemExit instead.
EXIT_SIGNALS = (signal.SIGTERM, signal.SIGHUP, signal.SIGQUIT)


def _signal_to_exit(signum, frame) -> None:
    # Unwind through context managers and atexit, which send ALL_OFF.
    raise SystemExit(128 + signum)


class CoilBoard:
    """Driver of one coil controller.

    Parameters
    ----------
    transport : Transport
    board : BoardMap
        Wiring and current limits.
    timeout : float
        Seconds to wait for each reply.
    retries : int
        Resends (same sequence number, so the firmware never runs a command
        twice) after a timeout or a damaged frame.
    keepalive : float or None
        Heartbeat period in seconds while coils are on (must be well under
        the 0.5 s watchdog); None disables it.
    handle_signals : bool
        Turn SIGTERM, SIGHUP and SIGQUIT into SystemExit while the board is
        open (main thread only).
    """

    def __init__(self, transport: Transport, board: BoardMap, *, timeout: float = 0.25, retries: int = 3,
                 keepalive: float | None = 0.15, handle_signals: bool = True):
        self.transport = transport
        self.board = board
        self.timeout = timeout
        self.retries = retries
        self.port = getattr(transport, "name", "<transport>")
        self._seq = 0
        self._lock = threading.RLock()
        self._splitter = P.FrameSplitter()
        self._energised = False
        self._closed = False
        self._stop = threading.Event()
        self._keepalive_thread = None
        self._old_handlers: dict = {}
        self.hello_info: P.Hello | None = None
        self.firmware_limits: P.Limits | None = None
        _OPEN_BOARDS.add(self)
        if handle_signals and threading.current_thread() is threading.main_thread():
            self._old_handlers = {sig: signal.signal(sig, _signal_to_exit) for sig in EXIT_SIGNALS}
        if keepalive is not None:
            _checks.in_range(keepalive, "keepalive", 0.0, P.WATCHDOG_MS / 2000, lo_open=True, hi_open=True, unit="s",
                             fix="the heartbeat must beat the firmware watchdog")
            self._keepalive_thread = threading.Thread(target=self._keepalive, args=(keepalive,), daemon=True)
            self._keepalive_thread.start()

    @classmethod
    def open(cls, port: str, board: BoardMap, **kwargs) -> CoilBoard:
        """Open ``port`` (device path, pty or ``socket://host:port``), say HELLO and configure every unit."""
        dev = cls(SerialTransport(port), board, **kwargs)
        try:
            dev.hello()
            dev.configure()
        except BaseException:
            dev.close(send_off=False)
            raise
        return dev

    # -- requests -----------------------------------------------------------------

    def request(self, cmd: Cmd, payload: bytes = b"") -> bytes:
        """Send one command; return the reply payload or raise HardwareError."""
        with self._lock:
            if self._closed:
                raise HardwareError(f"board on {self.port} is closed")
            self._seq = (self._seq + 1) & 0xFF
            seq = self._seq
            frame = P.encode_frame(seq, int(cmd), payload)
            for _attempt in range(self.retries + 1):
                self.transport.write(frame)
                reply = self._await(seq)
                if reply is None:
                    continue
                if reply.cmd == P.NAK:
                    known = len(reply.payload) == 2 and reply.payload[1] in Err._value2member_map_
                    code = Err(reply.payload[1]) if known else None
                    if code in P.LINK_ERRORS:
                        continue
                    name = code.name if code else f"code {reply.payload.hex()}"
                    raise HardwareError(f"board on {self.port} rejected {cmd.name}: {name}")
                if reply.cmd != (int(cmd) | P.REPLY_BIT):
                    raise HardwareError(f"board on {self.port} answered {cmd.name} with command {reply.cmd:#04x}")
                return reply.payload
            raise HardwareError(
                f"no valid reply from the board on {self.port} to {cmd.name} after {self.retries + 1} tries "
                f"({self.timeout} s each); is the firmware running at 115200 baud?"
            )

    def _await(self, seq: int) -> P.Frame | None:
        deadline = time.monotonic() + self.timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            data = self.transport.read(256, left)
            for encoded in self._splitter.feed(data):
                if encoded is None:
                    continue
                try:
                    frame = P.decode_frame(encoded)
                except P.ProtocolError:
                    continue  # damaged reply: wait for the timeout and resend
                if frame.seq == seq:
                    return frame
                if (frame.cmd == P.NAK and frame.seq == 0 and len(frame.payload) == 2
                        and frame.payload[1] in P.LINK_ERRORS):
                    return frame  # the firmware saw our frame damaged: resend now

    # -- commands ---------------------------------------------------------------------

    def hello(self) -> P.Hello:
        """Handshake; checks the protocol revision."""
        info = P.parse_hello(self.request(Cmd.HELLO))
        if info.protocol != P.PROTOCOL_VERSION:
            raise HardwareError(f"board on {self.port} speaks protocol {info.protocol}, coilbot speaks "
                                f"{P.PROTOCOL_VERSION}; reflash the firmware")
        with self._lock:
            self._seq = (info.next_seq - 1) & 0xFF  # continue inside the firmware's window
        self.hello_info = info
        return info

    def configure(self) -> None:
        """Hand the board map's current limits to the firmware, then send CONFIG_UNIT for every unit."""
        self.firmware_limits = self._configure_limits()
        for u in self.board.units:
            mux, ch, pca, sx, pins = self.board.config_fields(u)
            try:
                self.request(Cmd.CONFIG_UNIT, P.pack_config_unit(u.id, mux, ch, pca, sx, pins))
            except HardwareError as exc:
                raise HardwareError(f"{exc} while configuring unit {u.id} (PCA9685 {pca:#04x}, SX1509 {sx:#04x}); "
                                    f"check its I2C wiring and address jumpers") from None

    def _configure_limits(self) -> P.Limits | None:
        """Send LIMITS from the board map; None for firmware older than the command (host checks only)."""
        if self.hello_info is not None and self.hello_info.firmware < P.LIMITS_SINCE_FIRMWARE:
            return None
        coil, total = self.board.duty_limits
        fw = P.parse_limits(self.request(Cmd.LIMITS))
        if coil > fw.ceiling_coil_duty or total > fw.ceiling_total_duty:
            raise HardwareError(
                f"board map {self.board.name!r} allows {coil} duty counts per coil and {total} in total, over the "
                f"firmware's compile-time ceiling ({fw.ceiling_coil_duty} and {fw.ceiling_total_duty}) on {self.port}; "
                "lower max_coil_current / max_total_current in the map, or rebuild the firmware with higher "
                "COILBOT_CEILING_COIL_DUTY / COILBOT_CEILING_TOTAL_DUTY"
            )
        return P.parse_limits(self.request(Cmd.LIMITS, P.pack_limits(coil, total)))

    def heartbeat(self) -> None:
        """Reset the firmware's watchdog."""
        self.request(Cmd.HEARTBEAT)

    def status(self) -> P.Status:
        """The board's status record."""
        return P.parse_status(self.request(Cmd.STATUS))

    def read_unit(self, unit: int) -> list[tuple[int, int]]:
        """Applied ``(direction, duty)`` of the 16 channels of ``unit``."""
        return P.parse_read_unit(self.request(Cmd.READ_UNIT, bytes((unit,))))

    def all_off(self) -> None:
        """Switch every coil off."""
        self.request(Cmd.ALL_OFF)
        self._energised = False

    def duties(self, currents) -> list[tuple[int, int, int, int]]:
        """Check limits and convert currents to ``(unit, channel, direction, duty)``.

        Parameters
        ----------
        currents : array_like (rows, cols) or mapping {(row, col): amperes}
            Coil currents in amperes; rows/cols 1-based in the mapping form.
            Coils not in a mapping are switched off.
        """
        b = self.board
        if isinstance(currents, Mapping):
            table = np.zeros((b.rows, b.cols))
            for (row, col), amps in currents.items():
                b.coil(row, col)
                table[row - 1, col - 1] = amps
        else:
            table = np.asarray(currents, dtype=float)
            if table.shape != (b.rows, b.cols):
                raise BadInput(f"currents must have shape ({b.rows}, {b.cols}) for board {b.name!r}, got {table.shape}")
        if not np.all(np.isfinite(table)):
            raise BadInput("currents must be finite numbers of amperes")
        over = np.argwhere(np.abs(table) > b.max_coil_current + 1e-12)
        if len(over):
            r, c = over[0]
            raise CurrentLimitError(
                f"coil ({r + 1}, {c + 1}) asks {table[r, c]:+.3f} A, over the {b.max_coil_current} A per-coil limit "
                f"of board {b.name!r} on {self.port}; nothing was sent"
            )
        total = float(np.abs(table).sum())
        if total > b.max_total_current + 1e-9:
            raise CurrentLimitError(
                f"pattern draws {total:.2f} A in total, over the {b.max_total_current} A supply limit of board "
                f"{b.name!r} on {self.port}; nothing was sent"
            )
        out = []
        for (row, col), coil in sorted(b.coils.items(), key=lambda kv: (kv[1].unit, kv[1].channel)):
            amps = table[row - 1, col - 1]
            out.append((coil.unit, coil.channel, 1 if amps > 0 else 0, b.duty(amps)))
        # The firmware counts duty, not amperes: rounding each coil can add up to half a count.
        coil_limit, total_limit = b.duty_limits
        duties = [duty for *_, duty in out]
        if max(duties) > coil_limit or sum(duties) > total_limit:
            raise CurrentLimitError(
                f"pattern needs {max(duties)} duty counts on one coil and {sum(duties)} in total after rounding to "
                f"the PWM's {P.MAX_DUTY} steps, over the limits of {coil_limit} and {total_limit} counts of board "
                f"{b.name!r} on {self.port}; nothing was sent"
            )
        return out

    def set_currents(self, currents) -> None:
        """Drive a whole coil pattern: stage every coil, then APPLY at once."""
        entries = self.duties(currents)
        with self._lock:
            for k in range(0, len(entries), P.MAX_COILS_PER_FRAME):
                self.request(Cmd.SET_COILS, P.pack_set_coils(entries[k : k + P.MAX_COILS_PER_FRAME]))
            self.request(Cmd.APPLY)
            self._energised = any(duty for *_, duty in entries)

    # -- life cycle ---------------------------------------------------------------------

    def _keepalive(self, period: float) -> None:
        while not self._stop.wait(period):
            if self._energised and not self._closed:
                try:
                    self.heartbeat()
                except HardwareError:
                    pass  # the next real request reports the failure

    def close(self, *, send_off: bool = True) -> None:
        """Send ALL_OFF (best effort, retried) and close the transport; idempotent."""
        if self._closed:
            return
        self._stop.set()
        error = None
        if send_off:
            try:
                self.all_off()
            except HardwareError as exc:
                error = exc
        with self._lock:
            self._closed = True
            self.transport.close()
        _OPEN_BOARDS.discard(self)
        if self._old_handlers and threading.current_thread() is threading.main_thread():
            for sig, handler in self._old_handlers.items():
                signal.signal(sig, handler)
            self._old_handlers = {}
        if error is not None:
            raise HardwareError(f"could not switch the coils off on {self.port}: {error}; the firmware watchdog "
                                f"switches them off 0.5 s after the last frame")

    def __enter__(self) -> CoilBoard:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        try:
            self.close()
        except HardwareError:
            if exc_type is None:
                raise
