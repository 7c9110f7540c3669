"""Figures shared by the experiments: value heatmaps and policy arrows on grids.

Only experiments call these (nothing below ``experiments/`` plots).  Every
function draws on a given matplotlib ``Axes``; :func:`save` writes a figure
atomically.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from coilbot.files import atomic_path  # noqa: E402

#: Arrow direction (dx, dy) in plot coordinates (y grows upwards) of named moves.
ARROWS: dict[str, tuple[float, float]] = {
    "up": (0, 1), "down": (0, -1), "left": (-1, 0), "right": (1, 0),
    "N": (0, 1), "S": (0, -1), "W": (-1, 0), "E": (1, 0),
    "NE": (1, 1), "SE": (1, -1), "SW": (-1, -1), "NW": (-1, 1),
}


def value_heatmap(ax, values: np.ndarray, *, title: str = "", fmt: str = "{:.2f}", mask=None, cmap="viridis"):
    """Draw a (rows, cols) grid of values as a heatmap with the numbers written in.

    Parameters
    ----------
    values : ndarray, shape (rows, cols)
        NaN cells (walls, unused) are left blank.
    mask : ndarray of bool, shape (rows, cols), optional
        Cells to leave blank.
    """
    grid = np.array(values, dtype=float)
    if mask is not None:
        grid[np.asarray(mask)] = np.nan
    im = ax.imshow(grid, cmap=cmap)
    finite = grid[np.isfinite(grid)]
    mid = (finite.min() + finite.max()) / 2 if finite.size else 0.0
    for (r, c), v in np.ndenumerate(grid):
        if np.isfinite(v):
            ax.text(c, r, fmt.format(v), ha="center", va="center", fontsize=8,
                    color="white" if v < mid else "black")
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
        arrows, others ("STAY", "-1", ...) are written as text.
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
        if name in ARROWS:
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


def save(fig, path: str | Path) -> Path:
    """Save a figure atomically (format from the suffix) and close it."""
    path = Path(path)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, bbox_inches="tight")
    plt.close(fig)
    return path
