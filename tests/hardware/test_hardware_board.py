"""CoilBoard against scripted transports: limits, retries, errors, every exit path sends ALL_OFF."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from coilbot.errors import BadInput, HardwareError
from coilbot.hardware import firmware_model
from coilbot.hardware import protocol as P
from coilbot.hardware.board import CoilBoard, CurrentLimitError
from coilbot.hardware.board_map import board_map_from_dict, default_board_map
from coilbot.hardware.firmware_model import FirmwareCore
from coilbot.hardware.protocol import Cmd
from coilbot.hardware.virtual_board import VirtualBoard, VirtualBoardServer


class ScriptedTransport:
    """A transport in front of an in-process VirtualBoard, with scripted faults.

    ``faults`` is a list consumed one per written frame: None (deliver),
    "drop" (the board executes, the reply is lost), "lose" (the frame is lost),
    "corrupt" (the reply arrives with a flipped bit).
    """

    name = "scripted"

    def __init__(self, vb, faults=()):
        self.vb, self.faults, self.frames, self.pending, self.now = vb, list(faults), [], b"", 0

    def write(self, data):
        self.frames.append(P.decode_frame(data[:-1]))
        fault = self.faults.pop(0) if self.faults else None
        if fault == "lose":
            return
        reply = self.vb.receive(data, self.now)
        if fault == "drop":
            return
        if fault == "corrupt":
            reply = bytearray(reply)
            reply[1] ^= 0x01
            reply = bytes(reply)
        self.pending += reply

    def read(self, n, timeout):
        if not self.pending:
            time.sleep(min(timeout, 0.001))
            return b""
        out, self.pending = self.pending[:n], self.pending[n:]
        return out

    def close(self):
        self.closed = True


def _board(n=8, faults=(), bm=None, **kw):
    bm = bm or default_board_map(n)
    vb = VirtualBoard(bm)
    t = ScriptedTransport(vb)
    dev = CoilBoard(t, bm, keepalive=None, handle_signals=False, timeout=0.02, **kw)
    dev.hello()
    dev.configure()
    t.frames.clear()
    t.faults = list(faults)
    return dev, vb, t


def test_limits_are_checked_before_anything_is_sent():
    dev, vb, t = _board(8)
    pattern = np.zeros((8, 8))
    pattern[2, 5] = -1.2
    with pytest.raises(CurrentLimitError,
                       match=r"coil \(3, 6\) asks -1.200 A, over the 1.0 A per-coil limit .* on scripted"):
        dev.set_currents(pattern)
    with pytest.raises(CurrentLimitError, match="64.00 A in total, over the 60.0 A supply limit"):
        dev.set_currents(np.ones((8, 8)))
    with pytest.raises(BadInput, match=r"shape \(8, 8\)"):
        dev.set_currents(np.zeros((11, 11)))
    with pytest.raises(BadInput, match="finite"):
        dev.set_currents(np.full((8, 8), np.nan))
    with pytest.raises(BadInput, match=r"coil \(9, 1\) is not on"):
        dev.set_currents({(9, 1): 0.1})
    assert t.frames == []  # nothing reached the wire
    assert isinstance(CurrentLimitError("x"), HardwareError) and isinstance(CurrentLimitError("x"), BadInput)
    np.testing.assert_array_equal(vb.currents(), 0)


def _map(n=11, **limits):
    d = default_board_map(n)
    units = [{"id": u.id, "pca9685": u.pca9685, "sx1509": u.sx1509, "coils": [list(rc) for rc in u.coils],
              **({} if u.mux_channel is None else {"mux_channel": u.mux_channel})} for u in d.units]
    mux = {} if d.mux_address is None else {"mux": {"address": d.mux_address}}
    return board_map_from_dict({"name": f"{n}x{n} test", "n": n, "units": units, **mux, **limits})


def test_configure_hands_the_map_limits_to_the_firmware():
    dev, vb, t = _board(11)
    assert dev.firmware_limits == P.Limits(4095, 245700, 4095, 245700)
    assert (vb.core.max_coil_duty, vb.core.max_total_duty) == (4095, 245700)
    # Lower limits in the map: 0.5 A -> round(2047.5) = 2048 counts, 2 A -> 8190 counts.
    dev, vb, t = _board(bm=_map(max_coil_current=0.5, max_total_current=2.0))
    assert (vb.core.max_coil_duty, vb.core.max_total_duty) == (2048, 8190)
    assert dev.firmware_limits == P.Limits(2048, 8190, 4095, 245700)


def test_firmware_refuses_what_a_host_skipping_its_checks_sends():
    # Raw frames past CoilBoard's own checks: the firmware is the last line.
    dev, vb, t = _board(bm=_map(max_coil_current=0.5, max_total_current=2.0))
    a, b, c = (dev.board.coil(*rc) for rc in ((1, 1), (2, 2), (3, 3)))
    dev.set_currents({(1, 1): 0.5, (2, 2): 0.5, (3, 3): 0.5})  # 3 x 2048 = 6144 counts: within 8190
    on = vb.currents().copy()
    with pytest.raises(HardwareError, match="rejected SET_COILS: OVER_LIMIT"):
        dev.request(Cmd.SET_COILS, P.pack_set_coils([(a.unit, a.channel, 1, 2049)]))
    dev.request(Cmd.SET_COILS, P.pack_set_coils([(a.unit, a.channel, 1, 2048), (b.unit, b.channel, 1, 2048),
                                                 (c.unit, c.channel, 1, 2048), (0, 9, 1, 2047)]))  # 8191 counts
    with pytest.raises(HardwareError, match="rejected APPLY: OVER_LIMIT"):
        dev.request(Cmd.APPLY)
    np.testing.assert_array_equal(vb.currents(), on)
    # The case: every coil at full duty from a host that checks nothing, on the shipped map.
    dev, vb, t = _board(11)
    entries = [(c.unit, c.channel, 1, 4095) for c in dev.board.coils.values()]
    for k in range(0, len(entries), P.MAX_COILS_PER_FRAME):
        dev.request(Cmd.SET_COILS, P.pack_set_coils(entries[k : k + P.MAX_COILS_PER_FRAME]))
    with pytest.raises(HardwareError, match="rejected APPLY: OVER_LIMIT"):
        dev.request(Cmd.APPLY)
    assert not np.any(vb.currents())


def test_host_checks_duty_counts_after_rounding_like_the_firmware():
    bm = board_map_from_dict({"name": "tiny", "n": 2, "max_total_current": 0.0003,
                              "units": [{"id": 0, "pca9685": 0x40, "sx1509": 0x3E,
                                         "coils": [[1, 1], [1, 2], [2, 1], [2, 2]]}]})
    assert bm.duty_limits == (4095, 1)  # 0.0003 A * 4095 = 1.23 -> 1 count in total
    dev, vb, t = _board(bm=bm)
    # 0.3 mA in amperes is within the limit, but each 0.15 mA coil rounds up to 1 count (0.61): 2 > 1.
    with pytest.raises(CurrentLimitError, match="1 duty counts on one coil and 2 in total after rounding"):
        dev.set_currents({(1, 1): 0.00015, (2, 2): 0.00015})
    assert t.frames == []
    dev.set_currents({(1, 1): 0.0003})
    assert vb.core.active[0][0] == P.DIRECTION_BIT | 1  # positive current, 1 count


def test_a_map_over_the_firmware_ceiling_is_refused_at_configure():
    bm = default_board_map(8)
    vb = VirtualBoard(bm)
    vb.core = FirmwareCore(vb.bus, ceiling_total_duty=5000)  # firmware built with a lower ceiling
    dev = CoilBoard(ScriptedTransport(vb), bm, keepalive=None, handle_signals=False, timeout=0.02)
    dev.hello()
    with pytest.raises(HardwareError, match=r"allows 4095 duty counts per coil and 245700 in total, over the "
                                            r"firmware's compile-time ceiling \(4095 and 5000\) on scripted"):
        dev.configure()
    assert vb.core.max_total_duty == 5000 and not any(vb.core.units)  # nothing configured


def test_firmware_older_than_limits_gets_no_limits_command(monkeypatch):
    monkeypatch.setattr(firmware_model, "FIRMWARE_VERSION", (1, 0, 0))
    bm = default_board_map(8)
    vb = VirtualBoard(bm)
    t = ScriptedTransport(vb)
    dev = CoilBoard(t, bm, keepalive=None, handle_signals=False, timeout=0.02)
    assert dev.hello().firmware == (1, 0, 0)
    dev.configure()
    assert Cmd.LIMITS not in [f.cmd for f in t.frames] and dev.firmware_limits is None
    dev.set_currents({(1, 1): 0.5})  # host-side checks only, as before
    assert vb.currents()[0, 0] > 0


def test_duties_and_split_frames_for_121_coils():
    dev, vb, t = _board(11)
    pattern = np.full((11, 11), 0.1)
    pattern[5, 5] = -1.0
    dev.set_currents(pattern)
    # 121 coils -> SET_COILS with 62 and 59 entries, then one APPLY.
    assert [f.cmd for f in t.frames] == [Cmd.SET_COILS, Cmd.SET_COILS, Cmd.APPLY]
    assert [f.payload[0] for f in t.frames[:2]] == [62, 59]
    d = dict(((u, ch), (dr, duty)) for u, ch, dr, duty in dev.duties(pattern))
    c = default_board_map(11).coil(6, 6)
    assert d[(c.unit, c.channel)] == (0, 4095) and d[(0, 0)] == (1, 410)  # round(0.1 * 4095) = 410
    want = np.full((11, 11), 410 / 4096)
    want[5, 5] = -1.0
    np.testing.assert_allclose(vb.currents(), want, atol=1e-12)


def test_lost_reply_is_resent_with_the_same_seq_and_not_executed_twice():
    dev, vb, t = _board(8, faults=["drop", None])
    ok_before = vb.core.frames_ok
    dev.heartbeat()
    assert len(t.frames) == 2 and t.frames[0] == t.frames[1]  # same seq, same bytes
    assert vb.core.frames_ok == ok_before + 1  # executed once; the resend got the cached reply


def test_corrupt_reply_and_lost_frame_are_retried():
    dev, vb, t = _board(8, faults=["corrupt", "lose", None])
    st = dev.status()
    assert len(t.frames) == 3 and isinstance(st, P.Status)


def test_timeout_names_command_port_and_tries():
    dev, vb, t = _board(8, faults=["lose"] * 10, retries=2)
    with pytest.raises(HardwareError, match=r"no valid reply from the board on scripted to STATUS after 3 tries"):
        dev.status()
    assert len(t.frames) == 3


def test_nak_becomes_a_named_error():
    dev, vb, t = _board(8)
    with pytest.raises(HardwareError, match="rejected READ_UNIT: NOT_CONFIGURED"):
        dev.read_unit(7)  # 8x8 has units 0..3


def test_context_manager_sends_all_off_on_exception():
    bm = default_board_map(8)
    vb = VirtualBoard(bm)
    t = ScriptedTransport(vb)
    with pytest.raises(RuntimeError):  # noqa: PT012 - an exception inside the session is what is tested
        with CoilBoard(t, bm, keepalive=None, handle_signals=False) as dev:
            dev.hello()
            dev.configure()
            dev.set_currents({(1, 1): 0.5})
            assert vb.currents()[0, 0] == 0.5
            raise RuntimeError("boom")
    assert t.frames[-1].cmd == Cmd.ALL_OFF and not np.any(vb.currents()) and t.closed
    with pytest.raises(HardwareError, match="closed"):
        dev.status()


def test_keepalive_holds_coils_past_the_watchdog():
    bm = default_board_map(8)
    vb = VirtualBoard(bm)
    with VirtualBoardServer(vb) as srv:
        url = f"socket://127.0.0.1:{srv.serve_tcp(0)}"
        with CoilBoard.open(url, bm) as dev:
            dev.set_currents({(2, 2): 0.3})
            time.sleep(0.8)  # > 500 ms without commands: heartbeats keep it on
            assert vb.currents()[1, 1] > 0 and not dev.status().watchdog_tripped


_CHILD = textwrap.dedent("""
    import signal, sys, time
    # Python's own SIGINT handler, as a program started from a terminal has: a background job (`make test &`)
    # inherits SIGINT ignored, and the child would then never see the Ctrl-C this test sends.
    signal.signal(signal.SIGINT, signal.default_int_handler)
    from coilbot.hardware.board import CoilBoard
    from coilbot.hardware.board_map import default_board_map
    mode = sys.argv[2]
    dev = CoilBoard.open(sys.argv[1], default_board_map(8))
    if mode == "with":
        with dev:
            dev.set_currents({(1, 1): 0.5, (8, 8): -0.5})
            print("on", flush=True)
            time.sleep(30)
    else:
        dev.set_currents({(1, 1): 0.5, (8, 8): -0.5})
        print("on", flush=True)
        if mode == "atexit":
            sys.stdin.readline()  # the parent has seen the coils on
            sys.exit(0)
        time.sleep(30)
""")


@pytest.mark.parametrize(("mode", "sig"), [("with", signal.SIGTERM), ("with", signal.SIGINT), ("bare", signal.SIGTERM),
                                       ("with", signal.SIGHUP), ("bare", signal.SIGHUP), ("with", signal.SIGQUIT),
                                       ("bare", signal.SIGQUIT), ("atexit", None)])
def test_every_exit_path_of_the_host_sends_all_off(mode, sig):
    bm = default_board_map(8)
    vb = VirtualBoard(bm)
    with VirtualBoardServer(vb) as srv:
        url = f"socket://127.0.0.1:{srv.serve_tcp(0)}"
        child = subprocess.Popen([sys.executable, "-c", _CHILD, url, mode], stdin=subprocess.PIPE,
                                 stdout=subprocess.PIPE, text=True)
        try:
            assert child.stdout.readline().strip() == "on"
            assert vb.currents()[0, 0] == 0.5
            if sig is not None:
                os.kill(child.pid, sig)
            else:
                child.stdin.write("exit\n")
                child.stdin.flush()
            child.wait(timeout=10)
        finally:
            if child.poll() is None:
                child.kill()
        # Off, and by the host's ALL_OFF (the watchdog never had to act).
        assert not np.any(vb.currents())
        assert not (vb.core.flags & P.STATUS_WATCHDOG_TRIPPED)
    # SIGTERM, SIGHUP, SIGQUIT -> SystemExit(128 + signum); an unhandled KeyboardInterrupt makes Python die by SIGINT
    # (-2).
    expected = {signal.SIGINT: -signal.SIGINT, None: 0}.get(sig, 128 + (sig or 0))
    assert child.returncode == expected
