"""CameraPixels-v0: Pixels-v0 on the waypoints, seen through randomised simulated cameras."""

import numpy as np
import pytest

from coilbot.control.camera_env import BoardView, CameraPixelsEnv, random_camera
from coilbot.hardware.camera import CameraModel, SimulatedCamera
from coilbot.hardware.tracker import Tracker
from coilbot.layout import WAYPOINT_ACTIONS, Lattice

N, PIXELS = 3, 28


@pytest.fixture(scope="module")
def plain():
    return CameraPixelsEnv(N, pixels=PIXELS, cameras=2, randomise=False)


def _full_pipeline_view(state_point, goal_point) -> np.ndarray:
    """Camera 0 of the pool rendered whole (1280x960) with the robot, calibrated, warped: the reference."""
    lat = Lattice(N)
    model, lighting, blur = random_camera(np.random.default_rng([0, 0]))
    cam = SimulatedCamera(lat, model=model, seed=0, noise=0.0, blur=blur, lighting=lighting)
    nominal = CameraModel()
    view = BoardView(lat, Tracker(lat, nominal.K, nominal.dist).calibrate(cam.render(None)), PIXELS)
    img = view.warp(cam.render(lat.position(*state_point)).astype(np.float32))
    out = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    return view.mark_goal(out, goal_point)


def test_assembled_view_equals_the_warped_full_frame(plain):
    obs, info = plain.reset(seed=3)
    assert plain.action_space.n == len(WAYPOINT_ACTIONS) and obs.shape == (PIXELS, PIXELS, 3)
    for _ in range(3):
        ref = _full_pipeline_view(plain.point_of(plain.s), plain.point_of(plain.goal))
        # Empty board + the robot's change (cropped where it is below 0.05 grey levels) is the warped
        # frame up to rounding: at most one grey level apart, and the robot is really in the view.
        assert np.abs(obs.astype(int) - ref.astype(int)).max() <= 1
        assert np.abs(obs.astype(int) - plain._view(plain.off, plain.goal, plain._look, plain.np_random)).max() > 20
        obs, *_ = plain.step(int(WAYPOINT_ACTIONS.index("STAY")))


def test_randomised_looks_are_seeded_and_differ_between_episodes():
    a, b = (CameraPixelsEnv(N, pixels=PIXELS, cameras=2) for _ in range(2))
    fa, fb = a.reset(seed=11)[0], b.reset(seed=11)[0]
    assert np.array_equal(fa, fb)  # same seed, same camera, noise, lamp and offset
    looks = {a.reset(seed=s)[0].tobytes() for s in range(4)}
    assert len(looks) == 4
