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
grid where the force is below 1e-4 of its peak.  A two-layer coil's table
holds both layers (the kernels see every loop); its far field is one dipole
of the summed moment at the mid-plane between the layers (exact to
quadrupole order for two equal layers; zero for layers of opposite sense,
whose quadrupole tail at the table's edge is ~1e-5 of the peak force and
neglected).  Tables are cached as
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
    if coil.layers > 1:  # one-layer keys stay those of the shipped tables
        geom["layers"] = [coil.layers, coil.layer_spacing, coil.layer_sense]
    return geometry_hash(geom)


def dipole_height(coil: CoilArray, robot: Robot) -> float:
    """Height of the magnet's centre above the coil's far-field dipole, m: above the mid-plane of its layers."""
    if coil.layers == 1:
        return robot.height
    return robot.height + float(np.mean(coil.layer_depths))


def geometry_hash(geom: dict) -> str:
    """16 hex digits of SHA-256 over the canonical JSON of ``geom`` (numbers by their ``repr``)."""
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
    r"""Directory of computed tables: ``$COILBOT_CACHE``, else the platform's user cache directory.

    That is ``$XDG_CACHE_HOME/coilbot`` (``~/.cache/coilbot`` when unset) on
    Linux, ``~/Library/Caches/coilbot`` on macOS, ``%LOCALAPPDATA%\coilbot\Cache``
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
        Magnet centre above the coil's far-field dipole, m: above the copper
        for one layer, above the mid-plane of two (:func:`dipole_height`).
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
    _coeffs_last: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        coeffs = np.stack(
            [ndimage.spline_filter(self.values[..., c], order=3, mode="mirror") for c in range(self.values.shape[-1])]
        )
        object.__setattr__(self, "_coeffs", coeffs)
        # channels last: the five channels of one tap are adjacent (the multi-robot kernel's layout)
        object.__setattr__(self, "_coeffs_last", np.ascontiguousarray(coeffs.transpose(1, 2, 0)))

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


@njit(cache=True, inline="always")
def _bspline_weights(t):  # pragma: no cover - compiled
    # cubic B-spline weights of the four taps around a point at fraction t of a cell
    return ((1 - t) ** 3 / 6, (3 * t**3 - 6 * t**2 + 4) / 6, (-3 * t**3 + 3 * t**2 + 3 * t + 1) / 6, t**3 / 6)


@njit(cache=True, inline="always")
def _mirror_index(i, G):  # pragma: no cover - compiled
    if i < 0:
        return -i
    if i > G - 1:
        return 2 * (G - 1) - i
    return i


@njit(cache=True, inline="always")
def add_coil_channels(coeffs, origin, step, extent, height, k_dip, x, y, w, out):  # pragma: no cover - compiled
    """Add ``w`` times one coil's five channels at ``(x, y)`` relative to its centre to ``out`` (shape (5,)).

    Cubic B-spline inside the table (mirror boundary, as ndimage), the coil's
    dipole outside.  ``coeffs`` is :attr:`CoilTable._coeffs`, shape (5, G, G).
    """
    G = coeffs.shape[1]
    if abs(x) <= extent and abs(y) <= extent:
        u = (x - origin) / step
        v = (y - origin) / step
        iu = int(np.floor(u))
        iv = int(np.floor(v))
        wu = _bspline_weights(u - iu)
        wv = _bspline_weights(v - iv)
        for a in range(4):
            ii = _mirror_index(iv - 1 + a, G)
            for b in range(4):
                jj = _mirror_index(iu - 1 + b, G)
                ww = w * wv[a] * wu[b]
                for c in range(5):
                    out[c] += ww * coeffs[c, ii, jj]
    else:
        _add_coil_dipole(height, k_dip, x, y, w, out)


@njit(cache=True, inline="always")
def add_coil_spline_rowwise(coeffs_last, origin, step, x, y, w, out):  # pragma: no cover - compiled
    """Add ``w`` times one coil's five channels at ``(x, y)`` inside its table to ``out`` (shape (5,)).

    The spline of :func:`add_coil_channels` on channels-last coefficients
    (:attr:`CoilTable._coeffs_last`, shape (G, G, 5)), summed row by row with
    products for powers: about a quarter faster, and different from it in the
    last bits.  The single-robot simulator keeps :func:`add_coil_channels`
    (its results reproduce bit for bit); the multi-robot one uses this and
    :func:`add_far_coil_dipoles`.  The caller checks ``|x|, |y| <= extent``.
    """
    G = coeffs_last.shape[0]
    sixth = 1.0 / 6.0  # multiplications, not divisions
    inv = 1.0 / step
    u = (x - origin) * inv
    v = (y - origin) * inv
    iu = int(u)  # u, v >= 0 inside the table: truncation is floor
    iv = int(v)
    tu = u - iu
    tv = v - iv
    su, sv = 1.0 - tu, 1.0 - tv
    tu2, tv2 = tu * tu, tv * tv
    tu3, tv3 = tu2 * tu, tv2 * tv
    wu0, wu1 = su * su * su * sixth, (3 * tu3 - 6 * tu2 + 4) * sixth
    wu2, wu3 = (-3 * tu3 + 3 * tu2 + 3 * tu + 1) * sixth, tu3 * sixth
    ws = w * sixth
    wv0, wv1, wv2, wv3 = (ws * sv * sv * sv, ws * (3 * tv3 - 6 * tv2 + 4),
                          ws * (-3 * tv3 + 3 * tv2 + 3 * tv + 1), ws * tv3)
    j0 = _mirror_index(iu - 1, G)
    j1 = _mirror_index(iu, G)
    j2 = _mirror_index(iu + 1, G)
    j3 = _mirror_index(iu + 2, G)
    i0 = _mirror_index(iv - 1, G)
    i1 = _mirror_index(iv, G)
    i2 = _mirror_index(iv + 1, G)
    i3 = _mirror_index(iv + 2, G)
    for c in range(5):
        # four independent row sums, then one update of out[c]: short dependency chains
        r0 = (wu0 * coeffs_last[i0, j0, c] + wu1 * coeffs_last[i0, j1, c]
              + wu2 * coeffs_last[i0, j2, c] + wu3 * coeffs_last[i0, j3, c])
        r1 = (wu0 * coeffs_last[i1, j0, c] + wu1 * coeffs_last[i1, j1, c]
              + wu2 * coeffs_last[i1, j2, c] + wu3 * coeffs_last[i1, j3, c])
        r2 = (wu0 * coeffs_last[i2, j0, c] + wu1 * coeffs_last[i2, j1, c]
              + wu2 * coeffs_last[i2, j2, c] + wu3 * coeffs_last[i2, j3, c])
        r3 = (wu0 * coeffs_last[i3, j0, c] + wu1 * coeffs_last[i3, j1, c]
              + wu2 * coeffs_last[i3, j2, c] + wu3 * coeffs_last[i3, j3, c])
        out[c] += wv0 * r0 + wv1 * r1 + wv2 * r2 + wv3 * r3


@njit(cache=True, fastmath={"reassoc", "contract"})
def add_far_coil_dipoles(height, k_dip, extent, px, py, coil_xy, w, out):  # pragma: no cover - compiled
    """Add the far field of every coil outside the table around ``(px, py)`` to ``out`` (shape (5,)).

    The dipole branch of :func:`add_coil_channels` for all coils ``j`` with
    ``|p - c_j| > extent`` in x or y, weighted by ``w[j]`` (``coil_xy`` shape
    (J, 2)).  Written as one branch-free loop whose sums may be reassociated
    (and fused), so that it runs as SIMD, six times faster than one coil at a
    time; the result is fixed by the compiled code, the same on every call.
    """
    z = height
    a0 = 0.0
    a1 = 0.0
    a2 = 0.0
    a3 = 0.0
    a4 = 0.0
    for j in range(coil_xy.shape[0]):
        x = px - coil_xy[j, 0]
        y = py - coil_xy[j, 1]
        far = abs(x) > extent or abs(y) > extent
        k = w[j] * k_dip if far else 0.0
        dist2 = x * x + y * y + z * z
        inv_r = 1.0 / np.sqrt(dist2)
        inv2 = inv_r * inv_r
        inv5 = inv2 * inv2 * inv_r
        inv7 = inv5 * inv2
        radial = k * (3 * inv5 - 15 * z * z * inv7)
        a0 += x * radial
        a1 += y * radial
        a2 += k * z * (9 * inv5 - 15 * z * z * inv7)
        a3 -= k * 3 * y * z * inv5
        a4 += k * 3 * x * z * inv5
    out[0] += a0
    out[1] += a1
    out[2] += a2
    out[3] += a3
    out[4] += a4


@njit(cache=True, inline="always")
def _add_coil_dipole(height, k_dip, x, y, w, out):  # pragma: no cover - compiled
    # far field: the coil as a dipole k_dip * w along z at the origin, the magnet at height z
    z = height
    r2 = x * x + y * y + z * z
    r5 = r2**2.5
    r7 = r2**3.5
    k = w * k_dip
    out[0] += k * (3 * x / r5 - 15 * z * z * x / r7)
    out[1] += k * (3 * y / r5 - 15 * z * z * y / r7)
    out[2] += k * (9 * z / r5 - 15 * z**3 / r7)
    out[3] += -k * 3 * y * z / r5
    out[4] += k * 3 * x * z / r5


@njit(cache=True, fastmath=False)
def _superpose(coeffs, origin, step, extent, height, k_dip, pos, coil_xy, weights):  # pragma: no cover - compiled
    # Sum over coils j of weights[r, j] * channels(pos[r] - coil_xy[j]).
    R, J = weights.shape
    out = np.zeros((R, 5))
    for r in range(R):
        for j in range(J):
            w = weights[r, j]
            if w == 0.0:
                continue
            add_coil_channels(
                coeffs, origin, step, extent, height, k_dip,
                pos[r, 0] - coil_xy[r, j, 0], pos[r, 1] - coil_xy[r, j, 1], w, out[r],
            )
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
        height=dipole_height(coil, robot),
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


def coil_table(coil: CoilArray, robot: Robot = Robot(), spec: TableSpec = TableSpec(), *,
               cache: bool = True) -> CoilTable:
    """The table for a geometry: from memory, the shipped data, the disk cache, or built and cached.

    Parameters
    ----------
    coil, robot : CoilArray, Robot
        Geometry (the board size and pitch do not enter: one coil's table;
        its layers do).
    spec : TableSpec
        Resolution.
    cache : bool
        Whether to read and write the disk cache.
    """
    key = table_key(coil, robot, spec)
    return cached_table(f"coil_table_{key}.npz", key, _MEMO, _load, lambda: build_table(coil, robot, spec),
                        save_table, cache=cache)


def cached_table(name: str, key: str, memo: dict, load, build, save, *, cache: bool = True):
    """A table from ``memo``, the shipped data, the disk cache, or ``build()`` (then saved to the cache).

    Parameters
    ----------
    name : str
        File name of the table (``.npz``).
    key : str
        Geometry hash, the ``memo`` key.
    memo : dict
        In-process tables by key.
    load : callable
        ``load(path, key)`` reads a table file.
    build : callable
        ``build()`` computes the table.
    save : callable
        ``save(table, path)`` writes it atomically.
    cache : bool
        Whether to read and write the disk cache (the shipped data is read only with it).
    """
    if key in memo:
        return memo[key]
    table = None
    if cache:
        for d in (shipped_dir(), cache_dir()):
            if (d / name).is_file():
                table = load(d / name, key)
                break
    if table is None:
        table = build()
        if cache:
            save(table, cache_dir() / name)
    memo[key] = table
    return table
