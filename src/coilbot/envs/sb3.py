"""A Gymnasium ``VectorEnv`` seen as a Stable-Baselines3 ``VecEnv`` (SB3 is in the ``peers`` extra).

SB3 takes its own vector-env interface, not ``gymnasium.vector``.  The
adapter is thin: it needs a vector env that resets its sub-envs in the
same step (``autoreset_mode`` ``SAME_STEP``, as
:class:`~coilbot.envs.physics_vector.PhysicsVectorEnv`), and turns its
arrays of infos into SB3's list of dicts with ``terminal_observation`` and
``TimeLimit.truncated``::

    import gymnasium, coilbot
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import VecMonitor
    from coilbot.envs.sb3 import SB3VecEnv

    venv = VecMonitor(SB3VecEnv(gymnasium.make_vec("coilbot/Physics-v0", num_envs=8)))
    PPO("MlpPolicy", venv, n_steps=64).learn(2_000)

(``VecMonitor`` records episode returns and lengths, as ``Monitor`` does for
one env.)
"""

from __future__ import annotations

import numpy as np
from stable_baselines3.common.vec_env.base_vec_env import VecEnv

from coilbot.errors import BadInput


class SB3VecEnv(VecEnv):
    """Stable-Baselines3's ``VecEnv`` over a same-step-autoreset ``gymnasium.vector.VectorEnv``."""

    def __init__(self, env):
        from gymnasium.vector import AutoresetMode

        if env.metadata.get("autoreset_mode") != AutoresetMode.SAME_STEP:
            raise BadInput(f"SB3VecEnv needs a vector env with autoreset_mode SAME_STEP, got "
                           f"{env.metadata.get('autoreset_mode')!r}")
        self.env = env
        self._actions = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    def reset(self):
        """SB3 ``reset``: seeded by the last ``seed()`` call, if any; observations of every sub-env."""
        seed = self._seeds[0]
        obs, infos = self.env.reset(seed=seed)
        self.reset_infos = self._split(infos)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """SB3 ``step_async``: keep the actions for :meth:`step_wait`."""
        self._actions = actions

    def step_wait(self):
        """SB3 ``step_wait``: step the vector env; finished sub-envs report their terminal observation."""
        obs, rewards, terminated, truncated, infos = self.env.step(self._actions)
        dones = terminated | truncated
        out = self._split(infos.get("final_info", infos) if dones.any() else infos)
        for k in np.flatnonzero(dones):
            out[k]["terminal_observation"] = infos["final_obs"][k]
            out[k]["TimeLimit.truncated"] = bool(truncated[k] and not terminated[k])
        return obs, rewards.astype(np.float32), dones, out

    def _split(self, infos: dict) -> list[dict]:
        """One dict per sub-env from Gymnasium's dict of arrays (masks dropped)."""
        keys = [k for k in infos if not k.startswith("_") and k not in ("final_obs", "final_info")]
        return [{k: infos[k][i] for k in keys} for i in range(self.num_envs)]

    def close(self) -> None:
        """Close the wrapped vector env."""
        self.env.close()

    def get_attr(self, attr_name, indices=None):
        """The vector env's attribute, once per requested sub-env."""
        return [getattr(self.env, attr_name)] * len(self._get_indices(indices))

    def set_attr(self, attr_name, value, indices=None) -> None:
        """Refused: a native vector env has no separate sub-envs to set."""
        raise BadInput("SB3VecEnv cannot set attributes of single sub-envs of a native vector env")

    def env_method(self, method_name, *method_args, indices=None, **method_kwargs):
        """Refused: a native vector env has no separate sub-envs to call."""
        raise BadInput("SB3VecEnv cannot call methods of single sub-envs of a native vector env")

    def env_is_wrapped(self, wrapper_class, indices=None):
        """No sub-env is wrapped (there are none to wrap)."""
        return [False] * len(self._get_indices(indices))
