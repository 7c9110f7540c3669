"""The readings of the paper's SARSA: the four-action MDP, the readings list, and the case-2 claim under each.

The claim test runs a quick version of the study (3 seeds, the full 500
episodes, since the paper's schedules depend on E) on cases 1 and 2 under
every reading and asserts what it finds: the published case-1 total is
reproduced only with four actions and a window counted in steps (or plain
SARSA); the claim "-15 per step finds the optimal path where -5 does not"
fails under every reading, and -15 takes more steps than -5, not fewer as
in the paper's runs (26875 < 28143).
"""

import json

import numpy as np
import pytest

from coilbot.experiments import paper


def test_four_action_model_has_exactly_the_papers_actions():
    mdp = paper.CASES[0].mdp()
    four = paper.with_actions(mdp, 4)
    assert four.actions == ("NE", "SE", "SW", "NW")  # section IV: "finite actions (NE,SE,SW,NW)"
    assert paper.with_actions(mdp, 5) is mdp and mdp.actions == ("NE", "SE", "SW", "NW", "STAY")
    assert paper.PAPER_READING.actions == 4 and paper.PAPER_READING.model(mdp).actions == four.actions
    for s in (0, 100, 252):
        for a in range(4):
            for x, y in zip(four.successors(s, a), mdp.successors(s, a)):
                np.testing.assert_array_equal(x, y)


def test_readings_are_every_combination():
    combos = {(r.actions, r.window, r.unit if r.window else None) for r in paper.READINGS}
    assert combos == {(a, w, u) for a in (4, 5) for w, u in ((5, "steps"), (1, "steps"), (5, "episodes"),
                                                              (None, None))}
    assert paper.PAPER_READING.label == "4 actions, W = 5 steps"
    assert paper.DESIGN_READING.label == "5 actions, W = 5 episodes"
    assert len({r.label for r in paper.READINGS}) == len(paper.READINGS)


@pytest.fixture(scope="module")
def quick_readings():
    rows = {}
    for case in paper.CASES[:2]:
        rows[case.key], _ = paper.study_case(case.title, case.mdp(), case.start(), [0, 1, 2], case.paper_total_steps)
    return {e["reading"]: e for e in paper.readings_table(rows)}


def test_case1_total_matches_the_paper_only_with_four_actions_and_a_step_window(quick_readings):
    for label, e in quick_readings.items():
        c = e["totals"]["11-det-5"]
        assert c["paper"] == 28143
        r = next(r for r in paper.READINGS if r.label == label)
        within = abs(c["z"]) < 2
        # Measured (3 seeds): 4 actions W=5 steps 29827 +- 2282, W=1 step 27631 +- 428, plain 28609 +- 1938;
        # 4 actions W=5 episodes 60023; five actions 33590..94009, all > 2 sd above 28143.
        assert within == (r.actions == 4 and (r.window is None or r.unit == "steps")), label


def test_case2_claim_fails_under_every_reading(quick_readings):
    assert len(quick_readings) == len(paper.READINGS)
    for label, e in quick_readings.items():
        cl = e["claim"]
        assert cl["verdict"] == "does not hold", label
        # -15 never gives a greedy policy optimal from the start, nor an optimal last episode.
        assert cl["optimal_from_start_minus15"] == 0.0 and cl["last_episode_optimal_minus15"] == 0.0, label
        assert cl["reaches_goal_minus15"] <= cl["reaches_goal_minus5"], label
        # The paper's -15 run took fewer steps than its -5 run; here it takes more under every reading.
        assert e["totals"]["11-det-15"]["mean"] > e["totals"]["11-det-5"]["mean"], label


def test_learn_cli_runs_the_paper_reading(capsys):
    from coilbot.cli import main
    from coilbot.tabular import paper_sarsa

    argv = ["learn", "--algo", "paper-sarsa", "--board", "4", "--actions", "4", "--window-unit", "steps",
            "--episodes", "60", "--seeds", "2", "--json"]
    assert main(argv) == 0
    obj = json.loads(capsys.readouterr().out)
    assert set(obj["Q"]["36"]) == {"NE", "SE", "SW", "NW"}
    case = paper.CASES[3]
    direct = paper.PAPER_READING.run(paper.with_actions(case.mdp(), 4), episodes=60, seeds=[0, 1], start=36)
    assert obj["total_steps"] == [r.total_steps for r in direct]
    # The episode reading is another run (and the CLI's default).
    episodes = paper_sarsa(paper.with_actions(case.mdp(), 4), episodes=60, seeds=[0, 1], start=36)
    assert [r.total_steps for r in episodes] != obj["total_steps"]


@pytest.mark.parametrize(("argv", "message"), [
    (["--algo", "q-learning", "--board", "4", "--window", "3"], "--window applies to --algo paper-sarsa only"),
    (["--algo", "paper-sarsa", "--board", "4", "--actions", "3"], "--actions must be 4"),
    (["--algo", "sarsa", "--env", "CliffWalking-v1", "--actions", "4"], "--actions applies to --board only"),
])
def test_learn_cli_refuses_misplaced_reading_options(capsys, argv, message):
    from coilbot.cli import main

    assert main(["learn", *argv, "--episodes", "5"]) == 2
    assert message in capsys.readouterr().err


def test_leaving_the_board_is_not_reaching_the_goal():
    mdp = paper.with_actions(paper.CASES[3].mdp(), 4)
    se = np.full(mdp.n_states, mdp.action_index("SE"))  # from the start (centre of coil (4, 4)) SE leaves the board
    q = paper.start_quality(mdp, se, mdp.state_index(36), 274.77, 6)
    assert mdp.states[q["path"][-1]] == "off"
    assert not q["reaches_goal"] and not q["optimal_path"] and not q["optimal_from_start"]
