"""Cameras: the :class:`Camera` interface, OpenCV capture and a simulated camera.

The simulated camera renders what the paper's overhead camera sees (Fig. 1
(iii)): the PCB with its square spiral coils, four blue fiducial dots just
outside the coil array, and the robot — a disc magnet painted magenta —
(every robot on the board) seen from a pinhole camera with a slight tilt, lens distortion (OpenCV's
radial/tangential model), uneven lighting, optical blur and sensor noise.

Rendering is exact inverse mapping: every pixel is undistorted, its ray is
intersected with the board plane (z = 0) and with the robot's top face
(z = ``robot_top``), and shaded there, so the geometry of a frame is known
to floating-point accuracy and a tracker can be graded against it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from coilbot import _checks
from coilbot.errors import HardwareError
from coilbot.layout import Lattice

#: Colours (BGR, 0..255) of the simulated scene.
PCB_BGR = (38, 72, 30)
COPPER_BGR = (60, 130, 200)
FIDUCIAL_BGR = (200, 90, 20)
ROBOT_BGR = (200, 40, 210)
#: Robot: N52 disc 3.125 mm diameter, 0.79 mm thick, on a 0.15 mm coverslip.
ROBOT_RADIUS = 3.125e-3 / 2
ROBOT_TOP = 0.15e-3 + 0.79e-3
FIDUCIAL_RADIUS = 1.2e-3


class Camera(Protocol):
    """Anything that returns frames: ``read() -> (H, W, 3) uint8 BGR``."""

    def read(self) -> np.ndarray:
        """The next frame, (H, W, 3) uint8 BGR."""


class OpenCVCamera:
    """A ``cv2.VideoCapture``: a device index, a video file or a stream URL."""

    def __init__(self, source: int | str):
        import cv2

        if isinstance(source, str) and source.isdigit():
            source = int(source)
        self.source = source
        self._cap = cv2.VideoCapture(source)
        if not self._cap.isOpened():
            raise HardwareError(f"cannot open camera {source!r}: no such device, file or stream")

    def read(self) -> np.ndarray:
        """The next frame, (H, W, 3) uint8 BGR; a lost device or the end of a file is an error."""
        ok, frame = self._cap.read()
        if not ok or frame is None:
            raise HardwareError(f"camera {self.source!r} returned no frame (end of file or device lost)")
        return frame

    def close(self) -> None:
        """Release the capture device."""
        self._cap.release()


def rotation(roll: float, pitch: float, yaw: float) -> np.ndarray:
    """Rotation matrix ``Rz(yaw) @ Ry(pitch) @ Rx(roll)`` (radians)."""
    cr, sr, cp, sp, cy, sy = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rz @ ry @ rx


@dataclass(frozen=True)
class CameraModel:
    """A pinhole camera with OpenCV distortion looking down at the board.

    ``R`` and ``t`` map board coordinates (metres, z up) to camera
    coordinates (x right, y down in the image, z forward):
    ``X_cam = R @ X_board + t``.
    """

    width: int = 1280
    height: int = 960
    K: np.ndarray = field(default_factory=lambda: np.array([[3300.0, 0, 641.3], [0, 3300.0, 478.6], [0, 0, 1]]))
    dist: np.ndarray = field(default_factory=lambda: np.array([-0.18, 0.35, 4e-4, -3e-4, 0.0]))
    R: np.ndarray = field(default_factory=lambda: rotation(np.pi + 0.035, 0.025, 0.012))
    t: np.ndarray = field(default_factory=lambda: np.array([0.0015, -0.001, 0.25]))

    def project(self, xyz) -> np.ndarray:
        """Pixel coordinates (u, v) of board points, shape (..., 3) -> (..., 2)."""
        import cv2

        xyz = np.asarray(xyz, dtype=float)
        rvec, _ = cv2.Rodrigues(self.R)
        pts, _ = cv2.projectPoints(xyz.reshape(-1, 1, 3), rvec, self.t, self.K, self.dist)
        return pts.reshape(*xyz.shape[:-1], 2)

    @property
    def centre(self) -> np.ndarray:
        """Camera centre in board coordinates, shape (3,)."""
        return -self.R.T @ self.t

    def pixel_rays(self, uv) -> np.ndarray:
        """Board-frame ray directions of pixels (distortion removed), (..., 2) -> (..., 3)."""
        norm = undistort_normalised(uv, self.K, self.dist)
        rays = np.concatenate([norm, np.ones(norm.shape[:-1] + (1,))], axis=-1) @ self.R  # (R.T @ d) per row
        return rays

    def board_points(self, uv, z: float = 0.0, *, rays=None) -> np.ndarray:
        """Where pixels' rays meet the plane at height ``z`` (metres), (..., 2) -> (..., 2)."""
        rays = self.pixel_rays(uv) if rays is None else rays
        c = self.centre
        s = (z - c[2]) / rays[..., 2]
        return c[:2] + s[..., None] * rays[..., :2]


def distort_normalised(xy, dist) -> np.ndarray:
    """OpenCV's distortion model on normalised coordinates, (..., 2) -> (..., 2)."""
    k1, k2, p1, p2, k3 = (list(np.ravel(dist)) + [0.0] * 5)[:5]
    x, y = xy[..., 0], xy[..., 1]
    r2 = x * x + y * y
    radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
    return np.stack([x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x),
                     y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y], axis=-1)


def undistort_normalised(uv, K, dist, iterations: int = 12) -> np.ndarray:
    """Undistorted normalised coordinates of pixels, (..., 2) -> (..., 2).

    Fixed-point iteration of OpenCV's model; cv2.undistortPoints stops after
    a few iterations, which leaves ~0.01 px errors at the frame corners.
    """
    uv = np.asarray(uv, dtype=np.float64)
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    xd = np.stack([(uv[..., 0] - cx) / fx, (uv[..., 1] - cy) / fy], axis=-1)
    k1, k2, p1, p2, k3 = (list(np.ravel(dist)) + [0.0] * 5)[:5]
    x = xd.copy()
    for _ in range(iterations):
        px, py = x[..., 0], x[..., 1]
        r2 = px * px + py * py
        radial = 1 + r2 * (k1 + r2 * (k2 + r2 * k3))
        dx = 2 * p1 * px * py + p2 * (r2 + 2 * px * px)
        dy = p1 * (r2 + 2 * py * py) + 2 * p2 * px * py
        x = np.stack([(xd[..., 0] - dx) / radial, (xd[..., 1] - dy) / radial], axis=-1)
    return x


def fiducial_points(lattice: Lattice, margin: float = 2.6e-3) -> np.ndarray:
    """Board positions (metres) of the four fiducials: NW, NE, SE, SW of the coil array, shape (4, 2)."""
    hx, hy = lattice.half_extent + margin
    return np.array([[-hx, hy], [hx, hy], [hx, -hy], [-hx, -hy]])


class SimulatedCamera:
    """Render frames of the board and the robot (see the module docstring).

    Parameters
    ----------
    lattice : Lattice
    position : callable, optional
        ``position() -> (x, y)`` metres of the robot, or None when it is off
        the board, or ``(K, 2)`` for several robots (NaN rows: off the
        board); :meth:`read` calls it.  :meth:`render` takes positions.
    model : CameraModel
    seed : int or numpy.random.Generator
        Seeds the sensor noise.
    noise : float
        Sensor noise standard deviation, grey levels.
    blur : float
        Optical blur (Gaussian sigma), pixels.
    lighting : float
        Depth of the uneven lighting: brightness varies by about this fraction.
    """

    def __init__(self, lattice: Lattice, position: Callable[[], object] | None = None, *,
                 model: CameraModel | None = None, seed=0, noise: float = 3.0, blur: float = 1.0,
                 lighting: float = 0.3, robot_top: float = ROBOT_TOP):
        _checks.non_negative_float(noise, "camera noise")
        _checks.non_negative_float(blur, "camera blur")
        _checks.in_range(lighting, "lighting", 0.0, 1.0, hi_open=True)
        self.lattice = lattice
        self.position = position
        self.model = model or CameraModel()
        self.rng = np.random.default_rng(seed)
        self.noise, self.blur, self.lighting, self.robot_top = noise, blur, lighting, robot_top
        self.fiducials = fiducial_points(lattice)
        h, w = self.model.height, self.model.width
        v, u = np.mgrid[0:h, 0:w].astype(np.float64)
        rays = self.model.pixel_rays(np.stack([u, v], axis=-1))
        xy0 = self.model.board_points(None, 0.0, rays=rays)
        self._xy_top = self.model.board_points(None, robot_top, rays=rays)  # where each pixel sees the robot's top face
        centre = np.array([[w / 2, h / 2], [w / 2 + 1, h / 2]])
        a, b = self.model.board_points(centre, robot_top)
        self._px = float(np.linalg.norm(b - a))  # metres per pixel near the image centre
        self._light = self._lighting_field(u, v)
        self._base = self._render_board(xy0)

    def _lighting_field(self, u, v) -> np.ndarray:
        # A lamp off to one side: a linear gradient and a radial fall-off (vignetting).
        w, h = self.model.width, self.model.height
        du, dv = (u - 0.35 * w) / w, (v - 0.4 * h) / h
        field_ = 1.0 - self.lighting * (0.6 * (du**2 + dv**2) + 0.4 * (u / w))
        return field_.astype(np.float32)[..., None]

    def _render_board(self, xy: np.ndarray) -> np.ndarray:
        """The static scene: PCB, copper spirals, fiducial dots (edge coverage antialiased)."""
        p, rows, cols = self.lattice.pitch, self.lattice.rows, self.lattice.cols
        # Square spiral approximated by 5 concentric square rings: 0.36 mm trace, 0.46 mm pitch.
        gx, gy = xy[..., 0] / p + cols / 2, xy[..., 1] / p + rows / 2
        inside = (gx >= 0) & (gx < cols) & (gy >= 0) & (gy < rows)
        cheb = np.maximum(np.abs(np.mod(gx, 1.0) - 0.5), np.abs(np.mod(gy, 1.0) - 0.5)) * p
        ring = (p / 2 - 0.05e-3 - cheb) / 0.46e-3
        copper = inside & (ring >= 0) & (ring < 5) & (np.mod(ring, 1.0) < 0.36 / 0.46)
        img = np.where(copper[..., None], np.float32(COPPER_BGR), np.float32(PCB_BGR)).astype(np.float32)
        for f in self.fiducials:
            d = np.hypot(xy[..., 0] - f[0], xy[..., 1] - f[1])
            cover = np.clip((FIDUCIAL_RADIUS - d) / self._px + 0.5, 0.0, 1.0)[..., None].astype(np.float32)
            img = img * (1 - cover) + np.float32(FIDUCIAL_BGR) * cover
        return img

    def render(self, xy=None) -> np.ndarray:
        """One frame (H, W, 3) uint8 BGR with robots centred at ``xy`` metres.

        ``xy`` is one position (2,), several (K, 2) (identical magnets; rows
        with NaN are robots off the board and not drawn), or None (no robot).
        """
        import cv2

        img = self._base.copy()
        if xy is not None:
            for p in np.asarray(xy, dtype=float).reshape(-1, 2):
                if np.all(np.isfinite(p)):
                    self._draw_robot(img, p)
        img *= self._light
        if self.blur > 0:
            img = cv2.GaussianBlur(img, (0, 0), self.blur)
        if self.noise > 0:
            img += self.rng.standard_normal(img.shape, dtype=np.float32) * np.float32(self.noise)
        return np.clip(img + 0.5, 0, 255).astype(np.uint8)

    def _draw_robot(self, img: np.ndarray, xy: np.ndarray) -> None:
        # the robot's top face, antialiased, in place
        centre = self.model.project(np.array([xy[0], xy[1], self.robot_top]))
        r_px = ROBOT_RADIUS / self._px
        u0, v0 = np.floor(centre - r_px - 4).astype(int)
        u1, v1 = np.ceil(centre + r_px + 4).astype(int)
        u0, v0 = max(u0, 0), max(v0, 0)
        u1, v1 = min(u1, self.model.width), min(v1, self.model.height)
        if u1 > u0 and v1 > v0:
            pts = self._xy_top[v0:v1, u0:u1]
            d = np.hypot(pts[..., 0] - xy[0], pts[..., 1] - xy[1])
            # Area coverage of the disc edge over a pixel, linear across one pixel width.
            cover = np.clip((ROBOT_RADIUS - d) / self._px + 0.5, 0.0, 1.0)[..., None].astype(np.float32)
            patch = img[v0:v1, u0:u1]
            img[v0:v1, u0:u1] = patch * (1 - cover) + np.float32(ROBOT_BGR) * cover

    def read(self) -> np.ndarray:
        """Render the robots where ``position()`` says they are ((2,), (K, 2) or None)."""
        return self.render(None if self.position is None else self.position())
