"""Conflict-Based Search with generalised move conflicts (optimal; sum of costs or makespan).

CBS (Sharon et al. 2015) searches a tree of constraint sets best-first by a
lower bound on cost; each node holds one optimal path per robot under that
node's constraints.  A conflict is a pair of robots whose moves at some
phase ``t`` the rule refuses (``rule.compatible``), including phases after a
robot has arrived (it then holds on its goal).  Each split keeps every joint
plan in at least one child, so no optimum is lost, whatever the rule.

* **Target split** (disjoint, Li et al. 2019), when ``a`` is parked on its
  goal during phase ``t``: child 1, ``a``'s cost is more than ``t``; child 2,
  ``a``'s cost is at most ``t`` and every other robot avoids, at every phase
  from ``t`` on, each move incompatible with ``a`` holding on its goal
  (target reasoning).
* **Mutual-set split** otherwise (the mutually disjunctive constraints of
  Li et al. 2019 for large agents): two move sets X ∋ ``a``'s move and
  Y ∋ ``b``'s move at ``t``, every move of X incompatible with every move of
  Y; child 1, ``a`` avoids X at ``t``; child 2, ``b`` avoids Y at ``t``.  No
  plan has both robots in their sets, so each plan lies in a child.  Y starts
  from ``b``'s MDD moves incompatible with ``a``'s move, X is every move
  incompatible with all of them, Y then grows to every move incompatible
  with all of X (only moves a robot can reach by ``t`` are kept).  Under a
  separation rule one split pushes a robot off a whole region instead of
  one move, and it is cardinal (costs the robot a phase) whenever the set
  covers the robot's MDD layer.

A node's cost is the sum (or the largest) of the robots' individually
optimal costs under its constraints: a lower bound on every plan in its
subtree.  Nodes are taken best-first by that cost raised by an admissible
heuristic (Felner et al. 2018; Li et al. 2019): by default a maximum
matching of the cardinal conflicts (each costs one of its two robots at
least a phase; cardinal as the split above sees it); optionally the weighted dependency graph, for each pair of
conflicting robots the optimal cost of the pair alone under the node's
constraints (a two-robot CBS, memoised) less their separate costs, matched
(sum of costs) or maximised (makespan).  The first conflict-free node taken
is optimal.  Speed-ups that keep optimality: cardinal conflicts first (from
each robot's MDD), low-level ties broken by conflicts with the other robots'
paths, a bypass (a child as cheap as its parent with fewer conflicting
pairs replaces the parent's paths; their MDDs are rebuilt under the
parent's constraints, so cardinality stays sound), and optionally
meta-agents (Sharon et al. 2012): two robots split on ``merge_after`` times
along a branch are planned jointly from then on, by A* in their joint space
under both robots' constraints.  Off by default: with mutual-set splits the
joint searches cost more than they save (8 robots on the 11×11 board, k=4:
four times the CPU for the same nodes).
"""

from __future__ import annotations

import heapq
import itertools
import time
from dataclasses import dataclass, field

import numpy as np

from coilbot.errors import BadInput
from coilbot.planning.mapf import _kernels as K
from coilbot.planning.mapf._lowlevel import Search, warm_up
from coilbot.planning.mapf.problem import InfeasiblePlan, JointPlan, Problem, check_objective, make_plan

FINISH_BY, FINISH_AFTER = K.FINISH_BY, K.FINISH_AFTER

#: Default bounds on the search.
MAX_NODES = 20_000
TIME_LIMIT = 10.0
#: Bound on the constraint-tree nodes of one two-robot search for the heuristic.
PAIR_NODES = 64
#: Merge two robots into a jointly planned pair once they have been split on this often
#: (None: never, the default; see the module notes), unless their joint search needs more
#: expansions than this.
MERGE_AFTER = None
MERGE_EXPANSIONS = 100_000


@dataclass(eq=False)
class _Node:
    cons: list  # per robot: its (kind, t, item) constraints, (n, 3) int64
    moves: np.ndarray  # (R, P) move ids, each row padded with the robot's park move
    costs: np.ndarray  # (R,) moves before parking
    conflicts: np.ndarray  # (R, R) first conflict time, -1 for none
    mdds: list  # per robot: the node at each time where every optimal path must be, else -1
    layers: list  # per robot: its MDD, (cost + 1, V) uint8, or None (merged robots)
    partner: np.ndarray  # (R,) the robot each one is merged with (planned jointly), -1 for none
    splits: np.ndarray  # (R, R) conflicts between each pair split on along the path from the root
    h: int = 0  # admissible heuristic on top of the cost
    sets: dict = field(default_factory=dict)  # (i, j) -> mutual_sets of their conflict, for the current paths
    h_exact: bool = False  # whether h was computed for this node (else inherited)

    @property
    def n_conflicts(self) -> int:
        return int(np.count_nonzero(self.conflicts >= 0)) // 2


def _max_matching(weights: dict[tuple[int, int], int], n: int) -> int:
    """Largest total weight of disjoint pairs (a lower bound on a weighted vertex cover)."""
    best: dict[int, int] = {}

    def go(free: int) -> int:
        if free in best:
            return best[free]
        if free == 0:
            return 0
        i = (free & -free).bit_length() - 1
        rest = free & ~(1 << i)
        value = go(rest)
        for j in range(n):
            if rest >> j & 1 and (i, j) in weights:
                value = max(value, weights[i, j] + go(rest & ~(1 << j)))
        best[free] = value
        return value

    return go((1 << n) - 1)


_NO_LAYERS = np.zeros((0, 0), dtype=np.uint8)


def _layers(node: _Node, r: int) -> np.ndarray:
    """Robot ``r``'s MDD layers, empty when it has none (a merged robot)."""
    layers = node.layers[r]
    return _NO_LAYERS if layers is None else layers


class _LowLevelLimit(Exception):
    """A single-robot (or pair) search reached its expansion bound: the search stops, honestly."""


@dataclass(eq=False)
class _CBS:
    """One CBS run over ``robots`` (problem robot ids)."""

    search: Search
    objective: str
    robots: list
    max_nodes: int
    time_limit: float
    heuristic: str = "cg"
    merge_after: int | None = None
    pair_memo: dict = field(default_factory=dict)
    generated: int = 0
    expanded: int = 0
    merges: int = 0
    hit_limit: bool = False

    def __post_init__(self) -> None:
        self.R = len(self.robots)
        self.problem = self.search.problem
        self.park = self.search.park[self.robots]

    # -- costs and conflicts ---------------------------------------------------

    def g(self, node: _Node) -> int:
        return int(node.costs.sum()) if self.objective == "sum" else int(node.costs.max())

    def key(self, node: _Node) -> tuple:
        """Open-list order: lower bound, then conflicting pairs (then sum of costs for makespan)."""
        lb = self.g(node) + node.h if self.objective == "sum" else max(self.g(node), node.h)
        return (lb, node.n_conflicts) if self.objective == "sum" else (lb, node.n_conflicts, int(node.costs.sum()))

    def move_at(self, node: _Node, r: int, t: int) -> int:
        return int(node.moves[r, t]) if t < node.costs[r] else int(self.park[r])

    # -- the low level -----------------------------------------------------------

    def store(self, node: _Node, r: int, moves: np.ndarray, layers: np.ndarray | None) -> None:
        tab = self.search.table
        L = len(moves)
        if L > node.moves.shape[1]:
            grown = np.repeat(self.park[:, None], max(L, 2 * node.moves.shape[1]), axis=1)
            grown[:, :node.moves.shape[1]] = node.moves
            node.moves = grown
        node.moves[r, :L] = moves
        node.moves[r, L:] = self.park[r]
        node.costs[r] = L
        node.mdds[r] = np.full(L + 1, -1, dtype=np.int64) if layers is None else K.mdd_singletons(layers)
        node.layers[r] = layers
        K.conflict_row(node.moves, node.costs, self.park, r, tab.ptr, tab.ids, node.conflicts[r])
        node.conflicts[:, r] = node.conflicts[r]

    def found(self, status: int, expansions: int) -> bool:
        """Count one low-level search; whether it found a path (a search stopped by its bound stops CBS)."""
        self.search.calls += 1
        self.search.expansions += expansions
        if status == K.LIMIT:
            raise _LowLevelLimit
        return status == K.FOUND

    def replan_merged(self, node: _Node, a: int, b: int) -> bool:
        """Replace the paths of merged robots ``a`` and ``b`` by a jointly optimal pair."""
        s, tab, p = self.search, self.search.table, self.problem
        ra, rb = self.robots[a], self.robots[b]
        cons = [node.cons[a], node.cons[b]]
        pa, pb, status, n = K.replan_pair(
            s.move_ptr, s.move_dst, *tab.kernel_arrays,
            s.h[ra], s.h[rb], int(p.starts[ra]), int(p.starts[rb]), int(p.goals[ra]), int(p.goals[rb]),
            cons[0], cons[1], node.moves, node.costs, self.park, a, b, self.objective == "sum", s.max_expansions)
        if not self.found(status, n):
            return False
        for x, path, robot in ((a, pa, ra), (b, pb, rb)):
            cost = int(np.max(np.flatnonzero(path != p.goals[robot]), initial=-1)) + 1
            self.store(node, x, s.moves_of(path[:cost + 1]), None)
        return True

    def replan(self, node: _Node, r: int) -> bool:
        """Replace robot ``r``'s path in ``node`` by an optimal one under its constraints (with its partner's)."""
        if node.partner[r] >= 0:
            return self.replan_merged(node, r, int(node.partner[r]))
        s, tab, p = self.search, self.search.table, self.problem
        robot = self.robots[r]
        cons = node.cons[r]
        moves, layers, status, n = K.replan_robot(
            s.move_ptr, s.move_dst, *tab.kernel_arrays, s.h[robot], int(p.starts[robot]), int(p.goals[robot]),
            cons, node.moves, node.costs, self.park, r, s.max_expansions)
        if not self.found(status, n):
            return False
        self.store(node, r, moves, layers)
        return True

    # -- the high level ----------------------------------------------------------

    def root(self, base: list, given: _Node | None = None) -> _Node | None:
        R = self.R
        cons = [np.array(c, dtype=np.int64).reshape(-1, 3) for c in base]
        node = _Node(cons, np.repeat(self.park[:, None], 1, axis=1), np.zeros(R, dtype=np.int64),
                     np.full((R, R), -1, dtype=np.int64), [None] * R, [None] * R, np.full(R, -1, dtype=np.int64),
                     np.zeros((R, R), dtype=np.int64))
        if given is not None:  # optimal paths under the base constraints, from the caller
            node.moves, node.costs, node.mdds, node.layers = given
            for r in range(R):
                K.conflict_row(node.moves, node.costs, self.park, r, self.search.table.ptr, self.search.table.ids,
                               node.conflicts[r])
            return node
        for r in range(R):  # planned in order: earlier ones steer the tie-breaks of later ones
            if not self.replan(node, r):
                return None
        return node

    def child(self, parent: _Node, added: tuple, replan: list[int]) -> _Node | None:
        extra: list[list] = [[] for _ in range(self.R)]
        for who, kind, t, item in added:
            for r in ([who] if who >= 0 else [r for r in range(self.R) if r != -1 - who]):
                extra[r].append((kind, t, item))
        cons = [np.concatenate([c, np.array(e, dtype=np.int64)]) if e else c for c, e in zip(parent.cons, extra)]
        node = _Node(cons, parent.moves.copy(), parent.costs.copy(), parent.conflicts.copy(), list(parent.mdds),
                     list(parent.layers), parent.partner, parent.splits)
        self.generated += 1
        done: set[int] = set()
        for r in replan:
            if r in done:
                continue
            if not self.replan(node, r):
                return None
            done |= {r, int(node.partner[r])}
        node.sets = {ij: v for ij, v in parent.sets.items() if ij[0] not in done and ij[1] not in done}
        # path-max: the child's bound never falls below its parent's
        node.h = max(0, parent.h - (self.g(node) - self.g(parent))) if self.objective == "sum" else parent.h
        return node

    def split(self, node: _Node, i: int, j: int) -> list[tuple[tuple, list[int]]]:
        """The two children's added constraints and the robots each must replan."""
        tab = self.search.table
        t = int(node.conflicts[i, j])
        parked = [r for r in (i, j) if t >= node.costs[r]]
        if parked:
            a = parked[0]
            m = self.move_at(node, a, t)
            banned = (tab.ids, tab.ptr[m], tab.ptr[m + 1])
            first = ((a, FINISH_AFTER, t, 0),)
            second = ((a, FINISH_BY, t, 0), (-1 - a, K.AVOID_MOVE_FROM, t, m))
            others = [k for k in range(self.R) if k != a and any(
                K.contains(*banned, self.move_at(node, k, t2)) for t2 in range(t, max(t, int(node.costs[k])) + 1))]
            return [(first, [a]), (second, others)]
        return self.mutual_split(node, i, j, t)

    def mutual_sets(self, node: _Node, i: int, j: int, t: int) -> tuple:
        """The mutually incompatible move sets of a conflict, with its cardinality.

        Returns ``(cardinality, a, b, X, Y)``: cardinality counts the robots
        (0-2) whose every optimal move at ``t`` lies in its set, so that
        avoiding the set costs it at least one phase (see
        :func:`~coilbot.planning.mapf._kernels.conflict_sets`).
        """
        tab, s = self.search.table, self.search
        ri, rj = self.robots[i], self.robots[j]
        card, swapped, xs, ys = K.conflict_sets(
            tab.ptr, tab.ids, s.move_ptr, s.move_dst, tab.moves.src, self.move_at(node, i, t),
            self.move_at(node, j, t), _layers(node, i), _layers(node, j), s.from_start[ri], s.from_start[rj], t)
        return (card, j, i, xs, ys) if swapped else (card, i, j, xs, ys)

    def mutual_split(self, node: _Node, i: int, j: int, t: int) -> list[tuple[tuple, list[int]]]:
        """Child 1: ``a`` avoids every move of a set X at ``t``; child 2: ``b`` avoids a set Y at ``t``.

        Every move of X is incompatible with every move of Y, so no plan has
        both robots in their sets and every plan lies in one child or both.
        """
        _, a, b, xs, ys = node.sets.get((i, j)) or self.mutual_sets(node, i, j, t)
        first = tuple((a, K.NOT_MOVE, t, int(x)) for x in xs)
        second = tuple((b, K.NOT_MOVE, t, int(y)) for y in ys)
        return [(first, [a]), (second, [b])]

    def cardinality(self, node: _Node, i: int, j: int) -> int:
        """How many of the two robots (0-2) the split of their conflict surely costs a phase."""
        t = int(node.conflicts[i, j])
        if t >= node.costs[i] or t >= node.costs[j]:
            return self.cardinal(node, i, t) + self.cardinal(node, j, t)
        if (i, j) not in node.sets:
            node.sets[i, j] = self.mutual_sets(node, i, j, t)
        return node.sets[i, j][0]

    def cardinal(self, node: _Node, r: int, t: int) -> bool:
        """Whether every optimal path of ``r`` makes the same move at ``t`` (or ``r`` is parked)."""
        single = node.mdds[r]
        return bool(t >= node.costs[r] or (single[t] >= 0 and single[t + 1] >= 0))

    def pick_conflict(self, node: _Node) -> tuple[int, int]:
        """Cardinal conflicts first, then semi-cardinal, then the earliest."""
        c = node.conflicts
        ii, jj = np.nonzero(np.triu(c >= 0, 1))
        best, best_key = None, None
        for i, j in zip(ii.tolist(), jj.tolist()):
            t = int(c[i, j])
            key = (-self.cardinality(node, i, j), t, i, j)
            if best_key is None or key < best_key:
                best, best_key = (i, j), key
        return best

    # -- the heuristic -----------------------------------------------------------

    def pair_bound(self, node: _Node, i: int, j: int) -> int:
        """Lower bound on the pair's joint cost (sum or makespan) under the node's constraints."""
        key = (self.robots[i], self.robots[j], node.cons[i].tobytes(), node.cons[j].tobytes())
        if key not in self.pair_memo:
            sub = _CBS(self.search, self.objective, [self.robots[i], self.robots[j]], PAIR_NODES, np.inf,
                       heuristic="none")
            pair = [i, j]
            given = (node.moves[pair].copy(), node.costs[pair].copy(), [node.mdds[i], node.mdds[j]],
                     [node.layers[i], node.layers[j]])
            _, bound = sub.run([node.cons[i], node.cons[j]], given)
            self.pair_memo[key] = bound
        return self.pair_memo[key]

    def compute_h(self, node: _Node) -> None:
        c = node.conflicts
        ii, jj = np.nonzero(np.triu(c >= 0, 1))
        if self.heuristic == "cg":
            if self.objective != "sum":
                node.h_exact = True
                return
            # each cardinal conflict costs at least one of its two robots a phase
            edges = {}
            for i, j in zip(ii.tolist(), jj.tolist()):
                single = node.partner[i] < 0 and node.partner[j] < 0  # merged costs are joint, not separate
                if single and self.cardinality(node, i, j) == 2:
                    edges[i, j] = edges[j, i] = 1
            node.h, node.h_exact = max(node.h, _max_matching(edges, self.R) if edges else 0), True
            return
        if self.objective == "sum":
            excess = {}
            for i, j in zip(ii.tolist(), jj.tolist()):
                if node.partner[i] >= 0 or node.partner[j] >= 0:
                    continue  # merged costs are joint, not separate
                d = self.pair_bound(node, i, j) - int(node.costs[i] + node.costs[j])
                if d > 0:
                    excess[i, j] = excess[j, i] = d
            h = _max_matching(excess, self.R) if excess else 0
        else:
            h = max([self.pair_bound(node, i, j) for i, j in zip(ii.tolist(), jj.tolist())
                     if node.partner[i] < 0 and node.partner[j] < 0] + [0])
        node.h, node.h_exact = max(node.h, h), True

    # -- the search ---------------------------------------------------------------

    def run(self, base: list, given=None) -> tuple[_Node | None, int]:
        """Best-first search from constraints ``base`` (one tuple per robot).

        Returns the conflict-free optimal node (None when a bound stopped the
        search or no plan exists) and a lower bound on the optimum.
        """
        self.bound = 0
        try:
            return self._run(base, given)
        except _LowLevelLimit:
            self.hit_limit = True
            return None, self.bound

    def _run(self, base: list, given) -> tuple[_Node | None, int]:
        started = time.perf_counter()
        root = self.root(base, given)
        if root is None:
            return None, np.iinfo(np.int64).max
        tie = itertools.count()
        open_ = [(self.key(root), next(tie), root)]
        while open_:
            key, _, node = heapq.heappop(open_)
            self.bound = key[0]
            if node.n_conflicts == 0:
                return node, self.g(node)
            if self.heuristic != "none" and not node.h_exact:
                self.compute_h(node)
                if self.key(node) > key:
                    heapq.heappush(open_, (self.key(node), next(tie), node))
                    continue
            if self.generated >= self.max_nodes or time.perf_counter() - started > self.time_limit:
                self.hit_limit = True
                return None, key[0]
            self.expanded += 1
            i, j = self.pick_conflict(node)
            if self.merge_after is not None and node.partner[i] < 0 and node.partner[j] < 0 \
                    and node.splits[i, j] >= self.merge_after:
                merged = self.merge(node, i, j)
                if merged is not None:
                    if merged:
                        heapq.heappush(open_, (self.key(node), next(tie), node))
                    continue
            node.splits = node.splits.copy()
            node.splits[i, j] += 1
            node.splits[j, i] += 1
            children = []
            for added, replan in self.split(node, i, j):
                c = self.child(node, added, replan)
                if c is None:
                    continue
                if c.n_conflicts == 0 and self.key(c)[0] <= key[0]:
                    return c, self.g(c)  # as cheap as the best bound in the open list: optimal
                children.append(c)
            if self._bypass(node, children):
                heapq.heappush(open_, (self.key(node), next(tie), node))
                continue
            for c in children:
                heapq.heappush(open_, (self.key(c), next(tie), c))
        return None, np.iinfo(np.int64).max  # every branch infeasible

    def merge(self, node: _Node, i: int, j: int) -> bool | None:
        """Plan robots ``i`` and ``j`` jointly from now on (meta-agent CBS).

        Returns True when merged, False when the pair has no joint plan under
        the node's constraints (the node is pruned), None when the joint
        search is too large (``MERGE_EXPANSIONS``): the node stays as it was
        and the pair is not merged on this branch.
        """
        saved = (node.partner, node.moves.copy(), node.costs.copy(), node.conflicts.copy(), list(node.mdds),
                 list(node.layers))
        before = self.g(node)
        node.partner = node.partner.copy()
        node.partner[i], node.partner[j] = j, i
        bound, self.search.max_expansions = self.search.max_expansions, MERGE_EXPANSIONS
        try:
            ok = self.replan_merged(node, i, j)
        except _LowLevelLimit:
            node.partner, node.moves, node.costs, node.conflicts, node.mdds, node.layers = saved
            node.splits = node.splits.copy()
            node.splits[i, j] = node.splits[j, i] = -(1 << 40)  # never again on this branch
            return None
        finally:
            self.search.max_expansions = bound
        if ok and self.objective == "sum":
            # same constraints, same optimum: what the joint plan adds to the cost leaves the heuristic
            node.h = max(0, node.h - (self.g(node) - before))
        node.h_exact = False
        node.sets = {}
        self.merges += 1
        return ok

    def _bypass(self, node: _Node, children: list) -> bool:
        """Adopt a child's paths into ``node`` when it costs the same and conflicts less.

        The child's paths satisfy ``node``'s constraints (and one more), so
        ``node`` stays a valid constraint-tree node with the same cost.
        """
        for c in children:
            if self.g(c) == self.g(node) and c.n_conflicts < node.n_conflicts:
                changed = [r for r in range(self.R) if c.layers[r] is not node.layers[r]]
                node.moves, node.costs, node.conflicts = c.moves, c.costs, c.conflicts
                node.mdds, node.layers = list(c.mdds), list(c.layers)
                for r in changed:  # the child's MDD holds only the paths its extra constraint allows
                    self.remake_mdd(node, r)
                node.h_exact = False
                node.sets = {}
                return True
        return False

    def remake_mdd(self, node: _Node, r: int) -> None:
        """Robot ``r``'s MDD under ``node``'s own constraints (none for a merged robot)."""
        if node.partner[r] >= 0:
            node.layers[r], node.mdds[r] = None, np.full(int(node.costs[r]) + 1, -1, dtype=np.int64)
            return
        s, p, robot = self.search, self.problem, self.robots[r]
        layers = K.robot_mdd(s.move_ptr, s.move_dst, *s.table.kernel_arrays, s.h[robot], int(p.starts[robot]),
                             int(p.goals[robot]), node.cons[r], int(node.costs[r]))
        node.layers[r], node.mdds[r] = layers, K.mdd_singletons(layers)


def cbs_plan(
    problem: Problem,
    objective: str = "sum",
    *,
    max_nodes: int = MAX_NODES,
    time_limit: float = TIME_LIMIT,
    max_expansions: int = 1_000_000,
    heuristic: str = "cg",
    merge_after: int | None = MERGE_AFTER,
) -> JointPlan:
    """Optimal joint plan by Conflict-Based Search.

    Parameters
    ----------
    problem : Problem
    objective : {"sum", "makespan"}
        Sum of costs or makespan.
    max_nodes : int
        Bound on generated constraint-tree nodes.
    time_limit : float
        Bound on wall-clock seconds.
    max_expansions : int
        Bound on one single-robot search.
    heuristic : {"cg", "wdg", "none"}
        Admissible high-level heuristic: cardinal-conflict graph (cheap),
        weighted dependency graph (two-robot searches, stronger and dearer),
        or none.  The result is optimal either way.
    merge_after : int or None
        Plan two robots jointly (one low-level search in their joint space)
        once the search has split on their conflicts this many times along
        a branch; None never merges.  Optimal either way.

    Raises
    ------
    InfeasiblePlan
        ``reason="limit"`` when a bound stopped the search, ``"no_plan"``
        when every branch was proved infeasible.
    """
    check_objective(objective)
    if not (max_nodes >= 1 and time_limit > 0):
        raise BadInput(f"max_nodes must be >= 1 and time_limit > 0, got {max_nodes!r} and {time_limit!r}")
    warm_up()
    started = time.perf_counter()
    search = Search(problem, int(max_expansions))
    run = _CBS(search, objective, list(range(problem.n_robots)), int(max_nodes), float(time_limit),
               heuristic=heuristic, merge_after=merge_after)
    node, bound = run.run([()] * problem.n_robots)
    robots = list(range(problem.n_robots))
    if node is None and run.hit_limit:
        raise InfeasiblePlan(
            f"CBS found no plan for robots {robots} within its limits ({run.generated} nodes, "
            f"{time.perf_counter() - started:.3g} s; the optimum is at least {bound}); raise max_nodes/time_limit "
            "or use planner='prioritized'", robots, "limit")
    if node is None:
        raise InfeasiblePlan(
            f"no joint plan exists for robots {robots}: CBS proved every branch infeasible", robots, "no_plan")
    paths = [np.concatenate([[problem.starts[r]], search.move_dst[node.moves[r, :node.costs[r]]]])
             for r in robots]
    return make_plan(problem, paths, "cbs", True, objective, nodes_generated=run.generated,
                     nodes_expanded=run.expanded, low_level_calls=search.calls,
                     low_level_expansions=search.expansions, merges=run.merges,
                     seconds=time.perf_counter() - started)
