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
from coilbot.hardware import protocol as P
from coilbot.hardware.board import CoilBoard, CurrentLimitError
from coilbot.hardware.board_map import default_board_map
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


def _board(n=8, faults=(), **kw):
    bm = default_board_map(n)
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
    with pytest.raises(CurrentLimitError, match=r"coil \(3, 6\) asks -1.200 A, over the 1.0 A per-coil limit .* on scripted"):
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
    with pytest.raises(RuntimeError):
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
    import sys, time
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


@pytest.mark.parametrize("mode, sig", [("with", signal.SIGTERM), ("with", signal.SIGINT), ("bare", signal.SIGTERM),
                                       ("atexit", None)])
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
    # SIGTERM -> SystemExit(143); an unhandled KeyboardInterrupt makes Python die by SIGINT (-2).
    expected = {signal.SIGTERM: 128 + signal.SIGTERM, signal.SIGINT: -signal.SIGINT, None: 0}[sig]
    assert child.returncode == expected
