"""``coilbot plan``: JSON and table output, defaults, and the no-path error."""

import json

from coilbot.cli import main
from coilbot.planning.shortest_path import shortest_path


def test_plan_json_paper_example(capsys):
    rc = main(["plan", "--board", "11", "--start", "138", "--goal", "85", "--cost", "steps", "--json"])
    out = capsys.readouterr().out
    assert rc == 0
    obj = json.loads(out)
    ref = shortest_path(11, 138, 85, cost="steps")
    assert obj == {"path": list(ref.path), "actions": list(ref.actions), "moves": 14, "cost": 14.0}


def test_plan_json_with_obstacles_detours(capsys):
    free = shortest_path(11, 138, 85, cost="distance")
    # block the first waypoint of the distance-optimal path: the path must change
    blocked = free.path[1]
    rc = main(["plan", "--start", "138", "--goal", "85", "--obstacle", str(blocked), "--obstacle", "1", "--json"])
    obj = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert blocked not in obj["path"] and obj["path"][0] == 138 and obj["path"][-1] == 85
    ref = shortest_path(11, 138, 85, cost="distance", obstacles=[blocked, 1])
    assert obj["cost"] == ref.cost > free.cost


def test_plan_table_and_defaults(capsys):
    rc = main(["plan", "--board", "4"])
    out = capsys.readouterr().out
    assert rc == 0
    # 4x4 defaults: centre of coil (4, 4) = state 36 to centre of coil (1, 1) = state 6
    assert "36 -> 6 on the 4x4 board: 6 move(s)" in out
    assert "(goal)" in out and "(7, 7)" in out


def test_plan_no_path_is_one_stderr_line(capsys):
    rc = main(["plan", "--start", "138", "--goal", "13", "--obstacle", "1", "--obstacle", "2",
               "--obstacle", "24", "--obstacle", "25", "--json"])
    cap = capsys.readouterr()
    assert rc == 2 and cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and "goal 13 is enclosed by obstacles" in lines[0]
    rc = main(["plan", "--board", "4", "--start", "50", "--goal", "6"])
    cap = capsys.readouterr()
    assert rc == 2 and "1..41" in cap.err and len(cap.err.strip().splitlines()) == 1
