"""Gymnasium environments of the coil board, registered by ``import coilbot``.

==========================  ==============================================
``coilbot/Waypoint-v0``     the paper's waypoint MDP (5 actions)
``coilbot/Lattice-v0``      the whole lattice (9 actions), discrete state
``coilbot/Pixels-v0``       the lattice task seen as a 112×112×3 image
``coilbot/Physics-v0``      continuous position from the physics model;
                            also a native ``gymnasium.vector.VectorEnv``
                            (:class:`~coilbot.envs.physics_vector.PhysicsVectorEnv`,
                            ``gymnasium.make_vec(..., vectorization_mode="vector_entry_point")``)
==========================  ==============================================

``import coilbot`` registers them (:mod:`coilbot.registration`, also
``gymnasium.register_envs(coilbot)``).  Each spec carries its episode limit
(``max_episode_steps``: Waypoint 200, Lattice and Pixels 100, Physics 50),
and Gymnasium's env checker stays on for ``gymnasium.make``.  Made by
``gymnasium.make``, an env leaves the limit to the ``TimeLimit`` wrapper
(``gymnasium.make(id, max_episode_steps=K)`` changes it); constructed
directly, it cuts its episodes itself after ``max_steps`` (the same
defaults).  :func:`make_unwrapped` gives the bare env with the spec's limit.

Paper state numbers are 1-based wherever a person reads them (CLI, JSON and
NPZ files, ``info["waypoint"]``, constructor arguments such as
``goal=85``).  Discrete observations are indices of a ``Discrete(n)`` space,
which starts at 0: Stable-Baselines3 supports no other start (its env
checker warns about ``Discrete(n, start=1)``, and its one-hot encoding
assumes 0..n-1), and a tabular learner indexes its table with them.  So
Waypoint-v0 observes ``paper number - 1`` (and ``W`` off the board); the
conversion happens only at that edge, and ``info["waypoint"]`` carries the
paper number.

Every env returns the same ``info`` keys from ``reset`` and ``step``
(:data:`INFO_KEYS`):

================  ==========================================================
``is_success``    bool: the step ended the episode at the goal (False at reset)
``waypoint``      int or None: paper state number (1-based) of the robot's
                  waypoint; None when it is not on one (an edge midpoint, or
                  off the board).  Physics-v0: the nearest waypoint.
``point``         (int, int) or None: the robot's lattice point (r, c)
                  (Physics-v0: the nearest one); None off the board
``goal``          (int, int): the goal's lattice point (r, c)
``position``      ndarray (2,) or None: robot centre, m (board centre origin,
                  x right, y up); the lattice point's position in the
                  discrete envs; None off the board
================  ==========================================================

Render modes: ``"rgb_array"`` (frames) and ``"human"`` (a pygame window;
refused at construction when pygame is missing, never at render time).
"""

from __future__ import annotations

import gymnasium as gym

from coilbot.registration import ENV_SPECS, register

#: id -> entry point of every registered env.
ENV_IDS: dict[str, str] = {env_id: spec["entry_point"] for env_id, spec in ENV_SPECS.items()}

#: The keys of ``info`` in every env's ``reset`` and ``step`` (see above).
INFO_KEYS: tuple[str, ...] = ("is_success", "waypoint", "point", "goal", "position")

register(gym)


def make_unwrapped(env_id: str, **kwargs) -> gym.Env:
    """The bare env of ``env_id`` (no wrappers), cutting its episodes at the spec's ``max_episode_steps``.

    For code that steps the env itself (DQN training and evaluation);
    ``max_steps`` in ``kwargs`` wins.  ``"module:id"`` imports ``module`` first (as ``gym.make`` does),
    for envs registered outside this package (``coilbot.control.camera_env``).
    """
    if ":" in env_id:
        import importlib

        module, env_id = env_id.split(":", 1)
        importlib.import_module(module)
    spec = gym.spec(env_id)
    if env_id in ENV_SPECS and spec.max_episode_steps is not None:
        kwargs = {"max_steps": spec.max_episode_steps, **kwargs}
    return gym.make(env_id, **kwargs).unwrapped


def board_info(lattice, point, goal, success: bool = False) -> dict:
    """The :data:`INFO_KEYS` dict of a robot at lattice ``point`` ((r, c) or None off the board)."""
    import numpy as np

    if point is None:
        return {"is_success": bool(success), "waypoint": None, "point": None, "goal": _pt(goal), "position": None}
    r, c = int(point[0]), int(point[1])
    waypoint = lattice.waypoint_number(r, c) if lattice.is_waypoint(r, c) else None
    return {"is_success": bool(success), "waypoint": waypoint, "point": (r, c), "goal": _pt(goal),
            "position": np.asarray(lattice.position(r, c), dtype=float)}


def _pt(p):
    return None if p is None else (int(p[0]), int(p[1]))
