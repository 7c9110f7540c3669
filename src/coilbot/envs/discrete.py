"""Sampling a TabularMDP step by step, Gymnasium toy-text style.

The MDP's CSR arrays are the transition table: ``step`` draws one uniform
number and :meth:`~coilbot.mdp.model.TabularMDP.sample` looks the successor
up in the row ``s * A + a`` of its cached cumulative probabilities.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coilbot import _checks
from coilbot.envs import board_info
from coilbot.envs.rendering import COLOURS, RENDER_MODES, HumanWindow, check_render_mode, render_or_show
from coilbot.errors import BadInput
from coilbot.layout import as_lattice
from coilbot.mdp.builders import board_mdp
from coilbot.mdp.model import TabularMDP
from coilbot.mdp.task import RANDOM, BoardTask


def sample_move(env: gym.Env, mdp: TabularMDP, action) -> tuple[int, float]:
    """Check ``action`` against ``env.action_space``, then draw ``(s', r)`` of ``(env.s, action)`` from ``mdp``.

    One uniform from ``env.np_random`` per step, as every board env draws it.
    """
    if not env.action_space.contains(action):
        raise BadInput(f"action must be an integer in 0..{env.action_space.n - 1}, got {action!r}")
    return mdp.sample(env.s, int(action), float(env.np_random.random()))


def square_render(env: gym.Env, lattice, render_mode) -> None:
    """The board renderer draws square boards (a square image): a rectangular one declares no render modes.

    BadInput when ``render_mode`` asks for one on a rectangular ``lattice``.
    """
    if lattice.rows == lattice.cols:
        return
    if render_mode is not None:
        raise BadInput(f"rendering draws square boards only, this one is {lattice.dims}; use render_mode=None")
    env.metadata = {**type(env).metadata, "render_modes": []}


class TabularEnv(gym.Env):
    """A Gymnasium env that samples a :class:`TabularMDP` (base of Waypoint-v0 and Lattice-v0).

    Observations are state indices (``Discrete(S)``, the MDP's own order,
    terminal states included); actions are the MDP's action indices.  An
    episode ends (``terminated``) on entering a terminal state and is cut
    (``truncated``) after ``max_steps`` steps.  ``info`` has the keys of
    :data:`coilbot.envs.INFO_KEYS`; ``info["is_success"]`` is true when the
    episode terminated in one of the ``success`` states.

    Parameters
    ----------
    mdp : TabularMDP
    points : ndarray of int, shape (K, 2)
        Lattice point ``(r, c)`` of the first ``K`` states (for rendering);
        states beyond ``K`` (such as ``"off"``) are drawn without the robot.
    board : int, Lattice or CoilArray
        The board (coils per side of a square one), for rendering; only
        square boards are drawn.
    start : int, "random"
        Start state index, or a uniform draw over non-terminal states.
    success : sequence of int
        State indices that count as reaching the goal.
    max_steps : int or None
        Step limit of an episode (None: no limit of its own; ``gymnasium.make``
        passes None and lets its ``TimeLimit`` cut the episode).
    render_mode : {"rgb_array", "human", None}
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 4}

    def __init__(self, mdp: TabularMDP, points, board, *, start, success, max_steps: int | None, render_mode=None):
        self.render_mode = check_render_mode(render_mode)
        self.max_steps = None if max_steps is None else _checks.positive_int(max_steps, "max_steps")
        self.mdp = mdp
        self.points = np.asarray(points, dtype=np.int64)
        self.lattice = as_lattice(board)
        square_render(self, self.lattice, render_mode)
        self.success = frozenset(int(s) for s in success)
        self.observation_space = spaces.Discrete(mdp.n_states)
        self.action_space = spaces.Discrete(mdp.n_actions)
        self._starts = np.flatnonzero(~mdp.terminal)
        if isinstance(start, str) and start == RANDOM:
            self._start = None
        else:
            s0 = int(start)
            if not 0 <= s0 < mdp.n_states or mdp.terminal[s0]:
                raise BadInput(f"start must be a non-terminal state index in 0..{mdp.n_states - 1} or 'random', got "
                               f"{start!r}")
            self._start = s0
        self._renderer = None
        self._window = HumanWindow(self.metadata["render_fps"]) if render_mode == "human" else None
        self.s = int(self._starts[0])
        self.t = 0

    @property
    def initial_state_distrib(self) -> np.ndarray:
        """Start distribution (S,): the fixed start, or uniform over non-terminal states (as toy-text's)."""
        p = np.zeros(self.mdp.n_states)
        if self._start is not None:
            p[self._start] = 1.0
        else:
            p[self._starts] = 1.0 / len(self._starts)
        return p

    def _goal_point(self):
        """Lattice point of the (first) success state, or None."""
        g = min(self.success) if self.success else None
        return None if g is None or g >= len(self.points) else self.points[g]

    def _info(self, success: bool = False) -> dict:
        point = self.points[self.s] if self.s < len(self.points) else None
        return board_info(self.lattice, point, self._goal_point(), success)

    def _init_task(self, task: BoardTask, max_steps, render_mode) -> None:
        """Initialise on the MDP of a board task (Waypoint-v0, Lattice-v0): start and success from the task."""
        self.task = task
        start = RANDOM if task.start == RANDOM else task.start_index
        TabularEnv.__init__(self, board_mdp(task), task.points, task.lattice, start=start, success=[task.goal_index],
                            max_steps=max_steps, render_mode=render_mode)

    def _obs(self):
        return self.s

    def reset(self, *, seed=None, options=None):
        """Gymnasium ``reset``: a start state (the fixed start, else drawn from the starts) and its info."""
        super().reset(seed=seed)
        self.s = int(self._start if self._start is not None else self.np_random.choice(self._starts))
        self.t = 0
        if self.render_mode == "human":
            self.render()
        return self._obs(), self._info()

    def step(self, action):
        """Gymnasium ``step``: sample the move's outcome from the MDP."""
        s2, r = sample_move(self, self.mdp, action)
        self.s = s2
        self.t += 1
        terminated = bool(self.mdp.terminal[s2])
        truncated = not terminated and self.max_steps is not None and self.t >= self.max_steps
        if self.render_mode == "human":
            self.render()
        return self._obs(), r, terminated, truncated, self._info(terminated and s2 in self.success)

    def render(self):
        """Gymnasium ``render``: an RGB frame, or a window in ``human`` mode."""
        return render_or_show(self.render_mode, self._window, self._frame)

    def close(self):
        """Close the ``human`` render window, if one is open."""
        if self._window is not None:
            self._window.close()

    def _frame(self) -> np.ndarray:
        from coilbot.envs.rendering import BoardRenderer

        if self._renderer is None:
            self._renderer = BoardRenderer(self.lattice.n)
        goal = self._goal_point()
        if self.s < len(self.points):
            return self._renderer.frame(tuple(self.points[self.s]), goal)
        # Off the board: the empty board with the goal only.
        img = self._renderer.background.copy()
        if goal is not None:
            img[self._renderer.sprite_box(*goal)] = np.asarray(COLOURS["goal"], dtype=np.uint8)
        return img
