"""``coilbot/Pixels-v0``: the paper's pixel simulator (section V.C)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coilbot import _checks
from coilbot.envs import board_info
from coilbot.envs.discrete import sample_move
from coilbot.envs.rendering import RENDER_MODES, BoardRenderer, HumanWindow, check_render_mode, render_or_show
from coilbot.errors import BadInput
from coilbot.layout import LATTICE_ACTIONS, STEPS
from coilbot.mdp.builders import motion_mdp
from coilbot.mdp.task import PAPER_SLIP, RANDOM, BoardTask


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
        ``info`` has the keys of :data:`coilbot.envs.INFO_KEYS`; the hidden
        state is ``env.s`` (row-major lattice index, ``size**2`` off the
        board) and the goal ``env.goal``.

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
    max_steps : int or None
        Episode limit (None: none of its own, as ``gymnasium.make`` builds it).
    pixels : int
        Image side (112 as in the paper).
    grayscale : bool
    frame_stack : int
    render_mode : {"rgb_array", "human", None}
        ``render()`` returns the latest frame, the same image as the observation
        (a grayscale frame repeated over three channels); ``"human"`` shows it.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 4}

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
        max_steps: int | None = 100,
        pixels: int = 112,
        grayscale: bool = False,
        frame_stack: int = 1,
        render_mode=None,
    ):
        self.render_mode = check_render_mode(render_mode)
        self._window = HumanWindow(self.metadata["render_fps"]) if render_mode == "human" else None
        self.max_steps = None if max_steps is None else _checks.positive_int(max_steps, "max_steps")
        self.frame_stack = _checks.positive_int(frame_stack, "frame_stack")
        self.task = BoardTask(n, case, "lattice", step_reward=step_reward, goal_reward=goal_reward,
                              edge_reward=edge_reward, slip=slip, goal=goal, start=start)
        self.lattice = self.task.lattice
        if self.lattice.rows != self.lattice.cols:  # the observation is a square image of the board
            raise BadInput(f"Pixels-v0 draws square boards only, this one is {self.lattice.dims}; "
                           "use Lattice-v0 or Physics-v0")
        self.n = self.task.n
        self.motion = motion_mdp(self.task)
        self.rewards = (self.task.step_reward, self.task.goal_reward, self.task.edge_reward)
        self.random_goal = self.task.goal == RANDOM
        self._goal = self.task.goal_index
        self.random_start = self.task.start == RANDOM
        self._start = self.task.start_index
        self.renderer = BoardRenderer(self.n, pixels=pixels, grayscale=grayscale)
        H, W, C = self.renderer.shape
        self.observation_space = spaces.Box(0, 255, (H, W, C * self.frame_stack), dtype=np.uint8)
        self.action_space = spaces.Discrete(self.motion.n_actions)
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

    def _info(self, success: bool = False) -> dict:
        size = self.lattice.size
        point = None if self.s == self.off else divmod(self.s, size)
        return board_info(self.lattice, point, divmod(self.goal, size), success)

    def _obs(self) -> np.ndarray:
        if self.frame_stack == 1:
            return self._frames[-1]
        return np.concatenate(self._frames, axis=-1)

    # -- API --------------------------------------------------------------------

    def reset(self, *, seed=None, options=None):
        """Gymnasium ``reset``: a start (and, with random goals, a goal) and the first stacked frames."""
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
        if self.render_mode == "human":
            self.render()
        return self._obs(), self._info()

    def step(self, action):
        """Gymnasium ``step``: sample the move and render the next frame."""
        s2, _ = sample_move(self, self.motion, action)
        self.s = s2
        self.t += 1
        reward, terminated, success = self.outcome(s2, self.goal)
        truncated = not terminated and self.max_steps is not None and self.t >= self.max_steps
        frame = self._frame()
        if self.frame_stack == 1:
            self._frames[0] = frame
        else:
            self._frames = self._frames[1:] + [frame]
        if self.render_mode == "human":
            self.render()
        return self._obs(), reward, terminated, truncated, self._info(success)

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
        """Gymnasium ``render``: an RGB frame, or a window in ``human`` mode."""
        return render_or_show(self.render_mode, self._window, self._rgb_frame)

    def _rgb_frame(self) -> np.ndarray:
        frame = self._frames[-1] if self._frames else self._frame()
        # rgb_array is (H, W, 3): a grayscale frame is repeated over the three channels.
        return np.repeat(frame, 3, axis=-1) if frame.shape[-1] == 1 else frame.copy()

    def close(self):
        """Close the ``human`` render window, if one is open."""
        if self._window is not None:
            self._window.close()
