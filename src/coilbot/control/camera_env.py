"""``coilbot/CameraPixels-v0``: the pixel task seen through the simulated camera, under domain randomisation.

A policy that acts on the camera image itself needs a network trained on
camera images.  This env is Pixels-v0 on the paper's waypoints (the states
and diagonal moves of the closed loop) whose observation is what the loop's
camera shows, brought into the network's input by :class:`BoardView`: the
camera frame (:class:`~coilbot.hardware.camera.SimulatedCamera`: PCB,
copper spirals, fiducials, the magenta robot, perspective, lens distortion,
uneven lighting, blur, sensor noise) warped through the tracker's
calibration to a top-down ``pixels``×``pixels`` view of the board, with the
goal marked in white, as the paper marks its simulator's goal in colour.

Domain randomisation (all of it drawn from seeded generators):

* a pool of ``cameras`` randomised cameras, drawn once from ``camera_seed``
  (:func:`random_camera`): focal length, principal point, radial and
  tangential distortion, tilt, yaw and height of the camera, depth of the
  uneven lighting, optical blur.  Each is calibrated from its own empty
  frame by the :class:`~coilbot.hardware.tracker.Tracker` with the rig's
  *nominal* intrinsics, exactly as the loop calibrates, so a camera whose
  lens differs from the nominal one gives a slightly mis-registered view;
* per episode (from the reset seed): which camera, the sensor noise (0 to
  8 grey levels) and a lamp brightness field over the view (gain 0.75 to
  1.15, a gradient of up to ±15 % across the board);
* per step: the robot's offset from the waypoint (Gaussian, ``jitter``
  metres per axis), as the magnet settles near but not on it.

Rendering a 1280×960 frame costs ~65 ms, too slow for training, so each
camera's view is assembled from parts computed once (:class:`CameraScene`):
the view of the empty board and, per waypoint, the change the robot makes
to the view, both from full :meth:`SimulatedCamera.render` frames through
the same :meth:`BoardView.warp` as the loop uses.  Rendering and warping
are linear up to the final rounding, so the empty view plus the robot's
change is the warped frame of the robot on the board (tested against the
full pipeline); sensor noise is added in the view with the standard
deviation the warp leaves of the camera's (measured once per view).  An
offset robot is its waypoint's change shifted by the offset, sub-pixel.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property, lru_cache

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from coilbot import _checks
from coilbot.envs.pixels import PixelsEnv
from coilbot.envs.rendering import BoardRenderer
from coilbot.layout import Lattice

#: Colour of the goal mark in the view (BGR, as the camera's frames): white, which nothing on the board is.
GOAL_BGR = (255, 255, 255)
#: Samples per view pixel and axis; the view pixel is their mean (anti-aliasing the ~7x downsampling).
SUPERSAMPLE = 4


@dataclass(frozen=True, eq=False)
class BoardView:
    """Warp camera frames to a top-down view of the board: the network's input.

    The view spans the board's lattice like :class:`~coilbot.envs.rendering.BoardRenderer`
    (lattice coordinate ``u`` in ``[-0.5, 2n + 0.5]`` over the image, so the
    point ``(r, c)`` has its pixel centre at ``((r + 0.5) s, (c + 0.5) s)``,
    ``s = pixels / (2n + 1)``).  Each view pixel is the mean of
    ``SUPERSAMPLE``² bilinear samples of the frame at the points of the plane
    of the robot's top face that its sub-pixels see, projected through the
    calibrated camera (pose, intrinsics, distortion).

    Parameters
    ----------
    lattice : Lattice
    calibration : coilbot.hardware.tracker.Calibration
        The tracker's calibration of the camera.
    pixels : int
        Side of the view.
    robot_top : float
        Height of the plane mapped, metres (the robot's top face).
    """

    lattice: Lattice
    calibration: object
    pixels: int = 112
    robot_top: float = 0.15e-3 + 0.79e-3

    def __post_init__(self) -> None:
        _checks.integer(self.pixels, "view side (pixels)", minimum=2 * self.lattice.n + 1,
                        fix=f"a {self.lattice.n}x{self.lattice.n} board needs at least 2n+1 = {2 * self.lattice.n + 1}")

    @cached_property
    def maps(self) -> tuple[np.ndarray, np.ndarray]:
        """``cv2.remap`` maps (camera u, v of every sub-pixel), float32, shape (S·pixels, S·pixels) each."""
        import cv2

        P, S, lat = self.pixels, SUPERSAMPLE, self.lattice
        k = (np.arange(P * S) + 0.5) / S  # view pixel coordinate of each sub-pixel centre
        u = k / (P / lat.size) - 0.5  # lattice coordinate
        rr, cc = np.meshgrid(u, u, indexing="ij")
        xy = lat.position(rr, cc)
        xyz = np.concatenate([xy, np.full(xy.shape[:-1] + (1,), self.robot_top)], axis=-1)
        cal = self.calibration
        rvec, _ = cv2.Rodrigues(cal.R)
        uv, _ = cv2.projectPoints(xyz.reshape(-1, 1, 3), rvec, cal.t, cal.K, cal.dist)
        uv = uv.reshape(P * S, P * S, 2).astype(np.float32)
        return np.ascontiguousarray(uv[..., 0]), np.ascontiguousarray(uv[..., 1])

    def warp(self, frame: np.ndarray) -> np.ndarray:
        """The view of a camera frame: (H, W, 3) -> (pixels, pixels, 3), uint8 for uint8 frames, else float32."""
        import cv2

        mx, my = self.maps
        src = frame if frame.dtype == np.uint8 else np.asarray(frame, dtype=np.float32)
        fine = cv2.remap(src, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return cv2.resize(fine, (self.pixels, self.pixels), interpolation=cv2.INTER_AREA)

    @cached_property
    def noise_gain(self) -> float:
        """Standard deviation of a view pixel per unit of i.i.d. camera pixel noise (the warp averages it down)."""
        import cv2

        mx, my = self.maps
        u0, v0 = int(mx.min()) - 2, int(my.min()) - 2
        u1, v1 = int(mx.max()) + 3, int(my.max()) + 3
        noise = np.random.default_rng(0).standard_normal((v1 - v0, u1 - u0)).astype(np.float32)
        fine = cv2.remap(noise, mx - u0, my - v0, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return float(cv2.resize(fine, (self.pixels, self.pixels), interpolation=cv2.INTER_AREA).std())

    @cached_property
    def _renderer(self) -> BoardRenderer:
        return BoardRenderer(self.lattice.n, pixels=self.pixels)

    def mark_goal(self, view: np.ndarray, goal: tuple[int, int]) -> np.ndarray:
        """``view`` with the goal lattice point marked (in place; the same square as Pixels-v0's goal sprite)."""
        view[self._renderer.sprite_box(int(goal[0]), int(goal[1]))] = GOAL_BGR
        return view


def random_camera(rng: np.random.Generator):
    """One randomised camera around the rig's nominal one: ``(CameraModel, lighting, blur)``.

    Focal length ±3 %, principal point ±20 px, radial distortion k1 ±0.08 and
    k2 ±0.15, tangential ±5e-4, tilt ±2° about each board axis, yaw ±1.7°,
    position ±2 mm sideways and ±10 mm in height; lighting depth 0 to 0.6
    (nominal 0.3); blur 0.5 to 2.5 px (nominal 1.0).
    """
    from coilbot.hardware.camera import CameraModel, rotation

    nominal = CameraModel()
    K = nominal.K.copy()
    K[0, 0] = K[1, 1] = K[0, 0] * rng.uniform(0.97, 1.03)
    K[0, 2] += rng.uniform(-20, 20)
    K[1, 2] += rng.uniform(-20, 20)
    dist = nominal.dist + np.array([rng.uniform(-0.08, 0.08), rng.uniform(-0.15, 0.15),
                                    rng.uniform(-5e-4, 5e-4), rng.uniform(-5e-4, 5e-4), 0.0])
    R = rotation(np.pi + rng.uniform(-0.035, 0.035), rng.uniform(-0.035, 0.035), rng.uniform(-0.03, 0.03))
    t = nominal.t + np.array([rng.uniform(-2e-3, 2e-3), rng.uniform(-2e-3, 2e-3), rng.uniform(-0.01, 0.01)])
    model = CameraModel(K=K, dist=dist, R=R, t=t)
    return model, float(rng.uniform(0.0, 0.6)), float(rng.uniform(0.5, 2.5))


@dataclass
class CameraScene:
    """One camera's view of the board, in parts: the empty board, and per waypoint the robot's change.

    Built by :func:`camera_scene` (cached per process): the camera is
    calibrated from its empty frame by a Tracker that knows only the rig's
    nominal intrinsics, then every waypoint is rendered once without noise.

    Attributes
    ----------
    view : BoardView
    empty : ndarray (P, P, 3) float32
        The view of the board without the robot.
    deltas : list of (row, col, ndarray (h, w, 3) float32)
        Per waypoint state index, the robot's change to the view and where
        its block starts.
    noise_gain : float
        View noise per unit of camera noise.
    """

    view: BoardView
    empty: np.ndarray
    deltas: list = field(repr=False)
    noise_gain: float = 1.0


#: Margin (view pixels) kept around the robot's change, so shifted blocks keep their tails.
_MARGIN = 2


@lru_cache(maxsize=64)
def camera_scene(n: int, pixels: int, camera_seed: int, k: int) -> CameraScene:
    """Scene of camera ``k`` of the pool drawn from ``camera_seed`` (one render per waypoint; cached)."""
    from coilbot.hardware.camera import CameraModel, SimulatedCamera
    from coilbot.hardware.tracker import Tracker

    lattice = Lattice(n)
    rng = np.random.default_rng([camera_seed, k])
    model, lighting, blur = random_camera(rng)
    cam = SimulatedCamera(lattice, model=model, seed=0, noise=0.0, blur=blur, lighting=lighting)
    nominal = CameraModel()
    tracker = Tracker(lattice, nominal.K, nominal.dist)
    blank = cam.render(None)
    view = BoardView(lattice, tracker.calibrate(blank), pixels)
    empty = view.warp(blank.astype(np.float32))
    deltas = []
    for r, c in lattice.waypoints:
        d = view.warp(cam.render(lattice.position(r, c)).astype(np.float32)) - empty
        rows, cols = np.nonzero(np.abs(d).max(axis=-1) > 0.05)
        r0, c0 = max(int(rows.min()) - _MARGIN, 0), max(int(cols.min()) - _MARGIN, 0)
        r1, c1 = min(int(rows.max()) + 1 + _MARGIN, pixels), min(int(cols.max()) + 1 + _MARGIN, pixels)
        deltas.append((r0, c0, np.ascontiguousarray(d[r0:r1, c0:c1])))
    return CameraScene(view, empty, deltas, view.noise_gain)


@lru_cache(maxsize=8)
def noise_bank(seed: int) -> np.ndarray:
    """2**20 standard normals (float32, read-only) that views take their sensor noise from."""
    bank = np.random.default_rng([seed, 1 << 21]).standard_normal(1 << 20, dtype=np.float32)
    bank.setflags(write=False)
    return bank


def shifted(block: np.ndarray, dr: float, dc: float) -> np.ndarray:
    """``block`` moved by ``(dr, dc)`` view pixels, bilinearly, zero filled; same shape."""
    import cv2

    M = np.array([[1.0, 0.0, dc], [0.0, 1.0, dr]])
    return cv2.warpAffine(block, M, (block.shape[1], block.shape[0]), flags=cv2.INTER_LINEAR,
                          borderMode=cv2.BORDER_CONSTANT, borderValue=0)


class CameraPixelsEnv(PixelsEnv):
    """Pixels-v0 on the waypoints, observed through randomised simulated cameras (see the module docstring).

    Same task, dynamics, rewards, episode ends and ``info`` as
    :class:`~coilbot.envs.pixels.PixelsEnv` with ``states="waypoint"``
    (defaults: random goal and start, 60 steps, the loop's ``max_steps``);
    only the frames differ.

    Parameters
    ----------
    n, case, goal, start, max_steps, step_reward, goal_reward, edge_reward
        As for PixelsEnv.
    pixels : int
        Side of the view (the network's input).
    cameras : int
        Size of the randomised camera pool.
    camera_seed : int
        Seeds the pool (and the hindsight frames' draws).
    jitter : float
        Standard deviation of the robot's offset from its waypoint, metres per axis.
    randomise : bool
        False: camera 0 of the pool, no noise, no lamp field, no jitter (for tests and inspection).
    """

    def __init__(self, n: int = 11, case: str = "deterministic", *, goal="random", start="random",
                 max_steps: int = 60, pixels: int = 112, cameras: int = 16, camera_seed: int = 0,
                 jitter: float = 0.15e-3, randomise: bool = True, step_reward: float = -0.01,
                 goal_reward: float = 1.0, edge_reward: float = -1.0, render_mode=None):
        super().__init__(n, case, states="waypoint", goal=goal, start=start, max_steps=max_steps, pixels=pixels,
                         step_reward=step_reward, goal_reward=goal_reward, edge_reward=edge_reward,
                         render_mode=render_mode)
        self.pixels = int(pixels)  # checked by PixelsEnv's renderer
        self.cameras = _checks.positive_int(cameras, "cameras (pool size)")
        self.camera_seed = _checks.integer(camera_seed, "camera_seed", minimum=0)
        self.jitter = _checks.non_negative_float(jitter, "jitter", unit="m")
        self.randomise = bool(randomise)
        self.observation_space = spaces.Box(0, 255, (pixels, pixels, 3), dtype=np.uint8)
        self._look = (0, 0.0, (1.0, 0.0, 0.0))  # camera, noise sigma, lamp field (gain, d/drow, d/dcol)
        self._side_rng = np.random.default_rng([camera_seed, 1 << 20])

    def reset(self, *, seed=None, options=None):
        """Gymnasium ``reset``: a new camera look for the episode (drawn from ``np_random``), then the task's."""
        gym.Env.reset(self, seed=seed)  # seed np_random first: the look of the episode is drawn from it
        self._look = self._draw_look(self.np_random)
        return super().reset(seed=None, options=options)

    def _draw_look(self, rng: np.random.Generator):
        if not self.randomise:
            return 0, 0.0, (1.0, 0.0, 0.0)
        return (int(rng.integers(self.cameras)), float(rng.uniform(0.0, 8.0)),
                (float(rng.uniform(0.75, 1.15)), float(rng.uniform(-0.15, 0.15)), float(rng.uniform(-0.15, 0.15))))

    def frame_of(self, s: int, goal: int) -> np.ndarray:
        """A view of state ``s`` with goal ``goal`` under a fresh look (camera, noise, lamp, offset).

        Hindsight relabelling re-renders replayed states with it; the looks
        come from the env's own side generator (seeded by ``camera_seed``),
        so relabelling never moves the episodes' random stream.
        """
        return self._view(s, goal, self._draw_look(self._side_rng), self._side_rng)

    def _frame(self) -> np.ndarray:
        # The episode's own look; offsets and noise from the episode's stream.
        return self._view(self.s, self.goal, self._look, self.np_random)

    def _view(self, s: int, goal: int, look, rng: np.random.Generator) -> np.ndarray:
        k, sigma, (gain, g_r, g_c) = look
        scene = camera_scene(self.n, self.pixels, self.camera_seed, k)
        img = scene.empty.copy()
        if s != self.off:
            r0, c0, block = scene.deltas[int(s)]
            if self.randomise and self.jitter > 0:
                # Board metres -> view pixels: x grows with columns, y against rows.
                dx, dy = rng.normal(0.0, self.jitter, 2)
                px = self.pixels / (self.lattice.size * self.lattice.pitch / 2)
                block = shifted(block, -dy * px, dx * px)
            img[r0:r0 + block.shape[0], c0:c0 + block.shape[1]] += block
        if self.randomise:
            ramp = np.arange(self.pixels, dtype=np.float32) / self.pixels - 0.5
            img *= (gain + g_r * ramp[:, None] + g_c * ramp[None, :])[..., None].astype(np.float32)
            if sigma > 0:
                # A window of a fixed bank of normals at a random offset: Gaussian noise in every frame for
                # a tenth of the cost of drawing it afresh (frames share noise values, never their layout).
                bank = noise_bank(self.camera_seed)
                start = int(rng.integers(len(bank) - img.size))
                img += bank[start:start + img.size].reshape(img.shape) * np.float32(sigma * scene.noise_gain)
        np.add(img, 0.5, out=img)
        view = np.clip(img, 0, 255, out=img).astype(np.uint8)
        return scene.view.mark_goal(view, self.point_of(goal))


gym.register(id="coilbot/CameraPixels-v0", entry_point=CameraPixelsEnv, disable_env_checker=True)

#: The id to give DQNConfig (and gym.make): the module prefix makes gymnasium import this module first.
ENV_ID = "coilbot.control.camera_env:coilbot/CameraPixels-v0"
