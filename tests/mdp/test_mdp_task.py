"""BoardTask: the task the board MDPs and envs are built from, validated once."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import coilbot.envs  # noqa: F401
from coilbot.errors import BadInput
from coilbot.mdp.builders import board_mdp, lattice_mdp, waypoint_mdp
from coilbot.mdp.task import RANDOM, BoardTask


def test_defaults_are_the_papers_task():
    t = BoardTask()
    assert (t.n, t.case, t.states, t.gamma) == (11, "deterministic", "waypoint", 0.9)
    assert (t.step_reward, t.goal_reward, t.edge_reward, t.slip) == (-5.0, 500.0, -500.0, (0.8, 0.1, 0.05))
    # Goal: centre of coil (1, 1) = lattice (1, 1) = paper state 13; start: centre of coil (11, 11) = state 253.
    assert t.goal == (1, 1) and t.label(t.goal) == 13 and t.goal_index == 12
    assert t.start == (21, 21) and t.label(t.start) == 253 and t.start_index == 252
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.goal = (3, 3)


def test_points_are_stored_as_lattice_points_whatever_the_spec():
    assert BoardTask(11, goal=85).goal == (7, 7)  # row 7 holds states 82.., (7, 7) is the 4th waypoint
    for spec in ((7, 7), [7, 7], np.array([7, 7]), "7,7"):
        assert BoardTask(11, goal=spec).goal == (7, 7)
    lat = BoardTask(4, states="lattice", goal="3,5", start=RANDOM, obstacles=[(2, 2), "0,1"])
    assert lat.goal == (3, 5) and lat.goal_index == 3 * 9 + 5 and lat.label(lat.goal) == "3,5"
    assert lat.start == RANDOM and lat.start_index is None
    assert lat.obstacles == ((2, 2), (0, 1))
    np.testing.assert_array_equal(lat.points[[0, 10, 80]], [(0, 0), (1, 1), (8, 8)])


@pytest.mark.parametrize(("kwargs", "message"), [
    (dict(board=True), r"board size \(coils per side\) must be a positive integer, got True"),
    (dict(case="slippery"), "case must be one of 'deterministic', 'stochastic', got 'slippery'"),
    (dict(states="pixels"), "states must be one of 'waypoint', 'lattice'"),
    (dict(step_reward=float("nan")), "step_reward must be a finite number, got nan"),
    (dict(gamma=1.5), r"discount gamma must be a number in \[0, 1\], got 1.5"),
    (dict(slip=(0.8, 0.1, 0.1)), "slip probabilities must be >= 0"),
    (dict(goal=266), "goal must be an integer in 1..265, got 266"),
    (dict(goal=True), "goal must be a paper state number, a lattice point"),
    (dict(goal=(0, 1)), r"goal \(0, 1\) is an edge midpoint"),
    (dict(start=(23, 0)), r"start \(23, 0\) is off the 23x23 lattice"),
    (dict(goal="a,b"), "goal must be a lattice point 'r,c' or \\(r, c\\), got 'a,b'"),
    (dict(goal=(1.5, 1)), r"goal must be a lattice point 'r,c' or \(r, c\) of integers, got \(1.5, 1\)"),
    (dict(goal=85, obstacles=[85]), "goal 85 is also listed as an obstacle"),
    (dict(start=(1, 1)), "start and goal are the same point 13"),
    (dict(states="lattice", goal=13), "goal must be a lattice point 'r,c' or \\(r, c\\) or 'random', got 13"),
])
def test_bad_tasks_are_refused_once_with_the_parameter_named(kwargs, message):
    with pytest.raises(BadInput, match=message):
        BoardTask(**kwargs)


def test_builders_make_the_task_from_their_keywords():
    task = BoardTask(4, "stochastic", step_reward=-15.0, gamma=0.8, goal=20, start=RANDOM, obstacles=((3, 3), (5, 5)))
    a = board_mdp(task)
    b = waypoint_mdp(4, "stochastic", step_reward=-15, gamma=0.8, goal=20, obstacles=[(3, 3), 26])  # 26 = (5, 5)
    assert (b.transitions != a.transitions).nnz == 0
    assert np.array_equal(a.rewards, b.rewards) and np.array_equal(a.terminal, b.terminal) and a.name == b.name
    c = lattice_mdp(3, goal="2,2")
    d = board_mdp(BoardTask(3, states="lattice", step_reward=-0.01, goal_reward=1.0, edge_reward=-1.0, goal=(2, 2)))
    assert (c.transitions != d.transitions).nnz == 0 and np.array_equal(c.rewards, d.rewards)
    with pytest.raises(BadInput, match="random goal has no single MDP"):
        board_mdp(BoardTask(3, states="lattice", goal=RANDOM))


def test_env_keywords_build_the_task():
    w = gym.make("coilbot/Waypoint-v0", n=4, case="stochastic", goal=(3, 3), start="random").unwrapped
    assert w.task == BoardTask(4, "stochastic", "waypoint", goal=(3, 3), start=RANDOM)
    lat = gym.make("coilbot/Lattice-v0", n=4, start="0,3").unwrapped
    assert lat.task.states == "lattice" and lat.task.start == (0, 3) and lat.task.step_reward == -0.01
    p = gym.make("coilbot/Pixels-v0", n=4, goal="random").unwrapped
    assert p.task.goal == RANDOM and p.random_goal and p.random_start
    # The envs refuse what the task refuses, in the task's words.
    with pytest.raises(BadInput, match=r"start \(0, 3\) is an edge midpoint"):
        gym.make("coilbot/Waypoint-v0", n=4, start=(0, 3))
    with pytest.raises(BadInput, match="start and goal are the same point 1,1"):
        gym.make("coilbot/Pixels-v0", n=4, goal=(1, 1), start=(1, 1))
