"""The nine-coil centre -> corner pattern (paper section II.A, Fig. 1(iv)(c)) and its verification."""

import numpy as np
import pytest

from coilbot.actuation import neighbourhood_pattern, pattern_for_move, verify_move, verify_pattern
from coilbot.errors import BadInput
from coilbot.experiments import paper_figures
from coilbot.layout import CoilArray
from coilbot.physics.simulator import Simulator

ARR = CoilArray(5)
CENTRE = (5, 5)  # centre of coil (3, 3): all eight neighbours exist


def _touches(ij, corner):
    # Coil (i, j) spans lattice rows 2i-2..2i and columns 2j-2..2j: it has the corner on its rim.
    (i, j), (r, c) = ij, corner
    return 2 * i - 2 <= r <= 2 * i and 2 * j - 2 <= c <= 2 * j


@pytest.mark.parametrize("action", ["NE", "SE", "SW", "NW"])
def test_nine_coils_in_one_step(action):
    pat = neighbourhood_pattern(ARR, CENTRE, action, coils=9, staged=False, push=0.6)
    K = pat.target
    assert sorted(pat.slots) == [(i, j) for i in (2, 3, 4) for j in (2, 3, 4)]  # the 3x3 block round coil (3, 3)
    assert pat.slots[0] == (3, 3) and len(pat.durations) == 1
    cur = dict(zip(pat.slots, pat.currents[0]))
    # The four coils with the target corner on their rim repel at full current, the other five attract at 0.6.
    assert sorted(ij for ij, a in cur.items() if a == -1.0) == sorted(ij for ij in cur if _touches(ij, K))
    assert sorted(a for ij, a in cur.items() if not _touches(ij, K)) == [0.6] * 5
    assert pat.duration == pytest.approx(pattern_for_move(ARR, CENTRE, action).duration)


def test_staged_patterns_extend_pattern_for_move():
    base = pattern_for_move(ARR, CENTRE, "NE")
    four = neighbourhood_pattern(ARR, CENTRE, "NE", coils=4, staged=True)
    assert four.slots == base.slots and four.phase_names == base.phase_names
    np.testing.assert_array_equal(four.slot_currents, base.slot_currents)
    np.testing.assert_array_equal(four.durations, base.durations)
    nine = neighbourhood_pattern(ARR, CENTRE, "NE", coils=9, staged=True, push=0.3)
    np.testing.assert_array_equal(nine.slot_currents[:, :4], base.slot_currents)
    # The far five push in every phase but the hold.
    np.testing.assert_array_equal(nine.slot_currents[:-1, 4:], 0.3)
    np.testing.assert_array_equal(nine.slot_currents[-1, 4:], 0.0)
    one4 = neighbourhood_pattern(ARR, CENTRE, "NE", coils=4, staged=False)
    np.testing.assert_array_equal(one4.slot_currents, [[-1.0] * 4])


def test_bad_neighbourhoods():
    for start, action, kw in (((4, 4), "NE", {}), ((1, 5), "NE", {}), (CENTRE, "STAY", {}),
                              (CENTRE, "NE", {"coils": 5}),
                              (CENTRE, "NE", {"push": 1.5})):
        with pytest.raises(BadInput):
            neighbourhood_pattern(ARR, start, action, **kw)


def test_far_coils_push_toward_the_corner():
    # With only the five far coils attracting, a magnet 0.5 mm from the centre toward the corner is pushed on
    # toward it: outside an attracting coil the field points against the moment.
    sim = Simulator(ARR)
    pat = neighbourhood_pattern(ARR, CENTRE, "NE", coils=9, staged=False, push=1.0)
    lat = ARR.lattice
    c, k = lat.position(*CENTRE), lat.position(*pat.target)
    u = (k - c) / np.linalg.norm(k - c)
    F, _ = sim.force_torque((c + 0.5e-3 * u)[None], pat.coil_xy(ARR)[4:], pat.currents[0, 4:])
    assert F[0, :2] @ u > 0


def test_verify_pattern_is_verify_move():
    sim = Simulator(ARR)
    a = verify_move(ARR, CENTRE, "SW", rollouts=8, seed=4, sim=sim)
    b = verify_pattern(sim, pattern_for_move(ARR, CENTRE, "SW"), rollouts=8, seed=4)
    assert a == b


def test_four_staged_coils_suffice_and_one_step_lifts():
    rows = paper_figures.nine_coil_rows(Simulator(CoilArray(paper_figures.BOARD)), rollouts=20)
    by = {r["variant"]: r for r in rows}
    staged4 = by["4 coils, staged (coilbot's pattern)"]
    assert staged4["meets_bar"] and staged4["success_rate"] == 1.0
    # Switched in one step the magnet starts on a hilltop: lifted in every rollout, four coils or nine.
    for r in rows:
        if not r["staged"]:
            assert r["worst_lift"] > 0 and r["lifted_rate"] == 1.0 and r["success_rate"] < 0.95, r["variant"]
    assert paper_figures.nine_coil_verdict(rows).startswith("Four coils suffice")
    assert paper_figures.coils_needed(rows) == 4


def test_verdict_reads_the_rows():
    def row(variant, coils, staged, success, bar):
        return {"variant": variant, "coils": coils, "staged": staged, "success_rate": success, "meets_bar": bar,
                "worst_lift": 1e-3, "tipped_rate": 1.0}

    rows = [row("a", 4, True, 0.9, False), row("b", 4, False, 0.5, False), row("c", 9, False, 0.99, True)]
    assert paper_figures.nine_coil_verdict(rows).startswith("Nine coils are needed: only 'c'")
    assert paper_figures.coils_needed(rows) == 9
    rows[2]["meets_bar"] = False
    assert paper_figures.nine_coil_verdict(rows).startswith("Neither four nor nine")
    assert paper_figures.coils_needed(rows) is None
