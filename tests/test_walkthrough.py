"""docs/walkthrough.py (physics -> MDP -> value iteration -> DQN) runs as a script and says what it should."""

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

WALKTHROUGH = Path(__file__).resolve().parents[1] / "docs" / "walkthrough.py"


def run_script(source: str | Path, *, timeout: float = 300) -> str:
    """Run Python ``source`` (a file, or its text) as a script in a fresh interpreter; its stdout, exit 0 asserted."""
    argv = [sys.executable, str(source)] if isinstance(source, Path) else [sys.executable, "-c", source]
    proc = subprocess.run(argv, capture_output=True, text=True, timeout=timeout)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def test_walkthrough_runs_end_to_end():
    pytest.importorskip("torch", reason="the walkthrough ends by evaluating the shipped DQN: the 'deep' extra")
    out = run_script(WALKTHROUGH)
    # 1. both simulated moves arrive for every robot
    assert "moves ('NW', 'NW'): 100% of robots arrive each time" in out
    # 2. the slip model's SE from state 16 = (3, 3): 0.8 to (4, 4) = 21, 0.1 stays, 0.05 to each
    # neighbouring diagonal, NE (2, 4) = 12 and SW (4, 2) = 20
    slip = re.search(r"slip model\s*: SE from state 16 ends in (\{.*\})", out).group(1)
    assert ast.literal_eval(slip) == {12: 0.05, 16: 0.1, 20: 0.05, 21: 0.8}
    # 3. the plan goes from 138 to 85 in 14 moves (the shortest path, see test_shortest_path_dp)
    plan = re.search(r"plan: (.*) \((\d+) moves\)", out)
    states = [int(s) for s in plan.group(1).split(" -> ")]
    assert states[0] == 138 and states[-1] == 85 and int(plan.group(2)) == len(states) - 1 == 14
    # 4. the shipped checkpoint still solves the pixel task
    rate = int(re.search(r"DQN on Pixels-v0: (\d+)% of 50 episodes", out).group(1))
    assert rate >= 90
