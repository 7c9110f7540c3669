"""``coilbot mdp``: files that ``coilbot solve`` reads, and the physics hook."""

import json

import numpy as np
import pytest

from coilbot.cli import main
from coilbot.mdp.builders import lattice_mdp, waypoint_mdp
from coilbot.mdp.io import read_mdp
from coilbot.planning import value_iteration


def test_waypoint_file_solves_to_builder_values(tmp_path, capsys):
    f = tmp_path / "w.json"
    assert main(["mdp", "waypoint", "--board", "4", "--case", "stochastic", "--step-reward", "-15", "--out",
                 str(f)]) == 0
    assert "42 states" in capsys.readouterr().out
    assert main(["solve", str(f), "--method", "value-iteration", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    mdp = waypoint_mdp(4, "stochastic", step_reward=-15)
    ref = value_iteration(mdp)
    V = np.array([res["V"][str(s)] for s in mdp.states])
    np.testing.assert_allclose(V, ref.V, rtol=1e-9, atol=1e-9)
    # states are the paper numbers then "off"; the goal 6 and "off" are terminal
    obj = json.loads(f.read_text())
    assert obj["states"][:41] == list(range(1, 42)) and obj["states"][41] == "off"
    assert sorted(map(str, obj["terminal"])) == ["6", "off"]
    assert res["policy"]["6"] is None and res["policy"]["1"] == "SE"


def test_lattice_json_and_npz_round_trip(tmp_path, capsys):
    f = tmp_path / "l.json"
    assert main(["mdp", "lattice", "--board", "2", "--case", "stochastic", "--obstacle", "2,2", "--out", str(f)]) == 0
    m = read_mdp(f)
    ref = lattice_mdp(2, "stochastic", obstacles=["2,2"])
    assert m.states == ref.states and m.states[7] == "1,2"
    np.testing.assert_allclose(m.dense_P(), ref.dense_P())
    np.testing.assert_allclose(m.R, ref.R)
    g = tmp_path / "w.npz"
    assert main(["mdp", "waypoint", "--board", "3", "--out", str(g)]) == 0
    n = read_mdp(g)
    ref = waypoint_mdp(3)
    # 1-based paper state numbers and "off" in NPZ as in JSON: state 1 is the first waypoint.
    assert n.states == ref.states and n.states[0] == 1 and n.states[-1] == "off" and n.actions == ref.actions
    np.testing.assert_allclose(n.dense_P(), ref.dense_P())
    np.testing.assert_allclose(n.R, ref.R)
    np.testing.assert_array_equal(n.terminal, ref.terminal)


def test_bad_options(tmp_path, capsys):
    f = tmp_path / "x.json"
    assert main(["mdp", "waypoint", "--rollouts", "10", "--out", str(f)]) == 2
    assert "physics MDP only" in capsys.readouterr().err
    assert main(["mdp", "waypoint", "--obstacle", "a", "--out", str(f)]) == 2
    assert "paper state numbers" in capsys.readouterr().err
    assert not f.exists()


def test_physics_kind_estimates_solves_and_takes_obstacles(tmp_path, capsys):
    f = tmp_path / "p.json"
    args = ["mdp", "physics", "--board", "2", "--rollouts", "20", "--seed", "3", "--obstacle", "3", "--out", str(f)]
    assert main(args) == 0
    mdp = read_mdp(f)
    assert mdp.n_states == 14 and mdp.terminal[mdp.state_index(3)]  # 13 waypoints + "off"; 3 blocked
    capsys.readouterr()
    assert main(["solve", str(f), "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    # Corner 1 is one diagonal step (SE) from the goal, the centre of coil (1, 1) = state 4.
    assert res["policy"]["1"] == "SE" and res["V"]["1"] == pytest.approx(500.0, abs=1.0)
    assert main(["mdp", "physics", "--case", "stochastic", "--out", str(f)]) == 2
    assert "does not apply" in capsys.readouterr().err
