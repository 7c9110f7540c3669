"""What a phase of the multi-robot envs does, on hand-worked 4x4 cases (separation 3 lattice units).

Paper numbers on the 4x4 board: row 0 holds states 1..5 (corners, c = 0, 2, .., 8),
row 1 states 6..9 (centres, c = 1, 3, 5, 7), row 2 states 10..14, ...
"""

from __future__ import annotations

import pytest

from coilbot.envs.multi import parallel_env
from coilbot.envs.rendering import COLOURS, ROBOT_COLOURS
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS

NE, SE, SW, NW, STAY = (WAYPOINT_ACTIONS.index(a) for a in ("NE", "SE", "SW", "NW", "STAY"))


def _env(**kw):
    kw.setdefault("separation", 3)
    return parallel_env("waypoint", board=4, **kw)


def _labels(env, infos):
    return [int(env.board.graph.labels[infos[a]["node"]]) for a in env.possible_agents]


def _converging(mode):
    # robot 0 on (1,1) = state 6 steps SE to (2,2); robot 1 on (1,5) = state 8 steps SW to (2,4):
    # they would end 2 < 3 units apart, so the rule refuses the pair.
    env = _env(starts=(6, 8), goals=(37, 41), on_conflict=mode)
    env.reset(seed=0)
    return env, env.step({"robot_0": SE, "robot_1": SW})


def test_refused_moves_are_held_and_penalised():
    env, (obs, rew, term, trunc, infos) = _converging("hold")
    assert _labels(env, infos) == [6, 8]
    assert all(infos[a]["refused"] for a in env.possible_agents)
    assert infos["robot_0"]["violations"] == 0
    assert rew == {"robot_0": pytest.approx(-0.06), "robot_1": pytest.approx(-0.06)}  # step -0.01 + conflict -0.05
    assert not any(term.values()) and env.agents == env.possible_agents


def test_penalise_makes_the_moves_and_counts_the_violation():
    env, (obs, rew, term, trunc, infos) = _converging("penalise")
    assert _labels(env, infos) == [11, 12]
    assert infos["robot_0"]["violations"] == 1
    assert rew["robot_0"] == pytest.approx(-0.06)
    assert not any(term.values())


def test_end_mode_ends_the_episode_on_a_refused_move():
    env, (obs, rew, term, trunc, infos) = _converging("end")
    assert all(term.values()) and env.agents == []
    assert _labels(env, infos) == [6, 8]


def test_a_compatible_move_goes_through():
    # (1,1) -> (2,2) past a robot holding on (1,5): closest approach sqrt(10) = 3.16 >= 3
    env = _env(starts=(6, 8), goals=(37, 41))
    env.reset(seed=0)
    obs, rew, *_ , infos = env.step({"robot_0": SE, "robot_1": STAY})
    assert _labels(env, infos) == [11, 8]
    assert not infos["robot_0"]["refused"]
    assert rew["robot_0"] == rew["robot_1"] == pytest.approx(-0.01)  # makespan cost: everybody pays
    # observation of robot 1: own node, own goal, then robot 0's node (node ids)
    node = env.board.graph.node
    assert obs["robot_1"].tolist() == [node(8), node(41), node(11)]


def test_leaving_the_board_loses_the_robot_and_ends_the_episode():
    env = _env(starts=(1, 41), goals=(5, 37))
    env.reset(seed=0)
    _, rew, term, _, infos = env.step({"robot_0": NW, "robot_1": STAY})
    assert infos["robot_0"]["lost"] and all(term.values())
    assert rew["robot_0"] == pytest.approx(-1.01) and rew["robot_1"] == pytest.approx(-0.01)


def test_off_board_hold_makes_the_edge_a_wall():
    env = _env(starts=(1, 41), goals=(5, 37), off_board="hold")
    env.reset(seed=0)
    _, rew, term, _, infos = env.step({"robot_0": NW, "robot_1": STAY})
    assert not infos["robot_0"]["lost"] and not any(term.values())
    assert _labels(env, infos) == [1, 41] and rew["robot_0"] == pytest.approx(-0.01)


def test_joint_success_pays_every_agent_and_sum_cost_pays_per_robot():
    env = _env(starts=(6, 8), goals=(11, 8))
    env.reset(seed=0)
    _, rew, term, _, infos = env.step({"robot_0": SE, "robot_1": STAY})
    assert all(term.values()) and infos["robot_0"]["is_success"]
    assert rew == {"robot_0": pytest.approx(1.0), "robot_1": pytest.approx(1.0)}
    env = _env(starts=(6, 8), goals=(15, 8), cost="sum")  # 15 = (3,1): two moves away
    env.reset(seed=0)
    _, rew, term, _, _ = env.step({"robot_0": SE, "robot_1": STAY})
    assert rew == {"robot_0": pytest.approx(-0.01), "robot_1": 0.0} and not any(term.values())


def test_an_obstacle_cannot_be_entered():
    env = _env(starts=(6, 9), goals=(37, 41), obstacles=(11,))
    env.reset(seed=0)
    *_, infos = env.step({"robot_0": SE, "robot_1": STAY})
    assert _labels(env, infos) == [6, 9] and not infos["robot_0"]["refused"]


def test_truncation_after_max_steps():
    env = _env(starts=(6, 9), goals=(37, 41), max_steps=3)
    env.reset(seed=0)
    for _ in range(3):
        _, _, term, trunc, _ = env.step({a: STAY for a in env.agents})
    assert all(trunc.values()) and not any(term.values()) and env.agents == []


def test_pixel_observation_shows_each_agent_itself_the_others_and_its_goal():
    env = parallel_env("pixels", board=4, separation=3, starts=(6, 41), goals=(37, 5))
    obs, _ = env.reset(seed=0)
    frames = env.frames

    def at(img, label):
        r, c = env.board.lattice.waypoint_point(label)
        box = frames.sprite_box(r, c)
        return tuple(img[box[0].start + 1, box[1].start + 1])

    assert at(obs["robot_0"], 6) == ROBOT_COLOURS[0]
    assert at(obs["robot_0"], 41) == COLOURS["other"]
    assert at(obs["robot_0"], 37) == COLOURS["goal"]
    assert at(obs["robot_0"], 5) != COLOURS["goal"]  # the other robot's goal is not in robot 0's view
    assert at(obs["robot_1"], 41) == ROBOT_COLOURS[0] and at(obs["robot_1"], 5) == COLOURS["goal"]


def test_bad_input_is_refused():
    with pytest.raises(BadInput, match="one paper state number per robot"):
        _env(starts=(6,), goals=(37, 41))
    with pytest.raises(BadInput, match="too close"):
        _env(starts=(6, 7), goals=(37, 41))
    env = _env(starts=(6, 9), goals=(37, 41))
    env.reset(seed=0)
    with pytest.raises(BadInput, match="missing"):
        env.step({"robot_0": STAY})
    with pytest.raises(BadInput, match="on_conflict"):
        _env(on_conflict="bounce")
