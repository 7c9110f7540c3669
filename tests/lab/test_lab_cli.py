"""``coilbot lab`` from the command line: bad input is one line and exit 2; a signal stops it cleanly."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import urllib.request

import pytest
from lab_helpers import need_lab_extra

from coilbot.cli import main


@pytest.mark.parametrize(("args", "message"), [
    (["--token", "short"], "--token must be 16 to 256 characters"),
    (["--token", "a" * 15 + "/"], "--token must be 16 to 256 characters"),
    (["--port", "/dev/ttyUSB7"], "--camera sim shows the simulated robot, which only --port virtual moves"),
    (["--camera", "0"], "--camera sim shows the simulated robot, which only --port virtual moves"),
    (["--http-port", "70000"], "--http-port must be an integer in 0..65535, got 70000"),
    (["--board", "7"], "shipped board maps exist for 8x8 and 11x11 boards, got n=7"),
    (["--board", "8", "--map", "11x11"], "is a 11x11 board but --board is 8"),
    (["--fps", "0"], "fps must be a number in (0, 60], got 0.0"),
])
def test_bad_input_is_one_line_and_exit_2(capsys, args, message):
    need_lab_extra()
    assert main(["lab", "--http-port", "0", *args] if "--http-port" not in args else ["lab", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coilbot: error: ") and message in err and len(err.strip().splitlines()) == 1


def test_a_port_in_use_is_bad_input(capsys):
    need_lab_extra()
    from coilbot.lab.server import bind_socket

    busy = bind_socket("127.0.0.1", 0)
    try:
        assert main(["lab", "--http-port", str(busy.getsockname()[1])]) == 2
    finally:
        busy.close()
    assert "cannot listen on 127.0.0.1" in capsys.readouterr().err


@pytest.mark.parametrize("as_json", [False, True])
def test_the_command_serves_the_page_and_stops_on_sigterm_with_the_coils_off(as_json):
    need_lab_extra()
    token = "cli-test-token-0123456789"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "coilbot.cli", "lab", "--http-port", "0", "--token", token,
                             "--board", "8", "--start", "41", *(["--json"] if as_json else [])],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        first = proc.stdout.readline()
        if as_json:
            doc = json.loads(first)
            assert doc["url"].startswith("http://127.0.0.1:") and doc["url"].endswith(f"/?token={token}")
            assert doc["token"] == token and doc["url"] == f"http://127.0.0.1:{doc['http_port']}/?token={token}"
            assert (doc["board"], doc["port"], doc["camera"]) == (8, "virtual", "sim")
            base = doc["url"].split("/?")[0]
        else:
            assert first.startswith("coilbot lab: http://127.0.0.1:") and first.strip().endswith(f"/?token={token}")
            assert proc.stdout.readline().strip() == f"token: {token}"
            base = first.split()[-1].split("/?")[0]
        with urllib.request.urlopen(f"{base}/api/state?token={token}", timeout=10) as resp:
            state = json.loads(resp.read())
        assert state["mode"] == "idle" and state["robots"][0]["state"] == 41
        with urllib.request.urlopen(f"{base}/api/config?token={token}", timeout=10) as resp:
            assert json.loads(resp.read())["n"] == 8
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    # uvicorn shuts down, re-raises SIGTERM, the board driver turns it into SystemExit(128 + 15):
    # the session closes on the way out and says so.
    assert proc.returncode == 128 + signal.SIGTERM, err
    assert "coilbot lab: stopped, every coil off" in err
    assert "Traceback" not in err
    if as_json:
        assert out == ""  # stdout held the one JSON object, nothing more


def test_the_screenshot_is_skipped_with_a_reason_without_chromium(tmp_path, monkeypatch, capsys):
    from coilbot.lab import screenshot

    monkeypatch.setenv("COILBOT_CHROMIUM", str(tmp_path / "no-chromium"))
    assert screenshot(tmp_path / "page.png") is None
    err = capsys.readouterr().err
    assert err.startswith("coilbot lab: screenshot skipped: no chromium at") and "apt-get install -y chromium" in err
    # The command (make demo's last step) fails instead, in one line.
    assert main(["lab", "--screenshot", str(tmp_path / "page.png")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coilbot: error: --screenshot needs a browser: no chromium at") and err.count("\n") == 1
    assert not (tmp_path / "page.png").exists()


@pytest.mark.parametrize(("args", "message"), [
    (["--screenshot", "page.jpg"], "--screenshot must name a .png file, got"),
    (["--screenshot", "page.png", "--port", "/dev/ttyUSB7", "--camera", "0"],
     "--screenshot shows a run on the virtual rig, got --port /dev/ttyUSB7 --camera 0"),
])
def test_a_screenshot_the_command_cannot_take_is_refused(tmp_path, monkeypatch, capsys, args, message):
    need_lab_extra()
    monkeypatch.chdir(tmp_path)
    assert main(["lab", *args]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coilbot: error: ") and message in err and err.count("\n") == 1
    assert list(tmp_path.iterdir()) == []


def test_the_screenshot_shows_the_page_during_a_run(tmp_path, capsys):
    import cv2
    import numpy as np
    from lab_helpers import need_browser

    need_lab_extra()
    need_browser()
    path = tmp_path / "results" / "lab.png"
    assert main(["lab", "--board", "8", "--screenshot", str(path), "--json"]) == 0
    assert json.loads(capsys.readouterr().out) == {"screenshot": str(path)}
    image = cv2.imread(str(path))
    assert image.shape == (860, 1280, 3)
    header = image[:46].reshape(-1, 3).astype(int)
    # The mode badge says running: its background is lab.css's .mode.running, #264 (BGR 68, 102, 34) ...
    assert np.sum(np.all(np.abs(header - (68, 102, 34)) <= 2, axis=1)) > 500
    # ... and the red emergency-stop button (#c00, BGR 0, 0, 204) is there.
    assert np.sum(np.all(np.abs(header - (0, 0, 204)) <= 2, axis=1)) > 500
    assert [p.name for p in path.parent.iterdir()] == ["lab.png"]  # no temporary file left behind
