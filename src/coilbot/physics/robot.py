"""The robot: a disc magnet resting on glass in silicone oil.

The magnet is magnetised through its thickness, by default with north up
(moment along +z, :attr:`Robot.polarity` = +1, as in the paper), so a coil
whose current circulates counter-clockwise seen from above (positive current
in coilbot's convention) attracts it toward its centre; a south-up robot
(polarity -1) is repelled by the same current.  Its centre sits
``gap + thickness / 2`` above the copper plane ``z = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.constants import g as G_ACC
from scipy.constants import mu_0

from coilbot import _checks
from coilbot.errors import BadInput

#: Density of sintered NdFeB, kg/m^3.
NDFEB_DENSITY = 7500.0

#: Density of silicone oil (PDMS), kg/m^3.
SILICONE_OIL_DENSITY = 970.0

#: Default gap between the copper and the magnet's bottom face, m.  An
#: estimate, not a measurement: solder mask (~0.03 mm) + a #1.5 coverslip
#: (0.17 mm) + adhesive/oil film (~0.2 mm).  Forces change ~3x between a
#: magnet centre 0.5 mm and 1.2 mm above the copper, so this is the one
#: parameter to calibrate against the hardware first.
DEFAULT_GAP = 0.4e-3


@dataclass(frozen=True)
class DiscMagnet:
    """A uniformly, axially magnetised disc magnet.

    Parameters
    ----------
    diameter, thickness : float
        Dimensions, m.
    remanence : float
        Remanent polarisation ``Br = mu0 * M``, T.
    density : float
        Mass density, kg/m^3.
    grade : str
        Label only.
    """

    diameter: float
    thickness: float
    remanence: float
    density: float = NDFEB_DENSITY
    grade: str = ""

    def __post_init__(self) -> None:
        _checks.fields(self, ("diameter", "thickness", "remanence", "density"), _checks.positive_float, "magnet")

    @property
    def radius(self) -> float:
        """Radius, m."""
        return self.diameter / 2

    @property
    def volume(self) -> float:
        """Volume, m^3."""
        return np.pi * self.radius**2 * self.thickness

    @property
    def magnetization(self) -> float:
        """Magnetisation ``M = Br / mu0``, A/m."""
        return self.remanence / mu_0

    @property
    def moment(self) -> float:
        """Dipole moment ``M * V``, A m^2."""
        return self.magnetization * self.volume


#: The robots of the paper's experiments: 3.125 mm x 0.79 mm N52 discs
#: (Br 1.43-1.48 T for N52; 1.45 T taken).
N52_DISC = DiscMagnet(diameter=3.125e-3, thickness=0.79e-3, remanence=1.45, grade="N52")

#: The 3.125 mm x 0.5 mm N50 disc the paper also mentions (Br 1.40-1.45 T).
N50_THIN_DISC = DiscMagnet(diameter=3.125e-3, thickness=0.5e-3, remanence=1.42, grade="N50")

MAGNET_PRESETS: dict[str, DiscMagnet] = {"n52": N52_DISC, "n50-thin": N50_THIN_DISC}

#: Remanence ``Br`` (T) of each grade of sintered NdFeB: the middle of the range that
#: manufacturers' datasheets give (e.g. N35 1.17-1.21 T, N52 1.43-1.48 T; the presets above
#: use the N50 and N52 entries).  The grade number is the maximum energy product in MGOe.
GRADE_REMANENCE: dict[str, float] = {
    "N35": 1.19, "N38": 1.23, "N40": 1.27, "N42": 1.30, "N45": 1.35, "N48": 1.39, "N50": 1.42, "N52": 1.45,
}


def grade_remanence(grade: str) -> float:
    """Remanence (T) of an NdFeB grade (``"N52"``, case and spaces ignored) from :data:`GRADE_REMANENCE`."""
    key = str(grade).strip().upper().replace(" ", "")
    if key not in GRADE_REMANENCE:
        raise BadInput(f"magnet grade must be one of {', '.join(GRADE_REMANENCE)}, got {grade!r}; "
                       "or give the remanence in tesla")
    return GRADE_REMANENCE[key]


#: Orientations of the magnet on the glass and their polarity (sign of the moment along +z).
ORIENTATIONS: dict[str, int] = {"north-up": 1, "south-up": -1}


@dataclass(frozen=True)
class Robot:
    """A disc magnet lying flat on the glass above the coil array, north up.

    Parameters
    ----------
    magnet : DiscMagnet
        The magnet.
    gap : float
        Copper plane to the magnet's bottom face, m (see :data:`DEFAULT_GAP`).
    fluid_density : float
        Density of the surrounding oil, kg/m^3 (buoyancy).
    polarity : int
        +1: north pole up (the paper's robots); -1: south pole up, every
        coil force and torque on it reversed.
    """

    magnet: DiscMagnet = N52_DISC
    gap: float = DEFAULT_GAP
    fluid_density: float = SILICONE_OIL_DENSITY
    polarity: int = 1

    def __post_init__(self) -> None:
        _checks.positive_float(self.gap, "magnet gap above the copper", unit="m")
        _checks.in_range(self.fluid_density, "fluid density", 0.0, self.magnet.density, hi_open=True,
                         unit="kg/m^3, below the magnet's")
        _checks.choice(self.polarity, "robot polarity", tuple(ORIENTATIONS.values()),
                       fix="+1 north up, -1 south up")

    @property
    def height(self) -> float:
        """Height of the magnet's centre above the copper, m."""
        return self.gap + self.magnet.thickness / 2

    @property
    def moment(self) -> float:
        """Nominal dipole moment, A m^2 (its magnitude: the sign is :attr:`polarity`)."""
        return self.magnet.moment

    @property
    def orientation(self) -> str:
        """``"north-up"`` or ``"south-up"``."""
        return {v: k for k, v in ORIENTATIONS.items()}[self.polarity]

    @property
    def weight(self) -> float:
        """Weight in the oil (gravity minus buoyancy), N."""
        return (self.magnet.density - self.fluid_density) * self.magnet.volume * G_ACC

    @property
    def restoring_torque(self) -> float:
        """Largest gravity torque resisting a tilt about the bottom rim, ``weight * radius``, N m."""
        return self.weight * self.magnet.radius

    @classmethod
    def preset(cls, name: str, **kwargs) -> "Robot":
        """Robot with a magnet from :data:`MAGNET_PRESETS` (``"n52"``, ``"n50-thin"``)."""
        try:
            magnet = MAGNET_PRESETS[name]
        except KeyError:
            raise BadInput(f"unknown magnet preset {name!r}; expected one of {', '.join(MAGNET_PRESETS)}") from None
        return cls(magnet=magnet, **kwargs)
