"""The C++ firmware core on the host: unit tests, fuzz, and byte-for-byte equality with the Python twin.

The AVR build and the simavr run need ``gcc-avr avr-libc simavr libsimavr-dev
libelf-dev pkg-config`` (apt).  They fail when the tools are missing, unless
``COILBOT_SKIP_AVR=1`` says so on purpose (then they skip with that reason).
"""

import os
import re
import shutil
import struct
import subprocess
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilbot.hardware import protocol as P
from coilbot.hardware.board_map import default_board_map
from coilbot.hardware.firmware_model import FirmwareCore
from coilbot.hardware.protocol import Cmd
from coilbot.hardware.virtual_board import build_bus

FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"


@pytest.fixture(scope="module")
def build_dir(tmp_path_factory):
    return tmp_path_factory.mktemp("fw-build")


def _make(target, build_dir, **env):
    return subprocess.run(["make", "-C", str(FIRMWARE), target, f"BUILD={build_dir}",
                           *(f"{k}={v}" for k, v in env.items())],
                          capture_output=True, text=True, timeout=240)


def test_host_unit_tests_and_fuzz(build_dir):
    r = _make("test", build_dir)
    assert r.returncode == 0, r.stdout + r.stderr
    m = re.search(r"fuzz: (\d+) frames \((\d+) replays\), (\d+) rejected", r.stdout)
    frames, replays, rejected = map(int, m.groups())
    assert frames == 20000 and rejected == frames - replays  # every damaged frame rejected
    assert re.search(r"(\d+) checks, 0 failures", r.stdout)
    # The Arduino sketch itself, compiled against host stubs of Serial/Wire/millis and run.
    assert re.search(r"sketch: \d+ I2C writes, 4 reply frames, 0 failures", r.stdout)


# -- the C++ core and the Python twin on the same byte streams -----------------------


def _hostsim(build_dir):
    exe = build_dir / "hostsim"
    if not exe.exists():
        r = _make("host", build_dir)
        assert r.returncode == 0, r.stdout + r.stderr
    return exe


def _dev_args(board):
    args = [] if board.mux_address is None else ["--mux", f"{board.mux_address:x}"]
    for u in board.units:
        ch = -1 if u.mux_channel is None else u.mux_channel
        args += ["--dev", f"p:{u.pca9685:x}:{ch}", "--dev", f"s:{u.sx1509:x}:{ch}"]
    return args


def python_trace(board, script: list[tuple[str, object]], **ceilings) -> list[str]:
    """What hostsim prints for ``script``, computed by the Python twin (``ceilings``: its compile-time ceilings)."""
    bus, _ = build_bus(board, record=True)
    core = FirmwareCore(bus, **ceilings)
    lines, now, seen = [], 0, 0

    def flush():
        nonlocal seen
        for addr, data in bus.log[seen:]:
            lines.append(f"I {addr:02x} {data.hex()}")
        seen = len(bus.log)

    flush()
    for kind, arg in script:
        if kind == "T":
            now = arg
            core.tick(now)
            flush()
        else:
            out = core.receive(arg, now)
            flush()
            lines.append(f"O {out.hex()}")
    for u in range(P.MAX_UNITS):
        lines.append(f"A {u} " + " ".join(f"{v:04x}" for v in core.active[u]))
    return lines


def cpp_trace(exe, board, script) -> list[str]:
    text = "".join(f"T {a}\n" if k == "T" else f"R {a.hex()}\n" for k, a in script)
    r = subprocess.run([str(exe), *_dev_args(board)], input=text, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return r.stdout.splitlines()


def _session(board, rng_ops):
    """A plausible host session followed by ``rng_ops`` (already frames/bytes)."""
    script, seq = [("T", 5)], 0

    def frame(cmd, payload=b""):
        nonlocal seq
        seq = (seq + 1) & 0xFF
        return ("R", P.encode_frame(seq, cmd, payload))

    script.append(frame(Cmd.HELLO))
    for u in board.units:
        script.append(frame(Cmd.CONFIG_UNIT, P.pack_config_unit(u.id, *board.config_fields(u))))
    return script, frame


_ops = st.lists(
    st.one_of(
        st.tuples(st.just("set"), st.lists(st.tuples(st.integers(0, 8), st.integers(0, 16), st.integers(0, 1),
                                                     st.integers(0, 4095)), min_size=1, max_size=5)),
        st.tuples(st.sampled_from(["apply", "off", "status", "beat", "hello", "read", "limits?"]), st.integers(0, 8)),
        # Current limits below, at and above the ceilings (4095 per coil, 245700 in total).
        st.tuples(st.just("limits"), st.tuples(st.integers(0, 4200), st.one_of(st.integers(0, 20_000),
                                                                                st.integers(245_000, 246_000)))),
        st.tuples(st.just("time"), st.integers(0, 900)),
        st.tuples(st.just("flip"), st.integers(0, 10_000)),
        st.tuples(st.just("cut"), st.integers(0, 10_000)),
        st.tuples(st.just("junk"), st.binary(min_size=1, max_size=300)),
        st.tuples(st.just("replay"), st.integers(0, 5)),
        st.tuples(st.just("raw"), st.tuples(st.integers(0, 255), st.integers(0, 255), st.binary(max_size=30))),
    ),
    min_size=5,
    max_size=60,
)


def _script(board, ops):
    script, frame = _session(board, ops)
    now, sent, valid = 5, [], []
    for op, arg in ops:
        if op == "set":
            payload = bytes([len(arg)]) + b"".join(
                bytes([u, ch]) + ((d << 15) | duty).to_bytes(2, "little") for u, ch, d, duty in arg)
            item = frame(Cmd.SET_COILS, payload)
        elif op in ("apply", "off", "status", "beat", "hello"):
            item = frame({"apply": Cmd.APPLY, "off": Cmd.ALL_OFF, "status": Cmd.STATUS,
                          "beat": Cmd.HEARTBEAT, "hello": Cmd.HELLO}[op])
        elif op == "read":
            item = frame(Cmd.READ_UNIT, bytes([arg]))
        elif op == "limits?":
            item = frame(Cmd.LIMITS)
        elif op == "limits":
            item = frame(Cmd.LIMITS, struct.pack("<HI", *arg))
        elif op == "time":
            now += arg
            script.append(("T", now))
            continue
        elif op == "raw":
            seq, cmd, payload = arg
            item = ("R", P.encode_frame(seq, cmd, payload))
        elif op == "junk":
            item = ("R", arg)
        else:
            if not valid:
                continue
            base = bytearray(valid[arg % len(valid)][1] if op != "replay" else sent[-1 - arg % len(sent)][1])
            if op == "flip":
                base[arg % (len(base) - 1)] ^= 1 << (arg % 8)
            elif op == "cut":
                base = base[: arg % (len(base) - 1)] + b"\x00"
            item = ("R", bytes(base))
        sent.append(item)
        if op in ("set", "apply", "off", "status", "beat", "hello", "read", "limits?", "limits", "raw"):
            valid.append(item)
        script.append(item)
    return script


@pytest.mark.parametrize("n", [8, 11])
@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(ops=_ops)
def test_cpp_core_equals_python_twin(build_dir, n, ops):
    board = default_board_map(n)
    script = _script(board, ops)
    assert cpp_trace(_hostsim(build_dir), board, script) == python_trace(board, script)


# Patterns average ~74000 duty counts: 60000 in total refuses some APPLYs, 3000 per coil most SET_COILS
# (before k = 70, where a mis-configured unit 3 makes most later SET_COILS fail).
_LIMITS_AT = {10: (4095, 60_000), 20: (3000, 245_700), 28: (4095, 245_700)}


def test_cpp_core_equals_python_twin_on_a_long_pattern_session(build_dir):
    # A realistic session: 11x11 patterns over two SET_COILS frames, direction
    # reversals, watchdog trips, a mis-wired unit (I2C NACK), status polls.
    import numpy as np

    board = default_board_map(11)
    script, frame = _session(board, [])
    rng = np.random.default_rng(3)
    now = 5
    for k in range(150):
        entries = [(c.unit, c.channel, int(rng.integers(2)), int(rng.integers(0, 4096)) if rng.random() < 0.3 else 0)
                   for c in board.coils.values()]
        for i in range(0, len(entries), P.MAX_COILS_PER_FRAME):
            script.append(frame(Cmd.SET_COILS, P.pack_set_coils(entries[i : i + P.MAX_COILS_PER_FRAME])))
        script.append(frame(Cmd.APPLY))
        now += int(rng.choice([100, 300, 600]))
        script.append(("T", now))
        if k % 10 == 0:
            script.append(frame(Cmd.STATUS))
        if k == 70:  # configure unit 3 at an address nobody answers
            script.append(frame(Cmd.CONFIG_UNIT, P.pack_config_unit(3, 0x74, 0, 0x4F, 0x71, range(16))))
        if k in _LIMITS_AT:  # lower limits for a while, then the ceilings again
            script.append(frame(Cmd.LIMITS, P.pack_limits(*_LIMITS_AT[k])))
    cpp = cpp_trace(_hostsim(build_dir), board, script)
    assert cpp == python_trace(board, script)
    assert sum(line.startswith("I ") for line in cpp) > 5000
    # Both sides of the limits were exercised: some coils over 3000 and some patterns over 60000 refused.
    naks = [(f.cmd, f.payload) for f in _replies(cpp)]
    assert naks.count((P.NAK, bytes((Cmd.SET_COILS, P.Err.OVER_LIMIT)))) > 10
    assert naks.count((P.NAK, bytes((Cmd.APPLY, P.Err.OVER_LIMIT)))) > 5
    assert naks.count((Cmd.APPLY | P.REPLY_BIT, b"")) > 100


def _replies(trace: list[str]) -> list[P.Frame]:
    """Every reply frame in a hostsim trace."""
    out = []
    for line in trace:
        if line.startswith("O ") and len(line) > 2:
            out += [P.decode_frame(f) for f in bytes.fromhex(line[2:]).split(b"\x00") if f]
    return out


def test_a_lower_compile_time_ceiling_caps_the_limits_in_both_cores(tmp_path):
    # The C++ core built with lower ceilings, and the twin given the same: LIMITS cannot go past them,
    # and a pattern within the ceiling but over the limit it set is refused, identically.
    defs = "-DCOILBOT_CEILING_COIL_DUTY=2000 -DCOILBOT_CEILING_TOTAL_DUTY=5000"
    r = _make("host", tmp_path, HOST_DEFS=defs)
    assert r.returncode == 0, r.stdout + r.stderr
    board = default_board_map(8)
    script, frame = _session(board, [])
    c = [board.coil(1, k) for k in (1, 2, 3)]
    script += [
        frame(Cmd.LIMITS),  # reads 2000 / 5000
        frame(Cmd.LIMITS, P.pack_limits(2001, 5000)),  # over the coil ceiling: BAD_ARG
        frame(Cmd.LIMITS, P.pack_limits(2000, 5001)),  # over the total ceiling: BAD_ARG
        frame(Cmd.SET_COILS, P.pack_set_coils([(c[0].unit, c[0].channel, 1, 2001)])),  # over: OVER_LIMIT
        frame(Cmd.SET_COILS, P.pack_set_coils([(x.unit, x.channel, 1, 2000) for x in c])),  # 6000 in total
        frame(Cmd.APPLY),  # over 5000: OVER_LIMIT
        frame(Cmd.SET_COILS, P.pack_set_coils([(c[2].unit, c[2].channel, 0, 1000)])),  # 5000 in total
        frame(Cmd.APPLY),  # ...but the refused APPLY dropped the staged pattern: 1000 in total, applied
        frame(Cmd.READ_UNIT, bytes([c[0].unit])),
    ]
    cpp = cpp_trace(tmp_path / "hostsim", board, script)
    assert cpp == python_trace(board, script, ceiling_coil_duty=2000, ceiling_total_duty=5000)
    replies = _replies(cpp)[-9:]
    assert P.parse_limits(replies[0].payload) == P.Limits(2000, 5000, 2000, 5000)
    assert [f.payload for f in replies[1:4]] == [bytes((Cmd.LIMITS, P.Err.BAD_ARG))] * 2 + [
        bytes((Cmd.SET_COILS, P.Err.OVER_LIMIT))]
    assert replies[5].payload == bytes((Cmd.APPLY, P.Err.OVER_LIMIT)) and replies[7].cmd == Cmd.APPLY | P.REPLY_BIT
    readback = P.parse_read_unit(replies[8].payload)
    assert [readback[x.channel] for x in c] == [(0, 0), (0, 0), (0, 1000)]


# -- AVR ---------------------------------------------------------------------------------


def _missing_toolchain(reason: str):
    """Fail: `make test` installs the AVR toolchain.  Skip only when the caller opted out (COILBOT_SKIP_AVR=1)."""
    if os.environ.get("COILBOT_SKIP_AVR") == "1":
        pytest.skip(reason + " (COILBOT_SKIP_AVR=1)")
    pytest.fail(reason + "; or set COILBOT_SKIP_AVR=1 to skip the AVR checks on purpose")


def _need(*tools):
    missing = [t for t in tools if shutil.which(t) is None]
    if missing:
        _missing_toolchain(f"missing {', '.join(missing)}: apt-get install -y gcc-avr avr-libc simavr libsimavr-dev "
                           "libelf-dev pkg-config")


def test_avr_build_fits_the_atmega328p(build_dir):
    _need("avr-g++", "avr-objcopy", "avr-size")
    r = _make("avr", build_dir)
    assert r.returncode == 0, r.stdout + r.stderr
    text, data, bss = map(int, re.search(r"^\s*(\d+)\s+(\d+)\s+(\d+)\s+\d+", r.stdout, re.M).groups())
    assert text + data <= 32 * 1024 - 512  # flash minus the Optiboot bootloader
    assert data + bss <= 1536  # leave >= 512 B of the 2 KiB SRAM for the stack
    assert (build_dir / "coilbot.hex").read_text().startswith(":")


def test_avr_build_runs_under_simavr(build_dir):
    _need("avr-g++", "pkg-config")
    if subprocess.run(["pkg-config", "--exists", "simavr"]).returncode != 0:
        _missing_toolchain("pkg-config finds no simavr: apt-get install -y simavr libsimavr-dev libelf-dev")
    r = _make("simavr-test", build_dir)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    # HELLO, CONFIG_UNIT, LIMITS, SET+APPLY, per-coil NAK, at-limit APPLY, total NAK, watchdog, STATUS.
    assert out.count("simavr: ok") == 9 and "FAIL" not in out
    ms = float(re.search(r"watchdog switched coils off ([\d.]+) ms", out).group(1))
    assert 499.0 <= ms <= 510.0
