"""Tabulated force and torque of one coil per ampere, and board-wide superposition.

All coils are identical translated copies and the field is linear in
current, so one table of force and torque per ampere and per unit magnet
moment, as a function of the magnet's position relative to a coil centre,
serves every coil and every current pattern:

    F(x)   = m * sum_k I_k * f(x - c_k)        tau(x) = m * sum_k I_k * t(x - c_k)

The table is computed with magpylib (:func:`coilbot.physics.fields.direct_force_torque`)
on one quadrant of a square ``[-extent, extent]^2`` grid and mirrored (the
concentric square turns have the square's symmetry), interpolated with
cubic B-splines, and replaced by the far-field dipole formula outside the
grid where the force is below 1e-4 of its peak.  Tables are cached as
``.npz`` files keyed by a hash of the geometry: first the package's shipped
``coilbot/data`` tables, then ``$COILBOT_CACHE`` (default: the user cache
directory, ``$XDG_CACHE_HOME/coilbot`` or ``~/.cache/coilbot`` on Linux),
else built and written there atomically.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit
from scipy import ndimage
from scipy.constants import mu_0

from coilbot import _checks
from coilbot.files import write_npz
from coilbot.layout import CoilArray
from coilbot.physics import fields
from coilbot.physics.robot import Robot

#: Bump when the table's content changes for the same parameters.
TABLE_VERSION = 1

#: Channels of a table: force (3) and torque about the magnet centre (x, y).
CHANNELS = ("fx", "fy", "fz", "tx", "ty")

#: Sign of each channel under x -> -x and under y -> -y (square symmetry).
_FLIP_X = np.array([-1, 1, 1, 1, -1], dtype=float)
_FLIP_Y = np.array([1, -1, 1, -1, 1], dtype=float)


@dataclass(frozen=True)
class TableSpec:
    """How finely a coil table is computed.

    Parameters
    ----------
    step : float
        Grid spacing, m.  0.2 mm keeps the cubic-spline error below 0.1 %.
    extent : float
        Half-width of the tabulated square around the coil centre, m.
    filaments : int
        Filaments across each trace's width.
    n_phi, n_z : int
        Side-wall quadrature nodes around and through the magnet.
    """

    step: float = 0.2e-3
    extent: float = 15.2e-3
    filaments: int = 3
    n_phi: int = 24
    n_z: int = 3

    def __post_init__(self) -> None:
        _checks.positive_float(self.step, "table step", unit="m")
        _checks.in_range(self.extent, "table extent", 4 * self.step, unit="m, at least 4 steps")


def table_key(coil: CoilArray, robot: Robot, spec: TableSpec) -> str:
    """Hash of everything the table depends on (16 hex digits)."""
    geom = {
        "version": TABLE_VERSION,
        "coil": [coil.coil_size, coil.turns, coil.trace_width, coil.trace_gap],
        "magnet": [robot.magnet.diameter, robot.magnet.thickness, robot.gap],
        "spec": [spec.step, spec.extent, spec.filaments, spec.n_phi, spec.n_z],
    }
    text = json.dumps(geom, sort_keys=True, separators=(",", ":"), default=lambda v: repr(float(v)))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _quadrant_axis(spec: TableSpec) -> np.ndarray:
    k = int(np.floor(spec.extent / spec.step + 1e-9))
    return np.arange(k + 1) * spec.step


def compute_quadrant(coil: CoilArray, robot: Robot, spec: TableSpec) -> np.ndarray:
    """Force/torque channels on the quadrant ``x, y >= 0`` with magpylib.

    Returns
    -------
    ndarray, shape (K, K, 5)
        Indexed ``[iy, ix, channel]``; per ampere and per unit moment.
    """
    ax = _quadrant_axis(spec)
    X, Y = np.meshgrid(ax, ax)
    xy = np.column_stack([X.ravel(), Y.ravel()])
    out = np.empty((xy.shape[0], 5))
    chunk = 1024  # bounds the observer array magpylib builds
    for s in range(0, len(xy), chunk):
        F, T = fields.direct_force_torque(
            coil, robot, xy[s : s + chunk], filaments=spec.filaments, n_phi=spec.n_phi, n_z=spec.n_z
        )
        out[s : s + chunk, :3] = F
        out[s : s + chunk, 3:] = T[:, :2]
    return out.reshape(len(ax), len(ax), 5)


def mirror_quadrant(quad: np.ndarray) -> np.ndarray:
    """Full ``(2K-1, 2K-1, 5)`` grid from the ``x, y >= 0`` quadrant by the square's mirror symmetry."""
    left = quad[:, :0:-1] * _FLIP_X  # x < 0, columns reversed
    top = np.concatenate([left, quad], axis=1)  # y >= 0
    bottom = top[:0:-1] * _FLIP_Y
    return np.concatenate([bottom, top], axis=0)


def cache_dir() -> Path:
    """Directory of computed tables: ``$COILBOT_CACHE``, else the platform's user cache directory.

    That is ``$XDG_CACHE_HOME/coilbot`` (``~/.cache/coilbot`` when unset) on
    Linux, ``~/Library/Caches/coilbot`` on macOS, ``%LOCALAPPDATA%\\coilbot\\Cache``
    on Windows (:func:`platformdirs.user_cache_dir`).
    """
    env = os.environ.get("COILBOT_CACHE")
    if env:
        return Path(env)
    from platformdirs import user_cache_dir

    return Path(user_cache_dir("coilbot", appauthor=False))


def shipped_dir() -> Path:
    """Directory of the tables shipped with the package."""
    return Path(__file__).resolve().parent.parent / "data"


@dataclass(frozen=True, eq=False)
class CoilTable:
    """Cubic-spline table of one coil's force and torque per ampere and per unit moment.

    Build one with :func:`coil_table`.

    Parameters
    ----------
    axis : ndarray, shape (G,)
        Grid coordinates (same for x and y), m, symmetric about 0.
    values : ndarray, shape (G, G, 5)
        Channel values ``[iy, ix, c]`` (see :data:`CHANNELS`).
    height : float
        Magnet centre above the copper, m.
    moment_c : float
        Coil dipole moment per ampere, A m^2/A (far field).
    key : str
        Geometry hash.
    """

    axis: np.ndarray
    values: np.ndarray
    height: float
    moment_c: float
    key: str = ""
    _coeffs: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        coeffs = np.stack(
            [ndimage.spline_filter(self.values[..., c], order=3, mode="mirror") for c in range(self.values.shape[-1])]
        )
        object.__setattr__(self, "_coeffs", coeffs)

    @property
    def extent(self) -> float:
        """Half-width of the tabulated square, m."""
        return float(self.axis[-1])

    @property
    def step(self) -> float:
        """Grid spacing, m."""
        return float(self.axis[1] - self.axis[0])

    def lookup(self, rel) -> np.ndarray:
        """Channels at magnet positions relative to a coil centre.

        Parameters
        ----------
        rel : array_like, shape (..., 2)
            ``(x, y)`` of the magnet centre minus the coil centre, m.

        Returns
        -------
        ndarray, shape (..., 5)
            ``fx, fy, fz`` (N per A per A m^2) and ``tx, ty`` (N m per A per A m^2).
        """
        rel = np.asarray(rel, dtype=float)
        shape = rel.shape[:-1]
        pts = rel.reshape(-1, 2)
        out = np.empty((pts.shape[0], 5))
        inside = np.max(np.abs(pts), axis=1) <= self.extent
        if inside.any():
            idx = (pts[inside] - self.axis[0]) / self.step
            coords = np.stack([idx[:, 1], idx[:, 0]])  # (row = y, col = x)
            for c in range(5):
                out[inside, c] = ndimage.map_coordinates(
                    self._coeffs[c], coords, order=3, mode="mirror", prefilter=False
                )
        if not inside.all():
            far = pts[~inside]
            F, T = fields.dipole_force_torque(self.moment_c, np.column_stack([far, np.full(len(far), self.height)]))
            out[~inside, :3] = F
            out[~inside, 3:] = T[:, :2]
        return out.reshape(*shape, 5)


@njit(cache=True, fastmath=False)
def _superpose(coeffs, origin, step, extent, height, k_dip, pos, coil_xy, weights):  # pragma: no cover - compiled
    # Sum over coils j of weights[r, j] * channels(pos[r] - coil_xy[j]): cubic
    # B-spline inside the table (mirror boundary, as ndimage), dipole outside.
    R, J = weights.shape
    G = coeffs.shape[1]
    out = np.zeros((R, 5))
    for r in range(R):
        for j in range(J):
            w = weights[r, j]
            if w == 0.0:
                continue
            x = pos[r, 0] - coil_xy[r, j, 0]
            y = pos[r, 1] - coil_xy[r, j, 1]
            if abs(x) <= extent and abs(y) <= extent:
                u = (x - origin) / step
                v = (y - origin) / step
                iu = int(np.floor(u))
                iv = int(np.floor(v))
                tu = u - iu
                tv = v - iv
                wu = np.empty(4)
                wv = np.empty(4)
                wu[0] = (1 - tu) ** 3 / 6
                wu[1] = (3 * tu**3 - 6 * tu**2 + 4) / 6
                wu[2] = (-3 * tu**3 + 3 * tu**2 + 3 * tu + 1) / 6
                wu[3] = tu**3 / 6
                wv[0] = (1 - tv) ** 3 / 6
                wv[1] = (3 * tv**3 - 6 * tv**2 + 4) / 6
                wv[2] = (-3 * tv**3 + 3 * tv**2 + 3 * tv + 1) / 6
                wv[3] = tv**3 / 6
                for a in range(4):
                    ii = iv - 1 + a
                    if ii < 0:
                        ii = -ii
                    elif ii > G - 1:
                        ii = 2 * (G - 1) - ii
                    for b in range(4):
                        jj = iu - 1 + b
                        if jj < 0:
                            jj = -jj
                        elif jj > G - 1:
                            jj = 2 * (G - 1) - jj
                        ww = w * wv[a] * wu[b]
                        for c in range(5):
                            out[r, c] += ww * coeffs[c, ii, jj]
            else:
                z = height
                r2 = x * x + y * y + z * z
                r5 = r2**2.5
                r7 = r2**3.5
                k = w * k_dip
                out[r, 0] += k * (3 * x / r5 - 15 * z * z * x / r7)
                out[r, 1] += k * (3 * y / r5 - 15 * z * z * y / r7)
                out[r, 2] += k * (9 * z / r5 - 15 * z**3 / r7)
                out[r, 3] += -k * 3 * y * z / r5
                out[r, 4] += k * 3 * x * z / r5
    return out


def superpose(table: "CoilTable", pos, coil_xy, currents) -> np.ndarray:
    """Channels of a whole current pattern at many magnet positions (compiled fast path).

    Parameters
    ----------
    table : CoilTable
        One coil's table.
    pos : array_like, shape (R, 2)
        Magnet centres in board coordinates, m.
    coil_xy : array_like, shape (J, 2) or (R, J, 2)
        Centres of the driven coils (the same for every magnet, or per magnet), m.
    currents : array_like, shape (R, J) or (J,)
        Current of each coil for each magnet, A (positive attracts).

    Returns
    -------
    ndarray, shape (R, 5)
        ``F / m`` (N per A m^2) and ``(tau_x, tau_y) / m`` (N m per A m^2);
        multiply by the magnet's moment.
    """
    pos = np.ascontiguousarray(np.asarray(pos, dtype=float).reshape(-1, 2))
    coil_xy = np.asarray(coil_xy, dtype=float)
    if coil_xy.ndim != 3:
        coil_xy = coil_xy.reshape(1, -1, 2)
    J = coil_xy.shape[1]
    coil_xy = np.ascontiguousarray(np.broadcast_to(coil_xy, (pos.shape[0], J, 2)))
    w = np.asarray(currents, dtype=float)
    w = np.ascontiguousarray(np.broadcast_to(w, (pos.shape[0], J)))
    return _superpose(
        table._coeffs, float(table.axis[0]), table.step, table.extent, table.height,
        mu_0 * table.moment_c / (4 * np.pi), pos, coil_xy, w,
    )


def build_table(coil: CoilArray, robot: Robot, spec: TableSpec = TableSpec()) -> CoilTable:
    """Compute a table with magpylib (no cache)."""
    quad = compute_quadrant(coil, robot, spec)
    ax = _quadrant_axis(spec)
    axis = np.concatenate([-ax[:0:-1], ax])
    return CoilTable(
        axis=axis,
        values=mirror_quadrant(quad),
        height=robot.height,
        moment_c=fields.coil_dipole_moment(coil, spec.filaments),
        key=table_key(coil, robot, spec),
    )


def _load(path: Path, key: str) -> CoilTable:
    with np.load(path, allow_pickle=False) as z:
        quad, ax = z["quadrant"], z["axis"]
        height, moment_c = float(z["height"]), float(z["moment_c"])
    return CoilTable(
        axis=np.concatenate([-ax[:0:-1], ax]), values=mirror_quadrant(quad), height=height, moment_c=moment_c, key=key
    )


def save_table(table: CoilTable, path: str | os.PathLike) -> Path:
    """Write a table's quadrant as ``.npz`` atomically."""
    g = (len(table.axis) - 1) // 2
    return write_npz(
        path,
        quadrant=table.values[g:, g:],
        axis=table.axis[g:],
        height=np.float64(table.height),
        moment_c=np.float64(table.moment_c),
        key=np.str_(table.key),
    )


_MEMO: dict[str, CoilTable] = {}


def coil_table(coil: CoilArray, robot: Robot = Robot(), spec: TableSpec = TableSpec(), *, cache: bool = True) -> CoilTable:
    """The table for a geometry: from memory, the shipped data, the disk cache, or built and cached.

    Parameters
    ----------
    coil, robot : CoilArray, Robot
        Geometry (the board size and pitch do not enter: one coil's table).
    spec : TableSpec
        Resolution.
    cache : bool
        Whether to read and write the disk cache.
    """
    key = table_key(coil, robot, spec)
    if key in _MEMO:
        return _MEMO[key]
    name = f"coil_table_{key}.npz"
    table = None
    if cache:
        for d in (shipped_dir(), cache_dir()):
            if (d / name).is_file():
                table = _load(d / name, key)
                break
    if table is None:
        table = build_table(coil, robot, spec)
        if cache:
            save_table(table, cache_dir() / name)
    _MEMO[key] = table
    return table
