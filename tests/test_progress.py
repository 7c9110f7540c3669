"""Progress and logs: periodic lines when stderr is not a terminal, a rich bar on one, silence by default."""

import io
import json
import logging
import os
import re
import subprocess
import sys
import time

from coilbot import progress
from coilbot.cli import main
from coilbot.progress import Task, progress_line

LINE = re.compile(r"^coilbot: physics rollouts \(5 per move\): (\d+)/(\d+) \(\d+%\), ([\d.]+) s elapsed")


def _coilbot(args, interval="0.5"):
    env = {**os.environ, "COILBOT_PROGRESS_INTERVAL": interval}
    return subprocess.run([sys.executable, "-m", "coilbot.cli", *args], capture_output=True, text=True,
                          timeout=600, env=env)


def test_a_long_command_under_a_pipe_logs_periodic_progress_lines(tmp_path):
    # stdout and stderr are pipes, as under nohup or a batch scheduler: no bar, plain lines.
    proc = _coilbot(["mdp", "physics", "--board", "3", "--rollouts", "5", "--out", str(tmp_path / "p.json"),
                     "--json"], interval="0.2")
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["states"] == 26  # stdout stays one JSON object
    lines = proc.stderr.splitlines()
    parsed = [LINE.match(line) for line in lines]
    assert all(parsed), lines
    done = [int(m.group(1)) for m in parsed]
    elapsed = [float(m.group(3)) for m in parsed]
    # Several lines while the rollouts ran (about 1.5 s on a quiet machine), no two periodic lines closer than
    # the 0.2 s interval (times print to 0.1 s), counts and times growing, the last one the finished task
    # (97 move neighbourhoods on the 3x3 board). Nothing here depends on how fast the machine is.
    assert len(lines) >= 3
    assert all(later - earlier >= 0.1 for earlier, later in zip(elapsed[:-2], elapsed[1:-1]))
    assert done == sorted(done) and elapsed == sorted(elapsed) and done[0] < 97
    assert lines[-1].endswith("97/97 (100%), " + f"{elapsed[-1]:.1f} s elapsed (done)")
    assert "\x1b[" not in proc.stderr  # no terminal escapes off a terminal


def test_quiet_silences_progress(tmp_path):
    proc = _coilbot(["--quiet", "mdp", "physics", "--board", "3", "--rollouts", "5", "--out",
                     str(tmp_path / "p.json")])
    assert proc.returncode == 0 and proc.stderr == "" and proc.stdout.startswith("wrote ")


def test_progress_line_by_hand():
    assert progress_line("rollouts", 30, 120, "", 12.0) == "rollouts: 30/120 (25%), 12.0 s elapsed, ~36 s left"
    assert progress_line("moves", 2, None, "state 19", 1.04) == "moves: 2 done, 1.0 s elapsed, state 19"
    assert progress_line("x", 4, 4, "", 3.0) == "x: 4/4 (100%), 3.0 s elapsed"


def test_library_code_prints_nothing_unless_the_cli_listens(capsys):
    with Task("quiet work", 3) as task:
        for _ in range(3):
            task.advance()
    assert capsys.readouterr() == ("", "")


def test_plain_handler_ticks_while_a_task_does_not_advance():
    stream = io.StringIO()
    progress.setup(0, stream=stream)
    old = progress.LOGGER.handlers[0].interval
    progress.LOGGER.handlers[0].interval = 0.2
    try:
        with Task("slow step", 2) as task:
            time.sleep(0.9)  # no advance at all: the ticker still reports it
            task.advance(2)
    finally:
        progress.LOGGER.handlers[0].interval = old
        progress.teardown()
    lines = stream.getvalue().splitlines()
    assert len(lines) >= 3 and lines[0].startswith("coilbot: slow step: 0/2 (0%)")
    assert lines[-1].startswith("coilbot: slow step: 2/2 (100%)") and lines[-1].endswith("(done)")
    assert not progress.LOGGER.handlers and progress.LOGGER.level == logging.NOTSET


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_a_terminal_gets_a_rich_bar_and_rich_log_lines():
    stream = _Terminal()
    handler = progress.setup(0, stream=stream)
    assert isinstance(handler, progress.RichHandler)
    try:
        progress.LOGGER.info("hello from the log")
        with Task("bar task", 4) as task:
            task.advance(2)
    finally:
        progress.teardown()
    text = stream.getvalue()
    assert "hello from the log" in text and "bar task" in text and "━" in text


def test_verbose_and_quiet_set_the_level(capsys):
    assert main(["--verbose", "plan", "--board", "2", "--json"]) == 0
    assert main(["--quiet", "plan", "--board", "2", "--json"]) == 0
    capsys.readouterr()
    assert main(["--verbose", "--quiet", "plan", "--board", "2"]) == 2
    assert "give --verbose or --quiet, not both" in capsys.readouterr().err
