"""Calibration: a rig's parameters recovered from synthetic closed-loop logs of known parameters."""

import numpy as np
import pytest

from coilbot.actuation import pattern_for_move
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, CoilArray, Lattice
from coilbot.physics.calibrate import calibrate, frames_csv, parse_log, phases_csv
from coilbot.physics.rig import Rig
from coilbot.physics.table import TableSpec

#: A coarse table keeps the three gap tables cheap to build; the fit and the data share it.
SPEC = TableSpec(step=0.4e-3, extent=10.4e-3)
SPAN = 0.3e-3
FRAME = 0.1
DT = 5e-3  # the data and the fit share the step; 5 ms keeps the fit's many rollouts quick


def synthetic_log(true: Rig, n: int, seconds: float, seed: int, nominal_gap: float):
    """``(phases.csv, frames.csv)`` text of a random walk of moves on the simulated rig ``true``.

    The robot's motion is continuous across moves; frames every FRAME s carry
    Gaussian tracking noise of ``true.tracking_sigma``.
    """
    rng = np.random.default_rng(seed)
    arr, lat = CoilArray(n), Lattice(n)
    sim = Rig(gap=nominal_gap, drag=true.drag, kinetic_friction=true.kinetic_friction,
              static_friction=true.static_friction, current_scale=true.current_scale).simulator(
        arr, spec=SPEC, gap_span=SPAN, dt=DT)
    offset = np.array([true.gap - nominal_gap])
    point = (2 * n - 1, 2 * n - 1)
    xy = lat.position(*point)
    t, step, phases, frames = 0.0, 0, [], []

    def track(p):
        return p + true.tracking_sigma * rng.standard_normal(2)

    frames.append((0, 0.0, track(xy)))
    while t < seconds:
        actions = [a for a in WAYPOINT_ACTIONS[:4] if lat.contains(*lat.step(*point, a))]
        action = actions[rng.integers(len(actions))]
        pat = pattern_for_move(arr, point, action)
        grids = pat.as_grid(n)
        t0 = t
        for grid, dur in zip(grids, pat.durations):
            phases.append((step, t, float(dur), grid))
            t += float(dur)
        on = np.argwhere(np.any(grids != 0, axis=0))
        roll = sim.run(xy, arr.coil_xy(on[:, 0] + 1, on[:, 1] + 1), grids[:, on[:, 0], on[:, 1]], pat.durations,
                       record_every=1, gap_offset=offset)
        for k in range(1, int(np.floor((t - t0) / FRAME + 1e-9)) + 1):
            i = int(round(k * FRAME / sim.dt))
            frames.append((step, t0 + k * FRAME, track(roll.path[min(i, len(roll.times) - 1), 0])))
        xy = roll.final[0]
        step += 1
        point = lat.nearest_waypoint(xy)
        frames.append((step, t, track(xy)))
    return phases_csv(phases), frames_csv(frames)


def test_calibration_recovers_known_parameters_from_60_s():
    # Known rig, away from the nominal starting point in every fitted parameter.
    true = Rig(gap=0.52e-3, drag=0.14, kinetic_friction=0.12, static_friction=0.12, current_scale=0.92,
               tracking_sigma=0.02e-3)
    nominal_gap = 0.4e-3
    log = parse_log(*synthetic_log(true, 4, 60.0, seed=3, nominal_gap=nominal_gap))
    assert log.frame_time[-1] >= 60.0
    sim = Rig(gap=nominal_gap).simulator(CoilArray(4), spec=SPEC, gap_span=SPAN, dt=DT)
    res = calibrate([log], sim)
    fit = res.rig
    assert abs(fit.gap - true.gap) < 0.05e-3
    for name in ("drag", "kinetic_friction", "current_scale"):
        assert getattr(fit, name) == pytest.approx(getattr(true, name), rel=0.05), name
    # the residual is the tracking noise, amplified where a segment starts from a noisy tracked point on a
    # hilltop (centre -> corner moves start on one); a wrong model leaves residuals of 0.1 mm and more
    assert true.tracking_sigma < res.rms_residual < 4 * true.tracking_sigma
    assert all(0 < res.uncertainty[k] < np.inf for k in res.uncertainty)


def test_log_text_round_trips():
    grid = np.zeros((4, 4))
    grid[0, 1] = -0.5
    text = phases_csv([(2, 1.5, 0.25, grid)])
    log = parse_log(text, frames_csv([(2, 1.5, np.array([1e-3, -2e-3])), (2, 1.6, None)]))
    assert log.phase_coils == [{(1, 2): -0.5}]
    assert log.phase_duration.tolist() == [0.25]
    np.testing.assert_allclose(log.frame_xy, [[1e-3, -2e-3]])


def test_log_with_the_wrong_header_is_bad_input():
    with pytest.raises(BadInput, match="header"):
        parse_log("step,time\n", "step,time_s,x_mm,y_mm\n")
