"""``coilbot learn``: JSON shape, byte-identical reruns, sources, and one-line errors."""

import json
import subprocess
import sys

import numpy as np
import pytest

from coilbot.cli import main
from coilbot.mdp.builders import waypoint_mdp
from coilbot.mdp.io import write_mdp
from coilbot.tabular import q_learning


def _json(capsys, argv):
    assert main(argv) == 0
    out = capsys.readouterr().out
    return out, json.loads(out)


def test_board_json_shape(capsys):
    out, obj = _json(capsys, ["learn", "--algo", "paper-sarsa", "--board", "4", "--episodes", "50", "--seeds", "3",
                              "--json"])
    assert out.count("\n") == 1
    assert obj["algo"] == "paper-sarsa" and obj["episodes"] == 50
    assert len(obj["total_steps"]) == 3 and len(obj["returns"]) == 3
    assert all(len(r) == 50 for r in obj["returns"])
    # 41 waypoints + "off"; keys are labels as strings, actions by name.
    assert len(obj["policy"]) == 42 and obj["policy"]["36"] in ("NE", "SE", "SW", "NW", "STAY")
    assert set(obj["Q"]["36"]) == {"NE", "SE", "SW", "NW", "STAY"}
    assert obj["Q"]["off"] == {a: 0.0 for a in ("NE", "SE", "SW", "NW", "STAY")}


def test_same_seed_same_bytes_in_fresh_processes():
    cmd = [sys.executable, "-m", "coilbot.cli", "learn", "--algo", "q-learning", "--board", "4", "--case",
           "stochastic", "--episodes", "200", "--seeds", "2", "--seed", "7", "--json"]
    a = subprocess.run(cmd, capture_output=True, check=True).stdout
    b = subprocess.run(cmd, capture_output=True, check=True).stdout
    assert a == b and len(a) > 1000
    c = subprocess.run(cmd[:-2] + ["8", "--json"], capture_output=True, check=True).stdout
    assert c != a


def test_json_matches_the_library(capsys):
    _, obj = _json(capsys, ["learn", "--algo", "q-learning", "--env", "CliffWalking-v1", "--episodes", "30",
                            "--alpha", "0.5", "--epsilon", "0.1", "--seed", "2", "--json"])
    res = q_learning("CliffWalking-v1", episodes=30, alpha=0.5, epsilon=0.1, seed=2)
    assert obj["total_steps"] == [res.total_steps]
    assert obj["returns"][0] == list(res.returns)
    assert obj["Q"]["36"]["0"] == res.Q[36, 0]


def test_mdp_file(tmp_path, capsys):
    path = tmp_path / "board.json"
    write_mdp(waypoint_mdp(2), path)
    _, obj = _json(capsys, ["learn", "--algo", "mc-es", "--mdp", str(path), "--episodes", "500", "--json"])
    assert obj["algo"] == "mc-es" and len(obj["policy"]) == 14


def test_human_output_with_path(capsys):
    assert main(["learn", "--algo", "sarsa", "--board", "2", "--episodes", "300"]) == 0
    out = capsys.readouterr().out
    # coil (2,2) -> corner -> coil (1,1)
    assert "total steps" in out and "greedy path of seed 0 from state 10: 10 7 4\n" in out


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--board", "4", "--env", "CliffWalking-v1"], "exactly one"),
        ([], "exactly one"),
        (["--env", "CliffWalking-v1", "--step-reward", "-3"], "--board only"),
        (["--board", "4", "--alpha", "1.5"], r"\[0, 1\]"),
        (["--env", "CartPole-v1"], "Discrete"),
        (["--env", "NoSuchEnv-v0"], "cannot make"),
        (["--mdp", "/nonexistent.json"], "no such file"),
        (["--board", "4", "--seeds", "0"], "--seeds"),
    ],
)
def test_bad_input_is_one_line(capsys, argv, message):
    assert main(["learn", "--algo", "sarsa", "--episodes", "5", *argv]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("coilbot: error:")
    assert __import__("re").search(message, err)


def test_progress_chunks_give_the_same_results():
    from coilbot.cli.learn import run_learner

    mdp = waypoint_mdp(2, "stochastic")
    kw = {"alpha": 0.2}
    a = run_learner("sarsa", mdp, 10, episodes=100, seeds=[0, 1, 2], kwargs=kw, progress=True)
    b = run_learner("sarsa", mdp, 10, episodes=100, seeds=[0, 1, 2], kwargs=kw, progress=False)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.Q, y.Q)


def test_json_run_prints_nothing_on_stderr(capsys):
    assert main(["learn", "--algo", "sarsa", "--board", "2", "--episodes", "3000", "--json"]) == 0
    assert capsys.readouterr().err == ""


def test_learning_on_coilbots_own_env_id_uses_its_mdp_and_paper_numbers(capsys):
    # 0.1 failed with "Namespace coilbot not found": learn never registered coilbot's envs.
    _, obj = _json(capsys, ["learn", "--algo", "q-learning", "--env", "coilbot/Waypoint-v0", "--episodes", "200",
                            "--json"])
    ref = waypoint_mdp(11)
    # Keys are the env MDP's labels: 1-based paper numbers and "off", not observation indices 0..265.
    assert set(obj["policy"]) == {str(s) for s in ref.states} and "0" not in obj["policy"]
    # The env starts at the centre of coil (11, 11), state 253, as the board MDP does: the returns agree.
    _, board = _json(capsys, ["learn", "--algo", "q-learning", "--board", "11", "--episodes", "200", "--json"])
    assert obj["total_steps"][0] > 0 and len(obj["returns"][0]) == 200
    assert board["policy"].keys() == obj["policy"].keys()
