"""Board maps: which chip drives which coil.

A control unit (paper, section II) drives 16 coils: a PCA9685 sets each
coil's current magnitude by PWM into a DRV8838, an SX1509 pin sets its
direction (the DRV8838 PHASE input).  The Arduino reaches the units over
I2C.  The SX1509 has only four addresses (0x3E, 0x3F, 0x70, 0x71), so a
bus segment holds at most four units; eight units sit behind a TCA9548A
multiplexer, four per channel.

Two address facts constrain a map and are checked here:

- A PCA9685 answers the LED All-Call address 0x70 after power-on until the
  firmware clears MODE1.ALLCALL, so no PCA9685 may use 0x70 (and the
  firmware initialises every PCA9685 before it touches an SX1509).
- Devices behind the mux share the wire with the root bus while their
  channel is selected, so the mux address and every root-bus address must
  differ from every address on every channel, and addresses are unique
  within a channel.

Maps are TOML (read with the standard library's ``tomllib``)::

    name = "coilbot 8x8"
    n = 8                       # coils per side; or rows = 8 and cols = 12
    full_scale_current = 1.0    # A through a coil at duty 4095
    max_coil_current = 1.0      # A, at most DRIVER_RATED_CURRENT
    max_total_current = 60.0    # A, at most SUPPLY_RATED_CURRENT
    [mux]                       # optional
    address = 0x74
    [[units]]
    id = 0
    mux_channel = 0             # only with [mux]
    pca9685 = 0x40
    sx1509 = 0x3E
    coils = [[1, 1], [1, 2]]    # (row, col), 1-based; entry k on PCA channel k
    sx_pins = [0, 1, ...]       # optional, default identity: PHASE of channel k

A board file (:mod:`coilbot.boardfile`) embeds the same format as its
``[map]`` table.  :func:`generated_board_map` lays out a map for any
``rows`` × ``cols`` board the way the shipped 11x11 map is laid out (coils
row by row, 16 a unit, four units a mux channel); it is what a virtual rig
uses when no map is given, never a real board's wiring.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from pathlib import Path

from coilbot import _checks
from coilbot.config import check_keys
from coilbot.errors import BadInput
from coilbot.files import read_text
from coilbot.hardware.protocol import CHANNELS_PER_UNIT, MAX_DUTY, MAX_UNITS, NO_MUX

#: Per-coil current rating, A: "The motor driver [DRV8838] provides currents up to 1 A to
#: each coil" (paper, section II.B); the shipped maps' full scale and per-coil limit.
DRIVER_RATED_CURRENT = 1.0
#: Supply rating, A: "the external current supply can supply up to 60 A of current to the
#: system" (paper, section II.B).
SUPPLY_RATED_CURRENT = 60.0
#: What a map may not exceed, and the part that sets it.
_RATINGS = {"max_coil_current": (DRIVER_RATED_CURRENT, "per-coil rating of the DRV8838 drivers"),
            "max_total_current": (SUPPLY_RATED_CURRENT, "rating of the supply")}

SX1509_ADDRESSES = (0x3E, 0x3F, 0x70, 0x71)
TCA9548A_ADDRESSES = tuple(range(0x70, 0x78))
PCA9685_ALLCALL = 0x70


@dataclass(frozen=True)
class Unit:
    """One control unit: a PCA9685, an SX1509 and 16 DRV8838 drivers."""

    id: int
    pca9685: int
    sx1509: int
    coils: tuple[tuple[int, int], ...]
    sx_pins: tuple[int, ...] = tuple(range(CHANNELS_PER_UNIT))
    mux_channel: int | None = None


@dataclass(frozen=True)
class Coil:
    """Where one coil is wired."""

    row: int
    col: int
    unit: int
    channel: int
    sx_pin: int
    pca9685: int
    sx1509: int
    mux_channel: int | None


@dataclass(frozen=True)
class BoardMap:
    """A validated board map; see the module docstring for the TOML format.

    ``rows`` × ``cols`` coils (TOML ``n`` for a square board); :attr:`n`
    is the square board's coils per side.
    """

    name: str
    rows: int
    cols: int
    units: tuple[Unit, ...]
    mux_address: int | None = None
    full_scale_current: float = 1.0
    max_coil_current: float = 1.0
    max_total_current: float = 60.0

    def __post_init__(self) -> None:
        _validate(self)

    @property
    def n(self) -> int:
        """Coils per side of a square board (BadInput on a rectangular one: use :attr:`rows`, :attr:`cols`)."""
        if self.rows != self.cols:
            raise BadInput(f"board map {self.name!r} is {self.rows}x{self.cols} (rows x cols), not square; "
                           "use .rows and .cols")
        return self.rows

    @cached_property
    def coils(self) -> dict[tuple[int, int], Coil]:
        """Every coil by its 1-based ``(row, col)``."""
        out = {}
        for u in self.units:
            for ch, (row, col) in enumerate(u.coils):
                out[(row, col)] = Coil(row, col, u.id, ch, u.sx_pins[ch], u.pca9685, u.sx1509, u.mux_channel)
        return out

    def coil(self, row: int, col: int) -> Coil:
        """Wiring of coil ``(row, col)`` (1-based)."""
        try:
            return self.coils[(row, col)]
        except KeyError:
            raise BadInput(f"coil ({row}, {col}) is not on the {self.rows}x{self.cols} board {self.name!r}") from None

    def unit(self, uid: int) -> Unit:
        """The control unit with id ``uid``."""
        for u in self.units:
            if u.id == uid:
                return u
        raise BadInput(f"board {self.name!r} has no control unit {uid}; units are {[u.id for u in self.units]}")

    def duty(self, amps: float) -> int:
        """PWM duty counts (0..4095) that drive ``|amps|`` (A) through a coil, saturating at full scale."""
        return int(round(min(abs(amps) / self.full_scale_current, 1.0) * MAX_DUTY))

    @property
    def duty_limits(self) -> tuple[int, int]:
        """The current limits in duty counts, ``(per coil, summed over every coil)``, as the firmware enforces them.

        Rounded like :meth:`duty`, so a coil within ``max_coil_current`` is within the per-coil count.
        """
        return self.duty(self.max_coil_current), int(round(self.max_total_current / self.full_scale_current * MAX_DUTY))

    def config_fields(self, u: Unit) -> tuple[int, int, int, int, tuple[int, ...]]:
        """``(mux_address, mux_channel, pca9685, sx1509, sx_pins)`` as sent by CONFIG_UNIT."""
        if u.mux_channel is None:
            return NO_MUX, 0, u.pca9685, u.sx1509, u.sx_pins
        return self.mux_address, u.mux_channel, u.pca9685, u.sx1509, u.sx_pins


def _hex(a: int) -> str:
    return f"{a:#04x}"


def _validate(m: BoardMap) -> None:
    where = f"board map {m.name!r}"
    _checks.positive_int(m.rows, f"{where}: rows")
    _checks.positive_int(m.cols, f"{where}: cols")
    most = MAX_UNITS * CHANNELS_PER_UNIT
    if m.rows * m.cols > most:  # before anything loops over the rows x cols coils
        raise BadInput(f"{where}: a {m.rows}x{m.cols} board needs {m.rows * m.cols:,} coils, but the firmware drives "
                       f"at most {MAX_UNITS} units of {CHANNELS_PER_UNIT} coils ({most}); the largest square board "
                       f"is {int(most ** 0.5)}x{int(most ** 0.5)}")
    for key in ("full_scale_current", "max_coil_current", "max_total_current"):
        value = getattr(m, key)
        _checks.positive_float(value, f"{where}: {key}", unit="A")
        rating, part = _RATINGS.get(key, (math.inf, ""))
        if value > rating:
            raise BadInput(f"{where}: {key} = {value} A is over the {rating} A {part}; set it to at most {rating}")
    if not m.units:
        raise BadInput(f"{where}: no [[units]]; add one per control unit")
    if len(m.units) > MAX_UNITS:
        raise BadInput(f"{where}: the firmware drives at most {MAX_UNITS} units, the map has {len(m.units)}")
    if m.mux_address is not None and (m.mux_address not in TCA9548A_ADDRESSES or m.mux_address == PCA9685_ALLCALL):
        # 0x70 is also the PCA9685 All-Call address the firmware writes to while initialising.
        raise BadInput(f"{where}: TCA9548A address must be 0x71..0x77 (0x70 is the PCA9685 All-Call), got "
                       f"{m.mux_address!r}")
    ids = [u.id for u in m.units]
    if not all(_checks.is_integer(i) and 0 <= i < MAX_UNITS for i in ids) or len(set(ids)) != len(ids):
        raise BadInput(f"{where}: unit ids must be distinct integers 0..{MAX_UNITS - 1}, got {ids}")
    seen: dict[tuple[int, int], int] = {}
    segments: dict[int | None, list[tuple[int, str]]] = {}
    for u in m.units:
        uw = f"{where}, unit {u.id}"
        if u.mux_channel is not None:
            if m.mux_address is None:
                raise BadInput(f"{uw}: mux_channel given but the map has no [mux] section")
            _checks.integer(u.mux_channel, f"{uw}: mux_channel", minimum=0, maximum=7)
        if not isinstance(u.pca9685, int) or not 0x40 <= u.pca9685 <= 0x7F or u.pca9685 == PCA9685_ALLCALL:
            raise BadInput(f"{uw}: PCA9685 address must be 0x40..0x7F except the All-Call address 0x70, got "
                           f"{u.pca9685!r}")
        if u.sx1509 not in SX1509_ADDRESSES:
            raise BadInput(f"{uw}: SX1509 address must be one of 0x3E, 0x3F, 0x70, 0x71, got {u.sx1509!r}")
        if not all(_checks.is_integer(p) for p in u.sx_pins) or sorted(u.sx_pins) != list(range(CHANNELS_PER_UNIT)):
            raise BadInput(f"{uw}: sx_pins must list each SX1509 pin 0..15 once, got {list(u.sx_pins)}")
        if not 1 <= len(u.coils) <= CHANNELS_PER_UNIT:
            raise BadInput(f"{uw}: a unit drives 1..16 coils, got {len(u.coils)}")
        for ch, rc in enumerate(u.coils):
            if len(rc) != 2 or not (_checks.is_integer(rc[0]) and 1 <= rc[0] <= m.rows
                                    and _checks.is_integer(rc[1]) and 1 <= rc[1] <= m.cols):
                span = (f"1 <= row, col <= {m.rows}" if m.rows == m.cols
                        else f"1 <= row <= {m.rows} and 1 <= col <= {m.cols}")
                raise BadInput(f"{uw}, channel {ch}: coil must be [row, col] with {span}, got {list(rc)}")
            if rc in seen:
                raise BadInput(f"{uw}, channel {ch}: coil {tuple(rc)} is already wired to unit {seen[rc]}")
            seen[rc] = u.id
        segments.setdefault(u.mux_channel, []).extend([(u.pca9685, f"unit {u.id} PCA9685"),
                                                       (u.sx1509, f"unit {u.id} SX1509")])
    missing = [(r, c) for r in range(1, m.rows + 1) for c in range(1, m.cols + 1) if (r, c) not in seen]
    if missing:
        raise BadInput(f"{where}: {len(missing)} coils are not wired, first {missing[0]}; every coil needs a unit "
                       f"channel")
    root = segments.get(None, []) + ([(m.mux_address, "TCA9548A mux")] if m.mux_address is not None else [])
    # A channel's devices share the wire with the root bus while it is selected.
    checks = [("root bus", root)] + [(f"mux channel {ch}", devs + root)
                                     for ch, devs in segments.items() if ch is not None]
    for seg, on_wire in checks:
        addresses: dict[int, str] = {}
        for addr, name in on_wire:
            if addr in addresses:
                raise BadInput(f"{where}: I2C address {_hex(addr)} used twice on the {seg} ({addresses[addr]} and "
                               f"{name})")
            addresses[addr] = name


def _unit_from_toml(d: dict, where: str) -> Unit:
    try:
        return Unit(
            id=d["id"],
            pca9685=d["pca9685"],
            sx1509=d["sx1509"],
            coils=tuple(tuple(rc) for rc in d["coils"]),
            sx_pins=tuple(d.get("sx_pins", range(CHANNELS_PER_UNIT))),
            mux_channel=d.get("mux_channel"),
        )
    except KeyError as exc:
        raise BadInput(f"{where}: a [[units]] entry lacks the key {exc.args[0]!r} (needs id, pca9685, sx1509, "
                       f"coils)") from None
    except TypeError as exc:
        raise BadInput(f"{where}: malformed [[units]] entry ({exc})") from None


#: Keys of a board map's TOML.
MAP_KEYS = ("name", "n", "rows", "cols", "full_scale_current", "max_coil_current", "max_total_current", "mux", "units")


def _map_dims(d: dict, where: str) -> tuple[int, int]:
    # n = N (square), or rows = R and cols = C
    if "n" in d:
        if "rows" in d or "cols" in d:
            raise BadInput(f"{where}: give 'n' (a square board) or 'rows' and 'cols', not both")
        return d["n"], d["n"]
    if "rows" not in d or "cols" not in d:
        raise BadInput(f"{where}: needs 'n' (coils per side) or 'rows' and 'cols', and [[units]]")
    return d["rows"], d["cols"]


def board_map_from_dict(d: dict, *, source: str = "<dict>") -> BoardMap:
    """Build a validated :class:`BoardMap` from parsed TOML."""
    where = f"board map {source}"
    check_keys(d, MAP_KEYS, where=where, required=("units",))
    rows, cols = _map_dims(d, where)
    mux = d.get("mux")
    if mux is not None and (not isinstance(mux, dict) or "address" not in mux):
        raise BadInput(f"{where}: [mux] needs an 'address' (TCA9548A, 0x71..0x77)")
    units = d["units"]
    if not isinstance(units, list):
        raise BadInput(f"{where}: 'units' must be an array of tables [[units]]")
    return BoardMap(
        name=str(d.get("name", source)),
        rows=rows,
        cols=cols,
        units=tuple(_unit_from_toml(u, where) for u in units),
        mux_address=None if mux is None else mux["address"],
        full_scale_current=d.get("full_scale_current", 1.0),
        max_coil_current=d.get("max_coil_current", 1.0),
        max_total_current=d.get("max_total_current", 60.0),
    )


def load_board_map(path_or_name: str | Path) -> BoardMap:
    """Load a board map from a TOML file, or a shipped one by name (``"8x8"``, ``"11x11"``)."""
    p = Path(path_or_name)
    if p.suffix != ".toml":
        shipped = resources.files("coilbot").joinpath("data", "boards", f"{p.name}.toml")
        if not shipped.is_file():
            raise BadInput(f"no shipped board map {str(path_or_name)!r}; use '8x8', '11x11' or a .toml path")
        text, source = shipped.read_text(encoding="utf-8"), f"{p.name}.toml"
    else:
        text, source = read_text(p, "board map file"), str(p)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BadInput(f"board map {source} is not valid TOML: {exc}") from None
    return board_map_from_dict(data, source=source)


def default_board_map(n: int) -> BoardMap:
    """Shipped map for an ``n``×``n`` board (8 or 11)."""
    if n not in (8, 11):
        raise BadInput(f"shipped board maps exist for 8x8 and 11x11 boards, got n={n}; write a TOML map")
    return load_board_map(f"{n}x{n}")


def generated_board_map(rows: int, cols: int, *, max_coil_current: float = DRIVER_RATED_CURRENT,
                        max_total_current: float = SUPPLY_RATED_CURRENT, name: str | None = None) -> BoardMap:
    """A map for any board laid out as the shipped 11x11 one: for a virtual rig, not a real board's wiring.

    Coils row by row, 16 to a unit (PCA9685 0x40.., SX1509 0x3E, 0x3F, 0x70,
    0x71 in turn); more than four units sit behind a TCA9548A at 0x74, four
    units to a channel.  ``generated_board_map(11, 11)`` has the shipped
    11x11 map's units.

    Parameters
    ----------
    rows, cols : int
        Coils per column and per row.
    max_coil_current, max_total_current : float
        The map's current limits, A (at most the ratings).
    name : str, optional
        Default ``"generated RxC (U units)"``.
    """
    _checks.positive_int(rows, "board rows")
    _checks.positive_int(cols, "board columns")
    most = MAX_UNITS * CHANNELS_PER_UNIT
    if rows * cols > most:
        raise BadInput(f"a {rows}x{cols} board has {rows * cols} coils; the firmware drives at most {most} "
                       f"({MAX_UNITS} units of {CHANNELS_PER_UNIT})")
    coils = [(r, c) for r in range(1, rows + 1) for c in range(1, cols + 1)]
    chunks = [coils[k:k + CHANNELS_PER_UNIT] for k in range(0, len(coils), CHANNELS_PER_UNIT)]
    per_segment = len(SX1509_ADDRESSES)
    mux = len(chunks) > per_segment
    units = tuple(
        Unit(id=k, pca9685=0x40 + k % per_segment, sx1509=SX1509_ADDRESSES[k % per_segment], coils=tuple(chunk),
             mux_channel=k // per_segment if mux else None)
        for k, chunk in enumerate(chunks)
    )
    return BoardMap(name=name or f"generated {rows}x{cols} ({len(units)} units)", rows=rows, cols=cols, units=units,
                    mux_address=GENERATED_MUX_ADDRESS if mux else None, max_coil_current=max_coil_current,
                    max_total_current=max_total_current)


#: TCA9548A address of generated maps (A2 high), as the shipped 11x11 map: clear of the SX1509's 0x70/0x71.
GENERATED_MUX_ADDRESS = 0x74
