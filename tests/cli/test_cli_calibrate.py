"""``--rig`` on the commands, ``run --log`` as calibration data, ``coilbot calibrate``'s errors, the prior note."""

import json

import numpy as np

from coilbot.actuation.estimate import MoveOutcomes, wilson_interval
from coilbot.cli import main
from coilbot.experiments.paper import prior_note
from coilbot.layout import WAYPOINT_ACTIONS, Lattice
from coilbot.mdp.io import read_mdp
from coilbot.physics.calibrate import _segments, parse_log
from coilbot.physics.rig import DEFAULT_PRIOR, Rig, RigFile, to_toml


def _rig_file(path, **kw):
    path.write_text(to_toml(RigFile(rig=Rig(**kw)).as_dict()))
    return str(path)


def test_mdp_physics_with_a_rig_that_sticks_keeps_every_robot_where_it_was(tmp_path, capsys):
    # drivers delivering 1e-4 of the commanded current: in a move's ~1 s the magnet creeps a micrometre, so every
    # move ends on its start (friction would not do: a pattern that lifts the magnet frees it from the glass)
    stuck = _rig_file(tmp_path / "stuck.toml", current_scale=1e-4)
    out = tmp_path / "m.json"
    assert main(["mdp", "physics", "--board", "4", "--rollouts", "2", "--rig", stuck, "--out", str(out)]) == 0
    mdp = read_mdp(out)
    lat = Lattice(4)
    stay = WAYPOINT_ACTIONS.index("STAY")
    for s in range(lat.n_waypoints):
        for a in range(len(WAYPOINT_ACTIONS)):
            if lat.contains(*lat.step(*lat.waypoint_point(s + 1), WAYPOINT_ACTIONS[a])) or a == stay:
                row = mdp.P[a][[s]].toarray()[0]
                assert row[s] == 1.0 or mdp.terminal[s], (s, a)
    capsys.readouterr()
    assert main(["mdp", "waypoint", "--board", "4", "--rig", stuck, "--out", str(out)]) == 2
    assert "--rig apply to the physics MDP only" in capsys.readouterr().err


def test_run_log_is_calibration_data_and_rig_applies_to_the_virtual_rig(tmp_path, capsys):
    rig = _rig_file(tmp_path / "rig.toml", latency=0.2, tracking_sigma=0.02e-3)
    log = tmp_path / "log"
    lat = Lattice(8)
    start, goal = lat.waypoint_number(*lat.coil_centre(2, 2)), lat.waypoint_number(*lat.coil_centre(1, 1))
    assert main(["run", "--board", "8", "--start", str(start), "--goal", str(goal), "--rig", rig, "--log", str(log),
                 "--frame-interval", "0.1", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["reached"]
    parsed = parse_log((log / "phases.csv").read_text(), (log / "frames.csv").read_text())
    assert set(parsed.phase_step) == {0, 1}  # two moves, centre -> corner -> centre
    assert np.all(np.diff(parsed.frame_time) > 0)
    from coilbot.layout import CoilArray

    batches = _segments([parsed], CoilArray(8))
    assert sum(len(b.start) for b in batches) == 2 and sum(len(b.robot) for b in batches) >= 15
    assert main(["run", "--port", "/dev/ttyACM9", "--camera", "0", "--rig", rig]) == 2
    assert "--port virtual only" in capsys.readouterr().err


def test_calibrate_needs_run_logs(tmp_path, capsys):
    (tmp_path / "empty").mkdir()
    assert main(["calibrate", str(tmp_path / "empty"), "--out", str(tmp_path / "rig.toml")]) == 2
    assert "no phases.csv" in capsys.readouterr().err
    assert main(["calibrate", str(tmp_path / "empty"), "--out", str(tmp_path / "rig.txt")]) == 2


def _outcomes(n, worse=None):
    # every move lands on its target 10 times out of 10; `worse` = (s, a, k): k of them stay at s instead
    lat = Lattice(n)
    W = lat.n_waypoints
    counts = np.zeros((W + 1, 5, W + 1), dtype=np.int64)
    simulated = np.zeros((W + 1, 5), dtype=bool)
    for s in range(W):
        for a, name in enumerate(WAYPOINT_ACTIONS):
            r, c = lat.step(*lat.waypoint_point(s + 1), name)
            if lat.contains(r, c):
                counts[s, a, lat.waypoint_number(r, c) - 1] = 10
                simulated[s, a] = True
    if worse:
        s, a, k = worse
        t = counts[s, a].argmax()
        counts[s, a, t] -= k
        counts[s, a, s] += k
    trials = counts.sum(axis=2)
    lo, hi = wilson_interval(counts, trials[:, :, None])
    return MoveOutcomes(lat, counts, trials, lo, hi, simulated, groups=1)


def test_prior_note_says_whether_the_prior_made_any_move_uncertain():
    same = prior_note(_outcomes(4), DEFAULT_PRIOR)
    assert "repeats the deterministic row" in same and "gap +-0.2 mm" in same
    differs = prior_note(_outcomes(4, worse=(20, 0, 3)), DEFAULT_PRIOR)
    assert "1 of" in differs and "NE from state 21" in differs and "21: 0.300" in differs
