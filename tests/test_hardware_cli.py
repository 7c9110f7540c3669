"""`coilbot hw virtual` and `coilbot hw check` end to end."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from coilbot.cli import main
from coilbot.hardware import protocol as P
from coilbot.hardware.board_map import default_board_map
from coilbot.hardware.virtual_board import VirtualBoard, VirtualBoardServer


@pytest.fixture
def virtual(tmp_path):
    link = tmp_path / "tty"
    proc = subprocess.Popen(
        [sys.executable, "-m", "coilbot.cli", "hw", "virtual", "--board", "8x8", "--link", str(link), "--port", "0",
         "--duration", "60"],
        stdout=subprocess.PIPE, text=True,
    )
    lines = [proc.stdout.readline().strip(), proc.stdout.readline().strip()]
    assert lines[0].endswith(f"(link {link})") and link.is_symlink()
    url = lines[1].split()[-1]
    assert url.startswith("socket://127.0.0.1:")
    yield str(link), url
    proc.terminate()
    proc.wait(timeout=10)
    assert proc.returncode == 0
    assert not link.is_symlink()  # SIGTERM: the symlink is removed on exit


def test_check_passes_on_the_pty_and_over_tcp(virtual, capsys):
    link, url = virtual
    assert main(["hw", "check", "--port", link, "--board", "8x8"]) == 0
    out = capsys.readouterr().out
    for step in ("hello", "configure", "each coil", "all off", "watchdog"):
        assert any(line.startswith(step) and "PASS" in line for line in out.splitlines()), out
    assert "64 coils at 0.2 A" in out and out.strip().endswith("self-test passed")
    assert main(["hw", "check", "--port", url, "--board", "8x8", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] and [s["step"] for s in doc["steps"]] == ["open", "hello", "configure", "each coil", "all off", "watchdog"]


def test_a_failing_board_exits_1_with_the_table_and_one_summary_line(virtual, capsys):
    link, url = virtual
    # An 11x11 map expects units behind a mux at 0x74 that the 8x8 board lacks.
    assert main(["hw", "check", "--port", link, "--board", "11x11"]) == 1
    out, err = capsys.readouterr()
    assert "configure  FAIL" in out and "I2C_ERROR while configuring unit 0" in out
    assert out.strip().endswith("self-test FAILED")
    assert err.count("\n") == 1 and err.startswith(f"coilbot: hw check failed on {link}: 1 of 3 steps failed, "
                                                     "first 'configure': board on")
    assert main(["hw", "check", "--port", url, "--board", "11x11", "--json"]) == 1
    out, err = capsys.readouterr()
    assert json.loads(out)["passed"] is False and err.count("\n") == 1 and "first 'configure'" in err


@pytest.mark.parametrize("args, words", [
    (["--port", "PORT", "--board", "7x7"], "no shipped board map"),
    (["--port", "MISSING"], "cannot open serial port"),
    (["--current", "0"], "--current must be a number of amperes in (0, 1.0]"),
    (["--current", "-0.2"], "got -0.2"),
    (["--current", "nan"], "got nan"),
    (["--current", "inf"], "got inf"),
    (["--current", "1.5"], "the per-coil limit of board"),
    (["--current", "0.0001"], "rounds to duty 0 of 4095"),  # 0.0001 * 4095 = 0.41
])
def test_bad_input_exits_2_with_one_line(virtual, capsys, tmp_path, args, words):
    link, _ = virtual
    args = [a.replace("MISSING", str(tmp_path / "nope")).replace("PORT", link) for a in args]
    argv = ["hw", "check", "--board", "8x8", *args] + ([] if "--port" in args else ["--port", link])
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and words in err and "Traceback" not in err


_CHECK = [sys.executable, "-m", "coilbot.cli", "hw", "check", "--board", "8x8", "--port"]


@pytest.mark.parametrize("sig", [signal.SIGHUP, signal.SIGQUIT, signal.SIGTERM])
def test_a_signal_during_hw_check_switches_the_coils_off(sig):
    board = default_board_map(8)
    vb = VirtualBoard(board)
    with VirtualBoardServer(vb) as srv:
        url = f"socket://127.0.0.1:{srv.serve_tcp(0)}"
        child = subprocess.Popen([*_CHECK, url], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        try:
            deadline = time.monotonic() + 30
            while not np.any(vb.currents()):  # the self-test drives its first coil
                assert child.poll() is None and time.monotonic() < deadline
                time.sleep(0.001)
            os.kill(child.pid, sig)
            child.wait(timeout=10)
        finally:
            if child.poll() is None:
                child.kill()
        # Off, by the host's ALL_OFF: the watchdog never had to act.
        assert not np.any(vb.currents()) and vb.core.energised_count() == 0
        assert not (vb.core.flags & P.STATUS_WATCHDOG_TRIPPED)
    assert child.returncode == 128 + sig, child.stderr.read()
