"""Several robots on one board: coil forces superposed, magnet-magnet forces, hard-disc contacts.

:func:`run_robots` moves ``K`` robots together through phases of board-level
coil currents (one current per coil of the board, in
:attr:`coilbot.layout.CoilArray.coil_centres` order), ``N`` independent
rollouts at once: positions are ``(N, K, 2)``.  Each robot moves overdamped,
exactly as in :meth:`coilbot.physics.simulator.Simulator.run` (Heun steps of
``dt``, the same drag, friction and noise model, the same lift, tipping and
off-board records), under

* the coil force of every driven coil on it, times its polarity (a flipped,
  south-up robot feels the sign-inverted force: its patterns are the
  sign-inverted ones), and
* the magnet-magnet force of every other robot (:mod:`coilbot.physics.pairs`:
  radial, ``s_i s_j f(d)``; no vertical force and no torque, by symmetry).

**Noise.**  As the single-robot simulator, drawn in the same order: start
offsets ``(N, K, 2)``, one current factor per *coil* per rollout ``(N, C)``
(the board's drivers, shared by every robot in the rollout), one moment
factor per robot ``(N, K)``, and the position random walk ``(N, K, 2)`` per
step.  With one robot and no pair force the path is the single-robot
simulator's, to rounding (tests/physics/test_multi_robot_sim.py): the
spline sum is grouped row by row here and the far coils' dipole sums
are vectorised (together three to six times faster), so the last bits
differ.

**Hard discs.**  Robots are discs of the magnet's diameter ``D`` and never
overlap.  After every step (and once at the start, after the start noise)
any pair closer than ``D`` is pushed apart along its line of centres to
exactly ``D``, each robot by half the overlap (equal drags share a contact
force equally), repeated in sweeps over all pairs until no pair overlaps
(by more than 1e-9 D, rounding); a run that cannot separate its robots in
64 sweeps stops with an error rather than letting them overlap.  A pair is
*in contact* in a step when this rule acted on it; a contact *begins* in a
step where the pair is in contact and was not in the previous step.  For
every rollout and pair the result records the number of contacts begun,
the time of the first, the total time in contact and the smallest
centre distance.  The magnetic force uses the contact value ``f(D)`` at a
trial point closer than ``D`` (only the integrator's predictor can be).

**Snapping together.**  Unlike poles attract hard at close range (0.6 N
between touching N52 discs: 6 m/s at the default drag, 12 mm in one 2 ms
step).  A step in which any robot would move farther than a quarter
diameter is therefore taken in adaptive sub-steps that move none farther,
so no pair can jump through each other between two checks; the random walk
is still added once per step.  Coil forces alone (a few mN at 1 A: about
0.1 mm per step at the default drag and step) never split a step, which
keeps one robot's path the single-robot one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit, prange
from scipy.constants import mu_0

from coilbot.errors import BadInput, CoilbotError
from coilbot.physics.pairs import DIPOLE_PAIR, PairTable, pair_ratio_scalar, pair_table
from coilbot.physics.simulator import NO_NOISE, Noise, RunExtremes, Simulator
from coilbot.physics.table import add_coil_spline_rowwise, add_far_coil_dipoles

#: Steps per compiled call (bounds the diffusion noise drawn ahead: 256 x N x K x 2 doubles).
MAX_BLOCK = 256

#: Projection sweeps allowed per step before the run stops.
MAX_SWEEPS = 64

#: Relative overlap the hard-disc rule tolerates (rounding of the projection).
OVERLAP_TOL = 1e-9

#: Largest move of any robot in one (sub-)step, in diameters: steps that would move farther
#: (two robots snapping together: 0.6 N between touching N52 discs, 6 m/s at 0.1 N s/m) are split.
SUBSTEP_REACH = 0.25

#: Most sub-steps of one step before the run stops with an error.
MAX_SUBSTEPS = 1024


@dataclass(frozen=True)
class MultiRollout(RunExtremes):
    """Result of :func:`run_robots`: ``N`` rollouts of ``K`` robots.

    Attributes
    ----------
    final, start : ndarray, shape (N, K, 2)
        Final positions and start positions after the start noise, m.
    max_lift, max_torque_ratio, max_gravity_torque_ratio : ndarray, shape (N, K)
        As :class:`coilbot.physics.simulator.Rollout`, per robot.
    lost : ndarray of bool, shape (N, K)
        Whether each robot left the board (the single-robot rule).
    moment : ndarray, shape (N, K)
        Magnet moment of each robot, A m^2 (magnitude).
    polarity : ndarray, shape (K,)
        +1 north up, -1 flipped.
    contact_count : ndarray of int, shape (N, K, K)
        Contacts begun between robots ``i`` and ``j`` (symmetric, zero diagonal).
    first_contact_time : ndarray, shape (N, K, K)
        Time of the first contact, s (``inf``: none).
    contact_time : ndarray, shape (N, K, K)
        Total time in contact, s.
    min_separation : ndarray, shape (N, K, K)
        Smallest centre distance at the start and after each step, m (``inf`` on the diagonal).
    path : ndarray, shape (T, N, K, 2) or None
        Positions at ``times`` when recorded.
    times : ndarray, shape (T,) or None
        Times of ``path``, s.
    """

    moment: np.ndarray
    polarity: np.ndarray
    contact_count: np.ndarray
    first_contact_time: np.ndarray
    contact_time: np.ndarray
    min_separation: np.ndarray
    path: np.ndarray | None = None
    times: np.ndarray | None = None

    @property
    def contacts(self) -> np.ndarray:
        """Contacts begun per rollout (each pair counted once), shape (N,)."""
        return np.triu(self.contact_count, 1).sum(axis=(1, 2))

    @property
    def closest(self) -> np.ndarray:
        """Smallest centre distance between any two robots per rollout, m, shape (N,)."""
        return self.min_separation.min(axis=(1, 2))


# -- compiled kernels ---------------------------------------------------------


@njit(cache=True)
def _forces(p, n, tab, coil_xy, cur, smom, pair, consts, F, ch, maxima):  # pragma: no cover - compiled
    # Force F (K, 3) on rollout n's robots at positions p (K, 2): coil channels times the signed
    # moment, plus the pair forces in the plane; updates the lift / tipping maxima (3, N, K).
    coeffs, origin, step, extent, height, k_dip = tab
    pair_on, D, u_step, pcoef, ptail = pair
    weight, radius, T0 = consts[0], consts[1], consts[2]
    K = p.shape[0]
    w = cur[n]
    for k in range(K):
        for c in range(5):
            ch[c] = 0.0
        add_far_coil_dipoles(height, k_dip, extent, p[k, 0], p[k, 1], coil_xy, w, ch)
        for a in range(coil_xy.shape[0]):
            x = p[k, 0] - coil_xy[a, 0]
            y = p[k, 1] - coil_xy[a, 1]
            if w[a] != 0.0 and abs(x) <= extent and abs(y) <= extent:
                add_coil_spline_rowwise(coeffs, origin, step, x, y, w[a], ch)
        m = smom[n, k]
        F[k, 0] = ch[0] * m
        F[k, 1] = ch[1] * m
        F[k, 2] = ch[2] * m
        tx = ch[3] * m
        ty = ch[4] * m
        tq = np.sqrt(tx * tx + ty * ty)
        maxima[0, n, k] = max(maxima[0, n, k], F[k, 2] - weight)
        normal = weight - F[k, 2]
        ratio = tq / (max(normal, 1e-300) * radius) if normal > 0 else np.inf
        maxima[1, n, k] = max(maxima[1, n, k], ratio)
        maxima[2, n, k] = max(maxima[2, n, k], tq / T0)
    if pair_on:
        for i in range(K):
            for j in range(i + 1, K):
                dx = p[i, 0] - p[j, 0]
                dy = p[i, 1] - p[j, 1]
                d = np.sqrt(dx * dx + dy * dy)
                if d > 0.0:
                    dc = max(d, D)
                    f = DIPOLE_PAIR * smom[n, i] * smom[n, j] * pair_ratio_scalar(d, D, u_step, pcoef, ptail)
                    f = f / (dc * dc * dc * dc * d)
                    F[i, 0] += f * dx
                    F[i, 1] += f * dy
                    F[j, 0] -= f * dx
                    F[j, 1] -= f * dy


@njit(cache=True, inline="always")
def _velocity(F, k, drag, friction, weight):  # pragma: no cover - compiled
    vx = F[k, 0] / drag
    vy = F[k, 1] / drag
    if friction > 0:
        normal = max(weight - F[k, 2], 0.0)
        mag = np.sqrt(F[k, 0] * F[k, 0] + F[k, 1] * F[k, 1])
        scale = max(0.0, 1 - friction * normal / max(mag, 1e-300))
        vx = vx * scale
        vy = vy * scale
    return vx, vy


@njit(cache=True)
def _separate(p, D, touched):  # pragma: no cover - compiled
    # Push overlapping pairs of p (K, 2) apart to distance D; mark touched pairs; True when resolved.
    K = p.shape[0]
    limit = (D * (1 - OVERLAP_TOL)) ** 2
    for _ in range(MAX_SWEEPS):
        moved = False
        for i in range(K):
            for j in range(i + 1, K):
                dx = p[i, 0] - p[j, 0]
                dy = p[i, 1] - p[j, 1]
                d2 = dx * dx + dy * dy
                if d2 < limit:
                    d = np.sqrt(d2)
                    ux, uy = (dx / d, dy / d) if d > 0 else (1.0, 0.0)
                    push = 0.5 * (D - d)
                    p[i, 0] += push * ux
                    p[i, 1] += push * uy
                    p[j, 0] -= push * ux
                    p[j, 1] -= push * uy
                    touched[i, j] = True
                    moved = True
        if not moved:
            return True
    return False


@njit(cache=True)
def _record_contacts(p, n, t, dt, D, touched, contact):  # pragma: no cover - compiled
    # contact = (in_contact, count, first, ctime, min_sep squared), each (N, K, K)
    in_contact, count, first, ctime, min_sep = contact
    K = p.shape[0]
    for i in range(K):
        for j in range(i + 1, K):
            if touched[i, j]:
                if not in_contact[n, i, j]:
                    count[n, i, j] += 1
                    if first[n, i, j] == np.inf:
                        first[n, i, j] = t
                ctime[n, i, j] += dt
            in_contact[n, i, j] = touched[i, j]
            dx = p[i, 0] - p[j, 0]
            dy = p[i, 1] - p[j, 1]
            min_sep[n, i, j] = min(min_sep[n, i, j], dx * dx + dy * dy)  # squared until the end
            touched[i, j] = False


@njit(cache=True)
def _start(pos, D, contact, unresolved):  # pragma: no cover - compiled
    N, K = pos.shape[0], pos.shape[1]
    for n in range(N):
        touched = np.zeros((K, K), dtype=np.bool_)
        if not _separate(pos[n], D, touched):
            unresolved[n] += 1
        _record_contacts(pos[n], n, 0.0, 0.0, D, touched, contact)


@njit(cache=True)
def _observe(pos, tab, coil_xy, cur, smom, pair, consts, F, maxima):  # pragma: no cover - compiled
    for n in range(pos.shape[0]):
        _forces(pos[n], n, tab, coil_xy, cur, smom, pair, consts, F[n], np.empty(5), maxima)


@njit(cache=True, inline="always")
def _start_velocity(Fn, v1, drag, friction, weight):  # pragma: no cover - compiled
    # velocities v1 (K, 2) from the forces Fn (K, 3); returns the fastest speed
    fastest = 0.0
    for k in range(Fn.shape[0]):
        v1[k, 0], v1[k, 1] = _velocity(Fn, k, drag, friction, weight)
        fastest = max(fastest, np.sqrt(v1[k, 0] * v1[k, 0] + v1[k, 1] * v1[k, 1]))
    return fastest


@njit(cache=True, parallel=True)
def _advance(pos, F, steps, t0, motion, tab, coil_xy, cur, smom, pair, consts, kick, maxima, lost, contact,
             unresolved):  # pragma: no cover - compiled
    # `steps` Heun steps of every rollout from time t0; F holds the force at pos on entry and exit.
    # Where some robot would move more than SUBSTEP_REACH diameters in one step (two robots
    # snapping together), the step is taken in adaptive sub-steps that move no robot farther, so
    # no pair can pass through each other unseen; the random walk is added once per step.
    dt, drag, friction, stray_x, stray_y, use_kick = motion
    weight, D = consts[0], pair[1]
    N, K = pos.shape[0], pos.shape[1]
    cap = SUBSTEP_REACH * D
    for n in prange(N):
        p = pos[n]
        Fn = F[n]
        ch = np.empty(5)
        v1 = np.empty((K, 2))
        trial = np.empty((K, 2))
        F2 = np.empty((K, 3))
        touched = np.zeros((K, K), dtype=np.bool_)
        for s in range(steps):
            left = dt
            subs = 0
            while left > 0.0:
                fastest = _start_velocity(Fn, v1, drag, friction, weight)
                hdt = left if fastest * left <= cap else cap / fastest
                left = left - hdt if hdt < left else 0.0
                subs += 1
                for k in range(K):
                    trial[k, 0] = p[k, 0] + hdt * v1[k, 0]
                    trial[k, 1] = p[k, 1] + hdt * v1[k, 1]
                _forces(trial, n, tab, coil_xy, cur, smom, pair, consts, F2, ch, maxima)
                h = 0.5 * hdt
                for k in range(K):
                    vx, vy = _velocity(F2, k, drag, friction, weight)
                    p[k, 0] = p[k, 0] + h * (v1[k, 0] + vx)
                    p[k, 1] = p[k, 1] + h * (v1[k, 1] + vy)
                    if use_kick and left == 0.0:
                        p[k, 0] = p[k, 0] + kick[s, n, k, 0]
                        p[k, 1] = p[k, 1] + kick[s, n, k, 1]
                if not _separate(p, D, touched) or subs > MAX_SUBSTEPS:
                    unresolved[n] += 1
                    left = 0.0
                if left > 0.0:
                    _forces(p, n, tab, coil_xy, cur, smom, pair, consts, Fn, ch, maxima)
            _record_contacts(p, n, t0 + (s + 1) * dt, dt, D, touched, contact)
            for k in range(K):
                if abs(p[k, 0]) > stray_x or abs(p[k, 1]) > stray_y:
                    lost[n, k] = True
            _forces(p, n, tab, coil_xy, cur, smom, pair, consts, Fn, ch, maxima)


# -- the simulation -----------------------------------------------------------


def _polarity(polarity, K: int) -> np.ndarray:
    pol = np.ones(K) if polarity is None else np.asarray(polarity, dtype=float).reshape(-1)
    if pol.shape != (K,) or not np.all(np.abs(pol) == 1):
        raise BadInput(f"polarity must be +1 or -1 for each of the {K} robots, got {np.asarray(polarity).tolist()}")
    return pol


def _check_inputs(sim: Simulator, start, currents, durations, polarity, rollouts):
    start = np.asarray(start, dtype=float)
    currents = np.asarray(currents, dtype=float)
    if start.ndim == 2:
        per_rollout = currents.shape[1] if currents.ndim == 3 else 1
        start = np.broadcast_to(start, (rollouts or per_rollout, *start.shape))
    if start.ndim != 3 or start.shape[2] != 2 or start.shape[1] < 1:
        raise BadInput(f"start must have shape (robots, 2) or (rollouts, robots, 2), got {start.shape}")
    N, K = start.shape[:2]
    C = sim.coils.n_coils
    durations = np.atleast_1d(np.asarray(durations, dtype=float))
    if currents.ndim == 1:
        currents = currents[None]
    if currents.shape not in ((durations.size, C), (durations.size, N, C)):
        raise BadInput(
            f"currents must be board-level, shape (phases, coils) = ({durations.size}, {C}) or "
            f"(phases, rollouts, coils) = ({durations.size}, {N}, {C}), got {currents.shape}; "
            "compose per-robot patterns with board_currents"
        )
    if np.any(durations < 0):
        raise BadInput(f"phase durations must be non-negative, got {durations.tolist()}")
    if np.any(np.abs(currents) > sim.coils.max_current * (1 + 1e-9)):
        raise BadInput(
            f"coil currents must be within +-{sim.coils.max_current} A, got up to {np.abs(currents).max():.3g} A"
        )
    pol = _polarity([sim.robot.polarity] * K if polarity is None else polarity, K)
    D = sim.robot.magnet.diameter
    gap = np.linalg.norm(start[:, :, None] - start[:, None], axis=-1) + np.eye(K) * D
    if np.any(gap < D * (1 - OVERLAP_TOL)):
        n, i, j = np.argwhere(gap < D * (1 - OVERLAP_TOL))[0]
        raise BadInput(
            f"robots {i} and {j} start {gap[n, i, j] * 1e3:.3f} mm apart (rollout {n}), closer than the "
            f"magnet diameter {D * 1e3:.3f} mm: hard discs cannot overlap; start them farther apart"
        )
    return start, currents, durations, pol


def _draw_noise(sim, start, C, noise, rng, moment, current_factor):
    # the single-robot simulator's draws, in its order, with a robot axis
    N, K = start.shape[:2]
    if noise.gap_spread > 0 or noise.kinetic_friction is not None or noise.static_friction is not None:
        raise BadInput("several robots are simulated at the nominal gap and friction: a noise with gap_spread or "
                       "friction ranges (a rig prior) applies to one robot (Simulator.run) only")
    pos = start + noise.start_sigma * rng.standard_normal((N, K, 2))
    cur_factor = 1 + noise.current_sigma * rng.standard_normal((N, C))
    drawn = sim.robot.moment * (1 + noise.moment_sigma * rng.standard_normal((N, K)))
    m = drawn if moment is None else np.broadcast_to(np.asarray(moment, dtype=float), (N, K))
    if current_factor is not None:
        cur_factor = np.broadcast_to(np.asarray(current_factor, dtype=float), (N, C))
    return np.ascontiguousarray(pos), cur_factor, np.ascontiguousarray(m, dtype=float)


def _pair_args(sim: Simulator, pair_force) -> tuple:
    D = sim.robot.magnet.diameter
    if pair_force is False:
        return (False, D, 1.0, np.zeros((1, 4)), 0.0)
    pt = pair_force if isinstance(pair_force, PairTable) else pair_table(sim.robot.magnet)
    if pt.diameter != D:
        raise BadInput(f"pair table is for a {pt.diameter} m magnet, the simulator's robot is {D} m")
    return (True, D, pt.u_step, pt.coef, pt.tail)


def run_robots(
    sim: Simulator,
    start,
    currents,
    durations,
    *,
    polarity=None,
    pair_force: bool | PairTable = True,
    rollouts: int | None = None,
    noise: Noise = NO_NOISE,
    seed=None,
    record_every: int | None = None,
    moment=None,
    current_factor=None,
) -> MultiRollout:
    """Simulate ``K`` robots together through phases of board-level coil currents.

    Parameters
    ----------
    sim : Simulator
        Board, magnet, drag, friction and time step (shared by every robot).
    start : array_like, shape (K, 2) or (N, K, 2)
        Start positions, m; no two closer than the magnet diameter.
    currents : array_like, shape (P, C) or (P, N, C)
        Current of every board coil (``C = sim.coils.n_coils``, flat index
        order) in each phase, shared or per rollout, A (positive attracts a
        north-up magnet).  Compose robots' patterns with :func:`board_currents`.
    durations : array_like, shape (P,)
        Length of each phase, s (rounded to whole steps, as the single-robot simulator).
    polarity : array_like, shape (K,), optional
        +1 (north up) or -1 (flipped) per robot; default the simulator
        robot's polarity (north up unless its board file says otherwise).
    pair_force : bool or PairTable
        Magnet-magnet forces: ``True`` uses the magnet's shipped table,
        ``False`` turns them off (contacts are still hard).
    rollouts : int, optional
        Number of rollouts when ``start`` is ``(K, 2)`` (default: from
        per-rollout currents, else 1).
    noise, seed, record_every, moment, current_factor
        As :meth:`Simulator.run`, with a robot axis: ``moment`` (N, K) and
        ``current_factor`` (N, C) replace the drawn ones.

    Returns
    -------
    MultiRollout
    """
    rng = np.random.default_rng(seed)
    start, currents, durations, pol = _check_inputs(sim, start, currents, durations, polarity, rollouts)
    N, K = start.shape[:2]
    pos, cur_factor, m = _draw_noise(sim, start, sim.coils.n_coils, noise, rng, moment, current_factor)
    start_pos = pos.copy()
    smom = np.ascontiguousarray(m * pol[None, :])
    kernel = _kernel_constants(sim, pair_force)
    maxima = np.empty((3, N, K))
    maxima[0] = -np.inf
    maxima[1:] = 0.0
    records = (maxima, np.zeros((N, K), dtype=np.bool_),
               (np.zeros((N, K, K), np.bool_), np.zeros((N, K, K), np.int64), np.full((N, K, K), np.inf),
                np.zeros((N, K, K)), np.full((N, K, K), np.inf)),
               np.zeros(N, dtype=np.int64))
    _start(pos, sim.robot.magnet.diameter, records[2], records[3])
    path, times = _step_phases(sim, pos, currents, durations, cur_factor, smom, kernel, records, noise, rng,
                               record_every)
    if records[3].any():
        raise CoilbotError(
            f"the hard-disc rule could not separate the robots of {int(np.count_nonzero(records[3]))} rollouts "
            f"in {MAX_SWEEPS} sweeps, or a step needed more than {MAX_SUBSTEPS} sub-steps; use a smaller time step"
        )
    lost = records[1] | np.any(np.abs(pos) > sim.coils.half_extent + sim.coils.pitch / 4, axis=2)
    _, count, first, ctime, min_sep = records[2]
    return MultiRollout(
        final=pos, start=start_pos, max_lift=maxima[0], max_torque_ratio=maxima[1],
        max_gravity_torque_ratio=maxima[2], lost=lost, moment=m, polarity=pol,
        contact_count=count + np.swapaxes(count, 1, 2), first_contact_time=np.minimum(first, np.swapaxes(first, 1, 2)),
        contact_time=ctime + np.swapaxes(ctime, 1, 2),
        min_separation=np.sqrt(np.minimum(min_sep, np.swapaxes(min_sep, 1, 2))),
        path=np.array(path) if record_every else None, times=np.array(times) if record_every else None,
    )


def _kernel_constants(sim: Simulator, pair_force) -> tuple:
    if sim.static_friction != sim.friction or sim.current_scale != 1.0:
        # the compiled multi-robot kernel models kinetic friction only and commanded currents as delivered
        raise BadInput("several robots are simulated with kinetic friction only and unscaled currents; got "
                       f"static_friction {sim.static_friction!r} (kinetic {sim.friction!r}) and current_scale "
                       f"{sim.current_scale!r}: use a rig without them for multi-robot runs")
    table = sim.table
    tab = (table._coeffs_last, float(table.axis[0]), table.step, table.extent, table.height,
           mu_0 * table.moment_c / (4 * np.pi))
    consts = np.array([sim.robot.weight, sim.robot.magnet.radius, sim.robot.restoring_torque])
    return tab, _pair_args(sim, pair_force), consts


def _step_phases(sim, pos, currents, durations, cur_factor, smom, kernel, records, noise, rng, record_every):
    # Every phase in compiled blocks of steps; positions recorded as Simulator.run records them.
    tab, pair, consts = kernel
    maxima, lost, contact, unresolved = records
    N, K, C = pos.shape[0], pos.shape[1], sim.coils.n_coils
    F = np.zeros((N, K, 3))
    stray_x, stray_y = sim.coils.half_extent + sim.coils.pitch / 2
    motion = (sim.dt, sim.drag, sim.friction, stray_x, stray_y, noise.diffusion > 0)
    path, times, t, step_no = [], [], 0.0, 0
    for k in range(durations.size):
        act = np.flatnonzero(np.any(currents[k].reshape(-1, C) != 0, axis=0))  # driven coils only
        cur = np.ascontiguousarray(np.broadcast_to(currents[k], (N, C))[:, act] * cur_factor[:, act])
        coil_xy = np.ascontiguousarray(sim.coils.coil_centres[act])
        _observe(pos, tab, coil_xy, cur, smom, pair, consts, F, maxima)
        left = int(round(durations[k] / sim.dt))
        while left > 0:
            if record_every and step_no % record_every == 0:
                path.append(pos.copy())
                times.append(t)
            block = min(left, MAX_BLOCK, record_every - step_no % record_every if record_every else MAX_BLOCK)
            kick = (noise.diffusion * np.sqrt(sim.dt) * rng.standard_normal((block, N, K, 2)) if motion[-1]
                    else np.zeros((1, 1, 1, 2)))
            _advance(pos, F, block, t, motion, tab, coil_xy, cur, smom, pair, consts, kick, maxima, lost, contact,
                     unresolved)
            for _ in range(block):
                t += sim.dt  # summed step by step, as Simulator.run does
            step_no += block
            left -= block
    if record_every:
        path.append(pos.copy())
        times.append(t)
    return path, times


# -- composing robots' patterns into board frames -------------------------------


def _robot_schedules(n_coils, coil_index, currents, durations, polarity):
    # each robot's coil indices, polarity-signed currents and phase end times, checked
    K = len(coil_index)
    if not (len(currents) == len(durations) == K) or K == 0:
        raise BadInput(f"one coil index, current table and duration list per robot, got "
                       f"{len(coil_index)}, {len(currents)}, {len(durations)}")
    pol = _polarity(polarity, K)
    idx, amps, ends = [], [], []
    for k in range(K):
        i = np.asarray(coil_index[k], dtype=np.int64).reshape(-1)
        a = np.asarray(currents[k], dtype=float).reshape(-1, i.size)
        d = np.asarray(durations[k], dtype=float).reshape(-1)
        if a.shape[0] != d.size or np.any(d < 0) or np.any((i < 0) | (i >= n_coils)):
            raise BadInput(f"robot {k}: currents {a.shape} need one row per phase ({d.size}), durations >= 0 "
                           f"and coil indices in 0..{n_coils - 1}")
        idx.append(i)
        amps.append(a * pol[k])
        ends.append(np.cumsum(d))
    return idx, amps, ends


def board_currents(n_coils: int, coil_index, currents, durations, *, polarity=None, tol: float = 1e-9):
    """Superpose per-robot coil patterns into board-level currents on one phase schedule.

    Each robot's pattern drives its own coils through its own phases; the
    board applies one current per coil.  The phases of all robots are merged
    on the union of their phase boundaries; a pattern shorter than the
    longest keeps its last phase (a move's last phase holds its target).  A
    flipped robot's currents are sign-inverted.  A coil listed in two
    patterns must carry the same current in both wherever they overlap in
    time (it is then driven once); a coil a pattern lists at 0 A is claimed
    too (the pattern needs it off).  Idle robots are held by passing their
    waypoint's hold pattern (``coilbot.actuation.pattern_for_move(board,
    waypoint, "STAY")``) like any other robot's; physics does not import
    actuation, so callers build the patterns.

    Parameters
    ----------
    n_coils : int
        Coils on the board (``CoilArray.n_coils``).
    coil_index : sequence of array_like, shape (J_k,)
        Flat board index of each robot's coils (``CoilArray.coil_index``).
    currents : sequence of array_like, shape (P_k, J_k)
        Each robot's currents per phase, A.
    durations : sequence of array_like, shape (P_k,)
        Each robot's phase lengths, s.
    polarity : array_like, shape (K,), optional
        +1 or -1 per robot (default all +1).
    tol : float
        Phase boundaries closer than this are one boundary, s; currents
        closer than this (A) are equal.

    Returns
    -------
    board : ndarray, shape (P, n_coils)
        Current of every coil in each merged phase, A.
    durations : ndarray, shape (P,)
        Merged phase lengths, s.  Keep pattern durations multiples of the
        simulator step: the simulator rounds each phase to whole steps.

    Raises
    ------
    BadInput
        When two robots drive one coil with different currents at the same time.
    """
    idx, amps, ends = _robot_schedules(n_coils, coil_index, currents, durations, polarity)
    K = len(idx)
    cuts = np.unique(np.concatenate([[0.0], *ends]))
    cuts = cuts[np.concatenate([[True], np.diff(cuts) > tol])]
    if len(cuts) < 2:
        return np.zeros((0, n_coils)), np.zeros(0)
    mids = 0.5 * (cuts[:-1] + cuts[1:])
    board = np.zeros((len(mids), n_coils))
    owner = np.full((len(mids), n_coils), -1)
    for k in range(K):
        phase = np.minimum(np.searchsorted(ends[k], mids, side="right"), len(ends[k]) - 1)
        rows = amps[k][phase]  # (P, J_k)
        claimed = owner[:, idx[k]] >= 0
        clash = claimed & (np.abs(board[:, idx[k]] - rows) > tol)
        if clash.any():
            p, j = np.argwhere(clash)[0]
            raise BadInput(
                f"robots {owner[p, idx[k][j]]} and {k} drive coil {idx[k][j]} with different currents "
                f"({board[p, idx[k][j]]:.3g} A and {rows[p, j]:.3g} A) at t = {mids[p]:.3f} s: "
                "these moves cannot share a phase"
            )
        board[:, idx[k]] = rows
        owner[:, idx[k]] = k
    return board, np.diff(cuts)


# -- two free robots in the oil -------------------------------------------------


def free_drift(sim: Simulator, separation: float, *, polarity=(1, 1), duration: float = 2.0,
               record_every: int = 5, pair_force: bool | PairTable = True) -> tuple[np.ndarray, np.ndarray]:
    """Separation of two unheld robots (no coil current) against time.

    The two robots start ``separation`` apart across the board's centre and
    move only under their mutual force: like poles drift apart, unlike
    poles close until they touch (and then stay in contact).  Overdamped,
    ``d' = 2 f(d) / drag``; for point dipoles ``d^5 = d0^5 +- 10 k t / drag``
    with ``k = 3 mu0 m^2 / (4 pi)``.  Two N52 robots 15 mm apart separate at
    6.0 mm/s and are 20 mm apart after 1.62 s (the point-dipole law: 1.66 s);
    unlike ones touch after 0.49 s (thin N50: 2.3 mm/s, 4.2 s, 1.26 s).

    Parameters
    ----------
    sim : Simulator
        Board, magnet, drag, time step.
    separation : float
        Initial centre distance, m.
    polarity : (int, int)
        The two robots' polarities.
    duration : float
        Simulated time, s.
    record_every : int
        Steps between samples.
    pair_force : bool or PairTable
        As :func:`run_robots`.

    Returns
    -------
    times : ndarray, shape (T,)
        s.
    separation : ndarray, shape (T,)
        Centre distance, m.
    """
    start = np.array([[-separation / 2, 0.0], [separation / 2, 0.0]])
    roll = run_robots(sim, start, np.zeros((1, sim.coils.n_coils)), [duration], polarity=polarity,
                      record_every=record_every, pair_force=pair_force)
    return roll.times, np.linalg.norm(roll.path[:, 0, 1] - roll.path[:, 0, 0], axis=-1)
