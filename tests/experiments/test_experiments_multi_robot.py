"""experiments/multi_robot: the reproduce step writes its table, figures and video (tiny sizes)."""

import json

import pytest

from coilbot.experiments import REPRODUCE_STEPS


@pytest.mark.slow
def test_reproduce_writes_the_rule_planning_and_closed_loop(tmp_path, monkeypatch):
    from coilbot.experiments import multi_robot

    assert "multi_robot" in REPRODUCE_STEPS
    monkeypatch.setattr(multi_robot, "ROBOTS", (2, 4))
    monkeypatch.setattr(multi_robot, "_sizes", lambda quick: {
        "verify": 2, "verify_rollouts": 30, "pairs": 2, "instances": 2, "loops": 1, "time_limit": 2.0})
    paths = multi_robot.reproduce(tmp_path, quick=True, full=False)
    assert {p.name for p in paths} == {"multi_robot.json", "multi_robot.md", "multi_robot_rule.png",
                                       "multi_robot_run.png", "multi_robot_run.avi"}
    doc = json.loads((tmp_path / "multi_robot.json").read_text())
    kinds = {k["kind"]: k for k in doc["moves"]}
    # the shipped table's numbers: robots at rest 15.12 mm apart along a row, centre -> corner 20.16 mm ahead
    assert kinds["interior stay at centre"]["worst_mm"] == pytest.approx(15.12)
    assert kinds["interior centre->corner"]["worst_mm"] == pytest.approx(20.16)
    assert not kinds["stay at top-edge corner"]["usable"]
    assert len(doc["reverified"]) == 2 and len(doc["moving_pairs"]) == 2
    for R in ("2", "4"):
        assert doc["planning"][R]["instances"] == 2 and doc["planning"][R]["valid"] == doc["planning"][R]["solved"]
        assert doc["closed_loop"][R]["runs"] == 1
    run = doc["closed_loop_runs"]["4"][0]
    assert set(run) >= {"reached", "steps", "paths", "final_error_mm", "min_separation_mm", "contacts"}
    md = (tmp_path / "multi_robot.md").read_text()
    assert "Against the paper's 15 mm" in md and "| 4 |" in md
