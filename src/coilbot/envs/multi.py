"""Several robots on one board as PettingZoo environments.

:func:`parallel_env` returns a PettingZoo ``ParallelEnv``; :func:`aec_env`
its AEC version (PettingZoo's ``parallel_to_aec``)::

    env = parallel_env("waypoint", n_robots=2, board=4, separation=2)
    obs, infos = env.reset(seed=0)
    obs, rewards, terminations, truncations, infos = env.step({a: 4 for a in env.agents})

==============  ============================================================
``"waypoint"``  :class:`MultiWaypointEnv`: the waypoint graph, moves NE/SE/SW/NW/STAY per robot
``"pixels"``    :class:`MultiPixelsEnv`: the same task seen as a 112×112 image
``"physics"``   :class:`~coilbot.envs.multi_physics.MultiPhysicsEnv`: patterns or
                coil currents on the multi-magnet simulator
==============  ============================================================

Agents are ``"robot_0" .. "robot_{R-1}"``, robot ``i`` being the ``i``-th
start and goal given (DESIGN.md, Stage 2).  All agents act in every phase
and leave together when the episode ends; how moves the separation or
coil-sharing rule refuses are handled is :mod:`coilbot.envs.multi_core`'s
``on_conflict`` (refused and held, penalised, or ending the episode).
"""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from coilbot import _checks
from coilbot.envs.multi_core import CONFLICT_MODES, JointBoard, Rewards, joint_step
from coilbot.envs.rendering import COLOURS, ROBOT_COLOURS, BoardRenderer
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS
from coilbot.mdp.task import RANDOM
from coilbot.planning.mapf.problem import Problem, random_placement, random_problem
from coilbot.planning.mapf.rules import DEFAULT_SEPARATION

#: Environment names understood by :func:`parallel_env`.
ENV_NAMES: tuple[str, ...] = ("waypoint", "pixels", "physics")


def agent_name(i: int) -> str:
    """The PettingZoo agent id of robot ``i``."""
    return f"robot_{int(i)}"


def _labels(spec, what: str, n_robots: int):
    """``"random"`` or a tuple of ``n_robots`` paper state numbers."""
    if isinstance(spec, str) and spec == RANDOM:
        return RANDOM
    try:
        labels = tuple(int(x) for x in spec)
    except (TypeError, ValueError):
        raise BadInput(f"{what} must be 'random' or one paper state number per robot, got {spec!r}") from None
    if len(labels) != n_robots:
        raise BadInput(f"{what} must give one paper state number per robot ({n_robots}), got {len(labels)}: {spec!r}")
    return labels


class MultiWaypointEnv(ParallelEnv):
    """Move ``R`` robots between coil centres and corners to their goals, in lock-step phases.

    Description
        ``R`` robots sit on waypoints (coil centres and corners) of an
        ``n``×``n`` coil board.  In every phase each robot makes one
        diagonal lattice step or holds (DESIGN.md, Stage 2); moves are
        deterministic.  Whether two robots' moves may share a phase is the
        move rule's (default: a :class:`~coilbot.planning.mapf.rules.SeparationRule`
        of ``separation`` lattice units; any rule object with the same
        interface, such as the physics-derived one, drops in through
        ``rule``); refused moves are handled as ``on_conflict`` says
        (:mod:`coilbot.envs.multi_core`).  Starts and goals are fixed paper
        state numbers or drawn afresh each episode (``"random"``: pairwise
        allowed holds, each goal reachable).

    Action Space
        Per agent ``Discrete(5)``: ``WAYPOINT_ACTIONS`` = NE, SE, SW, NW, STAY.

    Observation Space
        Per agent ``MultiDiscrete([V] * (R + 1))`` of node ids (``V`` the
        waypoint graph's nodes, obstacles removed; node ``k`` is paper state
        ``graph.labels[k]``): its own node, its own goal, then the other
        robots' nodes in robot order.

    Rewards
        Per :class:`~coilbot.envs.multi_core.Rewards`: ``step_reward``
        (−0.01, paid as ``cost`` says), ``goal_reward`` (+1 to every agent on
        joint success), ``edge_reward`` (−1 to a robot driven off the board,
        with ``off_board="lose"``),
        ``conflict_reward`` (−0.05 per refused move).

    Episode End
        Terminated for every agent when all robots stand on their goals
        (``infos[agent]["is_success"]``), when a robot leaves the board
        (``off_board="lose"``), or,
        with ``on_conflict="end"``, when a move is refused; truncated after
        ``max_steps`` phases.

    Info
        Per agent: ``is_success``, ``node`` (its node), ``refused`` (its move
        was refused or violated the rule), ``violations`` (rule-refused pairs
        of made moves this phase), ``moved``.

    Parameters
    ----------
    n_robots : int
    board : int
        Coils per side.
    starts, goals : "random" or sequence of int
        Paper state numbers, one per robot.
    obstacles : sequence of int
        Blocked states (paper numbers).
    separation : float
        Lattice units of the default rule (ignored when ``rule`` is given).
    rule : MoveRule, optional
        The move rule; its graph must be this board's waypoint graph.
    on_conflict : {"hold", "penalise", "end"}
    off_board : {"lose", "hold"}
        A move off the board loses the robot and ends the episode, or is a hold.
    cost : {"makespan", "sum"}
    step_reward, goal_reward, edge_reward, conflict_reward : float
    max_steps : int
    render_mode : {"rgb_array", "ansi", None}
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "name": "coilbot_multi_waypoint_v0", "render_fps": 4}

    def __init__(self, n_robots: int = 2, board: int = 11, *, starts=RANDOM, goals=RANDOM, obstacles=(),
                 separation: float = DEFAULT_SEPARATION, rule=None, on_conflict: str = "hold",
                 off_board: str = "lose", cost: str = "makespan", step_reward: float = -0.01, goal_reward: float = 1.0,
                 edge_reward: float = -1.0, conflict_reward: float = -0.05, max_steps: int = 100,
                 render_mode=None):
        self.n_robots = _checks.positive_int(n_robots, "n_robots")
        self.render_mode = _checks.choice(render_mode, "render_mode", self.metadata["render_modes"] + [None])
        self.on_conflict = _checks.choice(on_conflict, "on_conflict", CONFLICT_MODES)
        self.max_steps = _checks.positive_int(max_steps, "max_steps")
        self.board = JointBoard.build(board, obstacles=obstacles, separation=separation, rule=rule,
                                      off_board=off_board)
        self.rewards = Rewards(step_reward, goal_reward, edge_reward, conflict_reward, cost)
        self.start_labels = _labels(starts, "starts", self.n_robots)
        self.goal_labels = _labels(goals, "goals", self.n_robots)
        self._fixed = self._fixed_problem()
        self.possible_agents = [agent_name(i) for i in range(self.n_robots)]
        self.agents: list[str] = []
        self.nodes = np.zeros(self.n_robots, dtype=np.int64)
        self.goals = np.zeros(self.n_robots, dtype=np.int64)
        self.t = 0
        self._rng = np.random.default_rng()
        self._renderer = None

    # -- the task ------------------------------------------------------------------

    def _fixed_problem(self) -> Problem | None:
        """The problem of fixed starts and goals, checked once (None when either is random)."""
        rule = self.board.rule
        if self.start_labels != RANDOM and self.goal_labels != RANDOM:
            return Problem.from_labels(rule, self.start_labels, self.goal_labels)
        graph = self.board.graph
        for labels, what in ((self.start_labels, "start"), (self.goal_labels, "goal")):
            if labels != RANDOM:
                nodes = [graph.node(x, f"{what} of robot {i}") for i, x in enumerate(labels)]
                # the same pairwise checks as a whole problem, on this side alone
                Problem.from_nodes(rule, nodes, nodes)
        return None

    def draw_task(self, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        """Start and goal nodes of a new episode, shape (R,) each."""
        if self._fixed is not None:
            return self._fixed.starts.copy(), self._fixed.goals.copy()
        graph = self.board.graph
        if self.start_labels == RANDOM and self.goal_labels == RANDOM:
            p = random_problem(self.board.rule, self.n_robots, rng)
            return p.starts.copy(), p.goals.copy()
        fixed = self.start_labels if self.start_labels != RANDOM else self.goal_labels
        fixed = np.array([graph.node(x) for x in fixed], dtype=np.int64)
        for _ in range(1000):
            drawn = random_placement(self.board.rule, self.n_robots, rng)
            if drawn is None:
                continue
            drawn = np.array(drawn, dtype=np.int64)
            s, g = (drawn, fixed) if self.start_labels == RANDOM else (fixed, drawn)
            if all(graph.distances(int(gi))[si] >= 0 for si, gi in zip(s, g)):
                return s, g
        raise BadInput(f"could not place {self.n_robots} robots on {graph.name} in 1000 tries; "
                       "use fewer robots or a smaller separation")

    # -- spaces ---------------------------------------------------------------------

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        """Own node, own goal, the other robots' nodes (0-based graph nodes, as Gym observations are)."""
        return spaces.MultiDiscrete([self.board.n_nodes] * (self.n_robots + 1))

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        """One of :data:`~coilbot.envs.multi_core.WAYPOINT_ACTIONS` (the eight moves and STAY)."""
        return spaces.Discrete(len(WAYPOINT_ACTIONS))

    def observe(self, i: int):
        """Observation of robot ``i``: own node, own goal, the others' nodes."""
        others = np.delete(self.nodes, i)
        return np.concatenate([[self.nodes[i], self.goals[i]], others]).astype(np.int64)

    def _observations(self) -> dict:
        return {agent_name(i): self.observe(i) for i in range(self.n_robots)}

    def _info(self, i: int, step: dict | None) -> dict:
        info = {"node": int(self.nodes[i]), "goal": int(self.goals[i]), "is_success": False}
        if step is not None:
            info.update(is_success=bool(step["success"]), refused=bool(step["refused"][i]),
                        violations=int(step["violations"]), moved=bool(step["moved"][i]), lost=bool(step["lost"][i]))
        return info

    # -- API ----------------------------------------------------------------------------

    def reset(self, seed=None, options=None):
        """Start an episode (a new task drawn from ``seed`` unless starts and goals are fixed); ``(obs, infos)``."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.nodes, self.goals = self.draw_task(self._rng)
        self.t = 0
        self.agents = list(self.possible_agents)
        self._on_reset()
        return self._observations(), {agent_name(i): self._info(i, None) for i in range(self.n_robots)}

    def _on_reset(self) -> None:
        """Hook for subclasses (frames, physics state)."""

    def actions_array(self, actions: dict) -> np.ndarray:
        """The agents' actions as an (R,) array, checked."""
        if set(actions) != set(self.agents):
            missing = sorted(set(self.agents) - set(actions))
            extra = sorted(set(actions) - set(self.agents))
            raise BadInput(f"step needs one action for every live agent; missing {missing}, unknown {extra}")
        out = np.empty(self.n_robots, dtype=np.int64)
        for i, name in enumerate(self.possible_agents):
            a = actions[name]
            if not self.action_space(name).contains(a):
                raise BadInput(f"action of {name} must be an integer in 0..{len(WAYPOINT_ACTIONS) - 1}, got {a!r}")
            out[i] = int(a)
        return out

    def _advance(self, actions: np.ndarray) -> dict:
        """Apply one phase; returns :func:`~coilbot.envs.multi_core.joint_step`'s dict."""
        step = joint_step(self.board, self.rewards, self.nodes, self.goals, actions, self.on_conflict)
        self.nodes = step["nodes"]
        return step

    def step(self, actions):
        """Move every agent at once under the move rule; ``(obs, rewards, terminations, truncations, infos)``."""
        if not self.agents:
            raise BadInput("step called after the episode ended; call reset() first")
        step = self._advance(self.actions_array(actions))
        self.t += 1
        truncated = not step["terminated"] and self.t >= self.max_steps
        names = self.possible_agents
        obs = self._observations()
        rewards = {a: float(step["reward"][i]) for i, a in enumerate(names)}
        terms = {a: bool(step["terminated"]) for a in names}
        truncs = {a: bool(truncated) for a in names}
        infos = {a: self._info(i, step) for i, a in enumerate(names)}
        if step["terminated"] or truncated:
            self.agents = []
        return obs, rewards, terms, truncs, infos

    def state(self) -> np.ndarray:
        """The global state: every robot's node, then every goal, shape (2R,)."""
        return np.concatenate([self.nodes, self.goals]).astype(np.int64)

    # -- rendering ------------------------------------------------------------------------

    @property
    def renderer(self) -> BoardRenderer:
        """The board renderer of ``render()`` (made on first use)."""
        if self._renderer is None:
            self._renderer = BoardRenderer(self.board.n)
        return self._renderer

    def render(self):
        """The shared picture (``rgb_array``) or the lattice as text (``ansi``); None without a render mode."""
        if self.render_mode is None:
            return None
        if self.render_mode == "ansi":
            return self._ansi()
        pts, gls = self.board.points(self.nodes), self.board.points(self.goals)
        return self.renderer.frame_many(pts, gls)

    def _ansi(self) -> str:
        """The lattice as text: ``0``.. robots, ``a``.. their goals, ``o`` waypoints, ``#`` obstacles."""
        lat = self.board.lattice
        grid = [["." if not lat.is_waypoint(r, c) else "o" for c in range(lat.size)] for r in range(lat.size)]
        for label in self.board.graph.obstacles:
            r, c = lat.waypoint_point(int(label))
            grid[r][c] = "#"
        for i, (r, c) in enumerate(self.board.points(self.goals)):
            grid[r][c] = chr(ord("a") + i % 26)
        for i, (r, c) in enumerate(self.board.points(self.nodes)):
            grid[r][c] = str(i % 10)
        return "\n".join("".join(row) for row in grid) + "\n"

    def close(self) -> None:
        """Drop the renderer."""
        self._renderer = None


class MultiPixelsEnv(MultiWaypointEnv):
    """The multi-robot waypoint task seen as images: each agent sees the board, every robot and its own goal.

    Description
        The dynamics, rules, rewards and episode ends of
        :class:`MultiWaypointEnv`.  Each agent observes one top-down frame
        (:class:`~coilbot.envs.rendering.BoardRenderer`, 112×112 as the
        paper's pixel simulator): the coils under every robot shaded
        energised, its own robot white, the other robots in
        ``COLOURS["other"]`` (yellow), and its own goal in green.
        ``render()`` shows the shared picture for people: every robot and
        its goal in the robot's own colour
        (:data:`~coilbot.envs.rendering.ROBOT_COLOURS`, the goal at half
        brightness).

    Observation Space
        Per agent ``Box(0, 255, (pixels, pixels, C), uint8)``, ``C = 3``
        (RGB) or 1 (``grayscale=True``).

    Action Space, Rewards, Episode End, Info
        As :class:`MultiWaypointEnv`.

    Parameters
    ----------
    pixels : int
        Image side (112).
    grayscale : bool
    **kwargs
        As :class:`MultiWaypointEnv`.
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "name": "coilbot_multi_pixels_v0", "render_fps": 4}

    def __init__(self, n_robots: int = 2, board: int = 11, *, pixels: int = 112, grayscale: bool = False, **kwargs):
        super().__init__(n_robots, board, **kwargs)
        self.frames = BoardRenderer(self.board.n, pixels=pixels, grayscale=bool(grayscale))
        self._ego = (ROBOT_COLOURS[0], COLOURS["other"], COLOURS["goal"])

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        """The agent's frame, ``(pixels, pixels, C)`` uint8."""
        return spaces.Box(0, 255, self.frames.shape, dtype=np.uint8)

    def observe(self, i: int) -> np.ndarray:
        """Frame of robot ``i``: every robot (itself white, the others yellow) and its own goal (green)."""
        me, other, goal = self._ego
        pts = self.board.points(self.nodes)
        colours = [me if k == i else other for k in range(self.n_robots)]
        return self.frames.frame_many(pts, [self.board.points(self.goals[i])], colours, [goal])


def parallel_env(name: str, n_robots: int = 2, board: int = 11, **task) -> ParallelEnv:
    """A multi-robot PettingZoo ``ParallelEnv``.

    Parameters
    ----------
    name : {"waypoint", "pixels", "physics"}
    n_robots : int
    board : int
        Coils per side.
    **task
        Keyword arguments of :class:`MultiWaypointEnv`, :class:`MultiPixelsEnv`
        or :class:`~coilbot.envs.multi_physics.MultiPhysicsEnv`.
    """
    _checks.choice(name, "multi-robot env name", ENV_NAMES)
    if name == "waypoint":
        return MultiWaypointEnv(n_robots, board, **task)
    if name == "pixels":
        return MultiPixelsEnv(n_robots, board, **task)
    from coilbot.envs.multi_physics import MultiPhysicsEnv

    return MultiPhysicsEnv(n_robots, board, **task)


def aec_env(name: str, n_robots: int = 2, board: int = 11, **task):
    """The AEC version of :func:`parallel_env` (PettingZoo's ``parallel_to_aec``)."""
    from pettingzoo.utils.conversions import parallel_to_aec

    return parallel_to_aec(parallel_env(name, n_robots, board, **task))
