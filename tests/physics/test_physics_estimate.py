"""The physics-estimated waypoint MDP: rows sum to 1, counts reproduce, intervals bracket."""

import numpy as np
import pytest

from coilbot.actuation.estimate import wilson_interval
from coilbot.errors import BadInput
from coilbot.layout import WAYPOINT_ACTIONS, Lattice
from coilbot.mdp.physics import physics_mdp


@pytest.fixture(scope="module")
def est():
    return physics_mdp(4, rollouts=20, seed=3)


def test_rows_sum_to_one_and_shapes(est):
    mdp = est.mdp
    assert mdp.n_states == 42 and mdp.states[-1] == "off"
    assert mdp.actions == WAYPOINT_ACTIONS
    sums = np.asarray(mdp.transitions.sum(axis=1)).ravel()
    np.testing.assert_allclose(sums, 1.0, atol=1e-12)
    assert est.outcomes.counts.shape == (42, 5, 42)
    p = est.outcomes.probabilities
    np.testing.assert_allclose(p[:41].sum(axis=2), 1.0, atol=1e-12)
    assert np.all(est.outcomes.trials[est.outcomes.simulated] == 20)


def test_counts_reproduce_with_the_same_seed(est):
    again = physics_mdp(4, rollouts=20, seed=3)
    np.testing.assert_array_equal(again.outcomes.counts, est.outcomes.counts)
    other = physics_mdp(4, rollouts=20, seed=4)
    assert other.outcomes.counts.sum() == est.outcomes.counts.sum()


def test_estimated_rows_match_the_mdp_and_the_interval_brackets_them(est):
    lat = Lattice(4)
    mdp = est.mdp
    P = mdp.dense_P()  # (A, S, S)
    goal = mdp.state_index(lat.waypoint_number(1, 1))
    for s in range(41):
        if s == goal:
            continue
        for a in range(5):
            if est.outcomes.simulated[s, a]:
                np.testing.assert_allclose(P[a, s], est.outcomes.probabilities[s, a], atol=1e-12)
    p = est.outcomes.probabilities
    assert np.all(est.outcomes.ci_low <= p + 1e-12) and np.all(p <= est.outcomes.ci_high + 1e-12)


def test_interior_moves_succeed_and_off_lattice_moves_are_lost_by_rule(est):
    lat = Lattice(4)
    s = lat.waypoint_number(3, 3) - 1  # centre of coil (2, 2)
    for a, target in (("NE", (2, 4)), ("SW", (4, 2)), ("STAY", (3, 3))):
        ai = WAYPOINT_ACTIONS.index(a)
        assert est.outcomes.counts[s, ai, lat.waypoint_number(*target) - 1] == 20
    k = lat.waypoint_number(0, 0) - 1
    ai = WAYPOINT_ACTIONS.index("NW")
    assert not est.outcomes.simulated[k, ai] and est.outcomes.trials[k, ai] == 0
    assert est.outcomes.probabilities[k, ai, 41] == 1.0 and est.outcomes.ci_low[k, ai, 41] == 1.0


def test_wilson_interval_by_hand():
    # k = 8 of n = 10, z = 1.96: centre (0.8 + 0.1921) / 1.3842 = 0.7167,
    # half 1.96 / 1.3842 * sqrt(0.016 + 0.00960) = 0.2266 -> [0.4902, 0.9433]
    lo, hi = wilson_interval(8, 10)
    assert float(lo) == pytest.approx(0.4902, abs=2e-4)
    assert float(hi) == pytest.approx(0.9433, abs=2e-4)
    lo0, hi0 = wilson_interval(0, 0)
    assert (float(lo0), float(hi0)) == (0.0, 1.0)


def test_wilson_interval_equals_the_closed_form_on_every_count():
    # Wilson (1927): (p + z²/2n ± z sqrt(p(1-p)/n + z²/4n²)) / (1 + z²/n),
    # z = Φ⁻¹(0.975); scipy's binomtest computes it in Newcombe's form.
    z = 1.959963984540054
    n = np.arange(1, 61)[:, None]
    k = np.arange(61)[None, :]
    k, n = np.broadcast_arrays(k, n)
    k, n = k[k <= n], n[k <= n]
    p = k / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z / (1 + z**2 / n) * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2))
    lo, hi = wilson_interval(k, n)
    np.testing.assert_allclose(lo, np.clip(centre - half, 0, 1), rtol=0, atol=1e-12)
    np.testing.assert_allclose(hi, np.clip(centre + half, 0, 1), rtol=0, atol=1e-12)
    # a table of counts keeps its shape; a wider level gives a wider interval
    lo3, hi3 = wilson_interval(np.array([[[3, 0], [5, 5]]]), np.array([[[5], [5]]]))
    assert lo3.shape == (1, 2, 2) and hi3[0, 0, 1] < 1 and lo3[0, 1, 0] == lo3[0, 1, 1]
    lo99, hi99 = wilson_interval(8, 10, confidence_level=0.99)
    assert lo99 < 0.4902 and hi99 > 0.9433
    with pytest.raises(BadInput, match="0 <= k <= n"):
        wilson_interval(11, 10)


def test_obstacles_and_goal_pass_through_to_the_builder():
    lat = Lattice(4)
    blocked = lat.waypoint_number(4, 4)
    est = physics_mdp(4, rollouts=5, seed=0, obstacles=(blocked,), goal=lat.waypoint_number(5, 5))
    mdp = est.mdp
    assert mdp.terminal[mdp.state_index(blocked)] and mdp.terminal[mdp.state_index(lat.waypoint_number(5, 5))]
    # from (3, 3) the SE move would land on the obstacle: the builder keeps the robot in place
    s, a = mdp.state_index(lat.waypoint_number(3, 3)), mdp.action_index("SE")
    succ, prob, _ = mdp.successors(s, a)
    assert list(succ) == [s] and list(prob) == [1.0]
    # counts are physics only: the rollouts still land on the blocked waypoint
    assert est.outcomes.counts[s, a, blocked - 1] == 5


def test_edge_moves_have_their_own_schedules_and_succeed(est):
    # edge corner -> centre runs a slower, gentler schedule than interior moves; it must be
    # simulated with its own durations (a shared batch would cut it short)
    lat = Lattice(4)
    for start, action, target in (((0, 2), "SW", (1, 1)), ((8, 8), "NW", (7, 7)), ((1, 1), "NW", (0, 0))):
        s = lat.waypoint_number(*start) - 1
        a = WAYPOINT_ACTIONS.index(action)
        assert est.outcomes.counts[s, a, lat.waypoint_number(*target) - 1] == 20


def test_distribution_is_the_counts_in_paper_order_with_off_last(est):
    stats = est.outcomes
    lat = Lattice(4)
    assert stats.distribution(3, 3, "NE") == [((2, 4), 1.0)]  # all 20 interior rollouts reach the corner
    assert stats.distribution(0, 0, "NW") == [(None, 1.0)]  # off the lattice: lost by rule, not simulated
    for r, c in lat.waypoints[::7]:
        for action in WAYPOINT_ACTIONS:
            dist = stats.distribution(int(r), int(c), action)
            assert sum(p for _, p in dist) == pytest.approx(1.0)
            s, a = lat.waypoint_number(r, c) - 1, WAYPOINT_ACTIONS.index(action)
            if stats.simulated[s, a]:
                cols = [41 if pt is None else lat.waypoint_number(*pt) - 1 for pt, _ in dist]
                assert cols == sorted(cols) and cols == list(np.flatnonzero(stats.counts[s, a]))
                np.testing.assert_allclose([p for _, p in dist], stats.probabilities[s, a, cols], rtol=0, atol=0)


def test_a_rectangular_two_layer_board_from_its_simulator():
    # 3 x 5 coils of the two-layer kind at the board file's pattern current: 4 * 6 + 15 = 39 waypoints.
    from coilbot.actuation import params_for
    from coilbot.layout import CoilArray
    from coilbot.physics.simulator import Simulator

    arr = CoilArray(3, 5, layers=2)
    sim = Simulator(arr)
    est = physics_mdp(arr, rollouts=5, seed=1, sim=sim, params=params_for(sim, current=0.5))
    lat = arr.lattice
    assert est.mdp.n_states == 40 and est.mdp.name == "waypoint-3x5-custom" and lat.n_waypoints == 39
    s = lat.waypoint_number(3, 5) - 1  # centre of coil (2, 3), the middle one
    for a, target in (("NE", (2, 6)), ("SW", (4, 4)), ("STAY", (3, 5))):
        assert est.outcomes.counts[s, WAYPOINT_ACTIONS.index(a), lat.waypoint_number(*target) - 1] == 5
    # the simulator must be of the board given
    with pytest.raises(BadInput, match="is not the board given"):
        physics_mdp(CoilArray(5, 3), rollouts=5, sim=sim)
    with pytest.raises(BadInput, match="is not the board given"):
        physics_mdp(4, rollouts=5, sim=sim)
