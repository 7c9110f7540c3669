"""Board geometry: the half-pitch waypoint lattice and its numbering.

A board of ``rows`` × ``cols`` coils with pitch ``p`` has a
``(2 rows + 1) × (2 cols + 1)`` lattice of points ``(r, c)``, ``r`` growing
downwards (image rows) and ``c`` to the right.  Coil centres have ``r`` and
``c`` both odd, coil corners both even, edge midpoints mixed parity.  Coil
``(i, j)``, 1-based from the top-left (``1 <= i <= rows``, ``1 <= j <= cols``),
is centred at lattice point ``(2i-1, 2j-1)``.  The paper's PCB is square,
``rows = cols = n = 11``; square boards are built as ``Lattice(n)``.

The paper's waypoint states are the centres and corners (``r ≡ c mod 2``),
numbered 1.. row by row over ``r`` and left to right within a row.  For
n = 11 there are 265 of them, row 0 holding states 1..12 and row 1 states
13..23; a board of ``rows`` × ``cols`` coils has
``(rows + 1)(cols + 1) + rows cols`` of them, row 0 holding ``cols + 1``.

Board coordinates (metres) put the origin at the board's centre, ``x`` to
the right (growing ``c``), ``y`` up (decreasing ``r``, "north") and ``z`` up
out of the board, a right-handed frame::

    x = (c - cols) * p / 2        y = (rows - r) * p / 2

``n`` (coils per side) is a convenience of square boards: on a rectangular
board :attr:`Lattice.n` and :attr:`Lattice.size` raise :class:`BadInput`
naming ``rows`` and ``cols``, so code written for square boards fails
loudly there instead of silently using one side for both.

Action order is fixed here once; other modules look actions up by name.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from coilbot import _checks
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


def _square_only(rows: int, cols: int, what: str) -> int:
    """``rows`` when the board is square; else BadInput: ``what`` is defined only for square boards."""
    if rows != cols:
        raise BadInput(f"{what} is defined for square boards only, this board is {rows}x{cols} (rows x cols); "
                       "use .rows and .cols")
    return rows


def _board_dims(rows, cols) -> tuple[int, int]:
    """``(rows, cols)`` checked; ``cols=None`` means a square board of ``rows`` coils per side."""
    if cols is None:
        n = _checks.positive_int(rows, "board size (coils per side)")
        return n, n
    rows = _checks.positive_int(rows, "board rows (coils per column)")
    cols = _checks.positive_int(cols, "board columns (coils per row)",
                                fix="the pitch is a keyword argument: write Lattice(n, pitch=p)"
                                if _checks.is_number(cols) and not _checks.is_integer(cols) else "")
    return rows, cols


@dataclass(frozen=True)
class Lattice:
    """The half-pitch lattice of a board of ``rows`` × ``cols`` coils.

    Parameters
    ----------
    rows : int
        Coils per column (11 for the paper's PCB).  ``Lattice(n)`` is the
        square board of ``n`` coils per side.
    cols : int, optional
        Coils per row (default ``rows``: a square board).
    pitch : float
        Coil pitch in metres (keyword only).
    """

    rows: int
    cols: int | None = None
    pitch: float = field(default=PITCH, kw_only=True)

    def __post_init__(self) -> None:
        rows, cols = _board_dims(self.rows, self.cols)
        object.__setattr__(self, "rows", rows)
        object.__setattr__(self, "cols", cols)
        object.__setattr__(self, "pitch", _checks.positive_float(self.pitch, "coil pitch", unit="m"))

    @property
    def n(self) -> int:
        """Coils per side of a square board (BadInput on a rectangular one: use :attr:`rows`, :attr:`cols`)."""
        return _square_only(self.rows, self.cols, "n (coils per side)")

    @property
    def dims(self) -> str:
        """``"rows x cols"`` as messages and names print it, e.g. ``"11x11"``, ``"8x12"``."""
        return f"{self.rows}x{self.cols}"

    @property
    def shape(self) -> tuple[int, int]:
        """Lattice points per column and per row, ``(2 rows + 1, 2 cols + 1)``."""
        return 2 * self.rows + 1, 2 * self.cols + 1

    @property
    def size(self) -> int:
        """Lattice points per side of a square board, ``2n + 1`` (BadInput on a rectangular one: use :attr:`shape`)."""
        return 2 * self.n + 1

    @property
    def n_points(self) -> int:
        """Number of lattice points, ``(2 rows + 1)(2 cols + 1)``."""
        h, w = self.shape
        return h * w

    @property
    def half_extent(self) -> np.ndarray:
        """Half the coil array's width and height, ``(cols p / 2, rows p / 2)``, shape (2,), m."""
        return np.array([self.cols * self.pitch / 2, self.rows * self.pitch / 2])

    def _off(self, r, c) -> str:
        h, w = self.shape
        return f"lattice point ({r}, {c}) is off the {h}x{w} lattice"

    # -- kinds of points ---------------------------------------------------

    def contains(self, r: int, c: int) -> bool:
        """Whether ``(r, c)`` lies on the lattice."""
        h, w = self.shape
        return 0 <= r < h and 0 <= c < w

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
        if not (1 <= i <= self.rows and 1 <= j <= self.cols):
            raise BadInput(f"coil (i, j) must have {_coil_range(self.rows, self.cols)}, got ({i}, {j})")
        return 2 * i - 1, 2 * j - 1

    # -- paper numbering of waypoints --------------------------------------

    @cached_property
    def waypoints(self) -> np.ndarray:
        """Waypoint lattice points in paper order, shape (W, 2) int, rows (r, c)."""
        h, w = self.shape
        pts = [(r, c) for r in range(h) for c in range(w) if (r - c) % 2 == 0]
        out = np.array(pts, dtype=np.int64)
        out.setflags(write=False)
        return out

    @property
    def n_waypoints(self) -> int:
        """Number of waypoint states, ``(rows + 1)(cols + 1) + rows cols`` (``(n + 1)**2 + n**2`` when square)."""
        return (self.rows + 1) * (self.cols + 1) + self.rows * self.cols

    @cached_property
    def _waypoint_index(self) -> np.ndarray:
        # (size, size) table: 0-based waypoint index, -1 for edge midpoints.
        table = np.full(self.shape, -1, dtype=np.int64)
        table[self.waypoints[:, 0], self.waypoints[:, 1]] = np.arange(len(self.waypoints))
        table.setflags(write=False)
        return table

    def waypoint_number(self, r: int, c: int) -> int:
        """Paper state number (1-based) of waypoint ``(r, c)``."""
        if not self.contains(r, c):
            raise BadInput(self._off(r, c))
        k = int(self._waypoint_index[r, c])
        if k < 0:
            raise BadInput(f"lattice point ({r}, {c}) is an edge midpoint, not a waypoint (centre or corner)")
        return k + 1

    def waypoint_point(self, number: int) -> tuple[int, int]:
        """Lattice point ``(r, c)`` of paper state ``number`` (1-based)."""
        _checks.integer(number, "waypoint state", minimum=1, maximum=self.n_waypoints,
                        fix=f"paper state numbers of a {self.dims} board")
        r, c = self.waypoints[int(number) - 1]
        return int(r), int(c)

    # -- whole-lattice indexing --------------------------------------------

    def point_index(self, r: int, c: int) -> int:
        """Row-major index ``r * (2 cols + 1) + c`` of a lattice point."""
        if not self.contains(r, c):
            raise BadInput(self._off(r, c))
        return r * self.shape[1] + c

    def index_point(self, k: int) -> tuple[int, int]:
        """Lattice point of row-major index ``k``."""
        _checks.integer(k, "lattice index", minimum=0, maximum=self.n_points - 1)
        return divmod(int(k), self.shape[1])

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
        return np.stack([(c - self.cols) * half, (self.rows - r) * half], axis=-1)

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
        return np.stack([self.rows - xy[..., 1] / half, xy[..., 0] / half + self.cols], axis=-1)

    def nearest_waypoint(self, xy) -> tuple[int, int]:
        """Nearest waypoint (centre or corner) to one position (metres)."""
        rc = self.lattice_coords(xy)
        # Waypoints form a lattice rotated 45 degrees: candidates are the
        # nearest points of both parities; pick the closer one.
        best, best_d = None, np.inf
        h, w = self.shape
        for r in (np.floor(rc[0]), np.ceil(rc[0])):
            for c in (np.floor(rc[1]), np.ceil(rc[1])):
                r_i = int(np.clip(r, 0, h - 1))
                c_i = int(np.clip(c, 0, w - 1))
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
            h, w = self.shape
            raise BadInput(f"{what} ({r}, {c}) is off the {h}x{w} lattice")
        return r, c

    def step(self, r: int, c: int, action: str) -> tuple[int, int]:
        """Lattice point reached from ``(r, c)`` by a named move (may be off the board)."""
        try:
            dr, dc = STEPS[action]
        except KeyError:
            raise BadInput(f"unknown move {action!r}; expected one of {', '.join(STEPS)}") from None
        return r + dr, c + dc


def _coil_range(rows: int, cols: int) -> str:
    """The valid coil indices in words, for messages."""
    return f"1 <= i, j <= {rows}" if rows == cols else f"1 <= i <= {rows} and 1 <= j <= {cols}"


# -- coil array geometry (appended for the physics layer) --------------------

#: Layer orders a coil's second copper layer may have (:attr:`CoilArray.layer_sense`).
LAYER_SENSES = (1, -1)


@dataclass(frozen=True)
class CoilArray:
    """A ``rows`` × ``cols`` array of identical square planar spiral coils.

    Each coil is modelled as ``turns`` concentric square turns of a trace
    ``trace_width`` wide, ``trace_width + trace_gap`` apart, the outermost
    turn's outer edge on the coil's square of side ``coil_size``.  The
    (top) copper lies in the plane ``z = 0``.  Coil ``(i, j)`` (1-based from
    the top-left) is centred at lattice point ``(2i-1, 2j-1)``; board
    coordinates are those of :class:`Lattice`.

    **Two layers.**  With ``layers = 2`` the spiral continues on a second
    copper layer ``layer_spacing`` below the first (the board thickness
    between the two copper faces), through a via at the coil's centre, in
    series: the same current, the same ``turns`` square turns at the same
    half sides.  ``layer_sense = +1`` (the usual series coil) has the second
    layer's current circulate the same way as the first's seen from above,
    so the fields add; ``-1`` has it circulate the other way (fields
    subtract).  Every other parameter is per layer.

    Parameters
    ----------
    rows : int
        Coils per column.  ``CoilArray(n)`` is the square board of ``n``
        coils per side.
    cols : int, optional
        Coils per row (default ``rows``).
    pitch : float
        Centre-to-centre coil spacing, m.  This and every parameter below
        are keyword only.
    coil_size : float
        Outer side of one coil, m (equal to the pitch on the paper's PCB).
    turns : int
        Number of turns per layer.
    trace_width, trace_gap : float
        Copper trace width and the gap between neighbouring turns, m.
    max_current : float
        Largest current a coil driver delivers, A.
    layers : int
        Copper layers per coil: 1 or 2.
    layer_spacing : float
        Copper-to-copper distance of the two layers, m (used when ``layers = 2``).
    layer_sense : int
        +1 or -1: the second layer's circulation relative to the first's.
    """

    rows: int
    cols: int | None = None
    pitch: float = field(default=PITCH, kw_only=True)
    coil_size: float = field(default=5.04e-3, kw_only=True)
    turns: int = field(default=5, kw_only=True)
    trace_width: float = field(default=0.36e-3, kw_only=True)
    trace_gap: float = field(default=0.10e-3, kw_only=True)
    max_current: float = field(default=1.0, kw_only=True)
    layers: int = field(default=1, kw_only=True)
    layer_spacing: float = field(default=1.6e-3, kw_only=True)
    layer_sense: int = field(default=1, kw_only=True)

    def __post_init__(self) -> None:
        lat = Lattice(self.rows, self.cols, pitch=self.pitch)  # validates the size and pitch
        object.__setattr__(self, "rows", lat.rows)
        object.__setattr__(self, "cols", lat.cols)
        _checks.positive_int(self.turns, "coil turns")
        _checks.positive_float(self.coil_size, "coil_size", unit="m")
        _checks.positive_float(self.trace_width, "trace_width", unit="m")
        _checks.non_negative_float(self.trace_gap, "trace_gap", unit="m")
        _checks.positive_float(self.max_current, "max_current", unit="A")
        _checks.integer(self.layers, "coil layers", minimum=1, maximum=2,
                        fix="one copper layer, or two in series (inner layers of thicker boards are not modelled)")
        _checks.positive_float(self.layer_spacing, "layer_spacing", unit="m")
        _checks.choice(self.layer_sense, "layer_sense", LAYER_SENSES,
                       fix="+1: the second layer circulates as the first (fields add), -1: the other way")
        if self.coil_size > self.pitch * (1 + 1e-9):
            raise BadInput(f"coil_size {self.coil_size!r} m exceeds the pitch {self.pitch!r} m: coils would overlap")
        if self.turn_half_sides[-1] <= self.trace_width / 2:
            raise BadInput(
                f"{self.turns} turns of {self.trace_width} m trace at {self.trace_width + self.trace_gap} m pitch "
                f"do not fit a {self.coil_size} m coil; use fewer turns or a narrower trace"
            )

    @property
    def n(self) -> int:
        """Coils per side of a square board (BadInput on a rectangular one: use :attr:`rows`, :attr:`cols`)."""
        return _square_only(self.rows, self.cols, "n (coils per side)")

    @property
    def lattice(self) -> Lattice:
        """The waypoint lattice of this board."""
        return Lattice(self.rows, self.cols, pitch=self.pitch)

    @property
    def n_coils(self) -> int:
        """Number of coils, ``rows * cols``."""
        return self.rows * self.cols

    @property
    def half_extent(self) -> np.ndarray:
        """Half the coil array's width and height, ``(cols p / 2, rows p / 2)``, shape (2,), m."""
        return self.lattice.half_extent

    @property
    def layer_depths(self) -> np.ndarray:
        """Depth of each copper layer below the top copper, shape (layers,), m (0 for the top)."""
        return np.arange(self.layers) * self.layer_spacing

    @property
    def layer_weights(self) -> np.ndarray:
        """Circulation of each layer relative to the top one, shape (layers,): 1, then ``layer_sense``."""
        return np.array([1.0, float(self.layer_sense)][: self.layers])

    @property
    def turn_half_sides(self) -> np.ndarray:
        """Half side of each turn's trace centre line, outermost first, shape (turns,), m."""
        outer = self.coil_size / 2 - self.trace_width / 2
        return outer - np.arange(self.turns) * (self.trace_width + self.trace_gap)

    def has_coil(self, i: int, j: int) -> bool:
        """Whether coil ``(i, j)`` (1-based) lies on the board: ``1 <= i <= rows``, ``1 <= j <= cols``."""
        return 1 <= i <= self.rows and 1 <= j <= self.cols

    def coil_index(self, i: int, j: int) -> int:
        """Flat row-major index ``(i-1)*cols + (j-1)`` of coil ``(i, j)`` (1-based)."""
        if not self.has_coil(i, j):
            raise BadInput(f"coil (i, j) must have {_coil_range(self.rows, self.cols)}, got ({i}, {j})")
        return (i - 1) * self.cols + (j - 1)

    def coil_xy(self, i, j) -> np.ndarray:
        """Board coordinates of the centres of coils ``(i, j)`` (1-based), lattice ``(2i-1, 2j-1)``.

        Parameters
        ----------
        i, j : array_like of int, shape (...)
            Coil rows in ``1..rows`` and columns in ``1..cols``.

        Returns
        -------
        ndarray, shape (..., 2)
            ``(x, y)`` in metres.
        """
        i = np.asarray(i, dtype=np.int64)
        j = np.asarray(j, dtype=np.int64)
        if np.any((i < 1) | (i > self.rows) | (j < 1) | (j > self.cols)):
            raise BadInput(f"coil (i, j) must have {_coil_range(self.rows, self.cols)}, "
                           f"got i = {i.tolist()}, j = {j.tolist()}")
        return self.lattice.position(2 * i - 1, 2 * j - 1)

    @cached_property
    def coil_centres(self) -> np.ndarray:
        """Board coordinates of every coil centre, shape (rows*cols, 2), m, in flat-index order."""
        i, j = np.divmod(np.arange(self.n_coils), self.cols)
        out = self.coil_xy(i + 1, j + 1)
        out.setflags(write=False)
        return out


def as_lattice(board) -> Lattice:
    """The :class:`Lattice` of a board given as coils per side (a square board), a Lattice or a CoilArray."""
    if isinstance(board, Lattice):
        return board
    if isinstance(board, CoilArray):
        return board.lattice
    return Lattice(board)  # checks that it is a number of coils per side
