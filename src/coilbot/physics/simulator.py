"""Overdamped motion of disc-magnet robots driven by phases of coil currents.

In silicone oil at these sizes inertia is negligible (the velocity relaxes
in well under a millisecond), so the robot moves at

    v = F_xy / drag                      (no friction), or
    v = F_xy / drag * max(0, 1 - mu N / |F_xy|)    (Coulomb friction)

with ``N = weight - F_z`` the normal force of the glass.  With a static
coefficient ``mu_s`` above the kinetic one a robot at rest stays put until
``|F_xy| > mu_s N`` (every run starts at rest), then moves under the kinetic
law until it stalls.  The magnet is
assumed to stay flat (moment along +z); every step records the two things
that would break this assumption: the net vertical force ``F_z - weight``
(it must stay negative, the magnet pressed to the glass) and the tipping
torque ``|tau_xy|`` of the field about the magnet's centre.  A disc pressed
to the glass by a normal force ``N = weight - F_z`` starts to tip about its
rim when ``|tau_xy| > N * radius``; the simulator records that ratio (the
physical criterion, magnetic pull-down included) and the stricter ratio to
the gravity torque alone, ``|tau_xy| / (weight * radius)``.

Everything is vectorised over robots (rollouts): ``R`` robots, each with its
own start, current errors and moment, move at once.  Integration is Heun's
method (explicit trapezoid) at a fixed step.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from coilbot import _checks
from coilbot.errors import BadInput
from coilbot.layout import CoilArray
from coilbot.physics.robot import Robot
from coilbot.physics.table import CoilTable, TableSpec, coil_table, superpose

#: Drag coefficient of the magnet in the oil, N s/m.  Calibrated to the paper's
#: ~1 s per move: at 0.1 N s/m the tuned centre -> corner pattern at 1 A
#: (coilbot.actuation) lasts 1.14 s and ends within 0.15 mm of the corner
#: (tests/test_physics_motion.py).  Physically plausible: shear of a ~8 um film
#: of 100 cSt oil under the 7.7 mm^2 face gives mu A / h ~ 0.1 N s/m, while
#: the edge-on Stokes drag of a free disc, (32/3) mu a ~ 2e-3 N s/m, is
#: negligible beside it.  Durations scale linearly with drag.
DEFAULT_DRAG = 0.1


def oil_drag(viscosity: float, radius: float, film: float) -> float:
    """Translational drag of a disc magnet gliding on an oil film over the glass, N s/m.

    ``drag = mu * (pi a^2 / h + 32 a / 3)``: the first term is plane Couette
    shear of a film of thickness ``h`` under the magnet's face (area
    ``pi a^2``; the lubrication limit ``h << a``, the velocity linear across
    the film), the second the edgewise Stokes drag of a thin disc of radius
    ``a`` in unbounded fluid (Happel & Brenner, *Low Reynolds number
    hydrodynamics*: ``F = 32 mu a U / 3``), standing in for the drag on the
    rim and the upper face.  The film term dominates (50x at the defaults)
    and ``h`` is not measured: it is the number to calibrate against the
    rig's move times (which scale linearly with the drag).  100 cSt oil
    (0.097 Pa s) under the N52 disc with ``h = 8 um`` gives 0.095 N s/m,
    close to :data:`DEFAULT_DRAG`.

    Parameters
    ----------
    viscosity : float
        Dynamic viscosity of the oil, Pa s.
    radius : float
        Magnet radius, m.
    film : float
        Oil film thickness under the magnet, m.
    """
    mu = _checks.positive_float(viscosity, "oil viscosity", unit="Pa s")
    a = _checks.positive_float(radius, "magnet radius", unit="m")
    h = _checks.positive_float(film, "oil film thickness", unit="m")
    return mu * (np.pi * a**2 / h + 32.0 * a / 3.0)


@dataclass(frozen=True)
class Noise:
    """Independent per-rollout disturbances.

    The draws of the last three fields happen only when they are set, so a
    seed reproduces the rollouts it gave before they existed.

    Parameters
    ----------
    start_sigma : float
        Standard deviation of the start offset per axis, m.
    current_sigma : float
        Relative standard deviation of each coil's current (one factor per
        coil per rollout, held through all phases).
    moment_sigma : float
        Relative standard deviation of the magnet's moment per rollout.
    diffusion : float
        Random walk of the position during motion, m / sqrt(s) per axis.
    gap_spread : float
        Half-width of a uniform per-rollout offset of the magnet's gap, m
        (the simulator must tabulate that far: ``Simulator.gap_span``).
    kinetic_friction, static_friction : tuple of float, optional
        ``(low, high)``: per-rollout Coulomb coefficients drawn uniformly,
        replacing the simulator's; the static one is raised to at least the
        kinetic one.  None keeps the simulator's.
    """

    start_sigma: float = 0.0
    current_sigma: float = 0.0
    moment_sigma: float = 0.0
    diffusion: float = 0.0
    gap_spread: float = 0.0
    kinetic_friction: tuple[float, float] | None = None
    static_friction: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        for name in ("start_sigma", "current_sigma", "moment_sigma", "diffusion", "gap_spread"):
            _checks.non_negative_float(getattr(self, name), f"noise {name}")
        for name in ("kinetic_friction", "static_friction"):
            rng = getattr(self, name)
            if rng is None:
                continue
            if len(rng) != 2 or not 0 <= rng[0] <= rng[1]:
                raise BadInput(f"noise {name} must be a range (low, high) with 0 <= low <= high, got {rng!r}")
            object.__setattr__(self, name, (float(rng[0]), float(rng[1])))


#: The issue's nominal noise: 0.2 mm start offset per axis, 5 % per-coil current, 5 % moment.
NOMINAL_NOISE = Noise(start_sigma=0.2e-3, current_sigma=0.05, moment_sigma=0.05)

NO_NOISE = Noise()


@dataclass(frozen=True)
class RunExtremes:
    """What every simulated run reports per robot: where it ended, and how near it came to tipping or leaving.

    The common fields of :class:`Rollout` (shapes ``(R, ...)``) and
    :class:`coilbot.physics.multi.MultiRollout` (shapes ``(N, K, ...)``);
    see those for the shapes and units.
    """

    final: np.ndarray
    start: np.ndarray
    max_lift: np.ndarray
    max_torque_ratio: np.ndarray
    max_gravity_torque_ratio: np.ndarray
    lost: np.ndarray


@dataclass(frozen=True)
class Rollout(RunExtremes):
    """Result of :meth:`Simulator.run` for ``R`` robots.

    Attributes
    ----------
    final : ndarray, shape (R, 2)
        Final positions, m.
    start : ndarray, shape (R, 2)
        Start positions after the start noise, m.
    max_lift : ndarray, shape (R,)
        Largest net vertical force ``F_z - weight`` over the run, N (< 0: pressed down).
    max_torque_ratio : ndarray, shape (R,)
        Largest ``|tau_xy| / ((weight - F_z) * radius)`` over the run (> 1: tips; inf when lifted).
    max_gravity_torque_ratio : ndarray, shape (R,)
        Largest ``|tau_xy| / (weight * radius)`` over the run (gravity alone holding it flat).
    lost : ndarray of bool, shape (R,)
        Whether the robot left the board: it strayed more than half a pitch
        outside the board's edge at some time (beyond the reach of the edge
        coils), or it ended more than a quarter pitch outside (nearer a
        fictitious waypoint off the board than to any on it).
    moment : ndarray, shape (R,)
        Magnet moment of each robot, A m^2.
    path : ndarray, shape (T, R, 2) or None
        Positions at ``times`` when recorded.
    times : ndarray, shape (T,) or None
        Times of ``path``, s.
    """

    moment: np.ndarray | None = None
    path: np.ndarray | None = None
    times: np.ndarray | None = None


@dataclass(frozen=True, eq=False)
class Simulator:
    """Overdamped motion on a coil array.

    Parameters
    ----------
    coils : CoilArray
        The board.
    robot : Robot
        The magnet and its height.
    drag : float
        Translational drag, N s/m.
    friction : float
        Kinetic Coulomb friction coefficient (0: frictionless oil film).
    dt : float
        Integration step, s.
    spec : TableSpec
        Resolution of the force table.
    static_friction : float, optional
        Static coefficient, at least ``friction`` (default: equal to it).
    current_scale : float
        Delivered current per commanded ampere (a driver's gain error).
    gap_span : float
        Also tabulate the magnet at ``gap +- gap_span``, m, so that each robot
        may have its own gap within that span (quadratic interpolation of the
        three tables in the gap; exact at the three gaps).
    """

    coils: CoilArray
    robot: Robot = field(default_factory=Robot)
    drag: float = DEFAULT_DRAG
    friction: float = 0.0
    dt: float = 2e-3
    spec: TableSpec = field(default_factory=TableSpec)
    static_friction: float | None = None
    current_scale: float = 1.0
    gap_span: float = 0.0
    table: CoilTable = field(init=False, repr=False)
    gap_tables: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _checks.positive_float(self.drag, "drag", unit="N s/m")
        _checks.non_negative_float(self.friction, "friction coefficient")
        _checks.positive_float(self.dt, "time step dt", unit="s")
        _checks.positive_float(self.current_scale, "current scale")
        _checks.non_negative_float(self.gap_span, "gap span", unit="m")
        if self.static_friction is None:
            object.__setattr__(self, "static_friction", self.friction)
        if self.static_friction < self.friction:
            raise BadInput(f"static friction {self.static_friction!r} is below the kinetic {self.friction!r}; "
                           "static friction is at least the kinetic one")
        if self.gap_span >= self.robot.gap:
            raise BadInput(f"gap span {self.gap_span!r} m must stay below the gap {self.robot.gap!r} m")
        object.__setattr__(self, "table", coil_table(self.coils, self.robot, self.spec))
        tables = ()
        if self.gap_span > 0:
            tables = tuple(
                coil_table(self.coils, replace(self.robot, gap=self.robot.gap + d), self.spec)
                for d in (-self.gap_span, self.gap_span)
            )
        object.__setattr__(self, "gap_tables", tables)

    def channels(self, pos, coil_xy, currents, gap_offset=None) -> np.ndarray:
        """Per-unit-moment channels ``(R, 5)`` of :func:`~coilbot.physics.table.superpose`, each robot at its gap.

        ``gap_offset`` (shape (R,), m, within ``+-gap_span``) selects each
        robot's gap; None is the nominal gap.
        """
        ch = superpose(self.table, pos, coil_xy, currents)
        if gap_offset is None or not self.gap_tables:
            return ch
        t = np.asarray(gap_offset, dtype=float) / self.gap_span
        lo, hi = (superpose(tb, pos, coil_xy, currents) for tb in self.gap_tables)
        # Lagrange weights of the nodes -1, 0, +1 at t
        return ((t * (t - 1) / 2)[:, None] * lo + (1 - t * t)[:, None] * ch + (t * (t + 1) / 2)[:, None] * hi)

    def force_torque(self, pos, coil_xy, currents, moment=None, gap_offset=None) -> tuple[np.ndarray, np.ndarray]:
        """Magnetic force and tipping torque on robots.

        Parameters
        ----------
        pos : array_like, shape (R, 2)
            Robot positions, m.
        coil_xy : array_like, shape (J, 2)
            Centres of the driven coils, m.
        currents : array_like, shape (R, J) or (J,)
            Coil currents, A (positive attracts).
        moment : array_like, shape (R,) or None
            Magnet moments, A m^2 (default: nominal); magnitudes, the sign
            is the robot's polarity.
        gap_offset : array_like, shape (R,) or None
            Each robot's gap minus the nominal one, m (see :meth:`channels`).

        Returns
        -------
        F : ndarray, shape (R, 3)
            Force, N.
        tau : ndarray, shape (R, 2)
            Torque about the magnet centre, horizontal components, N m.
        """
        ch = self.channels(pos, coil_xy, currents, gap_offset)
        m = self.robot.moment if moment is None else np.asarray(moment, dtype=float)[:, None]
        ch = ch * m
        if self.robot.polarity < 0:  # a south-up moment: every force and torque reversed (exactly)
            ch = -ch
        return ch[:, :3], ch[:, 3:]

    def _velocity(self, F: np.ndarray, mu_k, mu_s, moving: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # velocity (R, 2) and whether each robot slides; mu_k, mu_s scalars or (R,)
        v = F[:, :2] / self.drag
        if np.all(np.asarray(mu_s) == 0):
            return v, np.ones(len(v), dtype=bool)
        normal = np.maximum(self.robot.weight - F[:, 2], 0.0)
        mag = np.linalg.norm(F[:, :2], axis=1)
        sliding = moving | (mag > mu_s * normal)
        scale = np.where(sliding, np.maximum(0.0, 1 - mu_k * normal / np.maximum(mag, 1e-300)), 0.0)
        return v * scale[:, None], sliding & (scale > 0)

    def run(
        self,
        start,
        coil_xy,
        currents,
        durations,
        *,
        rollouts: int | None = None,
        noise: Noise = NO_NOISE,
        seed=None,
        record_every: int | None = None,
        moment=None,
        current_factor=None,
        gap_offset=None,
    ) -> Rollout:
        """Simulate robots through phases of constant coil currents.

        Parameters
        ----------
        start : array_like, shape (2,) or (R, 2)
            Start positions, m.
        coil_xy : array_like, shape (J, 2) or (R, J, 2)
            Centres of every coil driven in any phase (shared, or per robot), m.
        currents : array_like, shape (P, J) or (P, R, J)
            Current of each coil in each phase (shared, or per robot), A.
        durations : array_like, shape (P,)
            Length of each phase, s.
        rollouts : int, optional
            Number of robots when ``start`` is one point.
        noise : Noise
            Disturbances, drawn independently per robot.
        seed : int or numpy.random.Generator, optional
            Randomness for the noise.
        record_every : int, optional
            Keep the positions every this many steps (and at the end).
        moment : array_like, shape (R,), optional
            Magnet moments, A m^2, replacing the drawn ones (to keep one
            magnet's spread across chained runs).  The draw still happens, so
            the other noise is unchanged.
        current_factor : array_like, shape (R, J), optional
            Relative coil current factors replacing the drawn ones.
        gap_offset : array_like, shape (R,), optional
            Each robot's gap minus the nominal one, m, replacing the drawn one.

        Returns
        -------
        Rollout
        """
        rng = _checks.rng(seed)
        start, coil_xy, currents, durations = self._check_inputs(start, coil_xy, currents, durations, rollouts)
        R, J = start.shape[0], coil_xy.shape[-2]
        # Noise draws in a fixed order so that a seed reproduces every rollout.
        pos = start + noise.start_sigma * rng.standard_normal((R, 2))
        cur_factor = 1 + noise.current_sigma * rng.standard_normal((R, J))
        moment_drawn = self.robot.moment * (1 + noise.moment_sigma * rng.standard_normal(R))
        moment = moment_drawn if moment is None else np.broadcast_to(np.asarray(moment, dtype=float), (R,))
        if current_factor is not None:
            cur_factor = np.broadcast_to(np.asarray(current_factor, dtype=float), (R, J))
        cur_factor = cur_factor * self.current_scale
        gap_offset, mu_k, mu_s = self._draw_rig(noise, rng, R, gap_offset)

        run = _Run(self, pos, coil_xy, moment, gap_offset, mu_k, mu_s, noise.diffusion, rng, record_every)
        for k in range(durations.size):
            cur = (currents[k][None, :] if currents.ndim == 2 else currents[k]) * cur_factor
            run.phase(cur, int(round(durations[k] / self.dt)))
        return run.rollout()

    def _check_inputs(self, start, coil_xy, currents, durations, rollouts):
        # run()'s arrays as floats of their documented shapes; BadInput for any other
        start = np.asarray(start, dtype=float)
        if start.ndim == 1:
            start = np.broadcast_to(start, (rollouts or 1, 2))
        if start.ndim != 2 or start.shape[1] != 2:
            raise BadInput(f"start must have shape (2,) or (R, 2), got {start.shape}")
        R = start.shape[0]
        coil_xy = np.asarray(coil_xy, dtype=float)
        coil_xy = coil_xy.reshape(-1, 2) if coil_xy.ndim != 3 else coil_xy
        currents = np.atleast_2d(np.asarray(currents, dtype=float))
        durations = np.atleast_1d(np.asarray(durations, dtype=float))
        J = coil_xy.shape[-2]
        if coil_xy.ndim == 3 and coil_xy.shape[0] != R:
            raise BadInput(f"per-robot coil positions must have shape (R, J, 2) with R = {R}, got {coil_xy.shape}")
        if currents.shape not in ((durations.size, J), (durations.size, R, J)):
            raise BadInput(
                f"currents must have shape (phases, coils) = ({durations.size}, {J}) or (phases, robots, coils), "
                f"got {currents.shape}"
            )
        if np.any(durations < 0):
            raise BadInput(f"phase durations must be non-negative, got {durations.tolist()}")
        if np.any(np.abs(currents) > self.coils.max_current * (1 + 1e-9)):
            raise BadInput(
                f"coil currents must be within +-{self.coils.max_current} A, got up to {np.abs(currents).max():.3g} A"
            )
        return start, coil_xy, currents, durations

    def _draw_rig(self, noise: Noise, rng: np.random.Generator, R: int, gap_offset):
        # per-robot gap offset (or None), kinetic and static friction; drawn only when the noise asks
        if noise.gap_spread > self.gap_span * (1 + 1e-9):
            raise BadInput(f"noise gap_spread {noise.gap_spread!r} m exceeds the simulator's gap_span "
                           f"{self.gap_span!r} m; build the Simulator with gap_span >= the spread")
        if noise.gap_spread > 0:
            drawn = rng.uniform(-noise.gap_spread, noise.gap_spread, R)
            gap_offset = drawn if gap_offset is None else gap_offset
        if gap_offset is not None:
            gap_offset = np.broadcast_to(np.asarray(gap_offset, dtype=float), (R,))
            if np.any(np.abs(gap_offset) > self.gap_span * (1 + 1e-9)):
                raise BadInput(f"gap offsets must lie within +-{self.gap_span!r} m (the simulator's gap_span), "
                               f"got up to {np.abs(gap_offset).max()!r} m")
        mu_k, mu_s = self.friction, self.static_friction
        if noise.kinetic_friction is not None:
            mu_k = rng.uniform(*noise.kinetic_friction, R)
            mu_s = np.maximum(mu_s, mu_k)
        if noise.static_friction is not None:
            mu_s = np.maximum(rng.uniform(*noise.static_friction, R), mu_k)
        return gap_offset, mu_k, mu_s



class _Run:
    """One :meth:`Simulator.run` in progress: the robots' state, the extremes so far and the recorded path.

    ``phase`` integrates one phase of constant currents (Heun steps), ``rollout`` assembles the result.
    """

    def __init__(self, sim: Simulator, pos, coil_xy, moment, gap_offset, mu_k, mu_s, diffusion: float,
                 rng: np.random.Generator, record_every: int | None):
        R = pos.shape[0]
        self.sim, self.coil_xy, self.moment, self.gap_offset = sim, coil_xy, moment, gap_offset
        self.mu_k, self.mu_s, self.diffusion, self.rng, self.record_every = mu_k, mu_s, diffusion, rng, record_every
        self.pos, self.start = pos, pos.copy()
        self.max_lift = np.full(R, -np.inf)
        self.max_ratio = np.zeros(R)
        self.max_gratio = np.zeros(R)
        edge = sim.coils.half_extent  # (x, y)
        self.stray, self.beyond = edge + sim.coils.pitch / 2, edge + sim.coils.pitch / 4
        self.lost = np.zeros(R, dtype=bool)
        self.moving = np.zeros(R, dtype=bool)  # every run starts at rest
        self.path, self.times, self.t = [], [], 0.0
        self.step_no = 0

    def force(self, p: np.ndarray, cur: np.ndarray) -> np.ndarray:
        """Force (R, 3) on robots at ``p`` under currents ``cur``; updates the lift and tipping extremes."""
        sim = self.sim
        W = sim.robot.weight
        F, tau = sim.force_torque(p, self.coil_xy, cur, self.moment, self.gap_offset)
        np.maximum(self.max_lift, F[:, 2] - W, out=self.max_lift)
        tq = np.linalg.norm(tau, axis=1)
        normal = W - F[:, 2]
        with np.errstate(divide="ignore"):
            ratio = np.where(normal > 0, tq / (np.maximum(normal, 1e-300) * sim.robot.magnet.radius), np.inf)
        np.maximum(self.max_ratio, ratio, out=self.max_ratio)
        np.maximum(self.max_gratio, tq / sim.robot.restoring_torque, out=self.max_gratio)
        return F

    def phase(self, cur: np.ndarray, n_steps: int) -> None:
        """``n_steps`` Heun steps under currents ``cur`` (R, J), A."""
        sim, dt, pos = self.sim, self.sim.dt, self.pos
        F = self.force(pos, cur)
        for _ in range(n_steps):
            if self.record_every and self.step_no % self.record_every == 0:
                self.path.append(pos.copy())
                self.times.append(self.t)
            v1, sliding = sim._velocity(F, self.mu_k, self.mu_s, self.moving)
            trial = pos + dt * v1
            F2 = self.force(trial, cur)
            v2, self.moving = sim._velocity(F2, self.mu_k, self.mu_s, sliding)
            pos = pos + 0.5 * dt * (v1 + v2)
            if self.diffusion > 0:
                pos = pos + self.diffusion * np.sqrt(dt) * self.rng.standard_normal(pos.shape)
            self.lost |= np.any(np.abs(pos) > self.stray, axis=1)
            F = self.force(pos, cur)
            self.t += dt
            self.step_no += 1
        self.pos = pos

    def rollout(self) -> Rollout:
        """The run's :class:`Rollout` (the end-of-run loss rule applied, the last position recorded)."""
        pos = self.pos
        self.lost |= np.any(np.abs(pos) > self.beyond, axis=1)
        if self.record_every:
            self.path.append(pos.copy())
            self.times.append(self.t)
        return Rollout(
            final=pos,
            start=self.start,
            max_lift=self.max_lift,
            max_torque_ratio=self.max_ratio,
            max_gravity_torque_ratio=self.max_gratio,
            lost=self.lost,
            moment=np.asarray(self.moment),
            path=np.array(self.path) if self.record_every else None,
            times=np.array(self.times) if self.record_every else None,
        )

def potential_map(sim: Simulator, xs, ys, coil_xy, currents) -> np.ndarray:
    """Magnetic potential energy of the nominal magnet over a grid, J (zero at ``(xs[0], ys[0])``).

    Integrates ``-F . dl`` of the tabulated force along the first row and
    then up each column (the force is conservative, so the path does not
    matter).

    Parameters
    ----------
    xs, ys : array_like, shape (Nx,), (Ny,)
        Grid coordinates, m, increasing.
    coil_xy : array_like, shape (J, 2)
        Driven coil centres, m.
    currents : array_like, shape (J,)
        Their currents, A.

    Returns
    -------
    ndarray, shape (Ny, Nx)
    """
    from scipy.integrate import cumulative_trapezoid

    xs, ys = np.asarray(xs, float), np.asarray(ys, float)
    X, Y = np.meshgrid(xs, ys)
    F, _ = sim.force_torque(np.column_stack([X.ravel(), Y.ravel()]), coil_xy, currents)
    Fx = F[:, 0].reshape(X.shape)
    Fy = F[:, 1].reshape(X.shape)
    row = -cumulative_trapezoid(Fx[0], xs, initial=0.0)
    return row[None, :] - cumulative_trapezoid(Fy, ys, axis=0, initial=0.0)
