"""``coilbot/Waypoint-v0``: the paper's waypoint MDP as a Gymnasium env."""

from __future__ import annotations

from coilbot.envs.discrete import TabularEnv
from coilbot.mdp.task import PAPER_SLIP, BoardTask


class WaypointEnv(TabularEnv):
    """Move the robot between coil centres and corners to the goal waypoint.

    Description
        The robot sits on a waypoint (a coil centre or a coil corner) of an
        ``n``×``n`` coil board.  Each action energises the coils for one
        diagonal lattice step (centre ↔ corner) or holds the robot.  The
        dynamics are the paper's waypoint MDP
        (:func:`coilbot.mdp.builders.waypoint_mdp`): deterministic moves or
        the slip model (intended 0.8, no motion 0.1, each neighbouring
        diagonal 0.05).

    Action Space
        ``Discrete(5)``: ``WAYPOINT_ACTIONS`` = NE, SE, SW, NW, STAY.

    Observation Space
        ``Discrete(W + 1)``: the waypoint index (paper state number − 1,
        ``W = (n+1)**2 + n**2``), and ``W`` for "off the board".  A
        Discrete space starts at 0 (Stable-Baselines3 supports no other
        start); ``info["waypoint"]`` gives the 1-based paper number.

    Rewards
        ``goal_reward`` (+500) on entering the goal, ``edge_reward`` (−500)
        on leaving the board, ``step_reward`` (−5, case 1; −15, case 2) for
        every other step.

    Episode End
        Terminated on reaching the goal (``info["is_success"]``) or leaving
        the board; truncated after ``max_steps`` steps.

    Parameters
    ----------
    n : int
        Coils per side (11 for the paper, 4 for the small cases).
    case : {"deterministic", "stochastic"}
    step_reward, goal_reward, edge_reward : float
    slip : (float, float, float)
        Slip model of the stochastic case.
    goal : int or (int, int), optional
        Paper state number or lattice point; default the centre of coil (1, 1).
    start : int, (int, int) or "random"
        Start as a paper state number, a lattice point, or a uniform draw over
        non-terminal waypoints; default the centre of coil (n, n).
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
        step_reward: float = -5.0,
        goal_reward: float = 500.0,
        edge_reward: float = -500.0,
        slip=PAPER_SLIP,
        goal=None,
        start=None,
        max_steps: int | None = 200,
        render_mode=None,
    ):
        task = BoardTask(n, case, "waypoint", step_reward=step_reward, goal_reward=goal_reward,
                         edge_reward=edge_reward, slip=slip, goal=goal, start=start)
        self._init_task(task, max_steps, render_mode)
