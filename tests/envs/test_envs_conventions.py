"""Gymnasium conventions: registration by import, episode limits in the specs, one info dict, render modes."""

import os
import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import coilbot
from coilbot.envs import INFO_KEYS, make_unwrapped
from coilbot.errors import BadInput
from coilbot.layout import LATTICE_ACTIONS, WAYPOINT_ACTIONS, Lattice
from coilbot.registration import ENV_SPECS

SMALL = {"coilbot/Waypoint-v0": {"n": 4}, "coilbot/Lattice-v0": {"n": 4}, "coilbot/Pixels-v0": {"n": 4},
         "coilbot/Physics-v0": {"n": 3}}
LIMITS = {"coilbot/Waypoint-v0": 200, "coilbot/Lattice-v0": 100, "coilbot/Pixels-v0": 100, "coilbot/Physics-v0": 50}


def _stay(env_id):
    names = WAYPOINT_ACTIONS if env_id in ("coilbot/Waypoint-v0", "coilbot/Physics-v0") else LATTICE_ACTIONS
    return names.index("STAY")


def test_import_coilbot_registers_every_env_without_importing_gymnasium_or_heavy_libraries():
    code = (
        "import sys, coilbot\n"
        "heavy = [m for m in ('gymnasium', 'torch', 'cv2', 'matplotlib', 'numba') if m in sys.modules]\n"
        "import gymnasium as gym\n"
        "gym.register_envs(coilbot)\n"
        "for env_id in ('coilbot/Waypoint-v0', 'coilbot/Lattice-v0', 'coilbot/Pixels-v0', 'coilbot/Physics-v0'):\n"
        "    gym.make(env_id, n=2).reset(seed=0)\n"
        "print(heavy, [m for m in ('torch', 'cv2') if m in sys.modules])\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONPATH": os.path.dirname(os.path.dirname(coilbot.__file__))})
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[] []"
    # Gymnasium first, then coilbot: registered at import.
    code = "import gymnasium as gym, coilbot; print(gym.spec('coilbot/Lattice-v0').max_episode_steps)"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and proc.stdout.strip() == "100", proc.stderr


@pytest.mark.parametrize("env_id", list(ENV_SPECS))
def test_each_spec_carries_its_episode_limit_and_the_checker_stays_on(env_id):
    assert gym.spec(env_id).max_episode_steps == LIMITS[env_id]
    env = gym.make(env_id, **SMALL[env_id])
    assert env.spec.max_episode_steps == LIMITS[env_id]
    assert "PassiveEnvChecker" in str(env) and "TimeLimit" in str(env)
    # The TimeLimit is the only limit of a made env: max_episode_steps changes it.
    env = gym.make(env_id, max_episode_steps=3, **SMALL[env_id])
    env.reset(seed=0)
    flags = [env.step(_stay(env_id))[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    # Constructed directly or through make_unwrapped, the env cuts its episodes itself at the same default.
    bare = make_unwrapped(env_id, **SMALL[env_id])
    assert bare.max_steps == LIMITS[env_id] and type(bare).__name__ in ENV_SPECS[env_id]["entry_point"]


@pytest.mark.parametrize("env_id", list(ENV_SPECS))
def test_gymnasium_env_checker_passes_on_every_registered_env(env_id):
    env = gym.make(env_id, render_mode="rgb_array", **SMALL[env_id])
    with warnings.catch_warnings():
        warnings.simplefilter("error", category=UserWarning)
        check_env(env.unwrapped, skip_render_check=False)


@pytest.mark.parametrize("env_id", list(ENV_SPECS))
def test_info_has_the_same_keys_in_every_env(env_id):
    env = gym.make(env_id, **SMALL[env_id])
    _, info = env.reset(seed=0)
    assert tuple(info) == INFO_KEYS and info["is_success"] is False
    n = SMALL[env_id]["n"]
    lat = Lattice(n)
    for _ in range(5):
        _, _, term, trunc, info = env.step(_stay(env_id))
        assert tuple(info) == INFO_KEYS
        point = info["point"]
        assert info["goal"] == (1, 1)
        if info["waypoint"] is not None:
            # 1-based paper number of the robot's waypoint.
            assert 1 <= info["waypoint"] <= lat.n_waypoints
            assert lat.waypoint_point(info["waypoint"]) == point or env_id == "coilbot/Physics-v0"
        np.testing.assert_allclose(info["position"], lat.position(*point), atol=0.6e-3)


def test_waypoint_observation_is_the_paper_number_minus_one():
    env = gym.make("coilbot/Waypoint-v0", n=4)
    obs, info = env.reset(seed=0)
    lat = Lattice(4)
    assert info["waypoint"] == lat.waypoint_number(7, 7) == obs + 1 and info["point"] == (7, 7)
    assert env.observation_space.start == 0


def test_render_human_works_or_is_refused_at_construction(monkeypatch):
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # a window without a display
    pytest.importorskip("pygame", reason="render_mode='human' needs pygame (pip install pygame)")
    for env_id in ENV_SPECS:
        env = gym.make(env_id, render_mode="human", **SMALL[env_id])
        # Rendered by the env itself, not by Gymnasium's HumanRendering wrapper.
        assert "HumanRendering" not in str(env) and env.unwrapped.render_mode == "human"
        env.reset(seed=0)
        env.step(_stay(env_id))
        assert env.render() is None
        env.close()
    monkeypatch.setitem(sys.modules, "pygame", None)  # pygame missing: refused when the env is made
    for env_id in ENV_SPECS:
        with pytest.raises(BadInput, match="render_mode='human' shows the board in a pygame window"):
            gym.make(env_id, render_mode="human", **SMALL[env_id])
