"""``coilbot/Physics-v0``: the robot's continuous position under the physics model."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coilbot import _checks
from coilbot.envs.discrete import square_render
from coilbot.envs.rendering import BoardRenderer
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray, as_lattice
from coilbot.mdp.task import RANDOM, BoardTask


class PhysicsEnv(gym.Env):
    """Drive the disc magnet to the goal with coil currents, in the overdamped physics model.

    Description
        The robot is a disc magnet in oil over a coil board (``n``×``n``, or
        a board file's ``sim``),
        simulated by :class:`coilbot.physics.simulator.Simulator` (field
        tables, overdamped motion, lift and tipping checks).  The state is
        its continuous position.  Two action modes:

        * ``"patterns"``: one of the waypoint moves; the env runs the
          actuation pattern (:func:`coilbot.actuation.pattern_for_move`) for
          that move from the waypoint nearest to the robot — the physical
          counterpart of Waypoint-v0;
        * ``"currents"``: a current level in [-1, 1] (times the driver's
          ``max_current``, positive attracts) for every coil, held for
          ``dt_action`` seconds.

        With ``noise=True`` each step draws the simulator's nominal
        disturbances (start offset, per-coil current and moment spread).

    Action Space
        ``"patterns"``: ``Discrete(5)``, ``WAYPOINT_ACTIONS`` = NE, SE, SW, NW, STAY.
        ``"currents"``: ``Box(-1, 1, (rows * cols,), float32)``, coils row-major
        from coil (1, 1).

    Observation Space
        ``Box(-h, h, (4,), float32)``: robot ``(x, y)`` and goal ``(x, y)``
        in millimetres (board centre origin, y up), ``h`` half the board
        side plus one pitch.

    Rewards
        ``goal_reward`` (+1) on ending a step within ``goal_radius`` of the
        goal, ``edge_reward`` (−1) when the robot leaves the board (or a
        pattern move would drive it off the lattice), ``step_reward``
        (−0.01) otherwise: the lattice tasks' scaled case-1 rewards.

    Episode End
        Terminated at the goal (``info["is_success"]``) or off the board;
        truncated after ``max_steps`` steps.

    Parameters
    ----------
    n : int, Lattice or CoilArray
        The board: coils per side of a square one, or any board.
    actions : {"patterns", "currents"}
    goal : (int, int) or "r,c"
        Goal lattice point (default the centre of coil (1, 1)).
    start : (int, int), "r,c" or "random"
        Start lattice point (default the centre of coil (n, n)) or a uniform
        draw over waypoints other than the goal.
    step_reward, goal_reward, edge_reward : float
    goal_radius : float
        Success radius, m (0.5 mm, the actuation module's move tolerance).
    dt_action : float
        Duration of one ``"currents"`` action, s.
    noise : bool
    max_steps : int
    render_mode : {"rgb_array", None}
        Square boards only.
    sim : Simulator, optional
        The physics (a board file's: coils, magnet, drag); its board must be
        ``n``'s.  Default: the default simulator of ``n``.
    params : PatternParams, optional
        The patterns' numbers (a board file's ``board.params()``); default
        :func:`coilbot.actuation.params_for` the simulator.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 4}

    def __init__(
        self,
        n: int = 4,
        actions: str = "patterns",
        *,
        goal=(1, 1),
        start=None,
        step_reward: float = -0.01,
        goal_reward: float = 1.0,
        edge_reward: float = -1.0,
        goal_radius: float = 0.5e-3,
        dt_action: float = 0.25,
        noise: bool = True,
        max_steps: int = 50,
        render_mode=None,
        sim=None,
        params=None,
    ):
        from coilbot.actuation import coil_array, params_for
        from coilbot.physics.simulator import NO_NOISE, NOMINAL_NOISE, Simulator

        self.mode = _checks.choice(actions, "actions", ("patterns", "currents"))
        self.render_mode = _checks.choice(render_mode, "render_mode", self.metadata["render_modes"] + [None])
        self.max_steps = _checks.positive_int(max_steps, "max_steps")
        self.dt_action = _checks.positive_float(dt_action, "dt_action", unit="s")
        self.goal_radius = _checks.positive_float(goal_radius, "goal_radius", unit="m")
        self.task = BoardTask(n, states="lattice", step_reward=step_reward, goal_reward=goal_reward,
                              edge_reward=edge_reward, goal=goal, start=start)
        if self.task.goal == RANDOM:
            raise BadInput("Physics-v0 needs a fixed goal lattice point, got 'random'")
        self.lattice = as_lattice(n)
        square_render(self, self.lattice, render_mode)
        self.sim = Simulator(coil_array(n if isinstance(n, CoilArray) else self.lattice)) if sim is None else sim
        if self.sim.coils.lattice != self.lattice:
            raise BadInput(f"the simulator's board {self.sim.coils.lattice.dims} is not the env's {self.lattice.dims}")
        self.board = self.sim.coils
        self.params = params_for(self.sim) if params is None else params
        self.shape = (self.lattice.rows, self.lattice.cols)
        self.noise = NOMINAL_NOISE if noise else NO_NOISE
        self.goal_rc = self.task.goal
        self.goal_xy = self.lattice.position(*self.goal_rc)
        self.random_start = self.task.start == RANDOM
        self._start_rc = None if self.random_start else self.task.start
        if self._start_rc is not None and not self.lattice.is_waypoint(*self._start_rc):
            raise BadInput(f"start must be a waypoint (coil centre or corner), got {self._start_rc}")
        self.rewards = (self.task.step_reward, self.task.goal_reward, self.task.edge_reward)
        h = 1e3 * (float(np.max(self.board.half_extent)) + self.board.pitch)
        self.observation_space = spaces.Box(-h, h, (4,), dtype=np.float32)
        if actions == "patterns":
            self.action_space = spaces.Discrete(len(WAYPOINT_ACTIONS))
        else:
            self.action_space = spaces.Box(-1.0, 1.0, (self.board.n_coils,), dtype=np.float32)
        self._renderer = None
        self.xy = self.lattice.position(*self.lattice.coil_centre(*self.shape))
        self.t = 0
        self.last_levels = np.zeros(self.shape)

    def _obs(self) -> np.ndarray:
        h = self.observation_space.high[0]
        return np.clip(1e3 * np.concatenate([self.xy, self.goal_xy]), -h, h).astype(np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if self.random_start:
            wps = [tuple(p) for p in self.lattice.waypoints.tolist() if tuple(p) != self.goal_rc]
            rc = wps[int(self.np_random.integers(len(wps)))]
        else:
            rc = self._start_rc
        self.xy = self.lattice.position(*rc)
        self.t = 0
        self.last_levels = np.zeros(self.shape)
        return self._obs(), {"lattice": rc}

    def _run(self, coil_xy, currents, durations):
        roll = self.sim.run(self.xy, coil_xy, currents, durations, rollouts=1, noise=self.noise, seed=self.np_random)
        return roll.final[0], bool(roll.lost[0])

    def step(self, action):
        from coilbot.actuation import pattern_for_move

        if not self.action_space.contains(action if self.mode == "patterns" else np.asarray(action, np.float32)):
            raise BadInput(f"action must lie in {self.action_space}, got {action!r}")
        step_r, goal_r, edge_r = self.rewards
        lost = False
        if self.mode == "patterns":
            name = WAYPOINT_ACTIONS[int(action)]
            here = self.lattice.nearest_waypoint(self.xy)
            target = self.lattice.step(*here, name)
            if not self.lattice.contains(*target):
                lost = True  # no coil can make that move: the robot is driven off the edge
            else:
                pat = pattern_for_move(self.board, here, name, params=self.params,
                                       polarity=self.sim.robot.polarity)
                self.xy, lost = self._run(pat.coil_xy(self.board), pat.currents, pat.durations)
                self.last_levels = pat.as_grid(*self.shape)[-1] / self.board.max_current
        else:
            levels = np.clip(np.asarray(action, dtype=float), -1.0, 1.0)
            self.last_levels = levels.reshape(self.shape)
            self.xy, lost = self._run(self.board.coil_centres, levels[None, :] * self.board.max_current, [self.dt_action])
        self.t += 1
        success = not lost and float(np.linalg.norm(self.xy - self.goal_xy)) <= self.goal_radius
        reward = goal_r if success else edge_r if lost else step_r
        terminated = bool(success or lost)
        truncated = not terminated and self.t >= self.max_steps
        return self._obs(), reward, terminated, truncated, {"is_success": bool(success), "position": self.xy.copy()}

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self._renderer is None:
            self._renderer = BoardRenderer(self.lattice.n)
        rc = self.lattice.lattice_coords(self.xy)
        rc = np.clip(rc, 0, self.lattice.size - 1)
        return self._renderer.frame((float(rc[0]), float(rc[1])), self.goal_rc, coils=self.last_levels)
