"""``coilbot/Physics-v0``: the robot's continuous position under the physics model."""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coilbot import _checks
from coilbot.envs import board_info
from coilbot.envs.discrete import square_render
from coilbot.envs.rendering import RENDER_MODES, BoardRenderer, HumanWindow, check_render_mode, render_or_show
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray, as_lattice
from coilbot.mdp.task import RANDOM, BoardTask


@dataclass(frozen=True, eq=False)
class PhysicsTask:
    """What Physics-v0 and its vector twin share: the board, the simulator, the task, one batched step.

    Built once from the env's arguments (:meth:`build`); :meth:`step` moves
    ``N`` robots at once, so one robot (:class:`PhysicsEnv`) and many
    (:class:`~coilbot.envs.physics_vector.PhysicsVectorEnv`) follow the same
    code and, without noise, the same trajectories.
    """

    board: CoilArray
    sim: object
    params: object
    noise: object
    mode: str
    goal_rc: tuple
    goal_xy: np.ndarray
    start_rc: tuple | None
    rewards: tuple
    goal_radius: float
    dt_action: float
    half_side: float

    @classmethod
    def build(cls, n, actions, *, goal, start, step_reward, goal_reward, edge_reward, goal_radius, dt_action,
              noise, sim=None, params=None, rig=None) -> "PhysicsTask":
        """The task of a Physics-v0 env from its constructor arguments, each one checked.

        ``sim`` (default: the default simulator of board ``n``) must be of board ``n``; ``params`` default
        :func:`coilbot.actuation.params_for` it.  ``rig`` (a Rig, RigFile or rig file path) replaces the
        simulator's physics by that rig's (on its magnet).
        """
        from coilbot.actuation import coil_array, params_for
        from coilbot.physics.rig import as_rig
        from coilbot.physics.simulator import NO_NOISE, NOMINAL_NOISE, Simulator

        mode = _checks.choice(actions, "actions", ("patterns", "currents"))
        dt_action = _checks.positive_float(dt_action, "dt_action", unit="s")
        goal_radius = _checks.positive_float(goal_radius, "goal_radius", unit="m")
        task = BoardTask(n, states="lattice", step_reward=step_reward, goal_reward=goal_reward,
                         edge_reward=edge_reward, goal=goal, start=start)
        if task.goal == RANDOM:
            raise BadInput("Physics-v0 needs a fixed goal lattice point, got 'random'")
        lattice = as_lattice(n)
        sim = Simulator(coil_array(n if isinstance(n, CoilArray) else lattice)) if sim is None else sim
        if sim.coils.lattice != lattice:
            raise BadInput(f"the simulator's board {sim.coils.lattice.dims} is not the env's {lattice.dims}")
        if rig is not None:
            sim = as_rig(rig).simulator(sim.coils, base=sim.robot)
        board = sim.coils
        start_rc = None if task.start == RANDOM else task.start
        if start_rc is not None and not board.lattice.is_waypoint(*start_rc):
            raise BadInput(f"start must be a waypoint (coil centre or corner), got {start_rc}")
        return cls(board, sim, params_for(sim) if params is None else params, NOMINAL_NOISE if noise else NO_NOISE,
                   mode, task.goal, board.lattice.position(*task.goal), start_rc,
                   (task.step_reward, task.goal_reward, task.edge_reward), goal_radius, dt_action,
                   float(np.max(board.half_extent)) + board.pitch)

    @property
    def shape(self) -> tuple[int, int]:
        """Coil rows and columns of the board."""
        return self.board.rows, self.board.cols

    @property
    def lattice(self):
        """The board's waypoint lattice."""
        return self.board.lattice

    def action_space(self):
        """Discrete move patterns, or one current level in [-1, 1] per coil."""
        if self.mode == "patterns":
            return spaces.Discrete(len(WAYPOINT_ACTIONS))
        return spaces.Box(-1.0, 1.0, (self.board.n_coils,), dtype=np.float32)

    def observation_space(self):
        """Robot and goal positions ``(x, y, gx, gy)`` in metres from the board centre."""
        h = self.half_side
        return spaces.Box(-h, h, (4,), dtype=np.float32)

    def observe(self, xy: np.ndarray) -> np.ndarray:
        """(N, 4) float32 observations of robots at ``xy`` (N, 2), m."""
        goal = np.broadcast_to(self.goal_xy, xy.shape)
        return np.clip(np.concatenate([xy, goal], axis=1), -self.half_side, self.half_side).astype(np.float32)

    def start_points(self, k: int, rng: np.random.Generator) -> list:
        """Start lattice points of ``k`` robots: the fixed start, or uniform over waypoints other than the goal."""
        if self.start_rc is not None:
            return [self.start_rc] * k
        wps = [tuple(p) for p in self.lattice.waypoints.tolist() if tuple(p) != self.goal_rc]
        return [wps[int(i)] for i in rng.integers(len(wps), size=k)]

    def step(self, xy: np.ndarray, actions, rng: np.random.Generator):
        """Move robots at ``xy`` (N, 2) by ``actions`` (N,) or (N, rows*cols).

        Returns ``(xy, reward, terminated, success, levels)``: new positions
        (N, 2), rewards (N,), terminated and success (N,) bool, and each
        robot's last coil levels (N, rows, cols) in units of the driver's current.
        """
        xy = np.array(xy, dtype=float)
        lost = np.zeros(len(xy), dtype=bool)
        levels = np.zeros((len(xy), *self.shape))
        if self.mode == "currents":
            lv = np.clip(np.asarray(actions, dtype=float).reshape(len(xy), self.board.n_coils), -1.0, 1.0)
            levels[:] = lv.reshape(-1, *self.shape)
            roll = self.sim.run(xy, self.board.coil_centres, lv[None] * self.board.max_current, [self.dt_action],
                                noise=self.noise, seed=rng)
            xy, lost = roll.final, roll.lost.copy()
        else:
            xy, lost, levels = self._pattern_step(xy, actions, rng)
        step_r, goal_r, edge_r = self.rewards
        success = ~lost & (np.linalg.norm(xy - self.goal_xy, axis=1) <= self.goal_radius)
        reward = np.where(success, goal_r, np.where(lost, edge_r, step_r))
        return xy, reward, success | lost, success, levels

    def _pattern_step(self, xy, actions, rng):
        """Each robot runs the pattern of its move from its nearest waypoint, all in one simulator call."""
        from coilbot.actuation import pattern_for_move

        lost = np.zeros(len(xy), dtype=bool)
        levels = np.zeros((len(xy), *self.shape))
        moving = []
        for k, a in enumerate(np.asarray(actions).reshape(-1)):
            name = WAYPOINT_ACTIONS[int(a)]
            here = self.lattice.nearest_waypoint(xy[k])
            if not self.lattice.contains(*self.lattice.step(*here, name)):
                lost[k] = True  # no coil can make that move: the robot is driven off the edge
                continue
            pat = pattern_for_move(self.board, here, name, params=self.params, polarity=self.sim.robot.polarity)
            levels[k] = pat.as_grid(*self.shape)[-1] / self.board.max_current
            moving.append((k, pat))
        if moving:
            idx = [k for k, _ in moving]
            coil_xy, amps, durations = self._merged_phases([p for _, p in moving])
            roll = self.sim.run(xy[idx], coil_xy, amps, durations, noise=self.noise, seed=rng)
            xy[idx], lost[idx] = roll.final, roll.lost
        return xy, lost, levels

    def _merged_phases(self, patterns):
        """Patterns of different timings on one time grid: ``(coil_xy (M, J, 2), currents (P, M, J), durations (P,))``.

        Phase ends are snapped to whole simulator steps first (as the
        simulator rounds them), then every robot holds its phase's currents
        over each segment of the merged grid and rests (coils off) once its
        pattern is over, so each robot takes the same steps under the same
        currents as when run alone.
        """
        dt = self.sim.dt
        ends = [np.cumsum(np.rint(np.asarray(p.durations) / dt).astype(np.int64)) for p in patterns]
        grid = np.unique(np.concatenate([[0], *ends]))
        J = max(len(p.slots) for p in patterns)
        coil_xy = np.zeros((len(patterns), J, 2))
        amps = np.zeros((len(grid) - 1, len(patterns), J))
        for m, (pat, end) in enumerate(zip(patterns, ends)):
            coil_xy[m, np.flatnonzero(pat.present)] = pat.coil_xy(self.board)
            phase = np.searchsorted(end, grid[:-1], side="right")
            live = phase < len(end)
            amps[live, m, :len(pat.slots)] = (pat.slot_currents * pat.present)[phase[live]]
        return coil_xy, amps, np.diff(grid) * dt

    def info(self, xy, success: bool, lost: bool) -> dict:
        """The :data:`~coilbot.envs.INFO_KEYS` dict of one robot at ``xy`` (2,), m."""
        if lost:
            return board_info(self.lattice, None, self.goal_rc, False)
        rc = np.clip(np.rint(self.lattice.lattice_coords(xy)), 0, np.array(self.lattice.shape) - 1).astype(int)
        out = board_info(self.lattice, rc, self.goal_rc, success)
        out["waypoint"] = self.lattice.waypoint_number(*self.lattice.nearest_waypoint(xy))
        out["position"] = np.array(xy, dtype=float)
        return out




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
        in metres (board centre origin, y up), ``h`` half the board side
        plus one pitch.  Metres like every length of the env (``goal_radius``
        too): one unit system, SI as inside coilbot.  The values are a few
        hundredths; normalise them for a learner that needs it (SB3's
        ``VecNormalize``).

    Rewards
        ``goal_reward`` (+1) on ending a step within ``goal_radius`` of the
        goal, ``edge_reward`` (−1) when the robot leaves the board (or a
        pattern move would drive it off the lattice), ``step_reward``
        (−0.01) otherwise: the lattice tasks' scaled case-1 rewards.

    Episode End
        Terminated at the goal (``info["is_success"]``) or off the board;
        truncated after ``max_steps`` steps.  ``info`` has the keys of
        :data:`coilbot.envs.INFO_KEYS` (``position`` the robot's, m).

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
    rig : Rig, RigFile or path, optional
        The rig's physics (a rig file as ``coilbot calibrate`` writes; default nominal).
    max_steps : int or None
        Episode limit (None: none of its own, as ``gymnasium.make`` builds it).
    render_mode : {"rgb_array", "human", None}
        Square boards only.
    sim : Simulator, optional
        The physics (a board file's: coils, magnet, drag); its board must be
        ``n``'s.  Default: the default simulator of ``n``.
    params : PatternParams, optional
        The patterns' numbers (a board file's ``board.params()``); default
        :func:`coilbot.actuation.params_for` the simulator.
    """

    metadata = {"render_modes": RENDER_MODES, "render_fps": 4}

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
        rig=None,
        max_steps: int | None = 50,
        render_mode=None,
        sim=None,
        params=None,
    ):
        self.render_mode = check_render_mode(render_mode)
        self.max_steps = None if max_steps is None else _checks.positive_int(max_steps, "max_steps")
        self.core = PhysicsTask.build(n, actions, goal=goal, start=start, step_reward=step_reward,
                                      goal_reward=goal_reward, edge_reward=edge_reward, goal_radius=goal_radius,
                                      dt_action=dt_action, noise=noise, sim=sim, params=params, rig=rig)
        self.mode = self.core.mode
        self.board, self.lattice, self.sim = self.core.board, self.core.lattice, self.core.sim
        square_render(self, self.lattice, render_mode)
        self.shape = self.core.shape
        self.goal_rc, self.goal_xy = self.core.goal_rc, self.core.goal_xy
        self.observation_space = self.core.observation_space()
        self.action_space = self.core.action_space()
        self._renderer = None
        self._window = HumanWindow(self.metadata["render_fps"]) if render_mode == "human" else None
        self.xy = self.lattice.position(*self.lattice.coil_centre(*self.shape))
        self.t = 0
        self.last_levels = np.zeros(self.shape)

    def _obs(self) -> np.ndarray:
        return self.core.observe(self.xy[None])[0]

    def reset(self, *, seed=None, options=None):
        """Gymnasium ``reset``: a start waypoint and its observation."""
        super().reset(seed=seed)
        (rc,) = self.core.start_points(1, self.np_random)
        self.xy = self.lattice.position(*rc)
        self.t = 0
        self.last_levels = np.zeros(self.shape)
        if self.render_mode == "human":
            self.render()
        return self._obs(), self.core.info(self.xy, False, False)

    def step(self, action):
        """Gymnasium ``step``: simulate one actuation period of the chosen pattern or currents."""
        if not self.action_space.contains(action if self.mode == "patterns" else np.asarray(action, np.float32)):
            raise BadInput(f"action must lie in {self.action_space}, got {action!r}")
        xy, reward, terminated, success, levels = self.core.step(self.xy[None], [action], self.np_random)
        lost = bool(terminated[0] and not success[0])
        self.xy, self.last_levels = xy[0], levels[0]
        self.t += 1
        truncated = not terminated[0] and self.max_steps is not None and self.t >= self.max_steps
        if self.render_mode == "human":
            self.render()
        return (self._obs(), float(reward[0]), bool(terminated[0]), bool(truncated),
                self.core.info(self.xy, bool(success[0]), lost))

    def render(self):
        """Gymnasium ``render``: an RGB frame, or a window in ``human`` mode."""
        return render_or_show(self.render_mode, self._window, self._frame)

    def _frame(self) -> np.ndarray:
        if self._renderer is None:
            self._renderer = BoardRenderer(self.lattice.n)
        rc = self.lattice.lattice_coords(self.xy)
        rc = np.clip(rc, 0, np.array(self.lattice.shape) - 1)
        return self._renderer.frame((float(rc[0]), float(rc[1])), self.goal_rc, coils=self.last_levels)

    def close(self):
        """Close the ``human`` render window, if one is open."""
        if self._window is not None:
            self._window.close()
