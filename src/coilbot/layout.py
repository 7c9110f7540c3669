"""Board geometry: the half-pitch waypoint lattice and its numbering.

An n×n coil array with pitch ``p`` has a (2n+1)×(2n+1) lattice of points
``(r, c)``, ``r`` growing downwards (image rows) and ``c`` to the right.
Coil centres have ``r`` and ``c`` both odd, coil corners both even, edge
midpoints mixed parity.  Coil ``(i, j)``, 1-based from the top-left, is
centred at lattice point ``(2i-1, 2j-1)``.

The paper's waypoint states are the centres and corners (``r ≡ c mod 2``),
numbered 1.. row by row over ``r`` and left to right within a row.  For
n = 11 there are 265 of them, row 0 holding states 1..12 and row 1 states
13..23.

Board coordinates (metres) put the origin at the board's centre, ``x`` to
the right (growing ``c``), ``y`` up (decreasing ``r``, "north") and ``z`` up
out of the board, a right-handed frame::

    x = (c - n) * p / 2        y = (n - r) * p / 2

Action order is fixed here once; other modules look actions up by name.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from coilbot import _checks, limits
from coilbot.errors import BadInput

#: Default coil pitch of the paper's PCB, metres.
PITCH = 5.04e-3

#: Lattice step (dr, dc) of every named move.  North is up (r decreases).
STEPS: dict[str, tuple[int, int]] = {
    "N": (-1, 0),
    "NE": (-1, 1),
    "E": (0, 1),
    "SE": (1, 1),
    "S": (1, 0),
    "SW": (1, -1),
    "W": (0, -1),
    "NW": (-1, -1),
    "STAY": (0, 0),
}

#: Actions of the waypoint MDP: one diagonal lattice step, or stay.
WAYPOINT_ACTIONS: tuple[str, ...] = ("NE", "SE", "SW", "NW", "STAY")

#: Actions of the whole-lattice MDP (pixels, DQN): 8 compass steps, or stay.
LATTICE_ACTIONS: tuple[str, ...] = ("N", "NE", "E", "SE", "S", "SW", "W", "NW", "STAY")


@dataclass(frozen=True)
class Lattice:
    """The half-pitch lattice of an ``n``×``n`` coil board.

    Parameters
    ----------
    n : int
        Coils per side (11 for the paper's PCB).
    pitch : float
        Coil pitch in metres.
    """

    n: int
    pitch: float = PITCH

    def __post_init__(self) -> None:
        limits.board_size(self.n, "board size (coils per side)")
        _checks.positive_float(self.pitch, "coil pitch", unit="m")

    @property
    def size(self) -> int:
        """Lattice points per side, ``2n + 1``."""
        return 2 * self.n + 1

    @property
    def n_points(self) -> int:
        """Number of lattice points, ``(2n + 1)**2``."""
        return self.size**2

    # -- kinds of points ---------------------------------------------------

    def contains(self, r: int, c: int) -> bool:
        """Whether ``(r, c)`` lies on the lattice."""
        return 0 <= r < self.size and 0 <= c < self.size

    @staticmethod
    def is_centre(r: int, c: int) -> bool:
        """Whether ``(r, c)`` is a coil centre (both odd)."""
        return r % 2 == 1 and c % 2 == 1

    @staticmethod
    def is_corner(r: int, c: int) -> bool:
        """Whether ``(r, c)`` is a coil corner (both even)."""
        return r % 2 == 0 and c % 2 == 0

    @staticmethod
    def is_waypoint(r: int, c: int) -> bool:
        """Whether ``(r, c)`` is a waypoint (a centre or a corner)."""
        return (r - c) % 2 == 0

    def coil_centre(self, i: int, j: int) -> tuple[int, int]:
        """Lattice point of the centre of coil ``(i, j)`` (1-based)."""
        if not (1 <= i <= self.n and 1 <= j <= self.n):
            raise BadInput(f"coil (i, j) must have 1 <= i, j <= {self.n}, got ({i}, {j})")
        return 2 * i - 1, 2 * j - 1

    # -- paper numbering of waypoints --------------------------------------

    @cached_property
    def waypoints(self) -> np.ndarray:
        """Waypoint lattice points in paper order, shape (W, 2) int, rows (r, c)."""
        pts = [(r, c) for r in range(self.size) for c in range(self.size) if (r - c) % 2 == 0]
        out = np.array(pts, dtype=np.int64)
        out.setflags(write=False)
        return out

    @property
    def n_waypoints(self) -> int:
        """Number of waypoint states, ``(n + 1)**2 + n**2``."""
        return (self.n + 1) ** 2 + self.n**2

    @cached_property
    def _waypoint_index(self) -> np.ndarray:
        # (size, size) table: 0-based waypoint index, -1 for edge midpoints.
        table = np.full((self.size, self.size), -1, dtype=np.int64)
        table[self.waypoints[:, 0], self.waypoints[:, 1]] = np.arange(len(self.waypoints))
        table.setflags(write=False)
        return table

    def waypoint_number(self, r: int, c: int) -> int:
        """Paper state number (1-based) of waypoint ``(r, c)``."""
        if not self.contains(r, c):
            raise BadInput(f"lattice point ({r}, {c}) is off the {self.size}x{self.size} lattice")
        k = int(self._waypoint_index[r, c])
        if k < 0:
            raise BadInput(f"lattice point ({r}, {c}) is an edge midpoint, not a waypoint (centre or corner)")
        return k + 1

    def waypoint_point(self, number: int) -> tuple[int, int]:
        """Lattice point ``(r, c)`` of paper state ``number`` (1-based)."""
        _checks.integer(number, "waypoint state", minimum=1, maximum=self.n_waypoints,
                        fix=f"paper state numbers of a {self.n}x{self.n} board")
        r, c = self.waypoints[int(number) - 1]
        return int(r), int(c)

    # -- whole-lattice indexing --------------------------------------------

    def point_index(self, r: int, c: int) -> int:
        """Row-major index ``r * size + c`` of a lattice point."""
        if not self.contains(r, c):
            raise BadInput(f"lattice point ({r}, {c}) is off the {self.size}x{self.size} lattice")
        return r * self.size + c

    def index_point(self, k: int) -> tuple[int, int]:
        """Lattice point of row-major index ``k``."""
        _checks.integer(k, "lattice index", minimum=0, maximum=self.n_points - 1)
        return divmod(int(k), self.size)

    # -- coordinates ---------------------------------------------------------

    def position(self, r, c) -> np.ndarray:
        """Board coordinates (metres) of lattice points.

        Parameters
        ----------
        r, c : array_like, shape (...)
            Lattice rows and columns (may be fractional).

        Returns
        -------
        ndarray, shape (..., 2)
            ``(x, y)`` in metres, origin at the board centre, y up.
        """
        r = np.asarray(r, dtype=float)
        c = np.asarray(c, dtype=float)
        half = self.pitch / 2
        return np.stack([(c - self.n) * half, (self.n - r) * half], axis=-1)

    def lattice_coords(self, xy) -> np.ndarray:
        """Fractional lattice ``(r, c)`` of board positions.

        Parameters
        ----------
        xy : array_like, shape (..., 2)
            Positions in metres.

        Returns
        -------
        ndarray, shape (..., 2)
            Fractional ``(r, c)``; round to get the nearest lattice point.
        """
        xy = np.asarray(xy, dtype=float)
        half = self.pitch / 2
        return np.stack([self.n - xy[..., 1] / half, xy[..., 0] / half + self.n], axis=-1)

    def nearest_waypoint(self, xy) -> tuple[int, int]:
        """Nearest waypoint (centre or corner) to one position (metres)."""
        rc = self.lattice_coords(xy)
        # Waypoints form a lattice rotated 45 degrees: candidates are the
        # nearest points of both parities; pick the closer one.
        best, best_d = None, np.inf
        for r in (np.floor(rc[0]), np.ceil(rc[0])):
            for c in (np.floor(rc[1]), np.ceil(rc[1])):
                r_i = int(np.clip(r, 0, self.size - 1))
                c_i = int(np.clip(c, 0, self.size - 1))
                if not self.is_waypoint(r_i, c_i):
                    continue
                d = (rc[0] - r_i) ** 2 + (rc[1] - c_i) ** 2
                if d < best_d:
                    best, best_d = (r_i, c_i), d
        return best

    def parse_point(self, spec, what: str = "point") -> tuple[int, int]:
        """A lattice point given as ``"r,c"`` or ``(r, c)``, checked to lie on this lattice.

        Parameters
        ----------
        spec : str or sequence of two ints
            ``"r,c"`` (as on a command line) or ``(r, c)``.
        what : str
            What the point is (``"goal"``, ``"start"``), for the error message.

        Returns
        -------
        (int, int)
        """
        try:
            r, c = (int(x) for x in spec.split(",")) if isinstance(spec, str) else spec
        except (TypeError, ValueError):
            raise BadInput(f"{what} must be a lattice point 'r,c' or (r, c), got {spec!r}") from None
        if not (_checks.is_integer(r) and _checks.is_integer(c)):  # (1.5, 2) is no point: refused, not truncated
            raise BadInput(f"{what} must be a lattice point 'r,c' or (r, c) of integers, got {spec!r}")
        r, c = int(r), int(c)
        if not self.contains(r, c):
            raise BadInput(f"{what} ({r}, {c}) is off the {self.size}x{self.size} lattice")
        return r, c

    def step(self, r: int, c: int, action: str) -> tuple[int, int]:
        """Lattice point reached from ``(r, c)`` by a named move (may be off the board)."""
        try:
            dr, dc = STEPS[action]
        except KeyError:
            raise BadInput(f"unknown move {action!r}; expected one of {', '.join(STEPS)}") from None
        return r + dr, c + dc


# -- coil array geometry (appended for the physics layer) --------------------


@dataclass(frozen=True)
class CoilArray:
    """An ``n``×``n`` array of identical square planar spiral coils.

    Each coil is modelled as ``turns`` concentric square turns of a trace
    ``trace_width`` wide, ``trace_width + trace_gap`` apart, the outermost
    turn's outer edge on the coil's square of side ``coil_size``.  The
    copper lies in the plane ``z = 0``.  Coil ``(i, j)`` (1-based from the
    top-left) is centred at lattice point ``(2i-1, 2j-1)``; board
    coordinates are those of :class:`Lattice`.

    Parameters
    ----------
    n : int
        Coils per side.
    pitch : float
        Centre-to-centre coil spacing, m.
    coil_size : float
        Outer side of one coil, m (equal to the pitch on the paper's PCB).
    turns : int
        Number of turns.
    trace_width, trace_gap : float
        Copper trace width and the gap between neighbouring turns, m.
    max_current : float
        Largest current a coil driver delivers, A.
    """

    n: int
    pitch: float = PITCH
    coil_size: float = 5.04e-3
    turns: int = 5
    trace_width: float = 0.36e-3
    trace_gap: float = 0.10e-3
    max_current: float = 1.0

    def __post_init__(self) -> None:
        Lattice(self.n, self.pitch)  # validates n and pitch
        _checks.positive_int(self.turns, "coil turns")
        _checks.positive_float(self.coil_size, "coil_size", unit="m")
        _checks.positive_float(self.trace_width, "trace_width", unit="m")
        _checks.non_negative_float(self.trace_gap, "trace_gap", unit="m")
        _checks.positive_float(self.max_current, "max_current", unit="A")
        if self.coil_size > self.pitch * (1 + 1e-9):
            raise BadInput(f"coil_size {self.coil_size!r} m exceeds the pitch {self.pitch!r} m: coils would overlap")
        if self.turn_half_sides[-1] <= self.trace_width / 2:
            raise BadInput(
                f"{self.turns} turns of {self.trace_width} m trace at {self.trace_width + self.trace_gap} m pitch "
                f"do not fit a {self.coil_size} m coil; use fewer turns or a narrower trace"
            )

    @property
    def lattice(self) -> Lattice:
        """The waypoint lattice of this board."""
        return Lattice(self.n, self.pitch)

    @property
    def n_coils(self) -> int:
        """Number of coils, ``n**2``."""
        return self.n * self.n

    @property
    def turn_half_sides(self) -> np.ndarray:
        """Half side of each turn's trace centre line, outermost first, shape (turns,), m."""
        outer = self.coil_size / 2 - self.trace_width / 2
        return outer - np.arange(self.turns) * (self.trace_width + self.trace_gap)

    def has_coil(self, i: int, j: int) -> bool:
        """Whether coil ``(i, j)`` (1-based) lies on the board: ``1 <= i, j <= n``."""
        return 1 <= i <= self.n and 1 <= j <= self.n

    def coil_index(self, i: int, j: int) -> int:
        """Flat index ``(i-1)*n + (j-1)`` of coil ``(i, j)`` (1-based)."""
        if not self.has_coil(i, j):
            raise BadInput(f"coil (i, j) must have 1 <= i, j <= {self.n}, got ({i}, {j})")
        return (i - 1) * self.n + (j - 1)

    def coil_xy(self, i, j) -> np.ndarray:
        """Board coordinates of the centres of coils ``(i, j)`` (1-based), lattice ``(2i-1, 2j-1)``.

        Parameters
        ----------
        i, j : array_like of int, shape (...)
            Coil rows and columns, each in ``1..n``.

        Returns
        -------
        ndarray, shape (..., 2)
            ``(x, y)`` in metres.
        """
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        if np.any((i < 1) | (i > self.n) | (j < 1) | (j > self.n)):
            raise BadInput(f"coil (i, j) must have 1 <= i, j <= {self.n}, got i = {i.tolist()}, j = {j.tolist()}")
        return self.lattice.position(2 * i - 1, 2 * j - 1)

    @cached_property
    def coil_centres(self) -> np.ndarray:
        """Board coordinates of every coil centre, shape (n*n, 2), m, in flat-index order."""
        i, j = np.divmod(np.arange(self.n_coils), self.n)
        out = self.coil_xy(i + 1, j + 1)
        out.setflags(write=False)
        return out
