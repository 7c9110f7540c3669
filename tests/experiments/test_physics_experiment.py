"""Pieces of the physics experiment that are cheap to check."""

import numpy as np

from coilbot.experiments.physics import GOAL, START, _pressed_scale, planned_path
from coilbot.layout import CoilArray, Lattice
from coilbot.physics.simulator import Simulator


def test_planned_path_is_a_legal_diagonal_walk_from_138_to_85():
    lat = Lattice(11)
    pts = planned_path()
    assert lat.waypoint_number(*pts[0]) == START and lat.waypoint_number(*pts[-1]) == GOAL
    steps = np.abs(np.diff(np.array(pts), axis=0))
    assert np.all(steps == 1)
    # |dr| = 4 and |dc| = 14 between (11, 21) and (7, 7): at least 14 diagonal moves
    assert len(pts) - 1 >= 14


def test_interior_patterns_stay_pressed_at_full_current():
    sim = Simulator(CoilArray(5))
    assert _pressed_scale(sim, (5, 5), "NE") == 1.0
    assert _pressed_scale(sim, (6, 6), "NW") == 1.0
