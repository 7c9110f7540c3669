"""Fit a rig's physical parameters to closed-loop logs by least squares.

A closed-loop log (``coilbot run --log DIR``) holds the commanded coil
phases (``phases.csv``: loop step, start time, duration, the coils' currents)
and the tracked positions (``frames.csv``: loop step, time, x, y).  Each loop
step is one *segment*: the simulator starts it at the position tracked when
its first phase began, runs its phases, and predicts the position at every
frame tracked during them (time counted from the start of its first
phase).  The residuals, predicted minus tracked, are
minimised over the gap, the drag, the kinetic friction (static taken equal)
and the current scale with :func:`scipy.optimize.least_squares`; the
uncertainties are the square roots of the diagonal of
``s^2 (J^T J)^-1`` at the optimum (``s^2`` the residual variance).

**What a single-robot log cannot tell apart.**  Every magnetic force is the
product of the magnet's moment and the coil current, so the two enter only
as that product: the fit returns the current scale with the moment held at
``moment_scale`` (the datasheet's, 1, unless given).  Drag and force scale
are told apart only through friction, whose normal force contains the
magnet's known weight; on a frictionless rig only their ratio is measured.

Starting each segment from a tracked position makes the fit robust to a
move that fails (the error does not propagate), at the price of an
errors-in-variables bias from the tracking noise of that start, which a
centre -> corner move (it starts on a hilltop) amplifies.  The quoted
uncertainties are the formal least-squares ones and leave that bias out:
on 60 s of synthetic data with 0.02 mm tracking noise (gap 0.52 mm, drag
0.14, friction 0.12, current 0.92) the fit gave 0.544 +- 0.003 mm,
0.1446 +- 0.0007, 0.1155 +- 0.0006 and 0.934 +- 0.004: inside 5 % (and
the gap inside 0.05 mm), but several formal sigmas off.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, replace

import numpy as np

from coilbot.errors import BadInput
from coilbot.physics.rig import Rig
from coilbot.physics.simulator import Simulator

#: Fitted parameters, in order.
FITTED = ("gap", "drag", "kinetic_friction", "current_scale")


@dataclass(frozen=True)
class RigLog:
    """One closed-loop log: commanded phases and tracked frames.

    Attributes
    ----------
    phase_step, phase_time, phase_duration : ndarray, shape (K,)
        Loop step, start time (s) and duration (s) of each phase.
    phase_coils : list of dict
        ``{(i, j): amperes}`` of the coils driven in each phase (1-based).
    frame_step, frame_time : ndarray, shape (F,)
        Loop step and time (s) of each tracked frame.
    frame_xy : ndarray, shape (F, 2)
        Tracked position, m.
    """

    phase_step: np.ndarray
    phase_time: np.ndarray
    phase_duration: np.ndarray
    phase_coils: list
    frame_step: np.ndarray
    frame_time: np.ndarray
    frame_xy: np.ndarray


def phases_csv(rows) -> str:
    """``phases.csv`` text from ``(step, time_s, duration_s, currents (n, n) A)`` rows."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["step", "time_s", "duration_s", "coils"])
    for step, t, dur, grid in rows:
        on = np.argwhere(np.asarray(grid) != 0)
        w.writerow([step, f"{t:.6f}", f"{dur:.6f}",
                    " ".join(f"{i + 1}:{j + 1}:{float(grid[i, j])!r}" for i, j in on)])
    return buf.getvalue()


def frames_csv(rows) -> str:
    """``frames.csv`` text from ``(step, time_s, xy m or None)`` rows (untracked frames are skipped)."""
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(["step", "time_s", "x_mm", "y_mm"])
    for step, t, xy in rows:
        if xy is not None:
            w.writerow([step, f"{t:.6f}", f"{xy[0] * 1e3:.6f}", f"{xy[1] * 1e3:.6f}"])
    return buf.getvalue()


def _rows(text: str, name: str, header: list[str]) -> list[list[str]]:
    rows = list(csv.reader(io.StringIO(text)))
    if not rows or rows[0] != header:
        raise BadInput(f"{name}: expected the header {','.join(header)}, got {','.join(rows[0]) if rows else 'nothing'}"
                       " (write logs with `coilbot run --log DIR`)")
    return rows[1:]


def parse_log(phases_text: str, frames_text: str, name: str = "log") -> RigLog:
    """A :class:`RigLog` from the text of ``phases.csv`` and ``frames.csv``."""
    steps, times, durs, coils = [], [], [], []
    try:
        for row in _rows(phases_text, f"{name}/phases.csv", ["step", "time_s", "duration_s", "coils"]):
            steps.append(int(row[0]))
            times.append(float(row[1]))
            durs.append(float(row[2]))
            coils.append({(int(i), int(j)): float(a) for i, j, a in (c.split(":") for c in row[3].split())})
        fs, ft, fxy = [], [], []
        for row in _rows(frames_text, f"{name}/frames.csv", ["step", "time_s", "x_mm", "y_mm"]):
            fs.append(int(row[0]))
            ft.append(float(row[1]))
            fxy.append((float(row[2]) * 1e-3, float(row[3]) * 1e-3))
    except (ValueError, IndexError) as exc:
        raise BadInput(f"{name}: a row does not parse ({exc}); expected numbers and coils as i:j:amperes") from None
    return RigLog(np.array(steps, int), np.array(times), np.array(durs), coils, np.array(fs, int), np.array(ft),
                  np.array(fxy, dtype=float).reshape(-1, 2))


@dataclass(frozen=True)
class _Batch:
    # segments sharing one phase schedule, simulated together (one robot each)
    durations: np.ndarray  # (P,)
    start: np.ndarray  # (R, 2)
    coil_xy: np.ndarray  # (R, J, 2)
    currents: np.ndarray  # (P, R, J)
    robot: np.ndarray  # (M,) robot of each observed frame
    rel_time: np.ndarray  # (M,) its time since the segment's start, s
    observed: np.ndarray  # (M, 2) tracked position, m


def _segments(logs: list[RigLog], coils) -> list[_Batch]:
    # one segment per loop step with phases and a tracked start; grouped by schedule
    groups: dict[tuple, list] = {}
    for log in logs:
        for step in np.unique(log.phase_step):
            k = np.flatnonzero(log.phase_step == step)
            t0, t1 = log.phase_time[k[0]], log.phase_time[k[-1]] + log.phase_duration[k[-1]]
            # the step's observation: taken just before its first phase (on hardware, a little before)
            before = np.flatnonzero((log.frame_step == step) & (log.frame_time <= t0 + 1e-6))[-1:]
            inside = np.flatnonzero((log.frame_time > t0 + 1e-6) & (log.frame_time <= t1 + 1e-6))
            if len(before) == 0 or len(inside) == 0:
                continue
            ij = sorted({c for kk in k for c in log.phase_coils[kk]})
            amps = np.array([[log.phase_coils[kk].get(c, 0.0) for c in ij] for kk in k]).reshape(len(k), len(ij))
            seg = (log.frame_xy[before[0]], ij, amps, log.frame_time[inside] - t0, log.frame_xy[inside])
            groups.setdefault(tuple(np.round(log.phase_duration[k], 9)), []).append(seg)
    batches = []
    for sched, segs in sorted(groups.items()):
        J = max(1, max(len(s[1]) for s in segs))
        xy = np.zeros((len(segs), J, 2))
        cur = np.zeros((len(sched), len(segs), J))
        for r, (_, ij, amps, _, _) in enumerate(segs):
            if ij:
                xy[r, : len(ij)] = coils.coil_xy([i for i, _ in ij], [j for _, j in ij])
                cur[:, r, : len(ij)] = amps
        robot = np.concatenate([np.full(len(s[3]), r) for r, s in enumerate(segs)])
        batches.append(_Batch(np.array(sched), np.array([s[0] for s in segs]), xy, cur, robot,
                              np.concatenate([s[3] for s in segs]), np.concatenate([s[4] for s in segs])))
    if not batches:
        raise BadInput("the logs hold no loop step with a tracked start and a frame during its phases; "
                       "record with `coilbot run --log DIR --frame-interval 0.1`")
    return batches


def predict(sim: Simulator, batch: _Batch, gap_offset: float) -> np.ndarray:
    """Simulated positions (M, 2) at the batch's observed frames, m."""
    roll = sim.run(batch.start, batch.coil_xy, batch.currents, batch.durations, record_every=1,
                   gap_offset=np.full(len(batch.start), gap_offset))
    t = np.clip(batch.rel_time / sim.dt, 0, len(roll.times) - 1)
    lo = np.floor(t).astype(int)
    hi = np.minimum(lo + 1, len(roll.times) - 1)
    f = (t - lo)[:, None]
    return (1 - f) * roll.path[lo, batch.robot] + f * roll.path[hi, batch.robot]


@dataclass(frozen=True)
class CalibrationResult:
    """A fitted rig, the parameters' one-sigma uncertainties and the fit's residual.

    Attributes
    ----------
    rig : Rig
    uncertainty : dict
        One standard deviation of each name in :data:`FITTED`, SI units.
    rms_residual : float
        Root mean square of predicted minus tracked position per axis, m.
    frames : int
        Tracked frames fitted.
    """

    rig: Rig
    uncertainty: dict
    rms_residual: float
    frames: int


def _rig_of(x: np.ndarray, base: Rig) -> Rig:
    return replace(base, gap=base.gap + x[0] * 1e-3, drag=x[1] * 0.1, kinetic_friction=x[2],
                   static_friction=x[2], current_scale=x[3])


def calibrate(logs: list[RigLog], sim: Simulator, *, base: Rig = Rig()) -> CalibrationResult:
    """Least-squares fit of gap, drag, kinetic friction and current scale (see the module docstring).

    Parameters
    ----------
    logs : list of RigLog
    sim : Simulator
        Built at ``base``'s gap with ``gap_span`` wide enough for the fit (the
        gap is searched within ``base.gap +- 0.98 gap_span``); its robot's
        moment is the one held fixed.
    base : Rig
        Starting point (and the moment scale and camera numbers kept).

    Returns
    -------
    CalibrationResult
    """
    from scipy.optimize import least_squares

    if sim.gap_span <= 0:
        raise BadInput("calibration fits the gap: build the simulator with gap_span > 0")
    batches = _segments(logs, sim.coils)
    observed = np.concatenate([b.observed for b in batches]).ravel()

    def residual(x):
        s = replace(sim, drag=x[1] * 0.1, friction=x[2], static_friction=x[2], current_scale=x[3])
        return np.concatenate([predict(s, b, x[0] * 1e-3).ravel() for b in batches]) - observed

    span = 0.98 * sim.gap_span * 1e3
    x0 = np.array([0.0, base.drag / 0.1, base.kinetic_friction, base.current_scale])
    fit = least_squares(residual, x0, bounds=([-span, 0.05, 0.0, 0.2], [span, 20.0, 1.0, 5.0]), diff_step=1e-4,
                        x_scale=[0.1, 0.1, 0.02, 0.05])
    dof = max(fit.fun.size - x0.size, 1)
    s2 = float(fit.fun @ fit.fun) / dof
    try:
        cov = np.linalg.inv(fit.jac.T @ fit.jac) * s2
        sd = np.sqrt(np.abs(np.diag(cov)))
    except np.linalg.LinAlgError:
        sd = np.full(x0.size, np.inf)
    units = np.array([1e-3, 0.1, 1.0, 1.0])
    return CalibrationResult(rig=_rig_of(fit.x, replace(base, gap=sim.robot.gap)),
                             uncertainty=dict(zip(FITTED, (sd * units).tolist())),
                             rms_residual=float(np.sqrt(s2 * dof / fit.fun.size)), frames=observed.size // 2)
