"""The physical parameters of one rig, and the prior over what a real rig differs in.

A *rig* is one assembled board with its magnet, oil and camera.  The board
file says what the board is meant to be; the rig file says what one rig
measures (``coilbot calibrate`` fits it from closed-loop logs): the magnet's
gap above the copper, the oil's drag, the glass's friction, the magnet's
moment and the drivers' current, relative to nominal, and the camera's
latency and tracking noise.

The *prior* (:class:`RigPrior`, :data:`DEFAULT_PRIOR`) is how much an
uncalibrated rig may differ from the nominal one, per rollout.  Its numbers
are estimates, not measurements; each is documented where it is defined.

Rig files are TOML, in millimetres at the edge (this module converts)::

    [rig]
    gap_mm = 0.4
    drag = 0.1                 # N s/m
    kinetic_friction = 0.0
    static_friction = 0.0
    moment_scale = 1.0
    current_scale = 1.0
    latency_s = 0.0
    tracking_sigma_mm = 0.0

    [prior]                    # optional: spread per rollout (mdp physics --rig)
    gap_spread_mm = 0.2        # uniform +-
    kinetic_friction = [0.03, 0.15]
    static_friction = [0.05, 0.25]
    current_sigma = 0.05
    moment_sigma = 0.05
    start_sigma_mm = 0.2

    [uncertainty]              # written by calibrate: one standard deviation each
    gap_mm = 0.004
    ...

This module converts between that document (a dict, as :mod:`tomllib`
reads it) and the dataclasses, and reads a rig file (:func:`read_rig_file`,
for the CLI's ``--rig`` and the envs' ``rig=`` argument); writing is the CLI's.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.layout import CoilArray
from coilbot.physics.robot import DEFAULT_GAP, Robot
from coilbot.physics.simulator import DEFAULT_DRAG, Noise, Simulator
from coilbot.physics.table import TableSpec

#: Rig fields and their unit conversion to the file's numbers (value in file = SI value * factor).
_RIG_KEYS = {
    "gap": ("gap_mm", 1e3),
    "drag": ("drag", 1.0),
    "kinetic_friction": ("kinetic_friction", 1.0),
    "static_friction": ("static_friction", 1.0),
    "moment_scale": ("moment_scale", 1.0),
    "current_scale": ("current_scale", 1.0),
    "latency": ("latency_s", 1.0),
    "tracking_sigma": ("tracking_sigma_mm", 1e3),
}

_PRIOR_KEYS = {
    "gap_spread": ("gap_spread_mm", 1e3),
    "kinetic_friction": ("kinetic_friction", 1.0),
    "static_friction": ("static_friction", 1.0),
    "current_sigma": ("current_sigma", 1.0),
    "moment_sigma": ("moment_sigma", 1.0),
    "start_sigma": ("start_sigma_mm", 1e3),
}


@dataclass(frozen=True)
class Rig:
    """The physical parameters of one rig (SI units).

    Parameters
    ----------
    gap : float
        Copper plane to the magnet's bottom face, m.
    drag : float
        Translational drag in the oil, N s/m.
    kinetic_friction, static_friction : float
        Coulomb coefficients of the magnet on the glass (static >= kinetic).
    moment_scale : float
        Magnet moment relative to the magnet's datasheet moment.
    current_scale : float
        Delivered coil current per commanded ampere.
    latency : float
        Camera latency: a frame shows the robot this long ago, s.
    tracking_sigma : float
        Tracking noise of the camera position per axis, m.
    """

    gap: float = DEFAULT_GAP
    drag: float = DEFAULT_DRAG
    kinetic_friction: float = 0.0
    static_friction: float = 0.0
    moment_scale: float = 1.0
    current_scale: float = 1.0
    latency: float = 0.0
    tracking_sigma: float = 0.0

    def __post_init__(self) -> None:
        _checks.fields(self, ("gap", "drag", "moment_scale", "current_scale"), _checks.positive_float, "rig")
        _checks.fields(self, ("kinetic_friction", "static_friction", "latency", "tracking_sigma"),
                       _checks.non_negative_float, "rig")
        if self.static_friction < self.kinetic_friction:
            raise BadInput(f"rig static_friction {self.static_friction!r} is below kinetic_friction "
                           f"{self.kinetic_friction!r}; static friction is at least the kinetic one")

    def robot(self, base: Robot = Robot()) -> Robot:
        """``base`` with this rig's gap and moment (the moment through the magnet's remanence)."""
        magnet = replace(base.magnet, remanence=base.magnet.remanence * self.moment_scale)
        return replace(base, magnet=magnet, gap=self.gap)

    def simulator(self, coils: CoilArray, *, base: Robot = Robot(), spec: TableSpec = TableSpec(),
                  gap_span: float = 0.0, dt: float = 2e-3) -> Simulator:
        """The simulator of this rig on ``coils`` (``gap_span``: see :class:`~coilbot.physics.simulator.Simulator`)."""
        return Simulator(coils, robot=self.robot(base), drag=self.drag, friction=self.kinetic_friction,
                         static_friction=self.static_friction, current_scale=self.current_scale, spec=spec,
                         gap_span=gap_span, dt=dt)


@dataclass(frozen=True)
class RigPrior:
    """How an uncalibrated rig may differ from its nominal one, drawn per rollout.

    Parameters
    ----------
    gap_spread : float
        Half-width of the uniform gap offset, m.
    kinetic_friction, static_friction : tuple of float
        Uniform ranges of the Coulomb coefficients.
    current_sigma, moment_sigma : float
        Relative spread of each coil's current and of the magnet's moment.
    start_sigma : float
        Start offset per axis, m.
    """

    gap_spread: float = 0.2e-3
    kinetic_friction: tuple[float, float] = (0.03, 0.15)
    static_friction: tuple[float, float] = (0.05, 0.25)
    current_sigma: float = 0.05
    moment_sigma: float = 0.05
    start_sigma: float = 0.2e-3

    def noise(self) -> Noise:
        """The per-rollout disturbances of this prior (validated there)."""
        return Noise(start_sigma=self.start_sigma, current_sigma=self.current_sigma, moment_sigma=self.moment_sigma,
                     gap_spread=self.gap_spread, kinetic_friction=self.kinetic_friction,
                     static_friction=self.static_friction)


#: The documented prior of an uncalibrated rig.
#:
#: - gap +-0.2 mm: a #1.5 coverslip is 0.16-0.19 mm, the adhesive or oil film under it
#:   0.1-0.3 mm and the magnet may ride on a film of oil of varying thickness.
#: - friction: a nickel-plated magnet on glass in silicone oil is boundary-lubricated;
#:   kinetic 0.03-0.15 and static 0.05-0.25 are the usual ranges for lubricated glass/metal
#:   pairs (dry, both would be 0.5-0.7).  Estimates: calibrate them.
#: - 5 % per-coil current: resistor and MOSFET spread of the drivers at a set duty.
#: - 5 % moment: N52 remanence 1.43-1.48 T and the disc's dimensional tolerance.
#: - 0.2 mm start offset: where the previous hold left the magnet, plus placement.
#: Camera latency and tracking noise act in the closed loop only (see :data:`DEFAULT_CAMERA`):
#: every waypoint move starts from a robot its hold pattern has settled, so a stale frame shows the
#: same waypoint, and 0.05 mm of noise is 35 sigma from the 1.8 mm to the nearest other waypoint.
#:
#: What it does to the 4x4 physics MDP (``estimate_outcomes``, seed 0, measured when it was added):
#: under the whole prior 68 of 169 moves have p < 1 (lowest 0.43; 200 rollouts per move).  Each part
#: alone (gap only, friction only, or currents + moment + start) leaves every move at p = 1 (50
#: rollouts each).  Friction is the cause, through what it meets: with the nominal spread of
#: currents, moment and start it makes 68 moves uncertain (lowest 0.42), with the gap spread 24
#: (lowest 0.5).  A frictionless robot always slides on to the pattern's minimum; with friction a
#: move that starts a little off, or pulls a little weaker, stalls short of it.
DEFAULT_PRIOR = RigPrior()

#: Latency and tracking noise of the paper's 1 Hz webcam set-up: a USB webcam frame is
#: 0.1-0.3 s old when it arrives; 1 px at ~0.1 mm/px gives 0.05 mm per axis after centroiding.
DEFAULT_CAMERA = {"latency": 0.2, "tracking_sigma": 0.05e-3}


def _read_section(doc: dict, section: str, keys: dict, name: str) -> dict:
    sec = doc.get(section, {})
    if not isinstance(sec, dict):
        raise BadInput(f"rig file {name}: [{section}] must be a table, got {type(sec).__name__}")
    known = {k for k, _ in keys.values()}
    unknown = sorted(set(sec) - known)
    if unknown:
        raise BadInput(f"rig file {name}: unknown key(s) {', '.join(unknown)} in [{section}]; "
                       f"expected some of {', '.join(sorted(known))}")
    out = {}
    for attr, (key, factor) in keys.items():
        if key not in sec:
            continue
        value = sec[key]
        if isinstance(value, list):
            if len(value) != 2 or not all(_checks.is_number(v) for v in value):
                raise BadInput(f"rig file {name}: [{section}] {key} must be a number or [low, high], got {value!r}")
            out[attr] = (float(value[0]) / factor, float(value[1]) / factor)
        elif _checks.is_number(value):
            out[attr] = float(value) / factor
        else:
            raise BadInput(f"rig file {name}: [{section}] {key} must be a number, got {value!r}")
    return out


@dataclass(frozen=True)
class RigFile:
    """A rig file's content: the rig, its prior (if any) and the fit's uncertainties (if any).

    Attributes
    ----------
    rig : Rig
    prior : RigPrior or None
    uncertainty : dict
        One standard deviation per :class:`Rig` field name, SI units.
    """

    rig: Rig
    prior: RigPrior | None = None
    uncertainty: dict = field(default_factory=dict)

    @classmethod
    def from_dict(cls, doc: dict, name: str = "<rig>") -> "RigFile":
        """Parse a rig document (the dict :func:`tomllib.loads` returns)."""
        if not isinstance(doc, dict) or "rig" not in doc:
            raise BadInput(f"rig file {name} needs a [rig] table (see coilbot.physics.rig); got none")
        unknown = sorted(set(doc) - {"rig", "prior", "uncertainty", "fit"})
        if unknown:
            raise BadInput(f"rig file {name}: unknown table(s) {', '.join(unknown)}; expected [rig], [prior], "
                           "[uncertainty], [fit]")
        rig = Rig(**_read_section(doc, "rig", _RIG_KEYS, name))
        prior = RigPrior(**_read_section(doc, "prior", _PRIOR_KEYS, name)) if "prior" in doc else None
        if prior is not None:
            prior.noise()  # validates the ranges
        return cls(rig=rig, prior=prior, uncertainty=_read_section(doc, "uncertainty", _RIG_KEYS, name))

    def as_dict(self) -> dict:
        """The document (file units), ready for :func:`to_toml`."""
        doc = {"rig": {key: getattr(self.rig, attr) * f for attr, (key, f) in _RIG_KEYS.items()}}
        if self.prior is not None:
            doc["prior"] = {}
            for attr, (key, f) in _PRIOR_KEYS.items():
                v = getattr(self.prior, attr)
                doc["prior"][key] = [x * f for x in v] if isinstance(v, tuple) else v * f
        if self.uncertainty:
            doc["uncertainty"] = {key: self.uncertainty[attr] * f for attr, (key, f) in _RIG_KEYS.items()
                                  if attr in self.uncertainty}
        return doc


def read_rig_file(path) -> RigFile:
    """The :class:`RigFile` in the TOML file ``path``; BadInput when it is missing or malformed."""
    import tomllib
    from pathlib import Path

    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise BadInput(f"rig file {path}: cannot read it ({exc.strerror or exc})") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise BadInput(f"rig file {path} is not TOML: {exc}") from None
    return RigFile.from_dict(doc, str(path))


def as_rig(value) -> Rig:
    """A :class:`Rig` from a Rig, a RigFile, or the path of a rig file (what the envs' ``rig=`` takes)."""
    if isinstance(value, Rig):
        return value
    if isinstance(value, RigFile):
        return value.rig
    if isinstance(value, str) or hasattr(value, "__fspath__"):
        return read_rig_file(value).rig
    raise BadInput(f"rig must be a Rig, a RigFile or a rig file's path, got {type(value).__name__}")


def to_toml(doc: dict) -> str:
    """TOML text of a document of tables holding numbers, strings, and lists of numbers."""
    def value(v) -> str:
        if isinstance(v, str):
            return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        return repr(float(v)) if isinstance(v, float) else str(v)

    lines = []
    for section, table in doc.items():
        lines += ([""] if lines else []) + [f"[{section}]"] + [f"{k} = {value(v)}" for k, v in table.items()]
    return "\n".join(lines) + "\n"


__all__ = ["DEFAULT_CAMERA", "DEFAULT_PRIOR", "Rig", "RigFile", "RigPrior", "as_rig", "read_rig_file", "to_toml"]
