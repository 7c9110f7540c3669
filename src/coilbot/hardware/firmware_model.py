"""The controller firmware's logic in Python, byte for byte.

:class:`FirmwareCore` is a line-by-line twin of the portable C++ core in
``firmware/coilbot/src/core/coilbot_core.cpp``: same receive buffer, same
sequence window, same command semantics, same order of I2C writes, same
replies.  ``tests/test_firmware_host.py`` feeds both the same byte streams
and compares replies and I2C logs, so the virtual board is a faithful
stand-in for the Arduino.

The I2C bus is anything with ``write(address, data: bytes) -> bool`` (the
acknowledge), e.g. :class:`coilbot.hardware.chips.I2CBus`.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field

from coilbot.hardware import protocol as P
from coilbot.hardware.protocol import CHANNELS_PER_UNIT, MAX_UNITS, NO_MUX, Cmd, Err

FIRMWARE_VERSION = (1, 1, 0)
_SX_ADDRESSES = (0x3E, 0x3F, 0x70, 0x71)
_ALLCALL = 0x70
_OFF = 0x10  # PCA9685 LEDn_OFF_H full-off bit


@dataclass
class UnitConfig:
    """Where one control unit sits on the bus: multiplexer channel and chip addresses."""

    mux_address: int
    mux_channel: int
    pca: int
    sx: int
    pins: tuple[int, ...]


def channel_bytes(duty: int) -> bytes:
    """LEDn_ON_L..LEDn_OFF_H for a 12-bit duty (0 full off, 4095 full on)."""
    if duty == 0:
        return bytes((0, 0, 0, _OFF))
    if duty >= P.MAX_DUTY:
        return bytes((0, _OFF, 0, 0))
    return bytes((0, 0, duty & 0xFF, duty >> 8))


@dataclass
class FirmwareCore:
    """Protocol, watchdog and register logic of the controller.

    ``ceiling_coil_duty`` and ``ceiling_total_duty`` stand for the C++ core's
    compile-time ceilings (``-DCOILBOT_CEILING_COIL_DUTY``, ``..._TOTAL_DUTY``).
    """

    bus: object
    ceiling_coil_duty: int = P.CEILING_COIL_DUTY
    ceiling_total_duty: int = P.CEILING_TOTAL_DUTY
    units: list = field(default_factory=lambda: [None] * MAX_UNITS)
    staged: list = field(default_factory=lambda: [[0] * CHANNELS_PER_UNIT for _ in range(MAX_UNITS)])
    active: list = field(default_factory=lambda: [[0] * CHANNELS_PER_UNIT for _ in range(MAX_UNITS)])

    def __post_init__(self) -> None:
        self.rx = bytearray()
        self.rx_overflow = False
        self.last_seq: int | None = None
        self.cached_reply = b""
        self.last_valid_ms = 0
        self.flags = 0
        self.frames_ok = 0
        self.frames_bad = 0
        self.last_error = 0
        self.i2c_errors = 0
        self.now_ms = 0
        self.max_coil_duty = self.ceiling_coil_duty
        self.max_total_duty = self.ceiling_total_duty
        # Boot: put every PCA9685 on the root bus back to power-on (outputs
        # off) in case the MCU reset while coils were driven.
        self.bus.write(0x00, bytes((0x06,)))

    # -- byte input ---------------------------------------------------------

    def receive(self, data: bytes, now_ms: int) -> bytes:
        """Feed received bytes; return the bytes to send back."""
        self.now_ms = now_ms & 0xFFFFFFFF
        out = bytearray()
        for byte in data:
            if byte == 0:
                if self.rx_overflow:
                    out += self._reject(0, 0, Err.TOO_LONG)
                elif self.rx:
                    out += self._frame(bytes(self.rx))
                self.rx.clear()
                self.rx_overflow = False
            elif not self.rx_overflow:
                if len(self.rx) >= P.MAX_ENCODED:
                    self.rx_overflow = True
                    self.rx.clear()
                else:
                    self.rx.append(byte)
        return bytes(out)

    def tick(self, now_ms: int) -> bool:
        """Run the watchdog: no valid frame for WATCHDOG_MS -> every coil off; whether it switched them off now."""
        self.now_ms = now_ms & 0xFFFFFFFF
        if self.energised() and ((self.now_ms - self.last_valid_ms) & 0xFFFFFFFF) >= P.WATCHDOG_MS:
            self._all_off()
            self.flags |= P.STATUS_WATCHDOG_TRIPPED
            return True
        return False

    # -- state ---------------------------------------------------------------

    def energised_count(self) -> int:
        """The number of channels driven now."""
        return sum(1 for u in range(MAX_UNITS) for v in self.active[u] if v & 0x0FFF)

    def energised(self) -> bool:
        """Whether any channel is driven."""
        return self.energised_count() > 0

    # -- frames ----------------------------------------------------------------

    def _reject(self, seq: int, cmd: int, code: Err) -> bytes:
        self.frames_bad = (self.frames_bad + 1) & 0xFFFF
        self.last_error = int(code)
        return P.encode_frame(seq, P.NAK, bytes((cmd, int(code))))

    def _frame(self, encoded: bytes) -> bytes:
        try:
            frame = P.decode_frame(encoded)
        except P.ProtocolError as exc:
            return self._reject(0, 0, exc.code)
        if frame.cmd == Cmd.HELLO:
            # Always answered, never cached, and the window is left alone, so a
            # replayed HELLO cannot re-open it for old frames; the reply tells
            # the host which sequence number comes next.
            self.last_valid_ms = self.now_ms
            cmd, payload = self._execute(frame.cmd, frame.payload)
            if cmd == P.NAK:
                self.last_error = payload[1]
            self.frames_ok = (self.frames_ok + 1) & 0xFFFF
            return P.encode_frame(frame.seq, cmd, payload)
        kind = P.seq_in_window(self.last_seq, frame.seq)
        if kind == "stale":
            return self._reject(frame.seq, frame.cmd, Err.STALE_SEQ)
        self.last_valid_ms = self.now_ms
        if kind == "repeat":
            return self.cached_reply
        cmd, payload = self._execute(frame.cmd, frame.payload)
        reply = P.encode_frame(frame.seq, cmd, payload)
        if cmd == P.NAK:
            self.last_error = payload[1]
        self.frames_ok = (self.frames_ok + 1) & 0xFFFF
        self.last_seq = frame.seq
        self.cached_reply = reply
        return reply

    def _execute(self, cmd: int, payload: bytes) -> tuple[int, bytes]:
        def nak(code: Err) -> tuple[int, bytes]:
            return P.NAK, bytes((cmd, int(code)))

        ack = (cmd | P.REPLY_BIT, b"")
        if cmd == Cmd.HELLO:
            if payload:
                return nak(Err.BAD_LENGTH)
            self.flags = 0
            wd = P.WATCHDOG_MS
            next_seq = 0 if self.last_seq is None else (self.last_seq + 1) & 0xFF
            return cmd | P.REPLY_BIT, bytes((P.PROTOCOL_VERSION, *FIRMWARE_VERSION, MAX_UNITS, wd & 0xFF, wd >> 8,
                                             next_seq))
        if cmd == Cmd.HEARTBEAT:
            return ack if not payload else nak(Err.BAD_LENGTH)
        if cmd == Cmd.STATUS:
            if payload:
                return nak(Err.BAD_LENGTH)
            flags = self.flags | (P.STATUS_ENERGISED if self.energised() else 0)
            status = P.Status(flags, self.energised_count(), self.now_ms, self.frames_ok, self.frames_bad,
                              self.last_error, self.i2c_errors)
            return cmd | P.REPLY_BIT, P.pack_status(status)
        if cmd == Cmd.ALL_OFF:
            if payload:
                return nak(Err.BAD_LENGTH)
            return ack if self._all_off() else nak(Err.I2C_ERROR)
        if cmd == Cmd.APPLY:
            if payload:
                return nak(Err.BAD_LENGTH)
            if not self._staged_within_limits():
                # Refused before any register is touched; the pattern is dropped, the coils keep theirs.
                self.staged = [list(row) for row in self.active]
                return nak(Err.OVER_LIMIT)
            if self._apply():
                return ack
            self._all_off()
            return nak(Err.I2C_ERROR)
        if cmd == Cmd.SET_COILS:
            err = self._set_coils(payload)
            return ack if err is None else nak(err)
        if cmd == Cmd.READ_UNIT:
            if len(payload) != 1:
                return nak(Err.BAD_LENGTH)
            if payload[0] >= MAX_UNITS:
                return nak(Err.BAD_ARG)
            if self.units[payload[0]] is None:
                return nak(Err.NOT_CONFIGURED)
            out = bytearray()
            for v in self.active[payload[0]]:
                out += bytes((v & 0xFF, v >> 8))
            return cmd | P.REPLY_BIT, bytes(out)
        if cmd == Cmd.CONFIG_UNIT:
            err = self._config_unit(payload)
            return ack if err is None else nak(err)
        if cmd == Cmd.LIMITS:
            err = self._limits(payload)
            if err is not None:
                return nak(err)
            return cmd | P.REPLY_BIT, struct.pack(P.LIMITS_FORMAT, self.max_coil_duty, self.max_total_duty,
                                                  self.ceiling_coil_duty, self.ceiling_total_duty)
        return nak(Err.UNKNOWN_CMD)

    # The longer commands; each returns None or the NAK error code.

    def _set_coils(self, payload: bytes) -> Err | None:
        if not payload or len(payload) != 1 + 4 * payload[0]:
            return Err.BAD_LENGTH
        # Validate every entry before staging any: a rejected frame changes nothing.
        entries = []
        for k in range(payload[0]):
            unit, ch, lo, hi = payload[1 + 4 * k : 5 + 4 * k]
            value = lo | hi << 8
            if unit >= MAX_UNITS or ch >= CHANNELS_PER_UNIT or value & 0x7000:
                return Err.BAD_ARG
            if self.units[unit] is None:
                return Err.NOT_CONFIGURED
            if value & 0x0FFF > self.max_coil_duty:
                return Err.OVER_LIMIT
            entries.append((unit, ch, value))
        for unit, ch, value in entries:
            self.staged[unit][ch] = value
        return None

    def _config_unit(self, payload: bytes) -> Err | None:
        if len(payload) != 5 + CHANNELS_PER_UNIT:
            return Err.BAD_LENGTH
        unit, mux, mux_ch, pca, sx = payload[:5]
        pins = tuple(payload[5:])
        ok = (
            unit < MAX_UNITS
            and 0x40 <= pca <= 0x7F
            and pca != _ALLCALL
            and sx in _SX_ADDRESSES
            and ((mux == NO_MUX and mux_ch == 0) or (0x71 <= mux <= 0x77 and mux_ch < 8))
            and sorted(pins) == list(range(CHANNELS_PER_UNIT))
        )
        if not ok:
            return Err.BAD_ARG
        if self.units[unit] is not None:
            self._unit_off(unit)
        self.units[unit] = None
        self.staged[unit] = [0] * CHANNELS_PER_UNIT
        self.active[unit] = [0] * CHANNELS_PER_UNIT
        cfg = UnitConfig(mux, mux_ch, pca, sx, pins)
        if not self._init_unit(cfg):
            return Err.I2C_ERROR
        self.units[unit] = cfg
        return None

    def _limits(self, payload: bytes) -> Err | None:
        if len(payload) not in (0, 6):
            return Err.BAD_LENGTH
        if payload:
            coil, total = struct.unpack("<HI", payload)
            if coil > self.ceiling_coil_duty or total > self.ceiling_total_duty:
                return Err.BAD_ARG
            self.max_coil_duty, self.max_total_duty = coil, total
            # What is on the coils was checked against the old limits: switch it off.
            if not self._all_off():
                return Err.I2C_ERROR
        return None

    # -- I2C sequences -----------------------------------------------------------

    def _write(self, address: int, data: bytes) -> bool:
        if self.bus.write(address, data):
            return True
        self.i2c_errors = (self.i2c_errors + 1) & 0xFFFF
        self.flags |= P.STATUS_I2C_FAULT
        return False

    def _select(self, cfg: UnitConfig) -> bool:
        if cfg.mux_address == NO_MUX:
            return True
        return self._write(cfg.mux_address, bytes((1 << cfg.mux_channel,)))

    def _init_unit(self, cfg: UnitConfig) -> bool:
        if not self._select(cfg):
            return False
        # Every PCA9685 still at power-on answers the All-Call address 0x70,
        # which an SX1509 may own: switch All-Call off on this segment first.
        # Nobody may acknowledge (no fresh PCA9685, no SX1509 at 0x70): fine.
        self.bus.write(_ALLCALL, bytes((0x00, 0x10)))
        sequence = (
            (cfg.pca, bytes((0x00, 0x10))),  # MODE1: sleep, All-Call off
            (cfg.pca, bytes((0xFE, 0x03))),  # PRE_SCALE 3: 1526 Hz PWM
            (cfg.pca, bytes((0x00, 0x20))),  # MODE1: wake, auto-increment
            (cfg.pca, bytes((0x01, 0x04))),  # MODE2: totem-pole outputs
            (cfg.pca, bytes((0xFA, 0, 0, 0, _OFF))),  # ALL_LED full off
            (cfg.sx, bytes((0x7D, 0x12))),  # software reset, key 1
            (cfg.sx, bytes((0x7D, 0x34))),  # software reset, key 2
            (cfg.sx, bytes((0x10, 0x00, 0x00))),  # DataB, DataA low before enabling outputs
            (cfg.sx, bytes((0x0E, 0x00, 0x00))),  # DirB, DirA: all outputs
        )
        return all(self._write(a, d) for a, d in sequence)

    def _unit_off(self, u: int) -> bool:
        cfg = self.units[u]
        self.staged[u] = [0] * CHANNELS_PER_UNIT
        self.active[u] = [0] * CHANNELS_PER_UNIT
        if cfg is None:
            return True
        if not self._select(cfg):
            return False
        ok = self._write(cfg.pca, bytes((0xFA, 0, 0, 0, _OFF)))
        return self._write(cfg.sx, bytes((0x10, 0x00, 0x00))) and ok

    def _all_off(self) -> bool:
        ok = True
        for u in range(MAX_UNITS):
            ok = self._unit_off(u) and ok
        return ok

    def _staged_within_limits(self) -> bool:
        duties = [v & 0x0FFF for row in self.staged for v in row]
        return max(duties) <= self.max_coil_duty and sum(duties) <= self.max_total_duty

    def _apply(self) -> bool:
        for u in range(MAX_UNITS):
            cfg = self.units[u]
            if cfg is None or self.staged[u] == self.active[u]:
                continue
            new, old = self.staged[u], self.active[u]
            if not self._select(cfg):
                return False
            flipped = [ch for ch in range(CHANNELS_PER_UNIT) if (new[ch] ^ old[ch]) & P.DIRECTION_BIT]
            # Never reverse a driven coil: zero it, switch PHASE, then set the duty.
            zeroed = [ch for ch in flipped if old[ch] & 0x0FFF]
            for ch in zeroed:
                if not self._write(cfg.pca, bytes((0x06 + 4 * ch,)) + channel_bytes(0)):
                    return False
            if flipped:
                data_a = data_b = 0
                for ch in range(CHANNELS_PER_UNIT):
                    if new[ch] & P.DIRECTION_BIT:
                        pin = cfg.pins[ch]
                        if pin < 8:
                            data_a |= 1 << pin
                        else:
                            data_b |= 1 << (pin - 8)
                if not self._write(cfg.sx, bytes((0x10, data_b, data_a))):
                    return False
            for ch in range(CHANNELS_PER_UNIT):
                if (new[ch] & 0x0FFF) != (old[ch] & 0x0FFF) or (ch in zeroed and new[ch] & 0x0FFF):
                    if not self._write(cfg.pca, bytes((0x06 + 4 * ch,)) + channel_bytes(new[ch] & 0x0FFF)):
                        return False
            self.active[u] = list(new)
        return True
