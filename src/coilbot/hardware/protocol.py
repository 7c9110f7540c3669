"""The host <-> controller serial protocol, as pure functions on bytes.

One frame on the wire is ``COBS(seq | cmd | payload | crc16) 0x00``:

- ``seq``  (1 byte) sequence number chosen by the host; replies echo it.
- ``cmd``  (1 byte) command code (:class:`Cmd`); a reply carries
  ``cmd | 0x80`` on success or :data:`NAK` with ``(cmd, error code)``.
- ``payload`` (0..:data:`MAX_PAYLOAD` bytes), little-endian fields.
- ``crc16`` CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, no reflection,
  no final xor) of ``seq | cmd | payload``, big-endian.

COBS removes every zero byte, so ``0x00`` delimits frames and a receiver
resynchronises at the next zero after any corruption.  ``docs/protocol.md``
is the normative description; the C++ firmware core
(``firmware/coilbot/src/core``) implements the same bytes, and a test feeds
both the same streams and compares their replies.
"""

from __future__ import annotations

import enum
import struct
from dataclasses import dataclass

from coilbot import _checks
from coilbot.errors import BadInput, HardwareError

#: Protocol revision reported by HELLO; bump on any incompatible change.
PROTOCOL_VERSION = 1
#: Largest payload in one frame, bytes.
MAX_PAYLOAD = 250
#: Largest decoded frame: seq + cmd + payload + crc.
MAX_FRAME = MAX_PAYLOAD + 4
#: Largest COBS-encoded frame without its delimiter.
MAX_ENCODED = MAX_FRAME + MAX_FRAME // 254 + 1
#: Duty counts of the PCA9685 (12 bit).
MAX_DUTY = 4095
#: Coil outputs per control unit.
CHANNELS_PER_UNIT = 16
#: Control units the firmware can address.
MAX_UNITS = 8
#: Coils per SET_COILS frame: ``1 + 4 * n <= MAX_PAYLOAD``.
MAX_COILS_PER_FRAME = (MAX_PAYLOAD - 1) // 4
#: No valid frame for this long and the firmware switches every coil off.
WATCHDOG_MS = 500
#: Mux address value meaning "this unit sits on the root bus".
NO_MUX = 0xFF
#: Reply code of a rejected frame.
NAK = 0xFF
#: Bit of the reply command code that marks an acknowledgement.
REPLY_BIT = 0x80
#: Bit 15 of a coil value: direction (SX1509 pin level) of the current.
DIRECTION_BIT = 0x8000
#: Compile-time ceilings of the firmware's current limits, duty counts (per coil; summed over
#: coils).  The shipped hardware's ratings at its full scale (duty 4095 = 1 A): the DRV8838's
#: 1 A per coil and the 60 A supply (``board_map.DRIVER_RATED_CURRENT``,
#: ``SUPPLY_RATED_CURRENT``).  LIMITS lowers the limits, never above these;
#: ``coilbot_core.h`` holds the same numbers.
CEILING_COIL_DUTY = 4095
CEILING_TOTAL_DUTY = 60 * 4095
#: First firmware version that enforces current limits (the LIMITS command).
LIMITS_SINCE_FIRMWARE = (1, 1, 0)


class Cmd(enum.IntEnum):
    """Command codes sent by the host."""

    HELLO = 0x01
    CONFIG_UNIT = 0x02
    SET_COILS = 0x03
    APPLY = 0x04
    ALL_OFF = 0x05
    HEARTBEAT = 0x06
    STATUS = 0x07
    READ_UNIT = 0x08
    LIMITS = 0x09


class Err(enum.IntEnum):
    """Error codes of a NAK reply ``(cmd, code)``."""

    BAD_FRAME = 0x01  # COBS decoding failed or frame shorter than 4 bytes
    BAD_CRC = 0x02
    UNKNOWN_CMD = 0x03
    BAD_LENGTH = 0x04  # payload length wrong for the command
    BAD_ARG = 0x05  # a field out of range (unit, channel, duty, address)
    NOT_CONFIGURED = 0x06  # unit not configured with CONFIG_UNIT
    STALE_SEQ = 0x07  # sequence number behind the window (old or replayed)
    I2C_ERROR = 0x08  # a chip did not acknowledge; coils were switched off
    TOO_LONG = 0x09  # frame longer than MAX_ENCODED
    OVER_LIMIT = 0x0A  # a coil or the pattern's total over the current limits; nothing applied


#: Errors that say the frame itself was damaged: the host resends at once.
LINK_ERRORS = frozenset({Err.BAD_FRAME, Err.BAD_CRC, Err.TOO_LONG})

#: Status flag bits.
STATUS_ENERGISED = 0x01  # at least one coil has a non-zero duty
STATUS_WATCHDOG_TRIPPED = 0x02  # the watchdog switched coils off since boot/HELLO
STATUS_I2C_FAULT = 0x04  # an I2C write failed since boot/HELLO


class ProtocolError(HardwareError):
    """A frame that cannot be decoded; ``code`` is the matching :class:`Err`."""

    def __init__(self, message: str, code: Err):
        super().__init__(message)
        self.code = code


# -- CRC and COBS -------------------------------------------------------------


def _crc_table() -> tuple[int, ...]:
    table = []
    for byte in range(256):
        crc = byte << 8
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1021) if crc & 0x8000 else (crc << 1)
        table.append(crc & 0xFFFF)
    return tuple(table)


_CRC_TABLE = _crc_table()


def crc16_ccitt(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (check value of ``b"123456789"``: 0x29B1)."""
    for byte in data:
        crc = ((crc << 8) & 0xFFFF) ^ _CRC_TABLE[((crc >> 8) ^ byte) & 0xFF]
    return crc


def cobs_encode(data: bytes) -> bytes:
    """Consistent-overhead byte stuffing: the result contains no zero byte."""
    out = bytearray()
    block = bytearray()
    for byte in data:
        if byte == 0:
            out.append(len(block) + 1)
            out += block
            block.clear()
        else:
            block.append(byte)
            if len(block) == 254:
                out.append(255)
                out += block
                block.clear()
    out.append(len(block) + 1)
    out += block
    return bytes(out)


def cobs_decode(data: bytes) -> bytes:
    """Invert :func:`cobs_encode`; raise :class:`ProtocolError` on malformed input."""
    out = bytearray()
    i, n = 0, len(data)
    while i < n:
        code = data[i]
        if code == 0:
            raise ProtocolError("COBS frame contains a zero byte", Err.BAD_FRAME)
        end = i + code
        if end > n:
            raise ProtocolError(f"COBS block of {code - 1} bytes runs past the frame end", Err.BAD_FRAME)
        block = data[i + 1 : end]
        if 0 in block:
            raise ProtocolError("COBS frame contains a zero byte", Err.BAD_FRAME)
        out += block
        i = end
        if code != 255 and i < n:
            out.append(0)
    return bytes(out)


# -- frames -------------------------------------------------------------------


@dataclass(frozen=True)
class Frame:
    """One decoded frame."""

    seq: int
    cmd: int
    payload: bytes = b""


def encode_frame(seq: int, cmd: int, payload: bytes = b"") -> bytes:
    """Bytes on the wire for one frame, delimiter included."""
    _checks.integer(seq, "sequence number", minimum=0, maximum=255)
    _checks.integer(cmd, "command", minimum=0, maximum=255)
    if len(payload) > MAX_PAYLOAD:
        raise BadInput(f"payload must be at most {MAX_PAYLOAD} bytes, got {len(payload)}; split the command")
    body = bytes((seq, cmd)) + bytes(payload)
    return cobs_encode(body + struct.pack(">H", crc16_ccitt(body))) + b"\x00"


def decode_frame(encoded: bytes) -> Frame:
    """Decode one frame given without its ``0x00`` delimiter."""
    if len(encoded) > MAX_ENCODED:
        raise ProtocolError(f"frame of {len(encoded)} bytes exceeds {MAX_ENCODED}", Err.TOO_LONG)
    raw = cobs_decode(encoded)
    if len(raw) < 4:
        raise ProtocolError(f"frame of {len(raw)} bytes is shorter than the 4-byte minimum", Err.BAD_FRAME)
    body, (crc,) = raw[:-2], struct.unpack(">H", raw[-2:])
    if crc16_ccitt(body) != crc:
        raise ProtocolError(f"CRC mismatch: frame says {crc:#06x}, data gives {crc16_ccitt(body):#06x}", Err.BAD_CRC)
    return Frame(seq=body[0], cmd=body[1], payload=bytes(body[2:]))


class FrameSplitter:
    """Cut a byte stream into encoded frames at ``0x00`` delimiters.

    Bytes beyond :data:`MAX_ENCODED` without a delimiter are discarded up to
    the next delimiter and reported once as an overlong frame (``None``),
    the same policy as the firmware's receive buffer.
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflow = False

    def feed(self, data: bytes) -> list[bytes | None]:
        """Add bytes; return completed frames (``None`` for an overlong one)."""
        out: list[bytes | None] = []
        for byte in data:
            if byte == 0:
                if self._overflow:
                    out.append(None)
                elif self._buf:
                    out.append(bytes(self._buf))
                self._buf.clear()
                self._overflow = False
            elif not self._overflow:
                if len(self._buf) >= MAX_ENCODED:
                    self._overflow = True
                    self._buf.clear()
                else:
                    self._buf.append(byte)
        return out


# -- payloads -----------------------------------------------------------------


def coil_value(direction: int, duty: int) -> int:
    """16-bit coil value: bit 15 direction, bits 0..11 duty."""
    _checks.choice(direction, "coil direction", (0, 1))
    duty = _checks.integer(duty, "coil duty", minimum=0, maximum=MAX_DUTY)
    return (DIRECTION_BIT if direction else 0) | int(duty)


def pack_set_coils(entries) -> bytes:
    """Payload of SET_COILS from ``(unit, channel, direction, duty)`` tuples."""
    entries = list(entries)
    if len(entries) > MAX_COILS_PER_FRAME:
        raise BadInput(f"at most {MAX_COILS_PER_FRAME} coils per SET_COILS frame, got {len(entries)}")
    out = bytearray([len(entries)])
    for unit, channel, direction, duty in entries:
        _checks.integer(unit, "unit", minimum=0, maximum=MAX_UNITS - 1)
        _checks.integer(channel, "channel", minimum=0, maximum=CHANNELS_PER_UNIT - 1)
        out += struct.pack("<BBH", unit, channel, coil_value(direction, duty))
    return bytes(out)


def unpack_set_coils(payload: bytes) -> list[tuple[int, int, int, int]]:
    """Inverse of :func:`pack_set_coils`; raise ProtocolError(BAD_LENGTH/BAD_ARG)."""
    if not payload or len(payload) != 1 + 4 * payload[0]:
        raise ProtocolError("SET_COILS payload length does not match its count", Err.BAD_LENGTH)
    entries = []
    for k in range(payload[0]):
        unit, channel, value = struct.unpack_from("<BBH", payload, 1 + 4 * k)
        if unit >= MAX_UNITS or channel >= CHANNELS_PER_UNIT or value & 0x7000:
            raise ProtocolError(f"SET_COILS entry {k} out of range", Err.BAD_ARG)
        entries.append((unit, channel, value >> 15, value & 0x0FFF))
    return entries


def pack_config_unit(unit: int, mux_address: int, mux_channel: int, pca_address: int, sx_address: int,
                     sx_pins) -> bytes:
    """Payload of CONFIG_UNIT (21 bytes).

    ``sx_pins[k]`` is the SX1509 pin that sets the direction of the coil on
    PCA9685 channel ``k``.  ``mux_address = NO_MUX`` puts the unit on the root bus.
    """
    pins = list(sx_pins)
    if len(pins) != CHANNELS_PER_UNIT or sorted(pins) != list(range(CHANNELS_PER_UNIT)):
        raise BadInput(f"sx_pins must be a permutation of 0..15, got {pins}")
    return bytes([unit, mux_address, mux_channel, pca_address, sx_address, *pins])


@dataclass(frozen=True)
class Hello:
    """Reply to HELLO."""

    protocol: int
    firmware: tuple[int, int, int]
    max_units: int
    watchdog_ms: int
    next_seq: int


def parse_hello(payload: bytes) -> Hello:
    """Decode the HELLO reply payload (8 bytes)."""
    if len(payload) != 8:
        raise ProtocolError(f"HELLO reply must have 8 bytes, got {len(payload)}", Err.BAD_LENGTH)
    proto, major, minor, patch, units, wd, next_seq = struct.unpack("<BBBBBHB", payload)
    return Hello(proto, (major, minor, patch), units, wd, next_seq)


@dataclass(frozen=True)
class Status:
    """Reply to STATUS."""

    flags: int
    energised_coils: int
    uptime_ms: int
    frames_ok: int
    frames_bad: int
    last_error: int
    i2c_errors: int

    @property
    def energised(self) -> bool:
        """Whether any coil is driven."""
        return bool(self.flags & STATUS_ENERGISED)

    @property
    def watchdog_tripped(self) -> bool:
        """Whether the watchdog has turned the coils off since the last reset."""
        return bool(self.flags & STATUS_WATCHDOG_TRIPPED)


STATUS_FORMAT = "<BBIHHBH"


def pack_status(s: Status) -> bytes:
    """The firmware's STATUS payload for ``s``: the inverse of :func:`parse_status`."""
    return struct.pack(STATUS_FORMAT, s.flags, s.energised_coils, s.uptime_ms & 0xFFFFFFFF,
                       s.frames_ok & 0xFFFF, s.frames_bad & 0xFFFF, s.last_error, s.i2c_errors & 0xFFFF)


def parse_status(payload: bytes) -> Status:
    """Decode the STATUS reply payload (13 bytes)."""
    if len(payload) != struct.calcsize(STATUS_FORMAT):
        raise ProtocolError(f"STATUS reply must have 13 bytes, got {len(payload)}", Err.BAD_LENGTH)
    return Status(*struct.unpack(STATUS_FORMAT, payload))


@dataclass(frozen=True)
class Limits:
    """Reply to LIMITS: the firmware's current limits and their compile-time ceilings, duty counts."""

    max_coil_duty: int
    max_total_duty: int
    ceiling_coil_duty: int
    ceiling_total_duty: int


LIMITS_FORMAT = "<HIHI"


def pack_limits(max_coil_duty: int, max_total_duty: int) -> bytes:
    """Payload of LIMITS that sets the limits (6 bytes); an empty payload only reads them."""
    if not 0 <= max_coil_duty <= MAX_DUTY or not 0 <= max_total_duty <= 0xFFFFFFFF:
        raise BadInput(f"limits must be 0..{MAX_DUTY} duty counts per coil and 0..2**32-1 in total, "
                       f"got {max_coil_duty} and {max_total_duty}")
    return struct.pack("<HI", max_coil_duty, max_total_duty)


def parse_limits(payload: bytes) -> Limits:
    """Decode the LIMITS reply payload (12 bytes)."""
    if len(payload) != struct.calcsize(LIMITS_FORMAT):
        raise ProtocolError(f"LIMITS reply must have 12 bytes, got {len(payload)}", Err.BAD_LENGTH)
    return Limits(*struct.unpack(LIMITS_FORMAT, payload))


def parse_read_unit(payload: bytes) -> list[tuple[int, int]]:
    """Decode READ_UNIT's reply: 16 ``(direction, duty)`` pairs of the applied outputs."""
    if len(payload) != 2 * CHANNELS_PER_UNIT:
        raise ProtocolError(f"READ_UNIT reply must have 32 bytes, got {len(payload)}", Err.BAD_LENGTH)
    values = struct.unpack("<16H", payload)
    return [(v >> 15, v & 0x0FFF) for v in values]


def seq_in_window(last: int | None, seq: int) -> str:
    """Classify a sequence number against the last accepted one.

    Returns ``"new"`` (1..128 ahead, or nothing accepted yet), ``"repeat"``
    (equal: the host resent a frame whose reply it lost) or ``"stale"``.
    HELLO bypasses the window and leaves it unchanged.  With 8-bit numbers a
    replay is recognised while it is at most 127 frames old.
    """
    if last is None:
        return "new"
    ahead = (seq - last) & 0xFF
    if ahead == 0:
        return "repeat"
    return "new" if ahead <= 128 else "stale"
