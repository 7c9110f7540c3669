"""Experience replay: a NumPy ring buffer and n-step return accumulation.

Observations are stored raw (uint8 frames stay uint8: 37.6 kB per 112×112×3
frame), so the buffer's memory is ``2 * capacity * frame bytes``; scaling
happens inside the network.  n-step returns are folded in at insertion time
(:class:`NStep`), so the buffer holds ``(o_tm1, a_tm1, G, o_t, done,
discount)`` with ``discount = gamma**k`` for the ``k`` rewards summed, and
the learner's target is ``G + discount * (1 - done) * Q(o_t, ·)``.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput


class ReplayBuffer:
    """Fixed-capacity ring buffer of transitions.

    Parameters
    ----------
    capacity : int
    obs_shape : tuple of int
    obs_dtype : numpy dtype
    """

    def __init__(self, capacity: int, obs_shape: tuple[int, ...], obs_dtype):
        self.capacity = _checks.positive_int(capacity, "replay capacity")
        self.obs = np.zeros((self.capacity, *obs_shape), dtype=obs_dtype)
        self.next_obs = np.zeros((self.capacity, *obs_shape), dtype=obs_dtype)
        self.action = np.zeros(self.capacity, dtype=np.int64)
        self.reward = np.zeros(self.capacity, dtype=np.float32)
        self.done = np.zeros(self.capacity, dtype=np.float32)
        self.discount = np.zeros(self.capacity, dtype=np.float32)
        self.pos = 0
        self.size = 0

    def __len__(self) -> int:
        return self.size

    def add(self, obs, action: int, reward: float, next_obs, done: bool, discount: float) -> None:
        """Store one (possibly n-step) transition, overwriting the oldest when full."""
        i = self.pos
        self.obs[i] = obs
        self.next_obs[i] = next_obs
        self.action[i] = action
        self.reward[i] = reward
        self.done[i] = float(done)
        self.discount[i] = discount
        self.pos = (i + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """A uniform minibatch (with replacement) as a dict of arrays."""
        if self.size == 0:
            raise BadInput("cannot sample from an empty replay buffer; add transitions first")
        idx = rng.integers(0, self.size, size=batch_size)
        return {
            "obs": self.obs[idx],
            "action": self.action[idx],
            "reward": self.reward[idx],
            "next_obs": self.next_obs[idx],
            "done": self.done[idx],
            "discount": self.discount[idx],
        }


class NStep:
    """Turns 1-step transitions into n-step ones, episode by episode.

    ``push`` takes ``(o_tm1, a_tm1, r_t, o_t, terminated, truncated)`` and
    returns the n-step transitions that are complete:
    ``(o, a, G, o_next, done, discount)`` with
    ``G = sum_k gamma**k r_{t+k}``.  At an episode's end every pending
    transition is flushed with the final observation; ``done`` is the
    termination flag (a truncated episode still bootstraps from its last
    observation).
    """

    def __init__(self, n: int, gamma: float):
        self.n = _checks.positive_int(n, "n-step length")
        self.gamma = _checks.in_range(gamma, "discount gamma", 0.0, 1.0)
        self.queue: deque = deque()

    def _emit(self, o_next, done: bool):
        G, disc = 0.0, 1.0
        for _, _, r in self.queue:
            G += disc * r
            disc *= self.gamma
        o, a, _ = self.queue[0]
        return (o, a, G, o_next, done, disc)

    def push(self, o_tm1, a_tm1: int, r_t: float, o_t, terminated: bool, truncated: bool) -> list[tuple]:
        """Add one transition; return the n-step transitions it completes (all of them at an episode end)."""
        self.queue.append((o_tm1, int(a_tm1), float(r_t)))
        out = []
        if terminated or truncated:
            while self.queue:
                out.append(self._emit(o_t, terminated))
                self.queue.popleft()
        elif len(self.queue) == self.n:
            out.append(self._emit(o_t, False))
            self.queue.popleft()
        return out

    def clear(self) -> None:
        """Drop the pending transitions (a new episode starts)."""
        self.queue.clear()


class HindsightEpisodes:
    """Hidden-state trajectories for hindsight goal relabelling (HER, "future" strategy).

    Andrychowicz et al. 2017: a transition ``(s, a, s')`` of an episode that
    missed its goal is also a transition towards any state the robot
    reached later in that episode.  Storing the episodes' hidden states (not
    frames) lets the learner re-render a transition for such a goal and score
    it with the env's own reward rule; the task and its rewards are unchanged.

    Parameters
    ----------
    capacity : int
        Most transitions kept (oldest episodes dropped first).
    """

    def __init__(self, capacity: int):
        self.capacity = _checks.positive_int(capacity, "hindsight capacity")
        self.episodes: deque = deque()
        self.size = 0

    def add(self, states, actions) -> None:
        """One episode: states ``s_0..s_T`` (T + 1) and actions ``a_0..a_{T-1}``."""
        states = np.asarray(states, dtype=np.int64)
        actions = np.asarray(actions, dtype=np.int64)
        if len(states) != len(actions) + 1:
            raise BadInput(f"an episode needs one more state than actions, got {len(states)} and {len(actions)}")
        if len(actions) == 0:
            return
        self.episodes.append((states, actions))
        self.size += len(actions)
        while self.size > self.capacity and len(self.episodes) > 1:
            self.size -= len(self.episodes.popleft()[1])

    def sample(self, k: int, rng: np.random.Generator, off: int) -> list[tuple[int, int, int, int]]:
        """``k`` relabelled transitions ``(s_tm1, a_tm1, s_t, goal)``.

        The goal is the state reached at a uniformly drawn later step of the
        same episode (the last on-board state when that step left the board);
        draws whose goal is the transition's own start are redrawn.
        """
        if not self.episodes:
            return []
        lengths = np.array([len(a) for _, a in self.episodes])
        cum = np.cumsum(lengths)
        out: list[tuple[int, int, int, int]] = []
        for _ in range(50 * k):
            if len(out) == k:
                break
            e = int(np.searchsorted(cum, rng.integers(cum[-1]), side="right"))
            states, actions = self.episodes[e]
            T = len(actions)
            t = int(rng.integers(T))
            f = int(rng.integers(t, T))
            goal = int(states[f + 1])
            if goal == off:
                goal = int(states[f])
            if goal == off or goal == states[t]:
                continue
            out.append((int(states[t]), int(actions[t]), int(states[t + 1]), goal))
        return out
