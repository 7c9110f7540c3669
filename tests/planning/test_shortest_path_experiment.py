"""The planning experiment: tables agree with the references, figures are written."""

import json

import numpy as np
import pytest

from coilbot.experiments.planning import absorption, detour_wall, path_rows, reproduce
from coilbot.layout import Lattice
from coilbot.mdp.builders import waypoint_mdp
from coilbot.planning import value_iteration
from coilbot.planning.shortest_path import shortest_path


def test_wall_forces_a_detour_and_dp_equals_dijkstra():
    wall = detour_wall()
    lat = Lattice(11)
    assert [lat.waypoint_point(s) for s in wall] == [(r, 14) for r in range(0, 17, 2)]
    rows = path_rows()
    by = {(r["obstacles"], r["cost_kind"]): r for r in rows}
    for r in rows:
        assert r["cost"] == pytest.approx(r["dijkstra_cost"], rel=1e-12)
        assert not set(r["path"]) & set(r["obstacle_states"])
    assert by["none", "steps"]["moves"] == 14
    # the wall's lower end is (16, 14): crossing column 14 at row >= 18 costs
    # 7 rows down from 11 and 11 back up to 7: 18 moves
    assert by["wall", "steps"]["moves"] == 18
    assert by["wall", "distance"]["cost"] > by["none", "distance"]["cost"]


def test_absorption_on_deterministic_mdp_counts_moves():
    m = waypoint_mdp(4)
    res = value_iteration(m)
    p, t = absorption(m, res.policy, m.state_index(6))
    for s in (36, 1, 41, 20):
        assert p[m.state_index(s)] == pytest.approx(1.0)
        assert t[m.state_index(s)] == pytest.approx(shortest_path(4, s, 6, cost="steps").moves)


def test_absorption_stochastic_one_step_by_hand():
    # 1x1 board, goal at the centre 3: from corner 1 the policy SE reaches the
    # goal w.p. 0.8, stays w.p. 0.1 and slips off the board (NE and SW both
    # leave) w.p. 0.1, so P(goal) = 0.8 / 0.9 and E[moves] = 1 / 0.9.
    m = waypoint_mdp(1, "stochastic")
    pol = np.full(m.n_states, m.action_index("SE"))
    p, t = absorption(m, pol, m.state_index(3))
    assert p[0] == pytest.approx(0.8 / 0.9) and t[0] == pytest.approx(1 / 0.9)
    # a STAY policy never ends
    p, t = absorption(m, np.full(m.n_states, m.action_index("STAY")), m.state_index(3))
    assert p[0] == 0.0 and np.isinf(t[0])


def test_reproduce_writes_tables_and_figures(tmp_path):
    written = reproduce(tmp_path, quick=True, full=False)
    assert {p.name for p in written} == {
        "planning_paths.json", "planning_paths.md", "planning_paths.png",
        "planning_policy.json", "planning_policy.md", "planning_policy.png",
    }
    assert all(p.stat().st_size > 0 for p in written)
    pol = json.loads((tmp_path / "planning_policy.json").read_text())["rows"]
    default = pol[0]
    assert default["start"] == 253 and default["goal"] == 13
    assert 0.9 < default["p_goal_from_start"] <= 1.0
    assert default["expected_moves_from_start"] > default["deterministic_moves"] == 20
    # the far corners stay put rather than risk slipping off the edge
    assert {12, 254, 265} <= set(default["states_that_stay"])
    assert "| wall | steps | 18 |" in (tmp_path / "planning_paths.md").read_text()
