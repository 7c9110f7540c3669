"""The exception types every coilbot module raises.

The CLI turns any :class:`CoilbotError` into one line on stderr and exit
status 2.  Messages say what was expected, what was received, and the fix.
"""


class CoilbotError(Exception):
    """Base class of every error coilbot raises on purpose."""


class BadInput(CoilbotError, ValueError):
    """User input (arguments, files, configurations) that cannot be used."""


class HardwareError(CoilbotError, RuntimeError):
    """The coil electronics, serial link or camera misbehaved or refused."""
