"""``coilbot board`` and ``--board-file``: own boards from the command line, mdp physics -> solve -> run end to end."""

import json

import pytest

from coilbot.boardfile import load_board, paper_board
from coilbot.cli import main
from coilbot.hardware.board_map import load_board_map
from coilbot.layout import Lattice

#: A two-layer board of 4 x 6 coils, the robot south pole up, in oil given by its viscosity.
TWO_LAYER = """\
format = 1
name = "two-layer 4x6"
[coils]
rows = 4
cols = 6
layers = 2
layer_spacing_mm = 1.6
[magnet]
preset = "n52"
orientation = "south-up"
[fluid]
viscosity_Pa_s = 0.1
film_um = 8
[limits]
pattern_current_A = 0.5
"""


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out)


def test_board_init_writes_the_papers_board_and_show_reads_it(tmp_path, capsys):
    out = tmp_path / "board.toml"
    assert main(["board", "init", "--out", str(out), "--json"]) == 0
    written = _json(capsys)
    assert load_board(out) == paper_board() and written["out"] == str(out)
    assert main(["board", "show", str(out), "--json"]) == 0
    shown = _json(capsys)
    assert shown == {**paper_board().as_dict(), "source": str(out)}
    assert {k: v for k, v in written.items() if k not in ("out", "source")} == {
        k: v for k, v in shown.items() if k != "source"}
    assert shown["coils"]["rows"] == shown["coils"]["cols"] == 11 and shown["waypoints"] == 265
    assert main(["board", "show", str(out)]) == 0
    text = capsys.readouterr().out
    assert "11 x 11 at 5.04 mm" in text and "N52 3.125 x 0.79 mm" in text and "8 units behind a mux" in text
    # an existing file is kept unless --overwrite; another grid of the same coils has no wiring
    assert main(["board", "init", "--out", str(out)]) == 2
    assert "exists; pass --overwrite" in capsys.readouterr().err
    assert main(["board", "init", "--out", str(out), "--rows", "8", "--cols", "12", "--overwrite"]) == 0
    b = load_board(out)
    assert (b.coils.rows, b.coils.cols, b.board_map) == (8, 12, None) and b.robot == paper_board().robot
    assert main(["board", "init", "--out", str(tmp_path / "b.txt")]) == 2


def _solved_policy(tmp_path, capsys, mdp_file) -> str:
    assert main(["solve", str(mdp_file), "--json"]) == 0
    doc = _json(capsys)
    assert None in doc["policy"].values()  # terminal states carry no action: `run --policy` takes them as printed
    path = tmp_path / "policy.json"
    path.write_text(json.dumps(doc))
    return str(path)


def test_mdp_physics_solve_run_on_an_8x12_board_file(tmp_path, capsys):
    board = tmp_path / "board.toml"
    assert main(["board", "init", "--out", str(board), "--rows", "8", "--cols", "12"]) == 0
    capsys.readouterr()
    mdp = tmp_path / "physics.json"
    assert main(["mdp", "physics", "--board-file", str(board), "--rollouts", "5", "--out", str(mdp)]) == 0
    assert "waypoint-8x12-custom, 214 states, 5 actions" in capsys.readouterr().out
    policy = _solved_policy(tmp_path, capsys, mdp)
    lat = Lattice(8, 12)
    start, goal = lat.waypoint_number(4, 4), lat.waypoint_number(1, 1)  # a corner 3 moves from coil (1, 1)
    assert (start, goal) == (53, 14)
    assert main(["run", "--board-file", str(board), "--policy", policy, "--start", str(start), "--goal", str(goal),
                 "--json"]) == 0
    doc = _json(capsys)
    assert doc["reached"] and doc["steps"] == 3 and doc["path"] == [53, 40, 27, 14] and doc["final_error_mm"] < 0.5


def test_mdp_physics_solve_run_on_a_two_layer_south_up_board_file(tmp_path, capsys):
    board = tmp_path / "two.toml"
    board.write_text(TWO_LAYER)
    mdp = tmp_path / "physics.json"
    assert main(["mdp", "physics", "--board-file", str(board), "--rollouts", "5", "--out", str(mdp)]) == 0
    assert "waypoint-4x6-custom, 60 states" in capsys.readouterr().out
    policy = _solved_policy(tmp_path, capsys, mdp)
    lat = Lattice(4, 6)
    start = lat.waypoint_number(*lat.coil_centre(2, 2))  # 2 moves from coil (1, 1), state 8
    assert (start, lat.waypoint_number(1, 1)) == (22, 8)
    assert main(["run", "--board-file", str(board), "--policy", policy, "--start", str(start), "--goal", "8",
                 "--json"]) == 0
    doc = _json(capsys)
    assert doc["reached"] and doc["steps"] == 2 and doc["path"][-1] == 8


def test_board_and_board_file_must_agree(tmp_path, capsys):
    board = tmp_path / "board.toml"
    assert main(["board", "init", "--out", str(board), "--rows", "8", "--cols", "12"]) == 0
    capsys.readouterr()
    for argv in (["plan", "--board", "8"], ["mdp", "waypoint", "--board", "12", "--out", str(tmp_path / "m.json")],
                 ["run", "--board", "11"], ["learn", "--algo", "sarsa", "--board", "11"]):
        assert main([*argv, "--board-file", str(board)]) == 2
        err = capsys.readouterr().err
        assert f"disagrees with the board file {board}, a 8x12 board; leave" in err and err.count("\n") == 1
    square = tmp_path / "square.toml"
    assert main(["board", "init", "--out", str(square)]) == 0  # the paper's 11 x 11: --board 11 agrees
    capsys.readouterr()
    assert main(["plan", "--board", "11", "--board-file", str(square), "--json"]) == 0
    assert _json(capsys)["path"][-1] == 13
    assert main(["plan", "--board-file", str(tmp_path / "nope.toml")]) == 2
    assert "board file" in capsys.readouterr().err


def test_plan_simulate_learn_and_hw_take_a_board_file(tmp_path, capsys):
    board = tmp_path / "board.toml"
    assert main(["board", "init", "--out", str(board), "--rows", "3", "--cols", "5"]) == 0
    capsys.readouterr()
    # 3 x 5 coils, 11 waypoints a pair of rows: the default start, the centre of coil (3, 5) at lattice
    # (5, 9), is state 33; the goal, coil (1, 1) at lattice (1, 1), is state 7, 8 columns (moves) away
    assert main(["plan", "--board-file", str(board), "--json"]) == 0
    doc = _json(capsys)
    assert doc["path"][0] == Lattice(3, 5).waypoint_number(5, 9) == 33 and doc["path"][-1] == 7 and doc["moves"] == 8
    assert main(["plan", "--board-file", str(board), "--robot", "33:7", "--robot", "1:24"]) == 2
    assert "joint plans of several robots need a square board" in capsys.readouterr().err
    gif = tmp_path / "move.gif"
    assert main(["simulate", "--board-file", str(board), "--out", str(gif), "--noise", "none", "--json",
                 "--path", "33", "27"]) == 0
    doc = _json(capsys)
    assert doc["actions"] == ["NW"] and doc["final_error_mm"] < 0.5 and gif.stat().st_size > 1000
    assert main(["learn", "--algo", "q-learning", "--board-file", str(board), "--episodes", "200", "--json"]) == 0
    assert len(_json(capsys)["policy"]) == 40  # 39 waypoints and "off"
    # hw: a board file without wiring has none for a real board
    assert main(["hw", "check", "--port", "/dev/null", "--board-file", str(board)]) == 2
    assert "has no [map]: a real board needs its wiring" in capsys.readouterr().err
    assert main(["hw", "check", "--port", "/dev/null", "--map", "8x8", "--board-file", str(board)]) == 2
    assert "not both" in capsys.readouterr().err
    assert main(["hw", "check", "--port", "/dev/null", "--board", "3", "--board-file", str(board)]) == 2
    assert "disagrees with the board file" in capsys.readouterr().err


def test_train_dqn_takes_a_square_board_file_only(tmp_path, capsys):
    board = tmp_path / "board.toml"
    assert main(["board", "init", "--out", str(board), "--rows", "3", "--cols", "5"]) == 0
    capsys.readouterr()
    assert main(["train-dqn", "--out", str(tmp_path / "run"), "--env", "coilbot/Lattice-v0",
                 "--board-file", str(board), "--steps", "10"]) == 2
    assert "is not square" in capsys.readouterr().err


@pytest.mark.parametrize("name", ["8x8", "11x11"])
def test_paper_board_of_n_has_the_shipped_map(name):
    n = int(name.split("x")[0])
    assert paper_board(n).board_map == load_board_map(name)
