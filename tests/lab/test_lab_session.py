"""LabSession on the virtual rig, without a web server: requests, runs, jogs, the stop, every exit path."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest
from lab_helpers import drive_to_far_goal, energised, far_waypoint, settle, straight_line, wait_for, waypoint_moves_away

from coilbot.errors import BadInput, HardwareError


def true_state(session) -> int:
    lat = session.rig.lattice
    return lat.waypoint_number(*lat.nearest_waypoint(session.rig.truth()))


def on_a_waypoint(session, tol: float = 0.5e-3) -> bool:
    lat, xy = session.rig.lattice, session.rig.truth()
    return bool(np.linalg.norm(xy - lat.position(*lat.nearest_waypoint(xy))) < tol)


@pytest.mark.parametrize(("call", "message"), [
    (lambda s: s.set_goal(1, 85), "robot must be an integer in 0..0"),
    (lambda s: s.set_goal(-1, 85), "robot must be an integer in 0..0"),
    (lambda s: s.set_goal(True, 85), "robot must be an integer in 0..0"),
    (lambda s: s.set_goal(0, 0), "waypoint state must be an integer in 1..265"),
    (lambda s: s.set_goal(0, 266), "waypoint state must be an integer in 1..265"),
    (lambda s: s.set_goal(0, "85"), "waypoint state must be an integer"),
    (lambda s: s.jog(0, "N"), "jog action must be one of 'NE', 'SE', 'SW', 'NW'"),
    (lambda s: s.jog(0, "STAY"), "jog action must be one of 'NE', 'SE', 'SW', 'NW'"),
    (lambda s: s.jog(2, "NE"), "robot must be an integer in 0..0"),
])
def test_bad_requests_are_refused_and_change_nothing(session, call, message):
    before = session.snapshot()
    with pytest.raises(BadInput, match=message):
        call(session)
    after = session.snapshot()
    assert after["robots"][0]["goal"] == before["robots"][0]["goal"] and after["mode"] == before["mode"]


def test_start_needs_a_goal(session):
    assert session.snapshot()["robots"][0]["goal"] is None
    with pytest.raises(BadInput, match="set a goal first"):
        session.start()
    assert session.snapshot()["mode"] == "idle"


def test_the_published_waypoint_pixels_map_back_onto_the_waypoints(session):
    # The page draws and picks waypoints at these pixels: the tracker's own calibration must take each
    # back to its board position, and the true camera must see it within a pixel of there.
    rig, lat = session.rig, session.rig.lattice
    cfg = session.config()
    assert cfg["frame"] == [rig.camera.model.width, rig.camera.model.height] == [640, 480]
    px = np.array([[u, v] for _, u, v in cfg["waypoints"]])
    assert [w[0] for w in cfg["waypoints"]] == list(range(1, lat.n_waypoints + 1))
    board = lat.position(lat.waypoints[:, 0], lat.waypoints[:, 1])
    back = rig.tracker.calibration.board_point(px, rig.tracker.robot_top)
    assert np.max(np.linalg.norm(back - board, axis=1)) < 0.02e-3  # 0.1 px rounding at 0.15 mm/px
    true_px = rig.camera.model.project(np.column_stack([board, np.full(len(board), rig.tracker.robot_top)]))
    assert np.max(np.linalg.norm(true_px - px, axis=1)) < 0.5


def test_a_jog_off_the_board_is_refused(session):
    settle(session)
    lat = session.rig.lattice
    start = session.snapshot()["robots"][0]["state"]
    assert lat.waypoint_point(start) == lat.coil_centre(6, 11)  # the fixture's start, 138, in the east column
    corner = lat.waypoint_number(*lat.step(*lat.waypoint_point(start), "NE"))  # on the east edge
    session.jog(0, "NE")
    wait_for(lambda: session.snapshot()["message"] == f"jog NE: robot 0 at state {corner}", what="the jog")
    with pytest.raises(BadInput, match=f"NE from state {corner} leaves the board"):
        session.jog(0, "NE")


def test_a_jog_makes_one_move_and_is_logged(session):
    settle(session)
    lat = session.rig.lattice
    start = session.snapshot()["robots"][0]["state"]
    action, target = straight_line(lat, start, 1)
    session.jog(0, action)
    wait_for(lambda: f"jog {action}" in session.snapshot()["message"], what="the jog to end")
    assert session.snapshot()["message"] == f"jog {action}: robot 0 at state {target}"
    assert true_state(session) == target and on_a_waypoint(session)
    log = session.run_log()
    assert [e.state for e in log[-2:]] == [start, target] and log[-2].action == action
    assert [e.step for e in log] == list(range(len(log)))
    assert not energised(session)


def test_a_run_reaches_the_goal_and_its_log_downloads(session):
    import cv2

    settle(session)
    start = session.snapshot()["robots"][0]["state"]
    goal = waypoint_moves_away(session.rig.lattice, start, 2)
    session.set_goal(0, goal)
    session.start()
    wait_for(lambda: session.snapshot()["mode"] == "reached", timeout=60, what="the goal")
    snap = session.snapshot()
    assert snap["robots"][0]["state"] == goal and snap["robots"][0]["status"] == "reached"
    assert snap["robots"][0]["path"] == [goal] and snap["run"]["finished"]
    assert true_state(session) == goal
    log = session.run_log()
    assert log[0].state == start and log[-1].state == goal and len(log) == 3  # 2 moves, 3 observations
    assert [e.time_s for e in log] == sorted(e.time_s for e in log)
    csv_rows = session.run_csv().strip().splitlines()
    assert len(csv_rows) == 1 + len(log)
    video = session.run_video()
    cap = cv2.VideoCapture(str(video))
    frames = 0
    while cap.read()[0]:
        frames += 1
    cap.release()
    assert frames == len(log)


def test_pause_finishes_the_move_then_start_resumes_the_same_run(session):
    settle(session)
    lat = session.rig.lattice
    goal = far_waypoint(lat, session.snapshot()["robots"][0]["state"])
    session.set_goal(0, goal)
    session.start()
    wait_for(lambda: session.snapshot()["mode"] == "running", what="the run")  # published at the next frame
    run = session.snapshot()["run"]["id"]
    wait_for(lambda: len(session.run_log()) >= 2, what="a move")
    session.pause()
    wait_for(lambda: not energised(session), what="the coils to go off")
    wait_for(lambda: session.snapshot()["mode"] == "paused", what="the pause to be published")
    steps = len(session.run_log())
    assert on_a_waypoint(session)
    time.sleep(0.5)
    assert len(session.run_log()) == steps and not energised(session)  # held
    session.start()
    wait_for(lambda: len(session.run_log()) > steps + 1, what="the run to go on")
    assert session.snapshot()["run"]["id"] == run
    settle(session)


def test_a_new_goal_turns_a_running_robot(session):
    settle(session)
    lat = session.rig.lattice
    state = session.snapshot()["robots"][0]["state"]
    session.set_goal(0, far_waypoint(lat, state))
    session.start()
    wait_for(lambda: len(session.run_log()) >= 2, what="a move")
    near = waypoint_moves_away(lat, session.snapshot()["robots"][0]["state"], 1)
    session.set_goal(0, near)
    wait_for(lambda: session.snapshot()["mode"] == "reached", timeout=60, what="the new goal")
    assert true_state(session) == near


def test_the_emergency_stop_latches_until_reset(session):
    drive_to_far_goal(session)
    info = session.estop()
    assert info["acked"] is True and info["energised_coils"] == 0 and info["error"] is None
    assert not energised(session)
    for request in (session.start, lambda: session.jog(0, "NE")):
        with pytest.raises(BadInput, match="press Reset first"):
            request()
    time.sleep(0.5)
    assert not energised(session)
    snap = session.snapshot()
    assert snap["mode"] == "stopped" and snap["latched"] and snap["estop"]["acked"]
    session.reset()
    wait_for(lambda: not session.snapshot()["latched"], what="the re-armed state")
    assert session.snapshot()["mode"] == "idle"
    session.start()
    wait_for(lambda: energised(session), what="the coils after the reset")
    settle(session)


def test_a_failure_in_the_loop_switches_the_coils_off_and_the_loop_goes_on(session):
    drive_to_far_goal(session)
    camera = session.rig.camera
    read = camera.read

    def broken():
        raise HardwareError("camera unplugged (test)")

    camera.read = broken
    try:
        wait_for(lambda: not energised(session), what="the coils to go off")
        wait_for(lambda: "camera unplugged" in session.snapshot()["message"], what="the failure to show")
        assert session.snapshot()["mode"] == "failed"
    finally:
        camera.read = read
    seq = session.snapshot()["seq"]
    wait_for(lambda: session.snapshot()["seq"] > seq + 3, what="frames again")
    assert session.loop_alive() and not energised(session)


def test_a_stalled_loop_is_stopped_by_the_supervisor(session):
    from coilbot.lab.session import STALL_S

    drive_to_far_goal(session)
    camera = session.rig.camera
    read = camera.read
    release = threading.Event()

    def hung():
        # Some phases of a move have every coil off: the loop blocks in the first read with a coil on.
        if energised(session):
            release.wait(30)
        return read()

    camera.read = hung
    try:
        wait_for(lambda: not energised(session), timeout=4 * STALL_S, what="the supervisor")
        # The supervisor switched them off (the loop is still stuck in its read), and says so.
        assert "emergency stop (the loop produced no frame for" in session.snapshot()["message"]
        assert session.snapshot()["latched"]
    finally:
        camera.read = read
        release.set()
    session.reset()
    settle(session)


def test_closing_the_session_switches_every_coil_off():
    from coilbot.lab.rig import virtual_rig
    from coilbot.lab.session import LabSession

    session = LabSession(virtual_rig(8, seed=1), speed=2.0).open()
    board = session.rig.virtual
    try:
        drive_to_far_goal(session)
    finally:
        session.close()
    assert not np.any(board.currents())
    assert not session.loop_alive()
    session.close()  # idempotent


def test_the_physics_warm_up_leaves_the_plant_as_it_was():
    """virtual_rig compiles the kernels before serving; the simulated run it then drives is unchanged."""
    from coilbot.control.loop import VirtualRig
    from coilbot.lab.rig import warm_up_physics

    currents = np.zeros((8, 8))
    currents[3, 4] = 0.8
    ends = []
    for warm in (False, True):
        with VirtualRig(8, 28, seed=5) as vr:
            plant = vr.plant
            before = plant.xy.copy(), plant.t, plant.rng.bit_generator.state
            if warm:
                warm_up_physics(plant)
            assert np.array_equal(plant.xy, before[0]) and plant.t == before[1]
            assert plant.rng.bit_generator.state == before[2]
            plant.set_currents(currents)
            plant.advance(0.2)
            ends.append(plant.xy.copy())
    assert not np.array_equal(ends[0], before[0])  # the coil moved the magnet ...
    assert np.array_equal(ends[0], ends[1])  # ... along the same noisy path, warm-up or not
