"""Tabular learners for several robots: independent Q-learning / SARSA per robot, and a joint-action learner.

The world is the multi-robot waypoint task of :mod:`coilbot.envs.multi_core`
(deterministic moves in lock-step phases, the move rule's conflict modes,
the same rewards as :class:`coilbot.envs.multi.MultiWaypointEnv`), with
fixed goals and starts drawn uniformly from a list of start configurations
(:class:`JointTask`).

**Independent learners** (:func:`independent_learning`).  Every robot
``i`` keeps its own table ``Q_i(s_i, a_i)`` and learns from its own reward
as if the others were part of the environment (Tan 1993).  Its state
``s_i``:

* ``"joint"``: its own node and the other robots' nodes,
  ``s_i = n_i + V n_j1 + V^2 n_j2 + ...`` (others in robot order), so
  ``V^R`` states per table: 1,681 for two robots on 4×4, 70,225 on 11×11;
* ``"own"``: its own node only (``V`` states): blind to the others, which
  the rule then has to keep apart.

``observe="auto"`` picks ``"joint"`` while ``V^R`` is at most
:data:`MAX_JOINT_STATES` (about 1e6: 2 robots on boards up to 22×22, 3
robots up to 6×6, 4 robots up to 3×3), ``"own"`` beyond.  The readable loop
is :func:`independent_td_reference`; the compiled twin
:func:`coilbot.tabular._multi_kernels.independent_td_many` is the default
and gives the same tables bit for bit.

**Joint-action learner** for two robots (:func:`joint_action_learning`):
the pair as one agent over the 25 joint actions on the joint MDP
(:func:`joint_mdp`, team reward = the sum of the two robots' rewards),
learned by coilbot's single-robot Q-learning or SARSA
(:mod:`coilbot.tabular.td`, its kernels unchanged).

Greedy joint roll-outs of either (:func:`rollout` of ``result.actions``) give
joint plans to compare with the planners'.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from coilbot import _checks
from coilbot.envs.multi_core import CONFLICT_MODES, OFF, STAY, JointBoard, Rewards, joint_step
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS
from coilbot.tabular import _multi_kernels as MK
from coilbot.tabular.common import seed_keys
from coilbot.tabular.rng import CounterStream
from coilbot.tabular.schedules import MODE_EPISODE, as_schedule, epsilon_greedy, linear

#: Largest table of the ``"joint"`` state encoding, states per robot.
MAX_JOINT_STATES = 1 << 20

#: Observation encodings of the independent learners.
OBSERVATIONS: tuple[str, ...] = ("auto", "joint", "own")

METHODS = {"sarsa": MK.SARSA, "q-learning": MK.Q_LEARNING}


def valid_starts(board: JointBoard, n_robots: int, *, limit: int = 100_000, rng=0) -> np.ndarray:
    """Joint start configurations the rule allows (pairwise compatible holds), shape (K, R).

    Every configuration of distinct nodes when there are at most ``limit``
    of them (enumerated, in lexicographic order), else ``limit`` drawn with
    :func:`~coilbot.planning.mapf.problem.random_placement` from ``rng``.
    """
    from coilbot.planning.mapf.problem import random_placement

    V, table = board.n_nodes, board.table
    holds = board.graph.moves.hold(np.arange(V))
    ok2 = np.ones((V, V), dtype=bool)
    for u in range(V):
        bad = table.conflicts(int(holds[u]))
        ok2[u, board.graph.moves.src[bad[np.isin(bad, holds)]]] = False
    np.fill_diagonal(ok2, False)
    if V ** n_robots <= 4 * limit:
        rows = [np.array([u]) for u in range(V)]
        for _ in range(n_robots - 1):
            rows = [np.append(r, v) for r in rows for v in range(V) if ok2[r, v].all()]
        out = np.array(rows, dtype=np.int64).reshape(-1, n_robots)
        if len(out) <= limit:
            return out
    rng = np.random.default_rng(rng)
    draws = [random_placement(board.rule, n_robots, rng) for _ in range(limit)]
    return np.array([d for d in draws if d is not None], dtype=np.int64).reshape(-1, n_robots)


@dataclass(frozen=True, eq=False)
class JointTask:
    """Robots with fixed goals and a list of start configurations on a :class:`JointBoard`.

    Parameters
    ----------
    board : JointBoard
    goals : array_like of int, shape (R,)
        Goal node ids.
    starts : array_like of int, shape (K, R)
        Start configurations (node ids); each episode starts from one drawn uniformly.
    rewards : Rewards
    on_conflict : {"hold", "penalise", "end"}
    max_steps : int
        Phases per episode.
    """

    board: JointBoard
    goals: np.ndarray
    starts: np.ndarray
    rewards: Rewards = field(default_factory=Rewards)
    on_conflict: str = "hold"
    max_steps: int = 50

    def __post_init__(self) -> None:
        goals = np.asarray(self.goals, dtype=np.int64).reshape(-1)
        starts = np.asarray(self.starts, dtype=np.int64)
        if starts.ndim == 1:
            starts = starts[None]
        V = self.board.n_nodes
        if starts.ndim != 2 or starts.shape[1] != len(goals) or len(starts) == 0:
            raise BadInput(f"starts must have shape (K, {len(goals)}) (one node per robot), got {starts.shape}")
        if min(goals.min(), starts.min()) < 0 or max(goals.max(), starts.max()) >= V:
            raise BadInput(f"starts and goals must be node ids in 0..{V - 1}")
        _checks.choice(self.on_conflict, "on_conflict", CONFLICT_MODES)
        _checks.positive_int(self.max_steps, "max_steps")
        for name, arr in (("goals", goals), ("starts", starts)):
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def n_robots(self) -> int:
        """Number of robots."""
        return len(self.goals)

    def step(self, nodes, actions) -> dict:
        """One phase (:func:`~coilbot.envs.multi_core.joint_step`)."""
        return joint_step(self.board, self.rewards, nodes, self.goals, actions, self.on_conflict)

    @cached_property
    def world(self) -> tuple:
        """The arrays the compiled kernels take (see :func:`~coilbot.tabular._multi_kernels.independent_td_many`)."""
        t = self.board.table
        K = len(self.starts)
        return (self.board.target, self.board.move_id, t.ptr, t.ids, CONFLICT_MODES.index(self.on_conflict),
                self.rewards.as_array, self.goals, self.starts, np.arange(1, K + 1, dtype=np.float64) / K)


def resolve_observe(observe: str, n_nodes: int, n_robots: int) -> bool:
    """Whether the independent learners see the joint state (``"auto"``: while ``V^R <= MAX_JOINT_STATES``)."""
    _checks.choice(observe, "observe", OBSERVATIONS)
    joint_size = n_nodes ** n_robots
    if observe == "joint" and joint_size > MAX_JOINT_STATES:
        raise BadInput(f"the joint encoding needs V^R = {n_nodes}^{n_robots} = {joint_size:,} states per robot, "
                       f"more than {MAX_JOINT_STATES:,}; use observe='own' or fewer robots")
    return observe == "joint" or (observe == "auto" and joint_size <= MAX_JOINT_STATES)


def encode(nodes, i: int, V: int, joint: bool) -> int:
    """State index of robot ``i`` (see the module docstring)."""
    s, w = int(nodes[i]), V
    if joint:
        for j, n in enumerate(nodes):
            if j != i:
                s += int(n) * w
                w *= V
    return s


def independent_td_reference(task: JointTask, method: str, Q: np.ndarray, *, alpha: np.ndarray, epsilon: np.ndarray,
                             gamma: float, joint: bool, key: int) -> tuple:
    """The readable loop of independent TD control on one seed; ``Q`` (R, S, A) is updated in place.

    Draws, per episode: one for the start configuration; per action choice
    two (ε-greedy), robots in order.  Q-learning chooses every robot's
    action at the start of each phase; SARSA chooses the first actions at the
    start of the episode and each next action after the phase (none after
    the last).

    Returns
    -------
    returns (E,), lengths (E,), success (E,) bool
    """
    R, S, A = Q.shape
    V, E = task.board.n_nodes, len(epsilon)
    rng = CounterStream(key)
    K = len(task.starts)
    start_cum = np.arange(1, K + 1, dtype=np.float64) / K
    returns, lengths, success = np.zeros(E), np.zeros(E, dtype=np.int64), np.zeros(E, dtype=bool)

    def choose(states, eps):
        return np.array([epsilon_greedy(Q[i, states[i]], eps, rng.uniform(), rng.uniform()) for i in range(R)])

    for e in range(E):
        eps, step_size = float(epsilon[e]), float(alpha[e])
        nodes = task.starts[int(np.searchsorted(start_cum, rng.uniform(), side="right").clip(max=K - 1))]
        s = [encode(nodes, i, V, joint) for i in range(R)]
        a = choose(s, eps) if method == "sarsa" else None
        G, t, ok = 0.0, 0, False
        while t < task.max_steps:
            if method == "q-learning":
                a = choose(s, eps)
            out = task.step(nodes, a)
            nodes, r, done, ok = out["nodes"], out["reward"], out["terminated"], out["success"]
            s2 = [encode(nodes, i, V, joint) for i in range(R)]
            a2 = choose(s2, eps) if method == "sarsa" and not done else None
            discount = 0.0 if done else gamma
            for i in range(R):
                G += r[i]
                if method == "sarsa":
                    q_next = Q[i, s2[i], a2[i]] if not done else Q[i, s2[i], 0]
                else:
                    q_next = max(Q[i, s2[i]])
                q = Q[i, s[i], a[i]]
                Q[i, s[i], a[i]] = q + step_size * (r[i] + discount * q_next - q)
            t += 1
            s, a = s2, a2
            if done:
                break
        returns[e], lengths[e], success[e] = G, t, ok
    return returns, lengths, success


@dataclass(frozen=True, eq=False)
class MultiLearnResult:
    """Outcome of one multi-robot learning run.

    Attributes
    ----------
    algo : str
    Q : ndarray, shape (R, S, A) (independent) or (S, 25) (joint-action)
    joint : bool
        Whether the states are joint (independent learners) — always True for the joint-action learner.
    returns, lengths : ndarray, shape (E,)
        Team return (sum over robots) and phases of each episode.
    success : ndarray of bool, shape (E,)
        Joint success of each training episode (empty for the joint-action
        learner, whose single-robot kernel does not record it).
    seed : int or None
    task : JointTask
    """

    algo: str
    Q: np.ndarray
    joint: bool
    returns: np.ndarray
    lengths: np.ndarray
    success: np.ndarray
    seed: int | None
    task: JointTask

    @property
    def total_steps(self) -> int:
        """Env steps (phases) over all episodes."""
        return int(self.lengths.sum())

    def actions(self, nodes) -> np.ndarray:
        """Greedy action of every robot at the joint configuration ``nodes`` (first maximum), shape (R,)."""
        V = self.task.board.n_nodes
        if self.algo.startswith("joint-"):
            s = int(nodes[0]) + V * int(nodes[1])
            a = int(np.argmax(self.Q[s]))
            return np.array(divmod(a, len(WAYPOINT_ACTIONS)), dtype=np.int64)
        return np.array([int(np.argmax(self.Q[i, encode(nodes, i, V, self.joint)])) for i in range(len(nodes))])


def _defaults(alpha, epsilon):
    """α and ε, by default linear 0.5 -> 0.01 and 1 -> 0 over the run (see :func:`independent_learning`)."""
    return (linear(0.5, 0.01) if alpha is None else alpha), (linear(1.0, 0.0) if epsilon is None else epsilon)


def _schedules(episodes, alpha, epsilon):
    alpha, epsilon = _defaults(alpha, epsilon)
    E = _checks.positive_int(episodes, "episodes")
    alpha = as_schedule(alpha, "alpha")
    if alpha.mode != MODE_EPISODE:
        raise BadInput("the multi-robot learners take a constant or per-episode alpha schedule")
    return E, alpha.per_episode(E), as_schedule(epsilon, "epsilon", allow_step=False).per_episode(E)


def independent_learning(task: JointTask, *, method: str = "q-learning", episodes: int = 200_000, alpha=None,
                         epsilon=None, gamma: float = 0.8, observe: str = "auto", q_init: float = 0.0, seed=0,
                         seeds=None, engine: str = "compiled"):
    """Independent Q-learning or SARSA, one table per robot.

    Parameters
    ----------
    task : JointTask
    method : {"q-learning", "sarsa"}
    episodes : int
    alpha, epsilon : float or Schedule
        Step size (default linear from 0.5 to 0.01) and exploration (default
        linear from 1 to 0) over the run: the other robots' exploration is
        noise in each robot's targets, and both must fade for the greedy
        joint policy to settle (with constant ε = 0.05 and α = 0.5 the 4×4
        instances of the tests end 1.5× CBS's makespan on average).
    gamma : float
        Discount (0.8: a phase saved is worth more than under 0.95, which
        left 3 % longer joint paths in the same budget).
    observe : {"auto", "joint", "own"}
        State encoding (see the module docstring).
    q_init : float
    seed, seeds
        One seed, or several run side by side (a tuple of results).
    engine : {"compiled", "reference"}

    Returns
    -------
    MultiLearnResult, or a tuple of them when ``seeds`` is given.
    """
    _checks.choice(method, "method", tuple(METHODS))
    _checks.choice(engine, "engine", ("compiled", "reference"))
    gamma = _checks.in_range(gamma, "discount gamma", 0.0, 1.0)
    E, alpha_ep, eps_ep = _schedules(episodes, alpha, epsilon)
    R, V = task.n_robots, task.board.n_nodes
    joint = resolve_observe(observe, V, R)
    S, A = (V ** R if joint else V), len(WAYPOINT_ACTIONS)
    plain, keys = seed_keys(seed, seeds)
    Q0 = np.full((R, S, A), _checks.finite_float(q_init, "q_init"))
    results = []
    if engine == "compiled":
        Q = np.repeat(Q0[None], len(keys), axis=0)
        returns, lengths = np.zeros((len(keys), E)), np.zeros((len(keys), E), dtype=np.int64)
        success = np.zeros((len(keys), E), dtype=np.bool_)
        MK.independent_td_many(keys, task.world, METHODS[method], joint, alpha_ep, eps_ep, gamma, task.max_steps, Q,
                               returns, lengths, success)
        runs = [(Q[k], returns[k], lengths[k], success[k]) for k in range(len(keys))]
    else:
        runs = []
        for k in range(len(keys)):
            Q = Q0.copy()
            rets, lens, succ = independent_td_reference(task, method, Q, alpha=alpha_ep, epsilon=eps_ep, gamma=gamma,
                                                        joint=joint, key=int(keys[k]))
            runs.append((Q, rets, lens, succ))
    for (Q, rets, lens, succ), sd in zip(runs, plain):
        results.append(MultiLearnResult(f"independent-{method}", Q, joint, rets, lens, succ, sd, task))
    return tuple(results) if seeds is not None else results[0]


# -- the joint-action learner -------------------------------------------------------


def joint_mdp(task: JointTask, gamma: float = 0.95):
    """The two-robot task as one TabularMDP over joint states and the 25 joint actions.

    States ``u + V v`` for robot 0 on node ``u`` and robot 1 on node ``v``
    (every pair, reachable or not), then ``"success"`` and ``"lost"``
    (terminal; a phase that ends the episode without success, a robot off
    the board or a refused move under ``on_conflict="end"``, leads to
    ``"lost"``).  Action ``5 a0 + a1``.  Reward: the sum of the two robots'
    rewards of :func:`~coilbot.envs.multi_core.joint_step` (computed by its
    compiled twin).  Moves are deterministic: one successor per row.
    """
    import scipy.sparse as sp

    from coilbot.mdp.model import TabularMDP

    if task.n_robots != 2:
        raise BadInput(f"the joint-action learner is for 2 robots, got {task.n_robots}")
    V, A1 = task.board.n_nodes, len(WAYPOINT_ACTIONS)
    S, A = V * V + 2, A1 * A1
    nxt = np.empty((S, A), dtype=np.int64)
    rew = np.zeros((S, A))
    nxt[S - 2:] = np.arange(S - 2, S)[:, None]  # the terminal states absorb
    target, move_id, ptr, ids, mode, rw, goals, _, _ = task.world
    MK.fill_joint(target, move_id, ptr, ids, mode, rw, goals, nxt, rew)
    P = sp.csr_array((np.ones(S * A), nxt.reshape(-1), np.arange(S * A + 1)), shape=(S * A, S))
    terminal = np.zeros(S, dtype=bool)
    terminal[S - 2:] = True
    labels = tuple(f"{u},{v}" for v in range(V) for u in range(V)) + ("success", "lost")
    actions = tuple(f"{a},{b}" for a in WAYPOINT_ACTIONS for b in WAYPOINT_ACTIONS)
    return TabularMDP(P, rew.reshape(-1), terminal, gamma, labels, actions, name="joint two-robot waypoint task")


def joint_action_learning(task: JointTask, *, method: str = "q-learning", episodes: int = 200_000, alpha=None,
                          epsilon=None, gamma: float = 0.8, seed=0):
    """The joint-action learner of two robots: Q-learning or SARSA on :func:`joint_mdp` over 25 joint actions.

    Runs :func:`coilbot.tabular.q_learning` / :func:`coilbot.tabular.sarsa`
    (their compiled kernels) with a uniform start over the task's start
    configurations; same parameters as :func:`independent_learning`.
    """
    from coilbot.tabular.td import q_learning, sarsa

    _checks.choice(method, "method", tuple(METHODS))
    alpha, epsilon = _defaults(alpha, epsilon)
    mdp = joint_mdp(task, gamma)
    V = task.board.n_nodes
    start = np.zeros(mdp.n_states)
    np.add.at(start, task.starts[:, 0] + V * task.starts[:, 1], 1.0)
    learner = q_learning if method == "q-learning" else sarsa
    res = learner(mdp, episodes=episodes, alpha=alpha, epsilon=epsilon, start=start / start.sum(),
                  max_steps=task.max_steps, seed=seed)
    # the single-robot learners do not record where an episode ended: no per-episode success here
    return MultiLearnResult(f"joint-{method}", np.asarray(res.Q), True, res.returns, res.lengths,
                            np.zeros(0, dtype=bool), seed, task)


# -- greedy roll-outs -----------------------------------------------------------------


def rollout(task: JointTask, policy, start, *, max_steps: int | None = None) -> dict:
    """A joint roll-out of ``policy`` (joint nodes (R,) -> actions (R,)) from ``start`` (node ids (R,)).

    ``MultiLearnResult.actions`` is the greedy policy of a learned result.

    Returns
    -------
    dict
        ``paths`` (R, T + 1) node ids, ``success``, ``makespan`` (phases until
        every robot is on its goal, or T), ``moves`` (waypoint moves made),
        ``refused`` (refused moves), ``violations`` (rule-refused pairs of made moves).
    """
    nodes = np.asarray(start, dtype=np.int64).copy()
    limit = task.max_steps if max_steps is None else _checks.positive_int(max_steps, "max_steps")
    path, moves, refused, violations, ok = [nodes.copy()], 0, 0, 0, False
    for _ in range(limit):
        out = task.step(nodes, policy(nodes))
        moves += int(out["moved"].sum())
        refused += int(out["refused"].sum())
        violations += int(out["violations"])
        nodes = out["nodes"]
        path.append(nodes.copy())
        ok = out["success"]
        if out["terminated"]:
            break
    return {"paths": np.array(path).T, "success": bool(ok), "makespan": len(path) - 1, "moves": moves,
            "refused": refused, "violations": violations}


__all__ = ["JointTask", "MultiLearnResult", "rollout", "independent_learning", "joint_action_learning",
           "joint_mdp", "valid_starts", "OFF", "STAY"]
