"""Two robots under the slip model: joint control against decoupled control.

The joint MDP's state is the pair of the robots' waypoints; its action is
one waypoint action per robot (``WAYPOINT_ACTIONS`` × ``WAYPOINT_ACTIONS``,
labelled ``"NE,SW"``).  Each robot's outcome follows the single-robot slip
model of :mod:`coilbot.mdp.builders` independently (intended move 0.8, no
motion 0.1, each neighbouring diagonal 0.05; a move into an obstacle leaves
the robot where it was).  A phase *fails* (absorbing state ``"fail"``) when a
robot leaves the board or when the two realised moves break the rule
(``rule.compatible``, swept positions included); it *succeeds* (absorbing
``"success"``) when both robots stand on their goals.

:func:`compare_control` solves the joint MDP with coilbot's value iteration
and compares its policy with the decoupled one, each robot following its own
optimal single-robot policy (the stochastic waypoint MDP of its goal, solved
by value iteration) as if it were alone.  Both are evaluated exactly on the
same joint chain: the probability of success within ``horizon`` phases.

Rewards: ``"success"`` (default) pays 1 on success and nothing else with
γ = 0.99, so the policies maximise the (slightly discounted) probability of
success; ``"paper"`` uses the paper's −5 per phase, +500 on success, −500 on
failure (leaving the board), γ = 0.9.  With the paper's rewards a controller
facing a risky crossing may prefer to wait for ever (−50) to a likely −500:
the slip model loses a robot at the board's edge with probability 0.1 per
move along it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, Lattice
from coilbot.mdp.builders import PAPER_SLIP, slip_outcomes, waypoint_mdp
from coilbot.mdp.model import TabularMDP
from coilbot.planning import policy_evaluation, value_iteration
from coilbot.planning.mapf.graph import Graph, board_graph
from coilbot.planning.mapf.problem import Problem
from coilbot.planning.mapf.rules import DEFAULT_SEPARATION, SeparationRule, conflict_table

#: Labels of the two absorbing states, after the V**2 pair states.
SUCCESS, FAIL = "success", "fail"

_A = len(WAYPOINT_ACTIONS)

#: Reward sets: (per phase, success, failure, gamma).
REWARDS: dict[str, tuple[float, float, float, float]] = {
    "success": (0.0, 1.0, 0.0, 0.99),
    "paper": (-5.0, 500.0, -500.0, 0.9),
}


def _single_outcomes(graph: Graph, n: int, slip) -> tuple[np.ndarray, np.ndarray]:
    """Per node and action: up to 4 outcomes (node id, −1 off the board) and their probabilities."""
    lat = Lattice(n)
    model = slip_outcomes(lat, [a for a in WAYPOINT_ACTIONS if a != "STAY"], "stochastic", slip)
    index = {tuple(map(int, p)): k for k, p in enumerate(graph.positions)}
    V = graph.n_nodes
    dst = np.full((V, _A, 4), -1, dtype=np.int64)
    prob = np.zeros((V, _A, 4))
    for u in range(V):
        r, c = map(int, graph.positions[u])
        for a, act in enumerate(WAYPOINT_ACTIONS):
            for k, (point, p) in enumerate(model(r, c, act)):
                if point is None or not lat.contains(*point):
                    dst[u, a, k] = -1  # off the board: lost
                else:
                    dst[u, a, k] = index.get(tuple(point), u)  # an obstacle stops the robot where it was
                prob[u, a, k] = p
    return dst, prob


def joint_slip_mdp(problem: Problem, n: int, *, slip=PAPER_SLIP, step_reward: float = -5.0,
                   goal_reward: float = 500.0, fail_reward: float = -500.0, gamma: float = 0.9) -> TabularMDP:
    """The joint MDP of two robots on an ``n``×``n`` board under the slip model.

    Parameters
    ----------
    problem : Problem
        Two robots on the board's waypoint graph (:func:`board_graph`) and the rule.
    n : int
        Coils per side of that board.
    slip : (float, float, float)
        Intended move, no motion, each neighbouring diagonal.
    step_reward, goal_reward, fail_reward, gamma : float
        Rewards and discount (the paper's defaults).

    Returns
    -------
    TabularMDP
        ``V**2 + 2`` states: pair ``(u0, u1)`` at index ``u0 * V + u1``
        (labelled ``"s0,s1"`` in paper numbers), then ``"success"`` and
        ``"fail"``; 25 joint actions.
    """
    if problem.n_robots != 2:
        raise BadInput(f"the joint slip MDP is built for 2 robots, got {problem.n_robots}")
    graph = problem.graph
    if graph.n_nodes != Lattice(n).n_waypoints - len(graph.obstacles):
        raise BadInput(f"the problem's graph is not the waypoint graph of a {n}x{n} board")
    V = graph.n_nodes
    tab = conflict_table(problem.rule)
    mv = tab.moves
    incompatible = np.zeros((mv.n_moves, mv.n_moves), dtype=bool)
    rows = np.repeat(np.arange(mv.n_moves), np.diff(tab.ptr))
    incompatible[rows, tab.ids] = True
    dst, prob = _single_outcomes(graph, n, slip)
    success, fail = V * V, V * V + 1
    g0, g1 = (int(x) for x in problem.goals)
    s_all, a_all, n_all, p_all = [], [], [], []
    u1 = np.arange(V)
    for u0 in range(V):
        # every (u1, a0, a1, k0, k1) at once for this u0
        d0 = dst[u0][None, :, None, :, None]  # (1, A, 1, 4, 1)
        p0 = prob[u0][None, :, None, :, None]
        d1 = dst[u1][:, None, :, None, :]  # (V, 1, A, 1, 4)
        p1 = prob[u1][:, None, :, None, :]
        shape = (V, _A, _A, 4, 4)
        d0, d1 = np.broadcast_to(d0, shape), np.broadcast_to(d1, shape)
        p = (p0 * p1).reshape(-1)
        src1 = np.broadcast_to(u1[:, None, None, None, None], shape).reshape(-1)
        d0f, d1f = d0.reshape(-1), d1.reshape(-1)
        keep = p > 0
        lost = (d0f < 0) | (d1f < 0)
        m0 = _move_ids(mv, np.full_like(d0f, u0), d0f)
        m1 = _move_ids(mv, src1, d1f)
        clash = ~lost & incompatible[np.maximum(m0, 0), np.maximum(m1, 0)]
        nxt = np.where(lost | clash, fail, d0f * V + d1f)
        nxt = np.where(~lost & ~clash & (d0f == g0) & (d1f == g1), success, nxt)
        a_idx = np.broadcast_to((np.arange(_A)[:, None] * _A + np.arange(_A)[None, :])[None, :, :, None, None],
                                shape).reshape(-1)
        s_all.append((u0 * V + src1)[keep])
        a_all.append(a_idx[keep])
        n_all.append(nxt[keep])
        p_all.append(p[keep])
    s, a, nx, p = (np.concatenate(x) for x in (s_all, a_all, n_all, p_all))
    s, a, nx, p = _aggregate(s, a, nx, p, V * V + 2)
    r = np.where(nx == success, goal_reward, np.where(nx == fail, fail_reward, step_reward))
    terminal = np.zeros(V * V + 2, dtype=bool)
    terminal[[success, fail, g0 * V + g1]] = True
    terminal[np.arange(V) * (V + 1)] = True  # both robots on one node: never reached
    lab = graph.labels
    labels = [f"{lab[i]},{lab[j]}" for i in range(V) for j in range(V)] + [SUCCESS, FAIL]
    actions = [f"{x},{y}" for x in WAYPOINT_ACTIONS for y in WAYPOINT_ACTIONS]
    live = ~terminal[s]
    return TabularMDP.from_transitions(V * V + 2, _A * _A, s[live], a[live], nx[live], p[live], r[live],
                                       gamma=gamma, terminal=terminal, states=labels, actions=actions,
                                       name=f"joint-slip-{n}x{n}")


def _move_ids(mv, src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Move ids of (src, dst) node pairs (−1 where dst is −1)."""
    out = np.full(len(src), -1, dtype=np.int64)
    ok = dst >= 0
    lo = mv.ptr[src[ok]]
    # every node has at most 5 moves: look for dst among them
    hit = np.full(ok.sum(), -1, dtype=np.int64)
    for k in range(5):
        m = lo + k
        inside = m < mv.ptr[src[ok] + 1]
        match = inside & (mv.dst[np.minimum(m, mv.n_moves - 1)] == dst[ok])
        hit = np.where(match & (hit < 0), m, hit)
    out[ok] = hit
    return out


def _aggregate(s, a, nx, p, S):
    """Sum the probabilities of repeated (s, a, s') triples."""
    AA = _A * _A
    key = (s * AA + a) * S + nx
    order = np.argsort(key, kind="stable")
    key, p = key[order], p[order]
    uniq, start = np.unique(key, return_index=True)
    total = np.add.reduceat(p, start)
    sa = uniq // S
    return sa // AA, sa % AA, uniq % S, total


@dataclass(frozen=True)
class ControlComparison:
    """Success probabilities of joint and decoupled control under slip.

    Attributes
    ----------
    joint_success, decoupled_success : float
        Probability that both robots stand on their goals within
        ``horizon`` phases without a failure, from the start.
    horizon : int
        Phases counted.
    n_states : int
        States of the joint MDP.
    joint_policy, decoupled_policy : ndarray of int, shape (S,)
        Joint action index per joint state.
    """

    joint_success: float
    decoupled_success: float
    horizon: int
    n_states: int
    joint_policy: np.ndarray
    decoupled_policy: np.ndarray

    def to_json(self) -> dict:
        """The result as a JSON object."""
        return {"joint_success": self.joint_success, "decoupled_success": self.decoupled_success,
                "horizon": self.horizon, "n_states": self.n_states}


def success_probability(mdp: TabularMDP, policy: np.ndarray, start: int, horizon: int) -> float:
    """Probability of entering ``"success"`` within ``horizon`` phases from ``start`` under ``policy``."""
    T = mdp.transitions
    success = mdp.state_index(SUCCESS)
    hit = (T.indices == success).astype(float)  # reward 1 on entering success, 0 elsewhere
    indicator = TabularMDP(T, hit, mdp.terminal, 1.0, mdp.states, mdp.actions, name=f"{mdp.name}-success")
    # one sweep per phase; stopping early only once nothing changes by 1e-13 any more
    res = policy_evaluation(indicator, policy, max_iter=int(horizon), theta=1e-13)
    return float(res.V[start])


def decoupled_policy(problem: Problem, n: int, *, slip=PAPER_SLIP, step_reward: float = -5.0,
                     goal_reward: float = 500.0, edge_reward: float = -500.0, gamma: float = 0.9) -> np.ndarray:
    """Joint policy of two robots each following its own optimal single-robot slip policy.

    Each robot's policy solves the stochastic waypoint MDP (its own goal, the
    board's obstacles, no other robot; the given rewards, leaving the board
    paying ``edge_reward``) by value iteration; a robot on its goal stays.
    Returns the joint action index per joint state.
    """
    graph = problem.graph
    per_robot = []
    stay = WAYPOINT_ACTIONS.index("STAY")
    for i in range(2):
        mdp = waypoint_mdp(n, "stochastic", goal=int(graph.labels[problem.goals[i]]), obstacles=graph.obstacles,
                           slip=slip, step_reward=step_reward, goal_reward=goal_reward, edge_reward=edge_reward,
                           gamma=gamma)
        res = value_iteration(mdp)
        act = res.policy[graph.labels - 1].copy()  # waypoint states are paper numbers 1..W at index k - 1
        act[problem.goals[i]] = stay
        per_robot.append(act)
    joint = per_robot[0][:, None] * _A + per_robot[1][None, :]
    return np.concatenate([joint.reshape(-1), [0, 0]]).astype(np.int64)


def compare_control(n: int, starts, goals, *, separation: float = DEFAULT_SEPARATION, obstacles=(),
                    slip=PAPER_SLIP, horizon: int = 200, rewards: str = "success") -> ControlComparison:
    """Joint MDP control against decoupled control for two robots under slip.

    Parameters
    ----------
    n : int
        Coils per side.
    starts, goals : sequence of two ints
        Paper state numbers.
    separation : float
        Separation rule, lattice units.
    obstacles : sequence of int
        Blocked states.
    slip : (float, float, float)
        The slip model.
    horizon : int
        Phases within which success counts.
    rewards : {"success", "paper"}
        Reward set of both controllers (see the module docstring).
    """
    if rewards not in REWARDS:
        raise BadInput(f"rewards must be one of {', '.join(REWARDS)}, got {rewards!r}")
    step, win, lose, gamma = REWARDS[rewards]
    graph = board_graph(n, obstacles)
    problem = Problem.from_labels(SeparationRule(graph, separation), starts, goals)
    mdp = joint_slip_mdp(problem, n, slip=slip, step_reward=step, goal_reward=win, fail_reward=lose, gamma=gamma)
    joint = value_iteration(mdp).policy
    decoupled = decoupled_policy(problem, n, slip=slip, step_reward=step, goal_reward=win, edge_reward=lose,
                                 gamma=gamma)
    V = graph.n_nodes
    start = int(problem.starts[0]) * V + int(problem.starts[1])
    return ControlComparison(
        success_probability(mdp, joint, start, horizon), success_probability(mdp, decoupled, start, horizon),
        int(horizon), mdp.n_states, joint, decoupled,
    )
