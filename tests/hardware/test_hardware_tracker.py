"""Simulated camera and colour tracker: calibration, accuracy on 1280x960 frames, waypoints, video files."""

import numpy as np
import pytest

from coilbot.errors import BadInput, HardwareError
from coilbot.hardware.camera import CameraModel, OpenCVCamera, SimulatedCamera, distort_normalised, undistort_normalised
from coilbot.hardware.tracker import Tracker, calibrate_from_points
from coilbot.layout import Lattice

LAT = Lattice(11)
HALF = LAT.n * LAT.pitch / 2


@pytest.fixture(scope="module")
def cam():
    return SimulatedCamera(LAT, seed=11)


@pytest.fixture(scope="module")
def tracker(cam):
    trk = Tracker(LAT, cam.model.K, cam.model.dist)
    trk.calibrate(cam.render(None))
    return trk


def test_distortion_model_round_trip_and_opencv_projection():
    import cv2

    m = CameraModel()
    rng = np.random.default_rng(0)
    xy = rng.uniform(-0.2, 0.2, (500, 2))
    back = undistort_normalised(distort_normalised(xy, m.dist) * [m.K[0, 0], m.K[1, 1]] + m.K[:2, 2], m.K, m.dist)
    np.testing.assert_allclose(back, xy, atol=1e-12)
    pts = np.column_stack([rng.uniform(-0.03, 0.03, (50, 2)), rng.uniform(0, 1e-3, 50)])
    uv = m.project(pts)
    # Our projection of board points equals OpenCV's projectPoints, and board_points inverts it.
    rvec, _ = cv2.Rodrigues(m.R)
    ref, _ = cv2.projectPoints(pts, rvec, m.t, m.K, m.dist)
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), atol=1e-9)
    for k in range(len(pts)):
        np.testing.assert_allclose(m.board_points(uv[k], pts[k, 2]), pts[k, :2], atol=1e-10)


def test_frames_are_seeded_1280x960_and_show_the_robot(cam):
    frames = []
    for seed in (5, 5, 6):
        cam.rng = np.random.default_rng(seed)  # the noise is the only random part
        frames.append(cam.render((0.0, 0.0)))
    a, b, c = frames
    assert a.shape == (960, 1280, 3) and a.dtype == np.uint8
    assert np.array_equal(a, b)
    assert not np.array_equal(a, c) and np.abs(a.astype(int) - c).mean() < 5  # only the noise differs
    u, v = np.round(cam.model.project(np.array([0.0, 0.0, cam.robot_top]))).astype(int)
    assert a[v, u, 2] > 150 and a[v, u, 1] < 90  # magenta at the robot's projected centre


def test_calibration_recovers_the_camera_pose(cam, tracker):
    cal = tracker.calibration
    assert cal.residual_px < 0.05
    np.testing.assert_allclose(cal.R, cam.model.R, atol=5e-4)
    np.testing.assert_allclose(cal.t, cam.model.t, atol=5e-5)  # 50 um of a 250 mm distance
    # Homography maps board points to undistorted pixels.
    p = cal.H @ np.array([0.01, -0.02, 1.0])
    und = undistort_normalised(cam.model.project(np.array([0.01, -0.02, 0.0])), cam.model.K, cam.model.dist)
    np.testing.assert_allclose(p[:2] / p[2], und * [cam.model.K[0, 0], cam.model.K[1, 1]] + cam.model.K[:2, 2],
                               atol=0.05)


@pytest.mark.slow
def test_tracking_accuracy_over_random_positions(cam, tracker):
    rng = np.random.default_rng(2)
    # Anywhere a waypoint can be, up to the board's edge corners (the disc then overhangs the array).
    true = rng.uniform(-HALF, HALF, (80, 2))
    frames = [cam.render(xy) for xy in true]
    err = np.array([tracker.locate(f).xy - xy for f, xy in zip(frames, true)])
    rms = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    print(f"tracking RMS over {len(true)} random positions: {rms * 1e3:.4f} mm, max {np.abs(err).max() * 1e3:.4f} mm")
    assert rms <= 0.1e-3  # the bar
    assert rms <= 0.01e-3  # what this pipeline achieves on the simulator (measured ~0.002 mm)
    # Without an empty-board background frame (robot in view at calibration) the local
    # background estimate is used: worse near copper/PCB borders, still inside the bar.
    background, tracker.background = tracker.background, None
    try:
        err = np.array([tracker.locate(f).xy - xy for f, xy in zip(frames[:40], true[:40])])
    finally:
        tracker.background = background
    rms_local = float(np.sqrt(np.mean(np.sum(err**2, axis=1))))
    print(f"tracking RMS without a background frame: {rms_local * 1e3:.4f} mm")
    assert rms_local <= 0.1e-3


def test_ignoring_distortion_or_robot_height_costs_accuracy(cam):
    rng = np.random.default_rng(3)
    lim = HALF - 1.7e-3
    true = rng.uniform(-lim, lim, (12, 2))
    frames = [cam.render(xy) for xy in true]
    for trk in (Tracker(LAT, cam.model.K, np.zeros(5)), Tracker(LAT, cam.model.K, cam.model.dist, robot_top=0.0)):
        trk.calibrate(cam.render(None))
        err = np.array([trk.locate(f).xy - xy for f, xy in zip(frames, true)])
        assert np.sqrt(np.mean(np.sum(err**2, axis=1))) > 0.03e-3


def test_nearest_waypoint_and_paper_state(cam, tracker):
    rng = np.random.default_rng(4)
    for state in (138, 85, 1, 265, 23):
        r, c = LAT.waypoint_point(state)
        xy = LAT.position(r, c) + rng.uniform(-0.4e-3, 0.4e-3, 2)
        xy = np.clip(xy, -(HALF - 1.7e-3), HALF - 1.7e-3)
        ob = tracker.locate(cam.render(xy))
        assert ob.state == LAT.waypoint_number(*LAT.nearest_waypoint(xy))
        assert ob.point == LAT.nearest_waypoint(xy)


def test_missing_robot_uncalibrated_and_no_fiducials(cam, tracker):
    assert tracker.locate(cam.render(None)) is None
    with pytest.raises(BadInput, match="not calibrated"):
        Tracker(LAT, cam.model.K, cam.model.dist).locate(cam.render(None))
    blank = np.full((960, 1280, 3), 40, np.uint8)
    with pytest.raises(HardwareError, match="4 fiducial dots, found 0"):
        Tracker(LAT, cam.model.K, cam.model.dist).calibrate(blank)
    with pytest.raises(BadInput, match="uint8 BGR"):
        tracker.locate(np.zeros((960, 1280), np.uint8))


def test_four_clicked_corners_calibrate_too(cam):
    corners = np.array([[-HALF, HALF], [HALF, HALF], [HALF, -HALF], [-HALF, -HALF]])
    clicked = cam.model.project(np.column_stack([corners, np.zeros(4)])) + [[0.2, -0.1], [-0.1, 0.2], [0.1, 0.1],
                                                                            [-0.2, 0.0]]
    cal = calibrate_from_points(clicked, corners, cam.model.K, cam.model.dist)
    trk = Tracker(LAT, cam.model.K, cam.model.dist)
    object.__setattr__(trk, "calibration", cal)
    xy = np.array([0.004, -0.012])
    # Clicks a fraction of a pixel off (~0.015 mm per 0.2 px) still track well inside 0.1 mm.
    assert np.linalg.norm(trk.locate(cam.render(xy)).xy - xy) < 0.05e-3
    with pytest.raises(BadInput, match=">= 4"):
        calibrate_from_points(clicked[:3], corners[:3], cam.model.K, cam.model.dist)


def test_opencv_camera_reads_a_video_file(cam, tracker, tmp_path):
    import cv2

    path = tmp_path / "run.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 1.0, (1280, 960))
    assert writer.isOpened()
    true = [np.array([0.003 * k, -0.002 * k]) for k in range(4)]
    for xy in true:
        writer.write(cam.render(xy))
    writer.release()
    video = OpenCVCamera(str(path))
    for xy in true:
        ob = tracker.locate(video.read())
        assert np.linalg.norm(ob.xy - xy) < 0.1e-3  # through JPEG compression
    with pytest.raises(HardwareError, match="returned no frame"):
        video.read()
    video.close()
    with pytest.raises(HardwareError, match="cannot open camera"):
        OpenCVCamera(str(tmp_path / "none.avi"))


# -- several identical robots ---------------------------------------------------------


def test_assignment_is_optimal_and_handles_missing_blobs():
    from coilbot.hardware.tracker import assign_identities

    prev = np.array([[0.0, 0.0], [10e-3, 0.0], [0.0, 10e-3]])
    # blobs listed in another order, each moved a little: robot k is the blob nearest its last position
    cur = np.array([[0.5e-3, 10e-3], [-0.3e-3, 0.2e-3], [9.6e-3, 0.4e-3]])
    np.testing.assert_array_equal(assign_identities(prev, cur), [1, 2, 0])
    # Robots at 0 and 1 mm, blobs at 0.6 and -1.2 mm: robot 0 taking its nearest blob first would leave
    # robot 1 2.2 mm from the other (0.36 + 4.84 mm^2); the optimum swaps them (1.44 + 0.16 mm^2).
    prev2 = np.array([[0.0, 0.0], [1.0e-3, 0.0]])
    cur2 = np.array([[0.6e-3, 0.0], [-1.2e-3, 0.0]])
    np.testing.assert_array_equal(assign_identities(prev2, cur2), [1, 0])
    # one blob for two robots: the nearer robot gets it, the other none
    np.testing.assert_array_equal(assign_identities(prev, cur[:2]), [1, -1, 0])


def test_identities_survive_swapped_blob_order_and_a_lost_blob_stops(cam, tracker):
    from coilbot.hardware.tracker import MultiTracker, TrackingLost

    a, b, c = np.array([-12e-3, 5e-3]), np.array([8e-3, -6e-3]), np.array([15e-3, 15e-3])
    mt = MultiTracker(tracker, [a, b, c])
    first = mt.update(cam.render(np.array([a, b, c])))
    np.testing.assert_allclose([o.xy for o in first], [a, b, c], atol=0.05e-3)
    # Robot 0 and 1 move towards each other; the frame lists the blobs largest-first, whatever their identity.
    a2, b2 = a + [3.5e-3, -1e-3], b + [-3.5e-3, 1e-3]
    obs = mt.update(cam.render(np.array([c, b2, a2])))
    np.testing.assert_allclose([o.xy for o in obs], [a2, b2, c], atol=0.05e-3)
    assert [o.state for o in obs] == [LAT.waypoint_number(*LAT.nearest_waypoint(p)) for p in (a2, b2, c)]
    # A frame without robot 2 stops the run, naming it.
    with pytest.raises(TrackingLost, match="robot 2 lost"):
        mt.update(cam.render(np.array([a2, b2])))


def test_merged_and_extra_blobs_and_jumps_stop(cam, tracker):
    from coilbot.hardware.tracker import MultiTracker, TrackingLost

    a, b = np.array([0.0, 0.0]), np.array([10e-3, 0.0])
    mt = MultiTracker(tracker, [a, b])
    mt.update(cam.render(np.array([a, b])))
    d = 3.125e-3  # touching discs: one blob of twice the area
    with pytest.raises(TrackingLost, match="robots 0 and 1 merged"):
        mt.update(cam.render(np.array([[4e-3, 0.0], [4e-3 + d, 0.0]])))
    mt = MultiTracker(tracker, [a, b])
    with pytest.raises(TrackingLost, match="3 robot-coloured blobs for 2 robots"):
        mt.update(cam.render(np.array([a, b, [-15e-3, -15e-3]])))
    mt = MultiTracker(tracker, [a, b], max_jump=4e-3)
    with pytest.raises(TrackingLost, match="robot 1 moved 6.0 mm"):
        mt.update(cam.render(np.array([a, b + [6e-3, 0.0]])))
