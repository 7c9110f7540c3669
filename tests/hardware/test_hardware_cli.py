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
        [sys.executable, "-m", "coilbot.cli", "hw", "virtual", "--board", "8", "--link", str(link), "--listen", "0",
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
    assert main(["hw", "check", "--port", link, "--board", "8"]) == 0
    out = capsys.readouterr().out
    for step in ("hello", "configure", "each coil", "all off", "watchdog"):
        assert any(line.startswith(step) and "PASS" in line for line in out.splitlines()), out
    assert "64 coils at 0.2 A" in out and out.strip().endswith("self-test passed")
    assert main(["hw", "check", "--port", url, "--map", "8x8", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] and [s["step"] for s in doc["steps"]] == ["open", "hello", "configure", "each coil",
                                                                   "all off", "watchdog"]


def test_a_failing_board_exits_1_with_the_table_and_one_summary_line(virtual, capsys):
    link, url = virtual
    # An 11x11 map expects units behind a mux at 0x74 that the 8x8 board lacks.
    assert main(["hw", "check", "--port", link, "--map", "11x11"]) == 1
    out, err = capsys.readouterr()
    assert "configure  FAIL" in out and "I2C_ERROR while configuring unit 0" in out
    assert out.strip().endswith("self-test FAILED")
    assert err.count("\n") == 1 and err.startswith(f"coilbot: hw check failed on {link}: 1 of 3 steps failed, "
                                                     "first 'configure': board on")
    assert main(["hw", "check", "--port", url, "--map", "11x11", "--json"]) == 1
    out, err = capsys.readouterr()
    assert json.loads(out)["passed"] is False and err.count("\n") == 1 and "first 'configure'" in err


@pytest.mark.parametrize(("args", "words"), [
    (["--port", "PORT", "--map", "7x7"], "no shipped board map"),
    (["--port", "PORT", "--board", "7"], "shipped board maps exist for 8x8 and 11x11"),
    (["--port", "PORT", "--map", "11x11", "--board", "8"], "is a 11x11 board, but --board says 8"),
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
    argv = ["hw", "check", *args] + ([] if "--board" in args or "--map" in args else ["--board", "8"]) + (
        [] if "--port" in args else ["--port", link])
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and words in err and "Traceback" not in err


_CHECK = [sys.executable, "-m", "coilbot.cli", "hw", "check", "--board", "8", "--port"]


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


def test_the_0_1_spellings_still_work_with_one_deprecation_line_each(virtual, capsys):
    link, _ = virtual
    assert main(["hw", "check", "--port", link, "--board", "8x8", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["passed"] and json.loads(out)["map"].startswith("coilbot 8x8")
    assert err == ("coilbot: warning: hw check --board MAP is deprecated, write --map MAP "
                   "(the old spelling goes in the next release)\n")
    # A deprecated spelling and bad input: still exactly one line, the error with the note appended.
    assert main(["hw", "check", "--port", link, "--board", "8x8", "--current", "0"]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and err.startswith("coilbot: error: --current must be")
    assert err.rstrip().endswith("(note: hw check --board MAP is deprecated, write --map MAP "
                                 "(the old spelling goes in the next release))")


def test_hw_virtual_old_port_and_board_spellings(tmp_path):
    link = tmp_path / "tty"
    proc = subprocess.run(
        [sys.executable, "-m", "coilbot.cli", "hw", "virtual", "--board", "8x8", "--link", str(link), "--port", "0",
         "--duration", "0.5", "--json"],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["map"].startswith("coilbot 8x8") and doc["link"] == str(link) and doc["port"].startswith("socket://127.0.0.1:")
    assert proc.stderr.splitlines() == [
        "coilbot: warning: hw virtual --port N is deprecated, write --listen N (the old spelling goes in the next "
        "release)",
        "coilbot: warning: hw virtual --board MAP is deprecated, write --map MAP (the old spelling goes in the next "
        "release)",
    ]
