"""``coilbot simulate`` and path simulation in the physics."""

import json

import numpy as np
import pytest
from PIL import Image

from coilbot.actuation import path_actions, simulate_path
from coilbot.cli import main
from coilbot.errors import BadInput
from coilbot.layout import CoilArray, Lattice
from coilbot.physics.simulator import NO_NOISE, Simulator


def test_simulate_path_follows_interior_waypoints():
    sim = Simulator(CoilArray(5))
    pts = [(5, 5), (4, 6), (3, 5), (4, 4), (5, 5)]  # a diamond of interior moves
    run = simulate_path(sim, pts, rollouts=30, seed=1)
    assert run.actions == ("NE", "NW", "SW", "SE")
    assert run.arrivals.shape == (5, 30, 2)
    assert run.success.all()
    assert np.all(run.arrival_error[1:] < 0.5e-3)
    assert np.all(run.max_lift < 0) and np.all(run.max_torque_ratio < 1)
    # without noise the robot crosses the ideal path within a fraction of a millimetre
    clean = simulate_path(sim, pts, noise=NO_NOISE)
    assert clean.arrival_error[0, 0] == 0 and clean.cross_track[0] < 0.6e-3


def test_path_actions_rejects_non_diagonal_steps():
    lat = Lattice(5)
    assert path_actions(lat, [(5, 5), (6, 4)]) == ["SW"]
    with pytest.raises(BadInput):
        path_actions(lat, [(5, 5), (5, 7)])


def test_cli_writes_a_gif_and_reports(tmp_path, capsys):
    out = tmp_path / "walk.gif"
    lat = Lattice(4)
    states = [lat.waypoint_number(*p) for p in [(3, 3), (4, 4), (5, 5)]]
    rc = main(["simulate", "--board", "4", "--path", *map(str, states), "--out", str(out), "--fps", "4", "--json"])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["path"] == states and summary["actions"] == ["SE", "SE"]
    assert summary["final_error_mm"] < 0.5
    with Image.open(out) as im:
        assert im.format == "GIF" and im.n_frames > 3


@pytest.mark.parametrize(
    "args",
    [
        ["--path", "7"],
        ["--path", "7", "x"],
        ["--path", "7", "8"],  # not one diagonal apart
        ["--path", "7", "99"],  # off the 4x4 board's 41 states
    ],
)
def test_cli_bad_input_exits_2(tmp_path, capsys, args):
    rc = main(["simulate", "--board", "4", *args, "--out", str(tmp_path / "x.gif")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("coilbot: error:") and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.gif").exists()


def test_an_illegal_step_names_the_states_one_move_reaches(tmp_path, capsys):
    # The README of 0.1 showed --path 138 127 116: 127 is lattice (10, 22), 116 is (10, 0).
    # From (10, 22) the diagonal moves reach (9, 21) = 115 (NW) and (11, 21) = 138 (SW); NE/SE leave the lattice.
    rc = main(["simulate", "--board", "11", "--path", "138", "127", "116", "--out", str(tmp_path / "m.gif")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1
    assert "--path 127 -> 116 is not one diagonal move; from 127 one move reaches 115 (NW), 138 (SW)." in err
    assert "`coilbot plan --board 11 --start 127 --goal 116` prints a legal path" in err
