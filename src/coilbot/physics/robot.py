"""The robot: a disc magnet resting on glass in silicone oil.

The magnet is magnetised through its thickness with north up (moment along
+z), so a coil whose current circulates counter-clockwise seen from above
(positive current in coilbot's convention) attracts it toward its centre.
Its centre sits ``gap + thickness / 2`` above the copper plane ``z = 0``.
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
        for name in ("diameter", "thickness", "remanence", "density"):
            _checks.positive_float(getattr(self, name), f"magnet {name}")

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
    """

    magnet: DiscMagnet = N52_DISC
    gap: float = DEFAULT_GAP
    fluid_density: float = SILICONE_OIL_DENSITY

    def __post_init__(self) -> None:
        _checks.positive_float(self.gap, "magnet gap above the copper", unit="m")
        _checks.in_range(self.fluid_density, "fluid density", 0.0, self.magnet.density, hi_open=True,
                         unit="kg/m^3, below the magnet's")

    @property
    def height(self) -> float:
        """Height of the magnet's centre above the copper, m."""
        return self.gap + self.magnet.thickness / 2

    @property
    def moment(self) -> float:
        """Nominal dipole moment, A m^2."""
        return self.magnet.moment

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
