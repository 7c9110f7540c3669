"""The benchmark suite: records follow the documented schema, metrics are the plans' own numbers."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from coilbot.bench import CONTROLLERS, TASKS, run_suite
from coilbot.bench.suite import plan_actions, waypoint_metrics
from coilbot.cli import main
from coilbot.envs.multi_core import JointBoard
from coilbot.envs.multi_physics import energy
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray
from coilbot.planning.mapf import Problem, exact_plan
from coilbot.sweep.commands import COMMANDS

SCHEMA = json.loads((Path(__file__).resolve().parents[2] / "docs" / "bench_schema.json").read_text())


@pytest.fixture(scope="module")
def small_doc():
    return run_suite(["swap-2-4x4", "swap-2"], quick=True, controllers=["exact", "cbs", "prioritized", "iql", "jal"])


def test_document_follows_the_schema(small_doc):
    jsonschema.validate(small_doc, SCHEMA)
    json.dumps(small_doc, allow_nan=False)
    bad = {**small_doc, "records": [{**small_doc["records"][0], "model": "hardware"}]}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate(bad, SCHEMA)


def test_every_applicable_controller_has_a_record_on_both_models(small_doc):
    keys = {(r["task"], r["controller"], r["model"]) for r in small_doc["records"]}
    for model in ("waypoint", "sim"):
        for c in ("exact", "cbs", "prioritized", "iql", "jal"):
            assert ("swap-2-4x4", c, model) in keys
        assert ("swap-2", "exact", model) not in keys  # 265^2 joint states: beyond exact search's bound
        assert ("swap-2", "cbs", model) in keys


def test_planner_records_are_the_plans_numbers(small_doc):
    task = TASKS["swap-2-4x4"]
    problem = task.problems(quick=True)[0]
    exact = exact_plan(problem, "sum")
    rec = next(r for r in small_doc["records"]
               if (r["task"], r["controller"], r["model"]) == ("swap-2-4x4", "exact", "waypoint"))
    assert rec["success"] and rec["separation_violations"] == 0
    assert rec["makespan"] == exact.makespan
    assert rec["sum_of_moves"] == int(np.sum(exact.paths[:, 1:] != exact.paths[:, :-1]))
    assert rec["final_error_mm"] == 0.0
    cbs = next(r for r in small_doc["records"]
               if (r["task"], r["controller"], r["model"]) == ("swap-2-4x4", "cbs", "waypoint"))
    assert cbs["sum_of_moves"] == rec["sum_of_moves"]  # both optimal for the sum of costs: one move per cost unit


def test_energy_of_one_robot_path_is_the_sum_of_its_patterns():
    from coilbot.actuation import pattern_for_move

    task = TASKS["swap-2"]
    rule = task.rule()
    board = JointBoard(11, rule)
    g = rule.graph
    # a single robot from the centre of coil (6, 2) two moves east-ish: SE then NE
    s = g.node(TASKS["swap-2"].starts[0])
    v1 = int(board.target[s, WAYPOINT_ACTIONS.index("SE")])
    v2 = int(board.target[v1, WAYPOINT_ACTIONS.index("NE")])
    paths = np.array([[s, v1, v2]])
    problem = Problem.from_nodes(rule, [s], [v2])
    m = waypoint_metrics(board, problem, paths, CoilArray(11))
    coils = CoilArray(11)
    expect = 0.0
    for u, a in ((s, "SE"), (v1, "NE")):
        pat = pattern_for_move(coils, tuple(board.points([u])[0]), a)
        expect += float(np.sum(pat.currents ** 2 * pat.durations[:, None]))
    assert m["energy_A2s"] == pytest.approx(expect, rel=1e-12)
    assert m["success"] and m["makespan"] == 2 and m["sum_of_moves"] == 2 and m["contacts"] == 0
    assert plan_actions(board, paths).tolist() == [[WAYPOINT_ACTIONS.index("SE")], [WAYPOINT_ACTIONS.index("NE")]]
    assert energy(np.ones((2, 3)), np.array([0.5, 2.0])) == pytest.approx(3 * 2.5)


def test_waypoint_metrics_count_violations_and_contacts():
    task = TASKS["swap-2"]
    rule = task.rule()
    board = JointBoard(11, rule)
    g = rule.graph
    a, b = g.node(task.starts[0]), g.node(task.goals[0])  # 16 lattice units apart on one row
    # a made-up "plan" that drives robot 1 onto robot 0's neighbour: refused by the rule, and a contact
    near = int(board.target[a, WAYPOINT_ACTIONS.index("SE")])
    problem = Problem.from_nodes(rule, [a, b], [a, b])
    paths = np.array([[a, a], [near, near]])
    m = waypoint_metrics(board, problem, paths, CoilArray(11))
    assert m["separation_violations"] == 1 and m["contacts"] == 0  # sqrt(2) units = 3.56 mm > 3.125 mm
    assert not m["success"]


def test_cli_json_and_bad_input(capsys, tmp_path):
    assert main(["bench", "swap-2-4x4", "--quick", "--controller", "cbs", "--model", "waypoint", "--json",
                 "--out", str(tmp_path)]) == 0
    doc = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    jsonschema.validate(doc, SCHEMA)
    assert [r["controller"] for r in doc["records"]] == ["cbs"]
    assert (tmp_path / "bench.md").is_file() and json.loads((tmp_path / "bench.json").read_text()) == doc
    assert main(["bench", "no-such-task", "--quick"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown bench task" in err


def test_registered_in_reproduce_and_sweep():
    from coilbot.experiments import REPRODUCE_STEPS

    assert "bench" in REPRODUCE_STEPS
    cmd = COMMANDS["bench"]
    doc = {"wall_s": 2.5, "summary": [{"task": "t", "controller": "cbs", "model": "sim", "success_rate": 0.5,
                                       "makespan": None, "sum_of_moves": 3.0, "contacts": 1, "separation_violations": 0,
                                       "energy_A2s": 1.5, "final_error_mm": 0.2, "time_s": 0.1}]}
    m = cmd.metrics(doc, {})
    assert m["t.cbs.sim.success_rate"] == 0.5 and "t.cbs.sim.makespan" not in m and m["wall_s"] == 2.5
    assert set(CONTROLLERS) == {"exact", "cbs", "prioritized", "iql", "jal", "dqn"}
    with pytest.raises(BadInput, match="unknown bench controller"):
        run_suite(["swap-2"], controllers=["magic"])
