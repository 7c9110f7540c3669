"""coilbot: steer magnetic microrobots across a planar coil array.

From the magnetic physics of one coil, through the decision problem it
induces, to dynamic programming, reinforcement learning and the coil
electronics.  See the README for the architecture.
"""

from coilbot.errors import BadInput, CoilbotError, HardwareError

__version__ = "0.1.0"

__all__ = ["BadInput", "CoilbotError", "HardwareError", "__version__"]
