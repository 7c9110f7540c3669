"""Two robots under the slip model: the joint MDP, and joint against decoupled control."""

import numpy as np
import pytest

from coilbot.layout import WAYPOINT_ACTIONS
from coilbot.planning.mapf import Problem, SeparationRule, board_graph
from coilbot.planning.mapf.stochastic import FAIL, SUCCESS, compare_control, joint_slip_mdp

SLIP = {"move": 0.8, "none": 0.1, "side": 0.05}
RING = ("NE", "SE", "SW", "NW")
STEP = {"NE": (-1, 1), "SE": (1, 1), "SW": (1, -1), "NW": (-1, -1)}


def _reference_row(problem, n, u0, u1, a0, a1):
    """Next-state distribution of one joint state-action, straight from the slip model and the rule."""
    g = problem.graph
    size = 2 * n + 1
    node = {tuple(map(int, p)): k for k, p in enumerate(g.positions)}

    def outcomes(u, act):
        if act == "STAY":
            return [(u, 1.0)]
        r, c = map(int, g.positions[u])
        k = RING.index(act)
        out = []
        for a, p in ((act, SLIP["move"]), (RING[k - 1], SLIP["side"]), (RING[(k + 1) % 4], SLIP["side"])):
            r2, c2 = r + STEP[a][0], c + STEP[a][1]
            out.append((node[r2, c2] if 0 <= r2 < size and 0 <= c2 < size else None, p))
        out.append((u, SLIP["none"]))
        return out

    dist = {}
    goals = tuple(map(int, problem.goals))
    for d0, p0 in outcomes(u0, a0):
        for d1, p1 in outcomes(u1, a1):
            if d0 is None or d1 is None or not problem.rule.compatible((u0, d0), (u1, d1)):
                key = FAIL
            elif (d0, d1) == goals:
                key = SUCCESS
            else:
                key = f"{g.labels[d0]},{g.labels[d1]}"
            dist[key] = dist.get(key, 0.0) + p0 * p1
    return dist


def test_joint_mdp_matches_the_slip_model_and_the_rule():
    n = 3
    g = board_graph(n)
    problem = Problem.from_labels(SeparationRule(g, 3), [1, 25], [25, 1])
    mdp = joint_slip_mdp(problem, n)
    V = g.n_nodes
    assert mdp.n_states == V * V + 2 and mdp.n_actions == 25
    rng = np.random.default_rng(0)
    checked = 0
    while checked < 60:
        u0, u1 = (int(x) for x in rng.integers(0, V, 2))
        s = u0 * V + u1
        if mdp.terminal[s]:
            continue
        a = int(rng.integers(0, 25))
        a0, a1 = WAYPOINT_ACTIONS[a // 5], WAYPOINT_ACTIONS[a % 5]
        nxt, p, _ = mdp.successors(s, a)
        got = {mdp.states[j]: float(q) for j, q in zip(nxt, p)}
        ref = _reference_row(problem, n, u0, u1, a0, a1)
        assert got.keys() == ref.keys() and all(got[k] == pytest.approx(ref[k]) for k in ref)
        checked += 1


def test_single_step_success_probability_by_hand():
    # A 1x1 board: corners (0,0), (0,2), (2,0), (2,2) and the centre (1,1).  Robot 1 already
    # sits on its goal, corner (2,2) = state 5; robot 0 must step SE from (0,0) (state 1) to the
    # centre (state 3), sqrt(2) from robot 1 (allowed with k = 1).  Each try: 0.8 success, 0.1
    # no motion, 0.1 lost off the board (both neighbouring diagonals leave it).  Within H phases
    # success has probability 0.8 (1 - 0.1**H) / 0.9, for the joint and the decoupled controller.
    H = 5
    res = compare_control(1, [1, 5], [3, 5], separation=1, horizon=H)
    expect = 0.8 * (1 - 0.1**H) / 0.9
    assert res.joint_success == pytest.approx(expect, rel=1e-12)
    assert res.decoupled_success == pytest.approx(expect, rel=1e-12)


def test_joint_control_beats_decoupled_when_robots_must_pass():
    # Swapping opposite corners of a 4x4 board 4 lattice units apart: alone, each robot takes
    # the diagonal and they collide; the joint policy lets one wait or detour.
    res = compare_control(4, [1, 41], [41, 1], separation=4)
    assert res.joint_success > 0.5
    assert res.decoupled_success < 0.01 * res.joint_success
    assert res.to_json()["n_states"] == 41 * 41 + 2


def test_paper_rewards_may_prefer_waiting():
    # With -500 for a lost robot and -5 per phase, waiting for ever (-50) beats a crossing that
    # starts along the board's edge (10% loss per move there): the joint policy holds.
    res = compare_control(4, [1, 41], [41, 1], separation=4, rewards="paper")
    assert res.joint_success == 0.0
