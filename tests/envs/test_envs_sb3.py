"""Physics-v0 as a native vector env, and Stable-Baselines3 training every registered env unchanged."""

import gymnasium as gym
import numpy as np
import pytest

import coilbot  # noqa: F401  (registers the envs)
from coilbot.envs import INFO_KEYS
from coilbot.envs.physics_vector import PhysicsVectorEnv
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS
from coilbot.registration import ENV_SPECS


@pytest.fixture
def one_torch_thread():
    """SB3 on one thread: on a shared CPU, torch's thread pool makes small networks many times slower."""
    torch = pytest.importorskip("torch")
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def test_make_vec_gives_the_native_vector_env():
    envs = gym.make_vec("coilbot/Physics-v0", num_envs=3, n=3)
    assert isinstance(envs, PhysicsVectorEnv) and envs.num_envs == 3 and envs.max_steps == 50
    obs, infos = envs.reset(seed=0)
    assert obs.shape == (3, 4) and obs.dtype == np.float32 and envs.observation_space.contains(obs)
    assert set(INFO_KEYS) <= set(infos) and infos["waypoint"].tolist() == [21, 21, 21]  # centre of coil (3, 3)
    with pytest.raises(BadInput, match="does not render"):
        gym.make_vec("coilbot/Physics-v0", num_envs=2, render_mode="rgb_array")


def test_without_noise_each_robot_follows_its_single_env():
    """Robots of one vector env, on different moves (different pattern timings), match one env each."""
    kw = {"n": 3, "noise": False, "start": "random"}
    envs = gym.make_vec("coilbot/Physics-v0", num_envs=4, **kw)
    obs, _ = envs.reset(seed=3)
    singles = [gym.make("coilbot/Physics-v0", **{**kw, "start": tuple(envs.core.lattice.lattice_coords(o[:2])
                                                                       .round().astype(int))}).unwrapped
               for o in obs]
    for e in singles:
        e.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(3):
        actions = rng.integers(len(WAYPOINT_ACTIONS), size=4)
        obs, rewards, term, trunc, infos = envs.step(actions)
        for k, e in enumerate(singles):
            if e.t == -1:
                continue
            o, r, t, _, _ = e.step(int(actions[k]))
            got = infos["final_obs"][k] if t else obs[k]
            np.testing.assert_allclose(got, o, rtol=0, atol=1e-12)
            assert rewards[k] == r and term[k] == t
            if t:
                e.t = -1  # that robot restarted in the vector env; its single twin is done


def test_vector_env_on_a_rectangular_south_up_board_follows_its_single_env():
    """A board file's physics (here 2 x 4 coils, the robot south pole up) in the vector env as in one env."""
    from coilbot.layout import CoilArray
    from coilbot.physics.robot import Robot
    from coilbot.physics.simulator import Simulator

    arr = CoilArray(2, 4)
    sim = Simulator(arr, robot=Robot(polarity=-1))
    envs = gym.make_vec("coilbot/Physics-v0", num_envs=2, n=arr, sim=sim, noise=False)
    single = gym.make("coilbot/Physics-v0", n=arr, sim=sim, noise=False).unwrapped
    obs, _ = envs.reset(seed=0)
    o1, _ = single.reset(seed=0)
    np.testing.assert_allclose(obs[0], o1)
    nw = WAYPOINT_ACTIONS.index("NW")
    for _ in range(2):
        obs, rewards, term, _, _ = envs.step([nw, nw])
        o1, r1, t1, _, _ = single.step(nw)
        np.testing.assert_allclose(obs, np.stack([o1, o1]), rtol=0, atol=1e-12)
        assert rewards.tolist() == [r1, r1] and not term.any()
    # two NW moves from the centre of coil (2, 4): the centre of coil (1, 3), lattice (1, 5)
    assert np.linalg.norm(obs[0, :2] - arr.lattice.position(1, 5)) < 0.5e-3


def test_same_step_autoreset_reports_the_final_observation():
    envs = gym.make_vec("coilbot/Physics-v0", num_envs=2, n=3, noise=False)
    envs.reset(seed=0)
    # From the centre of coil (3, 3) (lattice (5, 5)): SE to the corner (6, 6), then SE off the board.
    se = WAYPOINT_ACTIONS.index("SE")
    envs.step([se, se])
    obs, rewards, term, trunc, infos = envs.step([se, WAYPOINT_ACTIONS.index("STAY")])
    assert term.tolist() == [True, False] and rewards.tolist() == [-1.0, -0.01]
    assert infos["_final_obs"].tolist() == [True, False] and infos["final_info"]["waypoint"][0] == 0
    # The robot that left the board starts again at its start, in the same step.
    np.testing.assert_allclose(obs[0], envs.core.observe(envs.core.lattice.position(5, 5)[None])[0])
    assert infos["waypoint"][0] == 21


@pytest.mark.slow
def test_sb3_ppo_runs_on_the_vector_env(one_torch_thread):
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor

    from coilbot.envs.sb3 import SB3VecEnv

    venv = VecMonitor(SB3VecEnv(gym.make_vec("coilbot/Physics-v0", num_envs=8, n=3)))
    model = PPO("MlpPolicy", venv, n_steps=16, batch_size=64, n_epochs=2, seed=0, device="cpu")
    model.learn(256)
    assert model.num_timesteps == 256
    # Episodes ended (SB3 saw dones with terminal observations) and the vector env restarted them.
    assert len(model.ep_info_buffer) > 0 and all(ep["l"] >= 1 for ep in model.ep_info_buffer)
    actions, _ = model.predict(venv.reset(), deterministic=True)
    assert actions.shape == (8,) and venv.action_space.contains(int(actions[0]))


# Enough steps for SB3 to collect, learn and update: a few thousand where a step is cheap; Pixels-v0
# trains a CNN (1000 steps, 50 updates), and a Physics-v0 step simulates ~1 s of motion (~0.1 s of CPU).
SB3_RUNS = {
    "coilbot/Waypoint-v0": ("DQN", 3000, {"learning_starts": 500, "train_freq": 4}),
    "coilbot/Lattice-v0": ("DQN", 3000, {"learning_starts": 500, "train_freq": 4}),
    "coilbot/Pixels-v0": ("DQN", 1000, {"learning_starts": 600, "train_freq": 8}),
    "coilbot/Physics-v0": ("PPO", 64, {"n_steps": 32, "batch_size": 32, "n_epochs": 1}),
}


@pytest.mark.slow
@pytest.mark.parametrize("env_id", list(ENV_SPECS))
def test_sb3_trains_every_registered_env_unchanged(env_id, one_torch_thread):
    import stable_baselines3 as sb3
    from stable_baselines3.common.env_checker import check_env

    env = gym.make(env_id)  # the registered defaults
    check_env(env.unwrapped, warn=True)
    algo, steps, kwargs = SB3_RUNS[env_id]
    policy = "CnnPolicy" if env_id == "coilbot/Pixels-v0" else "MlpPolicy"
    if algo == "DQN":
        kwargs = {"buffer_size": 2000, "target_update_interval": 500, **kwargs}
    model = getattr(sb3, algo)(policy, env, seed=0, device="cpu", **kwargs).learn(steps)
    assert model.num_timesteps == steps
    if algo == "DQN":
        assert model._n_updates > 0  # it learned from replayed transitions, not only collected them
    obs, _ = env.reset(seed=1)
    action, _ = model.predict(obs, deterministic=True)
    assert env.action_space.contains(int(action))
