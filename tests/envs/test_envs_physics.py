"""Physics-v0: env checkers, seeding, and the physics behind a step."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import coilbot.envs  # noqa: F401
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, Lattice


@pytest.fixture(scope="module")
def env3():
    return gym.make("coilbot/Physics-v0", n=3, render_mode="rgb_array").unwrapped


@pytest.mark.parametrize("kwargs", [{}, {"actions": "currents", "start": "random"}])
def test_env_checkers(kwargs):
    env = gym.make("coilbot/Physics-v0", n=3, render_mode="rgb_array", **kwargs).unwrapped
    check_env(env)
    sb3_check_env(env)


def test_four_nw_patterns_reach_the_goal_from_the_paper_start(env3):
    # Start at the centre of coil (3,3), lattice (5,5), x = y... = (+5.04, -5.04) mm; goal (1,1) at (-5.04, +5.04).
    # Observations are in metres, like goal_radius.
    obs, _ = env3.reset(seed=0)
    assert np.allclose(obs, [5.04e-3, -5.04e-3, -5.04e-3, 5.04e-3], atol=1e-7)
    nw = WAYPOINT_ACTIONS.index("NW")
    for k in range(4):
        obs, r, term, trunc, info = env3.step(nw)
        # Each move ends within 0.5 mm of the next waypoint along the diagonal: 2.52 mm per step.
        want = np.array([5.04e-3, -5.04e-3]) - (k + 1) * 2.52e-3 * np.array([1, -1])
        assert np.linalg.norm(obs[:2] - want) < 0.5e-3
        assert info["waypoint"] == Lattice(3).waypoint_number(4 - k, 4 - k) and info["point"] == (4 - k, 4 - k)
    assert term and info["is_success"] and r == 1.0
    frame = env3.render()
    assert frame.shape == (112, 112, 3)


def test_move_off_the_lattice_is_lost(env3):
    env3.reset(seed=0)
    _, r, term, _, info = env3.step(WAYPOINT_ACTIONS.index("SE"))  # from (5,5): SE -> (6,6), the board corner
    assert not term
    _, r, term, _, info = env3.step(WAYPOINT_ACTIONS.index("SE"))  # (7,7) is off a 7x7 lattice
    assert term and r == -1.0 and not info["is_success"]


def test_currents_mode_attracting_one_coil_pulls_the_robot_to_it():
    env = gym.make("coilbot/Physics-v0", n=3, actions="currents", start=(4, 4), noise=False, dt_action=1.0).unwrapped
    env.reset(seed=0)
    a = np.zeros(9, np.float32)
    a[4] = 1.0  # coil (2,2), centre lattice (3,3) = board origin; the corner (4,4) is inside its basin
    obs, *_ = env.step(a)
    lat = Lattice(3)
    assert np.linalg.norm(obs[:2] - lat.position(3, 3)) < np.linalg.norm(lat.position(4, 4) - lat.position(3, 3)) / 4


def test_seeded_noise_is_reproducible():
    def run(seed):
        env = gym.make("coilbot/Physics-v0", n=3).unwrapped
        env.reset(seed=seed)
        return [env.step(WAYPOINT_ACTIONS.index("NW"))[0].tolist() for _ in range(2)]

    assert run(1) == run(1)
    assert run(1) != run(2)


def test_bad_arguments():
    with pytest.raises(BadInput):
        gym.make("coilbot/Physics-v0", n=3, actions="torques")
    with pytest.raises(BadInput):
        gym.make("coilbot/Physics-v0", n=3, start=(0, 1))


def test_a_rectangular_south_up_board_from_its_simulator():
    # 2 x 4 coils, the robot south pole up: the env's patterns follow its simulator (reversed currents)
    # and the currents action covers every one of its 8 coils, row-major.
    from coilbot.layout import CoilArray
    from coilbot.physics.robot import Robot
    from coilbot.physics.simulator import Simulator

    arr = CoilArray(2, 4)
    sim = Simulator(arr, robot=Robot(polarity=-1))
    env = gym.make("coilbot/Physics-v0", n=arr, sim=sim, noise=False).unwrapped
    obs, _ = env.reset(seed=0)  # the centre of coil (2, 4), lattice (3, 7): x = 1.5 p, y = -p / 2
    np.testing.assert_allclose(obs, np.r_[arr.lattice.position(3, 7), arr.lattice.position(1, 1)], atol=1e-7)  # m
    for _ in range(2):
        obs, r, term, _, info = env.step(WAYPOINT_ACTIONS.index("NW"))
    assert np.linalg.norm(obs[:2] - arr.lattice.position(1, 5)) < 0.5e-3 and not term
    cur = gym.make("coilbot/Physics-v0", n=arr, sim=sim, actions="currents").unwrapped
    assert cur.action_space.shape == (8,) and cur.last_levels.shape == (2, 4)
    check_env(cur)  # a rectangular board declares no render modes
    cur.reset(seed=1)
    levels = np.zeros(8, np.float32)
    levels[6] = 1.0  # coil (2, 3): repels the south-up robot
    obs, *_ = cur.step(levels)
    assert cur.observation_space.contains(obs) and cur.last_levels[1, 2] == 1.0
    with pytest.raises(BadInput, match="rendering draws square boards only, this one is 2x4"):
        gym.make("coilbot/Physics-v0", n=arr, render_mode="rgb_array")
    with pytest.raises(BadInput, match="the simulator's board 2x4 is not the env's 4x4"):
        gym.make("coilbot/Physics-v0", n=CoilArray(4), sim=sim)
