"""``coilbot plan --robot S:G ...``: the joint plan's JSON, the one-robot form, and errors."""

import json

import pytest

from coilbot.cli import main
from coilbot.planning.mapf import Problem, SeparationRule, board_graph
from coilbot.planning.mapf.validate import validate_plan


def _run(capsys, *args):
    rc = main(["plan", *args])
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


@pytest.mark.parametrize("planner", ["auto", "cbs", "prioritized", "exact"])
def test_joint_plan_json(capsys, planner):
    # two robots swapping ends of a 4x4 board's diagonal, plus obstacles
    rc, out, err = _run(capsys, "--board", "4", "--robot", "1:41", "--robot", "41:1", "--obstacle", "21",
                        "--planner", planner, "--separation", "4", "--json")
    assert rc == 0, err
    obj = json.loads(out)
    assert set(obj) == {"paths", "makespan", "sum_of_costs", "planner", "optimal", "min_separation_mm"}
    paths = obj["paths"]
    assert len(paths) == 2 and all(len(p) == obj["makespan"] + 1 for p in paths)
    assert paths[0][0] == 1 and paths[0][-1] == 41 and paths[1][0] == 41 and paths[1][-1] == 1
    assert all(21 not in p for p in paths)
    assert obj["planner"] == ("cbs" if planner == "auto" else planner)
    assert obj["optimal"] is (planner != "prioritized")
    # the plan itself, in paper numbers, passes the validator under the same rule
    g = board_graph(4, obstacles=[21])
    nodes = [[g.node(s) for s in p] for p in paths]
    rule = SeparationRule(g, 4)
    check = validate_plan(rule, [g.node(1), g.node(41)], [g.node(41), g.node(1)], nodes, obstacles=[21])
    assert check.ok, check.violations
    assert check.sum_of_costs == obj["sum_of_costs"] and check.makespan == obj["makespan"]
    assert obj["min_separation_mm"] >= 4 * 2.52 - 1e-6


def test_joint_plan_default_rule_is_the_physics_and_objectives(capsys):
    args = ["--robot", "138:85", "--robot", "85:138", "--json"]
    rc, out, _ = _run(capsys, *args)
    soc = json.loads(out)
    rc2, out2, _ = _run(capsys, *args, "--objective", "makespan")
    ms = json.loads(out2)
    assert rc == rc2 == 0
    # each robot needs 14 moves and they can pass
    assert soc["sum_of_costs"] >= 28 and ms["makespan"] >= 14
    assert ms["makespan"] <= soc["makespan"] and soc["sum_of_costs"] <= ms["sum_of_costs"]
    # the default is the physics-derived rule: the plan passes the validator under it, and the library agrees
    from coilbot.planning.mapf import PhysicsRule, plan

    rule = PhysicsRule(board_graph(11), 11)
    g = rule.graph
    nodes = [[g.node(s) for s in p] for p in soc["paths"]]
    assert validate_plan(rule, [g.node(138), g.node(85)], [g.node(85), g.node(138)], nodes).ok
    assert plan(Problem.from_labels(rule, [138, 85], [85, 138])).sum_of_costs == soc["sum_of_costs"]
    # a fixed separation on request: 6 lattice units = 15.12 mm at every instant
    rc, out, _ = _run(capsys, *args, "--separation", "6")
    fixed = json.loads(out)
    assert rc == 0 and fixed["min_separation_mm"] >= 15.12 - 1e-6
    assert plan(Problem.from_labels(SeparationRule(board_graph(11), 6), [138, 85], [85, 138])).sum_of_costs == \
        fixed["sum_of_costs"]


def test_single_robot_behaves_as_before(capsys):
    rc, out_robot, _ = _run(capsys, "--robot", "138:85", "--cost", "steps", "--json")
    rc2, out_start, _ = _run(capsys, "--start", "138", "--goal", "85", "--cost", "steps", "--json")
    assert rc == rc2 == 0 and out_robot == out_start
    assert json.loads(out_robot)["moves"] == 14


def test_joint_plan_table(capsys):
    rc, out, _ = _run(capsys, "--board", "4", "--robot", "1:41", "--robot", "41:1", "--separation", "4")
    assert rc == 0
    assert "2 robots on the 4x4 board (cbs, optimal for the sum)" in out and "robot 1" in out


@pytest.mark.parametrize(("args", "message"), [
    (["--robot", "1:2", "--robot", "2:3", "--separation", "6"], "robots 0 and 1 are too close at the start"),
    (["--robot", "1:100", "--robot", "200:100", "--separation", "6"], "same goal 100"),
    (["--robot", "1:100", "--robot", "200:112", "--obstacle", "112", "--separation", "6"],
     "goal 112 of robot 1 is an obstacle"),
    (["--robot", "138:100", "--robot", "200:1"], "the goal of robot 1, state 1, is a board-edge corner"),
    (["--robot", "133:85", "--robot", "134:87"], "robots 0 and 1 are too close at the start"),  # 5.04 mm
    (["--robot", "1-2", "--robot", "2:3"], "START:GOAL"),
    (["--start", "1", "--robot", "1:5"], "not both"),
])
def test_errors_are_one_stderr_line(capsys, args, message):
    rc, out, err = _run(capsys, *args, "--json")
    assert rc == 2 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
