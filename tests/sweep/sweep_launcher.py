"""A spec ``launcher`` for the sweep tests: records every attempt, kills or fails the ones asked for.

    python sweep_launcher.py MARKERS MODE  python -m coilbot.cli ...   (the sweep appends the command)

Every call touches ``MARKERS/<trial-id>.<attempt>``.  MODE is ``pass`` (run
the command), ``kill-first=S1,S2`` (on the first attempt of the trials
with those seeds, start the command, then SIGKILL the trial's whole
process group while it runs) or ``fail=S1,S2`` (exit 3 on every attempt of
those seeds), ``slow=S1,S2`` (wait 60 s before running those seeds).
"""

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

markers, mode, *cmd = sys.argv[1:]
trial, attempt = os.environ["COILBOT_SWEEP_TRIAL"], os.environ["COILBOT_SWEEP_ATTEMPT"]
Path(markers).mkdir(parents=True, exist_ok=True)
(Path(markers) / f"{trial}.{attempt}").touch()
seed = cmd[cmd.index("--seed") + 1]
kind, _, seeds = mode.partition("=")
chosen = seed in seeds.split(",")
if kind == "kill-first" and chosen and attempt == "1":
    child = subprocess.Popen(cmd)
    time.sleep(0.3)
    if child.poll() is None:
        (Path(markers) / f"{trial}.{attempt}.killed-while-running").touch()
    os.killpg(0, signal.SIGKILL)  # the sweep starts each trial in its own process group
if kind == "fail" and chosen:
    sys.exit(3)
if kind == "slow" and chosen:
    time.sleep(60)
os.execv(cmd[0], cmd)
