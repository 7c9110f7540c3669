"""Find the robot in camera frames: colour segmentation, calibration, board coordinates.

Pipeline (the paper tracks by colour segmentation, section II):

1. HSV thresholds pick the robot's colour (and, for calibration, the
   fiducials'); a morphological opening removes speckle, a closing fills
   glints; the largest blob's intensity-weighted centroid is the robot's
   image position.
2. Calibration: the four fiducials (or four clicked board points) with
   known board positions give a homography of the board plane; with the
   camera's intrinsics and distortion it is solved for the camera pose
   (``cv2.solvePnP``, planar IPPE), so a pixel's ray can be intersected with
   the plane of the robot's top face rather than the board (the magnet is
   ~0.9 mm tall: at 5 degrees off axis that parallax alone is 0.08 mm).
3. Pixel -> board metres -> nearest waypoint (``Lattice.nearest_waypoint``)
   -> the paper's state number.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coilbot.errors import BadInput, HardwareError
from coilbot.hardware.camera import ROBOT_TOP, fiducial_points, undistort_normalised
from coilbot.layout import Lattice

#: HSV (OpenCV: H 0..180) ranges of the robot's magenta paint and the blue fiducials.
ROBOT_HSV = ((135, 90, 60), (170, 255, 255))
FIDUCIAL_HSV = ((95, 120, 60), (125, 255, 255))


def segment(frame: np.ndarray, hsv_range, *, open_px: int = 3, close_px: int = 5) -> np.ndarray:
    """Binary mask (H, W) uint8 of pixels in ``hsv_range`` after opening and closing."""
    import cv2

    if frame.ndim != 3 or frame.shape[2] != 3 or frame.dtype != np.uint8:
        raise BadInput(f"frames must be (H, W, 3) uint8 BGR, got shape {frame.shape} dtype {frame.dtype}")
    hsv = cv2.cvtColor(frame, cv2.COLOR_BGR2HSV)
    mask = cv2.inRange(hsv, np.array(hsv_range[0], np.uint8), np.array(hsv_range[1], np.uint8))
    if open_px:
        mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (open_px, open_px)))
    if close_px:
        mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE,
                                cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (close_px, close_px)))
    return mask


def blobs(mask: np.ndarray, *, min_area: int = 30) -> list[tuple[float, np.ndarray, tuple[int, int, int, int]]]:
    """Connected blobs of ``mask``: ``(area px, centroid (u, v), bbox (x, y, w, h))``, largest first."""
    out = [(a, c, b) for a, c, b, _ in labelled_blobs(mask, min_area=min_area)]
    return out


def labelled_blobs(mask: np.ndarray, *, min_area: int = 30):
    """Like :func:`blobs`, plus each blob's support: its pixels dilated by 4 px, (H, W) float32."""
    import cv2

    n, labels, stats, cents = cv2.connectedComponentsWithStats(mask, connectivity=8)
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (9, 9))
    out = []
    for k in range(1, n):
        if stats[k, cv2.CC_STAT_AREA] < min_area:
            continue
        support = cv2.dilate((labels == k).astype(np.uint8), kernel).astype(np.float32)
        out.append((float(stats[k, cv2.CC_STAT_AREA]), cents[k], tuple(int(v) for v in stats[k, :4]), support))
    return sorted(out, key=lambda b: -b[0])


def refined_centroid(frame: np.ndarray, hsv_range, bbox, *, pad: int = 4, support: np.ndarray | None = None,
                     background: np.ndarray | None = None) -> np.ndarray:
    """Sub-pixel centroid of a blob: weight pixels by their colour membership (soft edges count fractionally).

    The binary mask quantises the antialiased, blurred edge to whole pixels;
    a weight from the colour's saturation-and-hue distance uses the partial
    pixels too, which removes most of the quantisation error.
    """
    import cv2

    x, y, w, h = bbox
    x0, y0 = max(x - pad, 0), max(y - pad, 0)
    x1, y1 = min(x + w + pad, frame.shape[1]), min(y + h + pad, frame.shape[0])
    patch = frame[y0:y1, x0:x1].astype(np.float32)
    # Weight: how far the pixel is along the line from the local background colour to the blob colour.
    hsv = cv2.cvtColor(frame[y0:y1, x0:x1], cv2.COLOR_BGR2HSV)
    lo, hi = np.array(hsv_range[0]), np.array(hsv_range[1])
    inside = np.all((hsv >= lo) & (hsv <= hi), axis=-1)
    border = np.ones(inside.shape, bool)
    border[2:-2, 2:-2] = False
    if not inside.any() or not (border & ~inside).any():
        raise HardwareError("blob touches the image edge or is empty; cannot refine its centroid")
    fg = np.median(patch[inside], axis=0)
    if background is not None:
        # Per-pixel background (an empty-board frame): exact mixing fractions even where
        # the disc covers copper on one side and bare PCB on the other.
        bg = background[y0:y1, x0:x1].astype(np.float32)
        axis = fg - bg
        wgt = np.clip(np.sum((patch - bg) * axis, axis=-1) / np.maximum(np.sum(axis * axis, axis=-1), 1.0), 0.0, 1.0)
    else:
        bg = np.median(patch[border & ~inside], axis=0)
        axis = fg - bg
        wgt = np.clip(((patch - bg) @ axis) / float(axis @ axis), 0.0, 1.0)
    wgt[wgt < 0.02] = 0.0  # sensor noise on the background must not pull the centroid
    if support is not None:
        # Only the blob's own neighbourhood: a nearby object (a fiducial) must not leak in.
        wgt *= support[y0:y1, x0:x1]
    vv, uu = np.mgrid[y0:y1, x0:x1]
    total = wgt.sum()
    return np.array([(uu * wgt).sum() / total, (vv * wgt).sum() / total])


@dataclass(frozen=True)
class Calibration:
    """Camera pose and the board homography from known board points."""

    K: np.ndarray
    dist: np.ndarray
    R: np.ndarray  # board -> camera rotation
    t: np.ndarray  # board -> camera translation, metres
    H: np.ndarray  # board plane (x, y, 1) metres -> undistorted pixel (u, v, 1)
    residual_px: float  # RMS reprojection error of the calibration points

    def board_point(self, uv, z: float = 0.0) -> np.ndarray:
        """Board (x, y) metres where pixel ``uv`` looks at the plane of height ``z``; (..., 2) -> (..., 2)."""
        norm = undistort_normalised(np.asarray(uv, dtype=float), self.K, self.dist)
        rays = np.concatenate([norm, np.ones(norm.shape[:-1] + (1,))], axis=-1) @ self.R
        c = -self.R.T @ self.t
        s = (z - c[2]) / rays[..., 2]
        return c[:2] + s[..., None] * rays[..., :2]


def calibrate_from_points(pixels, board_xy, K, dist) -> Calibration:
    """Calibrate from >= 4 pixel positions of known board points (fiducials or clicked corners).

    Parameters
    ----------
    pixels : array_like, shape (m, 2)
        Observed (distorted) pixel positions.
    board_xy : array_like, shape (m, 2)
        Their board positions, metres, on the board plane z = 0.
    K, dist : camera matrix (3, 3) and OpenCV distortion coefficients.
    """
    import cv2

    pixels = np.asarray(pixels, dtype=np.float64).reshape(-1, 2)
    board_xy = np.asarray(board_xy, dtype=np.float64).reshape(-1, 2)
    if len(pixels) < 4 or pixels.shape != board_xy.shape:
        raise BadInput(f"calibration needs >= 4 matching pixel and board points, got {len(pixels)} and {len(board_xy)}")
    K = np.asarray(K, dtype=np.float64)
    dist = np.asarray(dist, dtype=np.float64)
    obj = np.column_stack([board_xy, np.zeros(len(board_xy))])
    ok, rvec, tvec = cv2.solvePnP(obj, pixels, K, dist, flags=cv2.SOLVEPNP_IPPE)
    if not ok:
        raise HardwareError("camera calibration failed: solvePnP found no pose for the calibration points")
    rvec, tvec = cv2.solvePnPRefineLM(obj, pixels, K, dist, rvec, tvec)
    R, _ = cv2.Rodrigues(rvec)
    t = tvec.ravel()
    if (R @ np.array([0.0, 0.0, 0.0]) + t)[2] <= 0:
        raise HardwareError("camera calibration put the board behind the camera; check the point order")
    proj, _ = cv2.projectPoints(obj, rvec, tvec, K, dist)
    residual = float(np.sqrt(np.mean(np.sum((proj.reshape(-1, 2) - pixels) ** 2, axis=1))))
    H = K @ np.column_stack([R[:, 0], R[:, 1], t])
    return Calibration(K=K, dist=dist, R=R, t=t, H=H / H[2, 2], residual_px=residual)


@dataclass(frozen=True)
class Observation:
    """Where the robot is in one frame."""

    pixel: np.ndarray  # (2,) refined image centroid
    xy: np.ndarray  # (2,) board metres
    area_px: float
    point: tuple[int, int]  # nearest waypoint (r, c)
    state: int  # its paper state number


class Tracker:
    """Colour tracker of one robot on one board.

    Parameters
    ----------
    lattice : Lattice
    K, dist : camera intrinsics (3, 3) and distortion coefficients.
    fiducials : array_like (4, 2), optional
        Board positions (metres) of the NW, NE, SE, SW fiducials; default
        :func:`coilbot.hardware.camera.fiducial_points`.
    robot_top : float
        Height of the robot's visible top face above the board plane, metres.
    """

    def __init__(self, lattice: Lattice, K, dist, *, fiducials=None, robot_top: float = ROBOT_TOP,
                 robot_hsv=ROBOT_HSV, fiducial_hsv=FIDUCIAL_HSV, min_area: int = 60):
        self.lattice = lattice
        self.K, self.dist = np.asarray(K, float), np.asarray(dist, float)
        self.fiducials = fiducial_points(lattice) if fiducials is None else np.asarray(fiducials, float)
        self.robot_top = robot_top
        self.robot_hsv, self.fiducial_hsv, self.min_area = robot_hsv, fiducial_hsv, min_area
        self.calibration: Calibration | None = None
        self.background: np.ndarray | None = None

    def calibrate(self, frame: np.ndarray) -> Calibration:
        """Find the four fiducials in ``frame`` and solve for the camera pose.

        The camera must see the board roughly upright (north up, within about
        45 degrees), which fixes which dot is which.
        """
        found = labelled_blobs(segment(frame, self.fiducial_hsv), min_area=self.min_area)[:4]
        if len(found) < 4:
            raise HardwareError(f"calibration needs the 4 fiducial dots, found {len(found)}; check lighting and "
                                f"framing")
        pts = np.array([refined_centroid(frame, self.fiducial_hsv, bbox, support=sup) for _, _, bbox, sup in found])
        # An empty board is the background for sub-pixel robot centroids; with the robot
        # already in view, fall back to a local background estimate.
        self.background = None if blobs(segment(frame, self.robot_hsv), min_area=self.min_area) else frame.copy()
        # NW has the smallest u+v, SE the largest, NE the largest u-v, SW the smallest.
        s, d = pts.sum(axis=1), pts[:, 0] - pts[:, 1]
        order = [int(np.argmin(s)), int(np.argmax(d)), int(np.argmax(s)), int(np.argmin(d))]
        if len(set(order)) != 4:
            raise HardwareError("cannot tell the fiducials apart; is the camera rotated by more than 45 degrees?")
        self.calibration = calibrate_from_points(pts[order], self.fiducials, self.K, self.dist)
        return self.calibration

    def locate(self, frame: np.ndarray) -> Observation | None:
        """The robot in ``frame`` (the largest robot-coloured blob), or None when none is visible."""
        found = self.locate_all(frame, limit=1)
        return found[0] if found else None

    def locate_all(self, frame: np.ndarray, *, limit: int | None = None) -> list[Observation]:
        """Every robot-coloured blob in ``frame``, largest first (at most ``limit``)."""
        if self.calibration is None:
            raise BadInput("the tracker is not calibrated; call calibrate(frame) or calibrate_from_points first")
        found = labelled_blobs(segment(frame, self.robot_hsv), min_area=self.min_area)[:limit]
        out = []
        for area, _, bbox, support in found:
            uv = refined_centroid(frame, self.robot_hsv, bbox, support=support, background=self.background)
            xy = self.calibration.board_point(uv, self.robot_top)
            r, c = self.lattice.nearest_waypoint(xy)
            out.append(Observation(pixel=uv, xy=xy, area_px=area, point=(r, c),
                                   state=self.lattice.waypoint_number(r, c)))
        return out


class TrackingLost(HardwareError):
    """The robots' identities cannot be kept: a robot is not seen, or two blobs merged; the run must stop."""


#: A blob this many times the robots' usual area is two (or more) touching robots.
MERGED_AREA = 1.6


def assign_identities(previous, current) -> np.ndarray:
    """Optimal assignment of blobs to robots: the permutation minimising the summed squared distance.

    Parameters
    ----------
    previous : array_like, shape (K, 2)
        Each robot's last position.
    current : array_like, shape (M, 2)
        Blob positions now.

    Returns
    -------
    ndarray of int, shape (K,)
        Blob index of each robot, -1 for a robot no blob was assigned to (``M < K``).
    """
    from scipy.optimize import linear_sum_assignment

    prev = np.asarray(previous, dtype=float).reshape(-1, 2)
    cur = np.asarray(current, dtype=float).reshape(-1, 2)
    cost = np.sum((prev[:, None, :] - cur[None, :, :]) ** 2, axis=-1)
    rows, cols = linear_sum_assignment(cost)
    out = np.full(len(prev), -1, dtype=np.int64)
    out[rows] = cols
    return out


class MultiTracker:
    """Identities of ``n_robots`` identical magnets kept from frame to frame.

    Each frame's blobs are matched to the robots' last positions by optimal
    assignment (:func:`assign_identities`).  Anything that makes identities
    unsafe raises :class:`TrackingLost` with a message naming the robots: a
    robot not seen (fewer blobs than robots), two robots merged into one
    blob (a blob over :data:`MERGED_AREA` times the usual area), extra
    blobs, or a robot that moved more than ``max_jump`` between frames.

    Parameters
    ----------
    tracker : Tracker
        A calibrated single-blob tracker (segmentation, centroids, board coordinates).
    start : array_like, shape (K, 2)
        Where the robots are put, m (their identities: robot ``k`` is the blob nearest ``start[k]``).
    max_jump : float
        Largest move between two frames, m (default two coil pitches; a waypoint move is 3.6 mm).
    """

    def __init__(self, tracker: Tracker, start, *, max_jump: float = 10.08e-3):
        self.tracker = tracker
        self.last = np.array(start, dtype=float).reshape(-1, 2)
        self.max_jump = float(max_jump)
        self.area: float | None = None

    @property
    def n_robots(self) -> int:
        """The number of robots tracked."""
        return len(self.last)

    def _mm(self, xy) -> str:
        return f"({xy[0] * 1e3:.2f}, {xy[1] * 1e3:.2f}) mm"

    def _check_blobs(self, found: list[Observation], order: np.ndarray) -> None:
        K, areas = self.n_robots, np.array([o.area_px for o in found])
        usual = self.area if self.area is not None else (float(np.median(areas)) if len(found) >= K else None)
        if usual is not None and len(found):
            big = int(np.argmax(areas))
            if areas[big] > MERGED_AREA * usual and len(found) < K:
                near = np.argsort(np.linalg.norm(self.last - found[big].xy, axis=1))[:2]
                raise TrackingLost(f"robots {int(min(near))} and {int(max(near))} merged into one blob at "
                                   f"{self._mm(found[big].xy)}: identities cannot be kept; stopping with every coil "
                                   f"off")
        if len(found) < K:
            k = int(np.flatnonzero(order < 0)[0])
            raise TrackingLost(f"robot {k} lost (last seen at {self._mm(self.last[k])}): {len(found)} blobs for "
                               f"{K} robots; stopping with every coil off")
        if len(found) > K:
            raise TrackingLost(f"{len(found)} robot-coloured blobs for {K} robots (a reflection or a stray "
                               "object?): identities cannot be kept; stopping with every coil off")

    def update(self, frame: np.ndarray) -> list[Observation]:
        """The robots in ``frame``, in robot order; raises :class:`TrackingLost` (see the class docstring)."""
        found = self.tracker.locate_all(frame)
        order = assign_identities(self.last, [o.xy for o in found]) if found else np.full(self.n_robots, -1)
        self._check_blobs(found, order)
        obs = [found[j] for j in order]
        jump = np.linalg.norm(np.array([o.xy for o in obs]) - self.last, axis=1)
        if np.any(jump > self.max_jump):
            k = int(np.argmax(jump))
            raise TrackingLost(f"robot {k} moved {jump[k] * 1e3:.1f} mm between frames (over {self.max_jump * 1e3:.1f} "
                               "mm): identities are unsafe; stopping with every coil off")
        if self.area is None:
            self.area = float(np.median([o.area_px for o in obs]))
        self.last = np.array([o.xy for o in obs])
        return obs
