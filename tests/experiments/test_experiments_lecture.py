"""`coilbot reproduce --only lecture` writes the lecture's tables and figures with the right numbers."""

import json

import pytest

from coilbot.cli import main


def test_reproduce_lecture(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--only", "lecture"]) == 0
    names = {p.name for p in tmp_path.iterdir()}
    assert {"lecture.md", "lecture.json", "lecture_grid_4x4.png", "lecture_grid_4x3.png", "lecture_cliff.png"} <= names
    res = json.loads((tmp_path / "lecture.json").read_text())
    # Cleaning robot, deterministic, gamma = 0.5: V*(2) = 0.5^2 * 5 = 1.25 (the "Value Functions" slide).
    assert res["cleaning_robot"]["deterministic"]["V"][2] == pytest.approx(1.25)
    # Sutton & Barto Figure 4.1, k = inf: V(3) = -22 and V(5) = -18; k = 1: -1 everywhere off the corners.
    assert res["grid_world_4x4"]["inf"]["V"][3] == pytest.approx(-22.0)
    assert res["grid_world_4x4"]["inf"]["V"][5] == pytest.approx(-18.0)
    assert res["grid_world_4x4"]["1"]["V"][1:15] == [-1.0] * 14
    # Greedy improvement at state 5 from the converged values: up and left tie.
    assert res["grid_world_4x4"]["inf"]["greedy"][5] == "ul"
    # Russell & Norvig's utility of the start cell (1) is 0.705.
    assert res["grid_world_4x3"]["utilities_russell_norvig"]["1"] == pytest.approx(0.7053, abs=1e-4)
    assert res["cliff_walking"]["V_start"] == -13.0
    assert "| deterministic | 0 | 1 | 1.25 |" in (tmp_path / "lecture.md").read_text()


def test_reproduce_rejects_unknown_step(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path), "--only", "nonsense"]) == 2
    assert "unknown reproduce step" in capsys.readouterr().err
