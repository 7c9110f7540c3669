"""The closed loop for several robots on the virtual rig: phases, identities, re-planning, stops, the CLI."""

import json

import numpy as np
import pytest

from coilbot.cli import main
from coilbot.control.joint import joint_planner, phase_frames
from coilbot.control.loop import PhysicsPlant, VirtualRig
from coilbot.errors import BadInput
from coilbot.hardware.camera import SimulatedCamera
from coilbot.layout import CoilArray, Lattice
from coilbot.physics.simulator import NO_NOISE, Simulator

LAT = Lattice(11)
BOARD = CoilArray(11)


@pytest.fixture(scope="module")
def camera():
    return SimulatedCamera(LAT, seed=0)


def _state(r, c):
    return LAT.waypoint_number(r, c)


def test_phase_frames_compose_every_robot_and_refuse_a_shared_coil():
    # two holds far apart: one frame, each robot's coil at its current, nothing else on
    frames = phase_frames(BOARD, [(11, 11), (3, 3)], ["STAY", "STAY"])
    assert len(frames) == 1
    grid, dur = frames[0]
    assert dur == pytest.approx(0.25) and grid[5, 5] == 1.0 and grid[1, 1] == 1.0 and np.abs(grid).sum() == 2.0
    # a move beside a hold: the hold lasts the whole move (its last phase kept), the move's steps are the frames
    frames = phase_frames(BOARD, [(11, 11), (3, 3)], ["NE", "STAY"])
    assert sum(d for _, d in frames) == pytest.approx(1.14) and all(g[1, 1] == 1.0 for g, _ in frames)
    # coil (5, 7) repels in the move and attracts in the hold: not one board frame
    with pytest.raises(BadInput, match="cannot share a phase"):
        phase_frames(BOARD, [(11, 11), (9, 13)], ["NE", "STAY"])


def test_a_single_robot_plant_moves_as_before():
    # the multi-magnet plant, one robot: the single-robot simulator's path, with the same draws
    from coilbot.actuation import pattern_for_move
    from coilbot.physics.simulator import Noise

    sim = Simulator(BOARD)
    pat = pattern_for_move(BOARD, (11, 11), "NE")
    noise = Noise(current_sigma=0.03)
    plant = PhysicsPlant(sim, LAT.position(11, 11), noise=noise, seed=4)
    rng = np.random.default_rng(4)
    xy = LAT.position(11, 11)
    for grid, dur in zip(pat.as_grid(11), pat.durations):
        plant.set_currents(grid)
        plant.advance(dur)
        on = np.argwhere(grid != 0)
        xy = sim.run(xy, BOARD.coil_xy(on[:, 0] + 1, on[:, 1] + 1), grid[on[:, 0], on[:, 1]][None], [dur],
                     noise=noise, seed=rng).final[0]
    np.testing.assert_allclose(plant.position(), xy, atol=1e-12)
    assert np.linalg.norm(xy - LAT.position(10, 12)) < 0.5e-3


def test_robots_on_the_rig_feel_each_other():
    # two unheld robots 7 mm apart, no current: they repel (like poles) in the plant
    sim = Simulator(BOARD)
    plant = PhysicsPlant(sim, np.array([[-3.5e-3, 0.0], [3.5e-3, 0.0]]), noise=NO_NOISE)
    plant.advance(0.2)
    gap = np.linalg.norm(np.diff(plant.positions(), axis=0))
    assert gap > 8e-3 and plant.contacts == 0 and plant.min_separation == pytest.approx(7e-3)


def test_three_robots_reach_their_goals_with_coils_off_after(camera):
    starts = [_state(11, 11), _state(3, 3), _state(19, 19)]
    goals = [_state(11, 15), _state(3, 7), _state(15, 19)]
    with VirtualRig(11, starts, seed=1, camera=camera) as rig:
        res = rig.run_joint(goals, max_steps=20)
        assert not np.any(rig.virtual.currents())
    assert res.reached == [True, True, True] and res.stop_reason == "goal"
    assert [p[0] for p in res.paths] == starts and [p[-1] for p in res.paths] == goals
    assert res.steps == 4 and res.contacts == 0 and res.replans == 0  # each robot: 4 diagonal moves
    assert all(e < 0.5 for e in res.final_error_mm)
    assert res.min_separation_mm > 14  # the rule kept them apart (the closest they start is 20 mm)
    # every phase went to the board as whole frames within the supply limit
    assert 0 < max(e.total_current_a for e in res.log) <= 60


def test_a_robot_that_ends_off_its_waypoint_is_replanned(camera):
    starts, goals = [_state(11, 11), _state(3, 3)], [_state(11, 15), _state(3, 7)]
    with VirtualRig(11, starts, seed=2, camera=camera) as rig:
        calls = []
        plan = joint_planner(11, goals)

        def counted(states):
            calls.append(list(states))
            return plan(states)

        advance, done = rig.plant.advance, []

        def knocked(duration):
            advance(duration)
            if not done and rig.plant.t > 1.14 - 1e-9:  # after the first phase: robot 0 knocked back
                rig.plant.xy[0] = LAT.position(11, 11)
                done.append(True)

        rig.plant.advance = knocked
        res = rig.run_joint(goals, counted, max_steps=20)
    assert res.reached == [True, True] and res.replans == 1 and len(calls) == 2
    assert calls[1][0] == starts[0]  # re-planned from where robot 0 was seen
    assert res.log[1].replanned and not res.log[2].replanned


def test_a_lost_robot_stops_the_run_with_every_coil_off(camera):
    starts, goals = [_state(11, 11), _state(3, 3)], [_state(11, 15), _state(3, 7)]
    with VirtualRig(11, starts, seed=3, camera=camera) as rig:
        advance = rig.plant.advance

        def lose(duration):
            advance(duration)
            rig.plant.lost = np.array([False, True])

        rig.plant.advance = lose
        res = rig.run_joint(goals, max_steps=20)
        assert not np.any(rig.virtual.currents())
    assert res.stop_reason.startswith("robot 1 lost") and res.reached == [False, False] and res.steps == 1


def test_cli_runs_several_robots_and_prints_the_json(capsys, tmp_path):
    args = ["run", "--robot", f"{_state(11, 11)}:{_state(11, 15)}", "--robot", f"{_state(3, 3)}:{_state(3, 7)}",
            "--json", "--log", str(tmp_path)]
    assert main(args) == 0
    doc = json.loads(capsys.readouterr().out)
    assert set(doc) >= {"reached", "steps", "paths", "final_error_mm", "min_separation_mm", "contacts"}
    assert doc["reached"] == [True, True] and doc["contacts"] == 0 and doc["steps"] == 4
    assert len(doc["paths"]) == 2 and len(doc["final_error_mm"]) == 2 and doc["min_separation_mm"] > 14
    csv = (tmp_path / "run.csv").read_text().splitlines()
    assert csv[0].startswith("step,time_s,robot,state") and len(csv) == 1 + 2 * (doc["steps"] + 1)
    assert (tmp_path / "run.avi").stat().st_size > 10_000
    # an edge-corner goal is refused with the reason, one line, exit 2
    assert main(["run", "--robot", f"{_state(11, 11)}:1", "--robot", f"{_state(3, 3)}:{_state(3, 7)}"]) == 2
    assert "board-edge corner" in capsys.readouterr().err
