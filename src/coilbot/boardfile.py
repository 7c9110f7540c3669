"""Your own coil board from a file: geometry, magnet, oil, limits and wiring in one TOML file.

A board file holds what the paper's PCB fixes in code: the coil array
(``rows`` × ``cols``, pitch, turns, trace width and gap, one or two copper
layers), the magnet (a preset, or its diameter, thickness and grade or
remanence, and which pole is up), its gap to the copper, the drag (given, or
from the oil's viscosity), the current limits, and optionally the
electronics map.  :func:`load_board` reads it into a :class:`Board` of plain
objects — a :class:`~coilbot.layout.CoilArray`, a
:class:`~coilbot.physics.robot.Robot`, the drag, the limits and a
:class:`~coilbot.hardware.board_map.BoardMap` — and everything downstream
takes those objects, never the file.  ``coilbot board init`` writes the
paper's board (:func:`paper_board`, :func:`board_toml`); loading it gives
today's defaults, number for number.

The format (lengths in mm, as at every edge of coilbot; SI inside)::

    format = 1
    name = "my board"

    [coils]                     # rows and cols required, the rest default to the paper's PCB
    rows = 8                    # coils per column
    cols = 12                   # coils per row
    pitch_mm = 5.04             # centre-to-centre
    size_mm = 5.04              # outer side of one coil, at most the pitch
    turns = 5                   # square turns per layer
    trace_width_mm = 0.36
    trace_gap_mm = 0.10
    layers = 1                  # 1, or 2: the spiral continues on the bottom copper, in series
    layer_spacing_mm = 1.6      # layers = 2: copper to copper, the board thickness
    second_layer = "same"       # layers = 2: "same" circulation seen from above (fields add) or "opposite"

    [magnet]
    preset = "n52"              # n52 or n50-thin; or all of diameter_mm, thickness_mm and grade or remanence_T
    # diameter_mm = 3.125
    # thickness_mm = 0.79
    # grade = "N52"             # N35..N52 (coilbot.physics.robot.GRADE_REMANENCE), or remanence_T = 1.45
    # density_kg_m3 = 7500
    orientation = "north-up"    # or "south-up": every coil current of the patterns reversed
    gap_mm = 0.4                # copper to the magnet's bottom face

    [fluid]
    drag_N_s_per_m = 0.1        # or viscosity_Pa_s and film_um (coilbot.physics.simulator.oil_drag)
    density_kg_m3 = 970         # buoyancy

    [limits]
    max_coil_current_A = 1.0    # at most the drivers' 1 A rating
    max_total_current_A = 60.0  # at most the supply's 60 A rating
    pattern_current_A = 1.0     # full current of the actuation patterns (default max_coil_current_A)

    [map]                       # optional: the board-map format of coilbot.hardware.board_map,
    ...                         # its size and limits taken from [coils] and [limits] (or agreeing),
                                # or map = "11x11" / "wiring.toml" (relative to the board file)

Every field is checked with the shared checks of :mod:`coilbot._checks`;
an unknown key is refused by name.  Numbers are read as decimals and
converted to SI once, so ``pitch_mm = 5.04`` is exactly ``5.04e-3`` m.

Without a ``[map]`` a board has no wiring of its own: a virtual rig uses
:func:`~coilbot.hardware.board_map.generated_board_map` (:meth:`Board.virtual_map`),
and a real one needs a map.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass, field
from decimal import Decimal
from pathlib import Path

from coilbot import _checks
from coilbot.actuation import params_for
from coilbot.config import check_keys
from coilbot.errors import BadInput
from coilbot.hardware.board_map import (
    DRIVER_RATED_CURRENT,
    SUPPLY_RATED_CURRENT,
    BoardMap,
    board_map_from_dict,
    default_board_map,
    generated_board_map,
    load_board_map,
)
from coilbot.hardware.protocol import CHANNELS_PER_UNIT
from coilbot.layout import CoilArray, Lattice
from coilbot.physics.robot import (
    DEFAULT_GAP,
    GRADE_REMANENCE,
    MAGNET_PRESETS,
    NDFEB_DENSITY,
    ORIENTATIONS,
    SILICONE_OIL_DENSITY,
    DiscMagnet,
    Robot,
    grade_remanence,
)
from coilbot.physics.simulator import DEFAULT_DRAG, Simulator, oil_drag

#: Version of the board-file format this module reads and writes.
FORMAT = 1

#: Keys of each table (``""``: the top level).
KEYS: dict[str, tuple[str, ...]] = {
    "": ("format", "name", "coils", "magnet", "fluid", "limits", "map"),
    "coils": ("rows", "cols", "pitch_mm", "size_mm", "turns", "trace_width_mm", "trace_gap_mm", "layers",
              "layer_spacing_mm", "second_layer"),
    "magnet": ("preset", "diameter_mm", "thickness_mm", "grade", "remanence_T", "density_kg_m3", "orientation",
               "gap_mm"),
    "fluid": ("drag_N_s_per_m", "viscosity_Pa_s", "film_um", "density_kg_m3"),
    "limits": ("max_coil_current_A", "max_total_current_A", "pattern_current_A"),
}

#: ``second_layer`` words and the layer sense they mean.
SECOND_LAYER: dict[str, int] = {"same": 1, "opposite": -1}

_MM = Decimal("0.001")
_UM = Decimal("0.000001")


@dataclass(frozen=True)
class Board:
    """A coil board as plain objects: what a board file holds.

    Attributes
    ----------
    name : str
        What the board is.
    coils : CoilArray
        Layout and coil geometry; ``coils.max_current`` is the per-coil limit.
    robot : Robot
        Magnet, its gap to the copper, the oil's density and the magnet's orientation.
    drag : float
        Translational drag, N s/m.
    max_total_current : float
        Limit of the summed coil currents, A (enforced by the map's firmware;
        the simulator checks the per-coil limit only).
    pattern_current : float
        Full current of the actuation patterns, A (at most ``coils.max_current``).
    board_map : BoardMap or None
        The electronics, when the file gives them.
    viscosity, film : float or None
        Oil viscosity (Pa s) and film thickness (m) when the drag came from
        :func:`~coilbot.physics.simulator.oil_drag`.
    source : str
        Where the board came from (not compared).
    """

    name: str
    coils: CoilArray
    robot: Robot
    drag: float = DEFAULT_DRAG
    max_total_current: float = SUPPLY_RATED_CURRENT
    pattern_current: float | None = None
    board_map: BoardMap | None = None
    viscosity: float | None = None
    film: float | None = None
    source: str = field(default="<code>", compare=False)

    def __post_init__(self) -> None:
        _checks.positive_float(self.drag, "drag", unit="N s/m")
        limit = self.coils.max_current
        if limit > DRIVER_RATED_CURRENT:
            raise BadInput(f"max coil current {limit} A is over the {DRIVER_RATED_CURRENT} A rating of the "
                           f"DRV8838 drivers; set it to at most {DRIVER_RATED_CURRENT}")
        _checks.in_range(self.max_total_current, "max total current", 0.0, SUPPLY_RATED_CURRENT, lo_open=True,
                         unit="A", fix=f"the supply is rated {SUPPLY_RATED_CURRENT} A")
        current = limit if self.pattern_current is None else self.pattern_current
        object.__setattr__(self, "pattern_current", _checks.in_range(
            current, "pattern current", 0.0, limit, lo_open=True, unit="A, at most the max coil current"))
        m = self.board_map
        if m is not None:
            if (m.rows, m.cols) != (self.coils.rows, self.coils.cols):
                raise BadInput(f"the board map {m.name!r} is {m.rows}x{m.cols}, the coils {self.coils.lattice.dims}")
            for what, mine, theirs in (("max coil current", limit, m.max_coil_current),
                                       ("max total current", self.max_total_current, m.max_total_current)):
                if mine != theirs:
                    raise BadInput(f"the board map's {what} {theirs} A differs from the board's {mine} A; "
                                   "make them agree (or leave it out of the map)")

    @property
    def lattice(self) -> Lattice:
        """The waypoint lattice."""
        return self.coils.lattice

    def simulator(self, **kwargs) -> Simulator:
        """The physics of this board: its coils, robot and drag (``kwargs``: the Simulator's dt, friction, spec)."""
        return Simulator(self.coils, self.robot, self.drag, **kwargs)

    def params(self):
        """The actuation pattern numbers of this board (:func:`~coilbot.actuation.params_for`, its pattern current)."""
        return params_for(self, current=self.pattern_current)

    def virtual_map(self) -> BoardMap:
        """The board map, or for a virtual rig a generated one (:func:`generated_board_map`) at the board's limits."""
        if self.board_map is not None:
            return self.board_map
        return generated_board_map(self.coils.rows, self.coils.cols, max_coil_current=self.coils.max_current,
                                   max_total_current=self.max_total_current)

    def as_dict(self) -> dict:
        """JSON-ready summary in SI units (``coilbot board show --json``)."""
        c, r, mg = self.coils, self.robot, self.robot.magnet
        return {
            "name": self.name, "source": self.source,
            "coils": {"rows": c.rows, "cols": c.cols, "pitch_m": c.pitch, "size_m": c.coil_size, "turns": c.turns,
                      "trace_width_m": c.trace_width, "trace_gap_m": c.trace_gap, "layers": c.layers,
                      "layer_spacing_m": c.layer_spacing if c.layers > 1 else None,
                      "second_layer": _word(SECOND_LAYER, c.layer_sense) if c.layers > 1 else None},
            "magnet": {"grade": mg.grade, "diameter_m": mg.diameter, "thickness_m": mg.thickness,
                       "remanence_T": mg.remanence, "density_kg_m3": mg.density, "moment_A_m2": mg.moment,
                       "orientation": r.orientation, "gap_m": r.gap, "weight_in_oil_N": r.weight},
            "fluid": {"drag_N_s_per_m": self.drag, "viscosity_Pa_s": self.viscosity, "film_m": self.film,
                      "density_kg_m3": r.fluid_density},
            "limits": {"max_coil_current_A": c.max_current, "max_total_current_A": self.max_total_current,
                       "pattern_current_A": self.pattern_current},
            "waypoints": self.lattice.n_waypoints,
            "map": None if self.board_map is None else {"name": self.board_map.name,
                                                         "units": len(self.board_map.units),
                                                         "mux": self.board_map.mux_address is not None},
        }


def _word(words: dict, value) -> str:
    return {v: k for k, v in words.items()}[value]


def paper_board(n: int = 11) -> Board:
    """The paper's board as coilbot's defaults have it, at ``n`` × ``n`` coils (11: the PCB itself).

    The paper's coils, N52 discs in silicone oil at the default gap and drag, the
    drivers' and supply's limits, and the shipped map of an 8x8 or 11x11 board
    (none for other sizes).  ``coilbot ... --board N`` runs on this board.
    """
    n = _checks.positive_int(n, "board size (coils per side)")
    name = ("paper 11x11 PCB (Osh Park), N52 disc robots in silicone oil" if n == 11
            else f"the paper's coils, {n}x{n}, N52 disc robots in silicone oil")
    return Board(name=name, coils=CoilArray(n), robot=Robot(), drag=DEFAULT_DRAG,
                 max_total_current=SUPPLY_RATED_CURRENT, board_map=default_board_map(n) if n in (8, 11) else None)


# -- reading ------------------------------------------------------------------------


class _Table:
    """One table of a board file: typed reads with the shared checks, unknown keys refused by name."""

    def __init__(self, data, name: str, where: str):
        check_keys(data, KEYS[name], where=f"{where}: [{name}]" if name else where)
        self.data, self.name, self.where = data, name, where

    def label(self, key: str) -> str:
        return f"{self.where}: [{self.name}] {key}"

    def has(self, key: str) -> bool:
        return key in self.data

    def number(self, key: str, default=None, *, scale: Decimal | None = None, check=_checks.positive_float,
               unit: str = ""):
        """A number in the file's unit checked by ``check``, returned in SI (times ``scale``); ``default`` if absent."""
        if key not in self.data:
            return default
        raw = self.data[key]
        value = float(raw) if isinstance(raw, Decimal) else raw
        check(value, self.label(key), unit=unit)
        exact = raw if isinstance(raw, Decimal) else Decimal(int(raw))
        return float(exact * scale) if scale is not None else float(exact)

    def integer(self, key: str, default: int, **bounds) -> int:
        if key not in self.data:
            return default
        raw = self.data[key]
        return _checks.integer(float(raw) if isinstance(raw, Decimal) else raw, self.label(key), **bounds)

    def word(self, key: str, default: str, options) -> str:
        if key not in self.data:
            return default
        return _checks.choice(self.data[key], self.label(key), tuple(options))


def _coils(t: _Table, max_current: float) -> CoilArray:
    for key in ("rows", "cols"):
        if not t.has(key):
            raise BadInput(f"{t.where}: [coils] needs {key!r} (coils per {'column' if key == 'rows' else 'row'})")
    d = CoilArray(1)  # the paper's coil geometry, for the defaults
    layers = t.integer("layers", 1, minimum=1, maximum=2)
    if layers == 1 and (t.has("layer_spacing_mm") or t.has("second_layer")):
        raise BadInput(f"{t.where}: [coils] layer_spacing_mm and second_layer describe a second layer; "
                       "set layers = 2 or remove them")
    return CoilArray(
        t.integer("rows", 0, minimum=1), t.integer("cols", 0, minimum=1),
        pitch=t.number("pitch_mm", d.pitch, scale=_MM, unit="mm"),
        coil_size=t.number("size_mm", d.coil_size, scale=_MM, unit="mm"),
        turns=t.integer("turns", d.turns, minimum=1),
        trace_width=t.number("trace_width_mm", d.trace_width, scale=_MM, unit="mm"),
        trace_gap=t.number("trace_gap_mm", d.trace_gap, scale=_MM, check=_checks.non_negative_float, unit="mm"),
        max_current=max_current, layers=layers,
        layer_spacing=t.number("layer_spacing_mm", d.layer_spacing, scale=_MM, unit="mm"),
        layer_sense=SECOND_LAYER[t.word("second_layer", "same", SECOND_LAYER)],
    )


_DIMENSIONS = ("diameter_mm", "thickness_mm", "grade", "remanence_T", "density_kg_m3")


def _magnet(t: _Table) -> DiscMagnet:
    given = [k for k in _DIMENSIONS if t.has(k)]
    if t.has("preset") or not given:
        if given:
            raise BadInput(f"{t.where}: [magnet] gives a preset and {given[0]}; give a preset or the dimensions")
        return MAGNET_PRESETS[t.word("preset", "n52", MAGNET_PRESETS)]
    missing = [k for k in ("diameter_mm", "thickness_mm") if not t.has(k)]
    if missing:
        raise BadInput(f"{t.where}: [magnet] needs {missing[0]!r} with the other dimensions (or a preset)")
    if t.has("grade") == t.has("remanence_T"):
        raise BadInput(f"{t.where}: [magnet] needs exactly one of 'grade' (N35..N52) and 'remanence_T'")
    if t.has("grade"):
        grade = t.data["grade"]
        if not isinstance(grade, str):
            _checks.fail(t.label("grade"), "a grade such as 'N52'", grade)
        remanence = grade_remanence(grade)
    else:
        remanence = t.number("remanence_T", unit="T")
        grade = ""
    return DiscMagnet(diameter=t.number("diameter_mm", scale=_MM, unit="mm"),
                      thickness=t.number("thickness_mm", scale=_MM, unit="mm"), remanence=remanence,
                      density=t.number("density_kg_m3", NDFEB_DENSITY, unit="kg/m^3"), grade=str(grade).upper())


def _fluid(t: _Table, magnet: DiscMagnet) -> tuple[float, float | None, float | None]:
    """``(drag, viscosity, film)``: the drag given, or from the oil's viscosity and film."""
    if t.has("drag_N_s_per_m"):
        if t.has("viscosity_Pa_s") or t.has("film_um"):
            raise BadInput(f"{t.where}: [fluid] gives drag_N_s_per_m and the oil's viscosity; give one of them")
        return t.number("drag_N_s_per_m", unit="N s/m"), None, None
    if not t.has("viscosity_Pa_s"):
        if t.has("film_um"):
            raise BadInput(f"{t.where}: [fluid] film_um needs viscosity_Pa_s")
        return DEFAULT_DRAG, None, None
    if not t.has("film_um"):
        raise BadInput(f"{t.where}: [fluid] viscosity_Pa_s needs film_um, the oil film under the magnet "
                       "(not measured: calibrate it, the drag is nearly inversely proportional to it)")
    mu, film = t.number("viscosity_Pa_s", unit="Pa s"), t.number("film_um", scale=_UM, unit="um")
    return oil_drag(mu, magnet.radius, film), mu, film


def _limits(t: _Table) -> tuple[float, float, float | None]:
    coil = t.number("max_coil_current_A", DRIVER_RATED_CURRENT, unit="A")
    total = t.number("max_total_current_A", SUPPLY_RATED_CURRENT, unit="A")
    for key, value, rating, part in (("max_coil_current_A", coil, DRIVER_RATED_CURRENT, "DRV8838 drivers' rating"),
                                     ("max_total_current_A", total, SUPPLY_RATED_CURRENT, "supply's rating")):
        if value > rating:
            raise BadInput(f"{t.label(key)} = {value} A is over the {part} of {rating} A; set it to at most {rating}")
    return coil, total, t.number("pattern_current_A", unit="A")


def _board_map(spec, coils: CoilArray, total: float, where: str, base: Path | None) -> BoardMap | None:
    if spec is None:
        return None
    if isinstance(spec, str):  # a shipped map's name or a map file, relative to the board file
        path = Path(spec)
        if path.suffix == ".toml" and not path.is_absolute() and base is not None:
            path = base / path
        return load_board_map(path if path.suffix == ".toml" else spec)
    if not isinstance(spec, dict):
        raise BadInput(f"{where}: map must be a [map] table or a map name or .toml file, got {spec!r}")
    d = _plain(spec)
    if "n" not in d and "rows" not in d and "cols" not in d:
        d.update(rows=coils.rows, cols=coils.cols)
    d.setdefault("max_coil_current", coils.max_current)
    d.setdefault("max_total_current", total)
    return board_map_from_dict(d, source=f"[map] of {where.removeprefix('board file ')}")


def _plain(value):
    # Decimals back to floats: the board-map format reads plain TOML numbers
    if isinstance(value, Decimal):
        return float(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


def board_from_dict(data: dict, *, source: str = "<dict>", base: Path | None = None) -> Board:
    """A :class:`Board` from a parsed board file (numbers as :class:`~decimal.Decimal` or int).

    Parameters
    ----------
    data : dict
        The TOML document, parsed with ``parse_float=Decimal``.
    source : str
        Where it came from, for messages.
    base : Path, optional
        Directory that a ``map = "wiring.toml"`` is relative to.
    """
    where = f"board file {source}"
    top = _Table(data, "", where)
    fmt = top.integer("format", 0)
    if fmt != FORMAT:
        raise BadInput(f"{where}: format must be {FORMAT} (this coilbot's board files), got "
                       f"{data.get('format', 'nothing')!r}; start from `coilbot board init`")
    tables = {k: _Table(data.get(k, {}), k, where) for k in ("coils", "magnet", "fluid", "limits")}
    if "coils" not in data:
        raise BadInput(f"{where}: needs a [coils] table with rows and cols")
    name = data.get("name", Path(source).stem)
    if not isinstance(name, str):
        _checks.fail(f"{where}: name", "a string", name)
    try:
        coil_limit, total, pattern = _limits(tables["limits"])
        coils = _coils(tables["coils"], coil_limit)
        magnet = _magnet(tables["magnet"])
        m = tables["magnet"]
        robot = Robot(magnet=magnet, gap=m.number("gap_mm", DEFAULT_GAP, scale=_MM, unit="mm"),
                      fluid_density=tables["fluid"].number("density_kg_m3", SILICONE_OIL_DENSITY, unit="kg/m^3"),
                      polarity=ORIENTATIONS[m.word("orientation", "north-up", ORIENTATIONS)])
        drag, viscosity, film = _fluid(tables["fluid"], magnet)
        board_map = _board_map(data.get("map"), coils, total, where, base)
        return Board(name=name, coils=coils, robot=robot, drag=drag, max_total_current=total,
                     pattern_current=pattern, board_map=board_map, viscosity=viscosity, film=film, source=source)
    except BadInput as exc:
        text = str(exc)
        raise BadInput(text if text.startswith(where) else f"{where}: {text}") from None


def load_board(path: str | Path) -> Board:
    """Read and check a board file (see the module docstring for the format)."""
    p = Path(path)
    if not p.is_file():
        raise BadInput(f"board file {str(p)!r} does not exist; write one with `coilbot board init --out {p.name}`")
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise BadInput(f"board file {str(p)!r} cannot be read as UTF-8 text: {exc}") from None
    try:
        data = tomllib.loads(text, parse_float=Decimal)
    except tomllib.TOMLDecodeError as exc:
        raise BadInput(f"board file {p} is not valid TOML: {exc}") from None
    return board_from_dict(data, source=str(p), base=p.parent)


# -- writing ------------------------------------------------------------------------


def _scaled(x: float, scale: int) -> str:
    """``x`` times ``scale`` as a TOML number that reads back (times 1/scale, in decimal) to exactly ``x``."""
    text = format((Decimal(repr(float(x))) * scale).normalize(), "f")
    return text if "." in text else text + ".0"


def _si(x: float) -> str:
    return _scaled(x, 1)


def _toml_str(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _magnet_lines(robot: Robot) -> list[str]:
    mg = robot.magnet
    preset = next((k for k, v in MAGNET_PRESETS.items() if v == mg), None)
    lines = ["[magnet]"]
    if preset is not None:
        lines += [f"preset = {_toml_str(preset)}  # {', '.join(MAGNET_PRESETS)}; or diameter_mm, thickness_mm "
                  "and grade (N35..N52) or remanence_T"]
    else:
        strength = (f"grade = {_toml_str(mg.grade)}" if GRADE_REMANENCE.get(mg.grade) == mg.remanence
                    else f"remanence_T = {_si(mg.remanence)}")
        lines += [f"diameter_mm = {_scaled(mg.diameter, 1000)}", f"thickness_mm = {_scaled(mg.thickness, 1000)}",
                  strength, f"density_kg_m3 = {_si(mg.density)}"]
    return lines + [
        f"orientation = {_toml_str(robot.orientation)}  # or {'south-up' if robot.polarity > 0 else 'north-up'}",
        f"gap_mm = {_scaled(robot.gap, 1000)}  # copper to the magnet's bottom face: solder mask, coverslip, oil film",
    ]


def _coil_lines(c: CoilArray) -> list[str]:
    lines = [
        "[coils]",
        f"rows = {c.rows}  # coils per column",
        f"cols = {c.cols}  # coils per row",
        f"pitch_mm = {_scaled(c.pitch, 1000)}",
        f"size_mm = {_scaled(c.coil_size, 1000)}  # outer side of one coil",
        f"turns = {c.turns}  # square turns per layer",
        f"trace_width_mm = {_scaled(c.trace_width, 1000)}",
        f"trace_gap_mm = {_scaled(c.trace_gap, 1000)}",
        f"layers = {c.layers}  # 1, or 2: the spiral continues on the bottom copper, in series",
    ]
    second = [f"layer_spacing_mm = {_scaled(c.layer_spacing, 1000)}  # copper to copper: the board thickness",
              f"second_layer = {_toml_str(_word(SECOND_LAYER, c.layer_sense))}  # circulation seen from above: "
              "same (fields add) or opposite"]
    return lines + (second if c.layers > 1 else ["# " + line for line in second])


def _map_lines(m: BoardMap) -> list[str]:
    lines = ["# The electronics (coilbot.hardware.board_map's format; size and current limits come from [coils]",
             "# and [limits]).  Remove the [map] tables for a board without its own wiring.",
             "[map]", f"name = {_toml_str(m.name)}",
             f"full_scale_current = {_si(m.full_scale_current)}  # A at duty 4095"]
    if m.mux_address is not None:
        lines += ["", "[map.mux]", f"address = {m.mux_address:#04x}  # TCA9548A"]
    for u in m.units:
        lines += ["", "[[map.units]]", f"id = {u.id}"]
        if u.mux_channel is not None:
            lines.append(f"mux_channel = {u.mux_channel}")
        lines += [f"pca9685 = {u.pca9685:#04x}", f"sx1509 = {u.sx1509:#04x}",
                  "coils = [" + ", ".join(f"[{r}, {c}]" for r, c in u.coils) + "]"]
        if tuple(u.sx_pins) != tuple(range(CHANNELS_PER_UNIT)):
            lines.append(f"sx_pins = {list(u.sx_pins)}")
    return lines


def board_toml(board: Board) -> str:
    """The board file of ``board`` (format :data:`FORMAT`): :func:`load_board` reads it back equal."""
    c, r = board.coils, board.robot
    if board.viscosity is not None:
        fluid = [f"viscosity_Pa_s = {_si(board.viscosity)}",
                 f"film_um = {_scaled(board.film, 1_000_000)}  # oil film under the magnet (calibrate)"]
    else:
        fluid = [f"drag_N_s_per_m = {_si(board.drag)}  # or viscosity_Pa_s and film_um: "
                 "drag = mu (pi a^2 / h + 32 a / 3)"]
    lines = [
        f"# coilbot board file, format {FORMAT}: lengths in mm, currents in A (see coilbot.boardfile).",
        f"format = {FORMAT}",
        f"name = {_toml_str(board.name)}",
        "", *_coil_lines(c),
        "", *_magnet_lines(r),
        "", "[fluid]", *fluid, f"density_kg_m3 = {_si(r.fluid_density)}  # buoyancy",
        "", "[limits]",
        f"max_coil_current_A = {_si(c.max_current)}  # at most the DRV8838 drivers' {DRIVER_RATED_CURRENT:g} A",
        f"max_total_current_A = {_si(board.max_total_current)}  # at most the supply's {SUPPLY_RATED_CURRENT:g} A",
        f"pattern_current_A = {_si(board.pattern_current)}  # full current of the actuation patterns",
    ]
    if board.board_map is not None:
        lines += ["", *_map_lines(board.board_map)]
    return "\n".join(lines) + "\n"
