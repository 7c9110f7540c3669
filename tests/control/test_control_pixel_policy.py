"""`coilbot run --policy CHECKPOINT`: a DQN checkpoint acting on the simulated camera image in the closed loop."""

import json
from pathlib import Path

import numpy as np

import coilbot
from coilbot.cli import main
from coilbot.control.loop import VirtualRig
from coilbot.control.pixel_policy import CheckpointPolicy
from coilbot.layout import WAYPOINT_ACTIONS, Lattice

CHECKPOINTS = Path(coilbot.__file__).resolve().parent / "data" / "checkpoints"
CAMERA = CHECKPOINTS / "camera11_waypoint"
LAT = Lattice(11)


def test_the_policy_sees_the_robot_where_the_training_views_draw_it():
    pol = CheckpointPolicy(CAMERA, LAT, 13)
    assert pol.camera and pol.env.pixels == 56
    for state in (37, 253):
        with VirtualRig(11, state, seed=1) as rig:
            pol.observe(rig.camera.read(), rig.tracker)
            seen = pol.observation(state).astype(int)
            rig.camera.position = None  # the empty board, same camera
            pol.observe(rig.camera.read(), rig.tracker)
            empty = pol.observation(state).astype(int)
        rows, cols = np.nonzero(np.abs(seen - empty).max(axis=-1) > 40)
        r, c = LAT.waypoint_point(state)
        px = 56 / LAT.size  # view pixels per lattice step; point (r, c) is centred at ((r + 0.5) px, (c + 0.5) px)
        assert len(rows) > 0
        assert abs(rows.mean() + 0.5 - (r + 0.5) * px) < 1.0 and abs(cols.mean() + 0.5 - (c + 0.5) * px) < 1.0


def test_cli_runs_the_shipped_camera_checkpoint_on_the_virtual_rig(capsys):
    # The issue's spelling (`--board virtual`, 0.1's) and main's (`--port virtual`) run the same loop.
    for connection in (["--board", "virtual"], ["--port", "virtual"]):
        code = main(["run", "--policy", str(CAMERA), *connection, "--camera", "sim", "--start", "37", "--goal", "13",
                     "--max-steps", "3", "--json"])
        doc = json.loads(capsys.readouterr().out)
        assert code == (0 if doc["reached"] else 1)
        assert doc["path"][0] == 37 and doc["steps"] <= 3
    # The loop took the checkpoint's own actions: the same rig and seed driven directly gives the same path.
    with VirtualRig(11, 37, seed=0) as rig:
        res = rig.run(CheckpointPolicy(CAMERA, LAT, 13), 13, max_steps=3)
    assert res.path == doc["path"]
    assert all(e.action in WAYPOINT_ACTIONS for e in res.log if e.action is not None)


def test_a_lattice_checkpoint_is_refused_with_the_fix(capsys):
    assert main(["run", "--policy", str(CHECKPOINTS / "pixels11_fixed"), "--json"]) == 2
    assert "not on the waypoint moves" in capsys.readouterr().err
