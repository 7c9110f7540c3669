"""`coilbot hw virtual` and `coilbot hw check` end to end."""

import json
import subprocess
import sys
import time

import pytest

from coilbot.cli import main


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


def test_check_fails_with_exit_2_on_a_wrong_map_and_a_missing_port(virtual, capsys, tmp_path):
    link, _ = virtual
    # An 11x11 map expects units behind a mux at 0x74 that the 8x8 board lacks.
    assert main(["hw", "check", "--port", link, "--board", "11x11"]) == 2
    out = capsys.readouterr().out
    assert "configure  FAIL" in out and "I2C_ERROR while configuring unit 0" in out
    assert main(["hw", "check", "--port", str(tmp_path / "nope")]) == 2
    assert "cannot open serial port" in capsys.readouterr().out
    assert main(["hw", "check", "--port", link, "--board", "7x7"]) == 2  # BadInput: one stderr line
    assert "no shipped board map" in capsys.readouterr().err
