"""Physics-v0 as a native ``gymnasium.vector.VectorEnv``: N robots stepped by one batched simulator call.

The simulator moves many robots at once, so the vector env steps every
robot's move in a few :meth:`~coilbot.physics.simulator.Simulator.run`
calls (one per distinct pattern timing) instead of N separate ones::

    envs = gymnasium.make_vec("coilbot/Physics-v0", num_envs=16)   # vector_entry_point by default
    obs, infos = envs.reset(seed=0)                                  # obs (16, 4), metres

Episodes reset themselves in the same step (``autoreset_mode``
``SAME_STEP``): the observation of a robot whose episode ended is its new
start, and ``infos["final_obs"]`` / ``infos["final_info"]`` hold the last
ones (masks ``_final_obs`` / ``_final_info``), as Gymnasium's
``SyncVectorEnv`` does in that mode.  ``infos`` has the keys of
:data:`coilbot.envs.INFO_KEYS` as arrays: ``is_success`` (N,) bool,
``waypoint`` (N,) int (0: none, paper numbers start at 1), ``point`` and
``goal`` (N, 2) int (-1: none), ``position`` (N, 2) m (NaN off the board).

Without noise, robot ``i`` follows exactly the trajectory of a
:class:`~coilbot.envs.physics.PhysicsEnv` given the same starts and actions
(tested); with noise the draws are shared across the batch.  For
Stable-Baselines3 use :class:`coilbot.envs.sb3.SB3VecEnv`.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode
from gymnasium.vector.utils import batch_space

from coilbot import _checks
from coilbot.envs.physics import PhysicsTask
from coilbot.errors import BadInput


class PhysicsVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` robots of Physics-v0 on their own boards, stepped together.

    Parameters
    ----------
    num_envs : int
    max_episode_steps, max_steps : int, optional
        Episode limit (``max_steps`` wins; ``gymnasium.make_vec`` passes the
        spec's ``max_episode_steps``); default 50.
    render_mode : None
        No rendering (refused at construction).
    n, actions, goal, start, step_reward, goal_reward, edge_reward, goal_radius, dt_action, noise, sim, params, rig
        As for :class:`~coilbot.envs.physics.PhysicsEnv` (``sim`` and ``params``: a board file's physics).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.SAME_STEP}

    def __init__(self, num_envs: int = 1, *, max_episode_steps: int | None = None, max_steps: int | None = None,
                 render_mode=None, n: int = 4, actions: str = "patterns", goal=(1, 1), start=None,
                 step_reward: float = -0.01, goal_reward: float = 1.0, edge_reward: float = -1.0,
                 goal_radius: float = 0.5e-3, dt_action: float = 0.25, noise: bool = True, sim=None, params=None,
                 rig=None):
        if render_mode is not None:
            raise BadInput(f"the Physics-v0 vector env does not render, got render_mode={render_mode!r}; "
                           "render one coilbot/Physics-v0 env instead")
        self.num_envs = _checks.positive_int(num_envs, "num_envs")
        limit = max_steps if max_steps is not None else max_episode_steps
        self.max_steps = _checks.positive_int(50 if limit is None else limit, "max_steps")
        self.render_mode = None
        self.core = PhysicsTask.build(n, actions, goal=goal, start=start, step_reward=step_reward,
                                      goal_reward=goal_reward, edge_reward=edge_reward, goal_radius=goal_radius,
                                      dt_action=dt_action, noise=noise, sim=sim, params=params, rig=rig)
        self.single_observation_space = self.core.observation_space()
        self.single_action_space = self.core.action_space()
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.xy = np.zeros((self.num_envs, 2))
        self.t = np.zeros(self.num_envs, dtype=np.int64)

    def reset(self, *, seed=None, options=None):
        """Gymnasium vector ``reset``: fresh starts for every sub-env."""
        super().reset(seed=seed, options=options)
        self._start(np.arange(self.num_envs))
        return self.core.observe(self.xy), self._infos(np.zeros(self.num_envs, bool), np.zeros(self.num_envs, bool))

    def _start(self, idx: np.ndarray) -> None:
        lat = self.core.lattice
        for k, rc in zip(idx, self.core.start_points(len(idx), self.np_random)):
            self.xy[k] = lat.position(*rc)
        self.t[idx] = 0

    def step(self, actions):
        """Gymnasium vector ``step``: one actuation period for every sub-env, finished ones reset."""
        actions = np.asarray(actions)
        if not self.action_space.contains(actions.astype(self.action_space.dtype)):
            raise BadInput(f"actions must lie in {self.action_space}, got shape {actions.shape}")
        xy, reward, terminated, success, _ = self.core.step(self.xy, actions, self.np_random)
        self.xy = xy
        self.t += 1
        truncated = ~terminated & (self.t >= self.max_steps)
        done = terminated | truncated
        infos = self._infos(success, terminated & ~success)
        if done.any():
            final_obs = np.full(self.num_envs, None, dtype=object)
            obs_now = self.core.observe(self.xy)
            for k in np.flatnonzero(done):
                final_obs[k] = obs_now[k]
            infos["final_obs"], infos["_final_obs"] = final_obs, done.copy()
            infos["final_info"], infos["_final_info"] = infos.copy(), done.copy()
            self._start(np.flatnonzero(done))
            fresh = self._infos(np.zeros(self.num_envs, bool), np.zeros(self.num_envs, bool))
            for key in ("waypoint", "point", "position", "is_success"):
                infos[key] = np.where(done.reshape((-1,) + (1,) * (infos[key].ndim - 1)), fresh[key], infos[key])
        return (self.core.observe(self.xy), reward.astype(np.float64), terminated, truncated, infos)

    def _infos(self, success: np.ndarray, lost: np.ndarray) -> dict:
        """The :data:`~coilbot.envs.INFO_KEYS` as arrays (see the module docstring), with Gymnasium's masks."""
        N = self.num_envs
        out = {"is_success": success.copy(), "waypoint": np.zeros(N, np.int64), "point": np.full((N, 2), -1),
               "goal": np.tile(np.asarray(self.core.goal_rc, np.int64), (N, 1)), "position": np.full((N, 2), np.nan)}
        for k in range(N):
            info = self.core.info(self.xy[k], bool(success[k]), bool(lost[k]))
            if info["point"] is not None:
                out["waypoint"][k], out["point"][k], out["position"][k] = info["waypoint"], info["point"], self.xy[k]
        for key in list(out):
            out[f"_{key}"] = np.ones(N, dtype=bool)
        return out
