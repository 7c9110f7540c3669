"""The named multi-robot benchmark tasks: boards, robots, starts and goals, fixed seeds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot.errors import BadInput
from coilbot.layout import Lattice
from coilbot.planning.mapf import DEFAULT_SEPARATION, Problem, SeparationRule, board_graph, random_problem


def centre(n: int, i: int, j: int) -> int:
    """Paper state number of the centre of coil ``(i, j)`` on an ``n``×``n`` board."""
    lat = Lattice(n)
    return lat.waypoint_number(*lat.coil_centre(i, j))


@dataclass(frozen=True)
class BenchTask:
    """One named task: fixed starts and goals, or random instances drawn from fixed seeds.

    Attributes
    ----------
    name : str
    description : str
    board : int
        Coils per side.
    n_robots : int
    starts, goals : tuple of int, optional
        Paper state numbers of a fixed instance (both or neither).
    obstacles : tuple of int
        Blocked states.
    instances, quick_instances : int
        Random instances in the full and the quick suite (seeds ``seed + k``).
    separation : float
        Lattice units of the separation rule.
    seed : int
        First seed of the random instances.
    dqn : bool
        Whether the shipped shared-DQN checkpoint was trained on this task (its goals, random starts).
    off_board : {"lose", "hold"}
        What a move off the board does (:mod:`coilbot.envs.multi_core`); ``"hold"`` on the DQN's task, as it
        was trained.
    """

    name: str
    description: str
    board: int
    n_robots: int
    starts: tuple[int, ...] | None = None
    goals: tuple[int, ...] | None = None
    obstacles: tuple[int, ...] = ()
    instances: int = 1
    quick_instances: int = 1
    separation: float = DEFAULT_SEPARATION
    seed: int = 0
    dqn: bool = False
    off_board: str = "lose"

    def rule(self) -> SeparationRule:
        """The task's move rule: its board graph (obstacles removed) and separation."""
        return SeparationRule(board_graph(self.board, self.obstacles), self.separation)

    def problems(self, *, quick: bool, seed_offset: int = 0) -> list[Problem]:
        """The task's instances (one for a fixed task)."""
        rule = self.rule()
        if self.starts is not None:
            return [Problem.from_labels(rule, self.starts, self.goals)]
        k = self.quick_instances if quick else self.instances
        seeds = [self.seed + seed_offset + i for i in range(k)]
        if self.goals is None:
            return [random_problem(rule, self.n_robots, s) for s in seeds]
        return [self._random_starts(rule, s) for s in seeds]

    def _random_starts(self, rule, seed: int) -> Problem:
        # fixed goals, random starts as the multi-robot envs draw them (the DQN's training distribution)
        from coilbot.envs.multi import MultiWaypointEnv

        env = MultiWaypointEnv(self.n_robots, self.board, goals=self.goals, rule=rule, off_board=self.off_board)
        starts, goals = env.draw_task(np.random.default_rng(seed))
        return Problem.from_nodes(rule, starts, goals)


def _tasks() -> dict[str, BenchTask]:
    c11 = lambda i, j: centre(11, i, j)  # noqa: E731
    ring = [(1, 1), (1, 6), (1, 11), (6, 11), (11, 11), (11, 6), (11, 1), (6, 1)]
    inner = [(3, 3), (3, 6), (3, 9), (6, 9), (9, 9), (9, 6), (9, 3), (6, 3)]
    wall = tuple(c11(6, j) for j in range(3, 10))
    tasks = [
        BenchTask("swap-2-4x4", "two robots swap sides of a 4x4 board (separation 3 units)", 4, 2,
                  (centre(4, 2, 1), centre(4, 2, 4)), (centre(4, 2, 4), centre(4, 2, 1)), separation=3),
        BenchTask("swap-2", "two robots swap ends of the middle row of the 11x11 board", 11, 2,
                  (c11(6, 2), c11(6, 10)), (c11(6, 10), c11(6, 2))),
        BenchTask("cross-4", "four robots cross the 11x11 board through its centre (N<->S, W<->E)", 11, 4,
                  (c11(1, 6), c11(11, 6), c11(6, 1), c11(6, 11)), (c11(11, 6), c11(1, 6), c11(6, 11), c11(6, 1))),
        BenchTask("gather-8", "eight robots from the rim of the 11x11 board to an inner ring", 11, 8,
                  tuple(c11(*p) for p in ring), tuple(c11(*p) for p in inner)),
        BenchTask("pixels-2", "two robots, goals at coils (1,1) and (1,11), random starts (the shared DQN's task)",
                  11, 2, goals=(c11(1, 1), c11(1, 11)), instances=20, quick_instances=5, dqn=True, off_board="hold"),
        BenchTask("random-2-4x4", "two robots, random starts and goals, 4x4 (separation 3 units)", 4, 2,
                  instances=20, quick_instances=5, separation=3),
        BenchTask("random-4-11", "four robots, random starts and goals, 11x11", 11, 4, instances=10, quick_instances=2),
        BenchTask("random-4-11-wall", "four robots, random, 11x11 with a wall of seven blocked coil centres", 11, 4,
                  obstacles=wall, instances=10, quick_instances=2),
        BenchTask("random-8-11", "eight robots, random starts and goals, 11x11", 11, 8, instances=10,
                  quick_instances=1),
        BenchTask("random-8-16", "eight robots, random starts and goals, 16x16", 16, 8, instances=10,
                  quick_instances=1),
        BenchTask("random-16-16", "sixteen robots, random starts and goals, 16x16", 16, 16, instances=5,
                  quick_instances=0),
    ]
    return {t.name: t for t in tasks}


#: Every named task, by name.
TASKS: dict[str, BenchTask] = _tasks()


def get_tasks(names) -> list[BenchTask]:
    """The named tasks (all when ``names`` is empty), or BadInput listing the names."""
    names = list(names or [])
    unknown = [n for n in names if n not in TASKS]
    if unknown:
        raise BadInput(f"unknown bench task(s) {', '.join(unknown)}; choose from {', '.join(TASKS)}")
    return [TASKS[n] for n in names] if names else list(TASKS.values())
