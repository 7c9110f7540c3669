"""A counter-based random stream shared by the readable and the compiled learners.

The pure-Python reference learners and the numba kernels must consume the
same random numbers in the same order, so that the same seed gives the same
Q table bit for bit.  Both draw from this stream: draw ``k`` of a stream with
key ``key`` is ``splitmix64(key + (k + 1) * GOLDEN)`` turned into a double in
[0, 1) from its top 53 bits.  Being counter-based, a stream needs no state
beyond its counter, every seed has its own stream, and seeds run side by
side on any number of cores give the same results.

splitmix64 is Steele, Lea & Flood's generator (the one ``java.util.SplittableRandom``
and NumPy's ``SeedSequence`` relatives use to seed others); it passes BigCrush,
which is ample for tabular learning.
"""

from __future__ import annotations

import numpy as np

from coilbot import _checks

MASK64 = (1 << 64) - 1
GOLDEN = 0x9E3779B97F4A7C15
MIX1 = 0xBF58476D1CE4E5B9
MIX2 = 0x94D049BB133111EB
#: 2**-53: maps a 53-bit integer to a double in [0, 1) exactly.
INV_2_53 = 1.0 / 9007199254740992.0


def mix64(z: int) -> int:
    """splitmix64's output function on a Python int, modulo 2**64."""
    z &= MASK64
    z = ((z ^ (z >> 30)) * MIX1) & MASK64
    z = ((z ^ (z >> 27)) * MIX2) & MASK64
    return z ^ (z >> 31)


def stream_key(seed) -> int:
    """Key of the stream of ``seed`` (an int >= 0 or a ``numpy.random.Generator``).

    A Generator gives one 63-bit integer, which then serves as the seed.
    """
    if isinstance(seed, np.random.Generator):
        seed = int(seed.integers(0, 2**63))
    if not (_checks.is_integer(seed) and seed >= 0):
        _checks.fail("seed", "a non-negative integer or a numpy Generator", seed)
    return mix64((int(seed) + GOLDEN) & MASK64)


def uniform_at(key: int, k: int) -> float:
    """Draw number ``k`` (0-based) of the stream with ``key``: a double in [0, 1)."""
    return (mix64((key + (k + 1) * GOLDEN) & MASK64) >> 11) * INV_2_53


class CounterStream:
    """The readable face of the stream: ``uniform()`` returns the next draw.

    Parameters
    ----------
    key : int
        Stream key from :func:`stream_key`.
    """

    __slots__ = ("key", "count")

    def __init__(self, key: int) -> None:
        self.key = int(key)
        self.count = 0

    def uniform(self) -> float:
        """Next double in [0, 1)."""
        u = uniform_at(self.key, self.count)
        self.count += 1
        return u

    def below(self, n: int) -> int:
        """An integer uniform in ``0..n-1`` from one draw (``floor(u * n)``)."""
        return int(self.uniform() * n)
