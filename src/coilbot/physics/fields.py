"""Pure field and force kernels for one square planar coil and a disc magnet.

SI units throughout (m, A, T, N).  A coil lies in the plane ``z = 0``
centred on the origin (a two-layer coil has its second layer at
``z = -layer_spacing``, see :class:`~coilbot.layout.CoilArray`); positive
current circulates counter-clockwise seen from above, so its field at the
centre points up (+z) and it attracts a north-up magnet.

Force and torque on the magnet come from its equivalent surface current: a
cylinder uniformly magnetised along z with magnetisation ``M`` carries a
sheet current ``K = M phi_hat`` on its side wall, so

    F   = M * integral over the side wall of  phi_hat x B        dA
    tau = M * integral over the side wall of  rho x (phi_hat x B) dA

with ``rho`` measured from the magnet's centre.  This is exact for an
external field and needs only ``B`` (no gradients) on a 2-D surface.
Kernels return force and torque *per unit moment* ``m = M V`` so that the
moment can be scaled (noise, presets) after the fact.
"""

from __future__ import annotations

import numpy as np
from scipy.constants import mu_0

from coilbot import _checks
from coilbot.layout import CoilArray
from coilbot.physics.robot import Robot


def coil_loops(coil: CoilArray, filaments: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Closed square current loops modelling one coil centred on the origin.

    Each turn's trace is split across its width into ``filaments`` parallel
    filaments (midpoint rule), each carrying ``1 / filaments`` of the current.
    A two-layer coil repeats the loops ``layer_spacing`` below, with weights
    times its ``layer_sense`` (loops of the top layer first).

    Parameters
    ----------
    coil : CoilArray
        Coil geometry.
    filaments : int
        Filaments per turn (>= 1).

    Returns
    -------
    vertices : ndarray, shape (L, 5, 3)
        Counter-clockwise closed loops (first vertex repeated), m.
    weights : ndarray, shape (L,)
        Fraction of the coil current each loop carries, signed by its layer's sense.
    """
    filaments = _checks.positive_int(filaments, "filaments per turn")
    offsets = ((np.arange(filaments) + 0.5) / filaments - 0.5) * coil.trace_width
    halves = (coil.turn_half_sides[:, None] + offsets[None, :]).ravel()
    unit = np.array([[1, -1], [1, 1], [-1, 1], [-1, -1], [1, -1]], dtype=float)
    verts = np.zeros((halves.size, 5, 3))
    verts[:, :, :2] = halves[:, None, None] * unit[None]
    weights = np.full(halves.size, 1.0 / filaments)
    if coil.layers == 1:
        return verts, weights
    layered = np.concatenate([verts] * coil.layers)
    layered[:, :, 2] = -np.repeat(coil.layer_depths, halves.size)[:, None]
    return layered, np.concatenate([weights * s for s in coil.layer_weights])


def coil_dipole_moment(coil: CoilArray, filaments: int = 3) -> float:
    """Magnetic moment of one coil per ampere, A m^2/A (sum of its loop areas, signed by layer sense)."""
    verts, w = coil_loops(coil, filaments)
    side = 2 * verts[:, 0, 0]
    return float(np.sum(w * side**2))


def coil_field(coil: CoilArray, observers, *, filaments: int = 3) -> np.ndarray:
    """B-field of one coil per ampere (magpylib), T/A.

    Parameters
    ----------
    coil : CoilArray
        Coil geometry; the coil is centred on the origin in the plane z = 0.
    observers : array_like, shape (N, 3)
        Observer positions, m.
    filaments : int
        Filaments per turn.

    Returns
    -------
    ndarray, shape (N, 3)
    """
    import magpylib as magpy

    obs = np.asarray(observers, dtype=float).reshape(-1, 3)
    verts, w = coil_loops(coil, filaments)
    coll = magpy.Collection([magpy.current.Polyline(current=float(wi), vertices=v) for v, wi in zip(verts, w)])
    return np.asarray(magpy.getB(coll, obs)).reshape(-1, 3)


def side_wall_quadrature(robot: Robot, n_phi: int = 48, n_z: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quadrature nodes on the magnet's side wall, relative to its centre.

    Uniform in angle (spectrally accurate for a periodic integrand) and
    Gauss-Legendre through the thickness.

    Returns
    -------
    rho : ndarray, shape (Q, 3)
        Node offsets from the magnet centre, m.
    phi_hat : ndarray, shape (Q, 3)
        Azimuthal unit vector at each node.
    weights : ndarray, shape (Q,)
        Area weights, m^2 (they sum to the side-wall area).
    """
    R, t = robot.magnet.radius, robot.magnet.thickness
    phi = (np.arange(n_phi) + 0.5) * (2 * np.pi / n_phi)
    xg, wg = np.polynomial.legendre.leggauss(n_z)
    z = xg * t / 2
    P, Z = np.meshgrid(phi, z, indexing="ij")
    rho = np.stack([R * np.cos(P), R * np.sin(P), Z], axis=-1).reshape(-1, 3)
    phi_hat = np.stack([-np.sin(P), np.cos(P), np.zeros_like(P)], axis=-1).reshape(-1, 3)
    weights = (np.full(n_phi, R * 2 * np.pi / n_phi)[:, None] * (wg * t / 2)[None, :]).ravel()
    return rho, phi_hat, weights


def wall_force_torque(B: np.ndarray, rho: np.ndarray, phi_hat: np.ndarray, weights: np.ndarray, volume: float):
    """Force and torque per unit moment from ``B`` on the side-wall nodes.

    Parameters
    ----------
    B : ndarray, shape (P, Q, 3)
        Field at the Q nodes of P magnet positions, T (or T/A).
    rho, phi_hat, weights : ndarray
        From :func:`side_wall_quadrature`.
    volume : float
        Magnet volume, m^3.

    Returns
    -------
    F : ndarray, shape (P, 3)
        Force per unit moment, N/(A m^2).
    tau : ndarray, shape (P, 3)
        Torque about the magnet's centre per unit moment, N m/(A m^2).
    """
    dF = np.cross(phi_hat[None], B) * (weights / volume)[None, :, None]
    return dF.sum(axis=1), np.cross(rho[None], dF).sum(axis=1)


def direct_force_torque(
    coil: CoilArray, robot: Robot, xy, *, filaments: int = 3, n_phi: int = 48, n_z: int = 4
) -> tuple[np.ndarray, np.ndarray]:
    """Force and torque on the magnet per ampere and per unit moment, straight from magpylib.

    Parameters
    ----------
    coil, robot : CoilArray, Robot
        Geometry; the magnet's centre is at height ``robot.height``.
    xy : array_like, shape (P, 2)
        Magnet centre relative to the coil centre, m.

    Returns
    -------
    F, tau : ndarray, shape (P, 3)
        N/(A * A m^2) and N m/(A * A m^2).
    """
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    rho, phi_hat, w = side_wall_quadrature(robot, n_phi, n_z)
    centres = np.column_stack([xy, np.full(len(xy), robot.height)])
    obs = centres[:, None, :] + rho[None]
    B = coil_field(coil, obs.reshape(-1, 3), filaments=filaments).reshape(len(xy), -1, 3)
    return wall_force_torque(B, rho, phi_hat, w, robot.magnet.volume)


def dipole_force_torque(moment_c: float, xyz) -> tuple[np.ndarray, np.ndarray]:
    """Force and torque per unit moment on a point dipole ``+z`` from a dipole coil ``moment_c * z``.

    Parameters
    ----------
    moment_c : float
        Coil moment per ampere, A m^2/A, at the origin along +z.
    xyz : array_like, shape (P, 3)
        Dipole positions, m.

    Returns
    -------
    F, tau : ndarray, shape (P, 3)
        ``grad B_z`` and ``z_hat x B`` of the coil dipole at ``xyz``.
    """
    xyz = np.asarray(xyz, dtype=float).reshape(-1, 3)
    x, y, z = xyz.T
    r2 = np.sum(xyz**2, axis=1)
    r5, r7 = r2**2.5, r2**3.5
    k = mu_0 * moment_c / (4 * np.pi)
    F = k * np.stack([3 * x / r5 - 15 * z**2 * x / r7, 3 * y / r5 - 15 * z**2 * y / r7, 9 * z / r5 - 15 * z**3 / r7],
                     axis=1)
    Bx, By = k * 3 * x * z / r5, k * 3 * y * z / r5
    tau = np.stack([-By, Bx, np.zeros_like(x)], axis=1)
    return F, tau


def getft_force_torque(coil: CoilArray, robot: Robot, xy, *, filaments: int = 3, meshing=(40, 10, 6)):
    """Reference: magpylib ``getFT`` on a meshed cylinder, per ampere and per unit moment.

    Parameters
    ----------
    xy : array_like, shape (P, 2)
        Magnet centre relative to the coil centre, m.
    meshing : tuple
        ``(n_phi, n_r, n_h)`` divisions of the cylinder (magpylib 6).

    Returns
    -------
    F, tau : ndarray, shape (P, 3)
    """
    import magpylib as magpy

    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    verts, w = coil_loops(coil, filaments)
    coll = magpy.Collection([magpy.current.Polyline(current=float(wi), vertices=v) for v, wi in zip(verts, w)])
    mag = robot.magnet
    path = np.column_stack([xy, np.full(len(xy), robot.height)])
    cyl = magpy.magnet.Cylinder(
        dimension=(mag.diameter, mag.thickness), magnetization=(0.0, 0.0, mag.magnetization), position=path
    )
    F, T = magpy.getFT(coll, cyl, meshing=meshing, eps=1e-5 * mag.diameter, squeeze=False)
    F = np.asarray(F).reshape(len(xy), 3) / mag.moment
    T = np.asarray(T).reshape(len(xy), 3) / mag.moment
    return F, T
