"""Protocol framing: CRC, COBS, frames, payloads, sequence window."""

import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilbot.errors import BadInput
from coilbot.hardware import protocol as P
from coilbot.hardware.protocol import Cmd, Err


def test_crc_check_value_and_known_bytes():
    # CRC-16/CCITT-FALSE catalogue check value.
    assert P.crc16_ccitt(b"123456789") == 0x29B1
    assert P.crc16_ccitt(b"") == 0xFFFF
    # Bitwise reference (no table) for a few strings.
    def ref(data):
        crc = 0xFFFF
        for byte in data:
            crc ^= byte << 8
            for _ in range(8):
                crc = ((crc << 1) ^ 0x1021) & 0xFFFF if crc & 0x8000 else (crc << 1) & 0xFFFF
        return crc
    for data in (b"\x01\x01", b"\x00" * 7, bytes(range(256))):
        assert P.crc16_ccitt(data) == ref(data)


def test_cobs_vectors():
    # Vectors from the COBS paper / Wikipedia.
    assert P.cobs_encode(b"") == b"\x01"
    assert P.cobs_encode(b"\x00") == b"\x01\x01"
    assert P.cobs_encode(b"\x00\x00") == b"\x01\x01\x01"
    assert P.cobs_encode(b"\x11\x22\x00\x33") == b"\x03\x11\x22\x02\x33"
    assert P.cobs_encode(b"\x11\x00\x00\x00") == b"\x02\x11\x01\x01\x01"
    block = bytes(range(1, 255))  # 254 non-zero bytes
    assert P.cobs_encode(block) == b"\xff" + block + b"\x01"
    assert P.cobs_encode(b"\x00" + block) == b"\x01\xff" + block + b"\x01"


@given(st.binary(max_size=600))
@settings(max_examples=300, deadline=None)
def test_cobs_round_trip_has_no_zero(data):
    enc = P.cobs_encode(data)
    assert 0 not in enc
    assert len(enc) <= len(data) + len(data) // 254 + 1
    assert P.cobs_decode(enc) == data


def test_frames_on_the_wire_match_the_document():
    assert P.encode_frame(1, Cmd.HELLO).hex(" ") == "05 01 01 3e 1f 00"
    wire = P.encode_frame(2, Cmd.SET_COILS, P.pack_set_coils([(0, 3, 1, 1000)]))
    assert wire.hex(" ") == "04 02 03 01 06 03 e8 83 94 3c 00"
    f = P.decode_frame(wire[:-1])
    assert (f.seq, f.cmd) == (2, Cmd.SET_COILS)
    assert P.unpack_set_coils(f.payload) == [(0, 3, 1, 1000)]
    # LIMITS seq 3: 4095 per coil (ff 0f), 245700 = 0x0003bfc4 in total; CRC 0x1d09; the zero splits the COBS block.
    assert P.encode_frame(3, Cmd.LIMITS, P.pack_limits(4095, 245700)).hex(" ") == "08 03 09 ff 0f c4 bf 03 03 1d 09 00"


def test_decode_errors_carry_codes():
    good = P.encode_frame(9, Cmd.STATUS)[:-1]
    bad = bytearray(good)
    bad[2] ^= 0x04
    with pytest.raises(P.ProtocolError) as e:
        P.decode_frame(bytes(bad))
    assert e.value.code == Err.BAD_CRC
    with pytest.raises(P.ProtocolError) as e:
        P.decode_frame(b"\x09\x01")  # block runs past the end
    assert e.value.code == Err.BAD_FRAME
    with pytest.raises(P.ProtocolError) as e:
        P.decode_frame(P.cobs_encode(b"\x01\x02"))  # 2 bytes < 4
    assert e.value.code == Err.BAD_FRAME
    with pytest.raises(P.ProtocolError) as e:
        P.decode_frame(b"\x05" * (P.MAX_ENCODED + 1))
    assert e.value.code == Err.TOO_LONG


def test_splitter_resynchronises_and_flags_overlong():
    s = P.FrameSplitter()
    a, b = P.encode_frame(1, Cmd.HELLO), P.encode_frame(2, Cmd.STATUS)
    out = s.feed(b"\x00\x00" + a[:3])
    assert out == []
    out = s.feed(a[3:] + b"\x07" * 300 + b"\x00" + b)
    assert out == [a[:-1], None, b[:-1]]


def test_payload_packers_validate():
    with pytest.raises(BadInput):
        P.coil_value(1, 4096)
    with pytest.raises(BadInput):
        P.pack_set_coils([(8, 0, 0, 1)])
    with pytest.raises(BadInput):
        P.pack_set_coils([(0, 0, 0, 1)] * (P.MAX_COILS_PER_FRAME + 1))
    assert P.MAX_COILS_PER_FRAME == 62  # 1 + 4 * 62 = 249 <= 250
    with pytest.raises(BadInput):
        P.pack_config_unit(0, 0xFF, 0, 0x40, 0x3E, [0] * 16)
    with pytest.raises(P.ProtocolError):
        P.unpack_set_coils(b"\x02\x00\x00\x00\x00")
    with pytest.raises(P.ProtocolError):
        P.unpack_set_coils(b"\x01\x00\x00\x00\x70")  # bits 12..14 set


def test_status_and_hello_parsers():
    s = P.Status(0x03, 2, 123456, 7, 1, 2, 0)
    assert P.parse_status(P.pack_status(s)) == s
    assert s.energised and s.watchdog_tripped
    h = P.parse_hello(bytes([1, 1, 0, 0, 8]) + struct.pack("<H", 500) + b"\x2a")
    assert h == P.Hello(1, (1, 0, 0), 8, 500, 42)


def test_limits_payloads():
    assert P.pack_limits(2000, 3000) == bytes.fromhex("d007") + bytes.fromhex("b80b0000")
    reply = struct.pack("<HIHI", 2000, 3000, 4095, 245700)
    assert P.parse_limits(reply) == P.Limits(2000, 3000, 4095, 245700)
    with pytest.raises(BadInput, match="0..4095 duty counts per coil"):
        P.pack_limits(4096, 0)
    with pytest.raises(BadInput):
        P.pack_limits(0, 2**32)
    with pytest.raises(P.ProtocolError, match="12 bytes, got 11"):
        P.parse_limits(reply[:-1])


def test_sequence_window():
    assert P.seq_in_window(None, 200) == "new"
    assert P.seq_in_window(10, 10) == "repeat"
    assert P.seq_in_window(10, 11) == "new"
    assert P.seq_in_window(10, 138) == "new"  # 128 ahead
    assert P.seq_in_window(10, 139) == "stale"  # 129 ahead = 127 behind
    assert P.seq_in_window(255, 0) == "new"  # wrap
    assert P.seq_in_window(3, 250) == "stale"
