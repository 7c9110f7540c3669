"""The lattice numbering of DESIGN.md, checked against hand counts."""

import numpy as np
import pytest

from coilbot.errors import BadInput
from coilbot.layout import LATTICE_ACTIONS, STEPS, WAYPOINT_ACTIONS, CoilArray, Lattice


def test_paper_board_has_265_waypoints_numbered_row_by_row():
    lat = Lattice(11)
    assert lat.size == 23 and lat.n_waypoints == 265 == len(lat.waypoints)
    # Row 0 holds states 1..12 (the 12 corners), row 1 states 13..23 (11 centres).
    assert [lat.waypoint_number(0, c) for c in (0, 2, 22)] == [1, 2, 12]
    assert lat.waypoint_number(1, 1) == 13 and lat.waypoint_number(1, 21) == 23
    assert lat.waypoint_point(265) == (22, 22)


def test_paper_example_states_138_and_85():
    # 23 waypoints per pair of rows: state 138 = 6 * 23 closes row 11 (a centre row),
    # so it is its last centre, coil (6, 11); state 85 is the 4th centre of row 7, coil (4, 4).
    lat = Lattice(11)
    assert lat.waypoint_point(138) == lat.coil_centre(6, 11) == (11, 21)
    assert lat.waypoint_point(85) == lat.coil_centre(4, 4) == (7, 7)


def test_four_by_four_board_has_41_waypoints():
    assert Lattice(4).n_waypoints == 41 == len(Lattice(4).waypoints)


def test_round_trips_and_kinds():
    lat = Lattice(4)
    for k in range(1, lat.n_waypoints + 1):
        r, c = lat.waypoint_point(k)
        assert lat.waypoint_number(r, c) == k
        assert lat.is_centre(r, c) != lat.is_corner(r, c)
    for k in range(lat.n_points):
        assert lat.point_index(*lat.index_point(k)) == k


def test_coordinates_centre_origin_y_up():
    lat = Lattice(11)
    np.testing.assert_allclose(lat.position(11, 11), [0.0, 0.0])
    # Coil (1, 1) centre is 5 pitches left and 5 pitches up of the middle coil.
    np.testing.assert_allclose(lat.position(1, 1), [-5 * 5.04e-3, 5 * 5.04e-3])
    rc = lat.lattice_coords(lat.position(3.25, 7.5))
    np.testing.assert_allclose(rc, [3.25, 7.5])
    assert lat.nearest_waypoint(lat.position(3.4, 7.45)) == (3, 7)
    assert lat.nearest_waypoint(lat.position(3.6, 7.6)) == (4, 8)


def test_action_sets_and_steps():
    assert WAYPOINT_ACTIONS == ("NE", "SE", "SW", "NW", "STAY")
    assert len(LATTICE_ACTIONS) == 9 and set(LATTICE_ACTIONS) == set(STEPS)
    lat = Lattice(3)
    assert lat.step(3, 3, "NE") == (2, 4)  # north is up: row decreases
    with pytest.raises(BadInput, match="unknown move"):
        lat.step(0, 0, "UP")


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_bad_board_size(bad):
    with pytest.raises(BadInput, match="positive integer"):
        Lattice(bad)


def test_bad_points():
    lat = Lattice(2)
    with pytest.raises(BadInput, match="edge midpoint"):
        lat.waypoint_number(0, 1)
    with pytest.raises(BadInput, match="1..13"):
        lat.waypoint_point(14)


def test_parse_point_reads_text_and_pairs_and_refuses_points_off_the_lattice():
    lat = Lattice(2)  # 5x5 lattice
    assert lat.parse_point("3,4") == (3, 4) and lat.parse_point((0, 4)) == (0, 4)
    assert lat.parse_point(np.array([2, 1])) == (2, 1)
    with pytest.raises(BadInput, match="goal must be a lattice point 'r,c'"):
        lat.parse_point("3;4", "goal")
    with pytest.raises(BadInput, match="start must be a lattice point"):
        lat.parse_point((1, 2, 3), "start")
    with pytest.raises(BadInput, match=r"goal \(5, 0\) is off the 5x5 lattice"):
        lat.parse_point("5,0", "goal")


def test_coil_geometry_has_coil_and_coil_xy():
    arr = CoilArray(3)
    assert arr.has_coil(1, 1) and arr.has_coil(3, 3)
    assert not arr.has_coil(0, 2) and not arr.has_coil(2, 4)
    # coil (i, j) sits at lattice (2i-1, 2j-1): coil (1, 3) of a 3x3 board is one pitch up and right
    np.testing.assert_allclose(arr.coil_xy(1, 3), [5.04e-3, 5.04e-3])
    np.testing.assert_allclose(arr.coil_xy(2, 2), [0.0, 0.0])
    xy = arr.coil_xy([1, 3], [1, 2])  # vectorised: shape (2, 2)
    np.testing.assert_allclose(xy, [[-5.04e-3, 5.04e-3], [0.0, -5.04e-3]])
    np.testing.assert_array_equal(arr.coil_centres[arr.coil_index(3, 2)], xy[1])
    with pytest.raises(BadInput, match="1 <= i, j <= 3"):
        arr.coil_xy([1, 4], [1, 1])


# -- rectangular boards: rows x cols ------------------------------------------------


def test_rectangular_board_numbering_by_hand():
    # 8 rows x 12 columns: a 17 x 25 lattice; corner rows hold 13 waypoints, centre rows 12,
    # so (8 + 1) * 13 + 8 * 12 = 213 waypoints, row 0 states 1..13, row 1 states 14..25.
    lat = Lattice(8, 12)
    assert (lat.rows, lat.cols, lat.shape, lat.dims) == (8, 12, (17, 25), "8x12")
    assert lat.n_waypoints == 213 == len(lat.waypoints) and lat.n_points == 17 * 25
    assert [lat.waypoint_number(0, c) for c in (0, 2, 24)] == [1, 2, 13]
    assert lat.waypoint_number(1, 1) == 14 and lat.waypoint_number(1, 23) == 25
    assert lat.waypoint_point(213) == (16, 24)
    assert lat.coil_centre(8, 12) == (15, 23)
    for k in range(1, lat.n_waypoints + 1):
        assert lat.waypoint_number(*lat.waypoint_point(k)) == k
    for k in range(lat.n_points):
        assert lat.point_index(*lat.index_point(k)) == k
    assert lat.point_index(1, 0) == 25  # row-major over 25 columns
    with pytest.raises(BadInput, match=r"1 <= i <= 8 and 1 <= j <= 12"):
        lat.coil_centre(9, 1)
    with pytest.raises(BadInput, match=r"off the 17x25 lattice"):
        lat.waypoint_number(17, 0)


def test_rectangular_coordinates_keep_the_origin_at_the_board_centre():
    lat, p = Lattice(8, 12), 5.04e-3
    np.testing.assert_allclose(lat.position(8, 12), [0.0, 0.0])
    np.testing.assert_allclose(lat.position(0, 0), [-6 * p, 4 * p])  # top-left corner: 12 / 2 pitches left, 4 up
    np.testing.assert_allclose(lat.position(16, 24), [6 * p, -4 * p])
    np.testing.assert_allclose(lat.half_extent, [6 * p, 4 * p])
    np.testing.assert_allclose(lat.lattice_coords(lat.position(3.25, 20.5)), [3.25, 20.5])
    assert lat.nearest_waypoint(lat.position(16.4, 24.3)) == (16, 24)  # clipped to the last row and column
    assert lat.nearest_waypoint(lat.position(-3.0, 30.0)) == (0, 24)


def test_n_and_size_are_square_only_and_say_so():
    lat = Lattice(8, 12)
    for attr in ("n", "size"):
        with pytest.raises(BadInput, match=r"square boards only, this board is 8x12 \(rows x cols\); use .rows"):
            getattr(lat, attr)
    with pytest.raises(BadInput, match="square boards only"):
        _ = CoilArray(8, 12).n
    # a square board keeps n and size, and Lattice(n) == Lattice(n, n)
    assert Lattice(11) == Lattice(11, 11) and Lattice(11).n == 11 and Lattice(11).size == 23
    assert CoilArray(5) == CoilArray(5, 5) and CoilArray(5).n == 5


def test_the_pitch_is_keyword_only_and_the_old_positional_call_is_refused_with_the_fix():
    with pytest.raises(BadInput, match=r"the pitch is a keyword argument: write Lattice\(n, pitch=p\)"):
        Lattice(11, 5.04e-3)
    assert Lattice(3, pitch=4e-3).pitch == 4e-3
    with pytest.raises(TypeError):
        CoilArray(3, 3, 5.04e-3)  # every geometry parameter is keyword only


def test_rectangular_coil_array_indexing():
    arr = CoilArray(2, 3)
    assert arr.n_coils == 6 and arr.has_coil(2, 3) and not arr.has_coil(3, 2)
    assert [arr.coil_index(i, j) for i, j in ((1, 1), (1, 3), (2, 1), (2, 3))] == [0, 2, 3, 5]
    p = 5.04e-3
    # coil (1, 1) of a 2 x 3 board: one pitch left of the centre and half a pitch up
    np.testing.assert_allclose(arr.coil_centres[0], [-p, p / 2])
    np.testing.assert_allclose(arr.coil_centres[5], [p, -p / 2])
    with pytest.raises(BadInput, match=r"1 <= i <= 2 and 1 <= j <= 3"):
        arr.coil_xy([1, 3], [1, 1])


def test_two_layer_coils_are_checked():
    arr = CoilArray(3, layers=2, layer_spacing=1.6e-3, layer_sense=-1)
    np.testing.assert_array_equal(arr.layer_depths, [0.0, 1.6e-3])
    np.testing.assert_array_equal(arr.layer_weights, [1.0, -1.0])
    np.testing.assert_array_equal(CoilArray(3).layer_depths, [0.0])
    with pytest.raises(BadInput, match=r"coil layers must be an integer in 1..2"):
        CoilArray(3, layers=4)
    with pytest.raises(BadInput, match="layer_sense must be one of 1, -1"):
        CoilArray(3, layers=2, layer_sense=0)
