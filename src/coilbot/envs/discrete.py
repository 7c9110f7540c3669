"""Sampling a TabularMDP step by step, Gymnasium toy-text style.

The transition table is built once from the MDP's CSR arrays and ``step``
only looks a row up and draws one uniform number: a row ``s * A + a`` holds
the successors ``s'`` of ``(s, a)`` with their cumulative probabilities and
rewards ``r(s, a, s')``.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coilbot.envs.rendering import COLOURS
from coilbot.errors import BadInput
from coilbot.mdp.model import TabularMDP


@dataclass(frozen=True, eq=False)
class TransitionTable:
    """The arrays of a TabularMDP arranged for sampling.

    Attributes
    ----------
    n_states, n_actions : int
    indptr : ndarray of int64, shape (S * A + 1,)
        Row ``s * A + a`` spans ``indptr[row]:indptr[row + 1]``.
    next_state : ndarray of int64, shape (nnz,)
    cumprob : ndarray of float, shape (nnz,)
        Cumulative probability within each row (the last entry is 1).
    reward : ndarray of float, shape (nnz,)
    terminal : ndarray of bool, shape (S,)
    """

    n_states: int
    n_actions: int
    indptr: np.ndarray
    next_state: np.ndarray
    cumprob: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray

    @classmethod
    def from_mdp(cls, mdp: TabularMDP) -> "TransitionTable":
        P = mdp.transitions
        indptr = np.asarray(P.indptr, dtype=np.int64)
        data = np.asarray(P.data, dtype=float)
        cum = np.cumsum(data)
        # Per-row cumulative sums: subtract the running total before each row.
        starts = np.repeat(np.concatenate([[0.0], cum])[indptr[:-1]], np.diff(indptr))
        cum = cum - starts
        last = indptr[1:] - 1
        cum[last[np.diff(indptr) > 0]] = 1.0  # exact 1 so a draw u < 1 always lands in the row
        return cls(
            n_states=mdp.n_states,
            n_actions=mdp.n_actions,
            indptr=indptr,
            next_state=np.asarray(P.indices, dtype=np.int64),
            cumprob=cum,
            reward=np.asarray(mdp.rewards, dtype=float),
            terminal=np.asarray(mdp.terminal, dtype=bool).copy(),
        )

    def sample(self, s: int, a: int, u: float) -> tuple[int, float]:
        """Successor and reward of ``(s, a)`` for a uniform draw ``u`` in [0, 1)."""
        row = s * self.n_actions + a
        lo, hi = self.indptr[row], self.indptr[row + 1]
        if hi - lo == 1:
            k = lo
        else:
            k = lo + int(np.searchsorted(self.cumprob[lo:hi], u, side="right"))
            k = min(k, hi - 1)
        return int(self.next_state[k]), float(self.reward[k])

    def successors(self, s: int, a: int) -> np.ndarray:
        """All possible successors of ``(s, a)``."""
        row = s * self.n_actions + a
        return self.next_state[self.indptr[row] : self.indptr[row + 1]]


class TabularEnv(gym.Env):
    """A Gymnasium env that samples a :class:`TabularMDP` (base of Waypoint-v0 and Lattice-v0).

    Observations are state indices (``Discrete(S)``, the MDP's own order,
    terminal states included); actions are the MDP's action indices.  An
    episode ends (``terminated``) on entering a terminal state and is cut
    (``truncated``) after ``max_steps`` steps.  ``info["is_success"]`` is
    true when the episode terminated in one of the ``success`` states.

    Parameters
    ----------
    mdp : TabularMDP
    points : ndarray of int, shape (K, 2)
        Lattice point ``(r, c)`` of the first ``K`` states (for rendering);
        states beyond ``K`` (such as ``"off"``) are drawn without the robot.
    n : int
        Coils per side (for rendering).
    start : int, "random"
        Start state index, or a uniform draw over non-terminal states.
    success : sequence of int
        State indices that count as reaching the goal.
    max_steps : int
        Step limit of an episode.
    render_mode : {"rgb_array", None}
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(self, mdp: TabularMDP, points, n: int, *, start, success, max_steps: int, render_mode=None):
        if render_mode not in (None, "rgb_array"):
            raise BadInput(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        if not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise BadInput(f"max_steps must be a positive integer, got {max_steps!r}")
        self.mdp = mdp
        self.table = TransitionTable.from_mdp(mdp)
        self.points = np.asarray(points, dtype=np.int64)
        self.n = int(n)
        self.success = frozenset(int(s) for s in success)
        self.max_steps = int(max_steps)
        self.render_mode = render_mode
        self.observation_space = spaces.Discrete(mdp.n_states)
        self.action_space = spaces.Discrete(mdp.n_actions)
        self._starts = np.flatnonzero(~self.table.terminal)
        if isinstance(start, str) and start == "random":
            self._start = None
        else:
            s0 = int(start)
            if not 0 <= s0 < mdp.n_states or self.table.terminal[s0]:
                raise BadInput(f"start must be a non-terminal state index in 0..{mdp.n_states - 1} or 'random', got {start!r}")
            self._start = s0
        self._renderer = None
        self.s = int(self._starts[0])
        self.t = 0

    def _obs(self):
        return self.s

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.s = int(self._start if self._start is not None else self.np_random.choice(self._starts))
        self.t = 0
        return self._obs(), {}

    def step(self, action):
        if not self.action_space.contains(action):
            raise BadInput(f"action must be an integer in 0..{self.action_space.n - 1}, got {action!r}")
        s2, r = self.table.sample(self.s, int(action), float(self.np_random.random()))
        self.s = s2
        self.t += 1
        terminated = bool(self.table.terminal[s2])
        truncated = not terminated and self.t >= self.max_steps
        info = {"is_success": terminated and s2 in self.success}
        return self._obs(), r, terminated, truncated, info

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        from coilbot.envs.rendering import BoardRenderer

        if self._renderer is None:
            self._renderer = BoardRenderer(self.n)
        goal = None
        if self.success:
            g = min(self.success)
            goal = self.points[g] if g < len(self.points) else None
        if self.s < len(self.points):
            return self._renderer.frame(tuple(self.points[self.s]), goal)
        # Off the board: the empty board with the goal only.
        img = self._renderer.background.copy()
        if goal is not None:
            img[self._renderer.sprite_box(*goal)] = np.asarray(COLOURS["goal"], dtype=np.uint8)
        return img
