"""Closed loop end to end: physics + virtual board (through a pty) + simulated camera + tracker + policy."""

import json

import numpy as np
import pytest

from coilbot.actuation import pattern_for_move
from coilbot.cli import main
from coilbot.control.loop import PhysicsPlant, VirtualRig, dp_policy, pattern_currents, policy_from_mapping
from coilbot.hardware.camera import SimulatedCamera
from coilbot.layout import CoilArray, Lattice
from coilbot.physics.simulator import NO_NOISE, Simulator

LAT = Lattice(11)
GOAL = 85
# Five starts spread over the board, all coil centres off the outer lattice ring:
# the edge corners cannot be held exactly (see coilbot.actuation), and a policy
# that hugs the edge can lose the robot there; test_the_board_corner_* covers one.
STARTS = (253, 243, 23, 138, 188)


@pytest.fixture(scope="module")
def camera():
    return SimulatedCamera(LAT, seed=0)


def _moves(a: int, b: int, lat: Lattice = LAT) -> int:
    (r1, c1), (r2, c2) = lat.waypoint_point(a), lat.waypoint_point(b)
    return max(abs(r1 - r2), abs(c1 - c2))  # diagonal moves: Chebyshev distance on the lattice


def test_plant_through_the_board_matches_the_simulator_directly():
    # Currents that went host -> frames -> firmware twin -> PCA9685/SX1509 registers
    # -> VirtualBoard.currents() move the robot like the pattern's own currents.
    from coilbot.hardware.board import CoilBoard
    from coilbot.hardware.board_map import default_board_map
    from coilbot.hardware.virtual_board import VirtualBoard, VirtualBoardServer

    arr = CoilArray(11)
    sim = Simulator(arr)
    start = LAT.waypoint_point(138)
    pat = pattern_for_move(arr, start, "NW")
    ref = sim.run(LAT.position(*start), pat.coil_xy(arr), pat.currents, pat.durations).final[0]
    plant = PhysicsPlant(sim, LAT.position(*start), noise=NO_NOISE)
    bm = default_board_map(11)
    with VirtualBoardServer(VirtualBoard(bm, on_change=plant.set_currents)) as srv:
        with CoilBoard.open(srv.serve_pty(), bm) as dev:
            for currents, duration in pattern_currents(pat, 11):
                dev.set_currents(currents)
                plant.advance(duration)
    # Duty quantisation (1/4096 of full scale) is the only difference.
    assert np.linalg.norm(plant.xy - ref) < 2e-6
    assert np.linalg.norm(plant.xy - LAT.position(*pat.target)) < 0.5e-3


def _sarsa_policy():
    from coilbot.mdp.builders import waypoint_mdp
    from coilbot.tabular.td import paper_sarsa

    mdp = waypoint_mdp(11, goal=GOAL)
    res = paper_sarsa(mdp, episodes=3000, seed=0)
    return policy_from_mapping({mdp.states[s]: mdp.actions[int(a)] for s, a in enumerate(res.policy)}, LAT)


@pytest.mark.slow
@pytest.mark.parametrize("which", ["dp", "sarsa"])
def test_dp_and_sarsa_policies_reach_the_goal_from_five_starts(which, camera):
    policy = dp_policy(11, GOAL) if which == "dp" else _sarsa_policy()
    for k, start in enumerate(STARTS):
        with VirtualRig(11, start, seed=k, camera=camera) as rig:
            res = rig.run(policy, GOAL, max_steps=40)
            assert not np.any(rig.virtual.currents())  # the loop ends with every coil off
        assert res.reached, (which, start, res.as_json())
        assert res.path[0] == start and res.path[-1] == GOAL
        assert res.final_error_mm < 0.5
        if which == "dp":
            assert res.steps == _moves(start, GOAL)  # every move landed: the shortest path
        # the tracker agreed with the true position at every step to well under a waypoint spacing
        errs = [np.hypot(e.x_mm - e.true_x_mm, e.y_mm - e.true_y_mm) for e in res.log]
        assert max(errs) < 0.05


def test_lost_robot_stops_the_loop_with_all_off(camera):
    with VirtualRig(11, 138, camera=camera) as rig:
        rig.plant.lost = True
        res = rig.run(dp_policy(11, GOAL), GOAL)
        assert res.stop_reason == "robot lost" and not res.reached and res.path == []
        assert not np.any(rig.virtual.currents())


def test_a_move_off_the_board_stops_the_loop(camera):
    with VirtualRig(11, 1, camera=camera) as rig:  # state 1: the board's NW corner point
        res = rig.run(lambda s: "NW", GOAL)
        assert res.stop_reason.startswith("no coil pattern for NW from state 1")
        assert not np.any(rig.virtual.currents())


def test_cli_run_json_and_policy_file(tmp_path, capsys):
    assert main(["run", "--start", "109", "--goal", "85", "--json", "--log", str(tmp_path / "log")]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["reached"] and doc["steps"] == _moves(109, 85) and doc["path"][0] == 109 and doc["path"][-1] == 85
    assert set(doc) >= {"reached", "steps", "path", "final_error_mm"}
    csv = (tmp_path / "log" / "run.csv").read_text().splitlines()
    assert csv[0].startswith("step,time_s,state") and len(csv) == doc["steps"] + 2
    assert (tmp_path / "log" / "run.avi").stat().st_size > 10_000
    # A policy file in `coilbot learn --json` shape: always SE from 109 walks away from 85 and
    # off the board; the run stops and exits 1.
    pol = tmp_path / "pol.json"
    pol.write_text(json.dumps({"policy": {str(s): "SE" for s in range(1, 266)} | {"off": "STAY"}}))
    assert main(["run", "--policy", str(pol), "--start", "109", "--goal", "85", "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert not doc["reached"] and doc["stop_reason"].startswith("no coil pattern")
    assert main(["run", "--camera", "sim", "--port", "/dev/ttyACM9"]) == 2
    assert "only --port virtual moves" in capsys.readouterr().err
    assert main(["run", "--policy", str(tmp_path / "none.json")]) == 2


def test_a_solve_json_policy_feeds_run(tmp_path, capsys):
    # 0.1 refused it: `solve --json` prints null for terminal states.
    board = tmp_path / "board.json"
    assert main(["mdp", "waypoint", "--board", "11", "--out", str(board)]) == 0
    capsys.readouterr()
    assert main(["solve", str(board), "--json"]) == 0
    policy = tmp_path / "policy.json"
    policy.write_text(capsys.readouterr().out)
    assert json.loads(policy.read_text())["policy"]["13"] is None  # the goal, centre of coil (1, 1)
    # 37 is the centre of coil (2, 2): NW to corner 25, NW to 13.
    assert main(["run", "--policy", str(policy), "--port", "virtual", "--start", "37", "--goal", "13", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["path"] == [37, 25, 13]


def test_reproduce_module_writes_the_run_and_its_video(tmp_path):
    from coilbot.experiments import closed_loop

    paths = closed_loop.reproduce(tmp_path, quick=True, full=False)
    names = {p.name for p in paths}
    assert names == {"closed_loop.json", "closed_loop.md", "closed_loop.csv", "closed_loop.png", "closed_loop.avi"}
    doc = json.loads((tmp_path / "closed_loop.json").read_text())
    assert doc["reached"] and doc["path"] == [109, 97, 85] and doc["max_tracking_error_mm"] < 0.05
    import cv2

    video = cv2.VideoCapture(str(tmp_path / "closed_loop.avi"))
    n = 0
    while video.read()[0]:
        n += 1
    assert n == len(doc["path"])  # one frame per observation


def test_a_rectangular_board_with_a_south_up_robot_runs_the_loop_on_a_generated_map():
    # 8 x 12 coils (6 control units behind a mux, generated), the robot south pole up: the patterns'
    # currents are reversed for it all the way through the firmware twin to the simulated magnet.
    from coilbot.actuation import params_for
    from coilbot.hardware.board_map import generated_board_map
    from coilbot.physics.robot import Robot

    arr = CoilArray(8, 12)
    sim = Simulator(arr, robot=Robot(polarity=-1))
    lat = arr.lattice
    start, goal = lat.waypoint_number(*lat.coil_centre(4, 5)), lat.waypoint_number(*lat.coil_centre(2, 9))
    with VirtualRig(arr, start, sim=sim, seed=3) as rig:
        assert rig.board_map == generated_board_map(8, 12) and len(rig.board_map.units) == 6
        assert rig.params == params_for(sim)
        result = rig.run(dp_policy(lat, goal), goal, max_steps=12)
    assert result.reached and result.steps == _moves(start, goal, lat)
    assert result.final_error_mm < 0.5
    with pytest.raises(Exception, match="is not the rig's 8x12"):
        VirtualRig(arr, start, sim=Simulator(CoilArray(8)))
