"""Multi-robot tabular learners: compiled twins equal the readable code, IQL matches CBS on 4x4."""

from __future__ import annotations

import numpy as np
import pytest

from coilbot.envs.multi_core import CONFLICT_MODES, JointBoard, Rewards, joint_step
from coilbot.errors import BadInput
from coilbot.planning.mapf import Problem, cbs_plan, random_problem
from coilbot.tabular import _multi_kernels as MK
from coilbot.tabular.multi import (
    JointTask,
    independent_learning,
    joint_action_learning,
    joint_mdp,
    resolve_observe,
    rollout,
    valid_starts,
)

BOARD = JointBoard.build(4, separation=3)


def _task(seed=1, **kw):
    goals = random_problem(BOARD.rule, 2, seed).goals
    starts = valid_starts(BOARD, 2)
    starts = starts[np.any(starts != goals[None], axis=1)]
    return JointTask(BOARD, goals, starts, max_steps=40, **kw)


@pytest.mark.parametrize("mode", CONFLICT_MODES)
@pytest.mark.parametrize("cost", ["makespan", "sum"])
def test_compiled_phase_equals_joint_step(mode, cost):
    board = JointBoard.build(5, separation=3)
    rew = Rewards(cost=cost)
    t = board.table
    rng = np.random.default_rng(0)
    starts = valid_starts(board, 3, limit=500, rng=1)
    for k in range(300):
        src = starts[k % len(starts)]
        goals = starts[(k * 7 + 3) % len(starts)]
        act = rng.integers(0, 5, size=3)
        ref = joint_step(board, rew, src, goals, act, mode)
        dst, reward = np.empty(3, np.int64), np.empty(3)
        refused, lost = np.empty(3, np.bool_), np.empty(3, np.bool_)
        ok, done, viol = MK.phase(board.target, board.move_id, t.ptr, t.ids, CONFLICT_MODES.index(mode),
                                  rew.as_array, src, act, goals, dst, reward, refused, lost)
        assert np.array_equal(dst, ref["nodes"]) and np.array_equal(refused, ref["refused"])
        assert np.array_equal(lost, ref["lost"]) and viol == ref["violations"]
        assert (ok, done) == (ref["success"], ref["terminated"])
        assert np.array_equal(reward, ref["reward"])  # bit for bit


@pytest.mark.parametrize("method", ["q-learning", "sarsa"])
@pytest.mark.parametrize("observe", ["joint", "own"])
def test_compiled_learner_equals_reference_bit_for_bit(method, observe):
    task = _task(on_conflict="penalise")
    a = independent_learning(task, method=method, episodes=150, observe=observe, seed=4, engine="reference")
    b = independent_learning(task, method=method, episodes=150, observe=observe, seed=4, engine="compiled")
    assert np.array_equal(a.Q, b.Q) and np.array_equal(a.returns, b.returns)
    assert np.array_equal(a.lengths, b.lengths) and np.array_equal(a.success, b.success)
    assert a.Q.shape == (2, 41 ** 2 if observe == "joint" else 41, 5)
    assert np.any(a.Q != 0)


def test_independent_q_learning_matches_cbs_makespan_on_4x4():
    """Acceptance: joint success >= 99 % and makespan within 5 % of CBS's, from every allowed start."""
    task = _task()
    res = independent_learning(task, episodes=200_000, seed=0)
    ok, ours, best = [], 0, 0
    for start in task.starts:
        run = rollout(task, res.actions, start)
        ok.append(run["success"])
        if run["success"]:
            ours += run["makespan"]
            best += cbs_plan(Problem.from_nodes(BOARD.rule, start, task.goals), "makespan").makespan
            assert run["violations"] == 0
    success = float(np.mean(ok))
    print(f"IQL 4x4: {len(ok)} starts, joint success {success:.2%}, makespan / CBS {ours / best:.4f}")
    assert success >= 0.99
    assert ours <= 1.05 * best


def test_joint_mdp_hand_checked_transitions():
    task = _task()
    mdp = joint_mdp(task)
    V = BOARD.n_nodes
    node = BOARD.graph.node
    s = node(6) + V * node(8)  # robots on (1,1) and (1,5)
    a_both = 1 * 5 + 2  # SE, SW: refused (they would end 2 apart), both hold
    j = mdp.transitions.indptr[s * 25 + a_both]
    assert mdp.transitions.indices[j] == s
    assert mdp.rewards[j] == pytest.approx(2 * (-0.01 - 0.05))
    a_one = 1 * 5 + 4  # SE, STAY: allowed
    j = mdp.transitions.indptr[s * 25 + a_one]
    assert mdp.transitions.indices[j] == node(11) + V * node(8)
    off = 3 * 5 + 4  # NW from (1,1) reaches the corner (0,0): allowed
    j = mdp.transitions.indptr[s * 25 + off]
    assert mdp.transitions.indices[j] == node(1) + V * node(8)


def test_joint_action_learner_reaches_every_goal_on_4x4():
    task = _task()
    res = joint_action_learning(task, episodes=100_000, seed=0)
    runs = [rollout(task, res.actions, s) for s in task.starts[::7]]
    assert np.mean([r["success"] for r in runs]) >= 0.99


def test_observation_encoding_limits():
    from coilbot.layout import Lattice

    assert resolve_observe("auto", 41, 2) is True
    # the module docstring's limits: 2 robots up to 22x22, 3 up to 6x6, 4 up to 3x3
    for robots, n in ((2, 22), (3, 6), (4, 3)):
        assert resolve_observe("auto", Lattice(n).n_waypoints, robots)
        assert not resolve_observe("auto", Lattice(n + 1).n_waypoints, robots)
    assert resolve_observe("auto", 265, 3) is False  # 265^3 = 18.6e6 > 2^20
    with pytest.raises(BadInput, match="observe='own'"):
        resolve_observe("joint", 265, 3)
