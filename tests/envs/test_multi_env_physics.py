"""The multi-robot physics env: a phase moves magnets by the composed patterns, clashing coils are refused.

4x4 board, lattice 9x9: state 6 is the centre of coil (1,1) at lattice (1,1), state 11 the corner (2,2),
state 16 the centre of coil (2,2) at (3,3), state 26 the centre of coil (3,3) at (5,5), state 36 the centre of
coil (4,4) at (7,7).
"""

from __future__ import annotations

import numpy as np
import pytest

from coilbot.actuation import SUCCESS_RADIUS, pattern_for_move
from coilbot.envs.multi import parallel_env
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray

SE, STAY = WAYPOINT_ACTIONS.index("SE"), WAYPOINT_ACTIONS.index("STAY")


def _env(**kw):
    return parallel_env("physics", board=4, noise=False, goals=(36, 6), **kw)


def test_a_move_and_a_hold_share_one_board_frame():
    # robot 0 steps from (1,1) to the corner (2,2) while robot 1 holds on (7,7), 7.1 units = 17.8 mm away
    env = _env(starts=(6, 36), separation=6)
    env.reset(seed=0)
    _, rew, _, _, infos = env.step({"robot_0": SE, "robot_1": STAY})
    lat = env.board.lattice
    assert np.linalg.norm(env.xy[0] - lat.position(2, 2)) < SUCCESS_RADIUS
    assert np.linalg.norm(env.xy[1] - lat.position(7, 7)) < SUCCESS_RADIUS
    assert [infos[a]["node"] for a in env.possible_agents] == [env.board.graph.node(11), env.board.graph.node(36)]
    # energy: the move's pattern, plus the hold's last phase kept on for the whole move
    coils = CoilArray(4)
    move, hold = pattern_for_move(coils, (1, 1), "SE"), pattern_for_move(coils, (7, 7), "STAY")
    e_move = float(np.sum(move.currents ** 2 * move.durations[:, None]))
    e_hold = float(np.sum(hold.currents[-1] ** 2)) * max(move.duration, hold.duration)
    assert infos["robot_0"]["energy"] == pytest.approx(e_move + e_hold, rel=1e-9)
    assert infos["robot_0"]["contacts"] == 0 and infos["robot_0"]["min_separation_mm"] > 15
    assert rew["robot_0"] == pytest.approx(-0.01)


def test_patterns_that_drive_one_coil_differently_are_refused():
    # Without a separation (k = 0) the rule lets robot 0 step to the corner of coil (3,3) while robot 1 holds on
    # that coil's centre: the move would repel coil (3,3), the hold attracts it, so the board refuses the move.
    env = _env(starts=(16, 26), separation=0)
    env.reset(seed=0)
    _, rew, _, _, infos = env.step({"robot_0": SE, "robot_1": STAY})
    assert infos["robot_0"]["refused"] and not infos["robot_1"]["refused"]
    assert rew["robot_0"] == pytest.approx(-0.06)
    # held where it was (the two magnets, 7.1 mm apart, push each other by about a millimetre)
    assert infos["robot_0"]["node"] == env.board.graph.node(16)
    assert np.linalg.norm(env.xy[0] - env.board.lattice.position(4, 4)) > 2e-3


def test_observation_is_millimetres_own_goal_others():
    env = _env(starts=(6, 36), separation=6)
    obs, _ = env.reset(seed=0)
    lat = env.board.lattice
    expect = 1e3 * np.concatenate([lat.position(1, 1), lat.position(7, 7), lat.position(7, 7)])
    assert np.allclose(obs["robot_0"], expect, atol=1e-4)
