"""Reliability: fuzzing the Python firmware twin, host killed mid-run, vanished ports.

Frames fuzzed here (Python twin): hypothesis 150 examples x 40 frames = 6,000
plus a deterministic 6,000-frame loop = 12,000.  The C++ core gets 20,000 in
``firmware/host/test_core.cpp`` (run by tests/test_firmware_host.py).
"""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilbot.errors import HardwareError
from coilbot.hardware import protocol as P
from coilbot.hardware.board import CoilBoard
from coilbot.hardware.board_map import default_board_map
from coilbot.hardware.protocol import Cmd
from coilbot.hardware.virtual_board import VirtualBoard, VirtualBoardServer

BOARD = default_board_map(11)


class Host:
    """A well-behaved host driving a VirtualBoard in virtual time, remembering its frames."""

    def __init__(self, rng):
        self.vb = VirtualBoard(BOARD)
        self.seq, self.now, self.sent = 0, 0, []
        self.send(Cmd.HELLO)
        for u in BOARD.units:
            self.send(Cmd.CONFIG_UNIT, P.pack_config_unit(u.id, *BOARD.config_fields(u)))
        self.pattern(rng)

    def send(self, cmd, payload=b""):
        self.seq = (self.seq + 1) & 0xFF
        wire = P.encode_frame(self.seq, cmd, payload)
        self.sent.append(wire)
        del self.sent[1:-200]  # keep HELLO and the recent frames
        reply = P.decode_frame(self.vb.receive(wire, self.now)[:-1])
        assert reply.seq == self.seq and reply.cmd == cmd | 0x80, reply
        return reply

    def pattern(self, rng):
        coils = list(BOARD.coils.values())
        pick = rng.choice(len(coils), size=6, replace=False)
        entries = [(coils[k].unit, coils[k].channel, int(rng.integers(2)), int(rng.integers(1, 4096))) for k in pick]
        self.send(Cmd.SET_COILS, P.pack_set_coils(entries))
        self.send(Cmd.APPLY)

    def state(self):
        return self.vb.currents(), [row[:] for row in self.vb.core.active]


def _damage(host, kind, data, rng):
    good = bytearray(host.sent[int(rng.integers(len(host.sent)))])
    if kind == "random":
        return bytes(data)
    if kind == "truncated":
        return bytes(good[: int(rng.integers(1, len(good) - 1))]) + b"\x00"  # a lone delimiter is no frame
    if kind == "flipped":
        bad = bytearray(good)
        for _ in range(int(rng.integers(1, 4))):
            bad[int(rng.integers(len(bad) - 1))] ^= 1 << int(rng.integers(8))
        if bad == good:
            bad[0] ^= 1
        return bytes(bad)
    if kind == "replayed_old":  # an earlier frame (<= 127 back, the window's reach), HELLO first half the time
        recent = host.sent[1:-1][-127:]  # not HELLO (sent[0]), not the last frame
        old = bytes(recent[int(rng.integers(len(recent)))])
        return (host.sent[0] + old) if rng.random() < 0.5 else old
    return bytes(host.sent[-1])  # replay of the last frame: cached reply, no effect


def _check_one(host, kind, wire):
    cur_before, act_before = host.state()
    ok_before, bad_before = host.vb.core.frames_ok, host.vb.core.frames_bad
    out = host.vb.receive(wire, host.now)
    cur_after, act_after = host.state()
    # Coils exactly as they were (no bad frame may change or switch anything).
    assert np.array_equal(cur_before, cur_after) and act_before == act_after
    hello = kind == "replayed_old" and wire.startswith(host.sent[0])
    assert host.vb.core.frames_ok == ok_before + hello  # nothing executed (but a replayed HELLO)
    if kind == "replayed_last":
        assert out == host.vb.core.cached_reply
    elif kind == "replayed_old":
        # A replayed HELLO is answered (it changes no coil) but does not re-open the window.
        assert host.vb.core.frames_bad == bad_before + 1
        assert P.decode_frame(P.FrameSplitter().feed(out)[-1]).payload[1] == P.Err.STALE_SEQ
    else:
        assert host.vb.core.frames_bad > bad_before  # rejected, with a NAK per damaged piece
        for piece in P.FrameSplitter().feed(out):
            assert P.decode_frame(piece).cmd == P.NAK
    # The link still works afterwards.
    host.send(Cmd.HEARTBEAT)


KINDS = ["random", "truncated", "flipped", "replayed_old", "replayed_last"]


@settings(max_examples=150, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), junk=st.lists(st.binary(min_size=1, max_size=400), min_size=40, max_size=40),
       kinds=st.lists(st.sampled_from(KINDS), min_size=40, max_size=40))
def test_fuzzed_frames_never_change_the_coils(seed, junk, kinds):
    rng = np.random.default_rng(seed)
    host = Host(rng)
    for kind, data in zip(kinds, junk):
        data = bytes(b or 1 for b in data) + b"\x00" if kind == "random" else data
        _check_one(host, kind, _damage(host, kind, data, rng))


def test_deterministic_fuzz_loop_6000_frames():
    rng = np.random.default_rng(2024)
    host = Host(rng)
    counts = dict.fromkeys(KINDS, 0)
    for i in range(6000):
        kind = KINDS[i % len(KINDS)]
        junk = bytes(rng.integers(1, 256, size=int(rng.integers(1, 400)), dtype=np.uint8)) + b"\x00"
        _check_one(host, kind, _damage(host, kind, junk, rng))
        counts[kind] += 1
        if i % 200 == 0:
            host.pattern(rng)
    assert sum(counts.values()) == 6000
    assert host.vb.core.energised()


_KILLED_HOST = textwrap.dedent("""
    import sys, time
    from coilbot.hardware.board import CoilBoard
    from coilbot.hardware.board_map import default_board_map
    dev = CoilBoard.open(sys.argv[1], default_board_map(11))
    dev.set_currents({(6, 6): 0.8, (1, 1): -0.4})
    print("on", flush=True)
    time.sleep(60)  # heartbeats every 150 ms keep the coils on until we are killed
""")


@pytest.mark.parametrize("how", ["pty", "tcp"])
def test_killed_host_is_cut_off_by_the_watchdog(how, tmp_path):
    vb = VirtualBoard(BOARD)
    with VirtualBoardServer(vb, poll_s=0.002) as srv:
        url = srv.serve_pty(tmp_path / "tty") if how == "pty" else f"socket://127.0.0.1:{srv.serve_tcp(0)}"
        host = subprocess.Popen([sys.executable, "-c", _KILLED_HOST, str(url)], stdout=subprocess.PIPE, text=True)
        try:
            assert host.stdout.readline().strip() == "on"
            time.sleep(0.7)  # past one watchdog period: heartbeats are holding the coils
            assert vb.currents()[5, 5] > 0
            t_kill = time.monotonic()
            os.kill(host.pid, signal.SIGKILL)  # no handler, no atexit: only the watchdog can help
            while np.any(vb.currents()) and time.monotonic() - t_kill < 2.0:
                time.sleep(0.001)
            t_off = time.monotonic()
        finally:
            host.kill()
            host.wait()
        assert not np.any(vb.currents())
        assert vb.core.flags & P.STATUS_WATCHDOG_TRIPPED
        after_kill, after_last_frame = t_off - t_kill, t_off - srv.last_rx
        print(f"watchdog ({how}): off {after_kill * 1000:.0f} ms after kill -9, {after_last_frame * 1000:.0f} ms after "
              f"the last frame")
        # The firmware rule: off 500 ms after the last valid frame (+ the 2 ms poll and
        # scheduling slack on a loaded CI machine).  The last heartbeat precedes the kill by
        # 0..150 ms, so the kill-to-off latency is 350..500 ms (+ slack).
        assert 0.5 <= after_last_frame <= 0.56
        assert after_kill <= 0.56


@pytest.mark.parametrize("how", ["pty", "tcp"])
def test_vanished_port_gives_a_clear_error(how, tmp_path):
    vb = VirtualBoard(BOARD)
    srv = VirtualBoardServer(vb)
    url = srv.serve_pty(tmp_path / "tty") if how == "pty" else f"socket://127.0.0.1:{srv.serve_tcp(0)}"
    dev = CoilBoard.open(str(url), BOARD, keepalive=None, handle_signals=False, retries=1, timeout=0.1)
    dev.status()
    srv.stop()  # the USB cable is pulled
    with pytest.raises(HardwareError, match=f"(serial port {url}|board on {url})"):
        dev.status()
    with pytest.raises(HardwareError):
        dev.close()  # cannot switch off: says so, and names the watchdog fallback
