"""SB3's PPO trains the multi-robot waypoint env through SuperSuit's vector-env wrappers."""

from __future__ import annotations

import numpy as np
import pytest

ss = pytest.importorskip("supersuit", reason="SuperSuit is in the peers extra (pip install 'coilbot[peers]')")
sb3 = pytest.importorskip("stable_baselines3", reason="stable-baselines3 is in the peers extra")

from coilbot.envs.multi import parallel_env  # noqa: E402

# robot 0 from the centre of coil (1,1) (state 6) to that of coil (3,1) (state 24), robot 1 from coil (1,4) to
# coil (3,4): four moves each, separation 3 lattice units on the 4x4 board.
TASK = dict(board=4, separation=3, starts=(6, 9), goals=(24, 27), max_steps=20, cost="sum")


def _episode(policy, seed):
    env = parallel_env("waypoint", **TASK)
    obs, _ = env.reset(seed=seed)
    phases, ok = 0, False
    while env.agents:
        obs, _, _, _, infos = env.step({a: policy(obs[a]) for a in env.agents})
        phases += 1
        ok = infos["robot_0"]["is_success"]
    return ok, phases


@pytest.mark.slow
def test_ppo_through_supersuit_learns_the_joint_task():
    from stable_baselines3 import PPO
    from stable_baselines3.common.utils import set_random_seed

    vec = ss.concat_vec_envs_v1(ss.pettingzoo_env_to_vec_env_v1(parallel_env("waypoint", **TASK)), 4,
                                num_cpus=0, base_class="stable_baselines3")
    set_random_seed(0)
    # SB3 seeds through VecEnv.seed, which SuperSuit's ConcatVecEnv lacks; it takes reset(seed=...) instead.
    vec.venv.reset(seed=0)
    model = PPO("MlpPolicy", vec, n_steps=128, batch_size=256, n_epochs=4, learning_rate=3e-3, gamma=0.95,
                verbose=0, device="cpu")
    model.learn(total_timesteps=20_000)
    ok, phases = _episode(lambda o: int(model.predict(o, deterministic=True)[0]), seed=1)
    assert ok and phases == 4  # the shortest joint plan: four moves each, in parallel
    rng = np.random.default_rng(0)
    random_success = np.mean([_episode(lambda o: int(rng.integers(5)), seed=s)[0] for s in range(200)])
    assert random_success < 0.05
