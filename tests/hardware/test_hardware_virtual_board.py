"""Chip register models and the virtual board (in-process, pty, TCP)."""

import struct

import numpy as np
import pytest

from coilbot.hardware import protocol as P
from coilbot.hardware.board import CoilBoard
from coilbot.hardware.board_map import default_board_map
from coilbot.hardware.chips import PCA9685, SX1509, TCA9548A, I2CBus
from coilbot.hardware.protocol import Cmd
from coilbot.hardware.virtual_board import VirtualBoard, VirtualBoardServer


def test_pca9685_duty_from_registers():
    pca = PCA9685(0x40)
    assert pca.duty(0) == 0.0  # power-on: asleep, full off
    pca.write(bytes([0x00, 0x20]))  # wake, auto-increment
    pca.write(bytes([0x06 + 4 * 2, 0, 0, 0x00, 0x08]))  # ON 0, OFF 2048
    assert pca.duty(2) == 0.5
    pca.write(bytes([0x06 + 4 * 2, 0x00, 0x0F, 0xFF, 0x00]))  # ON 3840, OFF 255: wraps -> 511/4096
    assert pca.duty(2) == 511 / 4096
    pca.write(bytes([0x06 + 4 * 3, 0, 0x10, 0, 0x10]))  # full on AND full off: off wins
    assert pca.duty(3) == 0.0
    pca.write(bytes([0x06 + 4 * 3, 0, 0x10, 0, 0x00]))
    assert pca.duty(3) == 1.0
    pca.write(bytes([0xFE, 0x03]))  # PRE_SCALE is ignored while awake
    assert pca.regs[0xFE] == 0x1E
    pca.write(bytes([0x42, 0, 0, 0x34, 0x02, 0x20]))  # LED15, then the pointer rolls to MODE1
    assert pca.duty(15) == 0x234 / 4096 and pca.regs[0x00] == 0x20
    pca.write(bytes([0xFA, 0, 0, 0, 0x10]))  # ALL_LED off reaches every channel
    assert pca.duty(2) == 0.0 and pca.answers(0x40) and not pca.answers(0x70)


def test_pca9685_without_auto_increment_rewrites_one_register():
    pca = PCA9685(0x41)
    pca.write(bytes([0x00, 0x00]))  # awake, AI off
    pca.write(bytes([0x08, 0x11, 0x22]))  # both bytes land in LED0_OFF_L
    assert pca.regs[0x08] == 0x22 and pca.regs[0x09] == 0x10


def test_sx1509_reset_needs_both_keys_in_order():
    sx = SX1509(0x3E)
    sx.write(bytes([0x0E, 0x00, 0x00]))  # all outputs
    sx.write(bytes([0x10, 0x80, 0x01]))  # DataB bit 7 -> pin 15, DataA bit 0 -> pin 0
    assert [sx.level(p) for p in (0, 1, 15)] == [1, 0, 1]
    sx.write(bytes([0x7D, 0x34]))  # wrong order: no reset
    assert sx.level(0) == 1
    sx.write(bytes([0x7D, 0x12]))
    sx.write(bytes([0x7D, 0x34]))
    assert sx.level(0) == 0 and sx.regs[0x0F] == 0xFF  # inputs again


def test_mux_routes_and_allcall():
    a, b = PCA9685(0x40), PCA9685(0x40)
    bus = I2CBus(root=[], mux=TCA9548A(0x74), channels={0: [a], 1: [b]})
    assert not bus.write(0x40, b"\x00\x20")  # no channel selected
    assert bus.write(0x74, b"\x02") and bus.write(0x40, b"\x00\x20")
    assert b.regs[0] == 0x20 and a.regs[0] == 0x11
    assert bus.write(0x74, b"\x03") and bus.write(0x70, b"\x00\x10")  # All-Call reaches a, not b
    assert a.regs[0] == 0x10 and b.regs[0] == 0x20


def _frame(vb, seq, cmd, payload=b"", now=0):
    out = vb.receive(P.encode_frame(seq, cmd, payload), now)
    return P.decode_frame(out[:-1])


def test_virtual_board_currents_follow_the_registers():
    board = default_board_map(11)
    seen = []
    vb = VirtualBoard(board, on_change=seen.append)
    seq = 0
    for u in board.units:
        seq += 1
        assert _frame(vb, seq, Cmd.CONFIG_UNIT, P.pack_config_unit(u.id, *board.config_fields(u))).cmd == 0x82
    c1, c2 = board.coil(1, 1), board.coil(11, 11)
    entries = [(c1.unit, c1.channel, 1, 2048), (c2.unit, c2.channel, 0, 4095)]
    assert _frame(vb, seq + 1, Cmd.SET_COILS, P.pack_set_coils(entries)).cmd == 0x83
    assert not np.any(vb.currents())  # staged, not applied
    assert _frame(vb, seq + 2, Cmd.APPLY, now=100).cmd == 0x84
    want = np.zeros((11, 11))
    want[0, 0], want[10, 10] = 0.5, -1.0
    np.testing.assert_array_equal(vb.currents(), want)
    assert len(seen) == 1 and np.array_equal(seen[0], want)
    vb.tick(599)
    assert np.any(vb.currents())
    vb.tick(600)  # 500 ms after the APPLY frame
    assert not np.any(vb.currents()) and len(seen) == 2
    st = P.parse_status(_frame(vb, seq + 3, Cmd.STATUS, now=700).payload)
    assert st.watchdog_tripped and st.energised_coils == 0 and st.uptime_ms == 700


def test_a_time_older_than_the_last_frame_trips_the_watchdog_so_servers_read_the_clock_under_the_lock():
    # The firmware's clock is unsigned: a tick stamped 1 ms before the last frame reads as 2**32 - 1 ms
    # later. A pty thread that read the clock before a TCP thread's frame but ticked after it did exactly
    # this and switched a coil off mid self-test; served boards now read the clock inside the lock.
    board = default_board_map(8)
    vb = VirtualBoard(board)
    u = board.units[0]
    _frame(vb, 1, Cmd.CONFIG_UNIT, P.pack_config_unit(u.id, *board.config_fields(u)))
    c = board.coil(1, 1)
    _frame(vb, 2, Cmd.SET_COILS, P.pack_set_coils([(c.unit, c.channel, 1, 2048)]))
    _frame(vb, 3, Cmd.APPLY, now=1000)
    vb.tick(999)
    assert not np.any(vb.currents())
    # Without a time the board reads its own clock under the lock: never earlier than the last frame.
    vb.receive(P.encode_frame(4, Cmd.SET_COILS, P.pack_set_coils([(c.unit, c.channel, 1, 2048)])))
    assert P.decode_frame(vb.receive(P.encode_frame(5, Cmd.APPLY))[:-1]).cmd == 0x84
    vb.tick()
    assert vb.currents()[0, 0] == 0.5


@pytest.mark.parametrize("how", ["pty", "tcp"])
def test_served_board_drives_coils_through_pyserial(how, tmp_path):
    board = default_board_map(8)
    vb = VirtualBoard(board)
    with VirtualBoardServer(vb) as srv:
        if how == "pty":
            port = str(tmp_path / "tty")
            srv.serve_pty(port)
        else:
            port = f"socket://127.0.0.1:{srv.serve_tcp(0)}"
        with CoilBoard.open(port, board) as dev:
            pattern = np.zeros((8, 8))
            pattern[3, 4], pattern[7, 0] = 0.25, -0.75
            dev.set_currents(pattern)
            # 0.25 A -> duty round(0.25 * 4095) = 1024 -> 1024/4096; 0.75 A -> 3071 -> 3071/4096
            want = np.zeros((8, 8))
            want[3, 4], want[7, 0] = 1024 / 4096, -3071 / 4096
            np.testing.assert_allclose(vb.currents(), want, rtol=0, atol=1e-12)
            assert dev.read_unit(board.coil(4, 5).unit)[board.coil(4, 5).channel] == (1, 1024)
        assert not np.any(vb.currents())  # the context manager sent ALL_OFF


def test_vectorised_chip_readout_equals_the_per_channel_rules():
    rng = np.random.default_rng(7)
    for _ in range(200):
        pca, sx = PCA9685(0x40), SX1509(0x3E)
        pca.regs[:] = rng.integers(0, 256, 256)
        if rng.random() < 0.8:
            pca.regs[0] &= 0xEF  # mostly awake
        sx.regs[:] = rng.integers(0, 256, 128)
        np.testing.assert_array_equal(pca.duties(), [pca.duty(c) for c in range(16)])
        np.testing.assert_array_equal(sx.levels().astype(int), [sx.level(k) for k in range(16)])


# -- current limits in the firmware twin ----------------------------------------------------


def _registers(vb):
    return [(pca.regs.copy(), sx.regs.copy()) for pca, sx in vb.chips.values()]


def _same_registers(a, b):
    return all(np.array_equal(p, q) and np.array_equal(s, t) for (p, s), (q, t) in zip(a, b))


def _limits_board():
    """The 11x11 virtual board, configured, with limits of 2000 counts per coil and 3000 in total."""
    board = default_board_map(11)
    vb = VirtualBoard(board)
    for seq, u in enumerate(board.units, start=1):
        assert _frame(vb, seq, Cmd.CONFIG_UNIT, P.pack_config_unit(u.id, *board.config_fields(u))).cmd == 0x82
    reply = _frame(vb, 9, Cmd.LIMITS, P.pack_limits(2000, 3000))
    assert P.parse_limits(reply.payload) == P.Limits(2000, 3000, 4095, 60 * 4095)
    return board, vb


def test_twin_applies_a_pattern_at_both_limits_and_refuses_one_count_more_without_a_register_write():
    board, vb = _limits_board()
    a, b, c = board.coil(1, 1), board.coil(11, 11), board.coil(6, 6)
    at_limit = [(a.unit, a.channel, 1, 2000), (b.unit, b.channel, 0, 1000)]  # 2000 on one coil, 3000 in total
    assert _frame(vb, 10, Cmd.SET_COILS, P.pack_set_coils(at_limit)).cmd == 0x83
    assert _frame(vb, 11, Cmd.APPLY).cmd == 0x84
    want = np.zeros((11, 11))
    want[0, 0], want[10, 10] = 2000 / 4096, -1000 / 4096
    np.testing.assert_array_equal(vb.currents(), want)
    before = _registers(vb)
    # A frame with one coil over 2000: NAK, and its good entry is not staged either.
    over = [(c.unit, c.channel, 1, 10), (a.unit, a.channel, 1, 2001)]
    assert _frame(vb, 12, Cmd.SET_COILS, P.pack_set_coils(over)) == P.Frame(12, P.NAK,
                                                                            bytes((Cmd.SET_COILS, P.Err.OVER_LIMIT)))
    assert vb.core.staged[c.unit][c.channel] == 0
    # Every coil within 2000 but 3001 in total: APPLY refused, the staged pattern dropped.
    assert _frame(vb, 13, Cmd.SET_COILS, P.pack_set_coils([(c.unit, c.channel, 1, 1)])).cmd == 0x83
    assert _frame(vb, 14, Cmd.APPLY) == P.Frame(14, P.NAK, bytes((Cmd.APPLY, P.Err.OVER_LIMIT)))
    assert _same_registers(before, _registers(vb)) and vb.core.staged == vb.core.active
    np.testing.assert_array_equal(vb.currents(), want)


def test_twin_limits_cannot_exceed_the_ceiling_and_new_limits_switch_the_coils_off():
    board, vb = _limits_board()
    a = board.coil(3, 3)
    _frame(vb, 10, Cmd.SET_COILS, P.pack_set_coils([(a.unit, a.channel, 1, 1500)]))
    _frame(vb, 11, Cmd.APPLY)
    assert vb.currents()[2, 2] > 0
    for seq, (coil, total) in enumerate([(4096, 100), (100, 60 * 4095 + 1), (0xFFFF, 0xFFFFFFFF)], start=12):
        reply = _frame(vb, seq, Cmd.LIMITS, struct.pack("<HI", coil, total))
        assert reply.payload == bytes((Cmd.LIMITS, P.Err.BAD_ARG))
    assert (vb.core.max_coil_duty, vb.core.max_total_duty) == (2000, 3000) and vb.currents()[2, 2] > 0
    reply = _frame(vb, 15, Cmd.LIMITS, P.pack_limits(4095, 60 * 4095))  # up to the ceiling again
    assert P.parse_limits(reply.payload) == P.Limits(4095, 245700, 4095, 245700)
    assert not np.any(vb.currents())  # the pattern was checked against the old limits: off
    assert _frame(vb, 16, Cmd.LIMITS, b"\x00" * 5).payload == bytes((Cmd.LIMITS, P.Err.BAD_LENGTH))


def test_twin_refuses_every_coil_at_full_duty():
    # The case: 121 coils at full duty ask 121 A of the 60 A supply.
    board = default_board_map(11)
    vb = VirtualBoard(board)
    for seq, u in enumerate(board.units, start=1):
        _frame(vb, seq, Cmd.CONFIG_UNIT, P.pack_config_unit(u.id, *board.config_fields(u)))
    entries = [(c.unit, c.channel, 1, 4095) for c in board.coils.values()]
    before = _registers(vb)
    for seq, k in enumerate(range(0, 121, P.MAX_COILS_PER_FRAME), start=9):
        assert _frame(vb, seq, Cmd.SET_COILS, P.pack_set_coils(entries[k : k + P.MAX_COILS_PER_FRAME])).cmd == 0x83
    assert _frame(vb, 11, Cmd.APPLY).payload == bytes((Cmd.APPLY, P.Err.OVER_LIMIT))
    assert _same_registers(before, _registers(vb)) and not np.any(vb.currents())
    # 60 coils at full duty is exactly the 60 A ceiling: applied.
    assert _frame(vb, 12, Cmd.SET_COILS, P.pack_set_coils(entries[:60])).cmd == 0x83
    assert _frame(vb, 13, Cmd.APPLY).cmd == 0x84
    assert np.count_nonzero(vb.currents()) == 60 and vb.currents().sum() == 60.0


def test_link_is_refused_when_it_exists_and_removed_at_stop_only_while_it_is_ours(tmp_path):
    import os

    from coilbot.errors import BadInput

    board = VirtualBoard(default_board_map(8))
    (tmp_path / "target").write_text("someone else's")
    os.symlink(tmp_path / "target", tmp_path / "taken")
    with pytest.raises(BadInput, match="already exists \\(a symlink\\)"):
        VirtualBoardServer(board).serve_pty(tmp_path / "taken")
    assert os.readlink(tmp_path / "taken") == str(tmp_path / "target")  # not replaced
    srv = VirtualBoardServer(board)
    path = srv.serve_pty(tmp_path / "tty")
    assert os.readlink(tmp_path / "tty") == path
    srv.stop()
    assert not (tmp_path / "tty").is_symlink()  # ours: removed
    srv = VirtualBoardServer(board)
    srv.serve_pty(tmp_path / "tty2")
    (tmp_path / "tty2").unlink()
    os.symlink(tmp_path / "target", tmp_path / "tty2")  # replaced by someone else while serving
    srv.stop()
    assert os.readlink(tmp_path / "tty2") == str(tmp_path / "target")  # not ours any more: left alone
    with pytest.raises(BadInput, match="--port must be an integer in 0..65535, got 70000"):
        VirtualBoardServer(board).serve_tcp(70000)
