"""``coilbot/Lattice-v0``: the whole-lattice MDP (9 actions) as a Gymnasium env."""

from __future__ import annotations

from coilbot.envs.discrete import TabularEnv
from coilbot.mdp.task import PAPER_SLIP, BoardTask


class LatticeEnv(TabularEnv):
    """Move the robot over every lattice point (centres, corners, edge midpoints) to the goal.

    Description
        The hidden state of the paper's pixel simulator: the robot on one of
        the ``(2n+1)**2`` lattice points of an ``n``×``n`` coil board (529
        for n = 11), the dynamics of
        :func:`coilbot.mdp.builders.lattice_mdp` (deterministic, or the slip
        model with the two compass directions 45° either side).

    Action Space
        ``Discrete(9)``: ``LATTICE_ACTIONS`` = N, NE, E, SE, S, SW, W, NW, STAY.

    Observation Space
        ``Discrete(size**2 + 1)``: the row-major point index ``r * size + c``,
        and ``size**2`` for "off the board".

    Rewards
        The paper's case-1 ratio scaled to a unit goal reward: +1 on entering
        the goal, −1 on leaving the board, −0.01 per other step (all
        constructor arguments).

    Episode End
        Terminated on reaching the goal (``info["is_success"]``) or leaving
        the board; truncated after ``max_steps`` steps.

    Parameters
    ----------
    n : int
    case : {"deterministic", "stochastic"}
    step_reward, goal_reward, edge_reward : float
    slip : (float, float, float)
    goal : (int, int) or "r,c", optional
        Default the centre of coil (1, 1), lattice (1, 1).
    start : (int, int), "r,c" or "random"
        Default ``"random"`` (uniform over non-terminal points).
    max_steps : int or None
        Episode limit (None: none of its own, as ``gymnasium.make`` builds it;
        its ``TimeLimit`` then cuts at the spec's ``max_episode_steps``).
    render_mode : {"rgb_array", "human", None}
    """

    def __init__(
        self,
        n: int = 11,
        case: str = "deterministic",
        *,
        step_reward: float = -0.01,
        goal_reward: float = 1.0,
        edge_reward: float = -1.0,
        slip=PAPER_SLIP,
        goal=None,
        start="random",
        max_steps: int | None = 100,
        render_mode=None,
    ):
        task = BoardTask(n, case, "lattice", step_reward=step_reward, goal_reward=goal_reward,
                         edge_reward=edge_reward, slip=slip, goal=goal, start=start)
        self._init_task(task, max_steps, render_mode)
