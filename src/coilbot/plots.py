"""Figures: the one place that sets up matplotlib, draws the board, and saves.

Importing this module selects the non-interactive ``Agg`` backend before
``pyplot`` is loaded; modules that draw use ``plots.plt`` rather than
importing matplotlib themselves (the experiments import this module inside
their plotting functions, so loading them does not load matplotlib).
Every figure is written through :func:`save` (or :func:`save_animation`),
atomically via :mod:`coilbot.files`.

Two kinds of picture:

* **The coil board**, in *board coordinates*: millimetres, origin at the
  board centre, x to the right, y up — :meth:`Lattice.position
  <coilbot.layout.Lattice.position>` times 1000.  Lattice row r grows
  downwards (−y), column c to the right (+x), half a pitch per step, so a
  move ``(dr, dc)`` of :data:`coilbot.layout.STEPS` points along
  ``(dc, −dr)``.  :func:`board_axes` draws the coil cells and waypoints,
  :func:`board_policy` one arrow per waypoint, :func:`mark_start_goal` the
  start and goal; :func:`board_xy` converts lattice points.
* **Grid worlds** of the lecture (not boards), in cell coordinates (row r
  down, column c right, one unit per cell): :func:`value_heatmap` and
  :func:`policy_arrows`.

Only experiments and the CLI draw (nothing below ``experiments/`` plots).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from coilbot.files import atomic_path  # noqa: E402
from coilbot.layout import STEPS, Lattice  # noqa: E402

#: Millimetres per metre: board figures are drawn in mm, the model is in m.
MM = 1e3

#: Arrow direction (dx, dy) in plot coordinates (y grows upwards) of named moves.
ARROWS: dict[str, tuple[float, float]] = {
    "up": (0, 1), "down": (0, -1), "left": (-1, 0), "right": (1, 0),
    "N": (0, 1), "S": (0, -1), "W": (-1, 0), "E": (1, 0),
    "NE": (1, 1), "SE": (1, -1), "SW": (-1, -1), "NW": (-1, 1),
}


# -- the coil board, in board coordinates (mm) -----------------------------------------------------


def board_xy(lattice: Lattice, points) -> np.ndarray:
    """Board coordinates (mm) of lattice points.

    Parameters
    ----------
    points : array_like of int, shape (k, 2)
        Lattice ``(r, c)`` rows.

    Returns
    -------
    ndarray, shape (k, 2)
        ``(x, y)`` in mm.
    """
    pts = np.asarray(points).reshape(-1, 2)
    return lattice.position(pts[:, 0], pts[:, 1]) * MM


def board_axes(ax, lattice: Lattice, *, window=None, waypoints: bool = True, obstacles=(), ticks: bool = True,
               grid: dict | None = None) -> None:
    """Set ``ax`` up as the board: coil cells, waypoints, obstacles, equal aspect, mm labels.

    Parameters
    ----------
    lattice : Lattice
    window : (xmin, xmax, ymin, ymax) in mm, optional
        Visible part of the board; default the whole board and half a pitch around it.
    waypoints : bool
        Draw every waypoint (centres and corners) as a small grey dot.
    obstacles : sequence of int
        Paper numbers of blocked waypoints, drawn as black squares.
    ticks : bool
        Keep the mm ticks and axis labels (off for small multiples).
    grid : dict, optional
        Line style of the coil cell outlines (default light grey, 0.6 pt, behind everything).
    """
    half = lattice.pitch / 2 * MM
    ex, ey = lattice.cols * half, lattice.rows * half  # the board spans [-ex, ex] x [-ey, ey]
    style = {"color": "0.85", "lw": 0.6, "zorder": 0, **(grid or {})}
    for v in np.linspace(-ey, ey, lattice.rows + 1):
        ax.plot([-ex, ex], [v, v], **style)
    for v in np.linspace(-ex, ex, lattice.cols + 1):
        ax.plot([v, v], [-ey, ey], **style)
    if waypoints:
        xy = board_xy(lattice, lattice.waypoints)
        ax.scatter(xy[:, 0], xy[:, 1], s=3, color="0.6", zorder=1)
    if len(obstacles):
        oxy = board_xy(lattice, [lattice.waypoint_point(o) for o in obstacles])
        ax.scatter(oxy[:, 0], oxy[:, 1], marker="s", s=40, color="k", zorder=3, label="obstacle")
    x0, x1, y0, y1 = window if window is not None else (-ex - half, ex + half, -ey - half, ey + half)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    if ticks:
        ax.set_xlabel("x (mm)")
        ax.set_ylabel("y (mm)")
    else:
        ax.set_xticks([])
        ax.set_yticks([])


def board_policy(ax, lattice: Lattice, actions, *, live=None, length: float = 0.7, color: str = "k",
                 width: float = 0.003, stay_label: str | None = None, stay_size: float = 25) -> np.ndarray:
    """One arrow per waypoint along its action, and a red x where the action is STAY.

    Parameters
    ----------
    actions : sequence of str, length W
        Action name (a key of :data:`coilbot.layout.STEPS`) of each waypoint, in paper order;
        tied actions joined by ``|`` (:data:`TIE`), each drawn; ``""`` draws nothing.
    live : ndarray of bool, shape (W,), optional
        Waypoints to draw (default all; pass ``~terminal`` to leave terminal states blank).
    length : float
        Arrow length in lattice steps (half pitches).
    stay_label : str, optional
        Legend label of the STAY markers.
    stay_size : float
        Marker area of the STAY crosses (points²).

    Returns
    -------
    ndarray of bool, shape (W,)
        The live waypoints whose action is (or ties with) STAY.
    """
    xy = board_xy(lattice, lattice.waypoints)
    live = np.ones(len(xy), bool) if live is None else np.asarray(live, bool)
    names = [[a for a in str(x).split(TIE) if a] for x in actions]  # "" (no action, e.g. terminal): no arrow
    owner = np.array([k for k, tied in enumerate(names) for _ in tied], dtype=np.int64)
    d = np.array([STEPS[a] for tied in names for a in tied], dtype=float).reshape(-1, 2)  # (dr, dc), r downwards
    step = length * lattice.pitch / 2 * MM
    u, v = d[:, 1] * step, -d[:, 0] * step
    still = (u == 0) & (v == 0)
    move = live[owner] & ~still
    ax.quiver(xy[owner[move], 0], xy[owner[move], 1], u[move], v[move], angles="xy", scale_units="xy", scale=1,
              width=width, color=color, zorder=3)
    stay = np.zeros(len(xy), bool)
    stay[owner[live[owner] & still]] = True
    if stay.any():
        ax.scatter(xy[stay, 0], xy[stay, 1], marker="x", color="tab:red", s=stay_size, linewidths=1.5, zorder=3,
                   label=stay_label)
    return stay


def mark_start_goal(ax, lattice: Lattice, start: int | None, goal: int | None) -> None:
    """Start (green) and goal (red) markers on waypoints given by paper number, labelled "start N" / "goal N".

    Either may be None (not drawn).
    """
    for state, word, color in ((start, "start", "tab:green"), (goal, "goal", "tab:red")):
        if state is None:
            continue
        x, y = board_xy(lattice, [lattice.waypoint_point(state)])[0]
        ax.scatter([x], [y], s=60, color=color, zorder=4, edgecolor="k")
        ax.annotate(f"{word} {state}", (x, y), textcoords="offset points", xytext=(5, 5), fontsize=8)


def coil_levels(ax, lattice: Lattice, *, max_current: float, label: str = "coil current (A)"):
    """An image of every coil's current over its cell (red attracts, blue repels) and its colour bar.

    Returns the ``AxesImage``; ``set_data`` it with a (rows, cols) array of
    currents, A (coil (i, j) at ``[i - 1, j - 1]``).  One scale,
    ``±max_current``, for every frame.
    """
    half = lattice.pitch / 2 * MM
    ex, ey = lattice.cols * half, lattice.rows * half
    im = ax.imshow(np.zeros((lattice.rows, lattice.cols)), cmap="RdBu_r", vmin=-max_current, vmax=max_current,
                   extent=(-ex, ex, -ey, ey), origin="upper", zorder=-1, interpolation="nearest")
    ax.figure.colorbar(im, ax=ax, shrink=0.8, label=label)
    return im


def pattern_phases(lattice: Lattice, patterns) -> tuple[list, np.ndarray]:
    """The coil currents of consecutive moves on one clock.

    Parameters
    ----------
    patterns : sequence of ActuationPattern
        One per move, run back to back from t = 0.

    Returns
    -------
    phases : list of (float, float, ndarray)
        ``(t_start, t_end, currents (rows, cols) A)`` of every phase.
    move_edges : ndarray, shape (K + 1,)
        Start of each move and the end of the last, s.
    """
    phases, edges, t = [], [0.0], 0.0
    for pat in patterns:
        for grid, d in zip(pat.as_grid(lattice.rows, lattice.cols), pat.durations):
            phases.append((t, t + float(d), grid))
            t += float(d)
        edges.append(t)
    return phases, np.asarray(edges)


def path_frame_times(move_edges, *, fps: float, speed: float, min_per_move: int = 12) -> np.ndarray:
    """Simulated times (s) of an animation's frames: ``speed / fps`` apart, and at least ``min_per_move`` a move.

    ``move_edges`` (K + 1,): start of each move and the end of the last, s.
    Returns the increasing frame times (F,), the end always last.
    """
    edges = np.asarray(move_edges, dtype=float)
    out = [np.linspace(a, b, max(min_per_move, int(np.ceil((b - a) * fps / speed))), endpoint=False)
           for a, b in zip(edges[:-1], edges[1:])]
    return np.concatenate(out + [edges[-1:]])


def path_animation(lattice: Lattice, run, patterns, *, max_current: float, fps: float = 10, speed: float = 2.0,
                   radius: float = 3.125e-3 / 2, min_per_move: int = 12):
    """The figure and frame function of a simulated path (robot 0 of a :class:`~coilbot.actuation.PathRun`).

    Each frame shows every coil coloured by its current at that instant
    (:func:`coil_levels`), the planned path, the trail so far, the magnet,
    the start and the goal.

    Parameters
    ----------
    run : PathRun
    patterns : sequence of ActuationPattern
        The pattern of each of ``run``'s moves.
    max_current : float
        Colour scale of the coils, A.
    fps, speed : float
        Frames per second, and simulated seconds per second of animation.
    radius : float
        The magnet's, m.
    min_per_move : int
        Frames at least per move (:func:`path_frame_times`).

    Returns
    -------
    (Figure, callable, ndarray)
        The figure, ``draw(k)`` that sets it to frame ``k``, and the frame times (F,), s.
    """
    from matplotlib.patches import Circle

    phases, edges = pattern_phases(lattice, patterns)
    edges[-1] = max(edges[-1], float(run.times[-1]))
    fig, ax = plt.subplots(figsize=(6, 5), dpi=80)
    board_axes(ax, lattice)
    coils = coil_levels(ax, lattice, max_current=max_current)
    ideal = run.ideal * MM
    ax.plot(ideal[:, 0], ideal[:, 1], "k--", lw=1, label="planned")
    mark_start_goal(ax, lattice, lattice.waypoint_number(*run.points[0]), lattice.waypoint_number(*run.points[-1]))
    (trail,) = ax.plot([], [], "-", color="tab:purple", lw=1.4, label="simulated")
    robot = Circle((ideal[0, 0], ideal[0, 1]), radius * MM, facecolor="tab:purple", edgecolor="k", zorder=5)
    ax.add_patch(robot)
    clock = ax.text(0.02, 0.98, "", transform=ax.transAxes, va="top", fontsize=9,
                    bbox={"facecolor": "w", "alpha": 0.8, "lw": 0})
    ax.legend(loc="upper right", fontsize=7)
    times, path = run.times, run.path[:, 0] * MM
    frame_t = path_frame_times(edges, fps=fps, speed=speed, min_per_move=min_per_move)
    idx = np.minimum(np.searchsorted(times, frame_t), len(times) - 1)
    off = np.zeros((lattice.rows, lattice.cols))

    def draw(k):
        i, t = idx[k], frame_t[k]
        now = [g for t0, t1, g in phases if t0 <= t < t1]
        coils.set_data(now[0] if now else off)
        trail.set_data(path[: i + 1, 0], path[: i + 1, 1])
        robot.center = (path[i, 0], path[i, 1])
        clock.set_text(f"t = {t:.2f} s")
        return coils, trail, robot, clock

    fig.tight_layout()
    return fig, draw, frame_t


# -- grid worlds, in cell coordinates ------------------------------------------------------------

#: Joins tied action names in :func:`policy_arrows` (``"up|left"``).
TIE = "|"


def mark_cells(ax, cells: dict) -> None:
    """Letters on grid cells, e.g. ``{"S": (3, 0), "G": (3, 11)}`` for a start and a goal (bold, boxed)."""
    for text, (r, c) in cells.items():
        ax.text(c, r, text, ha="center", va="center", fontsize=9, fontweight="bold", zorder=5,
                bbox={"boxstyle": "round,pad=0.15", "facecolor": "w", "edgecolor": "k", "lw": 0.6})


def value_heatmap(ax, values: np.ndarray, *, title: str = "", fmt: str = "{:.2f}", mask=None, cmap="viridis",
                  clim=None):
    """Draw a (rows, cols) grid of values as a heatmap with the numbers written in.

    Parameters
    ----------
    values : ndarray, shape (rows, cols)
        NaN cells (walls, unused) are left blank.
    mask : ndarray of bool, shape (rows, cols), optional
        Cells to leave blank.
    clim : (float, float), optional
        Colour limits (default the values' range).  With limits given, each
        number is written white on dark cells and black on light ones (what a
        diverging map needs); without, white below the middle of the range.
    """
    grid = np.array(values, dtype=float)
    if mask is not None:
        grid[np.asarray(mask)] = np.nan
    im = ax.imshow(grid, cmap=cmap, **({} if clim is None else {"vmin": clim[0], "vmax": clim[1]}))
    finite = grid[np.isfinite(grid)]
    mid = (finite.min() + finite.max()) / 2 if finite.size else 0.0
    for (r, c), v in np.ndenumerate(grid):
        if np.isfinite(v):
            dark = v < mid if clim is None else float(np.dot(im.cmap(im.norm(v))[:3], [0.299, 0.587, 0.114])) < 0.5
            ax.text(c, r, fmt.format(v), ha="center", va="center", fontsize=8, color="white" if dark else "black")
    ax.set_xticks(range(grid.shape[1]))
    ax.set_yticks(range(grid.shape[0]))
    ax.set_title(title, fontsize=10)
    return im


def policy_arrows(ax, actions: np.ndarray, *, title: str = "", terminal=None, walls=None, color="tab:red"):
    """Draw one arrow per grid cell for a policy given as action names.

    Parameters
    ----------
    actions : ndarray of str, shape (rows, cols)
        Action name per cell ("" for none); names in :data:`ARROWS` become
        arrows, others ("STAY", "-1", ...) are written as text.  Tied actions
        are joined by ``|`` (``"up|left"``, :data:`TIE`): one arrow from the
        cell centre along each of them.
    terminal, walls : ndarray of bool, shape (rows, cols), optional
        Cells drawn as terminal (green) or walls (grey).
    """
    rows, cols = actions.shape
    ax.set_xlim(-0.5, cols - 0.5)
    ax.set_ylim(rows - 0.5, -0.5)
    ax.set_aspect("equal")
    for (r, c), name in np.ndenumerate(actions):
        if walls is not None and walls[r, c]:
            ax.add_patch(plt.Rectangle((c - 0.5, r - 0.5), 1, 1, color="0.6"))
            continue
        if terminal is not None and terminal[r, c]:
            ax.add_patch(plt.Rectangle((c - 0.5, r - 0.5), 1, 1, color="tab:green", alpha=0.4))
            continue
        tied = str(name).split(TIE)
        if len(tied) > 1 and all(t in ARROWS for t in tied):
            for t in tied:  # a tie: every best action, each from the centre
                dx, dy = ARROWS[t]
                norm = 0.42 / np.hypot(dx, dy)
                ax.annotate("", xy=(c + dx * norm, r - dy * norm), xytext=(c, r),
                            arrowprops=dict(arrowstyle="->", color=color, lw=1.2))
        elif name in ARROWS:
            dx, dy = ARROWS[name]
            norm = 0.35 / np.hypot(dx, dy)
            ax.annotate("", xy=(c + dx * norm, r - dy * norm), xytext=(c - dx * norm, r + dy * norm),
                        arrowprops=dict(arrowstyle="->", color=color, lw=1.5))
        elif name:
            ax.text(c, r, str(name), ha="center", va="center", fontsize=8)
    ax.set_xticks(range(cols))
    ax.set_yticks(range(rows))
    ax.grid(False)
    ax.set_title(title, fontsize=10)


# -- panels ------------------------------------------------------------------------------------------

#: Width of a figure meant to fill a page's text width, inches (fonts stay >= 7 pt when printed).
PAGE_WIDTH = 7.5


def panel_grid(n: int, *, ncols: int = 3, width: float = PAGE_WIDTH, aspect: float = 0.75, **kw):
    """``n`` panels in rows of ``ncols`` at page width, laid out without overlaps (constrained layout).

    ``aspect`` is a panel's height over its width; ``kw`` go to
    ``plt.subplots`` (``sharey=True`` for panels compared on one scale).
    Unused cells of the last row are removed.  Returns ``(fig, axes)``,
    ``axes`` a flat list of the ``n`` panels.
    """
    ncols = max(1, min(ncols, n))
    nrows = -(-n // ncols)
    fig, grid = plt.subplots(nrows, ncols, figsize=(width, width / ncols * aspect * nrows + 0.4), squeeze=False,
                             layout="constrained", **kw)
    flat = list(grid.ravel())
    for ax in flat[n:]:
        ax.remove()
    return fig, flat[:n]


def shared_clim(*arrays) -> tuple[float, float]:
    """One colour scale for panels compared with each other: the finite range of all ``arrays`` together."""
    finite = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])
    finite = finite[np.isfinite(finite)]
    if finite.size == 0:
        return 0.0, 1.0
    lo, hi = float(finite.min()), float(finite.max())
    return (lo, hi) if hi > lo else (lo - 0.5, hi + 0.5)


# -- saving -----------------------------------------------------------------------------------------


def save(fig, path: str | Path, *, dpi: int = 120, tight: bool = True) -> Path:
    """Save a figure atomically (format from the suffix) and close it.

    ``tight`` crops the saved image to what is drawn (``bbox_inches="tight"``).
    """
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, **({"bbox_inches": "tight"} if tight else {}))
    plt.close(fig)
    return path


def save_animation(fig, anim, path: str | Path, *, fps: int) -> Path:
    """Save ``anim`` (a matplotlib animation of ``fig``) as a GIF atomically and close ``fig``."""
    from matplotlib.animation import PillowWriter

    path = Path(path)
    with atomic_path(path) as tmp:
        anim.save(tmp, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return path


#: Suffixes :func:`save_video` writes.
VIDEO_SUFFIXES = (".gif", ".mp4")


def save_video(frames, path: str | Path, *, fps: float = 4.0, scale: int = 1) -> Path:
    """Write RGB frames (each (H, W, 3) uint8) as an animated GIF (Pillow) or an MP4 (OpenCV), atomically.

    ``scale`` enlarges every pixel to ``scale`` × ``scale`` (nearest), so a
    112-pixel env frame stays sharp.
    """
    from coilbot.errors import BadInput

    path = Path(path)
    if path.suffix.lower() not in VIDEO_SUFFIXES:
        raise BadInput(f"a video must be a .gif or .mp4 file, got {str(path)!r}")
    frames = [np.repeat(np.repeat(np.asarray(f, dtype=np.uint8), scale, axis=0), scale, axis=1) for f in frames]
    if not frames:
        raise BadInput("no frames to write")
    with atomic_path(path) as tmp:
        if path.suffix.lower() == ".gif":
            from PIL import Image

            images = [Image.fromarray(f) for f in frames]
            images[0].save(tmp, save_all=True, append_images=images[1:], duration=int(round(1000 / fps)), loop=0)
        else:
            import cv2

            h, w = frames[0].shape[:2]
            writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"mp4v"), float(fps), (w, h))
            for f in frames:
                writer.write(cv2.cvtColor(f, cv2.COLOR_RGB2BGR))
            writer.release()
    return path
