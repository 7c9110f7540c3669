"""Several robots on the multi-magnet simulator as a PettingZoo ``ParallelEnv``."""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces

from coilbot import _checks
from coilbot.envs.multi import MultiWaypointEnv
from coilbot.envs.multi_core import OFF, STAY, phase_rewards, resolve_phase
from coilbot.errors import BadInput, CoilbotError
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray

#: Action modes of :class:`MultiPhysicsEnv`.
ACTION_MODES: tuple[str, ...] = ("patterns", "currents")


def energy(currents: np.ndarray, durations: np.ndarray) -> float:
    """Ohmic energy measure ``Σ_coils Σ_phases I² t`` of board currents (P, C) over phases (P,), A²·s."""
    return float(np.sum(np.asarray(currents) ** 2 * np.asarray(durations)[:, None]))


def phase_currents(coils: CoilArray, points, actions) -> tuple[np.ndarray, np.ndarray]:
    """One board frame for every robot's waypoint move (STAY: its hold pattern).

    Parameters
    ----------
    coils : CoilArray
    points : array_like of int, shape (R, 2)
        Lattice point of each robot's waypoint.
    actions : array_like of int, shape (R,)
        :data:`~coilbot.layout.WAYPOINT_ACTIONS` indices; each move's target must be on the lattice.

    Returns
    -------
    currents (P, C), durations (P,)
        :func:`~coilbot.physics.multi.board_currents` of the robots' patterns.

    Raises
    ------
    BadInput
        When two patterns drive one coil with different currents.
    """
    from coilbot.actuation import pattern_for_move
    from coilbot.physics.multi import board_currents

    pats = [pattern_for_move(coils, (int(p[0]), int(p[1])), WAYPOINT_ACTIONS[int(a)]) for p, a in zip(points, actions)]
    index = [np.array([coils.coil_index(i, j) for i, j in p.coils], dtype=np.int64) for p in pats]
    return board_currents(coils.n_coils, index, [p.currents for p in pats], [p.durations for p in pats])


class MultiPhysicsEnv(MultiWaypointEnv):
    """Drive ``R`` disc magnets to their goals on the multi-magnet simulator.

    Description
        The robots are disc magnets in oil over the coil board, moved
        together by :func:`coilbot.physics.multi.run_robots`: coil forces
        superposed, every magnet-magnet force, hard-disc contacts, the
        nominal noise (``noise=True``).  Two action modes:

        * ``"patterns"``: each agent picks a waypoint move from the waypoint
          nearest its robot; the moves go through the move rule exactly as in
          :class:`~coilbot.envs.multi.MultiWaypointEnv` (``on_conflict``), the
          made moves' actuation patterns (refused or lost moves: the hold
          pattern) are composed into one board frame by
          :func:`~coilbot.physics.multi.board_currents` and simulated for the
          longest pattern.  Two patterns that would drive a coil with
          different currents (the coil-sharing rule) are refused: every mover
          of the phase holds, and each gets ``conflict_reward``.
        * ``"currents"``: each agent sets the currents, levels in [-1, 1]
          times the driver's ``max_current``, of the 3×3 coils around the
          coil nearest its robot, for ``dt_action`` seconds.  A coil that two
          agents set differently breaks the coil-sharing rule: both agents
          are refused and receive ``conflict_reward``; under ``"hold"`` and
          ``"end"`` every coil of a refused agent is off for the phase
          (``"end"`` also ends the episode), under ``"penalise"`` the
          lower-numbered agent's level wins the shared coil.

    Action Space
        ``"patterns"``: per agent ``Discrete(5)`` (NE, SE, SW, NW, STAY).
        ``"currents"``: per agent ``Box(-1, 1, (9,), float32)``, the 3×3 block
        row-major from its top-left coil (coils off the board are ignored).

    Observation Space
        Per agent ``Box(-h, h, (2R + 2,), float32)``, millimetres (board
        centre origin, y up): its own ``(x, y)``, its own goal's, then the
        other robots' positions in robot order.

    Rewards
        As the waypoint env, with "on its goal" meaning within
        ``goal_radius`` of the goal waypoint; a robot in contact with another
        during the phase also receives ``conflict_reward``.

    Episode End
        Every robot within ``goal_radius`` of its goal (success), a robot off
        the board, a refused move under ``on_conflict="end"``, or
        ``max_steps`` phases (truncated).

    Info
        Per agent as the waypoint env, plus ``position`` (m), ``contacts``
        (contacts begun this phase, all pairs), ``energy`` (Σ I² t of the
        phase's board currents, A²·s) and ``min_separation_mm``.

    Parameters
    ----------
    actions : {"patterns", "currents"}
    goal_radius : float
        m (0.5 mm, the actuation move tolerance).
    dt_action : float
        Length of a ``"currents"`` phase, s.
    noise : bool
    pair_force : bool
        Magnet-magnet forces on (contacts are hard either way).
    **kwargs
        As :class:`~coilbot.envs.multi.MultiWaypointEnv` (``board`` default 4).
    """

    metadata = {"render_modes": ["rgb_array", "ansi"], "name": "coilbot_multi_physics_v0", "render_fps": 2}

    def __init__(self, n_robots: int = 2, board: int = 4, *, actions: str = "patterns", goal_radius: float = 0.5e-3,
                 dt_action: float = 0.25, noise: bool = True, pair_force: bool = True, max_steps: int = 50, **kwargs):
        from coilbot.physics.simulator import NO_NOISE, NOMINAL_NOISE, Simulator

        super().__init__(n_robots, board, max_steps=max_steps, **kwargs)
        self.mode = _checks.choice(actions, "actions", ACTION_MODES)
        self.goal_radius = _checks.positive_float(goal_radius, "goal_radius", unit="m")
        self.dt_action = _checks.positive_float(dt_action, "dt_action", unit="s")
        self.noise = NOMINAL_NOISE if noise else NO_NOISE
        self.pair_force = bool(pair_force)
        self.coils = CoilArray(self.board.n)
        self.sim = Simulator(self.coils)
        self.xy = np.zeros((self.n_robots, 2))
        self.last_levels = np.zeros((self.board.n, self.board.n))
        self.goal_xy = np.zeros((self.n_robots, 2))

    # -- spaces -----------------------------------------------------------------------

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        """Own position, goal and the other robots' positions, mm (a float32 Box)."""
        h = 1e3 * (self.board.n * self.coils.pitch / 2 + self.coils.pitch)
        return spaces.Box(-h, h, (2 * self.n_robots + 2,), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        """A waypoint move (``patterns``), or nine levels in [-1, 1] for the 3×3 coils around the robot."""
        if self.mode == "patterns":
            return spaces.Discrete(len(WAYPOINT_ACTIONS))
        return spaces.Box(-1.0, 1.0, (9,), dtype=np.float32)

    def observe(self, i: int) -> np.ndarray:
        """Robot ``i``'s observation: its position and goal, then the other robots, mm, clipped to the box."""
        others = np.delete(self.xy, i, axis=0).reshape(-1)
        h = float(self.observation_space(None).high[0])
        return np.clip(1e3 * np.concatenate([self.xy[i], self.goal_xy[i], others]), -h, h).astype(np.float32)

    # -- state ----------------------------------------------------------------------------

    def _waypoint_xy(self, nodes) -> np.ndarray:
        pts = self.board.points(nodes)
        return self.board.lattice.position(pts[:, 0], pts[:, 1])

    def _on_reset(self) -> None:
        self.xy = self._waypoint_xy(self.nodes)
        self.goal_xy = self._waypoint_xy(self.goals)
        self.last_levels = np.zeros((self.board.n, self.board.n))

    def _nearest_nodes(self) -> np.ndarray:
        lat, graph = self.board.lattice, self.board.graph
        out = []
        for xy in self.xy:
            r, c = lat.nearest_waypoint(xy)
            label = lat.waypoint_number(r, c)
            out.append(graph.node(label) if label not in graph.obstacles else int(self.nodes[len(out)]))
        return np.array(out, dtype=np.int64)

    def actions_array(self, actions: dict):
        """The phase's actions as an array: waypoint moves, or (R, 9) coil levels clipped to [-1, 1] (``currents``)."""
        if self.mode == "patterns":
            return super().actions_array(actions)
        if set(actions) != set(self.agents):
            raise BadInput(f"step needs one action for every live agent {self.agents}, got {sorted(actions)}")
        out = np.stack([np.asarray(actions[a], dtype=np.float32).reshape(-1) for a in self.possible_agents])
        if out.shape != (self.n_robots, 9) or not np.all(np.isfinite(out)):
            raise BadInput(f"each agent's action must be 9 finite coil levels in [-1, 1], got shape {out.shape[1:]}")
        return np.clip(out, -1.0, 1.0)

    # -- one phase --------------------------------------------------------------------------

    def _advance(self, actions) -> dict:
        nodes = self._nearest_nodes()
        if self.mode == "patterns":
            currents, durations, refused, violations, lost = self._pattern_frame(nodes, actions)
        else:
            currents, durations, refused, violations = self._current_frame(nodes, actions)
            lost = np.zeros(self.n_robots, dtype=bool)
        roll = self._simulate(currents, durations)
        self.xy = roll.final[0]
        lost = lost | roll.lost[0]
        contact = np.triu(roll.contact_count[0], 1)
        touched = (contact.sum(axis=0) + contact.sum(axis=1)) > 0
        self.nodes = self._nearest_nodes()
        near = np.linalg.norm(self.xy - self.goal_xy, axis=1) <= self.goal_radius
        # phase_rewards tests "on its goal" by node: mark a robot there only when within the radius
        reached = np.where(near, self.goals, -1)
        reward, success, terminated = phase_rewards(self.rewards, reached, self.goals, refused | touched, lost)
        if self.on_conflict == "end" and refused.any():
            terminated = True
        self.last_levels = currents[-1].reshape(self.board.n, self.board.n) / self.coils.max_current
        sep = roll.closest[0] * 1e3 if self.n_robots > 1 else float("inf")
        return {"nodes": self.nodes, "reward": reward, "terminated": terminated, "success": success,
                "refused": refused, "violations": violations, "lost": lost, "moved": self.nodes != nodes,
                "contacts": int(contact.sum()), "energy": energy(currents, durations), "min_separation_mm": sep}

    def _simulate(self, currents, durations):
        from coilbot.physics.multi import run_robots

        return run_robots(self.sim, self.xy, currents, durations, noise=self.noise, seed=self._rng,
                          pair_force=self.pair_force)

    def _pattern_frame(self, nodes, actions):
        acts = np.asarray(actions, dtype=np.int64)
        dst, refused, violations, lost = resolve_phase(self.board, nodes, acts, self.on_conflict)
        made = np.where((dst == nodes) | lost, STAY, acts)
        try:
            currents, durations = phase_currents(self.coils, self.board.points(nodes), made)
        except BadInput:  # two patterns drive one coil differently: the coil-sharing rule refuses the phase
            refused = refused | (made != STAY)
            try:
                currents, durations = phase_currents(self.coils, self.board.points(nodes), np.full_like(made, STAY))
            except BadInput as exc:
                raise CoilbotError(f"the robots' hold patterns share a coil: {exc}") from None
        return currents, durations, refused, violations, lost

    def _block(self, node) -> list[tuple[int, int]]:
        r, c = (int(x) for x in self.board.points([node])[0])
        ci, cj = (min(max((r + 1) // 2, 1), self.board.n), min(max((c + 1) // 2, 1), self.board.n))
        return [(ci + di, cj + dj) for di in (-1, 0, 1) for dj in (-1, 0, 1)]

    def _current_frame(self, nodes, levels):
        n, amp = self.board.n, self.coils.max_current
        board = np.zeros(self.coils.n_coils)
        owner = np.full(self.coils.n_coils, -1)
        refused = np.zeros(self.n_robots, dtype=bool)
        for k in range(self.n_robots):
            for (i, j), lvl in zip(self._block(nodes[k]), levels[k]):
                if not (1 <= i <= n and 1 <= j <= n):
                    continue
                idx = self.coils.coil_index(i, j)
                if owner[idx] >= 0 and abs(board[idx] - lvl * amp) > 1e-12:
                    refused[k] = refused[owner[idx]] = True
                    continue  # the lower-numbered agent keeps the coil
                board[idx], owner[idx] = lvl * amp, k
        if refused.any() and self.on_conflict != "penalise":
            board[np.isin(owner, np.flatnonzero(refused))] = 0.0
        return board[None, :], np.array([self.dt_action]), refused, int(refused.sum() // 2)

    def _info(self, i: int, step: dict | None) -> dict:
        info = super()._info(i, step)
        info["position"] = self.xy[i].copy()
        if step is not None:
            info.update(contacts=step["contacts"], energy=step["energy"], min_separation_mm=step["min_separation_mm"])
        return info

    # -- rendering ----------------------------------------------------------------------------

    def render(self):
        """The board, each robot at the lattice point nearest its position (``rgb_array``); else as the waypoint env."""
        if self.render_mode != "rgb_array":
            return super().render()
        rc = np.array([self.board.lattice.lattice_coords(xy) for xy in self.xy])
        rc = np.clip(np.rint(rc), 0, self.board.lattice.size - 1).astype(int)
        return self.renderer.frame_many(rc, self.board.points(self.goals))


__all__ = ["ACTION_MODES", "MultiPhysicsEnv", "OFF", "energy", "phase_currents"]
