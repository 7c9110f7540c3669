"""The paper's SARSA study: its pieces on the 4x4 cases, and the files reproduce writes."""

import json

import numpy as np
import pytest

from coilbot.experiments import paper
from coilbot.mdp.builders import waypoint_mdp
from coilbot.planning import value_iteration


def test_drop_action_keeps_the_other_moves():
    mdp = waypoint_mdp(2, "stochastic")
    four = mdp.without_action("STAY")
    assert four.actions == ("NE", "SE", "SW", "NW")
    for s in range(mdp.n_states):
        for a in range(4):
            for x, y in zip(four.successors(s, a), mdp.successors(s, a)):
                np.testing.assert_array_equal(x, y)
    # STAY is never optimal here, so the optimal values are unchanged.
    np.testing.assert_allclose(value_iteration(four).V, value_iteration(mdp).V, atol=1e-9)


def test_cases_match_the_paper_list():
    assert [c.paper_total_steps for c in paper.CASES] == [28143, 26875, 60463, 5149, 8544]
    assert [(c.n, c.case, c.step_reward) for c in paper.CASES] == [
        (11, "deterministic", -5.0), (11, "deterministic", -15.0), (11, "stochastic", -5.0),
        (4, "deterministic", -5.0), (4, "stochastic", -5.0)]
    # Start: centre of coil (n, n) = paper states 253 (11x11) and 36 (4x4).
    assert [c.start() for c in paper.CASES] == [253, 253, 253, 36, 36]


@pytest.fixture(scope="module")
def four_by_four():
    case = paper.CASES[3]
    mdp = case.mdp()
    row, keep = paper.study_case(case.title, mdp, case.start(), list(range(6)), case.paper_total_steps)
    return mdp, row, keep


def test_4x4_deterministic_study_numbers(four_by_four):
    mdp, row, keep = four_by_four
    # Optimal: 6 diagonal moves NW from state 36 to the goal 6; V* = sum_{k<5} -5 * 0.9^k + 500 * 0.9^5.
    assert row["optimal_path"] == [36, 31, 26, 21, 16, 11, 6]
    v_star = sum(-5 * 0.9**k for k in range(5)) + 500 * 0.9**5
    assert row["optimal_value_start"] == pytest.approx(v_star)
    assert row["optimal_return_start"] == pytest.approx(-25 + 500)
    st = row["learners"]["paper-sarsa"]
    # 500 episodes on 41 waypoints: a few thousand steps (paper: 5149 in its one run).
    assert 3500 < st["total_steps_mean"] < 6500
    assert st["optimal_from_start_500"] >= 5 / 6
    assert len(st["curve_median"]) == paper.EPISODES
    assert np.mean(st["curve_median"][-50:]) > 450  # +500 - 5 per ordinary move, nearly greedy by then
    # The paper reading runs on the paper's four actions; every reading and learner has its own row.
    model, _, _ = keep["paper-sarsa"]
    assert model.actions == ("NE", "SE", "SW", "NW") and row["actions"] == list(model.actions)
    assert set(row["learners"]) == set(paper.LEARNERS) | {r.label for r in paper.READINGS}
    assert row["learners"][paper.PAPER_READING.label] is st
    assert keep[paper.DESIGN_READING.label][0].actions == ("NE", "SE", "SW", "NW", "STAY")


def test_reproduce_quick_writes_tables_and_figures(tmp_path, monkeypatch):
    # Two seeds and the two 4x4 cases plus case 1 and 2 are enough to check the files.
    monkeypatch.setattr(paper, "QUICK_SEEDS", 2)
    monkeypatch.setattr(paper, "CASES", paper.CASES[:2] + paper.CASES[3:])
    monkeypatch.setattr(paper, "physics_case", lambda: (None, "physics MDP skipped in this test"))
    written = paper.reproduce(tmp_path, quick=True, full=False)
    names = sorted(p.name for p in written)
    assert names == ["paper_fig14.png", "paper_fig15.png", "paper_fig17.png", "paper_fig18.png",
                     "paper_learning_curves.png", "paper_sarsa_study.json", "paper_sarsa_study.md",
                     "paper_value_policy.png"]
    obj = json.loads((tmp_path / "paper_sarsa_study.json").read_text())
    assert obj["seeds"] == [0, 1] and set(obj["cases"]) == {"11-det-5", "11-det-15", "4-det", "4-stoch"}
    md = (tmp_path / "paper_sarsa_study.md").read_text()
    assert "28143" in md and "8544" in md and "Paper's claim" in md
    # One readings row per reading, each with the claim under it.
    assert [e["reading"] for e in obj["readings"]] == [r.label for r in paper.READINGS]
    assert all(e["claim"]["verdict"] in ("holds", "holds only as a tendency", "does not hold") for e in obj["readings"])
    assert obj["paper_reading"] == "4 actions, W = 5 steps"
    assert "physics MDP skipped in this test" in md
    for p in written:
        assert p.stat().st_size > 1000
