"""``coilbot/Pixels-v0``: the paper's pixel simulator (section V.C)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coilbot.envs.discrete import TransitionTable
from coilbot.envs.rendering import BoardRenderer
from coilbot.errors import BadInput
from coilbot.layout import LATTICE_ACTIONS, STEPS, Lattice
from coilbot.mdp.builders import PAPER_SLIP, lattice_mdp


def motion_table(n: int, case: str = "deterministic", slip=PAPER_SLIP) -> TransitionTable:
    """Goal-independent motion of the whole lattice: successors of every point and action.

    :func:`~coilbot.mdp.builders.lattice_mdp` makes its goal absorbing, so the
    goal's own rows carry no motion.  Two MDPs with different goals are
    merged: every row comes from the first, except the first goal's rows,
    which come from the second.  Rewards of the table are not used (the env
    scores against its current goal); ``"off"`` (index ``size**2``) stays
    absorbing.
    """
    lat = Lattice(n)
    g_a, g_b = (0, 0), (lat.size - 1, lat.size - 1)
    a = TransitionTable.from_mdp(lattice_mdp(n, case, goal=g_a, slip=slip))
    b = TransitionTable.from_mdp(lattice_mdp(n, case, goal=g_b, slip=slip))
    A = a.n_actions
    ka = lat.point_index(*g_a)
    rows = range(a.n_states * A)
    src = [b if row // A == ka else a for row in rows]
    nxt, cum, indptr = [], [], [0]
    for row, t in zip(rows, src):
        lo, hi = t.indptr[row], t.indptr[row + 1]
        nxt.append(t.next_state[lo:hi])
        cum.append(t.cumprob[lo:hi])
        indptr.append(indptr[-1] + hi - lo)
    terminal = np.zeros(a.n_states, dtype=bool)
    terminal[-1] = True
    next_state = np.concatenate(nxt)
    return TransitionTable(
        n_states=a.n_states,
        n_actions=A,
        indptr=np.asarray(indptr, dtype=np.int64),
        next_state=next_state,
        cumprob=np.concatenate(cum),
        reward=np.zeros(len(next_state)),
        terminal=terminal,
    )


class PixelsEnv(gym.Env):
    """Steer the robot to the goal, seeing only an image of the board.

    Description
        The paper's pixel simulator.  The hidden state is the robot's point
        on the ``(2n+1)``×``(2n+1)`` lattice (23×23 = 529 for the 11×11
        board) moving as in :func:`coilbot.mdp.builders.lattice_mdp`; the
        agent sees a top-down frame of the board: the coils (those holding
        the robot at its point shaded as energised), the robot (white) and
        the goal marked in green.  The goal is fixed (default the centre of
        coil (1, 1)) or drawn afresh each episode; starts are random or fixed.

    Action Space
        ``Discrete(9)``: ``LATTICE_ACTIONS`` = N, NE, E, SE, S, SW, W, NW, STAY.

    Observation Space
        ``Box(0, 255, (pixels, pixels, C * frame_stack), uint8)`` with
        ``C = 3`` (RGB) or 1 (``grayscale=True``); stacked frames are
        concatenated along the channel axis, oldest first.

    Rewards
        +1 on entering the goal, −1 on leaving the board, −0.01 per other
        step: the paper's case 1 (+500 / −500 / −5) divided by 500, which
        leaves every policy's ranking unchanged.  All three are arguments.

    Episode End
        Terminated on reaching the goal (``info["is_success"]`` true) or on
        leaving the board; truncated after ``max_steps`` steps (default 100,
        over four times the longest shortest path on the 11×11 board).

    Parameters
    ----------
    n : int
        Coils per side.
    case : {"deterministic", "stochastic"}
    step_reward, goal_reward, edge_reward : float
    slip : (float, float, float)
    goal : (int, int), "r,c" or "random"
        Goal lattice point, or ``"random"`` for a uniform draw each episode.
    start : (int, int), "r,c" or "random"
        Start point, or ``"random"``: uniform over the points other than the goal.
    max_steps : int
    pixels : int
        Image side (112 as in the paper).
    grayscale : bool
    frame_stack : int
    render_mode : {"rgb_array", None}
        ``render()`` returns the latest frame, the same image as the observation
        (a grayscale frame repeated over three channels).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        n: int = 11,
        case: str = "deterministic",
        *,
        step_reward: float = -0.01,
        goal_reward: float = 1.0,
        edge_reward: float = -1.0,
        slip=PAPER_SLIP,
        goal=(1, 1),
        start="random",
        max_steps: int = 100,
        pixels: int = 112,
        grayscale: bool = False,
        frame_stack: int = 1,
        render_mode=None,
    ):
        if render_mode not in (None, "rgb_array"):
            raise BadInput(f"render_mode must be 'rgb_array' or None, got {render_mode!r}")
        if not isinstance(max_steps, (int, np.integer)) or max_steps < 1:
            raise BadInput(f"max_steps must be a positive integer, got {max_steps!r}")
        if not isinstance(frame_stack, (int, np.integer)) or frame_stack < 1:
            raise BadInput(f"frame_stack must be a positive integer, got {frame_stack!r}")
        self.lattice = Lattice(n)
        self.n = int(n)
        self.table = motion_table(n, case, slip)
        self.rewards = (float(step_reward), float(goal_reward), float(edge_reward))
        self.random_goal = isinstance(goal, str) and goal == "random"
        self._goal = None if self.random_goal else self.lattice.point_index(*self.lattice.parse_point(goal, "goal"))
        self.random_start = isinstance(start, str) and start == "random"
        self._start = None if self.random_start else self.lattice.point_index(*self.lattice.parse_point(start, "start"))
        if self._start is not None and self._start == self._goal:
            raise BadInput("start and goal are the same lattice point; choose another start or start='random'")
        self.max_steps = int(max_steps)
        self.renderer = BoardRenderer(n, pixels=pixels, grayscale=grayscale)
        self.frame_stack = int(frame_stack)
        H, W, C = self.renderer.shape
        self.observation_space = spaces.Box(0, 255, (H, W, C * self.frame_stack), dtype=np.uint8)
        self.action_space = spaces.Discrete(self.table.n_actions)
        self.render_mode = render_mode
        self.off = self.lattice.n_points
        self.s = 0
        self.goal = self._goal if self._goal is not None else 0
        self.t = 0
        self._frames: list[np.ndarray] = []

    # -- observation ---------------------------------------------------------

    def frame_of(self, s: int, goal: int) -> np.ndarray:
        """The frame of hidden state ``s`` (lattice index, or ``size**2`` = off) with goal ``goal``."""
        g = divmod(int(goal), self.lattice.size)
        if s == self.off:
            img = self.renderer.background.copy()
            img[self.renderer.sprite_box(*g)] = self.renderer._palette["goal"]
            return img
        return self.renderer.frame(divmod(int(s), self.lattice.size), g)

    def outcome(self, s2: int, goal: int) -> tuple[float, bool, bool]:
        """``(reward, terminated, success)`` of arriving at ``s2`` when the goal is ``goal``."""
        step_r, goal_r, edge_r = self.rewards
        if s2 == goal:
            return goal_r, True, True
        if s2 == self.off:
            return edge_r, True, False
        return step_r, False, False

    def _frame(self) -> np.ndarray:
        return self.frame_of(self.s, self.goal)

    def _obs(self) -> np.ndarray:
        if self.frame_stack == 1:
            return self._frames[-1]
        return np.concatenate(self._frames, axis=-1)

    # -- API --------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        P = self.lattice.n_points
        rng = self.np_random
        self.goal = int(rng.integers(P)) if self.random_goal else self._goal
        if self.random_start:
            s = int(rng.integers(P - 1))
            self.s = s + (s >= self.goal)  # uniform over the points other than the goal
        else:
            self.s = self._start
            if self.s == self.goal:
                self.s = int((self.goal + 1) % P)
        self.t = 0
        frame = self._frame()
        self._frames = [frame] * self.frame_stack
        return self._obs(), {"state": self.s, "goal": self.goal}

    def step(self, action):
        if not self.action_space.contains(action):
            raise BadInput(f"action must be an integer in 0..{self.action_space.n - 1}, got {action!r}")
        s2, _ = self.table.sample(self.s, int(action), float(self.np_random.random()))
        self.s = s2
        self.t += 1
        reward, terminated, success = self.outcome(s2, self.goal)
        truncated = not terminated and self.t >= self.max_steps
        frame = self._frame()
        if self.frame_stack == 1:
            self._frames[0] = frame
        else:
            self._frames = self._frames[1:] + [frame]
        return self._obs(), reward, terminated, truncated, {"is_success": bool(success), "state": s2, "goal": self.goal}

    def symmetries(self) -> list[tuple[int, bool, np.ndarray]]:
        """Board symmetries that leave the task unchanged, for data augmentation.

        Each entry ``(k, flip, perm)`` maps a frame to
        ``rot90(frame[:, ::-1] if flip else frame, k)`` (rows/columns axes)
        and action ``a`` to ``perm[a]``.  The frames are exactly symmetric
        (tested), the dynamics too; a fixed goal keeps only the symmetries
        that fix it (for (1, 1): the identity and the transpose), a random
        goal all eight of the square's.
        """
        L = self.lattice.size

        def move(r, c, k, flip):
            if flip:
                c = L - 1 - c
            for _ in range(k):
                r, c = L - 1 - c, r
            return r, c

        steps = [STEPS[a] for a in LATTICE_ACTIONS]
        out = []
        for k in range(4):
            for flip in (False, True):
                if not self.random_goal and move(*divmod(self._goal, L), k, flip) != divmod(self._goal, L):
                    continue
                perm = []
                for dr, dc in steps:
                    # Transform a step as the difference of two transformed points.
                    r0, c0 = move(L // 2, L // 2, k, flip)
                    r1, c1 = move(L // 2 + dr, L // 2 + dc, k, flip)
                    perm.append(steps.index((r1 - r0, c1 - c0)))
                out.append((k, flip, np.array(perm, dtype=np.int64)))
        return out

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        frame = self._frames[-1] if self._frames else self._frame()
        # rgb_array is (H, W, 3): a grayscale frame is repeated over the three channels.
        return np.repeat(frame, 3, axis=-1) if frame.shape[-1] == 1 else frame.copy()
