"""Force between two disc magnets lying flat on the glass side by side.

Two identical axially magnetised discs (diameter ``D``, thickness ``t``)
lie flat with their centres at the same height, ``d`` apart in the plane.
Each carries a polarity ``s = +1`` (north up) or ``-1`` (flipped, south up).

**Symmetry (exact, and checked numerically in the tests).**  The pair is
symmetric under the mirror ``z -> -z`` through the plane of the two centres
(magnetisation is an axial vector, so ``M_z`` is unchanged by that mirror).
A polar force then has ``F_z = 0`` and an axial torque has
``tau_x = tau_y = 0``.  The mirror ``y -> -y`` through both axes reverses
``M_z`` of both magnets; force and torque are bilinear in the two
magnetisations, so they are unchanged by that reversal, which gives
``F_y = 0`` and ``tau_z = 0``.  (``tau_z = 0`` also follows from each disc
being a body of revolution about its own axis.)  So the whole interaction
is one radial force

    F_on_b = s_a s_b f(d) (r_b - r_a) / d,        f > 0: like poles repel,

with no lift and no tipping torque about either centre, and
``F_on_a = -F_on_b``.  Magpylib's meshed ``getFT`` gives ``|F_y|, |F_z|``
below 1e-11 of ``F_x`` and torques below 1e-11 ``F_x D`` (rounding).

No torque on a flat disc is not stability: the field of a like-poled
neighbour at a robot points against its moment (volume average -0.21 mT at
15 mm, -47 mT at contact, N52), so flat is a balance that a tilt ``theta``
upsets with a torque ``m |B_z| theta``; gravity about the rim,
``W a = 0.61 uN m``, wins only for tilts below 0.4 rad at 15 mm and 2 mrad
at contact.  The simulator keeps the magnets flat and does not model this.

**Size.**  Far apart the discs are point dipoles,

    f_dip(d) = 3 mu0 m_a m_b / (4 pi d^4)

(side-by-side parallel moments; ``m = M V``).  Near contact the flat discs'
facing rims make the force larger: ``f / f_dip`` is 4.04 for the N52 disc
and 6.1 for the thin N50 disc at contact (``d = D``), 1.10 at ``d = 3 D``
and 1.005 at 40 mm.  At 15 mm two N52 robots repel with 0.30 mN, three
quarters of one robot's weight in the oil; touching, with 0.62 N.

**Tabulation.**  ``f`` is computed with magpylib like the coil table: the
field of magnet ``a`` (``magpylib.magnet.Cylinder``, analytic) on the
equivalent surface current of magnet ``b``'s side wall
(:func:`coilbot.physics.fields.side_wall_quadrature`).  The table holds
the shape function ``q(d) = f(d) / f_dip(d)`` (independent of the
remanence) on nodes uniform in ``u = sqrt(d / D - 1)`` from contact to the
join ``d_join`` (16 diameters, 50 mm for these discs); ``u`` spreads the
nodes toward contact, where ``q`` has a ``(d - D) log(d - D)`` term from the
touching rims.  A cubic spline in ``u`` interpolates.  Beyond the join the
dipole formula with its first correction (the octupole, ``q - 1 ∝ d^-2``)
takes over, scaled to be continuous:

    q(d) = 1 + (q(d_join) - 1) (d_join / d)^2        for d > d_join.

The octupole coefficient has a closed form: a uniformly magnetised
cylinder of radius ``a`` has the axial octupole ``q3 = m (t^2 - 3 a^2) / 4``
(its end-face charges), and the dipole-octupole energy of the pair gives

    f / f_dip - 1 = (5 / 4) (3 a^2 - t^2) / d^2 + O(d^-4),

8.38 mm^2 / d^2 for the N52 disc; the tabulated join agrees within 0.4 %
(tests/physics/test_pairs.py).

Closer than contact (only a trial point of the integrator can be: the
simulator keeps robots apart) the contact value is used.

Tables are small (129 numbers) and cached like the coil table: the
package's shipped ``coilbot/data`` first, then ``$COILBOT_CACHE``, else
built (a few seconds) and written there atomically.  They depend only on the
magnet's shape, not on the gap above the copper (the copper does not enter).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numba import njit
from scipy.constants import mu_0
from scipy.interpolate import CubicSpline

from coilbot.errors import BadInput
from coilbot.files import write_npz
from coilbot.physics import fields
from coilbot.physics.robot import N52_DISC, DiscMagnet, Robot
from coilbot.physics.table import cached_table, geometry_hash

#: Bump when the table's content changes for the same parameters.
PAIR_TABLE_VERSION = 1

#: ``mu0 / (4 pi)`` times 3: ``f_dip = DIPOLE_PAIR * m_a * m_b / d^4``, T m / A.
DIPOLE_PAIR = 3 * mu_0 / (4 * np.pi)


@dataclass(frozen=True)
class PairSpec:
    """How finely a pair table is computed.

    Parameters
    ----------
    nodes : int
        Tabulated separations, uniform in ``u = sqrt(d / D - 1)``.
    join : float
        Separation where the dipole tail takes over, in diameters.
    n_phi, n_z : int
        Side-wall quadrature nodes around and through the magnet (1024 x 16
        converges the contact force to 1e-4).
    """

    nodes: int = 129
    join: float = 16.0
    n_phi: int = 1024
    n_z: int = 16

    def __post_init__(self) -> None:
        if not (isinstance(self.nodes, (int, np.integer)) and self.nodes >= 8):
            raise BadInput(f"a pair table needs at least 8 nodes, got {self.nodes!r}")
        if not self.join > 2:
            raise BadInput(f"the dipole tail must join beyond 2 diameters, got {self.join!r}")
        if not (self.n_phi >= 8 and self.n_z >= 1):
            raise BadInput(f"side-wall quadrature needs n_phi >= 8 and n_z >= 1, got {self.n_phi!r}, {self.n_z!r}")


def dipole_pair_force(moment_a, moment_b, d) -> np.ndarray:
    """Radial force between two side-by-side point dipoles along z, N (> 0: repulsive).

    Parameters
    ----------
    moment_a, moment_b : array_like
        Signed moments along +z, A m^2 (broadcast with ``d``).
    d : array_like
        Centre-to-centre distance in the plane perpendicular to the moments, m.

    Returns
    -------
    ndarray
        ``3 mu0 m_a m_b / (4 pi d^4)``, the broadcast shape.
    """
    d = np.asarray(d, dtype=float)
    return DIPOLE_PAIR * np.asarray(moment_a, dtype=float) * np.asarray(moment_b, dtype=float) / d**4


def _cylinder(magnet: DiscMagnet, polarity: float, position):
    import magpylib as magpy

    return magpy.magnet.Cylinder(
        dimension=(magnet.diameter, magnet.thickness),
        magnetization=(0.0, 0.0, polarity * magnet.magnetization),
        position=position,
    )


def _separations(magnet: DiscMagnet, d) -> np.ndarray:
    d = np.atleast_1d(np.asarray(d, dtype=float))
    if d.ndim != 1 or np.any(d < magnet.diameter * (1 - 1e-12)):
        raise BadInput(
            f"separations must be a 1-D array at or beyond contact ({magnet.diameter} m), got min {d.min()!r} m"
        )
    return d


def direct_pair_force_torque(
    magnet: DiscMagnet, d, *, polarity: int = 1, n_phi: int = 1024, n_z: int = 16
) -> tuple[np.ndarray, np.ndarray]:
    """Force and torque on magnet ``b`` at ``(d, 0, 0)`` from magnet ``a`` at the origin (magpylib).

    Magnet ``a`` is north up; ``b`` has ``polarity``.  The field of ``a``
    (an analytic ``Cylinder``) acts on ``b``'s side-wall surface current.

    Parameters
    ----------
    magnet : DiscMagnet
        Both magnets.
    d : array_like, shape (P,)
        Centre-to-centre distances, m, at least the diameter.
    polarity : int
        +1 (like poles) or -1 (``b`` flipped).

    Returns
    -------
    F : ndarray, shape (P, 3)
        Force on ``b``, N.
    tau : ndarray, shape (P, 3)
        Torque on ``b`` about its centre, N m.
    """
    d = _separations(magnet, d)
    rho, phi_hat, w = fields.side_wall_quadrature(Robot(magnet=magnet), n_phi, n_z)
    centres = np.column_stack([d, np.zeros((len(d), 2))])
    obs = (centres[:, None, :] + rho[None]).reshape(-1, 3)
    B = np.asarray(_cylinder(magnet, 1.0, (0.0, 0.0, 0.0)).getB(obs)).reshape(len(d), -1, 3)
    F, tau = fields.wall_force_torque(B, rho, phi_hat, w, magnet.volume)
    scale = polarity * magnet.moment
    return F * scale, tau * scale


def getft_pair_force_torque(magnet: DiscMagnet, d, *, polarity: int = 1, meshing=20000):
    """Reference: magpylib ``getFT`` of magnet ``a`` on a meshed magnet ``b`` at ``(d, 0, 0)``.

    Parameters
    ----------
    d : array_like, shape (P,)
        Centre-to-centre distances, m.
    meshing : int or tuple
        Cells of ``b`` (magpylib 6: a count, or ``(n_phi, n_r, n_h)``).
        Near contact the mesh converges slowly: 20,000 cells are within
        0.1 % of the converged surface-current value at contact.

    Returns
    -------
    F, tau : ndarray, shape (P, 3)
        Force on ``b`` (N) and torque about its centre (N m).
    """
    import magpylib as magpy

    d = _separations(magnet, d)
    target = _cylinder(magnet, polarity, np.column_stack([d, np.zeros((len(d), 2))]))
    F, T = magpy.getFT(_cylinder(magnet, 1.0, (0.0, 0.0, 0.0)), target, meshing=meshing,
                       eps=1e-5 * magnet.diameter, squeeze=False)
    return np.asarray(F).reshape(len(d), 3), np.asarray(T).reshape(len(d), 3)


@njit(cache=True, inline="always")
def pair_ratio_scalar(d, diameter, u_step, coef, tail):  # pragma: no cover - compiled
    """``q(d) = f / f_dip`` at one distance ``d`` (m); see :class:`PairTable`."""
    x = d / diameter
    if x <= 1.0:
        u = 0.0
    else:
        u = np.sqrt(x - 1.0)
    n = coef.shape[0]
    k = int(u / u_step)
    if k >= n:
        # beyond the join: dipole with its octupole correction, continuous
        x_join = 1.0 + (n * u_step) ** 2
        return 1.0 + tail * (x_join / x) ** 2
    t = u - k * u_step
    return ((coef[k, 0] * t + coef[k, 1]) * t + coef[k, 2]) * t + coef[k, 3]


@njit(cache=True)
def _ratio_many(d, diameter, u_step, coef, tail):  # pragma: no cover - compiled
    out = np.empty(d.size)
    for i in range(d.size):
        out[i] = pair_ratio_scalar(d[i], diameter, u_step, coef, tail)
    return out


@dataclass(frozen=True, eq=False)
class PairTable:
    """The tabulated shape function ``q(d) = f(d) / f_dip(d)`` of one magnet shape.

    Build one with :func:`pair_table`.

    Parameters
    ----------
    diameter : float
        Magnet diameter ``D``: the contact distance, m.
    ratio : ndarray, shape (S,)
        ``q`` at ``u_k = k * u_step``, ``u = sqrt(d / D - 1)``, contact first.
    u_step : float
        Node spacing in ``u``.
    key : str
        Geometry hash.
    """

    diameter: float
    ratio: np.ndarray
    u_step: float
    key: str = ""
    coef: np.ndarray = field(init=False, repr=False)
    tail: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        u = np.arange(len(self.ratio)) * self.u_step
        spline = CubicSpline(u, self.ratio, bc_type="not-a-knot")
        object.__setattr__(self, "coef", np.ascontiguousarray(spline.c.T))
        object.__setattr__(self, "tail", float(self.ratio[-1] - 1.0))

    @property
    def join(self) -> float:
        """Separation beyond which the dipole tail is used, m."""
        return self.diameter * (1.0 + (self.u_step * (len(self.ratio) - 1)) ** 2)

    def shape_ratio(self, d) -> np.ndarray:
        """``q(d) = f(d) / f_dip(d)`` at centre distances ``d`` (any shape), m."""
        d = np.asarray(d, dtype=float)
        flat = np.ascontiguousarray(d.reshape(-1))
        return _ratio_many(flat, self.diameter, self.u_step, self.coef, self.tail).reshape(d.shape)

    def force(self, d, moment_a, moment_b) -> np.ndarray:
        """Radial force between two discs, N (> 0: repulsive).

        Parameters
        ----------
        d : array_like
            Centre distance, m (contact value below the diameter).
        moment_a, moment_b : array_like
            Signed moments (polarity times magnitude), A m^2; broadcast with ``d``.

        Returns
        -------
        ndarray
            ``q(d) * 3 mu0 m_a m_b / (4 pi max(d, D)^4)``.
        """
        d = np.asarray(d, dtype=float)
        return self.shape_ratio(d) * dipole_pair_force(moment_a, moment_b, np.maximum(d, self.diameter))


def pair_forces(table: PairTable, pos, moment) -> np.ndarray:
    """Total magnet-magnet force on every robot from all the others (vectorised NumPy).

    Parameters
    ----------
    table : PairTable
        The robots' magnet shape.
    pos : array_like, shape (..., K, 2)
        Robot centres, m.
    moment : array_like, shape (..., K) or (K,)
        Signed moments, A m^2 (a flipped robot's is negative).

    Returns
    -------
    ndarray, shape (..., K, 2)
        In-plane force on each robot, N (the vertical force and the torques are zero).
    """
    pos = np.asarray(pos, dtype=float)
    m = np.broadcast_to(np.asarray(moment, dtype=float), pos.shape[:-1])
    rel = pos[..., :, None, :] - pos[..., None, :, :]  # r_i - r_j
    d = np.linalg.norm(rel, axis=-1)
    K = pos.shape[-2]
    off = ~np.eye(K, dtype=bool)
    f = np.where(off, table.force(np.where(off, d, table.diameter), m[..., :, None], m[..., None, :]), 0.0)
    unit = np.divide(rel, d[..., None], out=np.zeros_like(rel), where=(d[..., None] > 0))
    return np.sum(f[..., None] * unit, axis=-2)


def pair_key(magnet: DiscMagnet, spec: PairSpec) -> str:
    """Hash of everything a pair table depends on (16 hex digits)."""
    geom = {
        "version": PAIR_TABLE_VERSION,
        "magnet": [magnet.diameter, magnet.thickness],
        "spec": [spec.nodes, spec.join, spec.n_phi, spec.n_z],
    }
    return geometry_hash(geom)


def build_pair_table(magnet: DiscMagnet, spec: PairSpec = PairSpec()) -> PairTable:
    """Compute a pair table with magpylib (no cache)."""
    u_step = np.sqrt(spec.join - 1.0) / (spec.nodes - 1)
    d = magnet.diameter * (1.0 + (np.arange(spec.nodes) * u_step) ** 2)
    F, _ = direct_pair_force_torque(magnet, d, n_phi=spec.n_phi, n_z=spec.n_z)
    ratio = F[:, 0] / dipole_pair_force(magnet.moment, magnet.moment, d)
    return PairTable(diameter=magnet.diameter, ratio=ratio, u_step=float(u_step), key=pair_key(magnet, spec))


def save_pair_table(table: PairTable, path: str | os.PathLike) -> Path:
    """Write a pair table as ``.npz`` atomically."""
    return write_npz(path, ratio=table.ratio, diameter=np.float64(table.diameter),
                     u_step=np.float64(table.u_step), key=np.str_(table.key))


def _load(path: Path, key: str) -> PairTable:
    with np.load(path, allow_pickle=False) as z:
        return PairTable(diameter=float(z["diameter"]), ratio=z["ratio"].astype(float), u_step=float(z["u_step"]),
                         key=key)


_MEMO: dict[str, PairTable] = {}


def pair_table(magnet: DiscMagnet = N52_DISC, spec: PairSpec = PairSpec(), *, cache: bool = True) -> PairTable:
    """The pair table of a magnet shape: from memory, the shipped data, the disk cache, or built and cached."""
    key = pair_key(magnet, spec)
    return cached_table(f"pair_table_{key}.npz", key, _MEMO, _load, lambda: build_pair_table(magnet, spec),
                        save_pair_table, cache=cache)
