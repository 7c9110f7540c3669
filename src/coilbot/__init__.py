"""coilbot: steer magnetic microrobots across a planar coil array.

From the magnetic physics of one coil, through the decision problem it
induces, to dynamic programming, reinforcement learning and the coil
electronics.  See the README for the architecture.

Importing coilbot registers its Gymnasium environments
(:mod:`coilbot.registration`), so ``import coilbot`` (or
``gymnasium.register_envs(coilbot)``) is enough for
``gymnasium.make("coilbot/Waypoint-v0")``.  It imports neither Gymnasium
nor any heavy library itself.
"""

from coilbot.errors import BadInput, CoilbotError, HardwareError
from coilbot.registration import register_on_import as _register_on_import

__version__ = "0.1.0"

_register_on_import()

__all__ = ["BadInput", "CoilbotError", "HardwareError", "__version__"]
