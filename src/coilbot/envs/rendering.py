"""Fast top-down frames of the coil board: coils, the robot and the goal.

The pixel simulator of the paper (section V.C) shows the agent an image of
the board "almost similar to the camera image": the coil array, the robot,
and an extra colour mark at the goal.  Rendering is on the hot path of DQN
training (one frame per environment step), so the static board is drawn
once into a background and every frame is a copy of it with a few sprites
stamped in by NumPy slicing (about 10 array operations, no Python loop over
pixels).

Geometry.  A board of ``n`` coils has a ``(2n+1)``-point lattice per side.
The lattice coordinate ``u`` in ``[-0.5, 2n + 0.5]`` maps linearly onto the
image, so lattice point ``r`` has its pixel centre at ``(r + 0.5) * scale``
with ``scale = pixels / (2n + 1)``; coil ``i`` (1-based) spans lattice
``2i - 2 .. 2i`` (corner to corner).

Colours were picked for contrast, also in grayscale (ITU-R 601 luma):
background 0, coil face 40, coil rim 90, energised coil about 80 (blue),
goal about 150 (green) and robot 255 (white).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput

#: RGB colours of the frame elements (uint8).
COLOURS: dict[str, tuple[int, int, int]] = {
    "background": (0, 0, 0),
    "coil": (40, 40, 40),
    "rim": (90, 90, 90),
    "active": (40, 60, 230),
    "repel": (200, 40, 40),
    "goal": (0, 230, 40),
    "robot": (255, 255, 255),
    "other": (255, 200, 0),
}

#: Colours of robot ``k`` and its goal in a frame of several robots (:meth:`BoardRenderer.frame_many`),
#: cycled for more robots; the goal is the robot's colour at half brightness.
ROBOT_COLOURS: tuple[tuple[int, int, int], ...] = (
    (255, 255, 255), (255, 200, 0), (0, 220, 255), (255, 90, 200),
    (120, 255, 120), (255, 140, 60), (170, 140, 255), (200, 200, 120),
)

_LUMA = np.array([0.299, 0.587, 0.114])


def _colour(name: str, grayscale: bool) -> np.ndarray:
    rgb = np.array(COLOURS[name], dtype=float)
    if grayscale:
        return np.array([round(float(_LUMA @ rgb))], dtype=np.uint8)
    return rgb.astype(np.uint8)


def coils_under(n: int, r: int, c: int) -> list[tuple[int, int]]:
    """Coils (1-based ``(i, j)``) whose square contains lattice point ``(r, c)``.

    One coil for a centre, two for an edge midpoint, up to four for a corner
    (fewer on the rim of the board).  These are the coils that hold the robot
    at that point, so the pixel simulator shows them energised.
    """
    rows = sorted({(r + 1) // 2, r // 2 + 1} & set(range(1, n + 1)))
    cols = sorted({(c + 1) // 2, c // 2 + 1} & set(range(1, n + 1)))
    return [(i, j) for i in rows for j in cols]


@dataclass(frozen=True, eq=False)
class BoardRenderer:
    """Renders ``(pixels, pixels, 3)`` (or ``(pixels, pixels, 1)``) uint8 frames.

    Parameters
    ----------
    n : int
        Coils per side.
    pixels : int
        Image side length in pixels (112 as in the paper).
    grayscale : bool
        One luma channel instead of RGB.
    robot_size : float
        Side of the robot and goal sprites in lattice steps (1.0 = one
        half-pitch; neighbouring positions then touch but do not overlap).
    """

    n: int
    pixels: int = 112
    grayscale: bool = False
    robot_size: float = 1.0
    _cache: dict = field(default_factory=dict, repr=False)

    def __post_init__(self) -> None:
        n = _checks.positive_int(self.n, "board size (coils per side)")
        _checks.integer(self.pixels, "image side (pixels)", minimum=2 * n + 1,
                        fix=f"a {n}x{n} board needs at least 2n+1 = {2 * n + 1} pixels")
        _checks.in_range(self.robot_size, "robot_size", 0, 4, lo_open=True, unit="lattice steps")

    # -- geometry -----------------------------------------------------------

    @property
    def size(self) -> int:
        """Lattice points per side, ``2n + 1``."""
        return 2 * self.n + 1

    @property
    def scale(self) -> float:
        """Pixels per lattice step."""
        return self.pixels / self.size

    @property
    def channels(self) -> int:
        """Colour channels of a frame (1 or 3)."""
        return 1 if self.grayscale else 3

    @property
    def shape(self) -> tuple[int, int, int]:
        """Frame shape ``(H, W, C)``."""
        return (self.pixels, self.pixels, self.channels)

    def _span(self, lo: float, hi: float) -> tuple[int, int]:
        # Lattice interval [lo, hi] -> half-open pixel range, clipped.
        a = int(np.clip(np.floor((lo + 0.5) * self.scale + 0.5), 0, self.pixels))
        b = int(np.clip(np.floor((hi + 0.5) * self.scale + 0.5), 0, self.pixels))
        if a >= self.pixels:
            return self.pixels - 1, self.pixels
        return a, max(b, a + 1)

    def coil_box(self, i: int, j: int, inset: float = 0.0) -> tuple[slice, slice]:
        """Pixel slices (rows, cols) of coil ``(i, j)``, shrunk by ``inset`` lattice steps."""
        r0, r1 = self._span(2 * i - 2 + inset, 2 * i - inset)
        c0, c1 = self._span(2 * j - 2 + inset, 2 * j - inset)
        return slice(r0, r1), slice(c0, c1)

    def sprite_box(self, r: float, c: float) -> tuple[slice, slice]:
        """Pixel slices of the robot/goal sprite centred on lattice ``(r, c)`` (may be fractional)."""
        h = self.robot_size / 2
        r0, r1 = self._span(r - h, r + h)
        c0, c1 = self._span(c - h, c + h)
        return slice(r0, r1), slice(c0, c1)

    # -- precomputed layers ------------------------------------------------

    @cached_property
    def background(self) -> np.ndarray:
        """The static board (coil faces and rims), shape :attr:`shape`, read-only."""
        img = np.empty(self.shape, dtype=np.uint8)
        img[...] = _colour("background", self.grayscale)
        rim, face = _colour("rim", self.grayscale), _colour("coil", self.grayscale)
        for i in range(1, self.n + 1):
            for j in range(1, self.n + 1):
                img[self.coil_box(i, j, inset=0.1)] = rim
                img[self.coil_box(i, j, inset=0.35)] = face
        img.setflags(write=False)
        return img

    @cached_property
    def _palette(self) -> dict[str, np.ndarray]:
        return {k: _colour(k, self.grayscale) for k in COLOURS}

    @cached_property
    def _faces(self) -> list[list[tuple[slice, slice]]]:
        return [[self.coil_box(i, j, inset=0.35) for j in range(1, self.n + 1)] for i in range(1, self.n + 1)]

    @cached_property
    def _point_coils(self) -> list[list[tuple[slice, slice]]]:
        # Per lattice point (row-major) the coil faces energised under the robot.
        out = []
        for r in range(self.size):
            for c in range(self.size):
                out.append([self._faces[i - 1][j - 1] for i, j in coils_under(self.n, r, c)])
        return out

    @cached_property
    def _sprites(self) -> list[tuple[slice, slice]]:
        return [self.sprite_box(r, c) for r in range(self.size) for c in range(self.size)]

    # -- frames ---------------------------------------------------------------

    def frame(self, robot, goal=None, coils=None, out: np.ndarray | None = None) -> np.ndarray:
        """Render one frame.

        Parameters
        ----------
        robot : (r, c)
            Robot lattice point; integers take the precomputed fast path,
            floats (continuous positions) are rounded to the pixel grid.
        goal : (r, c) or None
            Goal lattice point, drawn in the goal colour under the robot.
        coils : None, "auto" or ndarray of shape (n, n)
            Coil shading.  ``None`` or ``"auto"``: the coils holding the robot
            at its lattice point are shown energised.  An array gives each
            coil's current level in [-1, 1]: positive (attracting) shades
            blue, negative (repelling) red, in proportion to the magnitude.
        out : ndarray, optional
            Frame buffer of :attr:`shape` to draw into (avoids an allocation).

        Returns
        -------
        ndarray of uint8, shape (pixels, pixels, C)
        """
        if out is None:
            img = self.background.copy()
        else:
            img = out
            np.copyto(img, self.background)
        pal = self._palette
        size = self.size
        rr, cc = robot
        on_grid = float(rr).is_integer() and float(cc).is_integer() and 0 <= rr < size and 0 <= cc < size
        if coils is None or (isinstance(coils, str) and coils == "auto"):
            if on_grid:
                for box in self._point_coils[int(rr) * size + int(cc)]:
                    img[box] = pal["active"]
            else:
                ri, ci = int(np.clip(round(float(rr)), 0, size - 1)), int(np.clip(round(float(cc)), 0, size - 1))
                for box in self._point_coils[ri * size + ci]:
                    img[box] = pal["active"]
        else:
            levels = np.asarray(coils, dtype=float)
            if levels.shape != (self.n, self.n):
                raise BadInput(f"coil levels must have shape ({self.n}, {self.n}), got {levels.shape}")
            for i, j in zip(*np.nonzero(levels)):
                lvl = float(np.clip(levels[i, j], -1.0, 1.0))
                base = pal["active"] if lvl > 0 else pal["repel"]
                face = pal["coil"].astype(float)
                img[self._faces[i][j]] = np.round(face + abs(lvl) * (base.astype(float) - face)).astype(np.uint8)
        if goal is not None:
            gr, gc = int(goal[0]), int(goal[1])
            img[self._sprites[gr * size + gc]] = pal["goal"]
        if on_grid:
            img[self._sprites[int(rr) * size + int(cc)]] = pal["robot"]
        else:
            img[self.sprite_box(float(rr), float(cc))] = pal["robot"]
        return img

    def frame_many(self, robots, goals=(), robot_colours=None, goal_colours=None,
                   out: np.ndarray | None = None) -> np.ndarray:
        """One frame with several robots and goals on lattice points.

        The coils under every robot are shaded energised (as :meth:`frame`
        does for one), then the goals, then the robots are stamped in.

        Parameters
        ----------
        robots : sequence of (r, c)
            Integer lattice points of the robots.
        goals : sequence of (r, c)
            Lattice points of goals to draw (any number).
        robot_colours, goal_colours : sequence of RGB triples, optional
            One per robot / goal; default :data:`ROBOT_COLOURS` and the same at half
            brightness (grayscale frames take the luma of each).
        out : ndarray, optional
            Frame buffer of :attr:`shape`.

        Returns
        -------
        ndarray of uint8, shape (pixels, pixels, C)
        """
        img = self.background.copy() if out is None else out
        if out is not None:
            np.copyto(img, self.background)
        size = self.size
        robots = [(int(r), int(c)) for r, c in robots]
        goals = [(int(r), int(c)) for r, c in goals]
        for r, c in robots + goals:
            if not (0 <= r < size and 0 <= c < size):
                raise BadInput(f"lattice point ({r}, {c}) is off the {size}x{size} lattice")
        if robot_colours is None:
            robot_colours = [ROBOT_COLOURS[k % len(ROBOT_COLOURS)] for k in range(len(robots))]
        if goal_colours is None:
            goal_colours = [tuple(x // 2 for x in ROBOT_COLOURS[k % len(ROBOT_COLOURS)]) for k in range(len(goals))]
        active = self._palette["active"]
        for r, c in robots:
            for box in self._point_coils[r * size + c]:
                img[box] = active
        for (r, c), col in zip(goals, goal_colours):
            img[self._sprites[r * size + c]] = self._paint(col)
        for (r, c), col in zip(robots, robot_colours):
            img[self._sprites[r * size + c]] = self._paint(col)
        return img

    def _paint(self, rgb) -> np.ndarray:
        rgb = np.asarray(rgb, dtype=float)
        if self.grayscale:
            return np.array([round(float(_LUMA @ rgb))], dtype=np.uint8)
        return rgb.astype(np.uint8)

#: Render modes of every board env: ``rgb_array`` frames, or a ``human`` window (pygame).
RENDER_MODES = ["rgb_array", "human"]


def check_render_mode(render_mode):
    """``render_mode`` if an env can honour it; BadInput at construction otherwise (never at render time)."""
    _checks.choice(render_mode, "render_mode", RENDER_MODES + [None])
    if render_mode == "human":
        try:
            import pygame  # noqa: F401
        except ImportError:
            raise BadInput("render_mode='human' shows the board in a pygame window, and pygame is not installed: "
                           "pip install pygame, or use render_mode='rgb_array'") from None
    return render_mode


def render_or_show(render_mode, window, frame_fn):
    """``render()`` of a board env: the frame (``rgb_array``), shown in ``window`` (``human``), or None."""
    if render_mode is None:
        return None
    frame = frame_fn()
    if window is None:
        return frame
    window.show(frame)
    return None


class HumanWindow:
    """A pygame window showing RGB frames (``render_mode="human"``), opened on the first frame."""

    def __init__(self, fps: float):
        self.fps = float(fps)
        self.screen = None
        self.clock = None

    def show(self, frame: np.ndarray) -> None:
        """Draw one (H, W, 3) uint8 frame and wait out the frame period."""
        import pygame

        if self.screen is None:
            pygame.init()
            pygame.display.init()
            self.screen = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
            self.clock = pygame.time.Clock()
        pygame.event.pump()
        surface = pygame.surfarray.make_surface(np.ascontiguousarray(np.swapaxes(frame, 0, 1)))
        self.screen.blit(surface, (0, 0))
        pygame.display.flip()
        self.clock.tick(self.fps)

    def close(self) -> None:
        """Close the pygame display, if one was opened."""
        if self.screen is not None:
            import pygame

            pygame.display.quit()
            pygame.quit()
            self.screen = None
